#include "core/spatial/target.h"

#include <algorithm>
#include <cmath>

namespace capture::spatial {

Quaterniond SpatialTarget::orientation(double t) const {
  if (!tumbling()) return orientation0;
  const double w = omega_world.norm();
  const Quaterniond spin(Eigen::AngleAxisd(w * t, omega_world / w));  // exp([omega] t), world frame: left factor
  return (spin * orientation0).normalized();
}

GraspState SpatialTarget::grasp(double t) const {
  GraspState g;
  const Quaterniond R = orientation(t);
  const Vector3d r = R * grasp_position_body;  // [m] body origin -> grasp point, world
  g.position = position(t) + r;
  g.velocity = velocity_world + omega_world.cross(r);
  g.acceleration = omega_world.cross(omega_world.cross(r));
  g.orientation = (R * grasp_orientation_body).normalized();
  g.omega = omega_world;
  return g;
}

}  // namespace capture::spatial

namespace capture::spatial {
namespace {

Quaterniond as_quat(const Eigen::Vector4d& wxyz) { return Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]); }

/// y + h r, component-wise (an RK4 stage or step).
TargetSpin axpy(const TargetSpin& y, double h, const TargetSpin& r) {
  TargetSpin o;
  o.quat_wxyz = y.quat_wxyz + h * r.quat_wxyz;
  o.omega_body = y.omega_body + h * r.omega_body;
  return o;
}

/// k_0 + 2 k_1 + 2 k_2 + k_3 (RK4's weights, over 6).
TargetSpin rk4_sum(const TargetSpin k[4]) {
  TargetSpin sum;
  sum.quat_wxyz = k[0].quat_wxyz + 2.0 * k[1].quat_wxyz + 2.0 * k[2].quat_wxyz + k[3].quat_wxyz;
  sum.omega_body = k[0].omega_body + 2.0 * k[1].omega_body + 2.0 * k[2].omega_body + k[3].omega_body;
  return sum;
}

}  // namespace

void SpatialTarget::set_inertia(const TargetInertia& in) {
  rigid = true;
  inertial = in;
  I_inv_body = in.I_com_body.inverse();
}

TargetSpin SpatialTarget::spin0() const {
  TargetSpin s;
  const Quaterniond R0 = orientation0.normalized();
  s.quat_wxyz << R0.w(), R0.x(), R0.y(), R0.z();
  s.omega_body = R0.conjugate() * omega_world;
  return s;
}

void SpatialTarget::spin_rate(const TargetSpin& s, TargetSpin& rate) const {
  const Vector3d& w = s.omega_body;
  const Eigen::Vector4d& q = s.quat_wxyz;
  // quat (x) (0, w): the body-frame rate multiplies on the right.
  rate.quat_wxyz << 0.5 * (-q[1] * w.x() - q[2] * w.y() - q[3] * w.z()),
      0.5 * (q[0] * w.x() + q[2] * w.z() - q[3] * w.y()),
      0.5 * (q[0] * w.y() + q[3] * w.x() - q[1] * w.z()),
      0.5 * (q[0] * w.z() + q[1] * w.y() - q[2] * w.x());
  rate.omega_body = I_inv_body * (-w.cross(inertial.I_com_body * w));
}

GraspState SpatialTarget::grasp(double t, const TargetSpin& s) const {
  GraspState g;
  const Quaterniond R = as_quat(s.quat_wxyz).normalized();
  const Vector3d w = s.omega_body;
  const Vector3d wdot = I_inv_body * (-w.cross(inertial.I_com_body * w));
  const Vector3d omega = R * w, alpha = R * wdot;
  const Vector3d d = R * (grasp_position_body - inertial.com_body);  // [m] centre of mass -> grasp point, world
  g.position = line_point(t) + d;
  g.velocity = line_velocity() + omega.cross(d);
  g.acceleration = alpha.cross(d) + omega.cross(omega.cross(d));
  g.orientation = (R * grasp_orientation_body).normalized();
  g.omega = omega;
  g.alpha = alpha;
  return g;
}

void TargetTrack::init(const SpatialTarget& target, double dt, double history_s) {
  target_ = target;
  dt_ = dt;
  n_ = 0;
  y_ = cur_ = target.rigid ? target.spin0() : TargetSpin{};
  for (TargetSpin& k : k_) k = TargetSpin{};
  const double steps = target.rigid ? std::ceil(std::max(0.0, history_s) / dt) : 0.0;
  hist_.assign(target.rigid ? static_cast<std::size_t>(steps) + 2 : 0, y_);
}

void TargetTrack::stage(int k, double h) {
  cur_ = k == 0 ? y_ : axpy(y_, h, k_[k - 1]);
  target_.spin_rate(cur_, k_[k]);
}

void TargetTrack::integrate() {
  y_ = axpy(y_, dt_ / 6.0, rk4_sum(k_));
  y_.quat_wxyz.normalize();
  ++n_;
  if (!hist_.empty()) hist_[static_cast<std::size_t>(n_) % hist_.size()] = y_;
}

GraspState TargetTrack::grasp_at(double t) const {
  if (hist_.empty()) return target_.grasp(t);
  const auto size = static_cast<std::int64_t>(hist_.size());
  const std::int64_t oldest = std::max<std::int64_t>(0, n_ - size + 1);
  std::int64_t j = static_cast<std::int64_t>(std::floor(t / dt_));
  j = std::clamp(j, oldest, n_);
  const double tau = std::clamp(t - static_cast<double>(j) * dt_, 0.0, dt_);
  const TargetSpin& yj = hist_[static_cast<std::size_t>(j % size)];
  if (!(tau > 0.0)) return target_.grasp(t, yj);
  // One RK4 step of tau from y_j (the state at t_j).
  TargetSpin k[4];
  target_.spin_rate(yj, k[0]);
  target_.spin_rate(axpy(yj, 0.5 * tau, k[0]), k[1]);
  target_.spin_rate(axpy(yj, 0.5 * tau, k[1]), k[2]);
  target_.spin_rate(axpy(yj, tau, k[2]), k[3]);
  return target_.grasp(t, axpy(yj, tau / 6.0, rk4_sum(k)));
}

}  // namespace capture::spatial
