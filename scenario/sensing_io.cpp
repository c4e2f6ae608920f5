// Scenario section `sensing`. Present: the
// controller sees the target through a sensor and a Kalman filter
// (core/uncertainty/sensor.h, docs/uncertainty.md "Sensing and the Kalman
// filter"). Rules per proto/capture/v1/scenario.proto message Sensing.
#include <cmath>
#include <string>

#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {
namespace {

// Upper caps (beyond them the models stop meaning anything, or the run is
// not a capture problem any more).
constexpr double kMaxPositionNoise = 10.0;        // [m]
constexpr double kMaxOrientationNoise = 0.5;      // [rad] the EKF's linearisation of the rotation
constexpr double kMaxProcessNoise = 1e3;          // [m^2/s^3]
constexpr double kMaxPriorPosition = 100.0;       // [m]
constexpr double kMaxPriorVelocity = 100.0;       // [m/s] (target.velocity's cap)
constexpr double kMaxPriorOrientation = 0.5;      // [rad]
constexpr double kMaxPriorAngularVelocity = 1.0;  // [rad/s] (|target.angular_velocity|'s cap)

std::string num(double v) {
  std::string s;
  append_double(s, v);
  return s;
}

bool urdf_robot(const v1::Scenario& s) {
  return s.robot().kind_case() == v1::Robot::kUrdf || s.robot().kind_case() == v1::Robot::kUrdfFile;
}

bool tumbling(const v1::Scenario& s) {
  const v1::Vec3& w = s.target().angular_velocity();
  return w.x() != 0.0 || w.y() != 0.0 || w.z() != 0.0;
}

FilterKind resolve_filter(const v1::Scenario& s) {
  switch (s.sensing().filter()) {
    case v1::Sensing::CONSTANT_VELOCITY: return FilterKind::kConstantVelocity;
    case v1::Sensing::RIGID_BODY: return FilterKind::kRigidBody;
    default: break;
  }
  return urdf_robot(s) && (tumbling(s) || s.capture().task() == v1::Capture::POSE) ? FilterKind::kRigidBody
                                                                                     : FilterKind::kConstantVelocity;
}

/// v finite and within (0, hi] (lo_open) or [0, hi]; else an error naming f.
void check(std::vector<FieldError>& out, const std::string& f, double v, bool zero_ok, double hi, const char* unit) {
  if (!std::isfinite(v)) {
    out.push_back({f, "must be a finite number, got " + num(v)});
  } else if (zero_ok ? !(v >= 0.0) : !(v > 0.0)) {
    out.push_back({f, std::string(zero_ok ? "must be >= 0" : "must be > 0") + ", got " + num(v)});
  } else if (v > hi) {
    out.push_back({f, "must be at most " + num(hi) + " " + unit + ", got " + num(v)});
  }
}

}  // namespace

void validate_sensing(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out) {
  if (!s.has_sensing()) return;
  const v1::Sensing& se = s.sensing();
  if (s.capture().method() == v1::Capture::OPEN_LOOP)
    out.push_back({"sensing", "needs a target to sense: capture.method OPEN_LOOP has none"});
  const double dt = s.sim().has_dt() ? s.sim().dt() : SimOptions{}.dt;
  // rate: > 0 and at most one measurement per step.
  if (!std::isfinite(se.rate()) || !(se.rate() > 0.0))
    out.push_back({"sensing.rate", "must be > 0 [Hz] (and finite), got " + num(se.rate())});
  else if (std::isfinite(dt) && dt > 0.0 && se.rate() * dt > 1.0 + 1e-9)
    out.push_back({"sensing.rate", "must be at most 1 / sim.dt = " + num(1.0 / dt) +
                                       " Hz (one measurement per step), got " + num(se.rate())});
  if (se.has_latency()) {
    const double L = se.latency(), T = s.sim().duration();
    if (!std::isfinite(L) || !(L >= 0.0))
      out.push_back({"sensing.latency", "must be >= 0 [s] (and finite), got " + num(L)});
    else if (std::isfinite(T) && !(L < T))
      out.push_back({"sensing.latency", "must be < sim.duration (" + num(T) + " s), got " + num(L)});
  }
  check(out, "sensing.position_noise", se.position_noise(), false, kMaxPositionNoise, "m");
  const FilterKind f = resolve_filter(s);
  const bool rigid = f == FilterKind::kRigidBody;
  if (se.filter() == v1::Sensing::RIGID_BODY && !robot.spatial)
    out.push_back({"sensing.filter", "RIGID_BODY needs a URDF robot (a planar target is a point): use CONSTANT_VELOCITY"});
  if (se.filter() == v1::Sensing::CONSTANT_VELOCITY && robot.spatial && s.capture().task() == v1::Capture::POSE)
    out.push_back({"sensing.filter",
                   "CONSTANT_VELOCITY estimates the grasp point only; capture.task POSE needs the grasp orientation: "
                   "use RIGID_BODY (or leave the filter unspecified)"});
  if (rigid) {
    if (!se.has_orientation_noise())
      out.push_back({"sensing.orientation_noise", "required (> 0 [rad]) with the RIGID_BODY filter"});
    else
      check(out, "sensing.orientation_noise", se.orientation_noise(), false, kMaxOrientationNoise, "rad");
  } else if (se.has_orientation_noise()) {
    out.push_back({"sensing.orientation_noise",
                   "applies to the RIGID_BODY filter only (the CONSTANT_VELOCITY filter measures a point): remove it"});
  }
  if (se.has_process_noise()) check(out, "sensing.process_noise", se.process_noise(), true, kMaxProcessNoise, "m^2/s^3");
  const v1::SensingPrior& p = se.prior();
  if (p.has_position_sigma()) check(out, "sensing.prior.position_sigma", p.position_sigma(), false, kMaxPriorPosition, "m");
  if (p.has_velocity_sigma()) check(out, "sensing.prior.velocity_sigma", p.velocity_sigma(), false, kMaxPriorVelocity, "m/s");
  const char* rb_only = "applies to the RIGID_BODY filter only (the CONSTANT_VELOCITY filter has no orientation): remove it";
  if (p.has_orientation_sigma()) {
    if (rigid) check(out, "sensing.prior.orientation_sigma", p.orientation_sigma(), false, kMaxPriorOrientation, "rad");
    else out.push_back({"sensing.prior.orientation_sigma", rb_only});
  }
  if (p.has_angular_velocity_sigma()) {
    if (rigid)
      check(out, "sensing.prior.angular_velocity_sigma", p.angular_velocity_sigma(), false, kMaxPriorAngularVelocity,
            "rad/s");
    else out.push_back({"sensing.prior.angular_velocity_sigma", rb_only});
  }
}

SensingOptions to_sensing(const v1::Scenario& s) {
  SensingOptions o;
  if (!s.has_sensing()) return o;
  const v1::Sensing& se = s.sensing();
  o.enabled = true;
  o.rate = se.rate();
  if (se.has_latency()) o.latency = se.latency();
  o.position_noise = se.position_noise();
  if (se.has_orientation_noise()) o.orientation_noise = se.orientation_noise();
  if (se.has_process_noise()) o.process_noise = se.process_noise();
  o.seed = se.seed();
  o.filter = resolve_filter(s);
  const v1::SensingPrior& p = se.prior();
  if (p.has_position_sigma()) o.prior_position_sigma = p.position_sigma();
  if (p.has_velocity_sigma()) o.prior_velocity_sigma = p.velocity_sigma();
  if (p.has_orientation_sigma()) o.prior_orientation_sigma = p.orientation_sigma();
  if (p.has_angular_velocity_sigma()) o.prior_angular_velocity_sigma = p.angular_velocity_sigma();
  return o;
}

}  // namespace capture::io
