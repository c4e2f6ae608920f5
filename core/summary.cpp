#include "core/summary.h"

#include <cstring>
#include <algorithm>

namespace capture {

const char* to_string(EventKind k) {
  switch (k) {
    case EventKind::kPlanned: return "planned";
    case EventKind::kStartDelayed: return "start_delayed";
    case EventKind::kRedundancyDeficit: return "redundancy_deficit";
    case EventKind::kTaskSingularityEnter: return "task_singularity_enter";
    case EventKind::kTaskSingularityLeave: return "task_singularity_leave";
    case EventKind::kReactionSingularityEnter: return "reaction_singularity_enter";
    case EventKind::kReactionSingularityLeave: return "reaction_singularity_leave";
    case EventKind::kBoundsActive: return "bounds_active";
    case EventKind::kBoundsInactive: return "bounds_inactive";
    case EventKind::kReactionRaised: return "reaction_raised";
    case EventKind::kReactionRestored: return "reaction_restored";
    case EventKind::kCaptured: return "captured";
    case EventKind::kFailed: return "failed";
    case EventKind::kCancelled: return "cancelled";
    case EventKind::kPlanMoved: return "plan_moved";
    case EventKind::kRecoveryLimitedEnter: return "recovery_limited_enter";
    case EventKind::kRecoveryLimitedLeave: return "recovery_limited_leave";
    case EventKind::kRecoverySaturatedEnter: return "recovery_saturated_enter";
    case EventKind::kRecoverySaturatedLeave: return "recovery_saturated_leave";
    case EventKind::kEeAccelerationLimited: return "ee_acceleration_limited";
    case EventKind::kEeAccelerationUnlimited: return "ee_acceleration_unlimited";
    case EventKind::kCaptureLost: return "capture_lost";
    case EventKind::kGrasped: return "grasped";
    case EventKind::kGraspLost: return "grasp_lost";
    case EventKind::kAttitudeControlOn: return "attitude_control_on";
    case EventKind::kAttitudeControlOff: return "attitude_control_off";
    case EventKind::kWheelSaturated: return "wheel_saturated";
    case EventKind::kReactionlessEnded: return "reactionless_ended";
    case EventKind::kAtRest: return "at_rest";
    case EventKind::kPlanUnchecked: return "plan_unchecked";
    case EventKind::kTorqueSaturatedEnter: return "torque_saturated_enter";
    case EventKind::kTorqueSaturatedLeave: return "torque_saturated_leave";
    case EventKind::kReactionStepBounded: return "reaction_step_bounded";
    case EventKind::kReactionStepUnbounded: return "reaction_step_unbounded";
    case EventKind::kJointLimitExceeded: return "joint_limit_exceeded";
    case EventKind::kJointLimitWithin: return "joint_limit_within";
  }
  return "?";
}

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::kRunning: return "RUNNING";
    case Outcome::kCompleted: return "COMPLETED";
    case Outcome::kFailed: return "FAILED";
    case Outcome::kCancelled: return "CANCELLED";
  }
  return "?";
}

void copy_text(char* dst, std::size_t capacity, const char* src) {
  if (capacity == 0) return;
  const std::size_t len = std::strlen(src);
  std::size_t n = std::min(len, capacity - 1);
  // Cut inside a multi-byte sequence: back to the start of the character that crosses the cut.
  if (n < len)
    while (n > 0 && (static_cast<unsigned char>(src[n]) & 0xc0) == 0x80) --n;
  std::memcpy(dst, src, n);
  dst[n] = '\0';
}

void append_event(std::vector<Event>& events, std::int64_t& dropped, EventKind kind, double t, double value,
                  const char* detail) {
  if (events.size() >= kMaxEvents) {
    ++dropped;
    return;
  }
  Event e;
  e.t = t;
  e.kind = kind;
  e.value = value;
  copy_text(e.detail.data(), e.detail.size(), detail);
  events.push_back(e);
}

}  // namespace capture
