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

struct RigidBodyState;

enum class GraspModel {
  kNone,       ///< no contact: the run ends after the hold (the default)
  kRigid,      ///< an impulsive weld at capture, then one body of the tree
  kCompliant,  ///< a six-axis spring-damper engaged at capture, the target a free body under it
};
const char* to_string(GraspModel g);

/// The grasp's options (capture.grasp_model and its fields).
struct GraspOptions {
  GraspModel model = GraspModel::kNone;
  double post_contact_damping = 1.0;  ///< [1/s] k_d of a_ee_rel = -k_d v_ee_rel after contact
  double max_force = kInf;            ///< [N] on |f| of the constraint wrench at the grasp point
  double max_torque = kInf;           ///< [N m] on |moment about the grasp point|
  // COMPLIANT: per grasp-frame axis (capture.compliance).
  Vector3d stiffness = Vector3d::Zero();          ///< [N/m]
  Vector3d damping = Vector3d::Zero();            ///< [N s/m]
  Vector3d angular_stiffness = Vector3d::Zero();  ///< [N m/rad]
  Vector3d angular_damping = Vector3d::Zero();    ///< [N m s/rad]
};

// COMPLIANT: a six-axis spring-damper engaged at capture, at rest at the relative pose of engagement.
// The rest frame g* is fixed in the target's body: at engagement its origin is the end-effector point
// p_e and its axes the grasp frame's. With R_g* its axes (world) and, in grasp-frame components,
//   e   = R_g*^T (p_e - p_g*)                 [m]    position error
//   phi = R_g*^T 2 Log(R_ee R_g*^T)            [rad]  rotation error (= 2 Log(R_g*^T R_ee))
//   U   = 1/2 e^T K e + 1/2 phi^T K_r phi      [J]    the spring's energy (K, K_r diagonal)
// the exact conservative wrench on the target is the force F = R_g* K e applied at p_e (the target's
// material point there) and the moment R_g* J_l^-T(phi) K_r phi (J_l the rotation's left Jacobian,
// phi_dot = J_l^-1 R_g*^T (w_ee - w_target)); the dampers add R_g* D R_g*^T v_rel at p_e (v_rel: the
// end-effector point against the target's material point) and R_g* D_r R_g*^T (w_ee - w_target). The
// end-effector link gets the opposite wrench at the same point: momentum is conserved, and
// kinetic + U + damper loss - actuator work is constant.

/// A free rigid body's state for RK4: centre of mass, its velocity, orientation, body-frame rate.
struct FreeBodyState {
  Vector3d com = Vector3d::Zero();                          ///< [m] world
  Vector3d velocity = Vector3d::Zero();                     ///< [m/s] world
  Eigen::Vector4d quat_wxyz = Eigen::Vector4d(1, 0, 0, 0);  ///< body -> world (stages: not normalised)
  Vector3d omega_body = Vector3d::Zero();                   ///< [rad/s] body frame
  double actuator_work = 0.0;                               ///< [J] integral of tau . qd since engagement
  double damper_loss = 0.0;                                 ///< [J] integral of the dampers' power
};

/// The spring-damper's wrench on the target (world): force at p_e, moment; and its energy figures.
struct SpringWrench {
  Vector3d force = Vector3d::Zero();   ///< [N] on the target at the end-effector point p_e
  Vector3d moment = Vector3d::Zero();  ///< [N m] on the target (a couple)
  double potential = 0.0;              ///< [J] U
  double damper_power = 0.0;           ///< [W] >= 0
};

/// The rest frame in the target body (set at engagement): origin r_rest [m] from the centre of mass and
/// axes R_rest, body frame.
struct SpringRest {
  Vector3d r_body = Vector3d::Zero();
  Matrix3d R_body = Matrix3d::Identity();    ///< the grasp frame's axes in the body: the stiffness axes
  Matrix3d R_rel0 = Matrix3d::Identity();    ///< R_grasp^T R_ee at engagement: the rotation at rest
};

/// The wrench at (end-effector point p_e, axes R_ee, twist w_ee, v_ee at p_e) against a body state.
SpringWrench spring_wrench(const GraspOptions& g, const SpringRest& rest, const RigidBodyState& body,
                           const Vector3d& p_e, const Matrix3d& R_ee, const Vector3d& v_e, const Vector3d& w_e);
/// J_l^-1(phi): phi_dot = J_l^-1 omega for R = exp([phi]), R' = [omega] R.
Matrix3d left_jacobian_inverse(const Vector3d& phi);
/// The rigid body of a free body state (mass and inertia about the centre of mass in the body frame given).
RigidBodyState rigid_body(const FreeBodyState& s, double mass, const Matrix3d& I_body);
/// d/dt of a free body under the force F at point p and the moment N (world).
void free_body_rate(const FreeBodyState& s, double mass, const Matrix3d& I_body, const Matrix3d& I_body_inv,
                    const Vector3d& F, const Vector3d& p, const Vector3d& N, FreeBodyState& rate);
/// y + h r (an RK4 stage or step).
FreeBodyState axpy(const FreeBodyState& y, double h, const FreeBodyState& r);
/// [rad/s] the fastest rates RK4 meets in the spring-damper: sqrt(lambda_max(L^T K L)) and lambda_max(L^T D L),
/// G = L L^T = G_robot + G_target (6 x 6, [moment; force] -> [omega; v]); K, D the world 6 x 6 blocks
/// diag(R K_r R^T, R K R^T). which: 0 all, 1 linear blocks only, 2 angular only. Allocates nothing.
void spring_rates(const GraspOptions& g, const Matrix3d& R_grasp, const Matrix6d& G, int which, double& omega_max,
                  double& damping_rate);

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
  // COMPLIANT
  double actuator_work = 0.0;             ///< [J] integral of tau . qd from engagement to the release or the end
  double damper_loss = 0.0;               ///< [J] the dampers' dissipation over the same time
  double energy0 = 0.0;                   ///< [J] kinetic (robot + target) + spring energy at engagement
};

/// Adds a rigid body to body b's inertia: `com_b` [m] the body's centre of mass
/// in b's frame, `I_b` [kg m^2] its inertia about it in b's axes (parallel axis
/// theorem about the new centre of mass).
void attach_to_link(BodyInertia& link, double mass, const Vector3d& com_b, const Matrix3d& I_b);

}  // namespace capture::spatial
