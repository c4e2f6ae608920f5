// Acceleration-level inverse kinematics on the Generalized Jacobian:
//   LS       qdd = J*+ (xdd - b)                            (paper Eq. 2, zero null-space term)
//   LSE      min |T|^2 s.t. J* qdd + b = xdd                (paper Eq. 6, closed form)
//   LSEI     LSE with qdd_lo <= qdd <= qdd_hi               (paper Eq. 7)
//   WEIGHTED min |W [T; Fx; Fy]|^2 s.t. J* qdd + b = xdd    (paper's extension)
// T = M qdd + n is the reaction torque on the base about its CoM [N m];
// here M = ws.R_map.row(0), n = ws.r_bias[0] (see generalized_jacobian).
//
// Singularity policy (docs/solvers.md): the pseudoinverses of J* and of
// R (I - J*+ J*) are exact until their smallest (structural) singular value
// falls below a threshold, then damped with lambda^2 = (1 - (s/eps)^2) lambda_max^2
// (Nakamura-Hanafusa). The solver reports when damping is active.
#pragma once

#include "core/planar/workspace.h"

namespace capture {

enum class SolverKind { kLS, kLSE, kLSEI, kWeighted };

const char* to_string(SolverKind k);

/// Attitude recovery: the solver drives the reaction torque to
///   T_d = -I_b (k_omega omega_b + k_theta (theta_b - theta_ref)),  |T_d| <= max_torque,
/// instead of zero, so that the base attitude obeys
/// theta'' + k_omega theta' + k_theta theta = 0 while the task stays exact
/// (critically damped when k_omega^2 = 4 k_theta, as the defaults are).
/// Defaults: w = 2 rad/s, k_theta = w^2, k_omega = 2 w (docs/solvers.md).
struct AttitudeRecovery {
  bool enabled = false;
  double k_omega = 4.0;     ///< [1/s]
  double k_theta = 4.0;     ///< [1/s^2]
  double max_torque = 1.0;  ///< [N m] saturation of |T_d|
};

/// The desired reaction torque [N m] of the recovery law for base inertia
/// I_b [kg m^2], base rate omega_b [rad/s] and attitude error theta_err =
/// theta_b - theta_ref [rad]; saturated at max_torque (saturated reports it).
double recovery_torque(const AttitudeRecovery& rec, double I_b, double omega_b, double theta_err, bool& saturated);

struct SolverOptions {
  SolverKind kind = SolverKind::kLSE;
  double torque_weight = 1.0;  ///< WEIGHTED: weight of T [1/(N m)]
  double force_weight = 1.0;   ///< WEIGHTED: weight of Fx and Fy [1/N]
  /// Smallest singular value of J* [m] (per rad of joint motion) below which
  /// J*+ is damped, and the damping at a singular J*.
  double task_sigma_threshold = 0.02;
  double task_damping = 0.02;
  /// Same for R P = R (I - J*+ J*), relative to |R| (Frobenius).
  double reaction_sigma_threshold = 0.1;
  double reaction_damping = 0.1;
  /// Attitude recovery (issue 13 item 6, docs/solvers.md): off unless enabled.
  AttitudeRecovery recovery;
};

/// Least number of links a solver needs for the 2-D position task.
int min_links(SolverKind k);

struct SolverReport {
  bool task_damped = false;       ///< J*+ damped (kinematic singularity)
  bool reaction_damped = false;   ///< (R P)+ damped (algorithmic singularity)
  bool bounds_active = false;     ///< LSEI: a bound changed the LSE solution
  bool reaction_raised = false;   ///< LSEI: bounds forbid T = T_des (0 by default); T is the closest feasible
  double task_sigma = 0.0;        ///< smallest singular value of J* [m]
  double reaction_sigma = 0.0;    ///< smallest structural singular value of R P
  double reaction_sigma_relative = 0.0;  ///< reaction_sigma / |R|
  int infeasible_joint = -1;      ///< LSEI: joint whose bounds cross (lo > hi), else -1
};

enum class SolveStatus {
  kOk,
  kBoundsInconsistent,  ///< LSEI: some qdd_lo > qdd_hi
  kTaskInfeasible,      ///< LSEI: no qdd within the bounds meets the task
};

/// Solves for qdd (dim n). Requires generalized_jacobian(model, ws).
/// xdd_des: desired end-effector acceleration [m/s^2], world.
/// qdd_lo, qdd_hi: LSEI bounds (dim n), ignored by the other solvers.
/// T_des: desired reaction torque [N m] (attitude recovery), 0 = reactionless
/// (bit for bit the T_des-free solution). LSE: min |T - T_des|^2 s.t. the
/// task; LSEI: the same within the bounds (else the feasible T closest to
/// T_des); WEIGHTED: torque row target T_des, force rows 0; LS: ignored.
SolveStatus solve_ik(const SolverOptions& opt, const Workspace& ws, const Vector2d& xdd_des,
                     const VecX& qdd_lo, const VecX& qdd_hi, VecX& qdd, SolverReport& report,
                     double T_des = 0.0);

/// Acceleration bounds for the next step of length h [s] from the joint
/// limits: qdd within [qdd_min, qdd_max], qd + h qdd within +-qd_max,
/// q + h qd + h^2 qdd / 2 within [q_min, q_max]. q, qd: dim n.
void acceleration_bounds(const Model& model, const VecX& q, const VecX& qd, double h, VecX& lo,
                         VecX& hi);

/// min 1/2 |x|^2 s.t. A x = b, lo <= x <= hi, by a semismooth Newton method on
/// the dual (x = clamp(A^T y)). A: m x n (m <= 5). Exact on convergence
/// (finite for this piecewise-linear problem). Returns false if the set is
/// empty (the dual diverges) or the iteration limit is hit.
bool min_norm_in_box(const MatRX& A, const VecR& b, const VecX& lo, const VecX& hi, VecX& x);

}  // namespace capture
