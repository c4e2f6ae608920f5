// The core's plain description of one capture scenario (SI units). Built from
// the capture.v1.Scenario message by scenario/convert.h; the core never sees
// protobuf.
#pragma once

#include <string>

#include "core/planar/model.h"
#include "core/planners.h"
#include "core/planar/ik.h"  // the solvers and their planar glue (min_links)
#include "core/run_options.h"
#include "core/uncertainty/options.h"

namespace capture {

struct InitialState {
  Vector3d base_pose = Vector3d::Zero();      ///< [m, m, rad] (x, y, theta) of the base CoM
  Vector3d base_velocity = Vector3d::Zero();  ///< [m/s, m/s, rad/s]
  VecX q;                                     ///< [rad] dim n
  VecX qd;                                    ///< [rad/s] dim n
};

struct Scenario {
  std::string name;
  Model model;
  InitialState initial;
  TargetMotion target;
  CaptureOptions capture;
  SolverOptions solver;
  SimOptions sim;
  // Uncertainty (core/uncertainty/options.h). `model` is what the controller
  // plans and solves on; `plant` what RK4 integrates (== model unless
  // plant_differs).
  Model plant;
  bool plant_differs = false;
  SensingOptions sensing;
  ActuatorLimits actuators;
};

/// The paper's case: reference robot, q = [pi/2, -pi/2, -pi/2], target at
/// heading_deg (45 or 0) passing 0.3 m from the end-effector, reaching the
/// capture point 6 s after the start at 0.1 m/s.
Scenario paper_case(double heading_deg, CaptureMethod method, SolverKind solver);

}  // namespace capture
