// Spatial open-loop run loop: see simulator.h.
#include "core/spatial/simulator.h"

#include <cmath>
#include <cstdio>

namespace capture::spatial {
namespace {

constexpr double kTwoPi = 6.283185307179586;

Quaterniond as_quat(const Eigen::Vector4d& q) { return Quaterniond(q[0], q[1], q[2], q[3]); }

}  // namespace

double JointTorqueProfile::at(double t) const { return offset + amplitude * std::sin(kTwoPi * frequency * t + phase); }

double rotation_angle(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Quaterniond d = as_quat(a).conjugate() * as_quat(b);
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

SpatialSimulator::SpatialSimulator(SpatialScenario scenario) : sc_(std::move(scenario)), ws_(sc_.model) {
  const SpatialModel& m = sc_.model;
  n_ = m.n;
  const double dt = sc_.sim.dt;
  total_steps_ = std::llround(sc_.sim.duration / dt);
  out_stride_ = sc_.sim.output_rate > 0 ? std::max<std::int64_t>(1, std::llround(1.0 / (sc_.sim.output_rate * dt))) : 1;
  q_ = sc_.q0;
  v_ = sc_.v0;
  for (auto& x : qk_) x.setZero(m.nq());
  for (auto& x : vk_) x.setZero(m.nv());
  qtmp_.setZero(m.nq());
  vtmp_.setZero(m.nv());
  tau_.setZero(n_);
  for (VecV* x : {&sample_.q, &sample_.dq, &sample_.ddq, &sample_.tau}) x->setZero(n_);
  summary_.max_abs_dq.setZero(n_);
  summary_.max_abs_ddq.setZero(n_);
  summary_.events.reserve(kMaxEvents);
  quat0_ = q_.segment<4>(3);
  mom0_ = momentum_about_com(m, q_, v_, ws_);  // L about the system CoM: no p_b x P lever far from the origin
}

void SpatialSimulator::rhs(double t, const VecQ& q, const VecV& v, VecQ& qdot, VecV& vdot, double& sdot) {
  const SpatialModel& m = sc_.model;
  for (int j = 0; j < n_; ++j) tau_[j] = sc_.torques[j].at(t);
  forward_dynamics(m, q, v, tau_, ws_);  // leaves ws_.X_world and ws_.v_body at (q, v)
  vdot = ws_.vdot;
  config_rate(m, q, v, qdot);
  sdot = frame_point(m, ws_, sc_.ee_frame, sc_.ee_offset).velocity.norm();
  reaction_ = base_reaction(m, q, v, vdot);
  const double T = reaction_.moment.norm();
  summary_.max_abs_reaction_torque = std::max(summary_.max_abs_reaction_torque, T);
  summary_.max_abs_reaction_force = std::max(summary_.max_abs_reaction_force, reaction_.force.norm());
  sum_T2_ += T * T;
  ++summary_.stages;
}

void SpatialSimulator::fill_sample(double t) {
  SpatialSample& s = sample_;
  const VecV& vd = vk_[0];
  s.t = t;
  s.base_position = q_.head<3>();
  s.base_quat = q_.segment<4>(3);
  s.base_velocity = v_.head<3>();
  s.base_omega = v_.segment<3>(3);
  s.base_acceleration = vd.head<3>();
  s.base_alpha = vd.segment<3>(3);
  s.q = q_.tail(n_);
  s.dq = v_.tail(n_);
  s.ddq = vd.tail(n_);
  s.tau = tau_;  // stage 1 evaluated the profile at t
  s.reaction_force = reaction_.force;  // stage 1's reaction, at (q, v, vdot) of the row
  s.reaction_moment = reaction_.moment;
  s.s = s_;
}

void SpatialSimulator::fill_sample_end_effector() {
  SpatialSample& s = sample_;
  // Runs the kinematics at (q_, v_) again and the acceleration pass (its contract); rows only.
  const PointState ee = frame_point_acceleration(sc_.model, q_, v_, vk_[0], ws_, sc_.ee_frame, sc_.ee_offset);
  s.ee_position = ee.position;
  s.ee_velocity = ee.velocity;
  s.ee_acceleration = ee.acceleration;
  s.ds = s.ee_velocity.norm();
  s.dds = s.ds > kDsRest ? s.ee_velocity.dot(s.ee_acceleration) / s.ds : s.ee_acceleration.norm();
}

void SpatialSimulator::record_event(EventKind kind, double t, double value, const char* detail) {
  if (summary_.events.size() >= kMaxEvents) {
    ++summary_.events_dropped;
    return;
  }
  Event e;
  e.t = t;
  e.kind = kind;
  e.value = value;
  std::snprintf(e.detail.data(), e.detail.size(), "%s", detail);
  summary_.events.push_back(e);
}

void SpatialSimulator::flush_events(SpatialSink& sink) {
  for (; events_sent_ < summary_.events.size(); ++events_sent_) sink.on_event(summary_.events[events_sent_]);
}

void SpatialSimulator::finish(Outcome o, double t) {
  summary_.outcome = o;
  summary_.final_time = t;
  summary_.steps = step_;
  if (std::isfinite(s_)) summary_.ee_path_length = s_;
  if (q_.allFinite() && v_.allFinite()) {
    summary_.final_attitude_error = rotation_angle(quat0_, q_.segment<4>(3));
    summary_.final_base_rate = v_.segment<3>(3).norm();
  }
  summary_.rms_reaction_torque = summary_.stages > 0 ? std::sqrt(sum_T2_ / static_cast<double>(summary_.stages)) : 0.0;
}

void SpatialSimulator::fail(double t, const char* reason) {
  record_event(EventKind::kFailed, t, 0.0, reason);
  std::snprintf(summary_.failure.data(), summary_.failure.size(), "%s", reason);
  finish(Outcome::kFailed, t);
}

bool SpatialSimulator::step(SpatialSink& sink) {
  flush_events(sink);
  if (finished()) return false;
  const SpatialModel& m = sc_.model;
  const double dt = sc_.sim.dt;
  const double t = static_cast<double>(step_) * dt;
  if (!sink.on_step(t)) {
    record_event(EventKind::kCancelled, t, 0.0, "cancelled");
    finish(Outcome::kCancelled, t);
    flush_events(sink);
    return false;
  }
  // Stage 1 at the state (t, q, v): also the row.
  rhs(t, q_, v_, qk_[0], vk_[0], sk_[0]);
  if (!vk_[0].allFinite()) {
    fail(t, "the dynamics produced a non-finite acceleration");
    flush_events(sink);
    return false;
  }
  fill_sample(t);
  const Momentum mom = momentum_about_com(m, q_, v_, ws_);
  summary_.linear_momentum_drift = std::max(summary_.linear_momentum_drift, (mom.linear - mom0_.linear).norm());
  summary_.angular_momentum_drift = std::max(summary_.angular_momentum_drift, (mom.angular - mom0_.angular).norm());
  summary_.base_attitude_drift = std::max(summary_.base_attitude_drift, rotation_angle(quat0_, sample_.base_quat));
  summary_.max_abs_dq = summary_.max_abs_dq.cwiseMax(sample_.dq.cwiseAbs());
  summary_.max_abs_ddq = summary_.max_abs_ddq.cwiseMax(sample_.ddq.cwiseAbs());
  summary_.ee_path_length = s_;
  const double abs_qd_sum = sample_.dq.lpNorm<1>();
  if (step_ > 0) summary_.joint_travel += 0.5 * dt * (abs_qd_sum_prev_ + abs_qd_sum);
  abs_qd_sum_prev_ = abs_qd_sum;
  const bool last = step_ >= total_steps_;
  if (step_ % out_stride_ == 0 || last) {
    fill_sample_end_effector();
    sink.on_sample(sample_);
  }
  if (last) {
    finish(Outcome::kCompleted, t);
    flush_events(sink);
    return false;
  }
  // Stages 2-4.
  const double h2 = 0.5 * dt;
  const double hs[3] = {h2, h2, dt};
  for (int k = 1; k < 4; ++k) {
    qtmp_ = q_ + hs[k - 1] * qk_[k - 1];
    vtmp_ = v_ + hs[k - 1] * vk_[k - 1];
    rhs(t + hs[k - 1], qtmp_, vtmp_, qk_[k], vk_[k], sk_[k]);
  }
  const Eigen::Vector4d quat_prev = q_.segment<4>(3);
  q_ += (dt / 6.0) * (qk_[0] + 2.0 * qk_[1] + 2.0 * qk_[2] + qk_[3]);
  v_ += (dt / 6.0) * (vk_[0] + 2.0 * vk_[1] + 2.0 * vk_[2] + vk_[3]);
  s_ += (dt / 6.0) * (sk_[0] + 2.0 * sk_[1] + 2.0 * sk_[2] + sk_[3]);
  ++step_;
  const double qn = q_.segment<4>(3).norm();
  if (!(qn > 0.0) || !q_.allFinite() || !v_.allFinite()) {
    fail(t + dt, "the state became non-finite");
    flush_events(sink);
    return false;
  }
  q_.segment<4>(3) /= qn;
  // Sign continuity in time (q and -q are the same attitude): RK4 moves the
  // quaternion by P(h Omega / 2) quat_prev, P the 4th-order Taylor polynomial
  // of exp, whose scalar part 1 - x^2/2 + x^4/24 (x = |omega| dt / 2) is
  // negative for |omega| dt in about (3.2, 6.2) rad: only a step far too
  // coarse for the spin flips the sign, and this undoes it.
  if (q_.segment<4>(3).dot(quat_prev) < 0.0) q_.segment<4>(3) = -q_.segment<4>(3);
  flush_events(sink);
  return true;
}

const SpatialSummary& SpatialSimulator::run(SpatialSink& sink) {
  while (step(sink)) {
  }
  return summary_;
}

}  // namespace capture::spatial
