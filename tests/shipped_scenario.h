// load_scenario: a shipped scenario (scenarios/REL) with its robot.urdf_file
// resolved as capture-sim resolves it (the file's folder, then the robot
// library); a failure is a test failure naming it. Tests that link capture_scenario.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "scenario/scenario_io.h"

namespace capture::test {

inline v1::Scenario load_scenario(const std::string& rel) {
  const std::string path = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + rel;
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(path, sc, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(sc, path.substr(0, path.rfind('/')), io::robots_dir(), fe)) << fe.to_string();
  return sc;
}

}  // namespace capture::test
