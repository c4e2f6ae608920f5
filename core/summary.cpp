#include "core/summary.h"

#include <cstdio>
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
    case EventKind::kPlanUnchecked: return "plan_unchecked";
    case EventKind::kTorqueSaturatedEnter: return "torque_saturated_enter";
    case EventKind::kTorqueSaturatedLeave: return "torque_saturated_leave";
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

void trim_partial_utf8(char* s) {
  const std::size_t len = std::strlen(s);
  // The last lead byte (or ASCII byte) within the final 4 bytes, and the length it announces.
  std::size_t i = len;
  while (i > 0 && len - i < 4 && (static_cast<unsigned char>(s[i - 1]) & 0xc0) == 0x80) --i;
  if (i == 0) return;
  const unsigned char lead = static_cast<unsigned char>(s[i - 1]);
  const std::size_t need = lead < 0x80 ? 1 : lead >= 0xf0 ? 4 : lead >= 0xe0 ? 3 : lead >= 0xc0 ? 2 : 1;
  if (len - (i - 1) < need) s[i - 1] = '\0';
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
  std::snprintf(e.detail.data(), e.detail.size(), "%s", detail);
  trim_partial_utf8(e.detail.data());
  events.push_back(e);
}

}  // namespace capture
