// The capture loop, written once for both engines (docs/loop.md).
//
// One step: RK4 on the engine's state, the controller inside every stage
// (sim.control_rate = 0) or sampled at the control instants and its torques
// held; the row is the state at t with what the dynamics give there. The loop
// owns the rules: cancellation, control sampling, solver failures, the event
// edges (singularities, bounds, raised reaction, |xdd| bound, attitude
// recovery, torque saturation), sensing, the per-step figures, capture and
// hold, rows, failure and the end of the run. An engine (the planar
// Simulator, the spatial SpatialSimulator) owns its state, dynamics,
// Generalized Jacobian, plans and controller, and gives the loop these
// members (called through CRTP, no virtual call in the step):
//   bool stage(int k, double t_k, double h, bool control)  k = 0: the row at the
//       state (t, y); k = 1..3: at y + h K_{k-1}; false when the solver failed
//   bool row_finite() const                     stage 0's derivatives and torques
//   const char* nonfinite_row_reason() const
//   void fail_solve(double t, bool inside_stage) names the solver's failure
//   double row_reaction_torque() const          |T| of stage 0 [N m]
//   void recovery_miss(double& miss, double& demand) const  |T - T_des|, |T_des| of stage 0
//   bool check_after_control(double t)         false: the engine failed the run
//   void observe(double t)                     the sample and the engine's drift figures
//   bool update_capture(double t)              true once the hold time has elapsed
//   void emit(Sink&, bool row, bool held)      the state to the sink (rows when `row`)
//   void integrate(double dt)                  y += dt/6 (K0 + 2 K1 + 2 K2 + K3)
//   bool dry_run_done() const                  a plan's dry run has its answer
//   bool check_state(double t)                 false: the engine failed the run on the row's state
//   bool end_step()                            false: the state is not finite or not sane (else normalised)
//   const char* nonfinite_state_reason() const  why end_step refused the state
//   void finish_state()                        the final-state figures into the summary
// and the members row_ (stage 0: report, ee_limited, xdd_asked), sample_ (dq,
// ddq), sensor_ (at_step, record) of its own types.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/capture_monitor.h"
#include "core/run_options.h"
#include "core/solvers.h"
#include "core/summary.h"
#include "core/uncertainty/actuators.h"
#include "core/uncertainty/recovery3d.h"

namespace capture {

template <class Engine, class SummaryT, class SinkT>
class CaptureLoop {
 public:
  /// Advances one step (or finishes the run). Returns false once it has ended. Allocates nothing.
  bool step(SinkT& sink);
  /// Steps until the run ends.
  const SummaryT& run(SinkT& sink) {
    while (step(sink)) {
    }
    return summary_;
  }
  const SummaryT& summary() const { return summary_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  std::int64_t total_steps() const { return total_steps_; }
  bool finished() const { return summary_.outcome != Outcome::kRunning; }

 protected:
  /// The step counts, strides and per-joint figures (n joints); the control sampling when closed_loop.
  void init_loop(const SimOptions& sim, int n, bool closed_loop) {
    dt_ = sim.dt;
    total_steps_ = std::llround(sim.duration / dt_);
    out_stride_ = sim.output_rate > 0 ? std::max<std::int64_t>(1, std::llround(1.0 / (sim.output_rate * dt_))) : 1;
    closed_loop_ = closed_loop;
    if (closed_loop) {
      ctrl_stride_ =
          sim.control_rate > 0 ? std::max<std::int64_t>(1, std::llround(1.0 / (sim.control_rate * dt_))) : 0;
      h_ctrl_ = ctrl_stride_ > 0 ? static_cast<double>(ctrl_stride_) * dt_ : dt_;
    }
    summary_.events.reserve(kMaxEvents);
    summary_.max_abs_dq.setZero(n);
    summary_.max_abs_ddq.setZero(n);
  }
  void record_event(EventKind kind, double t, double value, const char* detail = "") {
    append_event(summary_.events, summary_.events_dropped, kind, t, value, detail);
  }
  /// record_event as a callable for the shared rules (capture monitor, saturation, recovery).
  auto recorder() {
    return [this](EventKind k, double t, double v, const char* d) { record_event(k, t, v, d); };
  }
  void flush_events(SinkT& sink) {
    for (; events_sent_ < summary_.events.size(); ++events_sent_) sink.on_event(summary_.events[events_sent_]);
  }
  void fail(double t, const char* reason) {
    record_event(EventKind::kFailed, t, 0.0, reason);
    copy_text(summary_.failure.data(), summary_.failure.size(), reason);
    finish(Outcome::kFailed, t);
  }
  void finish(Outcome o, double t) {
    summary_.outcome = o;
    summary_.final_time = t;
    summary_.steps = step_;
    self().finish_state();
    summary_.rms_reaction_torque = summary_.stages > 0 ? std::sqrt(sum_T2_ / static_cast<double>(summary_.stages)) : 0.0;
  }
  /// The reaction figures of one integrator stage: |T| [N m] (the planar engine's signed T is squared the same),
  /// |F| [N]. Non-finite reactions are left out (the step fails on its state; the figures stay finite).
  void add_stage_reaction(double T, double abs_T, double abs_F) {
    summary_.max_abs_reaction_torque = std::max(summary_.max_abs_reaction_torque, abs_T);
    summary_.max_abs_reaction_force = std::max(summary_.max_abs_reaction_force, abs_F);
    sum_T2_ += T * T;
  }

  Engine& self() { return static_cast<Engine&>(*this); }
  const Engine& self() const { return static_cast<const Engine&>(*this); }

  SummaryT summary_;
  CaptureMonitor capture_;   ///< capture, hold band and hold time
  TorqueSaturation sat_;     ///< joint torque limits (off unless actuators is present)
  SolverReport flags_;       ///< the last control instant's report (event edges; held stages report it)
  std::int64_t step_ = 0, total_steps_ = 0, out_stride_ = 1;
  std::int64_t ctrl_stride_ = 0;  ///< control period in steps (0: continuous)
  double dt_ = 0.0;               ///< [s] integration step
  double h_ctrl_ = 0.0;           ///< [s] control period (dt when continuous)
  double sum_T2_ = 0.0;           ///< [N^2 m^2] sum of T^2 over the stages (RMS)
  bool closed_loop_ = false;      ///< a controller runs (the spatial engine also runs open loop)
  bool sensing_ = false;          ///< the controller's target is the filter's prediction (sensor_)
  bool recovery_ = false;         ///< attitude recovery: the solver gets T_des
  bool track_reaction_sigma_ = false;  ///< the solver has reaction rows (min_reaction_sigma)

 private:
  void update_flags(double t, const SolverReport& r);
  std::size_t events_sent_ = 0;
  double abs_qd_sum_prev_ = 0.0;  ///< [rad/s] sum_i |qd_i| at the previous step (joint_travel)
  bool ee_limited_ = false;       ///< the last control instant's |xdd| bound state
  bool recovery_limited_ = false, recovery_saturated_ = false;  ///< recovery event edges
};

template <class Engine, class SummaryT, class SinkT>
void CaptureLoop<Engine, SummaryT, SinkT>::update_flags(double t, const SolverReport& r) {
  auto edge = [&](bool now, bool was, EventKind on, EventKind off, double value, const char* what) {
    if (now != was) record_event(now ? on : off, t, value, now ? what : "");
  };
  edge(r.task_damped, flags_.task_damped, EventKind::kTaskSingularityEnter, EventKind::kTaskSingularityLeave,
       r.task_sigma, "J* near singular: pseudoinverse damped, task tracking degrades; value = sigma_min [m]");
  edge(r.reaction_damped, flags_.reaction_damped, EventKind::kReactionSingularityEnter,
       EventKind::kReactionSingularityLeave, r.reaction_sigma,
       "algorithmic singularity: task kept, reaction allowed to rise; value = sigma of R P");
  edge(r.bounds_active, flags_.bounds_active, EventKind::kBoundsActive, EventKind::kBoundsInactive, 0.0,
       "LSEI acceleration bounds active");
  edge(r.acceleration_bounded, flags_.acceleration_bounded, EventKind::kReactionStepBounded,
       EventKind::kReactionStepUnbounded, r.reaction_sigma_relative,
       "near an algorithmic singularity: null-space step scaled to solver.reaction_acceleration_ratio |qdd_LS|, "
       "reaction at most LS's; value = sigma(R P) / |R|");
  edge(r.reaction_raised, flags_.reaction_raised, EventKind::kReactionRaised, EventKind::kReactionRestored,
       self().row_reaction_torque(), "LSEI: bounds forbid zero reaction; value = |T| [N m]");
  flags_ = r;
}

template <class Engine, class SummaryT, class SinkT>
bool CaptureLoop<Engine, SummaryT, SinkT>::step(SinkT& sink) {
  Engine& e = self();
  flush_events(sink);
  if (finished()) return false;
  const double dt = dt_;
  const double t = static_cast<double>(step_) * dt;
  if (!sink.on_step(t)) {
    record_event(EventKind::kCancelled, t, 0.0, "cancelled");
    finish(Outcome::kCancelled, t);
    flush_events(sink);
    return false;
  }
  const bool continuous = ctrl_stride_ == 0;
  const bool control_now = continuous || step_ % ctrl_stride_ == 0;
  if (sensing_) e.sensor_.at_step(t);  // the measurements that have arrived by t

  // Stage 1 at the state y(t): also the row and the observations at t.
  if (!e.stage(0, t, 0.0, control_now)) {
    e.fail_solve(t, false);
    flush_events(sink);
    return false;
  }
  if (!e.row_finite()) {
    fail(t, e.nonfinite_row_reason());
    flush_events(sink);
    return false;
  }
  if (closed_loop_ && control_now) {
    const auto& row = e.row_;
    update_flags(t, row.report);
    if (recovery_) {
      double miss = 0.0, demand = 0.0;
      e.recovery_miss(miss, demand);
      recovery_events(t, miss, demand, row.recovery_saturated, e.scenario().solver.recovery.max_torque,
                      recovery_limited_, recovery_saturated_, recorder());
      summary_.max_recovery_torque = std::max(summary_.max_recovery_torque, demand);
    }
    summary_.min_task_sigma = std::min(summary_.min_task_sigma, row.report.task_sigma);
    if (track_reaction_sigma_)
      summary_.min_reaction_sigma = std::min(summary_.min_reaction_sigma, row.report.reaction_sigma_relative);
    if (row.ee_limited != ee_limited_)
      record_event(row.ee_limited ? EventKind::kEeAccelerationLimited : EventKind::kEeAccelerationUnlimited, t,
                   row.xdd_asked,
                   row.ee_limited ? "|xdd_cmd| scaled to capture.max_ee_acceleration; value = |xdd| asked [m/s^2]" : "");
    ee_limited_ = row.ee_limited;
    if (!e.check_after_control(t)) {
      flush_events(sink);
      return false;
    }
  }
  if (sat_.enabled()) sat_.update(t, dt, summary_.uncertainty, recorder());
  e.observe(t);
  if (!e.check_state(t)) {  // the engine failed the run on the row's state (joint limits)
    flush_events(sink);
    return false;
  }
  summary_.max_abs_dq = summary_.max_abs_dq.cwiseMax(e.sample_.dq.cwiseAbs());
  summary_.max_abs_ddq = summary_.max_abs_ddq.cwiseMax(e.sample_.ddq.cwiseAbs());
  const double abs_qd_sum = e.sample_.dq.template lpNorm<1>();  // joint_travel: trapezoid over the steps
  if (step_ > 0) summary_.joint_travel += 0.5 * dt * (abs_qd_sum_prev_ + abs_qd_sum);
  abs_qd_sum_prev_ = abs_qd_sum;
  const bool was_captured = summary_.captured;
  const bool held = closed_loop_ && e.update_capture(t);
  if (sensing_) e.sensor_.record(t, summary_.captured && !was_captured, summary_.uncertainty);
  const bool last = step_ >= total_steps_ || held;
  e.emit(sink, step_ % out_stride_ == 0 || last, held);
  if (last) {
    finish(Outcome::kCompleted, t);
    flush_events(sink);
    return false;
  }

  // Stages 2-4.
  const double h2 = 0.5 * dt;
  const double hs[3] = {h2, h2, dt};
  for (int k = 1; k < 4; ++k) {
    if (!e.stage(k, t + hs[k - 1], hs[k - 1], continuous)) {
      e.fail_solve(t, true);
      flush_events(sink);
      return false;
    }
  }
  e.integrate(dt);
  ++step_;
  if (e.dry_run_done()) {
    finish(Outcome::kFailed, t + dt);
    return false;
  }
  if (!e.end_step()) {
    fail(t + dt, e.nonfinite_state_reason());
    flush_events(sink);
    return false;
  }
  flush_events(sink);
  return true;
}

}  // namespace capture
