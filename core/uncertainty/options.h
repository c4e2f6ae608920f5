// capture under uncertainty. The core's plain description of the
// three optional scenario sections (proto/capture/v1/scenario.proto: Plant,
// Sensing, Actuators) and the figures a run reports about them. Built by
// scenario/; the core never sees protobuf. Defaults: every section off, and
// a run with all three off is bit for bit the run without this issue.
#pragma once

#include <cstdint>
#include <vector>

namespace capture {

/// The target filter (docs/uncertainty.md).
enum class FilterKind {
  kConstantVelocity,  ///< linear Kalman filter on the grasp point: [p; v], 2 x 2 (planar) or 3 x 3 blocks
  kRigidBody,         ///< URDF robots: extended (error-state) Kalman filter on the body's [c; v; R; omega]
};

/// sensing.* with the documented defaults applied.
struct SensingOptions {
  bool enabled = false;
  double rate = 20.0;               ///< [Hz] measurement rate
  double latency = 0.0;             ///< [s] a measurement taken at t_m is used from t_m + latency on
  double position_noise = 1e-3;     ///< [m] sigma per axis of the measured grasp point
  double orientation_noise = 0.0;   ///< [rad] sigma per axis of the measured grasp rotation (kRigidBody)
  double process_noise = 0.0;       ///< [m^2/s^3] (and [rad^2/s^3]) white-acceleration spectral density
  std::uint64_t seed = 0;
  FilterKind filter = FilterKind::kConstantVelocity;
  double prior_position_sigma = 0.01;          ///< [m]
  double prior_velocity_sigma = 0.01;          ///< [m/s]
  double prior_orientation_sigma = 0.02;       ///< [rad]
  double prior_angular_velocity_sigma = 0.01;  ///< [rad/s]
};

/// actuators.*: per joint (CSV order), +inf where the joint has no limit.
struct ActuatorLimits {
  bool enabled = false;
  std::vector<double> max_torque;  ///< n, [N m] (prismatic [N]), > 0
};

/// What a run reports about its uncertainty (both engines' summaries hold one).
struct UncertaintyFigures {
  bool plant_differs = false;
  /// [N m] max |T| over the stages that the controller's (nominal) model
  /// predicts for its commanded motion; only when plant_differs (else 0).
  double predicted_max_abs_reaction_torque = 0.0;
  std::int64_t measurements = 0;                      ///< measurements the filter used
  double estimation_position_error_at_capture = 0.0;  ///< [m] |p_hat - p| of the grasp point
  double estimation_velocity_error_at_capture = 0.0;  ///< [m/s]
  double estimation_orientation_error_at_capture = 0.0;  ///< [rad] kRigidBody
  double max_estimation_position_error = 0.0;         ///< [m] peak over the steps
  double max_estimation_velocity_error = 0.0;         ///< [m/s]
  double max_estimation_orientation_error = 0.0;      ///< [rad]
  double time_saturated = 0.0;                        ///< [s] steps with any joint saturated, times dt
  std::int64_t saturation_events = 0;                 ///< entries of a joint into saturation
};

}  // namespace capture
