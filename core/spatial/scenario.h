// A validated spatial scenario, as the core runs it: the model of a URDF
// robot, its initial state, the end-effector point, the open-loop joint
// torques and the integration options. Built by scenario/ (to_spatial);
// the core never sees protobuf or URDF.
#pragma once

#include <string>
#include <vector>

#include "core/planar/scenario.h"
#include "core/solvers.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/model.h"

namespace capture::spatial {

/// tau = offset + amplitude sin(2 pi frequency t + phase), per moving joint.
struct JointTorqueProfile {
  double offset = 0.0;     ///< [N m] or [N]
  double amplitude = 0.0;  ///< [N m] or [N]
  double frequency = 0.0;  ///< [Hz]
  double phase = 0.0;      ///< [rad]
  double at(double t) const;
};

/// A target on a straight line at constant velocity (issue 15; issue 16 adds
/// its orientation, tumbling and the grasp point).
struct SpatialTarget {
  Vector3d position0_world = Vector3d::Zero();  ///< [m] at t = 0
  Vector3d velocity_world = Vector3d::Zero();   ///< [m/s] constant
  Vector3d position(double t) const { return position0_world + t * velocity_world; }
};

/// How a spatial run drives its joints.
enum class SpatialMethod {
  kOpenLoop,    ///< the torque profiles of `torques`, no target, no solver (issue 14)
  kFreeShape,   ///< the shared free-shape law (core/capture_laws.h) through the shared solvers
  kParametric,  ///< the shared half-circle plan (core/planners.h), POSITION_XY only (the plane z = const)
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
  // Closed loop (issue 15): capture of `target` by the shared laws and solvers.
  SpatialMethod method = SpatialMethod::kOpenLoop;
  TaskKind task = TaskKind::kPosition;
  ReactionAxes reaction_axes = ReactionAxes::kXYZ;
  SpatialTarget target;
  /// POSE: the end-effector orientation goal (end-effector frame -> world, unit), used when
  /// ee_goal_orientation_set; otherwise the goal is the end-effector's orientation at t = 0.
  /// Interim (tests; issue 16 replaces it by the target's grasp frame).
  bool ee_goal_orientation_set = false;
  Quaterniond ee_goal_orientation = Quaterniond::Identity();
  CaptureOptions capture;        ///< gains, tolerances, hold, start blend, |xdd| bound (method ignored)
  SolverOptions solver;          ///< kind, weights, thresholds, length_scale (recovery: planar only)
  /// n, per moving joint: the URDF lower/upper/velocity limits with the
  /// scenario's acceleration bounds (solver.joint_bounds, by joint name). LSEI uses them.
  std::vector<JointLimits> limits;
  SimOptions sim;                ///< dt, duration, output_rate, realtime_factor (control_rate unused)
};

}  // namespace capture::spatial
