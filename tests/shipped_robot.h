// load_robot: a shipped URDF robot (robots/FILE) as a model; a load failure is
// a test failure naming the file and the loader's first error. Tests that link
// capture_urdf.
#pragma once

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/spatial/model.h"
#include "urdf/urdf_loader.h"

namespace capture::test {

inline spatial::SpatialModel load_robot(const std::string& file) {
  std::ifstream in(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + file);
  std::stringstream ss;
  ss << in.rdbuf();
  spatial::SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  const bool ok = urdf_io::load_urdf(ss.str(), m, errors);
  EXPECT_TRUE(ok) << file << ": " << (errors.empty() ? "" : errors[0].to_string());
  return m;
}

}  // namespace capture::test
