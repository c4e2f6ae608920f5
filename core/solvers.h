// Acceleration-level inverse kinematics on the Generalized Jacobian, written
// once for both engines: a task of k rows and a reaction of r
// moment rows (plus force rows for WEIGHTED), n joints.
//   LS       qdd = J*+ (xdd - b)                               (paper Eq. 2, zero null-space term)
//   LSE      min |T - T_des|^2 s.t. J* qdd + b = xdd           (paper Eq. 6, closed form)
//   LSEI     LSE with qdd_lo <= qdd <= qdd_hi                  (paper Eq. 7)
//   WEIGHTED min |[w_T (T - T_des); w_F F]|^2 s.t. the task    (paper's extension)
// T = R_moment qdd + r_moment is the reaction moment on the base about its
// centre of mass [N m] (the selected axes, world); F = R_force qdd + r_force
// the reaction force [N] (world). The planar engine has k = 2, r = 1 and two
// force rows; the spatial engine k in {2, 3, 6}, r in {1, 3}, three force rows.
//
// Singularity policy (docs/solvers.md): the pseudoinverses of J* and of
// R (I - J*+ J*) are exact until their smallest (structural) singular value
// falls below a threshold, then damped with lambda^2 = (1 - (s/eps)^2) lambda_max^2
// (Nakamura-Hanafusa). The solver reports when damping is active. For tasks
// that mix rotation and position rows (POSE), the thresholds see the task
// rows scaled by IkProblem::task_row_scale (rotation rows times a length
// scale [m]), so that sigma is in metres for every row; the undamped solution
// does not depend on the scale.
//
// Reaction step: one row by the closed form on G = R (I - J*+ J*); two or
// more rows by an SVD of R N, N an orthonormal basis of null(J*) from a QR of
// J*^T (an SVD of G when J* is damped), so the conditioning of R P enters the
// residual reaction once. WEIGHTED stacks only the blocks with a non-zero
// weight (both zero: LS).
//
// Free functions; nothing allocates (fixed-capacity Eigen storage).
#pragma once

#include <Eigen/Core>
#include <limits>

namespace capture {

inline constexpr int kMaxIkJoints = 64;   ///< n: joints one solve handles (planar <= 12, spatial <= 64)
inline constexpr int kMaxTaskRows = 6;    ///< k
inline constexpr int kMaxMomentRows = 3;  ///< r
inline constexpr int kMaxForceRows = 3;
inline constexpr int kMaxIkRows = kMaxTaskRows + kMaxMomentRows + kMaxForceRows;  ///< 12
/// [-] SolverOptions::reaction_acceleration_ratio acts while sigma(R P) / |R| is
/// below this multiple of reaction_sigma_threshold: inside the damped region
/// and in a band as wide above it, where the undamped gain 1 / sigma from the
/// residual reaction to the null-space acceleration is largest (docs/solvers.md).
inline constexpr double kReactionBoundBand = 2.0;

/// Joint-space vector of a solve (n).
using IkVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxIkJoints, 1>;
/// Row-space vector (k, r or f; at most kMaxIkRows).
using IkRowVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxIkRows, 1>;
/// Rows x n matrix (task Jacobian, reaction maps, stacked constraints).
using IkMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkRows, kMaxIkJoints>;

/// Joint limits of one joint; infinite where not given. Units: [rad] or [m]
/// (prismatic), per second, per second squared.
struct JointLimits {
  double q_min = -std::numeric_limits<double>::infinity();
  double q_max = std::numeric_limits<double>::infinity();
  double qd_max = std::numeric_limits<double>::infinity();    ///< symmetric bound on |qd|
  double qdd_min = -std::numeric_limits<double>::infinity();
  double qdd_max = std::numeric_limits<double>::infinity();
  /// [s] Braking horizon of the position limits, 0: none (one control period
  /// only, the planar engine). > 0: the velocity toward a limit after the step
  /// is at most the remaining distance / braking_time, so the joint can
  /// always stop before it (decelerating at most qd_max / braking_time).
  double braking_time = 0.0;
};

/// What one solve sees, filled by an engine (core/planar/ik.h, core/spatial/jacobian.h).
struct IkProblem {
  int n = 0;           ///< joints
  IkMat J;             ///< k x n generalized Jacobian: xdd_task = J qdd + b
  IkRowVec b;          ///< k
  IkMat R_moment;      ///< r x n: T = R_moment qdd + r_moment [N m], selected axes
  IkRowVec r_moment;   ///< r
  IkMat R_force;       ///< f x n: F = R_force qdd + r_force [N] (WEIGHTED only; f = 0 allowed)
  IkRowVec r_force;    ///< f
  /// k: the thresholds see diag(task_row_scale) J (1 for position rows, the
  /// length scale [m] for rotation rows). Empty: all ones.
  IkRowVec task_row_scale;
  int k() const { return static_cast<int>(J.rows()); }
  int r() const { return static_cast<int>(R_moment.rows()); }
};

enum class SolverKind { kLS, kLSE, kLSEI, kWeighted };

const char* to_string(SolverKind k);

/// Attitude recovery (planar engine; URDF robots: core/uncertainty/recovery3d.h):
/// the solver drives the reaction torque to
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
  double torque_weight = 1.0;  ///< WEIGHTED: weight of the moment rows [1/(N m)]
  double force_weight = 1.0;   ///< WEIGHTED: weight of the force rows [1/N]
  /// Smallest singular value of the (row-scaled) J* [m] (per rad of joint
  /// motion) below which J*+ is damped, and the damping at a singular J*.
  double task_sigma_threshold = 0.02;
  double task_damping = 0.02;
  /// Same for R P = R (I - J*+ J*), relative to |R| (Frobenius).
  double reaction_sigma_threshold = 0.1;
  double reaction_damping = 0.1;
  /// [-] Near an algorithmic singularity (sigma(R P) < kReactionBoundBand
  /// reaction_sigma_threshold |R|) the null-space step qdd - qdd_LS is scaled
  /// down to at most reaction_acceleration_ratio |qdd_LS|: a blend toward LS
  /// along which the reaction does not rise (docs/solvers.md). 0: off (the
  /// planar engine's default; URDF robots: 1). LSE and LSEI without a reaction
  /// target (attitude recovery off).
  double reaction_acceleration_ratio = 0.0;
  /// [m] POSE tasks: the rotation rows enter the thresholds times this length
  /// (a rotation of 1 rad counts as a displacement of length_scale metres).
  double length_scale = 1.0;
  /// Attitude recovery (docs/solvers.md): off unless enabled. URDF robots: the 3-D law
  /// (core/uncertainty/recovery3d.h).
  AttitudeRecovery recovery;
};

struct SolverReport {
  bool task_damped = false;       ///< J*+ damped (kinematic singularity)
  bool reaction_damped = false;   ///< (R P)+ damped (algorithmic singularity)
  bool bounds_active = false;     ///< LSEI: a bound changed the LSE solution
  bool acceleration_bounded = false;  ///< LSE, LSEI: the null-space step was scaled to reaction_acceleration_ratio |qdd_LS|
  bool reaction_raised = false;   ///< LSEI: bounds forbid T = T_des (0 by default); T is the closest feasible
  double task_sigma = 0.0;        ///< smallest singular value of the row-scaled J* [m]
  double reaction_sigma = 0.0;    ///< smallest structural singular value of R P
  double reaction_sigma_relative = 0.0;  ///< reaction_sigma / |R|
  int infeasible_joint = -1;      ///< LSEI: joint whose bounds cross (lo > hi), else -1
};

enum class SolveStatus {
  kOk,
  kBoundsInconsistent,  ///< LSEI: some qdd_lo > qdd_hi
  kTaskInfeasible,      ///< LSEI: no qdd within the bounds meets the task
};

/// Solves for qdd (dim p.n).
/// xdd_des: desired task acceleration (k rows, the task's units, world).
/// qdd_lo, qdd_hi: LSEI bounds (dim n), ignored by the other solvers.
/// T_des: desired reaction moment (r rows) [N m], nullptr = 0 (reactionless,
/// bit for bit the T_des-free solution). LSE: min |T - T_des|^2 s.t. the task;
/// LSEI: the same within the bounds, else the feasible T closest to T_des
/// along the segment from T_des to a feasible T (exact for r = 1); WEIGHTED:
/// moment rows target T_des, force rows 0; LS: ignored.
SolveStatus solve_ik(const SolverOptions& opt, const IkProblem& p, const IkRowVec& xdd_des, const IkVec& qdd_lo,
                     const IkVec& qdd_hi, IkVec& qdd, SolverReport& report, const IkRowVec* T_des = nullptr);

/// One joint's acceleration bounds for the next step of length h [s]: qdd
/// within [qdd_min, qdd_max], qd + h qdd within +-qd_max, q + h qd + h^2 qdd / 2
/// within [q_min, q_max]; with limits.braking_time T_b > 0 also
/// qd1 <= (q_max - q1) / T_b and qd1 >= (q_min - q1) / T_b at q1 = q + h qd + h^2 qdd / 2,
/// qd1 = qd + h qdd (docs/solvers.md "LSEI").
void acceleration_bounds(const JointLimits& limits, double q, double qd, double h, double& lo, double& hi);

/// min 1/2 |x|^2 s.t. A x = b, lo <= x <= hi, by a semismooth Newton method on
/// the dual (x = clamp(A^T y)). A: m x n (m <= kMaxIkRows). Exact on
/// convergence (finite for this piecewise-linear problem). Returns false if
/// the set is empty (the dual diverges) or the iteration limit is hit.
bool min_norm_in_box(const IkMat& A, const IkRowVec& b, const IkVec& lo, const IkVec& hi, IkVec& x);

/// Least number of joints a solver needs for k task rows and r reaction
/// rows: LS k, LSE and LSEI k + r (exact reactionless motion; necessary, not
/// sufficient: the reaction rows restricted to the task null space must keep
/// rank r), WEIGHTED k + 1 (it minimises, it does not zero).
int min_joints(SolverKind kind, int k, int r);

}  // namespace capture
