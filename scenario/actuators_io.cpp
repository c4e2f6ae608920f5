// Issue 18: scenario section `actuators` (lane h18-act).
#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {

void validate_actuators(const v1::Scenario& s, const RobotView&, std::vector<FieldError>& out) {
  if (s.has_actuators()) out.push_back({"actuators", "not supported yet"});
}

ActuatorLimits to_actuators(const v1::Scenario&, const spatial::SpatialModel*, int) { return {}; }

}  // namespace capture::io
