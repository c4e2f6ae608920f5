// Run metrics and events, accumulated in place while the run advances.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/types.h"
#include "core/uncertainty/options.h"

namespace capture {

enum class EventKind {
  kPlanned,                  ///< parametric plan made (value: capture time [s])
  kStartDelayed,             ///< parametric start delayed so sdot >= 0 (value: delay [s])
  kRedundancyDeficit,        ///< WEIGHTED: fewer redundant DOF than weighted reaction rows
  kTaskSingularityEnter,     ///< J* pseudoinverse damped (value: sigma_min [m])
  kTaskSingularityLeave,
  kReactionSingularityEnter, ///< (R P)+ damped: reaction allowed to rise (value: sigma)
  kReactionSingularityLeave,
  kBoundsActive,             ///< LSEI bounds changed the LSE solution
  kBoundsInactive,
  kReactionRaised,           ///< LSEI: bounds forbid T = 0 (value: |T| [N m])
  kReactionRestored,
  kCaptured,                 ///< value: capture time [s]
  kFailed,                   ///< the run ends FAILED (detail: reason)
  kCancelled,
  kPlanMoved,                ///< parametric capture point moved later to fit the LSEI bounds (value: new capture time [s])
  kRecoveryLimitedEnter,     ///< attitude recovery: |T - T_des| above tolerance (value: |T - T_des| [N m])
  kRecoveryLimitedLeave,
  kRecoverySaturatedEnter,   ///< attitude recovery: |T_des| clipped (value: max_torque [N m])
  kRecoverySaturatedLeave,
  kEeAccelerationLimited,    ///< |xdd_cmd| scaled to capture.max_ee_acceleration (value: |xdd| asked [m/s^2])
  kEeAccelerationUnlimited,
  kCaptureLost,              ///< |e| or |e_dot| left the hold band (value: that error [m] or [m/s])
  kPlanUnchecked,            ///< the LSEI plan's dry run alone exceeds the search budget; run unchecked (value: budget)
  kTorqueSaturatedEnter,     ///< a joint's commanded torque passed its limit (value: commanded [N m]; detail names the joint)
  kTorqueSaturatedLeave,     ///< that joint is back within its limit
  kReactionStepBounded,      ///< near an algorithmic singularity the null-space step was scaled to
                             ///< solver.reaction_acceleration_ratio |qdd_LS| (value: sigma(R P) / |R|)
  kReactionStepUnbounded,
  kJointLimitExceeded,       ///< a joint left a position, velocity or effort limit (value: the value; detail names both)
  kJointLimitWithin,         ///< that joint is back within that limit (value: the value)
  kGrasped,                  ///< capture.grasp_model: the end-effector welded to the target (value: energy lost [J])
  kGraspLost,                ///< the grasp's wrench passed capture.grasp_max_force / _torque: released (value: |f| [N])
  kAttitudeControlOn,        ///< attitude_control: the wheels' controller holds the base (value: t - contact [s])
  kAttitudeControlOff,       ///< attitude_control.off_time: the wheels keep their speeds (value: t - contact [s])
  kWheelSaturated,           ///< a wheel reached its torque or speed limit (value: the wheel, 1-based; detail: which limit)
  kReactionlessEnded,        ///< post_capture REACTIONLESS: the null space or a joint range ran out (value: t - contact [s])
  kAtRest,                   ///< after contact: base, target and joint rates under the rest tolerances (value: t - contact [s])
};

const char* to_string(EventKind k);

struct Event {
  double t = 0.0;     ///< [s]
  EventKind kind = EventKind::kPlanned;
  double value = 0.0;
  std::array<char, 200> detail{};  ///< NUL-terminated
};

enum class Outcome { kRunning, kCompleted, kFailed, kCancelled };
const char* to_string(Outcome o);

/// The figures every run reports, accumulated in place while it advances
/// (JointVec: the engine's joint vector type). Where the engines measure a
/// figure differently, its comment says both.
template <class JointVec>
struct RunFigures {
  Outcome outcome = Outcome::kRunning;
  std::array<char, 200> failure{};  ///< reason when outcome == kFailed
  bool captured = false;
  double capture_time = 0.0;              ///< [s]
  double capture_position_error = 0.0;    ///< [m] |e| at capture
  double capture_velocity_error = 0.0;    ///< [m/s] |e_dot| at capture
  double max_abs_reaction_torque = 0.0;   ///< [N m] |T| over every integrator stage
  double rms_reaction_torque = 0.0;       ///< [N m] RMS of |T| over every integrator stage
  double max_abs_reaction_force = 0.0;    ///< [N] |F| over every integrator stage
  /// [rad] planar: max |theta - theta0|; spatial: max rotation angle from the initial base orientation.
  double base_attitude_drift = 0.0;
  JointVec max_abs_dq;                    ///< [rad/s|m/s] per joint
  JointVec max_abs_ddq;                   ///< [rad/s^2|m/s^2] per joint
  double ee_path_length = 0.0;            ///< [m]
  double linear_momentum_drift = 0.0;     ///< [kg m/s] max |p - p0| over the steps
  /// [kg m^2/s] max |L - L0|: planar about the world origin; spatial about the system centre of mass
  /// (conserved as about any fixed point, without the p x P lever that round-off meets far from the origin).
  double angular_momentum_drift = 0.0;
  double min_task_sigma = kInf;           ///< [m] smallest singular value of the (row-scaled) J* met
  double min_reaction_sigma = kInf;       ///< smallest structural sigma of R P met, relative to |R|
  std::int64_t steps = 0;
  double final_time = 0.0;                ///< [s]
  std::int64_t stages = 0;                ///< right-hand-side evaluations
  std::vector<Event> events;              ///< reserved up front; see kMaxEvents
  std::int64_t events_dropped = 0;
  double final_base_rate = 0.0;       ///< [rad/s] planar: omega_b; spatial: |omega_base|, at the final state
  double final_attitude_error = 0.0;  ///< [rad] planar: theta_b - theta0; spatial: the rotation angle, final state
  double joint_travel = 0.0;          ///< [rad|m] sum_i integral |qd_i| dt (trapezoid over the steps)
  double max_recovery_torque = 0.0;   ///< [N m] max |T_des| at the control instants (0: recovery off)
  // The hold after capture, checked against the hold band.
  bool held = false;                          ///< captured and the whole hold stayed within the band
  double capture_lost_time = 0.0;             ///< [s] > 0 iff the capture was lost (capture_lost event)
  double capture_lost_position_error = 0.0;   ///< [m] |e| at that time
  double capture_lost_velocity_error = 0.0;   ///< [m/s] |e_dot| at that time
  double hold_max_position_error = 0.0;       ///< [m] max |e| from capture to the run's end
  double hold_max_velocity_error = 0.0;       ///< [m/s] max |e_dot| from capture to the run's end
  UncertaintyFigures uncertainty;             ///< plant, sensing, actuators
};

/// A planar run's figures.
struct Summary : RunFigures<VecX> {};

inline constexpr std::size_t kMaxEvents = 256;

/// Copies the NUL-terminated `src` into `dst` of `capacity` bytes,
/// NUL-terminated; a text that does not fit is cut on a UTF-8 character
/// boundary (whole characters are lost, never part of one).
void copy_text(char* dst, std::size_t capacity, const char* src);

/// Appends an event to `events` (reserved to kMaxEvents up front, so no
/// allocation), or counts it in `dropped` once kMaxEvents are held. detail is
/// truncated to the Event's buffer. Both run loops record through this.
void append_event(std::vector<Event>& events, std::int64_t& dropped, EventKind kind, double t, double value,
                  const char* detail);

}  // namespace capture
