// joint torque saturation, see actuators.h.
#include "core/uncertainty/actuators.h"

#include <cmath>
#include <cstdio>

namespace capture {

void TorqueSaturation::init(const ActuatorLimits& limits, std::vector<std::string> joint_names) {
  enabled_ = limits.enabled;
  if (!enabled_) return;
  limit_ = limits.max_torque;
  const std::size_t n = limit_.size();
  cmd_.assign(n, 0.0);
  now_.assign(n, 0);
  was_.assign(n, 0);
  names_ = std::move(joint_names);
  names_.resize(n);
}

void TorqueSaturation::apply(Eigen::Ref<Eigen::VectorXd> tau, bool row) {
  const int m = std::min<int>(n(), static_cast<int>(tau.size()));
  for (int i = 0; i < m; ++i) {
    const double L = limit_[i];
    const double c = tau[i];
    const bool sat = std::abs(c) > L;  // NaN: not saturated (the step fails on its non-finite torque)
    if (sat) tau[i] = std::copysign(L, c);
    if (row) {
      cmd_[i] = c;
      now_[i] = sat;
    }
  }
}

void TorqueSaturation::format_enter(int i, char* buf, std::size_t size) const {
  std::snprintf(buf, size, "%s: commanded torque beyond its limit %.6g, applied at the limit; value = commanded [N m]",
                names_[i].c_str(), limit_[i]);
}

void TorqueSaturation::format_leave(int i, char* buf, std::size_t size) const {
  std::snprintf(buf, size, "%s: back within its torque limit %.6g; value = commanded [N m]", names_[i].c_str(),
                limit_[i]);
}

}  // namespace capture
