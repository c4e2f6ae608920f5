// the sensed target (docs/uncertainty.md "Sensing and the Kalman
// filter"). The simulated sensor measures the true grasp state; the filter
// (core/uncertainty/filter.h) sees only the measurements; the controller sees
// only the filter's prediction.
//
// Schedule: measurement k (k = 0, 1, ...) is taken at t_m = k / rate (the
// true grasp point at t_m, and for the RIGID_BODY filter the grasp frame's
// orientation, plus noise) and reaches the filter at the first step boundary
// t_j = j dt with t_j >= t_m + latency (within 1e-9 dt, so that round-off of
// k / rate + latency does not push a measurement one step late). At each step
// boundary the engine calls at_step(t): every arrived measurement in order,
// the filter predicting to its t_m and updating. Between measurements the
// controller's target at a stage time t is the filter's extrapolation to t
// (grasp(t)), so latency is handled explicitly: the estimate is predicted
// over the latency to the present.
//
// Prior at t = 0: mean = the true state + a draw from N(0, diag(sigma^2)),
// covariance diag(sigma^2) (the filter is consistent by construction).
// Random numbers (core/uncertainty/rng.h): the prior's draw from
// Rng(derive_seed(sensing.seed, 0)), the measurement noise from
// Rng(derive_seed(sensing.seed, 1)), in the order of the draws listed in
// sensor.cpp. Allocates nothing after init().
#pragma once

#include <cstdint>

#include "core/planners.h"
#include "core/spatial/target.h"
#include "core/uncertainty/filter.h"
#include "core/uncertainty/options.h"
#include "core/uncertainty/rng.h"

namespace capture {

/// When measurements are taken and when they reach the filter.
class MeasurementSchedule {
 public:
  void init(double rate, double latency, double dt) { rate_ = rate, latency_ = latency, tol_ = 1e-9 * dt, k_ = 0; }
  /// [s] when the next measurement is taken.
  double next_taken() const { return static_cast<double>(k_) / rate_; }
  /// Whether the next measurement has reached the filter by the step boundary t.
  bool arrived(double t) const { return next_taken() + latency_ <= t + tol_; }
  void pop() { ++k_; }
  std::int64_t used() const { return k_; }

 private:
  double rate_ = 1.0, latency_ = 0.0, tol_ = 0.0;
  std::int64_t k_ = 0;
};

/// Planar robots: the CONSTANT_VELOCITY filter on the target point.
class PlanarTargetSensor {
 public:
  void init(const SensingOptions& o, const TargetMotion& truth, double dt);
  /// At the step boundary t: feed every measurement that has arrived.
  void at_step(double t);
  /// [m], [m/s] the controller's target at (stage) time t: the filter's prediction.
  Vector2d position(double t) const { return cv_.position(t); }
  Vector2d velocity() const { return cv_.velocity(); }
  /// The prior mean as a straight-line target: what the parametric plan is made from.
  const TargetMotion& prior_target() const { return prior_; }
  /// The estimation errors at the step boundary t against the truth into f (peaks; at_capture: the capture figures).
  void record(double t, bool at_capture, UncertaintyFigures& f) const;
  const ConstantVelocityFilter<2>& filter() const { return cv_; }

 private:
  SensingOptions o_;
  TargetMotion truth_, prior_;
  MeasurementSchedule schedule_;
  Rng noise_;
  ConstantVelocityFilter<2> cv_;
};

/// URDF robots: the CONSTANT_VELOCITY filter on the grasp point (3-D) or the RIGID_BODY filter.
class SpatialTargetSensor {
 public:
  /// truth_track: a rigid target's integrated truth (measurements and errors read it); null: truth's closed form.
  void init(const SensingOptions& o, const spatial::SpatialTarget& truth, double dt,
            const spatial::TargetTrack* truth_track = nullptr);
  void at_step(double t);
  /// The controller's grasp frame at (stage) time t: the filter's prediction. CONSTANT_VELOCITY: acceleration 0,
  /// orientation the target's initial grasp orientation (that filter serves tasks without orientation only).
  spatial::GraspState grasp(double t) const { return estimate_.grasp(t - t_est_); }
  /// Whether the estimate turns (feed its centripetal acceleration forward).
  bool tumbling() const { return estimate_.tumbling(); }
  /// The estimate as a target whose time 0 is estimate_time(): its state at t is estimate().grasp(t - estimate_time()).
  const spatial::SpatialTarget& estimate() const { return estimate_; }
  double estimate_time() const { return t_est_; }
  /// The prior mean as a target.
  const spatial::SpatialTarget& prior_target() const { return prior_; }
  /// What the parametric plan is made from: the prior mean without rotation (PARAMETRIC is for targets that do
  /// not tumble; the RIGID_BODY prior's omega is a draw about 0).
  const spatial::SpatialTarget& plan_target() const { return plan_; }
  void record(double t, bool at_capture, UncertaintyFigures& f) const;
  bool rigid_body() const { return o_.filter == FilterKind::kRigidBody; }
  const RigidBodyFilter& rigid_filter() const { return rb_; }
  const ConstantVelocityFilter<3>& cv_filter() const { return cv_; }

 private:
  void refresh();  ///< estimate_ from the filter's state at its time
  SensingOptions o_;
  spatial::SpatialTarget truth_, prior_, plan_, estimate_;  ///< estimate_: the filter's state, anchored at t_est_
  const spatial::TargetTrack* track_ = nullptr;              ///< a rigid target's truth (grasp_at, grasp_now)
  double t_est_ = 0.0;
  MeasurementSchedule schedule_;
  Rng noise_;
  ConstantVelocityFilter<3> cv_;
  RigidBodyFilter rb_;
};

}  // namespace capture
