// The Generalized Jacobian of a spatial free-floating robot and its reaction
// model, as an IkProblem for the shared solvers (core/solvers.h).
//
// With no external wrench, the base rows of H vdot + c = [0; tau] give
//   vdot_base = -H_bb^-1 (H_bm qdd + c_b)
// (a wrench W on the end-effector at its point: c_b - J_b^T W in place of c_b),
// so any frame point's acceleration J vdot + Jdot v becomes
//   xdd = J* qdd + b,  J* = J_m - J_b H_bb^-1 H_bm,  b = Jdot v - J_b H_bb^-1 c_b,
// exact at any momentum (c holds every velocity term), and the reaction the
// arm puts on the base (core/spatial/dynamics.h base_reaction) is affine in qdd:
//   T = I_W alpha + omega x I_W omega  = R_moment qdd + r_moment  [N m] about the base CoM, world
//   F = m_b a_com                      = R_force qdd + r_force    [N], world
// the same numbers base_reaction gives for the integrated accelerations.
#pragma once

#include <Eigen/Geometry>

#include "core/solvers.h"
#include "core/spatial/dynamics.h"

namespace capture::spatial {

/// What the end-effector must do.
enum class TaskKind {
  kPosition,    ///< k = 3: the end-effector point, world
  kPose,        ///< k = 6: [point (3); orientation (3)] of the end-effector frame, world
  kPositionXY,  ///< k = 2: x and y of the point (planar motion in a spatial model)
};
/// Which components of the reaction moment the solvers zero (or minimise).
enum class ReactionAxes {
  kXYZ,  ///< r = 3
  kZ,    ///< r = 1: world z only
};
int task_rows(TaskKind t);
int reaction_rows(ReactionAxes a);
const char* to_string(TaskKind t);
const char* to_string(ReactionAxes a);

/// The end-effector: a frame rigidly attached to frames[frame] of the model.
struct EndEffectorFrame {
  int frame = 0;
  Vector3d offset = Vector3d::Zero();        ///< [m] in that frame
  Matrix3d rotation = Matrix3d::Identity();  ///< end-effector axes in that frame
};

/// The end-effector's state at (q, v), world.
struct EndEffectorState {
  Vector3d position = Vector3d::Zero();  ///< [m]
  Vector3d velocity = Vector3d::Zero();  ///< [m/s]
  Quaterniond orientation = Quaterniond::Identity();  ///< end-effector frame -> world
  Vector3d omega = Vector3d::Zero();     ///< [rad/s]
};

/// Fills p at (q, v): J* and b of the task (rows in TaskKind's order: POSE
/// is [x y z; rx ry rz], accelerations [m/s^2] and [rad/s^2]), the reaction
/// moment rows of the selected axes, the three reaction force rows, and
/// task_row_scale (1 for position rows, length_scale [m] for rotation rows).
/// Also ee (the end-effector state). Runs forward_kinematics, mass_matrix and
/// bias_forces itself (so ws.H and ws.c are those at (q, v) afterwards).
/// Allocates nothing. Precondition: ee_frame.frame indexes m.frames (the
/// scenario validation checks it). A base whose H_bb is not positive
/// definite (a model error) fills p with NaN.
///
/// ee_wrench: an external wrench W = [moment about the end-effector point;
/// force] (world) on the end-effector's body at the end-effector point (a
/// measured wrist wrench). With it the dynamics are H vdot + c = [0; tau] +
/// J^T W (J = ws.jac_frame): ws.gen_ext = J^T W, and every c_b above becomes
/// c_b - J_b^T W (the wrench's transmission to the base through the arm), so
/// b, r_moment and r_force describe the base the arm and the wrench move
/// together. inverse_dynamics_free_floating(..., &ws.gen_ext) then gives the
/// matching torques.
void generalized_jacobian(const SpatialModel& m, const VecQ& q, const VecV& v, const EndEffectorFrame& ee_frame,
                          TaskKind task, ReactionAxes axes, double length_scale, SpatialWorkspace& ws, IkProblem& p,
                          EndEffectorState& ee, const Vector6d* ee_wrench = nullptr);

/// e_R = 2 Log(q_ee (x) q_goal^-1) [rad], world frame, the shortest way
/// (q and -q are the same rotation: |e_R| <= pi).
Vector3d orientation_error(const Quaterniond& q_ee, const Quaterniond& q_goal);

}  // namespace capture::spatial
