// The capture and hold rules (issue 13 item 1), written once for both run
// loops (issue 15): capture is the first state with |e| and |e_dot| within
// tolerance; from then on every state is checked against the hold band, the
// first one outside records capture_lost; the run ends once the hold time has
// elapsed (captured, and held unless lost).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "core/planar/scenario.h"
#include "core/summary.h"

namespace capture {

class CaptureMonitor {
 public:
  /// Resolves the hold band (0: twice the tolerance) and the hold length in steps of dt [s].
  void init(const CaptureOptions& c, double dt) {
    pos_tol_ = c.position_tolerance;
    vel_tol_ = c.velocity_tolerance;
    band_pos_ = c.hold_position_band > 0.0 ? c.hold_position_band : 2.0 * c.position_tolerance;
    band_vel_ = c.hold_velocity_band > 0.0 ? c.hold_velocity_band : 2.0 * c.velocity_tolerance;
    hold_steps_ = std::llround(c.hold / dt);
  }

  /// One state at step `step`, time t [s], errors err_pos [m], err_vel [m/s].
  /// Fills the summary's capture and hold fields (S: Summary or
  /// spatial::SpatialSummary) and records events through record(kind, t,
  /// value, detail). Returns whether the hold time has elapsed (the run ends).
  /// Allocates nothing.
  template <class S, class Record>
  bool update(std::int64_t step, double t, double err_pos, double err_vel, S& summary, Record&& record) {
    if (!summary.captured && err_pos <= pos_tol_ && err_vel <= vel_tol_) {
      summary.captured = true;
      summary.capture_time = t;
      summary.capture_position_error = err_pos;
      summary.capture_velocity_error = err_vel;
      capture_step_ = step;
      record(EventKind::kCaptured, t, t, "end-effector within tolerance of the target");
    }
    if (capture_step_ >= 0) {  // the hold, from the capture state on: checked against the band at every step
      summary.hold_max_position_error = std::max(summary.hold_max_position_error, err_pos);
      summary.hold_max_velocity_error = std::max(summary.hold_max_velocity_error, err_vel);
      const bool pos_out = err_pos > band_pos_;
      if (!lost_ && (pos_out || err_vel > band_vel_)) {
        lost_ = true;
        summary.capture_lost_time = t;
        summary.capture_lost_position_error = err_pos;
        summary.capture_lost_velocity_error = err_vel;
        char buf[200];
        std::snprintf(buf, sizeof buf, "capture lost: %s = %.4g %s left the hold band %.4g %s at t = %.6g s",
                      pos_out ? "|e|" : "|e_dot|", pos_out ? err_pos : err_vel, pos_out ? "m" : "m/s",
                      pos_out ? band_pos_ : band_vel_, pos_out ? "m" : "m/s", t);
        record(EventKind::kCaptureLost, t, pos_out ? err_pos : err_vel, buf);
      }
    }
    const bool held = capture_step_ >= 0 && step >= capture_step_ + hold_steps_;  // the hold time has elapsed
    if (held) summary.held = !lost_;
    return held;
  }

  bool lost() const { return lost_; }
  std::int64_t capture_step() const { return capture_step_; }

 private:
  double pos_tol_ = 0.0, vel_tol_ = 0.0;    ///< [m], [m/s] capture tolerance
  double band_pos_ = 0.0, band_vel_ = 0.0;  ///< [m], [m/s] resolved hold band
  std::int64_t hold_steps_ = 0, capture_step_ = -1;
  bool lost_ = false;
};

}  // namespace capture
