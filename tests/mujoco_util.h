#pragma once

#include <mujoco/mujoco.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "tests/test_util.h"

namespace capture::test {

/// Loads the MJCF of `m` through a temporary file. Throws on error.
inline mjModel* load_mujoco(const Model& m, double dt = 1e-3) {
  std::string xml = mjcf(m, dt);
  const auto path = std::filesystem::temp_directory_path() /
                    ("capture_mj_" + std::to_string(reinterpret_cast<std::uintptr_t>(&m)) + ".xml");
  if (FILE* f = std::fopen(path.c_str(), "w")) {
    std::fputs(xml.c_str(), f);
    std::fclose(f);
  }
  char err[1000] = "";
  mjModel* mm = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
  std::filesystem::remove(path);
  if (!mm) throw std::runtime_error(std::string("mujoco: ") + err);
  return mm;
}

}  // namespace capture::test
