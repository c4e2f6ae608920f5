// joint torque limits on the plant (docs/uncertainty.md
// "Actuators"). Both engines call this between the controller's inverse
// dynamics (the commanded torque) and the plant's forward dynamics:
//   tau_applied_i = clamp(tau_cmd_i, -max_torque_i, +max_torque_i)
// in every integrator stage, and for held (digital) torques at the control
// instant (the held torque is the saturated one). A joint is saturated when
// |tau_cmd_i| > max_torque_i (its applied torque is then exactly +-max_torque_i).
// The saturation state, its events and time_saturated are judged on each
// step's first stage (the state and torque of the trajectory row): at every
// step when the controller is continuous, at the control instants when digital
// (held in between). Off (ActuatorLimits::enabled false): the engines skip it.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/summary.h"
#include "core/uncertainty/options.h"

namespace capture {

class TorqueSaturation {
 public:
  /// Construction time only (allocates): the limits (n, +inf = no limit) and
  /// each joint's name for the event details (URDF name or "joint_i").
  void init(const ActuatorLimits& limits, std::vector<std::string> joint_names);
  bool enabled() const { return enabled_; }
  int n() const { return static_cast<int>(limit_.size()); }
  double limit(int i) const { return limit_[i]; }

  /// Clamps tau (n) in place at the limits. row: this is a step's first
  /// stage at a control instant: the saturation state (and the commanded
  /// torques, for the events) is taken from it. Allocates nothing.
  void apply(Eigen::Ref<Eigen::VectorXd> tau, bool row);

  /// Once per step after its first stage: the enter/leave events at t
  /// (value: the commanded torque [N m]; detail names the joint) and
  /// time_saturated += dt while any joint is saturated. Allocates nothing.
  template <class Record>
  void update(double t, double dt, UncertaintyFigures& fig, Record&& record) {
    bool any = false;
    for (int i = 0; i < n(); ++i) {
      if (now_[i] != was_[i]) {
        char buf[200];
        if (now_[i]) {
          format_enter(i, buf, sizeof buf);
          record(EventKind::kTorqueSaturatedEnter, t, cmd_[i], buf);
          ++fig.saturation_events;
        } else {
          format_leave(i, buf, sizeof buf);
          record(EventKind::kTorqueSaturatedLeave, t, cmd_[i], buf);
        }
        was_[i] = now_[i];
      }
      any = any || now_[i];
    }
    if (any) fig.time_saturated += dt;
  }

 private:
  void format_enter(int i, char* buf, std::size_t size) const;
  void format_leave(int i, char* buf, std::size_t size) const;

  bool enabled_ = false;
  std::vector<double> limit_;  ///< [N m] (prismatic [N]) per joint
  std::vector<double> cmd_;    ///< [N m] the last row's commanded torques
  std::vector<char> now_, was_;
  std::vector<std::string> names_;
};

}  // namespace capture
