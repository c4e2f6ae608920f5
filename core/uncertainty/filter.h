// the target filters (docs/uncertainty.md "Sensing and the Kalman
// filter"). Fixed-size Eigen throughout: nothing is allocated per predict or
// update. Times are absolute [s]; a filter holds its estimate at time(), the
// time of its last measurement (or of its prior), and extrapolates to any
// later time without changing itself.
//
// ---------------------------------------------------------------------------
// ConstantVelocityFilter<D>: a linear Kalman filter on the grasp point, state
// x = [p; v] (D = 2 planar, D = 3 URDF robots), n = 2 D.
//   Motion over tau = t' - t (free flight, white acceleration of spectral
//   density q [m^2/s^3] per axis):
//     x' = F x + w,  F = [I  tau I; 0  I],
//     Q = E[w w^T] = q [tau^3/3 I  tau^2/2 I; tau^2/2 I  tau I]
//   (the integral over [0, tau] of F(s) [0; I] q [0 I] F(s)^T ds).
//   Measurement z = H x + n, H = [I 0], n ~ N(0, sigma_p^2 I).
//   Update: S = H P H^T + R, K = P H^T S^-1, x += K (z - H x),
//   P = (I - K H) P (I - K H)^T + K R K^T (Joseph form: symmetric, PSD).
//   With q = 0 the filter is the recursive form of the batch weighted least
//   squares fit of x(t0) to the prior and all measurements (the test checks it).
//
// ---------------------------------------------------------------------------
// RigidBodyFilter: an extended, error-state Kalman filter on the target
// body's pose and twist, nominal state (c, v, R, omega): body origin [m],
// its velocity [m/s], body -> world rotation, angular velocity [rad/s],
// world frame. The grasp offset r_g (body frame) and the grasp orientation
// R_g (grasp -> body) are known. Error state (12):
//   dx = [dc; dv; dth; dw],  c = c^ + dc, v = v^ + dv, R = Exp(dth) R^,
//   omega = omega^ + dw  (dth: a world-frame rotation vector, left perturbation).
// Motion (core/spatial/target.h, closed form over tau):
//   c' = c + tau v,  v' = v,  R' = Exp(omega tau) R,  omega' = omega.
// Error propagation. Exp((w^ + dw) tau) = Exp(J_l(phi) tau dw) Exp(phi) to
// first order, phi = w^ tau, J_l the left Jacobian of SO(3),
//   J_l(phi) = I + (1 - cos a)/a^2 [phi]x + (a - sin a)/a^3 [phi]x^2,  a = |phi|.
// Then Exp(dth') = Exp(J_l tau dw) Exp(phi) Exp(dth) Exp(-phi)
//               = Exp(J_l tau dw) Exp(Exp(phi) dth), so to first order
//   dth' = R_tau dth + tau J_l(phi) dw,   R_tau = Exp(phi), and
//   F = [ I  tau I  0      0          ]
//       [ 0  I      0      0          ]
//       [ 0  0      R_tau  tau J_l    ]
//       [ 0  0      0      I          ].
// Process noise: white linear acceleration (q) on (dc, dv) and white angular
// acceleration (the same q, [rad^2/s^3]) on (dth, dw), each block
//   q [tau^3/3 I  tau^2/2 I; tau^2/2 I  tau I]
// (exact for the linear part; for the angular part it neglects the turn of the
// noise during tau, a term of order |omega| tau, documented).
// Measurement: the grasp point and the grasp frame's orientation,
//   z_p = c + R r_g + n_p,            n_p ~ N(0, sigma_p^2 I),
//   Z_R = Exp(n_R) R R_g,             n_R ~ N(0, sigma_R^2 I) (world rotation vector).
// Innovation y = [z_p - (c^ + R^ r_g); Log(Z_R (R^ R_g)^T)]. Linearised:
//   c + Exp(dth) R^ r_g = c^ + R^ r_g + dc + dth x (R^ r_g)
//     -> d z_p / d dth = -[R^ r_g]x,
//   Z_R (R^ R_g)^T = Exp(n_R) Exp(dth) -> Log = dth + n_R to first order,
//   H = [ I  0  -[R^ r_g]x  0 ]
//       [ 0  0   I          0 ],   R_meas = diag(sigma_p^2 I, sigma_R^2 I).
// Update: the Kalman update of dx (Joseph form), then injection
// c^ += dc, v^ += dv, R^ = Exp(dth) R^, omega^ += dw (the reset Jacobian
// I - [dth/2]x is second order in the error and is left out).
#pragma once

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace capture {

template <int D>
class ConstantVelocityFilter {
 public:
  static constexpr int kN = 2 * D;
  using VecD = Eigen::Matrix<double, D, 1>;
  using State = Eigen::Matrix<double, kN, 1>;
  using Cov = Eigen::Matrix<double, kN, kN>;

  /// Prior at t0: mean (p0, v0), covariance diag(sigma_p^2 I, sigma_v^2 I); q [m^2/s^3] process noise.
  void init(double t0, const VecD& p0, const VecD& v0, double sigma_p, double sigma_v, double q);
  /// Time update to t >= time().
  void predict(double t);
  /// Measurement update at time() with a position measurement z [m] of per-axis sigma [m].
  void update(const VecD& z, double sigma);

  double time() const { return t_; }
  const State& mean() const { return x_; }
  const Cov& covariance() const { return P_; }
  /// [m] the estimate extrapolated to t (no change to the filter).
  VecD position(double t) const { return x_.template head<D>() + (t - t_) * x_.template tail<D>(); }
  VecD velocity() const { return x_.template tail<D>(); }

 private:
  double t_ = 0.0, q_ = 0.0;
  State x_ = State::Zero();
  Cov P_ = Cov::Identity();
};

/// The target body's nominal state (world frame).
struct RigidBodyState {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();          ///< [m] body origin
  Eigen::Vector3d v = Eigen::Vector3d::Zero();          ///< [m/s]
  Eigen::Quaterniond R = Eigen::Quaterniond::Identity();  ///< body -> world, unit
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();      ///< [rad/s]
};

/// Exp: a rotation vector [rad] -> unit quaternion.
Eigen::Quaterniond exp_rotation(const Eigen::Vector3d& phi);
/// J_l(phi), the left Jacobian of SO(3) (series below 1e-4 rad).
Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi);
/// The error state truth - estimate: [c - c^; v - v^; Log(R R^^T); omega - omega^].
Eigen::Matrix<double, 12, 1> rigid_body_error(const RigidBodyState& truth, const RigidBodyState& est);

class RigidBodyFilter {
 public:
  using Err = Eigen::Matrix<double, 12, 1>;
  using Cov = Eigen::Matrix<double, 12, 12>;

  /// Prior at t0: the nominal mean, covariance diag(sp^2, sv^2, sR^2, sw^2) (each times I3);
  /// r_g [m] grasp point (body frame), R_g grasp -> body; q process noise.
  void init(double t0, const RigidBodyState& mean, const Eigen::Vector3d& r_g, const Eigen::Quaterniond& R_g,
            double sigma_p, double sigma_v, double sigma_R, double sigma_w, double q);
  void predict(double t);
  /// At time(): z_p [m] the grasp point, Z_R the grasp frame (grasp -> world), sigmas per axis [m], [rad].
  void update(const Eigen::Vector3d& z_p, const Eigen::Quaterniond& Z_R, double sigma_p, double sigma_R);

  double time() const { return t_; }
  const RigidBodyState& mean() const { return x_; }
  const Cov& covariance() const { return P_; }
  /// The nominal state extrapolated to t (no change to the filter).
  RigidBodyState predicted(double t) const;
  const Eigen::Vector3d& grasp_offset() const { return r_g_; }
  const Eigen::Quaterniond& grasp_rotation() const { return R_g_; }

 private:
  double t_ = 0.0, q_ = 0.0;
  RigidBodyState x_;
  Cov P_ = Cov::Identity();
  Eigen::Vector3d r_g_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond R_g_ = Eigen::Quaterniond::Identity();
};

extern template class ConstantVelocityFilter<2>;
extern template class ConstantVelocityFilter<3>;

}  // namespace capture
