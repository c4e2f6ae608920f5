#include "core/planar/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/capture_laws.h"
#include "core/reach_check.h"
#include "core/planar/dynamics.h"
#include "core/planar/ik.h"
#include "core/planar/kinematics.h"
#include "core/uncertainty/recovery3d.h"

namespace capture {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::kApproach: return "APPROACH";
    case Phase::kHold: return "HOLD";
    case Phase::kCaptured: return "CAPTURED";
  }
  return "?";
}

Simulator::Simulator(Scenario scenario) : Simulator(std::move(scenario), nullptr) {}

Simulator::Simulator(Scenario scenario, const HalfCirclePlan* dry_plan)
    : sc_(std::move(scenario)), dry_run_(dry_plan != nullptr) {
  const Model& m = sc_.model;
  n_ = m.n();
  nv_ = m.nv();
  ws_ = make_workspace(m);
  const double dt = sc_.sim.dt;
  init_loop(sc_.sim, n_, true);
  capture_.init(sc_.capture, dt);
  recovery_ = sc_.solver.recovery.enabled;
  track_reaction_sigma_ = sc_.solver.kind != SolverKind::kLS;
  parametric_ = sc_.capture.method == CaptureMethod::kParametric;
  target_velocity_ = sc_.target.velocity();
  sensing_ = sc_.sensing.enabled && !dry_run_;  // a dry run flies a given plan: its target is not read
  if (sensing_) sensor_.init(sc_.sensing, sc_.target, dt);

  const int ns = 2 * nv_ + 1;
  for (VecS* v : {&y_, &k_[0], &k_[1], &k_[2], &k_[3], &ytmp_}) v->setZero(ns);
  for (VecX* v : {&pos_, &vel_}) v->setZero(nv_);
  for (VecX* v : {&lo_, &hi_, &tau_hold_, &tau_id_}) v->setZero(n_);
  for (Stage* s : {&row_, &stage_}) {
    s->qdd_cmd.setZero(n_);
    s->tau.setZero(n_);
    s->vel_dot.setZero(nv_);
  }
  for (VecX* v : {&sample_.q, &sample_.dq, &sample_.ddq, &sample_.tau}) v->setZero(n_);
  if (sc_.actuators.enabled) {
    std::vector<std::string> names;
    for (int i = 0; i < n_; ++i) names.push_back("joint_" + std::to_string(i + 1));
    sat_.init(sc_.actuators, std::move(names));
  }

  const InitialState& in = sc_.initial;
  y_.head<3>() = in.base_pose;
  y_.segment(3, n_) = in.q;
  y_.segment(nv_, 3) = in.base_velocity;
  if (in.qd.size() == n_) y_.segment(nv_ + 3, n_) = in.qd;

  pos_ = y_.head(nv_);
  vel_ = y_.segment(nv_, nv_);
  vw_ = virtual_workspace(m);
  forward_kinematics(m, ws_, pos_, vel_);
  compute_dynamics(m, ws_);
  const Momentum mom = momentum(ws_);
  theta0_ = in.base_pose[2];
  r_ee0_world_ = ws_.r_ee_world;
  p0_ = mom.linear;
  L0_ = mom.angular_world;
  p0_plant_ = p0_;
  L0_plant_ = L0_;
  summary_.uncertainty.plant_differs = sc_.plant_differs;
  if (sc_.plant_differs) {  // the plant's own workspace and initial momentum
    pws_ = make_workspace(sc_.plant);
    tau_cmd_.setZero(n_);
    forward_kinematics(sc_.plant, pws_, pos_, vel_);
    compute_dynamics(sc_.plant, pws_);
    const Momentum mp = momentum(pws_);
    p0_plant_ = mp.linear;
    L0_plant_ = mp.angular_world;
  }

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
  if (parametric_ && dry_plan) {
    plan_ = *dry_plan;
    return;
  }
  if (parametric_) {
    const Vector2d com = system_com(m, ws_);
    const VirtualWorkspace& vw = vw_;
    BaseAnglePrediction base;  // the base turns at its initial rate (T = 0 keeps it)
    base.theta0 = theta0_;
    base.omega0 = in.base_velocity[2];
    // Attitude recovery drives the rate down from omega0 (|omega| <= |omega0| while T = T_d is met and unsaturated):
    // every angle within theta0 +- |omega0| t must be reachable.
    base.envelope = sc_.solver.recovery.enabled;
    const PlanOutcome po =
        plan_capture_arc(plan_target(), ws_.r_ee_world, 0.0, vw, com, mom.linear / m.total_mass(), base, 0.0, plan_);
    if (po.error != PlanError::kNone) {
      fail(0.0, po.reason.data());
      return;
    }
    record_event(EventKind::kPlanned, 0.0, plan_.t_capture, "half circle planned; value = capture time [s]");
    if (!fit_plan_to_bounds(vw, com, mom.linear / m.total_mass(), base)) return;
    if (plan_.delay > 0.0) record_event(EventKind::kStartDelayed, 0.0, plan_.delay, "start delayed so that sdot >= 0");
  }
}

namespace {
// The fit search, see fit_plan_to_bounds.
constexpr double kFitGridStep = 0.5;  // [s] between candidate capture times (target travel speed * 0.5 s)
constexpr int kFitMaxCandidates = 60;  // grid candidates at most (30 s of target travel)
constexpr int kFitRefinements = 6;     // bisections after the grid: 0.5 s / 2^6 = 7.8 ms resolution

bool has_limits(const Model& m) {
  for (const LinkParams& L : m.links) {
    const JointLimits& j = L.limits;
    for (double v : {j.qdd_min, j.qdd_max, j.qd_max, j.q_min, j.q_max})
      if (std::isfinite(v)) return true;
  }
  return false;
}
}  // namespace

/// Work of one dry-run step of a model with nv generalized coordinates, in
/// steps of the 3-link reference robot (nv = 6): a step costs about nv^2
/// (3 us at n = 3, 20 us at n = 12 here).
double step_work(int nv) {
  const double r = nv / 6.0;
  return r * r;
}

/// A plan fits when its dry run, on the nominal model with the scenario's
/// solver and controller, reaches the capture instant t_capture (or the end
/// of the run if earlier) with no failure and no integrator stage in which
/// LSEI reports that the bounds forbid T = T_des (reaction_raised; T_des = 0
/// without attitude recovery). The real run is the same computation (same
/// model, same bits), so no tolerance on the bounds is needed. With
/// lse_figures, the dry run uses LSE instead (no bounds) and returns its
/// summary: the joint accelerations the plan needs. A dry run whose work
/// would take the search past sim.plan_search_budget is not started.
Simulator::Fit Simulator::plan_fits(const HalfCirclePlan& p, Summary* lse_figures) {
  Scenario sc = sc_;
  sc.sim.duration = std::min(p.t_capture, sc_.sim.duration);
  const double work = static_cast<double>(std::llround(sc.sim.duration / sc.sim.dt) + 1) * step_work(nv_);
  if (dry_work_ + work > sc_.sim.plan_search_budget) return Fit::kOverBudget;
  dry_work_ += work;
  sc.capture.hold = p.t_capture + 1.0;  // an early capture does not end the dry run
  if (lse_figures) sc.solver.kind = SolverKind::kLSE;
  sc.plant_differs = false;  // the plan is the controller's, dry-run on its nominal model
  Simulator dry(std::move(sc), &p);
  SimulationSink none;
  dry.run(none);
  if (lse_figures) *lse_figures = dry.summary_;
  return dry.summary_.outcome == Outcome::kCompleted && dry.raised_stages_ == 0 ? Fit::kFits : Fit::kDoesNot;
}

/// The search: only LSEI with a finite limit is checked (other solvers have
/// no bounds; nothing changes for them). If the nearest-point plan does not
/// fit, capture points later on the target line are tried on a grid of
/// kFitGridStep of target travel time, each reachability-checked then
/// dry-run, up to kFitMaxCandidates and while t_capture <= sim.duration; the
/// first that fits is refined by kFitRefinements bisections against the grid
/// point before it (the earliest fitting point within 7.8 ms if fitting is
/// monotone there). None fits: the run fails at t = 0 with the joint the
/// nearest-point plan overdrives most (its LSE acceleration and bound). The
/// dry runs together stay within sim.plan_search_budget: a nearest-point
/// plan too long to check within it runs unchecked (event plan_unchecked),
/// as every plan did before the check existed; a search that runs out of it
/// fails the run at t = 0 saying so.
bool Simulator::fit_plan_to_bounds(const VirtualWorkspace& vw, const Vector2d& com, const Vector2d& com_velocity,
                                   const BaseAnglePrediction& base) {
  if (sc_.solver.kind != SolverKind::kLSEI || !has_limits(sc_.model)) return true;
  char buf[200];
  const Fit nominal = plan_fits(plan_);
  if (nominal == Fit::kFits) return true;
  if (nominal == Fit::kOverBudget) {
    std::snprintf(buf, sizeof buf,
                  "plan not checked against the LSEI bounds: its dry run alone exceeds the plan search budget "
                  "(%.3g reference steps); value = the budget",
                  sc_.sim.plan_search_budget);
    record_event(EventKind::kPlanUnchecked, 0.0, sc_.sim.plan_search_budget, buf);
    return true;
  }
  const HalfCirclePlan old = plan_;
  const double step_m = kFitGridStep * plan_target().speed;
  HalfCirclePlan cand;
  auto fits = [&](double later) {
    if (plan_capture_arc(plan_target(), old.start_world, 0.0, vw, com, com_velocity, base, later, cand).error !=
            PlanError::kNone ||
        cand.t_capture > sc_.sim.duration)
      return Fit::kDoesNot;
    return plan_fits(cand);
  };
  int tried = 1;  // dry runs, the nearest-point plan's included
  bool exhausted = false;
  double lo = 0.0, hi = -1.0;  // [m] later travel: the last that fails, the first that fits
  for (int k = 1; k <= kFitMaxCandidates && old.t_capture + k * kFitGridStep <= sc_.sim.duration; ++k) {
    const Fit f = fits(k * step_m);
    if (f == Fit::kOverBudget) {
      exhausted = true;
      break;
    }
    ++tried;
    if (f == Fit::kFits) {
      hi = k * step_m;
      plan_ = cand;
      break;
    }
    lo = k * step_m;
  }
  const double t_last = lo > 0.0 ? old.t_capture + lo / plan_target().speed : old.t_capture;
  if (hi < 0.0 && exhausted) {
    std::snprintf(buf, sizeof buf,
                  "the plan search stopped at its budget of %.3g reference steps (%d plans dry-run, none fits up to "
                  "t = %.4g s)",
                  sc_.sim.plan_search_budget, tried, t_last);
    fail(0.0, buf);
    return false;
  }
  if (hi < 0.0) {
    Summary need;
    int worst = -1;
    double ratio = 1.0, bound = 0.0;
    if (plan_fits(old, &need) != Fit::kOverBudget)
      for (int i = 0; i < n_; ++i) {
        const JointLimits& L = sc_.model.links[i].limits;
        const double b = std::min(-L.qdd_min, L.qdd_max);
        if (std::isfinite(b) && b > 0.0 && need.max_abs_ddq[i] / b > ratio) worst = i, ratio = need.max_abs_ddq[i] / b, bound = b;
      }
    if (worst >= 0)
      std::snprintf(buf, sizeof buf,
                    "no capture point up to t = %.4g s fits the LSEI bounds (%d plans dry-run); the nearest-point plan "
                    "needs |qdd| %.3g rad/s^2 at joint %d, bound %.3g",
                    t_last, tried, need.max_abs_ddq[worst], worst + 1, bound);
    else
      std::snprintf(buf, sizeof buf,
                    "no capture point up to t = %.4g s fits the LSEI limits (%d plans dry-run): the joint velocity or "
                    "position limits forbid the reactionless motion",
                    t_last, tried);
    fail(0.0, buf);
    return false;
  }
  for (int i = 0; i < kFitRefinements; ++i) {
    const double mid = 0.5 * (lo + hi);
    const Fit f = fits(mid);
    if (f == Fit::kOverBudget) break;  // keep the fitting point found so far
    ++tried;
    if (f == Fit::kFits) {
      hi = mid;
      plan_ = cand;
    } else {
      lo = mid;
    }
  }
  std::snprintf(buf, sizeof buf,
                "capture point moved later so that the plan fits the LSEI bounds: t_capture %.6g -> %.6g s "
                "(target travel +%.4g m, %d plans dry-run); value = capture time [s]",
                old.t_capture, plan_.t_capture, plan_.later_travel, tried);
  record_event(EventKind::kPlanMoved, 0.0, plan_.t_capture, buf);
  return true;
}

void Simulator::finish_state() {
  if (std::isfinite(y_[2 * nv_])) summary_.ee_path_length = y_[2 * nv_];  // else: the last finite value
  if (std::isfinite(y_[nv_ + 2]) && std::isfinite(y_[2])) {
    summary_.final_base_rate = y_[nv_ + 2];
    summary_.final_attitude_error = y_[2] - theta0_;
  }
}

Vector2d Simulator::controller(double t) const {
  const Vector2d& x = ws_.r_ee_world;
  const Vector2d& v = ws_.v_ee_world;
  const CaptureOptions& c = sc_.capture;
  if (parametric_ && t < plan_.t_capture) {
    const PathSample ref = evaluate(plan_, t);
    return path_command(c.path_kp, c.path_kd, x, v, ref.x, ref.v, ref.a);
  }
  const double Tb = c.start_blend;
  // with sensing, the target is the filter's prediction to t (the true target otherwise).
  const Vector2d pT = sensing_ ? sensor_.position(t) : target_position(t);
  const Vector2d vT = sensing_ ? sensor_.velocity() : target_velocity_;
  // Start blend: the PD tracks x0 + sigma(t / Tb) (p_T(t) - x0), see core/capture_laws.h.
  if (Tb > 0.0 && t < Tb) return start_blend_command<Vector2d>(c.kp, c.kd, t, Tb, r_ee0_world_, x, v, pT, vT);
  // Free-shape law (paper Eq. 8 with the target's acceleration, zero here).
  return free_shape_command<Vector2d>(c.kp, c.kd, x, v, pT, vT);
}

bool Simulator::rhs(double t, const VecS& y, VecS& ydot, Stage& st, bool control) {
  const Model& m = sc_.model;
  pos_ = y.head(nv_);
  vel_ = y.segment(nv_, nv_);
  forward_kinematics(m, ws_, pos_, vel_);
  compute_dynamics(m, ws_);
  if (control) {
    generalized_jacobian(m, ws_);
    Vector2d xdd = controller(t);
    if (sc_.capture.max_ee_acceleration > 0.0 && !parametric_)  // a norm bound, direction kept
      st.ee_limited = limit_norm(xdd, sc_.capture.max_ee_acceleration, st.xdd_asked);
    if (sc_.solver.kind == SolverKind::kLSEI)
      acceleration_bounds(m, pos_.tail(n_), vel_.tail(n_), h_ctrl_, lo_, hi_);
    st.T_des = 0.0;
    st.recovery_saturated = false;
    if (sc_.solver.recovery.enabled)  // at every control evaluation: the sample when digital
      st.T_des = recovery_torque(sc_.solver.recovery, m.base_inertia, vel_[2], pos_[2] - theta0_, st.recovery_saturated);
    st.status = solve_ik(sc_.solver, ws_, xdd, lo_, hi_, st.qdd_cmd, st.report, st.T_des);
    if (st.report.reaction_raised) ++raised_stages_;
    if (st.status != SolveStatus::kOk) return false;
    inverse_dynamics_free_floating(m, ws_, st.qdd_cmd, a_base_id_, st.tau);
    tau_id_ = st.tau;
    if (sc_.plant_differs) tau_cmd_ = st.tau;  // the command, before any saturation (the prediction's)
    if (sat_.enabled()) sat_.apply(st.tau, &st == &row_);  // the plant's torque limits
    tau_hold_ = st.tau;
  } else {
    st.tau = tau_hold_;
    st.report = flags_;
  }
  if (sc_.plant_differs) {  // what the controller's model predicts, then the plant integrated
    const double T_pred = base_reaction(m, forward_dynamics(m, ws_, tau_cmd_))[0];
    double& peak = summary_.uncertainty.predicted_max_abs_reaction_torque;
    if (std::isfinite(T_pred)) peak = std::max(peak, std::abs(T_pred));
    forward_kinematics(sc_.plant, pws_, pos_, vel_);
    compute_dynamics(sc_.plant, pws_);
    st.vel_dot = forward_dynamics(sc_.plant, pws_, st.tau);
    st.reaction = base_reaction(sc_.plant, st.vel_dot);
  } else if (control && (st.tau.array() == tau_id_.array()).all()) {
    // The plant is the model and the torques are inverse dynamics' own, unsaturated: [a_base; qdd]
    // satisfies H vel_dot + c = [0; tau] by construction, so forward dynamics would return it again
    // (to round-off, docs/benchmarks.md), and H is not factored.
    st.vel_dot.resize(nv_);
    st.vel_dot.head<3>() = a_base_id_;
    st.vel_dot.tail(n_) = st.qdd_cmd;
    st.reaction = base_reaction(m, st.vel_dot);
  } else {
    st.vel_dot = forward_dynamics(m, ws_, st.tau);
    st.reaction = base_reaction(m, st.vel_dot);
  }
  ydot.head(nv_) = vel_;
  ydot.segment(nv_, nv_) = st.vel_dot;
  ydot[2 * nv_] = ws_.v_ee_world.norm();
  ++summary_.stages;
  const double T = st.reaction[0];
  if (!st.reaction.allFinite()) return true;  // the step fails on its state; the figures stay finite
  add_stage_reaction(T, std::abs(T), st.reaction.tail<2>().norm());
  row_peak_T_ = std::max(row_peak_T_, std::abs(T));
  return true;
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

bool Simulator::stage(int k, double t, double h, bool control) {
  if (k == 0) return rhs(t, y_, k_[0], row_, control);
  ytmp_ = y_ + h * k_[k - 1];
  return rhs(t, ytmp_, k_[k], stage_, control);
}

void Simulator::fail_solve(double t, bool inside_stage) {
  char buf[200];
  if (inside_stage)
    std::snprintf(buf, sizeof buf, "LSEI: no joint acceleration within the bounds meets the task inside an integrator stage");
  else if (row_.status == SolveStatus::kBoundsInconsistent)
    std::snprintf(buf, sizeof buf, "LSEI: the acceleration bounds of joint %d cross (qdd_lo > qdd_hi) at t = %.6g s",
                  row_.report.infeasible_joint + 1, t);
  else
    std::snprintf(buf, sizeof buf, "LSEI: no joint acceleration within the bounds meets the task at t = %.6g s", t);
  fail(t, buf);
}

/// The early "unreachable" rule (core/reach_check.h) on the annulus of the model's virtual workspace, a
/// controller decision: on the estimate when sensing.
bool Simulator::check_after_control(double t) {
  if (!(sc_.capture.max_ee_acceleration > 0.0) || parametric_ || summary_.captured) return true;
  const Model& m = sc_.model;
  ReachQuery<Vector2d> in;
  in.target = sensing_ ? sensor_.position(t) : target_position(t);
  in.target_velocity = sensing_ ? sensor_.velocity() : target_velocity_;
  in.com = system_com(m, ws_);
  in.com_velocity = p0_ / m.total_mass();
  const double ct = std::cos(y_[2]), st = std::sin(y_[2]);  // w0_base turned by the base angle now
  in.centre = in.com + Vector2d(ct * vw_.w0_base.x() - st * vw_.w0_base.y(), st * vw_.w0_base.x() + ct * vw_.w0_base.y());
  in.ee = ws_.r_ee_world;
  set_reach(in, vw_.r_min, vw_.r_max, vw_.w0_base.norm(), std::max(0.0, sc_.sim.duration - t), flags_);
  char why[200];
  if (!target_unreachable(in, why, sizeof why)) return true;
  fail(t, why);
  return false;
}

void Simulator::observe(double t) {
  fill_sample(t, row_);
  summary_.ee_path_length = y_[2 * nv_];
  const Momentum mom = momentum(sc_.plant_differs ? pws_ : ws_);  // the plant's
  summary_.base_attitude_drift = std::max(summary_.base_attitude_drift, std::abs(y_[2] - theta0_));
  summary_.linear_momentum_drift = std::max(summary_.linear_momentum_drift, (mom.linear - p0_plant_).norm());
  summary_.angular_momentum_drift = std::max(summary_.angular_momentum_drift, std::abs(mom.angular_world - L0_plant_));
}

void Simulator::emit(SimulationSink& sink, bool row, bool held) {
  if (held && !capture_.lost()) sample_.phase = Phase::kCaptured;
  sample_.reaction_torque_peak = row_peak_T_;
  sink.on_state(sample_);
  if (row) {
    sink.on_sample(sample_);
    row_peak_T_ = 0.0;
  }
}

}  // namespace capture
