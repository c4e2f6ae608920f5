// libFuzzer: one short simulation of a fuzzed (valid) scenario. The run
// must end (any outcome) with no NaN or infinity in a written row.
#include <cmath>
#include <cstdint>
#include <string>

#include "scenario/scenario_io.h"

namespace {
struct Check : capture::SimulationSink {
  void on_sample(const capture::Sample& s) override {
    line.clear();
    capture::io::append_csv_row(line, s);
    if (line.find("nan") != std::string::npos || line.find("inf") != std::string::npos) __builtin_trap();
  }
  std::string line;
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  capture::v1::Scenario sc;
  capture::io::FieldError fe;
  if (!capture::io::parse_scenario_json(json, sc, fe) || !capture::io::validate(sc).empty()) return 0;
  capture::Scenario core = capture::io::to_core(sc);
  // Short: at most 200 steps, unpaced, so each input takes milliseconds.
  core.sim.duration = std::min(core.sim.duration, 200 * core.sim.dt);
  core.sim.realtime_factor = 0;
  core.sim.output_rate = 1.0 / core.sim.dt;
  Check sink;
  capture::Simulator sim(core);
  const capture::Summary& s = sim.run(sink);
  if (s.outcome == capture::Outcome::kRunning) __builtin_trap();
  return 0;
}
