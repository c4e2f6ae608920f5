// The capture and hold rules, written once for both run
// loops: capture is the first state with |e| and |e_dot| within
// tolerance; from then on every state is checked against the hold band, the
// first one outside records capture_lost; the run ends once the hold time has
// elapsed (captured, and held unless lost). POSE runs add the
// orientation error and its rate to both rules.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "core/run_options.h"
#include "core/summary.h"

namespace capture {

class CaptureMonitor {
 public:
  /// Resolves the hold bands (0: twice the tolerance) and the hold length in steps of dt [s].
  void init(const CaptureOptions& c, double dt) {
    pos_tol_ = c.position_tolerance;
    vel_tol_ = c.velocity_tolerance;
    band_pos_ = c.hold_position_band > 0.0 ? c.hold_position_band : 2.0 * c.position_tolerance;
    band_vel_ = c.hold_velocity_band > 0.0 ? c.hold_velocity_band : 2.0 * c.velocity_tolerance;
    rot_tol_ = c.orientation_tolerance;
    wrot_tol_ = c.angular_velocity_tolerance;
    band_rot_ = c.hold_orientation_band > 0.0 ? c.hold_orientation_band : 2.0 * c.orientation_tolerance;
    band_wrot_ =
        c.hold_angular_velocity_band > 0.0 ? c.hold_angular_velocity_band : 2.0 * c.angular_velocity_tolerance;
    hold_steps_ = std::llround(c.hold / dt);
  }

  /// One state at step `step`, time t [s], errors err_pos [m], err_vel [m/s].
  /// Fills the summary's capture and hold fields (S: Summary or
  /// spatial::SpatialSummary) and records events through record(kind, t,
  /// value, detail). Returns whether the hold time has elapsed (the run ends).
  /// Allocates nothing.
  template <class S, class Record>
  bool update(std::int64_t step, double t, double err_pos, double err_vel, S& summary, Record&& record) {
    const double err[4] = {err_pos, err_vel, 0.0, 0.0};
    return update_impl<false>(step, t, err, summary, record);
  }

  /// POSE: also the orientation error err_rot = |e_R| [rad] and the
  /// angular velocity error err_wrot = |w_ee - w_grasp| [rad/s]. Capture needs
  /// all four within tolerance; the hold checks all four against their bands
  /// (the first outside records capture_lost, naming it). Also fills S's
  /// capture_orientation_error, capture_angular_velocity_error,
  /// hold_max_orientation_error, hold_max_angular_velocity_error.
  template <class S, class Record>
  bool update(std::int64_t step, double t, double err_pos, double err_vel, double err_rot, double err_wrot,
              S& summary, Record&& record) {
    const double err[4] = {err_pos, err_vel, err_rot, err_wrot};
    return update_impl<true>(step, t, err, summary, record);
  }

  bool lost() const { return lost_; }
  /// A grasp (RIGID weld, COMPLIANT spring) holds the target from now on: the
  /// hold band no longer decides `held` (the grasp's own limits do, in the
  /// engine); the hold's peak errors are still recorded (under COMPLIANT, the
  /// spring's deflection).
  void grasped() { band_checked_ = false; }
  /// The grasp let go (grasp_lost): the hold band is checked again.
  void released() { band_checked_ = true; }
  std::int64_t capture_step() const { return capture_step_; }

 private:
  /// err = {|e|, |e_dot|, |e_R|, |w_ee - w_grasp|}; kRot: the last two count (and fill their summary fields).
  /// With kRot false the behaviour, events and strings are the position-only rules', unchanged.
  template <bool kRot, class S, class Record>
  bool update_impl(std::int64_t step, double t, const double (&err)[4], S& summary, Record& record) {
    const double tol[4] = {pos_tol_, vel_tol_, rot_tol_, wrot_tol_};
    const double band[4] = {band_pos_, band_vel_, band_rot_, band_wrot_};
    constexpr int kErrors = kRot ? 4 : 2;
    bool within = true;
    for (int i = 0; i < kErrors; ++i) within = within && err[i] <= tol[i];
    if (!summary.captured && within) {
      summary.captured = true;
      summary.capture_time = t;
      summary.capture_position_error = err[0];
      summary.capture_velocity_error = err[1];
      if constexpr (kRot) {
        summary.capture_orientation_error = err[2];
        summary.capture_angular_velocity_error = err[3];
      }
      capture_step_ = step;
      record(EventKind::kCaptured, t, t,
             kRot ? "end-effector frame within tolerance of the grasp frame" : "end-effector within tolerance of the target");
    }
    if (capture_step_ >= 0) {  // the hold, from the capture state on: checked against the band at every step
      summary.hold_max_position_error = std::max(summary.hold_max_position_error, err[0]);
      summary.hold_max_velocity_error = std::max(summary.hold_max_velocity_error, err[1]);
      if constexpr (kRot) {
        summary.hold_max_orientation_error = std::max(summary.hold_max_orientation_error, err[2]);
        summary.hold_max_angular_velocity_error = std::max(summary.hold_max_angular_velocity_error, err[3]);
      }
      int out = -1;  // the first error outside its band
      for (int i = 0; i < kErrors && out < 0; ++i)
        if (err[i] > band[i]) out = i;
      if (!lost_ && band_checked_ && out >= 0) {
        static constexpr const char* kName[4] = {"|e|", "|e_dot|", "|e_R|", "|w_ee - w_grasp|"};
        static constexpr const char* kUnit[4] = {"m", "m/s", "rad", "rad/s"};
        lost_ = true;
        summary.capture_lost_time = t;
        summary.capture_lost_position_error = err[0];
        summary.capture_lost_velocity_error = err[1];
        char buf[200];
        std::snprintf(buf, sizeof buf, "capture lost: %s = %.4g %s left the hold band %.4g %s at t = %.6g s",
                      kName[out], err[out], kUnit[out], band[out], kUnit[out], t);
        record(EventKind::kCaptureLost, t, err[out], buf);
      }
    }
    const bool held = capture_step_ >= 0 && step >= capture_step_ + hold_steps_;  // the hold time has elapsed
    if (held) summary.held = !lost_;
    return held;
  }

  double pos_tol_ = 0.0, vel_tol_ = 0.0;    ///< [m], [m/s] capture tolerance
  double band_pos_ = 0.0, band_vel_ = 0.0;  ///< [m], [m/s] resolved hold band
  double rot_tol_ = 0.0, wrot_tol_ = 0.0;   ///< [rad], [rad/s] POSE capture tolerance
  double band_rot_ = 0.0, band_wrot_ = 0.0; ///< [rad], [rad/s] POSE resolved hold band
  std::int64_t hold_steps_ = 0, capture_step_ = -1;
  bool lost_ = false;
  bool band_checked_ = true;  ///< false once a grasp holds the target
};

}  // namespace capture
