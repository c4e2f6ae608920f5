// Helpers of tests/test_actuators.cpp and tests/test_recovery3d.cpp: the shipped
// scenarios as messages, and validation errors by field.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "scenario/scenario_io.h"

namespace capture::test_act {

inline const std::string kScenarios = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";

/// scenarios/<name>.json with its URDF resolved.
inline v1::Scenario load_case(const std::string& name) {
  v1::Scenario msg;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(kScenarios + name + ".json", msg, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(msg, kScenarios, io::robots_dir(), fe)) << fe.to_string();
  return msg;
}

inline void expect_valid(const v1::Scenario& s) {
  for (const auto& e : io::validate(s)) ADD_FAILURE() << e.to_string();
}

/// The errors of `s` whose field is `field` and whose rule contains `word`.
inline int errors_at(const v1::Scenario& s, const std::string& field, const std::string& word = "") {
  int k = 0;
  for (const auto& e : io::validate(s))
    if (e.field == field && e.rule.find(word) != std::string::npos) ++k;
  return k;
}

}  // namespace capture::test_act
