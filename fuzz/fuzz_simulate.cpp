// libFuzzer: one short simulation of a fuzzed (valid) scenario, planar or
// spatial (a URDF robot: to_spatial -> SpatialSimulator). The run must end
// (any outcome) with no NaN or infinity in a written row.
#include <cmath>
#include <cstdint>
#include <string>

#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"

namespace {
bool has_non_finite(const std::string& line) {
  return line.find("nan") != std::string::npos || line.find("inf") != std::string::npos;
}
struct Check : capture::SimulationSink {
  void on_sample(const capture::Sample& s) override {
    line.clear();
    capture::io::append_csv_row(line, s);
    if (has_non_finite(line)) __builtin_trap();
  }
  std::string line;
};
// A spatial run may end in FAILED (non-finite state: the dynamics of a fuzzed
// robot can blow up); the rows it wrote before must still be finite.
struct SpatialCheck : capture::spatial::SpatialSink {
  void on_sample(const capture::spatial::SpatialSample& s) override {
    line.clear();
    capture::io::append_spatial_csv_row(line, s);
    if (has_non_finite(line)) __builtin_trap();
  }
  std::string line;
};
constexpr double kMaxFuzzSteps = 200;  // at most 200 steps, unpaced, so each input takes milliseconds
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  capture::v1::Scenario sc;
  capture::io::FieldError fe;
  if (!capture::io::parse_scenario_json(json, sc, fe) || !capture::io::validate(sc).empty()) return 0;
  if (capture::io::is_spatial(sc)) {
    capture::spatial::SpatialScenario sp = capture::io::to_spatial(sc);
    sp.sim.duration = std::min(sp.sim.duration, kMaxFuzzSteps * sp.sim.dt);
    sp.sim.realtime_factor = 0;
    sp.sim.output_rate = 1.0 / sp.sim.dt;
    SpatialCheck sink;
    capture::spatial::SpatialSimulator sim(std::move(sp));
    const capture::spatial::SpatialSummary& s = sim.run(sink);
    if (s.outcome == capture::Outcome::kRunning) __builtin_trap();
    return 0;
  }
  capture::Scenario core = capture::io::to_core(sc);
  core.sim.duration = std::min(core.sim.duration, kMaxFuzzSteps * core.sim.dt);
  core.sim.realtime_factor = 0;
  core.sim.output_rate = 1.0 / core.sim.dt;
  Check sink;
  capture::Simulator sim(core);
  const capture::Summary& s = sim.run(sink);
  if (s.outcome == capture::Outcome::kRunning) __builtin_trap();
  return 0;
}
