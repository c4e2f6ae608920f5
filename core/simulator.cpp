#include "core/simulator.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/dynamics.h"
#include "core/kinematics.h"

namespace capture {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kApproach: return "APPROACH";
    case Phase::kHold: return "HOLD";
    case Phase::kCaptured: return "CAPTURED";
  }
  return "?";
}

Simulator::Simulator(Scenario scenario) : sc_(std::move(scenario)) {
  const Model& m = sc_.model;
  n_ = m.n();
  nv_ = m.nv();
  ws_ = make_workspace(m);
  const double dt = sc_.sim.dt;
  total_steps_ = std::llround(sc_.sim.duration / dt);
  out_stride_ = sc_.sim.output_rate > 0 ? std::max<std::int64_t>(1, std::llround(1.0 / (sc_.sim.output_rate * dt))) : 1;
  ctrl_stride_ = sc_.sim.control_rate > 0 ? std::max<std::int64_t>(1, std::llround(1.0 / (sc_.sim.control_rate * dt))) : 0;
  h_ctrl_ = ctrl_stride_ > 0 ? static_cast<double>(ctrl_stride_) * dt : dt;
  hold_steps_ = std::llround(sc_.capture.hold / dt);
  parametric_ = sc_.capture.method == CaptureMethod::kParametric;
  hold_band_pos_ = sc_.capture.hold_position_band > 0.0 ? sc_.capture.hold_position_band
                                                         : 2.0 * sc_.capture.position_tolerance;
  hold_band_vel_ = sc_.capture.hold_velocity_band > 0.0 ? sc_.capture.hold_velocity_band
                                                         : 2.0 * sc_.capture.velocity_tolerance;
  target_velocity_ = sc_.target.velocity();

  const int ns = 2 * nv_ + 1;
  for (VecS* v : {&y_, &k1_, &k2_, &k3_, &k4_, &ytmp_}) v->setZero(ns);
  for (VecX* v : {&pos_, &vel_}) v->setZero(nv_);
  for (VecX* v : {&lo_, &hi_, &tau_hold_}) v->setZero(n_);
  for (Stage* s : {&row_, &stage_}) {
    s->qdd_cmd.setZero(n_);
    s->tau.setZero(n_);
    s->vel_dot.setZero(nv_);
  }
  for (VecX* v : {&sample_.q, &sample_.dq, &sample_.ddq, &sample_.tau}) v->setZero(n_);
  summary_.events.reserve(kMaxEvents);
  summary_.max_abs_dq.setZero(n_);
  summary_.max_abs_ddq.setZero(n_);

  const InitialState& in = sc_.initial;
  y_.head<3>() = in.base_pose;
  y_.segment(3, n_) = in.q;
  y_.segment(nv_, 3) = in.base_velocity;
  if (in.qd.size() == n_) y_.segment(nv_ + 3, n_) = in.qd;

  pos_ = y_.head(nv_);
  vel_ = y_.segment(nv_, nv_);
  forward_kinematics(m, ws_, pos_, vel_);
  compute_dynamics(m, ws_);
  const Momentum mom = momentum(ws_);
  theta0_ = in.base_pose[2];
  p0_ = mom.linear;
  L0_ = mom.angular_world;

  if (n_ < min_links(sc_.solver.kind)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "solver %s needs at least %d links for the 2-D position task; the model has %d",
                  to_string(sc_.solver.kind), min_links(sc_.solver.kind), n_);
    fail(0.0, buf);
    return;
  }
  if (sc_.solver.kind == SolverKind::kWeighted) {
    const int rows = (sc_.solver.torque_weight != 0.0 ? 1 : 0) + (sc_.solver.force_weight != 0.0 ? 2 : 0);
    if (n_ - 2 < rows) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "%d redundant DOF against %d weighted reaction components: the reaction is minimised, "
                    "not zeroed (zeroing all three needs n >= 5)",
                    n_ - 2, rows);
      record_event(EventKind::kRedundancyDeficit, 0.0, n_ - 2, buf);
    }
  }
  if (parametric_) {
    const Vector2d com = system_com(m, ws_);
    const PlanOutcome po = plan_half_circle(sc_.target, ws_.r_ee_world, 0.0, virtual_workspace(m), com,
                                            mom.linear / m.total_mass(), theta0_, plan_);
    if (po.error != PlanError::kNone) {
      fail(0.0, po.reason.data());
      return;
    }
    record_event(EventKind::kPlanned, 0.0, plan_.t_capture, "half circle planned; value = capture time [s]");
    if (plan_.delay > 0.0) record_event(EventKind::kStartDelayed, 0.0, plan_.delay, "start delayed so that sdot >= 0");
  }
}

void Simulator::record_event(EventKind kind, double t, double value, const char* detail) {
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

void Simulator::flush_events(SimulationSink& sink) {
  for (; events_sent_ < summary_.events.size(); ++events_sent_) sink.on_event(summary_.events[events_sent_]);
}

void Simulator::fail(double t, const char* reason) {
  record_event(EventKind::kFailed, t, 0.0, reason);
  std::snprintf(summary_.failure.data(), summary_.failure.size(), "%s", reason);
  finish(Outcome::kFailed, t);
}

void Simulator::finish(Outcome o, double t) {
  summary_.outcome = o;
  summary_.final_time = t;
  summary_.steps = step_;
  if (std::isfinite(y_[2 * nv_])) summary_.ee_path_length = y_[2 * nv_];  // else: the last finite value
  summary_.rms_reaction_torque = summary_.stages > 0 ? std::sqrt(sum_T2_ / static_cast<double>(summary_.stages)) : 0.0;
}

Vector2d Simulator::controller(double t) const {
  const Vector2d& x = ws_.r_ee_world;
  const Vector2d& v = ws_.v_ee_world;
  if (parametric_ && t < plan_.t_capture) {
    const PathSample ref = evaluate(plan_, t);
    return ref.a + sc_.capture.path_kp * (ref.x - x) + sc_.capture.path_kd * (ref.v - v);
  }
  // Free-shape law (paper Eq. 8 with the target's acceleration, zero here).
  return -sc_.capture.kp * (x - target_position(t)) - sc_.capture.kd * (v - target_velocity_);
}

bool Simulator::rhs(double t, const VecS& y, VecS& ydot, Stage& st, bool control) {
  const Model& m = sc_.model;
  pos_ = y.head(nv_);
  vel_ = y.segment(nv_, nv_);
  forward_kinematics(m, ws_, pos_, vel_);
  compute_dynamics(m, ws_);
  if (control) {
    generalized_jacobian(m, ws_);
    const Vector2d xdd = controller(t);
    if (sc_.solver.kind == SolverKind::kLSEI)
      acceleration_bounds(m, pos_.tail(n_), vel_.tail(n_), h_ctrl_, lo_, hi_);
    st.status = solve_ik(sc_.solver, ws_, xdd, lo_, hi_, st.qdd_cmd, st.report);
    if (st.status != SolveStatus::kOk) return false;
    Vector3d a_base;
    inverse_dynamics_free_floating(m, ws_, st.qdd_cmd, a_base, st.tau);
    tau_hold_ = st.tau;
  } else {
    st.tau = tau_hold_;
    st.report = flags_;
  }
  st.vel_dot = forward_dynamics(m, ws_, st.tau);
  ydot.head(nv_) = vel_;
  ydot.segment(nv_, nv_) = st.vel_dot;
  ydot[2 * nv_] = ws_.v_ee_world.norm();
  st.reaction = base_reaction(m, st.vel_dot);
  ++summary_.stages;
  const double T = st.reaction[0];
  if (!st.reaction.allFinite()) return true;  // the step fails on its state; the figures stay finite
  summary_.max_abs_reaction_torque = std::max(summary_.max_abs_reaction_torque, std::abs(T));
  row_peak_T_ = std::max(row_peak_T_, std::abs(T));
  sum_T2_ += T * T;
  summary_.max_abs_reaction_force = std::max(summary_.max_abs_reaction_force, st.reaction.tail<2>().norm());
  return true;
}

void Simulator::update_flags(double t, const SolverReport& r) {
  auto edge = [&](bool now, bool& was, EventKind on, EventKind off, double value, const char* what) {
    if (now != was) record_event(now ? on : off, t, value, now ? what : "");
    was = now;
  };
  edge(r.task_damped, flags_.task_damped, EventKind::kTaskSingularityEnter, EventKind::kTaskSingularityLeave,
       r.task_sigma, "J* near singular: pseudoinverse damped, task tracking degrades; value = sigma_min [m]");
  edge(r.reaction_damped, flags_.reaction_damped, EventKind::kReactionSingularityEnter,
       EventKind::kReactionSingularityLeave, r.reaction_sigma,
       "algorithmic singularity: task kept, reaction allowed to rise; value = sigma of R P");
  edge(r.bounds_active, flags_.bounds_active, EventKind::kBoundsActive, EventKind::kBoundsInactive, 0.0,
       "LSEI acceleration bounds active");
  edge(r.reaction_raised, flags_.reaction_raised, EventKind::kReactionRaised, EventKind::kReactionRestored,
       std::abs(row_.reaction[0]), "LSEI: bounds forbid zero reaction; value = |T| [N m]");
}

void Simulator::fill_sample(double t, const Stage& st) {
  Sample& s = sample_;
  s.t = t;
  s.base_pose = y_.head<3>();
  s.base_velocity = y_.segment<3>(nv_);
  s.base_acceleration = st.vel_dot.head<3>();
  s.q = y_.segment(3, n_);
  s.dq = y_.segment(nv_ + 3, n_);
  s.ddq = st.vel_dot.tail(n_);
  s.tau = st.tau;
  s.ee_position = ws_.r_ee_world;
  s.ee_velocity = ws_.v_ee_world;
  s.target_position = target_position(t);
  s.target_velocity = target_velocity_;
  s.reaction = st.reaction;
  s.s = y_[2 * nv_];
  s.ds = ws_.v_ee_world.norm();
  const Vector2d a_ee = ws_.J_ee * st.vel_dot + ws_.Jdot_v;
  s.dds = s.ds > kDsRest ? ws_.v_ee_world.dot(a_ee) / s.ds : a_ee.norm();
  s.err_pos = (s.ee_position - s.target_position).norm();
  s.err_vel = (s.ee_velocity - s.target_velocity).norm();
  s.phase = summary_.captured ? Phase::kHold : Phase::kApproach;
}

bool Simulator::step(SimulationSink& sink) {
  flush_events(sink);
  if (finished()) return false;
  const double dt = sc_.sim.dt;
  const double t = static_cast<double>(step_) * dt;
  if (!sink.on_step(t)) {
    record_event(EventKind::kCancelled, t, 0.0, "cancelled");
    finish(Outcome::kCancelled, t);
    flush_events(sink);
    return false;
  }
  const bool continuous = ctrl_stride_ == 0;
  const bool control_now = continuous || step_ % ctrl_stride_ == 0;

  // Stage 1 at the state y(t): also the row and the observations at t.
  if (!rhs(t, y_, k1_, row_, control_now)) {
    char buf[200];
    if (row_.status == SolveStatus::kBoundsInconsistent)
      std::snprintf(buf, sizeof buf, "LSEI: the acceleration bounds of joint %d cross (qdd_lo > qdd_hi) at t = %.6g s",
                    row_.report.infeasible_joint + 1, t);
    else
      std::snprintf(buf, sizeof buf, "LSEI: no joint acceleration within the bounds meets the task at t = %.6g s", t);
    fail(t, buf);
    flush_events(sink);
    return false;
  }
  if (!row_.vel_dot.allFinite() || !row_.tau.allFinite()) {
    fail(t, "the controller produced a non-finite joint acceleration or torque");
    flush_events(sink);
    return false;
  }
  if (control_now) {
    update_flags(t, row_.report);
    summary_.min_task_sigma = std::min(summary_.min_task_sigma, row_.report.task_sigma);
    if (sc_.solver.kind != SolverKind::kLS)
      summary_.min_reaction_sigma = std::min(summary_.min_reaction_sigma, row_.report.reaction_sigma_relative);
  }

  fill_sample(t, row_);
  summary_.ee_path_length = y_[2 * nv_];
  const Momentum mom = momentum(ws_);
  summary_.base_attitude_drift = std::max(summary_.base_attitude_drift, std::abs(y_[2] - theta0_));
  summary_.linear_momentum_drift = std::max(summary_.linear_momentum_drift, (mom.linear - p0_).norm());
  summary_.angular_momentum_drift = std::max(summary_.angular_momentum_drift, std::abs(mom.angular_world - L0_));
  summary_.max_abs_dq = summary_.max_abs_dq.cwiseMax(sample_.dq.cwiseAbs());
  summary_.max_abs_ddq = summary_.max_abs_ddq.cwiseMax(sample_.ddq.cwiseAbs());
  if (!summary_.captured && sample_.err_pos <= sc_.capture.position_tolerance &&
      sample_.err_vel <= sc_.capture.velocity_tolerance) {
    summary_.captured = true;
    summary_.capture_time = t;
    summary_.capture_position_error = sample_.err_pos;
    summary_.capture_velocity_error = sample_.err_vel;
    capture_step_ = step_;
    record_event(EventKind::kCaptured, t, t, "end-effector within tolerance of the target");
  }
  if (capture_step_ >= 0) {  // the hold, from the capture state on: checked against the band at every step
    summary_.hold_max_position_error = std::max(summary_.hold_max_position_error, sample_.err_pos);
    summary_.hold_max_velocity_error = std::max(summary_.hold_max_velocity_error, sample_.err_vel);
    const bool pos_out = sample_.err_pos > hold_band_pos_;
    if (!capture_lost_ && (pos_out || sample_.err_vel > hold_band_vel_)) {
      capture_lost_ = true;
      summary_.capture_lost_time = t;
      summary_.capture_lost_position_error = sample_.err_pos;
      summary_.capture_lost_velocity_error = sample_.err_vel;
      char buf[200];
      std::snprintf(buf, sizeof buf, "capture lost: %s = %.4g %s left the hold band %.4g %s at t = %.6g s",
                    pos_out ? "|e|" : "|e_dot|", pos_out ? sample_.err_pos : sample_.err_vel, pos_out ? "m" : "m/s",
                    pos_out ? hold_band_pos_ : hold_band_vel_, pos_out ? "m" : "m/s", t);
      record_event(EventKind::kCaptureLost, t, pos_out ? sample_.err_pos : sample_.err_vel, buf);
    }
  }
  const bool held = capture_step_ >= 0 && step_ >= capture_step_ + hold_steps_;  // the hold time has elapsed
  const bool last = step_ >= total_steps_ || held;
  if (held) summary_.held = !capture_lost_;
  if (held && !capture_lost_) sample_.phase = Phase::kCaptured;
  sample_.reaction_torque_peak = row_peak_T_;
  sink.on_state(sample_);
  if (step_ % out_stride_ == 0 || last) {
    sink.on_sample(sample_);
    row_peak_T_ = 0.0;
  }
  if (last) {
    finish(Outcome::kCompleted, t);
    flush_events(sink);
    return false;
  }

  // Stages 2-4.
  const double h2 = 0.5 * dt;
  ytmp_ = y_ + h2 * k1_;
  bool ok = rhs(t + h2, ytmp_, k2_, stage_, continuous);
  if (ok) {
    ytmp_ = y_ + h2 * k2_;
    ok = rhs(t + h2, ytmp_, k3_, stage_, continuous);
  }
  if (ok) {
    ytmp_ = y_ + dt * k3_;
    ok = rhs(t + dt, ytmp_, k4_, stage_, continuous);
  }
  if (!ok) {
    fail(t, "LSEI: no joint acceleration within the bounds meets the task inside an integrator stage");
    flush_events(sink);
    return false;
  }
  y_ += (dt / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
  ++step_;
  if (!y_.allFinite()) {
    fail(t + dt, "the state became non-finite");
    flush_events(sink);
    return false;
  }
  flush_events(sink);
  return true;
}

const Summary& Simulator::run(SimulationSink& sink) {
  while (step(sink)) {
  }
  return summary_;
}

}  // namespace capture
