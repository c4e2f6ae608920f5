// What tests/test_plant.cpp and tests/test_plant_mujoco.cpp share:
// loading a shipped scenario (robot.urdf_file resolved) and collecting the
// trajectory rows of either engine.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"

namespace capture::test {

/// A scenario file of the source tree (path relative to it), its URDF inlined.
inline v1::Scenario load_source_scenario(const std::string& rel) {
  const std::string source = CAPTURE_SOURCE_DIR;
  v1::Scenario s;
  std::string err;
  const std::string path = source + "/" + rel;
  EXPECT_TRUE(io::load_scenario_file(path, s, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(s, std::filesystem::path(path).parent_path().string(), source + "/robots", fe))
      << fe.to_string();
  return s;
}

/// Every validation error of `s`, one a line ("" when valid).
inline std::string errors_of(const v1::Scenario& s) {
  std::string all;
  for (const auto& e : io::validate(s)) all += e.to_string() + "\n";
  return all;
}

struct PlanarRows : SimulationSink {
  std::vector<Sample> rows;
  void on_sample(const Sample& s) override { rows.push_back(s); }
};

struct SpatialRows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
};

}  // namespace capture::test
