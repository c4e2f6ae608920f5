// Spatial free-floating dynamics (Featherstone's spatial vector algebra):
// composite-rigid-body H(q), recursive Newton-Euler c(q, v), forward and
// free-floating inverse dynamics, momentum, energy and the reaction wrench
// the arm puts on the base. One generic algorithm for any tree of up to
// kMaxJoints moving joints. Coordinates: core/spatial/model.h.
//
// Free functions on a constant model and a mutable workspace; after the
// workspace is built, none of them allocates.
#pragma once

#include <Eigen/Cholesky>
#include <array>

#include "core/spatial/model.h"

namespace capture::spatial {

/// Mutable scratch of the algorithms, sized for a model once.
struct SpatialWorkspace {
  explicit SpatialWorkspace(const SpatialModel& m);
  // forward_kinematics: body frames in the world.
  std::vector<Placement> X_world;   ///< body i frame -> world (size n + 1), absolute world positions
  /// [m] body i frame origin from the base origin p_b = X_world[0].p, world
  /// axes (X_world[i].p - p_b, accumulated without forming the difference).
  std::vector<Vector3d> p_rel;
  // The spatial quantities below are Plücker coordinates with world axes about
  // the base origin p_b at the instant of evaluation (a fixed point of space),
  // never about the world origin: nothing in them depends on a translation.
  // velocities (after forward_kinematics with v): spatial velocity per body.
  std::vector<Vector6d> v_body;     ///< [omega; velocity of the body point at p_b]
  // results
  MatV H;                           ///< nv x nv joint-space inertia
  VecV c;                           ///< nv bias (Coriolis, centrifugal, gyroscopic)
  VecV vdot;                        ///< nv accelerations from forward_dynamics
  VecV tau;                         ///< n joint forces from inverse_dynamics_free_floating
  // internal scratch (algorithms may add members; none resized in the step loop)
  std::vector<Matrix6d> Ic;         ///< composite inertias, world
  std::vector<Vector6d> a_body, f_body, S;  ///< per body, world Plücker
  // a_body: spatial acceleration (world Plücker, as v_body) of the last rnea /
  // bias_forces pass; f_body: the wrench joint i transmits from the parent
  // into body i ([moment about p_b; force], world axes; f_body[0]: into the
  // base from outside, zero when the dynamics hold); S: joint i's motion axis.
  std::vector<Matrix6d> I_world;    ///< body spatial inertia, world axes, about p_b
  Matrix6d S_base;                  ///< base columns: spatial base velocity = S_base v.head<6>() ([0 I; I 0])
  Eigen::LLT<MatV> llt;
  VecV rhs;
  // generalized_jacobian (core/spatial/jacobian.h) scratch
  Mat6V jac_frame;   ///< 6 x nv frame Jacobian of the end-effector point
  Mat6V jac_base;    ///< 6 x n: H_bb^-1 H_bm
  Mat6V jac_star;    ///< 6 x n: [angular; point] rows of J* before the task selects them
  /// nv: J^T W of generalized_jacobian's end-effector wrench W (the external generalized force, when given).
  VecV gen_ext;
  /// Reuse: which results above still hold for the inputs in
  /// `memo`. A closed-loop stage calls generalized_jacobian,
  /// inverse_dynamics_free_floating and forward_dynamics at the same (q, v):
  /// the position, velocity, CRBA and bias passes run once and the later
  /// calls reuse them (bitwise the same numbers: the passes are deterministic).
  /// The key is the model's address and q, v compared bit for bit; every
  /// function that overwrites a part clears its flag. A caller that changes
  /// the model in place, or writes into these members, calls memo.clear().
  struct Memo {
    const SpatialModel* model = nullptr;
    VecQ q;               ///< key of `position` and `mass`
    VecV v;               ///< key of `velocity` and `bias`
    bool position = false;  ///< X_world, p_rel, S, S_base, I_world at q
    bool velocity = false;  ///< v_body at (q, v)
    bool mass = false;      ///< H (and Ic) at q
    bool bias = false;      ///< c, a_body and f_body at (q, v) with vdot = 0
    bool hbb = false;       ///< hbb factors H's base block at q
    void clear() { position = velocity = mass = bias = hbb = false; }
  } memo;
  /// H_bb = L L^T, the base block's Cholesky factor (generalized_jacobian,
  /// inverse_dynamics_free_floating; base_block_factor).
  struct BaseBlockFactor {
    Matrix6d L = Matrix6d::Zero();          ///< lower triangle
    Vector6d inv_diag = Vector6d::Zero();   ///< 1 / L(i, i)
    Matrix6d inv = Matrix6d::Zero();        ///< H_bb^-1 = L^-T L^-1 (for the 6 x n products)
    bool ok = false;                        ///< H_bb was positive definite
    /// Factors the lower triangle of A; false if a pivot is not positive.
    bool compute(const Matrix6d& A);
    /// x := H_bb^-1 x (forward, then back substitution).
    void solve_in_place(Vector6d& x) const;
  } hbb;
  /// Forward dynamics' factor H = L^T L, stored as L^T (upper triangle) in the tree's sparsity (no fill-in).
  MatV L;
};

/// The Cholesky factor of H(q)'s 6 x 6 base block (runs mass_matrix; kept for
/// the same q), in plain loops on fixed storage: nullptr if H_bb is not
/// positive definite (a massless base, a model error).
const SpatialWorkspace::BaseBlockFactor* base_block_factor(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws);

/// [a]x: the cross-product matrix, skew(a) b = a x b.
Matrix3d skew(const Vector3d& a);

/// Body placements X_world (and, with v, the body velocities v_body).
void forward_kinematics(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws);
void forward_kinematics(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// ws.H = H(q) (composite-rigid-body algorithm).
void mass_matrix(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws);
/// ws.c = c(q, v) (recursive Newton-Euler with vdot = 0).
void bias_forces(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// forward_kinematics(m, q, v), mass_matrix and bias_forces with one position
/// pass: ws.H = H(q), ws.c = c(q, v), and ws.a_body the body accelerations at
/// vdot = 0 (the bias accelerations, dJ/dt v of each body, world Plücker).
void mass_matrix_and_bias(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// Full recursive Newton-Euler: gen = H(q) vdot + c(q, v) (nv), independently
/// of the CRBA. Leaves ws.a_body (body accelerations) and ws.f_body (joint
/// wrenches) for that vdot.
void rnea(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot, SpatialWorkspace& ws, VecV& gen);
/// ws.vdot solving H vdot + c = [0; 0; tau] (no force on the base). tau: n.
/// With gen_ext (nv, the generalized force J^T W of external wrenches W on the
/// bodies), H vdot + c = [0; tau] + gen_ext.
/// H is factored in the tree's sparsity (H = L^T L, ws.L holds L^T); only if that
/// fails does Eigen's dense ws.llt judge. If H is not positive definite (a
/// massless body on a moving joint, a model error), ws.llt.info() !=
/// Eigen::Success and ws.vdot is NaN.
void forward_dynamics(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& tau, SpatialWorkspace& ws,
                      const VecV* gen_ext = nullptr);
/// Free-floating inverse dynamics: given joint accelerations qdd (n), the base
/// acceleration that keeps the base wrench zero and the joint forces that
/// produce them: fills ws.vdot (nv) and ws.tau (n). With gen_ext (nv, J^T W of
/// external wrenches W on the bodies) they solve H vdot + c = [0; tau] + gen_ext:
///   base rows   H_bb a_b + H_bm qdd + c_b - gen_ext_b = 0,
///   joint rows  tau = H_mb a_b + H_mm qdd + c_m - gen_ext_m.
/// gen_ext may be &ws.gen_ext (it is read, never written here).
void inverse_dynamics_free_floating(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& qdd,
                                    SpatialWorkspace& ws, const VecV* gen_ext = nullptr);

/// [1/s] The fastest decay rate of the joint losses at q: the largest
/// eigenvalue of M^-1 C, with M the joint-space inertia seen with the base
/// free (H_mm - H_mb H_bb^-1 H_bm, n x n) and C = diag(damping_i + friction_i
/// / friction_smoothing_velocity) the losses' slope at rest. Explicit RK4 on
/// qd' = -rate qd is stable for dt * rate < 2.78; 0 without losses. Allocates
/// (a set-up check, not for the step loop).
double joint_loss_rate(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws);

struct Momentum {
  Vector3d linear = Vector3d::Zero();   ///< [kg m/s] world
  Vector3d angular = Vector3d::Zero();  ///< [kg m^2/s] about the world origin, world (about p_b + p_b x linear)
};
Momentum momentum(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// The same linear momentum, angular momentum about the system centre of mass
/// [kg m^2/s] (world axes): conserved in free flight like momentum().angular,
/// but free of the p_b x P term, so its round-off does not grow with the
/// distance from the world origin (the one to watch for drift in orbit).
Momentum momentum_about_com(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// [J]
double kinetic_energy(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws);
/// [m] centre of mass of the whole system, world.
Vector3d system_com(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws);

/// The wrench the arm puts on the base, from the accelerations integrated:
/// force F = m_b a_com [N] and moment T = I_W alpha + omega x I_W omega [N m]
/// about the base's centre of mass, both world frame.
struct Wrench {
  Vector3d force = Vector3d::Zero();
  Vector3d moment = Vector3d::Zero();
};
Wrench base_reaction(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot);

/// A point rigidly attached to a frame: position, velocity (and, with vdot,
/// classical acceleration), world. Needs forward_kinematics(m, q, v, ws).
struct PointState {
  Vector3d position = Vector3d::Zero();      ///< [m]
  Vector3d velocity = Vector3d::Zero();      ///< [m/s]
  Vector3d acceleration = Vector3d::Zero();  ///< [m/s^2] (frame_point_acceleration only)
};
PointState frame_point(const SpatialModel& m, const SpatialWorkspace& ws, int frame, const Vector3d& offset_frame);
/// Jacobian of a frame point (6 x nv): [omega_body; velocity of the point] =
/// J v, world. Needs forward_kinematics(m, q, ws) (positions only). Its bias,
/// dJ/dt v, is frame_point_acceleration at vdot = 0.
void frame_jacobian(const SpatialModel& m, const SpatialWorkspace& ws, int frame, const Vector3d& offset_frame,
                    Mat6V& J);
/// frame_point plus the classical acceleration of the point for the
/// accelerations vdot (runs forward_kinematics(m, q, v) and the acceleration
/// pass itself; overwrites ws.a_body and ws.f_body).
PointState frame_point_acceleration(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot,
                                    SpatialWorkspace& ws, int frame, const Vector3d& offset_frame);

/// q_out = q (+) h v: base position + h v_base, quaternion by the exponential
/// map of h omega_world (left multiplication, stays unit to round-off), joints
/// + h qd. Renormalises the quaternion; never flips its sign (sign continuity is the simulator's).
void integrate_config(const SpatialModel& m, const VecQ& q, const VecV& v, double h, VecQ& q_out);
/// dq/dt for RK4 on the 7 + n configuration: quaternion rate 1/2 (0, omega_world) (x) quat.
void config_rate(const SpatialModel& m, const VecQ& q, const VecV& v, VecQ& qdot);

}  // namespace capture::spatial
