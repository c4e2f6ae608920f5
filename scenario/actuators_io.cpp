// Scenario section `actuators`. Present (even
// "actuators": {}) = on. URDF robots: each moving joint's URDF <limit effort>
// where > 0 and finite; planar robots: no limit. actuators.joints adds or
// overrides a limit by joint name (URDF joint name; planar "joint_1".."joint_n").
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {
namespace {

std::string planar_joint_name(int i) { return "joint_" + std::to_string(i + 1); }

/// Index (0-based, CSV order) of the moving joint called `name`, -1 if none.
int joint_index(const std::string& name, const spatial::SpatialModel* model, int n) {
  for (int i = 0; i < n; ++i) {
    if (model != nullptr) {
      if (i + 1 < static_cast<int>(model->joint_names.size()) && model->joint_names[i + 1] == name) return i;
    } else if (planar_joint_name(i) == name) {
      return i;
    }
  }
  return -1;
}

std::string joint_list(const spatial::SpatialModel* model, int n) {
  std::string names;
  for (int i = 0; i < n && i < 8; ++i)
    names += (i > 0 ? ", '" : "'") + (model != nullptr ? model->joint_names[i + 1] : planar_joint_name(i)) + "'";
  if (n > 8) names += ", ... (" + std::to_string(n) + " joints)";
  return names;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

void validate_actuators(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out) {
  if (!s.has_actuators()) return;
  const auto& a = s.actuators();
  // A URDF robot whose URDF did not load has its own error; the names cannot be checked then.
  const bool names_known = !robot.spatial || robot.model != nullptr;
  for (int k = 0; k < a.joints_size(); ++k) {
    const auto& e = a.joints(k);
    const std::string p = "actuators.joints[" + std::to_string(k) + "]";
    if (e.joint().empty()) {
      out.push_back({p + ".joint", robot.spatial ? "must name a moving joint of the URDF"
                                                 : "must name a joint: joint_1 .. joint_" + std::to_string(robot.n)});
    } else {
      if (names_known && robot.n > 0 && joint_index(e.joint(), robot.model, robot.n) < 0)
        out.push_back({p + ".joint", "'" + e.joint() + "' is not a moving joint of the robot; its joints: " +
                                         joint_list(robot.model, robot.n)});
      for (int j = 0; j < k; ++j)
        if (a.joints(j).joint() == e.joint()) {
          out.push_back({p + ".joint", "'" + e.joint() + "' is listed twice (each joint at most once; first at actuators.joints[" +
                                           std::to_string(j) + "])"});
          break;
        }
    }
    if (!std::isfinite(e.max_torque()) || !(e.max_torque() > 0.0))
      out.push_back({p + ".max_torque", "must be > 0 and finite [N m] (prismatic [N]), got " + num(e.max_torque())});
  }
}

ActuatorLimits to_actuators(const v1::Scenario& s, const spatial::SpatialModel* model, int n) {
  ActuatorLimits lim;
  if (!s.has_actuators()) return lim;
  lim.enabled = true;
  lim.max_torque.assign(n, std::numeric_limits<double>::infinity());
  if (model != nullptr)
    for (int i = 0; i < n && i + 1 < static_cast<int>(model->limits.size()); ++i) {
      const double e = model->limits[i + 1].effort;
      if (std::isfinite(e) && e > 0.0) lim.max_torque[i] = e;
    }
  for (const auto& e : s.actuators().joints()) {
    const int i = joint_index(e.joint(), model, n);
    if (i >= 0) lim.max_torque[i] = e.max_torque();
  }
  return lim;
}

}  // namespace capture::io
