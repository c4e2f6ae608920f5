// The scenario sections plant, sensing and actuators
// (proto/capture/v1/scenario.proto) -> the core (core/uncertainty/options.h,
// Scenario::plant, SpatialScenario::plant). Validation names the field and
// the rule; conversion applies the documented defaults. One file per
// section: plant_io.cpp, sensing_io.cpp, actuators_io.cpp.
#pragma once

#include <string>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "core/planar/scenario.h"
#include "core/spatial/scenario.h"

namespace capture::io {

struct FieldError;

/// What the section checks need of the robot, filled by validate().
struct RobotView {
  bool spatial = false;
  int n = 0;                                     ///< moving joints (planar: links)
  const spatial::SpatialModel* model = nullptr;  ///< URDF robots whose URDF loaded, else nullptr
};

// Validation: appends every problem to `out` (field paths from the scenario
// root: "plant.bodies[1].inertia_relative"). A section that is absent is valid.
void validate_plant(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out);
void validate_sensing(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out);
void validate_actuators(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out);

// Conversion of a validated scenario.
/// Planar: the plant from the nominal model and s.plant(); returns plant_differs.
bool to_plant(const v1::Scenario& s, const Model& nominal, Model& plant);
/// URDF robots: the same on the spatial model (bodies by link name).
bool to_plant(const v1::Scenario& s, const spatial::SpatialModel& nominal, spatial::SpatialModel& plant);
/// sensing.* with the defaults (filter FILTER_UNSPECIFIED resolved); enabled iff the section is present.
SensingOptions to_sensing(const v1::Scenario& s);
/// actuators.*: n limits in joint order (URDF effort, then the list's overrides); enabled iff present.
/// model: the URDF robot's (nullptr for planar robots).
ActuatorLimits to_actuators(const v1::Scenario& s, const spatial::SpatialModel* model, int n);

}  // namespace capture::io
