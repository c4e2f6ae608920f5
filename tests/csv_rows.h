// A trajectory.csv read back for tests: its rows by the text of their t
// column (as the writer printed it: look a sample's t up with
// io::append_double), and a column's index by name.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace capture::test {

/// The CSV's rows by their t column (the text of t as written), each as its numbers; the header into `header`.
inline std::map<std::string, std::vector<double>> rows_by_t(const std::string& csv, std::vector<std::string>& header) {
  std::map<std::string, std::vector<double>> rows;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  header.clear();
  for (std::istringstream h(line); std::getline(h, line, ',');) header.push_back(line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::string cell, t;
    for (std::istringstream r(line); std::getline(r, cell, ',');) {
      if (t.empty()) t = cell;
      v.push_back(std::stod(cell));
    }
    rows[t] = v;
  }
  return rows;
}

/// The index of column `name` (a test failure if there is none).
inline int column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace capture::test
