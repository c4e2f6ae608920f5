// The grasp of a rigid target by the end-effector (capture.grasp_model,
// docs/capture.md "The grasp").
//
// RIGID: at the capture instant the end-effector link is welded to the
// target at their actual relative pose by an impulse. Both are seen at one
// point p (the end-effector point, world), twists V = [omega; velocity of the
// body point at p] (world), wrenches and impulses [moment about p; force]
// (world). The joints are passive during the impulse (no impulsive joint
// torque): the robot's generalized velocity jumps by
//   dv = H^-1 J^T Lambda,                    H: nv x nv, the free-floating generalized inertia, base included
// for an impulse Lambda on the end-effector link at p (J: the 6 x nv frame
// Jacobian at p), so the end-effector twist jumps by G_r Lambda with
//   G_r = J H^-1 J^T                           (Yoshida's extended inversed inertia tensor)
// and the target's twist at p by -G_t Lambda (it gets -Lambda), with G_t its
// inverse spatial inertia at p (target_inverse_inertia). The weld cancels the
// relative twist:
//   (G_r + G_t) Lambda = -(V_ee - V_target).
// Robot and target exchange equal and opposite impulses at one point, so the
// total linear and angular momentum are conserved to round-off; the kinetic
// energy lost is 1/2 dV^T (G_r + G_t)^-1 dV >= 0.
//
// Afterwards the target is a body of the end-effector link: its mass and
// inertia are added to the link's (attach_to_link), in the plant and in the
// controller's model (which declared the same target.inertial).
#pragma once

#include <Eigen/Geometry>

#include "core/spatial/dynamics.h"
#include "core/spatial/target.h"

namespace capture::spatial {

enum class GraspModel {
  kNone,       ///< no contact: the run ends after the hold (the default)
  kRigid,      ///< an impulsive weld at capture, then one body of the tree
  kCompliant,  ///< a six-axis spring-damper: not yet supported (the scenario layer refuses it)
};
const char* to_string(GraspModel g);

/// The grasp's options (capture.grasp_model and its fields).
struct GraspOptions {
  GraspModel model = GraspModel::kNone;
  double post_contact_damping = 1.0;  ///< [1/s] k_d of a_ee_rel = -k_d v_ee_rel after contact
  double max_force = kInf;            ///< [N] on |f| of the constraint wrench at the grasp point
  double max_torque = kInf;           ///< [N m] on |moment about the grasp point|
};

/// A rigid body's state, world: centre of mass, orientation, velocity of the
/// centre of mass, angular velocity; mass and inertia about the centre of mass.
struct RigidBodyState {
  double mass = 0.0;                         ///< [kg]
  Matrix3d I_world = Matrix3d::Zero();       ///< [kg m^2] about the centre of mass, world axes
  Vector3d com = Vector3d::Zero();           ///< [m] world
  Quaterniond orientation = Quaterniond::Identity();  ///< body -> world
  Vector3d velocity = Vector3d::Zero();      ///< [m/s] of the centre of mass, world
  Vector3d omega = Vector3d::Zero();         ///< [rad/s] world
};

/// [kg m/s] linear and [kg m^2/s] angular momentum about the world origin of a rigid body.
Momentum body_momentum(const RigidBodyState& b);
/// [J]
double body_kinetic_energy(const RigidBodyState& b);
/// The body's twist at point p [m] (world): [omega; v_com + omega x (p - com)].
Vector6d body_twist_at(const RigidBodyState& b, const Vector3d& p);

/// G_t: the map from an impulse [moment about p; force] on a rigid body to the
/// jump of its twist at p, [d omega; d v_p] (6 x 6, symmetric positive definite).
Matrix6d body_inverse_inertia_at(const RigidBodyState& b, const Vector3d& p);
/// Applies the impulse [moment about p; force] (world) to the body at p.
void apply_body_impulse(RigidBodyState& b, const Vector3d& p, const Vector6d& impulse);

/// Lambda solving (G_r + G_t) Lambda = -dV (dV = V_ee - V_target at p): the
/// impulse on the end-effector link (the target gets -Lambda). Returns false
/// (Lambda NaN) if G_r + G_t is not positive definite.
bool weld_impulse(const Matrix6d& G_robot, const Matrix6d& G_target, const Vector6d& dV, Vector6d& Lambda);

/// The robot's side: G_r = J H^-1 J^T at the point `offset` of `frame` (ws.H
/// and ws.jac_frame are computed here at q). Allocates nothing after ws is built.
Matrix6d robot_inverse_inertia_at(const SpatialModel& m, const VecQ& q, int frame, const Vector3d& offset,
                                  SpatialWorkspace& ws);

/// What the weld did.
struct WeldResult {
  bool ok = false;                        ///< false: G_r + G_t not positive definite (v and target unchanged)
  Vector3d point = Vector3d::Zero();      ///< [m] p, the end-effector point, world
  Vector6d relative_twist = Vector6d::Zero();  ///< [rad/s; m/s] V_ee - V_target at p before
  Vector6d impulse = Vector6d::Zero();    ///< [N m s; N s] Lambda on the end-effector link at p (the target: -Lambda)
  double energy_before = 0.0;             ///< [J] robot + target
  double energy_after = 0.0;              ///< [J]
};

/// The weld impulse on a robot at (q, v) and a target: v and target updated in
/// place. The robot's end-effector frame point (frame, offset) is p. Uses ws
/// (a workspace of m) for H, J and the kinematics. Allocates nothing.
WeldResult weld(const SpatialModel& m, const VecQ& q, VecV& v, int frame, const Vector3d& offset,
                RigidBodyState& target, SpatialWorkspace& ws);

/// The run's grasp figures (RunSummary grasp_* fields), world frame.
struct GraspFigures {
  bool made = false;                      ///< welded at capture
  double time = 0.0;                      ///< [s] of the weld
  Vector3d relative_velocity = Vector3d::Zero();  ///< [m/s] v_ee - v_grasp just before (grasp point)
  Vector3d relative_omega = Vector3d::Zero();     ///< [rad/s] w_ee - w_grasp just before
  Vector3d linear_impulse = Vector3d::Zero();     ///< [N s] on the link
  Vector3d angular_impulse = Vector3d::Zero();    ///< [N m s] about the end-effector point, on the link
  double energy_lost = 0.0;               ///< [J]
  Vector3d base_velocity_before = Vector3d::Zero(), base_omega_before = Vector3d::Zero();  ///< [m/s], [rad/s]
  Vector3d base_velocity_after = Vector3d::Zero(), base_omega_after = Vector3d::Zero();
  double peak_force = 0.0;                ///< [N] |f| of the constraint wrench while welded
  double peak_torque = 0.0;               ///< [N m]
  bool lost = false;                      ///< the grasp failed (event grasp_lost)
  double lost_time = 0.0;                 ///< [s]
};

/// Adds a rigid body to body b's inertia: `com_b` [m] the body's centre of mass
/// in b's frame, `I_b` [kg m^2] its inertia about it in b's axes (parallel axis
/// theorem about the new centre of mass).
void attach_to_link(BodyInertia& link, double mass, const Vector3d& com_b, const Matrix3d& I_b);

}  // namespace capture::spatial
