// libFuzzer: scenario JSON parsing plus validation plus conversion. Any
// input must give a clean accept or a path-named rejection: no crash, no
// sanitizer report, no unbounded allocation. A valid scenario converts to
// the engine it runs on: to_spatial for a URDF robot, to_core otherwise.
#include <cstdint>
#include <string>

#include "scenario/scenario_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  capture::v1::Scenario sc;
  capture::io::FieldError fe;
  if (!capture::io::parse_scenario_json(json, sc, fe)) {
    if (fe.rule.empty()) __builtin_trap();  // a rejection must say why
    return 0;
  }
  const auto errors = capture::io::validate(sc);
  for (const auto& e : errors)
    if (e.field.empty() || e.rule.empty()) __builtin_trap();
  if (!errors.empty()) return 0;
  if (capture::io::is_spatial(sc)) {
    const capture::spatial::SpatialScenario sp = capture::io::to_spatial(sc);  // throws on an invalid scenario
    if (sp.model.n < 0 || sp.q0.size() != sp.model.nq() || sp.v0.size() != sp.model.nv()) __builtin_trap();
  } else {
    (void)capture::io::to_core(sc);
  }
  return 0;
}
