// Issue 18: scenario section `plant` (lane h18-plant).
#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {

void validate_plant(const v1::Scenario& s, const RobotView&, std::vector<FieldError>& out) {
  if (s.has_plant()) out.push_back({"plant", "not supported yet"});
}

bool to_plant(const v1::Scenario&, const Model& nominal, Model& plant) {
  plant = nominal;
  return false;
}

bool to_plant(const v1::Scenario&, const spatial::SpatialModel& nominal, spatial::SpatialModel& plant) {
  plant = nominal;
  return false;
}

}  // namespace capture::io
