// The core's plain description of one capture scenario (SI units). Built from
// the capture.v1.Scenario message by scenario/convert.h; the core never sees
// protobuf.
#pragma once

#include <string>

#include "core/planar/model.h"
#include "core/planners.h"
#include "core/planar/ik.h"  // the solvers and their planar glue (min_links)
#include "core/uncertainty/options.h"

namespace capture {

enum class CaptureMethod { kParametric, kFreeShape };

struct CaptureOptions {
  CaptureMethod method = CaptureMethod::kFreeShape;
  double kp = 7.7;                    ///< [1/s^2] free-shape position gain
  double kd = 5.0;                    ///< [1/s]   free-shape velocity gain
  double position_tolerance = 1e-3;   ///< [m]
  double velocity_tolerance = 1e-3;   ///< [m/s]
  double hold = 1.0;                  ///< [s] tracking after capture, then the run ends
  double path_kp = 25.0;              ///< [1/s^2] parametric: feedback around the planned path
  double path_kd = 10.0;              ///< [1/s]
  /// [s] FREE_SHAPE start blend, 0: off. For t < start_blend
  /// the PD tracks a reference that moves from the end-effector's start x0 to
  /// the target by a quintic smoothstep sigma(t / start_blend), with its
  /// acceleration fed forward; from start_blend on, the plain law.
  double start_blend = 0.0;
  /// [m/s^2] FREE_SHAPE bound on |xdd_cmd|, 0: off. Larger
  /// commands are scaled down keeping their direction; when set, a target that
  /// cannot enter the free-floating workspace before the run ends fails the
  /// run "unreachable" (docs/solvers.md).
  double max_ee_acceleration = 0.0;
  /// Hold band: during the hold, the first state whose |e|
  /// or |e_dot| exceeds its band records capture_lost (the run still ends
  /// after the hold time, captured but not held). 0: twice the tolerance.
  double hold_position_band = 0.0;    ///< [m]
  double hold_velocity_band = 0.0;    ///< [m/s]
  // URDF robots with a POSE task: the rotation rows of the laws and
  // the orientation part of capture (the planar engine never reads these).
  double kp_rot = 7.7;                   ///< [1/s^2] free-shape orientation gain (rows -kp_rot e_R - kd_rot (w_ee - w_grasp))
  double kd_rot = 5.0;                   ///< [1/s]
  double orientation_tolerance = 1e-3;   ///< [rad] |e_R| at capture
  double angular_velocity_tolerance = 1e-3;  ///< [rad/s] |w_ee - w_grasp| at capture
  double hold_orientation_band = 0.0;    ///< [rad] 0: twice orientation_tolerance
  double hold_angular_velocity_band = 0.0;  ///< [rad/s] 0: twice angular_velocity_tolerance
};

struct SimOptions {
  double dt = 1e-3;              ///< [s] RK4 step
  double duration = 20.0;        ///< [s]
  double control_rate = 0.0;     ///< [Hz] 0: continuous (controller inside every RK4 stage)
  double output_rate = 100.0;    ///< [Hz] trajectory rows
  double realtime_factor = 0.0;  ///< 0: as fast as possible; 1: simulated time = wall time
  /// Work of all dry runs of one parametric LSEI plan search together, in steps of
  /// the 3-link reference robot (a step of an n-link arm counts ((3 + n) / 6)^2, its cost ratio). The
  /// search runs before the first step, where cancellation and the server's run budget cannot reach
  /// it, so it is bounded here: ~5 s of CPU whatever the arm (the 0-degree case at +-0.15 rad/s^2 takes
  /// 13 dry runs, ~1e5). Not a scenario field.
  double plan_search_budget = 2e6;
};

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
