#include "core/uncertainty/filter.h"

#include <cmath>

#include "core/spatial/jacobian.h"  // orientation_error: 2 Log(q_a q_b^-1)

namespace capture {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

/// The white-acceleration noise blocks over tau: q tau^3/3, q tau^2/2, q tau.
struct NoiseBlocks {
  double pp, pv, vv;
};
NoiseBlocks white_acceleration(double q, double tau) {
  return {q * tau * tau * tau / 3.0, q * tau * tau / 2.0, q * tau};
}

}  // namespace

template <int D>
void ConstantVelocityFilter<D>::init(double t0, const VecD& p0, const VecD& v0, double sigma_p, double sigma_v,
                                     double q) {
  t_ = t0;
  q_ = q;
  x_.template head<D>() = p0;
  x_.template tail<D>() = v0;
  P_.setZero();
  P_.template topLeftCorner<D, D>().diagonal().setConstant(sigma_p * sigma_p);
  P_.template bottomRightCorner<D, D>().diagonal().setConstant(sigma_v * sigma_v);
}

template <int D>
void ConstantVelocityFilter<D>::predict(double t) {
  const double tau = t - t_;
  if (!(tau > 0.0)) return;
  x_.template head<D>() += tau * x_.template tail<D>();
  // F P F^T with F = [I tau I; 0 I], blockwise (P = [A B; B^T C]):
  //   A' = A + tau (B + B^T) + tau^2 C,  B' = B + tau C,  C' = C.
  using M = Eigen::Matrix<double, D, D>;
  const M A = P_.template topLeftCorner<D, D>();
  const M B = P_.template topRightCorner<D, D>();
  const M C = P_.template bottomRightCorner<D, D>();
  M A2 = A + tau * (B + B.transpose()) + (tau * tau) * C;
  M B2 = B + tau * C;
  M C2 = C;
  if (q_ > 0.0) {
    const NoiseBlocks n = white_acceleration(q_, tau);
    A2.diagonal().array() += n.pp;
    B2.diagonal().array() += n.pv;
    C2.diagonal().array() += n.vv;
  }
  P_.template topLeftCorner<D, D>() = A2;
  P_.template topRightCorner<D, D>() = B2;
  P_.template bottomLeftCorner<D, D>() = B2.transpose();
  P_.template bottomRightCorner<D, D>() = C2;
  t_ = t;
}

template <int D>
void ConstantVelocityFilter<D>::update(const VecD& z, double sigma) {
  using M = Eigen::Matrix<double, D, D>;
  using G = Eigen::Matrix<double, kN, D>;
  const double r = sigma * sigma;
  M S = P_.template topLeftCorner<D, D>();  // H P H^T + R
  S.diagonal().array() += r;
  const G PHt = P_.template leftCols<D>();
  const Eigen::LLT<M> llt(S);
  const G K = llt.solve(PHt.transpose()).transpose();  // P H^T S^-1 (S symmetric)
  x_ += K * (z - x_.template head<D>());
  Cov IKH = Cov::Identity();
  IKH.template leftCols<D>() -= K;
  P_ = IKH * P_ * IKH.transpose() + r * K * K.transpose();
}

template class ConstantVelocityFilter<2>;
template class ConstantVelocityFilter<3>;

Eigen::Quaterniond exp_rotation(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, phi / a));
}

Eigen::Matrix3d left_jacobian(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  const Eigen::Matrix3d S = skew(phi);
  double c1, c2;  // (1 - cos a)/a^2, (a - sin a)/a^3
  if (a < 1e-4) {
    const double a2 = a * a;
    c1 = 0.5 - a2 / 24.0;
    c2 = 1.0 / 6.0 - a2 / 120.0;
  } else {
    c1 = (1.0 - std::cos(a)) / (a * a);
    c2 = (a - std::sin(a)) / (a * a * a);
  }
  return Eigen::Matrix3d::Identity() + c1 * S + c2 * S * S;
}

Eigen::Matrix<double, 12, 1> rigid_body_error(const RigidBodyState& truth, const RigidBodyState& est) {
  Eigen::Matrix<double, 12, 1> e;
  e.segment<3>(0) = truth.c - est.c;
  e.segment<3>(3) = truth.v - est.v;
  e.segment<3>(6) = spatial::orientation_error(truth.R, est.R);  // Log(R R^^T)
  e.segment<3>(9) = truth.omega - est.omega;
  return e;
}

void RigidBodyFilter::init(double t0, const RigidBodyState& mean, const Eigen::Vector3d& r_g,
                           const Eigen::Quaterniond& R_g, double sigma_p, double sigma_v, double sigma_R,
                           double sigma_w, double q) {
  t_ = t0;
  q_ = q;
  x_ = mean;
  x_.R.normalize();
  r_g_ = r_g;
  R_g_ = R_g.normalized();
  P_.setZero();
  const double s[4] = {sigma_p, sigma_v, sigma_R, sigma_w};
  for (int b = 0; b < 4; ++b) P_.block<3, 3>(3 * b, 3 * b).diagonal().setConstant(s[b] * s[b]);
}

RigidBodyState RigidBodyFilter::predicted(double t) const {
  RigidBodyState p = x_;
  const double tau = t - t_;
  p.c += tau * x_.v;
  if (x_.omega.squaredNorm() > 0.0) p.R = (exp_rotation(tau * x_.omega) * x_.R).normalized();
  return p;
}

void RigidBodyFilter::predict(double t) {
  const double tau = t - t_;
  if (!(tau > 0.0)) return;
  const Eigen::Vector3d phi = tau * x_.omega;
  Cov F = Cov::Identity();
  F.block<3, 3>(0, 3).diagonal().setConstant(tau);
  F.block<3, 3>(6, 6) = exp_rotation(phi).toRotationMatrix();
  F.block<3, 3>(6, 9) = tau * left_jacobian(phi);
  x_ = predicted(t);
  P_ = F * P_ * F.transpose();
  if (q_ > 0.0) {
    const NoiseBlocks n = white_acceleration(q_, tau);
    for (int b : {0, 6}) {
      P_.block<3, 3>(b, b).diagonal().array() += n.pp;
      P_.block<3, 3>(b, b + 3).diagonal().array() += n.pv;
      P_.block<3, 3>(b + 3, b).diagonal().array() += n.pv;
      P_.block<3, 3>(b + 3, b + 3).diagonal().array() += n.vv;
    }
  }
  t_ = t;
}

void RigidBodyFilter::update(const Eigen::Vector3d& z_p, const Eigen::Quaterniond& Z_R, double sigma_p,
                             double sigma_R) {
  using H6 = Eigen::Matrix<double, 6, 12>;
  using M6 = Eigen::Matrix<double, 6, 6>;
  using K6 = Eigen::Matrix<double, 12, 6>;
  const Eigen::Vector3d r_w = x_.R * r_g_;  // [m] body origin -> grasp point, world
  Eigen::Matrix<double, 6, 1> y;
  y.head<3>() = z_p - (x_.c + r_w);
  y.tail<3>() = spatial::orientation_error(Z_R, x_.R * R_g_);  // Log(Z_R (R^ R_g)^T)
  H6 H = H6::Zero();
  H.block<3, 3>(0, 0).setIdentity();
  H.block<3, 3>(0, 6) = -skew(r_w);
  H.block<3, 3>(3, 6).setIdentity();
  M6 Rm = M6::Zero();
  Rm.diagonal().head<3>().setConstant(sigma_p * sigma_p);
  Rm.diagonal().tail<3>().setConstant(sigma_R * sigma_R);
  const K6 PHt = P_ * H.transpose();
  const M6 S = H * PHt + Rm;
  const Eigen::LLT<M6> llt(S);
  const K6 K = llt.solve(PHt.transpose()).transpose();
  const Err dx = K * y;
  Cov IKH = Cov::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * Rm * K.transpose();
  x_.c += dx.segment<3>(0);
  x_.v += dx.segment<3>(3);
  x_.R = (exp_rotation(dx.segment<3>(6)) * x_.R).normalized();
  x_.omega += dx.segment<3>(9);
}

}  // namespace capture
