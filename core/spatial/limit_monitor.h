// The robot's own limits in a spatial run (docs/scenarios.md "Joint limits"):
// the URDF position (lower, upper), velocity and effort limits of every
// moving joint, checked on each step's row state (q, qd and the applied tau
// of RK4 stage 1). Infinite limits are "no limit".
//   MONITOR  leaving a limit records joint_limit_exceeded (value: the value;
//            detail: the joint, the limit and the value), coming back
//            joint_limit_within; the summary has every joint's peaks.
//   FAIL     as MONITOR, and a value past its limit by more than the margin
//            (kPositionFailMargin of the range, kRateFailMargin of the
//            velocity or effort limit) ends the run FAILED with that reason.
//            OPEN_LOOP runs are monitored, never failed.
//   OFF      no events, no failure (the peaks are still reported).
// Independently of the policy, the state sanity check (state_sane): a step
// whose state is not finite, or whose joint or base rate passes kSanityRate,
// ends the run FAILED naming the joint (robots without limits included).
// Header only; allocates nothing.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "core/spatial/model.h"
#include "core/summary.h"

namespace capture::spatial {

enum class LimitPolicy { kMonitor, kFail, kOff };

inline const char* to_string(LimitPolicy p) {
  switch (p) {
    case LimitPolicy::kMonitor: return "MONITOR";
    case LimitPolicy::kFail: return "FAIL";
    case LimitPolicy::kOff: return "OFF";
  }
  return "?";
}

/// [-] FAIL: a position more than this fraction of the joint's range (upper - lower) beyond it.
inline constexpr double kPositionFailMargin = 0.01;
/// [-] FAIL: a |qd| or |tau| more than this fraction of its limit beyond it.
inline constexpr double kRateFailMargin = 0.05;
/// [rad/s|m/s] Sanity bound on every joint rate and on the base's angular and linear rate: no arm joint
/// turns at 1e3 rad/s (~1e4 rpm); a state past it has diverged (RK4 at dt >= 1e-5 s no longer resolves it).
inline constexpr double kSanityRate = 1e3;

/// Each joint's extremes over a run (n each).
struct JointLimitPeaks {
  VecV q_min, q_max;  ///< [rad|m] lowest and highest position reached
  VecV max_abs_tau;   ///< [N m|N] largest applied |tau|
};

class JointLimitMonitor {
 public:
  /// m: the controller's model (its limits and joint names); can_fail: FAIL applies (closed loop).
  void init(const SpatialModel& m, LimitPolicy policy, bool can_fail, JointLimitPeaks& peaks) {
    m_ = &m;
    policy_ = policy;
    can_fail_ = can_fail && policy == LimitPolicy::kFail;
    peaks.q_min.setConstant(m.n, kInf);
    peaks.q_max.setConstant(m.n, -kInf);
    peaks.max_abs_tau.setZero(m.n);
    out_.fill(0);
  }

  /// At the row state of time t [s] (q, qd, tau: n each). Records the edges through record(kind, t, value,
  /// detail). Returns false when FAIL applies and a value is past its margin; why then holds the reason.
  template <class Record>
  bool update(double t, const VecV& q, const VecV& qd, const VecV& tau, JointLimitPeaks& peaks, Record&& record,
              char* why, std::size_t why_size) {
    const int n = m_->n;
    for (int j = 0; j < n; ++j) {
      peaks.q_min[j] = std::min(peaks.q_min[j], q[j]);
      peaks.q_max[j] = std::max(peaks.q_max[j], q[j]);
      peaks.max_abs_tau[j] = std::max(peaks.max_abs_tau[j], std::abs(tau[j]));
    }
    if (policy_ == LimitPolicy::kOff) return true;
    for (int j = 0; j < n; ++j) {
      const SpatialJointLimits& L = m_->limits[j + 1];
      const bool prismatic = m_->joint_type[j + 1] == JointType::kPrismatic;
      const char* pos_unit = prismatic ? "m" : "rad";
      const char* rate_unit = prismatic ? "m/s" : "rad/s";
      const char* force_unit = prismatic ? "N" : "N m";
      // Position: below lower or above upper.
      const bool below = q[j] < L.lower, above = q[j] > L.upper;
      const double bound = below ? L.lower : L.upper;
      edge(j, kPosition, below || above, t, q[j], record, "position q", below ? "<" : ">", bound, pos_unit);
      const double range = L.upper - L.lower;
      if (can_fail_ && (below || above) && std::isfinite(range) &&
          std::abs(q[j] - bound) > kPositionFailMargin * range) {
        std::snprintf(why, why_size,
                      "joint '%s' left its position limit: q = %.6g %s %s %.6g %s by more than %g of its range at "
                      "t = %.6g s (robot.limit_policy FAIL)",
                      name(j), q[j], pos_unit, below ? "<" : ">", bound, pos_unit, kPositionFailMargin, t);
        return false;
      }
      if (!rate_check(j, kVelocity, std::abs(qd[j]), L.velocity, t, record, "velocity |qd|", rate_unit, why,
                      why_size))
        return false;
      if (!rate_check(j, kEffort, std::abs(tau[j]), L.effort, t, record, "effort |tau|", force_unit, why, why_size))
        return false;
    }
    return true;
  }

 private:
  enum Bit : std::uint8_t { kPosition = 1, kVelocity = 2, kEffort = 4 };

  const char* name(int j) const {
    return j + 1 < static_cast<int>(m_->joint_names.size()) ? m_->joint_names[j + 1].c_str() : "?";
  }

  /// Records the edge of joint j's limit `bit` (outside: now beyond it).
  template <class Record>
  void edge(int j, Bit bit, bool outside, double t, double value, Record& record, const char* what, const char* rel,
            double limit, const char* unit) {
    const bool was = (out_[j] & bit) != 0;
    if (outside == was) return;
    char buf[200];
    if (outside) {
      out_[j] = static_cast<std::uint8_t>(out_[j] | bit);
      std::snprintf(buf, sizeof buf, "joint '%s' %s = %.6g %s %s limit %.6g %s", name(j), what, value, unit, rel, limit,
                    unit);
      record(EventKind::kJointLimitExceeded, t, value, buf);
    } else {
      out_[j] = static_cast<std::uint8_t>(out_[j] & ~bit);
      std::snprintf(buf, sizeof buf, "joint '%s' %s back within its limit %.6g %s", name(j), what, limit, unit);
      record(EventKind::kJointLimitWithin, t, value, buf);
    }
  }

  template <class Record>
  bool rate_check(int j, Bit bit, double value, double limit, double t, Record& record, const char* what,
                  const char* unit, char* why, std::size_t why_size) {
    if (!std::isfinite(limit)) return true;
    edge(j, bit, value > limit, t, value, record, what, ">", limit, unit);
    if (can_fail_ && value > limit * (1.0 + kRateFailMargin)) {
      std::snprintf(why, why_size,
                    "joint '%s' left its %s limit: %s = %.6g %s > %.6g %s by more than %g of it at t = %.6g s "
                    "(robot.limit_policy FAIL)",
                    name(j), bit == kVelocity ? "velocity" : "effort", what, value, unit, limit, unit, kRateFailMargin, t);
      return false;
    }
    return true;
  }

  const SpatialModel* m_ = nullptr;
  LimitPolicy policy_ = LimitPolicy::kMonitor;
  bool can_fail_ = false;
  std::array<std::uint8_t, kMaxJoints> out_{};  ///< per joint: the limits it is outside of (Bit)
};

/// The state sanity check after a step: q (nq), v (nv) finite, every joint rate and the base's rates within
/// kSanityRate. False: why names the first joint (or the base) that is not, with its value.
inline bool state_sane(const SpatialModel& m, const VecQ& q, const VecV& v, double t, char* why, std::size_t why_size) {
  const int n = m.n;
  for (int j = 0; j < n; ++j) {
    const double qj = q[7 + j], qdj = v[6 + j];
    if (!std::isfinite(qj) || !std::isfinite(qdj) || !(std::abs(qdj) <= kSanityRate)) {
      const char* nm = j + 1 < static_cast<int>(m.joint_names.size()) ? m.joint_names[j + 1].c_str() : "?";
      if (std::isfinite(qj) && std::isfinite(qdj))
        std::snprintf(why, why_size,
                      "the state left the sanity bound at t = %.6g s: joint '%s' qd = %.6g (|qd| > %g rad/s or m/s)", t,
                      nm, qdj, kSanityRate);
      else
        std::snprintf(why, why_size, "the state became non-finite at t = %.6g s: joint '%s' q = %.6g, qd = %.6g", t, nm,
                      qj, qdj);
      return false;
    }
  }
  const double vb = v.head<3>().norm(), wb = v.segment<3>(3).norm();
  if (!q.head<7>().allFinite() || !v.head<6>().allFinite()) {
    std::snprintf(why, why_size, "the state became non-finite at t = %.6g s: the base (|v| %.6g m/s, |omega| %.6g rad/s)",
                  t, vb, wb);
    return false;
  }
  if (!(vb <= kSanityRate) || !(wb <= kSanityRate)) {
    std::snprintf(why, why_size,
                  "the state left the sanity bound at t = %.6g s: the base's rate (|v| %.6g m/s, |omega| %.6g rad/s) "
                  "passed %g",
                  t, vb, wb, kSanityRate);
    return false;
  }
  return true;
}

}  // namespace capture::spatial
