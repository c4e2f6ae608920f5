// A validated spatial scenario, as the core runs it: the model of a URDF
// robot, its initial state, the end-effector point, the open-loop joint
// torques and the integration options. Built by scenario/ (to_spatial);
// the core never sees protobuf or URDF.
#pragma once

#include <string>
#include <vector>

#include "core/planar/scenario.h"
#include "core/solvers.h"
#include "core/spatial/grasp.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/limit_monitor.h"
#include "core/spatial/model.h"
#include "core/spatial/target.h"
#include "core/spatial/wheels.h"

namespace capture::spatial {

/// tau = offset + amplitude sin(2 pi frequency t + phase), per moving joint.
struct JointTorqueProfile {
  double offset = 0.0;     ///< [N m] or [N]
  double amplitude = 0.0;  ///< [N m] or [N]
  double frequency = 0.0;  ///< [Hz]
  double phase = 0.0;      ///< [rad]
  double at(double t) const;
};

/// How a spatial run drives its joints.
enum class SpatialMethod {
  kOpenLoop,    ///< the torque profiles of `torques`, no target, no solver
  kFreeShape,   ///< the shared free-shape law (core/capture_laws.h) through the shared solvers
  kParametric,  ///< the half circle: POSITION_XY the planar plan (core/planners.h) in z = const; POSITION, POSE
                ///< the 3D plan (core/spatial/plan3d.h); a tumbling target is refused
};

struct SpatialScenario {
  std::string name;
  SpatialModel model;
  VecQ q0;                       ///< nq = 7 + n (model.h conventions; quaternion unit)
  VecV v0;                       ///< nv = 6 + n
  int ee_frame = 0;              ///< index into model.frames
  Vector3d ee_offset = Vector3d::Zero();      ///< [m] in that frame
  Matrix3d ee_rotation = Matrix3d::Identity(); ///< end-effector frame in that frame (kept for POSE tasks)
  std::vector<JointTorqueProfile> torques;    ///< n: the OPEN_LOOP torques
  // Closed loop: capture of `target` by the shared laws and solvers.
  SpatialMethod method = SpatialMethod::kOpenLoop;
  TaskKind task = TaskKind::kPosition;
  ReactionAxes reaction_axes = ReactionAxes::kXYZ;
  SpatialTarget target;          ///< closed loop: the grasp frame is the task's goal (POSE: its orientation too)
  CaptureOptions capture;        ///< gains (kp_rot, kd_rot: POSE), tolerances, hold, start blend, |xdd| bound (method ignored)
  GraspOptions grasp;            ///< capture.grasp_model and its fields (kNone: the run ends after the hold)
  SolverOptions solver;          ///< kind, weights, thresholds, length_scale (recovery: planar only)
  /// n, per moving joint: the URDF lower/upper/velocity limits with the
  /// scenario's acceleration bounds (solver.joint_bounds, by joint name). LSEI uses them.
  std::vector<JointLimits> limits;
  /// What the model's URDF limits (position, velocity, effort) do in the run (core/spatial/limit_monitor.h).
  LimitPolicy limit_policy = LimitPolicy::kMonitor;
  SimOptions sim;                ///< dt, duration, output_rate, realtime_factor (control_rate unused)
  // Uncertainty (core/uncertainty/options.h). `model` is what the controller
  // plans and solves on; `plant` what RK4 integrates (== model unless
  // plant_differs; same tree, names and joints, other inertias).
  SpatialModel plant;
  bool plant_differs = false;
  SensingOptions sensing;
  ActuatorLimits actuators;
  /// After the grasp: the base's reaction wheels and attitude controller (core/spatial/wheels.h); off: none.
  AttitudeControlOptions attitude;
  /// What the arm does after contact (HOLD: as before).
  PostCaptureOptions post_capture;
  /// What loading the robot assumed ("robot.urdf: joint 'j1': no <limit>: ..."); recorded in the summary.
  std::vector<std::string> load_warnings;
};

}  // namespace capture::spatial
