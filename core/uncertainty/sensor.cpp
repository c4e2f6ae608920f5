#include "core/uncertainty/sensor.h"

#include <algorithm>
#include <cmath>

#include "core/spatial/jacobian.h"

namespace capture {
namespace {
Vector2d normal2(Rng& r) {
  const double a = r.normal();
  return Vector2d(a, r.normal());
}
Eigen::Vector3d normal3(Rng& r) {
  const double a = r.normal();
  const double b = r.normal();
  return Eigen::Vector3d(a, b, r.normal());
}
void peak(double& m, double v) { m = std::max(m, v); }
}  // namespace

// Draw order, planar prior: position (x, y), then velocity (x, y). Each measurement: noise (x, y).
void PlanarTargetSensor::init(const SensingOptions& o, const TargetMotion& truth, double dt) {
  o_ = o;
  truth_ = truth;
  schedule_.init(o.rate, o.latency, dt);
  Rng prior(derive_seed(o.seed, 0));
  const Vector2d p0 = truth.position0_world + o.prior_position_sigma * normal2(prior);
  const Vector2d v0 = truth.velocity() + o.prior_velocity_sigma * normal2(prior);
  cv_.init(0.0, p0, v0, o.prior_position_sigma, o.prior_velocity_sigma, o.process_noise);
  prior_.position0_world = p0;
  prior_.speed = v0.norm();
  prior_.heading = std::atan2(v0.y(), v0.x());
  noise_.reseed(derive_seed(o.seed, 1));
}

void PlanarTargetSensor::at_step(double t) {
  while (schedule_.arrived(t)) {
    const double tm = schedule_.next_taken();
    const Vector2d z = truth_.position(tm) + o_.position_noise * normal2(noise_);
    cv_.predict(tm);
    cv_.update(z, o_.position_noise);
    schedule_.pop();
  }
}

void PlanarTargetSensor::record(double t, bool at_capture, UncertaintyFigures& f) const {
  const double ep = (position(t) - truth_.position(t)).norm();
  const double ev = (velocity() - truth_.velocity()).norm();
  f.measurements = schedule_.used();
  peak(f.max_estimation_position_error, ep);
  peak(f.max_estimation_velocity_error, ev);
  if (at_capture) {
    f.estimation_position_error_at_capture = ep;
    f.estimation_velocity_error_at_capture = ev;
  }
}

// Draw order, spatial prior: CONSTANT_VELOCITY grasp point (x, y, z), its velocity (x, y, z);
// RIGID_BODY body origin c, v, the rotation vector of R^0 = Exp(sigma n) R0, omega (3 each).
// Each measurement: position noise (3); RIGID_BODY then the orientation noise (3).
void SpatialTargetSensor::init(const SensingOptions& o, const spatial::SpatialTarget& truth, double dt,
                               const spatial::TargetTrack* truth_track) {
  o_ = o;
  truth_ = truth;
  track_ = truth_track != nullptr && truth_track->active() ? truth_track : nullptr;
  schedule_.init(o.rate, o.latency, dt);
  Rng prior(derive_seed(o.seed, 0));
  prior_ = truth;
  prior_.rigid = false;  // the filters model a constant rate (for a rigid target: a model error)
  if (rigid_body()) {
    RigidBodyState m;
    m.c = truth.position0_world + o.prior_position_sigma * normal3(prior);
    m.v = truth.velocity_world + o.prior_velocity_sigma * normal3(prior);
    m.R = (exp_rotation(o.prior_orientation_sigma * normal3(prior)) * truth.orientation0).normalized();
    m.omega = truth.omega_world + o.prior_angular_velocity_sigma * normal3(prior);
    rb_.init(0.0, m, truth.grasp_position_body, truth.grasp_orientation_body, o.prior_position_sigma,
             o.prior_velocity_sigma, o.prior_orientation_sigma, o.prior_angular_velocity_sigma, o.process_noise);
    prior_.position0_world = m.c;
    prior_.velocity_world = m.v;
    prior_.orientation0 = m.R;
    prior_.omega_world = m.omega;
  } else {
    const spatial::GraspState g = truth.grasp(0.0);
    const Eigen::Vector3d p0 = g.position + o.prior_position_sigma * normal3(prior);
    const Eigen::Vector3d v0 = g.velocity + o.prior_velocity_sigma * normal3(prior);
    cv_.init(0.0, p0, v0, o.prior_position_sigma, o.prior_velocity_sigma, o.process_noise);
    // A point target: the grasp point is the "body origin", no rotation (orientation kept, unused).
    prior_.position0_world = p0;
    prior_.velocity_world = v0;
    prior_.omega_world.setZero();
    prior_.grasp_position_body.setZero();
  }
  plan_ = prior_;
  plan_.omega_world.setZero();
  estimate_ = prior_;
  t_est_ = 0.0;
  noise_.reseed(derive_seed(o.seed, 1));
}

void SpatialTargetSensor::refresh() {
  if (rigid_body()) {
    const RigidBodyState& m = rb_.mean();
    estimate_.position0_world = m.c;
    estimate_.velocity_world = m.v;
    estimate_.orientation0 = m.R;
    estimate_.omega_world = m.omega;
    t_est_ = rb_.time();
  } else {
    estimate_.position0_world = cv_.mean().head<3>();
    estimate_.velocity_world = cv_.mean().tail<3>();
    t_est_ = cv_.time();
  }
}

void SpatialTargetSensor::at_step(double t) {
  bool any = false;
  while (schedule_.arrived(t)) {
    const double tm = schedule_.next_taken();
    const spatial::GraspState g = track_ ? track_->grasp_at(tm) : truth_.grasp(tm);
    const Eigen::Vector3d zp = g.position + o_.position_noise * normal3(noise_);
    if (rigid_body()) {
      const Eigen::Quaterniond ZR = (exp_rotation(o_.orientation_noise * normal3(noise_)) * g.orientation).normalized();
      rb_.predict(tm);
      rb_.update(zp, ZR, o_.position_noise, o_.orientation_noise);
    } else {
      cv_.predict(tm);
      cv_.update(zp, o_.position_noise);
    }
    schedule_.pop();
    any = true;
  }
  if (any) refresh();
}

void SpatialTargetSensor::record(double t, bool at_capture, UncertaintyFigures& f) const {
  const spatial::GraspState e = grasp(t), g = track_ ? track_->grasp_now(t) : truth_.grasp(t);
  const double ep = (e.position - g.position).norm();
  const double ev = (e.velocity - g.velocity).norm();
  const double er = rigid_body() ? spatial::orientation_error(e.orientation, g.orientation).norm() : 0.0;
  f.measurements = schedule_.used();
  peak(f.max_estimation_position_error, ep);
  peak(f.max_estimation_velocity_error, ev);
  peak(f.max_estimation_orientation_error, er);
  if (at_capture) {
    f.estimation_position_error_at_capture = ep;
    f.estimation_velocity_error_at_capture = ev;
    f.estimation_orientation_error_at_capture = er;
  }
}

}  // namespace capture
