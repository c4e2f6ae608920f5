// Issue 18: scenario section `sensing` (lane h18-est).
#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {

void validate_sensing(const v1::Scenario& s, const RobotView&, std::vector<FieldError>& out) {
  if (s.has_sensing()) out.push_back({"sensing", "not supported yet"});
}

SensingOptions to_sensing(const v1::Scenario&) { return {}; }

}  // namespace capture::io
