// The paper's four cases (and their LS twins), from the shipped scenario
// files through the same path capture-sim takes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <numbers>

#include "scenario/scenario_io.h"
#include "tests/heavy.h"

namespace capture {
namespace {

Scenario load(const std::string& name) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + name + ".json", text, err)) << err;
  v1::Scenario msg;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, msg, fe)) << fe.to_string();
  EXPECT_TRUE(io::validate(msg).empty());
  return io::to_core(msg);
}

/// Collects the CSV text and the events of a run.
struct TextSink : SimulationSink {
  std::string csv;
  std::vector<Event> events;
  void on_sample(const Sample& s) override {
    io::append_csv_row(line, s);
    csv += line + "\n";
    line.clear();
  }
  void on_event(const Event& e) override { events.push_back(e); }
  std::string line;
};

const std::map<std::string, Summary>& results() {
  static const auto* r = [] {
    auto* m = new std::map<std::string, Summary>;
    for (const char* t : {"t1_45deg", "t2_0deg"})
      for (const char* meth : {"parametric", "free_shape"})
        for (const char* s : {"lse", "ls"}) {
          const std::string name = std::string("paper_") + t + "_" + meth + "_" + s;
          Simulator sim(load(name));
          SimulationSink sink;
          (*m)[name] = sim.run(sink);
        }
    return m;
  }();
  return *r;
}

TEST(PaperCases, AllFourAreCapturedWithinToleranceWithoutReaction) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_lse";
      const Summary& s = results().at(name);
      SCOPED_TRACE(name);
      EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
      ASSERT_TRUE(s.captured);
      EXPECT_LE(s.capture_position_error, 1e-3);
      EXPECT_LE(s.capture_velocity_error, 1e-3);
      EXPECT_LT(s.max_abs_reaction_torque, 1e-6);
      EXPECT_LT(s.base_attitude_drift, 1e-6);
      // The run ends after the hold.
      EXPECT_NEAR(s.final_time, s.capture_time + 1.0, 1e-9);
      // Free-floating invariants hold along the controlled motion too.
      EXPECT_LT(s.linear_momentum_drift, 1e-9);
      EXPECT_LT(s.angular_momentum_drift, 1e-9);
    }
}

TEST(PaperCases, LeastSquaresShowsClearReactionAndAttitudeDrift) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_ls";
      const Summary& s = results().at(name);
      SCOPED_TRACE(name);
      EXPECT_TRUE(s.captured);
      EXPECT_GT(s.max_abs_reaction_torque, 0.1);
      EXPECT_GT(s.base_attitude_drift, 0.01);
    }
}

TEST(PaperCases, FreeShapeCapturesEarlierThanParametric) {
  for (const char* t : {"t1_45deg", "t2_0deg"}) {
    const std::string base = std::string("paper_") + t + "_";
    EXPECT_LT(results().at(base + "free_shape_lse").capture_time, results().at(base + "parametric_lse").capture_time);
  }
}

TEST(PaperCases, ParametricCapturesWhenTheTargetReachesTheCapturePoint) {
  for (const char* t : {"t1_45deg", "t2_0deg"}) {
    const Summary& s = results().at(std::string("paper_") + t + "_parametric_lse");
    EXPECT_NEAR(s.capture_time, 6.0, 0.05);
  }
}

TEST(PaperCases, SameScenarioGivesTheSameBits) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  TextSink a, b;
  Simulator(sc).run(a);
  Simulator(sc).run(b);
  EXPECT_GT(a.csv.size(), 10000u);
  EXPECT_EQ(a.csv, b.csv);
}

TEST(PaperCases, CsvNumbersRoundTrip) {
  Scenario sc = load("paper_t2_0deg_parametric_lse");
  sc.sim.duration = 1.0;
  TextSink a;
  Simulator(sc).run(a);
  std::size_t pos = 0, fields = 0;
  while (pos < a.csv.size()) {
    std::size_t end = a.csv.find_first_of(",\n", pos);
    const std::string tok = a.csv.substr(pos, end - pos);
    const double v = std::strtod(tok.c_str(), nullptr);
    std::string again;
    io::append_double(again, v);
    ASSERT_EQ(again, tok);
    pos = end + 1;
    ++fields;
  }
  EXPECT_GT(fields, 1000u);
}

/// Digital control: torque held over the control period. The reaction is
/// null only at the sampling instants; attitude drift is first order in the
/// period, so it halves when the period halves.
TEST(PaperCases, DigitalControlDriftHalvesWithThePeriod) {
  double drift[3];
  int k = 0;
  for (double rate : {50.0, 100.0, 200.0}) {
    Scenario sc = load("paper_t1_45deg_parametric_lse");
    sc.sim.control_rate = rate;
    SimulationSink sink;
    const Summary s = Simulator(sc).run(sink);
    EXPECT_TRUE(s.captured) << to_string(s.outcome) << ": " << s.failure.data();
    EXPECT_GT(s.max_abs_reaction_torque, 1e-6);  // not hidden between samples
    drift[k++] = s.base_attitude_drift;
  }
  EXPECT_NEAR(drift[0] / drift[1], 2.0, 0.3) << drift[0] << " " << drift[1];
  EXPECT_NEAR(drift[1] / drift[2], 2.0, 0.3) << drift[1] << " " << drift[2];
}

/// The target line 0.3 m below-right of the end-effector at 45 degrees,
/// with free-shape, drives the reference robot into a singularity. The
/// policy: events, no NaN, and either completion or FAILED with a reason.
TEST(PaperCases, SingularApproachFollowsThePolicy) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  // The 45-degree line mirrored to the other side of the end-effector.
  sc.target.position0_world = Vector2d(1.25, 0.0) + 0.3 * Vector2d(std::sqrt(0.5), -std::sqrt(0.5)) -
                              0.6 * Vector2d(std::sqrt(0.5), std::sqrt(0.5));
  TextSink sink;
  Simulator sim(sc);
  const Summary& s = sim.run(sink);
  EXPECT_NE(s.outcome, Outcome::kRunning);
  if (s.outcome == Outcome::kFailed) {
    EXPECT_GT(std::strlen(s.failure.data()), 10u);
  }
  EXPECT_EQ(sink.csv.find("nan"), std::string::npos);
  EXPECT_EQ(sink.csv.find("inf"), std::string::npos);
  bool singular_event = false;
  for (const Event& e : s.events)
    singular_event |= e.kind == EventKind::kReactionSingularityEnter || e.kind == EventKind::kTaskSingularityEnter;
  EXPECT_TRUE(singular_event);
}

// Plans that respect the LSEI bounds.
Scenario bounded_0deg(double qdd_bound) {
  Scenario sc = load("paper_t2_0deg_parametric_lse");
  sc.solver.kind = SolverKind::kLSEI;
  for (LinkParams& L : sc.model.links) L.limits.qdd_min = -qdd_bound, L.limits.qdd_max = qdd_bound;
  return sc;
}

const Event* find_event(const Summary& s, EventKind k) {
  for (const Event& e : s.events)
    if (e.kind == k) return &e;
  return nullptr;
}

/// Without the fit, this plan raises the reaction to 0.73 N m (0.0075 rad of
/// drift) and fails at 2.8 s: no acceleration within the bounds meets the task.
TEST(PlanFit, TightBoundsMoveTheCapturePointLaterAndKeepTheRunReactionless) {
  const Scenario sc = bounded_0deg(0.15);
  SimulationSink sink;
  Simulator sim(sc);
  const Summary& s = sim.run(sink);
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_LT(s.max_abs_reaction_torque, 1e-6);
  EXPECT_LT(s.base_attitude_drift, 1e-6);
  const Event* moved = find_event(s, EventKind::kPlanMoved);
  ASSERT_NE(moved, nullptr);
  EXPECT_EQ(moved->t, 0.0);
  EXPECT_GT(moved->value, 6.0 + 0.1);
  EXPECT_EQ(moved->value, sim.plan().t_capture);
  EXPECT_GT(sim.plan().later_travel, 0.0);
  EXPECT_NEAR(s.capture_time, moved->value, 0.05);
  EXPECT_EQ(find_event(s, EventKind::kReactionRaised), nullptr);
  for (int i = 0; i < 3; ++i) EXPECT_LE(s.max_abs_ddq[i], 0.15 + 1e-12) << "joint " << i + 1;
  // The capture point is on the target line, reached by the target at the new capture time.
  EXPECT_LT((sim.plan().capture_world - sc.target.position(sim.plan().t_capture)).norm(), 1e-12);
}

TEST(PlanFit, BoundsNoCapturePointFitsFailBeforeTheFirstStepWithTheFigure) {
  Scenario sc = bounded_0deg(0.01);
  sc.sim.duration = 8.0;  // bounds the search: capture points up to t = 8 s
  Simulator sim(sc);
  EXPECT_TRUE(sim.finished());
  const Summary& s = sim.summary();
  EXPECT_EQ(s.outcome, Outcome::kFailed);
  EXPECT_EQ(s.steps, 0);
  const std::string why = s.failure.data();
  EXPECT_NE(why.find("fits the LSEI bounds"), std::string::npos) << why;
  EXPECT_NE(why.find("bound 0.01"), std::string::npos) << why;
  EXPECT_NE(why.find("at joint"), std::string::npos) << why;
}

/// The search runs before the first step, out of reach of cancellation and the
/// server's run budget: its dry runs together stay within sim.plan_search_budget.
TEST(PlanFit, TheSearchStopsAtItsBudgetAndSaysSo) {
  Scenario sc = bounded_0deg(0.15);
  sc.sim.plan_search_budget = 20000;  // the nearest-point plan (6001 steps) and two candidates, not a third
  Simulator sim(sc);
  ASSERT_TRUE(sim.finished());
  EXPECT_EQ(sim.summary().outcome, Outcome::kFailed);
  EXPECT_EQ(sim.summary().steps, 0);
  const std::string why = sim.summary().failure.data();
  EXPECT_NE(why.find("budget of 2e+04 reference steps (3 plans dry-run"), std::string::npos) << why;
}

/// A nearest-point plan whose dry run alone is over the budget is not refused:
/// it runs unchecked, as before the check existed, and says so.
TEST(PlanFit, APlanTooLongToCheckRunsUncheckedAndSaysSo) {
  CAPTURE_RELEASE_STAGE_ONLY();
  Scenario sc = bounded_0deg(0.15);
  sc.sim.plan_search_budget = 5000;  // < 6001 steps of the nearest-point plan
  Simulator sim(sc);
  ASSERT_FALSE(sim.finished());
  SimulationSink none;
  const Summary& s = sim.run(none);
  const Event* unchecked = find_event(s, EventKind::kPlanUnchecked);
  ASSERT_NE(unchecked, nullptr);
  EXPECT_EQ(unchecked->t, 0.0);
  EXPECT_EQ(find_event(s, EventKind::kPlanMoved), nullptr);
  EXPECT_NE(find_event(s, EventKind::kReactionRaised), nullptr);  // the unfitted plan overdrives the joints
  EXPECT_GT(s.steps, 1000);
}

TEST(PlanFit, PlansThatFitAndOtherSolversAreUnchanged) {
  // The paper case keeps its capture time; LSEI with bounds that never bind
  // runs the dry run, keeps the plan and gives the LSE bits.
  const Summary& lse = results().at("paper_t2_0deg_parametric_lse");
  EXPECT_NEAR(lse.capture_time, 5.985, 1e-9);
  EXPECT_EQ(find_event(lse, EventKind::kPlanMoved), nullptr);
  Scenario sc = bounded_0deg(10.0);
  sc.sim.duration = 7.0;
  TextSink a, b;
  const Summary sa = Simulator(sc).run(a);
  sc.solver.kind = SolverKind::kLSE;
  Simulator(sc).run(b);
  EXPECT_EQ(find_event(sa, EventKind::kPlanMoved), nullptr);
  EXPECT_EQ(a.csv, b.csv);
}

// A base turning at 1 rad/s carries the workspace's base
// virtual link with it. With the base at rest the same plan is reachable and
// captures reactionless; before, the check held the base angle, accepted the
// turning case and the run went non-finite at 1.6 s.
TEST(PlanReach, ARotatingBaseIsRefusedBeforeTheFirstStep) {
  Scenario sc = load("paper_t2_0deg_parametric_lse");
  sc.target.heading = std::numbers::pi;
  sc.target.position0_world = Vector2d(1.85, 1.75);
  SimulationSink sink;
  Simulator at_rest(sc);
  const Summary& r = at_rest.run(sink);
  EXPECT_TRUE(r.captured) << r.failure.data();
  EXPECT_LT(r.max_abs_reaction_torque, 1e-6);
  sc.initial.base_velocity[2] = 1.0;
  Simulator turning(sc);
  ASSERT_TRUE(turning.finished());
  EXPECT_EQ(turning.summary().steps, 0);
  const std::string why = turning.summary().failure.data();
  EXPECT_NE(why.find("free-floating workspace"), std::string::npos) << why;
  EXPECT_NE(why.find("base angle"), std::string::npos) << why;
}

// ------------------------------------------------------------ attitude recovery

/// Summary plus the base rate at every row (T = 0 must keep it constant).
/// Also the joint travel by the trapezoid over the rows (10 ms), independent
/// of the simulator's per-step sum.
struct RateSink : SimulationSink {
  double max_rate_change = 0.0, rate0 = kInf, travel = 0.0, t_prev = 0.0, abs_dq_prev = 0.0;
  void on_sample(const Sample& s) override {
    if (!std::isfinite(rate0)) rate0 = s.base_velocity[2];
    else travel += 0.5 * (s.t - t_prev) * (abs_dq_prev + s.dq.lpNorm<1>());
    t_prev = s.t;
    abs_dq_prev = s.dq.lpNorm<1>();
    max_rate_change = std::max(max_rate_change, std::abs(s.base_velocity[2] - rate0));
  }
};

/// Free-shape LSE from a base spinning at 0.05 rad/s. Without recovery T = 0
/// keeps omega_b at 0.05 rad/s all along (the invariant); with it the base
/// stops (|omega_b| < 1e-3 rad/s at the end) while the task is unchanged
/// (same capture time: the task stays exact) and momentum is conserved: the
/// arm takes the base's angular momentum, so it travels further.
TEST(PaperCases, AttitudeRecoveryStopsAnInitialBaseSpin) {
  Scenario sc = load("recovery_t1_45deg_free_shape_lse_spin");
  ASSERT_TRUE(sc.solver.recovery.enabled);
  ASSERT_EQ(sc.initial.base_velocity[2], 0.05);
  Scenario off = sc;
  off.solver.recovery.enabled = false;
  RateSink a, b;
  const Summary on_s = Simulator(sc).run(a);
  const Summary off_s = Simulator(off).run(b);
  for (const Summary* s : {&on_s, &off_s}) {
    EXPECT_EQ(s->outcome, Outcome::kCompleted) << s->failure.data();
    EXPECT_TRUE(s->captured);
    EXPECT_LT(s->linear_momentum_drift, 1e-9);
    EXPECT_LT(s->angular_momentum_drift, 1e-9);
  }
  EXPECT_NEAR(off_s.final_base_rate, 0.05, 1e-9);
  EXPECT_LT(b.max_rate_change, 1e-9);
  EXPECT_EQ(off_s.max_recovery_torque, 0.0);
  EXPECT_GT(off_s.final_attitude_error, 0.1);  // 0.05 rad/s for ~3.5 s
  EXPECT_LT(std::abs(on_s.final_base_rate), 1e-3);
  EXPECT_LT(std::abs(on_s.final_attitude_error), 1e-3);
  EXPECT_NEAR(on_s.capture_time, off_s.capture_time, 1e-9);
  // T_d starts at -I_b k_omega omega_0 (unsaturated at 1 N m) and is met.
  EXPECT_NEAR(on_s.max_recovery_torque, sc.model.base_inertia * sc.solver.recovery.k_omega * 0.05, 1e-9);
  EXPECT_NEAR(on_s.max_abs_reaction_torque, on_s.max_recovery_torque, 1e-6);
  EXPECT_FALSE((find_event(on_s, EventKind::kRecoveryLimitedEnter) != nullptr));
  EXPECT_FALSE((find_event(on_s, EventKind::kRecoverySaturatedEnter) != nullptr));
  EXPECT_GT(on_s.joint_travel, off_s.joint_travel + 0.1);
  EXPECT_NEAR(on_s.joint_travel, a.travel, 1e-3 * a.travel);
  EXPECT_NEAR(off_s.joint_travel, b.travel, 1e-3 * b.travel);
  // Digital control (T_d computed at the sample, torque held): same result.
  Scenario dig = sc;
  dig.sim.control_rate = 100.0;
  SimulationSink sink;
  const Summary d = Simulator(dig).run(sink);
  EXPECT_TRUE(d.captured);
  EXPECT_LT(std::abs(d.final_base_rate), 1e-3);
  EXPECT_LT(d.angular_momentum_drift, 1e-9);
  // A low limit saturates T_d (events) and still stops the base, later.
  Scenario sat = sc;
  sat.solver.recovery.max_torque = 0.3;
  const Summary st = Simulator(sat).run(sink);
  EXPECT_TRUE((find_event(st, EventKind::kRecoverySaturatedEnter) != nullptr));
  EXPECT_TRUE((find_event(st, EventKind::kRecoverySaturatedLeave) != nullptr));
  EXPECT_NEAR(st.max_abs_reaction_torque, 0.3, 1e-6);
  EXPECT_LT(std::abs(st.final_base_rate), 1e-3);
  EXPECT_GT(std::abs(st.final_base_rate), std::abs(on_s.final_base_rate));
}

/// Free-shape LSEI, +-2.5 rad/s^2 on every joint: the start step needs more
/// than the bounds allow at T = 0, so the reaction is raised for ~12 ms
/// (reaction_raised). Without recovery the base keeps the rate it got
/// (T = 0 afterwards); with recovery the same interval is a recovery_limited
/// one and the base stops afterwards.
TEST(PaperCases, AttitudeRecoveryRemovesTheSpinOfARaisedTorqueInterval) {
  Scenario sc = load("recovery_t1_45deg_free_shape_lsei_bounds");
  ASSERT_TRUE(sc.solver.recovery.enabled);
  Scenario off = sc;
  off.solver.recovery.enabled = false;
  SimulationSink sink;
  const Summary on_s = Simulator(sc).run(sink);
  const Summary off_s = Simulator(off).run(sink);
  for (const Summary* s : {&on_s, &off_s}) {
    EXPECT_EQ(s->outcome, Outcome::kCompleted) << s->failure.data();
    EXPECT_TRUE(s->captured);
    EXPECT_TRUE((find_event(*s, EventKind::kReactionRaised) != nullptr));
    EXPECT_TRUE((find_event(*s, EventKind::kReactionRestored) != nullptr));
    EXPECT_GT(s->max_abs_reaction_torque, 1.0);
    EXPECT_LT(s->linear_momentum_drift, 1e-9);
    EXPECT_LT(s->angular_momentum_drift, 1e-9);
  }
  EXPECT_GT(std::abs(off_s.final_base_rate), 1e-3);
  EXPECT_GT(std::abs(off_s.final_attitude_error), 1e-2);
  EXPECT_LT(std::abs(on_s.final_base_rate), 1e-4);
  EXPECT_LT(std::abs(on_s.final_attitude_error), 1e-4);
  EXPECT_TRUE((find_event(on_s, EventKind::kRecoveryLimitedEnter) != nullptr));
  EXPECT_TRUE((find_event(on_s, EventKind::kRecoveryLimitedLeave) != nullptr));
}

// Every live state (on_state: every step), every row (on_sample) and the CSV text, and the
// end-effector acceleration by finite differences of the integrated end-effector velocity (independent
// of the controller's own numbers).
struct StateSink : SimulationSink {
  std::vector<Sample> states, rows;
  std::string csv, line;
  void on_state(const Sample& s) override { states.push_back(s); }
  void on_sample(const Sample& s) override {
    rows.push_back(s);
    io::append_csv_row(line, s);
    csv += line + "\n";
    line.clear();
  }
  /// [m/s^2] |v_ee(k+1) - v_ee(k)| / dt.
  std::vector<double> ee_acceleration(double dt) const {
    std::vector<double> a;
    for (std::size_t k = 0; k + 1 < states.size(); ++k)
      a.push_back((states[k + 1].ee_velocity - states[k].ee_velocity).norm() / dt);
    return a;
  }
};

/// [m/s^2] the plain free-shape command at t = 0, at rest: |-kp (x0 - p_T0) + kd v_T|.
double plain_command_at_start(const Scenario& sc, const Sample& s0) {
  return (-sc.capture.kp * (s0.ee_position - s0.target_position) + sc.capture.kd * s0.target_velocity).norm();
}

/// Runs sc and expects FAILED with a reason containing phrase.
void expect_failure(const Scenario& sc, const std::string& phrase) {
  Simulator sim(sc);
  SimulationSink none;
  const Summary& s = sim.run(none);
  EXPECT_EQ(s.outcome, Outcome::kFailed);
  EXPECT_NE(std::string(s.failure.data()).find(phrase), std::string::npos) << s.failure.data();
}

TEST(StartBlend, BoundedLseiCapturesWithTheBlendAndFailsAtTheFirstStepWithout) {
  const Scenario sc = load("blend_t2_0deg_free_shape_lsei_1radps2");
  ASSERT_EQ(sc.capture.start_blend, 2.5);
  for (const LinkParams& L : sc.model.links) ASSERT_EQ(L.limits.qdd_max, 1.0);
  Simulator sim(sc);
  StateSink sink;
  const Summary& s = sim.run(sink);
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_LT(s.capture_time, 3.0);  // the plain law (unbounded) captures at 2.49 s
  EXPECT_LT(s.max_abs_reaction_torque, 1e-6);
  for (const Sample& x : sink.states)
    for (int i = 0; i < x.ddq.size(); ++i) ASSERT_LE(std::abs(x.ddq[i]), 1.0 + 1e-9) << "t = " << x.t << " joint " << i;
  const std::vector<double> a = sink.ee_acceleration(sc.sim.dt);
  ASSERT_GT(a.size(), 100u);
  // Starts at ~0 (the plain law: 4.7 m/s^2 on this case) and never jumps.
  const double step = plain_command_at_start(sc, sink.states.front());
  EXPECT_GT(step, 4.0);
  EXPECT_LT(a.front(), 1e-3 * step);
  double jump = 0.0;
  for (std::size_t k = 0; k + 1 < a.size(); ++k) jump = std::max(jump, std::abs(a[k + 1] - a[k]));
  EXPECT_LT(jump, 0.01);

  Scenario off = sc;
  off.capture.start_blend = 0.0;
  expect_failure(off, "meets the task at t = 0 s");
}

TEST(StartBlend, WithoutItTheFirstStepIsThePlainCommand) {
  // The step the blend removes, checked against the closed form (unbounded LSE: the task is exact).
  Scenario sc = load("paper_t2_0deg_free_shape_lse");
  sc.sim.duration = 0.01;
  Simulator sim(sc);
  StateSink sink;
  sim.run(sink);
  const std::vector<double> a = sink.ee_acceleration(sc.sim.dt);
  ASSERT_FALSE(a.empty());
  EXPECT_NEAR(a.front(), plain_command_at_start(sc, sink.states.front()), 0.01 * a.front());
}

TEST(EeAccelerationBound, FarLineEndsUnreachableInsteadOfNonFinite) {
  Scenario sc = load("unreachable_far_line_free_shape_lse");
  ASSERT_EQ(sc.capture.max_ee_acceleration, 2.0);
  sc.sim.duration = 2.0;
  {
    Simulator sim(sc);
    StateSink sink;
    const Summary& s = sim.run(sink);
    EXPECT_EQ(s.outcome, Outcome::kFailed);
    const std::string why = s.failure.data();
    EXPECT_EQ(why.rfind("unreachable: the target stays outside", 0), 0u) << why;
    EXPECT_NE(why.find("reach 2.654 m + base offset 0.1923 m"), std::string::npos) << why;
    EXPECT_EQ(sink.csv.find("nan"), std::string::npos);
  }
  // Today (no bound, no detection) the arm is driven into the singularity: a non-finite state.
  sc.capture.max_ee_acceleration = 0.0;
  expect_failure(sc, "non-finite");
}

TEST(EeAccelerationBound, ApproachingFarTargetStopsAtTheFirstLimit) {
  // The target comes from 4 m away: reachable later, but the PD stretches the arm first. LSE meets an
  // algorithmic singularity (without the check: |T| ~ 1e5 N m, 5.7 rad of attitude, then non-finite at
  // 0.76 s); LS reaches the workspace edge (without the check: J* singular, non-finite at 0.87 s).
  for (const char* name : {"paper_t2_0deg_free_shape_lse", "paper_t2_0deg_free_shape_ls"}) {
    SCOPED_TRACE(name);
    Scenario sc = load(name);
    sc.target.position0_world = {-4.0, 1.0};
    sc.target.speed = 0.2;
    sc.sim.duration = 40.0;
    sc.capture.max_ee_acceleration = 1.0;
    const bool ls = sc.solver.kind == SolverKind::kLS;
    {
      Simulator sim(sc);
      StateSink sink;
      const Summary& s = sim.run(sink);
      EXPECT_EQ(s.outcome, Outcome::kFailed);
      const std::string why = s.failure.data();
      EXPECT_EQ(why.rfind("unreachable: the target is outside", 0), 0u) << why;
      EXPECT_NE(why.find(ls ? "at the workspace edge chasing it" : "at an algorithmic singularity chasing it"),
                std::string::npos)
          << why;
      for (const Sample& x : sink.states) ASSERT_TRUE(x.q.allFinite() && x.dq.allFinite()) << x.t;
      EXPECT_GT(s.final_time, 1.0);
      if (!ls) {  // it ends as the singularity is entered, before the spin
        EXPECT_LT(s.base_attitude_drift, 1e-6);
      }
    }
    sc.capture.max_ee_acceleration = 0.0;
    expect_failure(sc, "non-finite");
  }
}

TEST(EeAccelerationBound, ActiveBoundScalesTheCommandAndInactiveIsBitIdentical) {
  const Scenario sc = load("paper_t2_0deg_free_shape_lse");
  Simulator plain(sc);
  StateSink a;
  const Summary sa = plain.run(a);
  Scenario loose = sc;
  loose.capture.max_ee_acceleration = 10.0;  // above the 4.7 m/s^2 peak
  Simulator sim_loose(loose);
  StateSink b;
  const Summary sb = sim_loose.run(b);
  EXPECT_EQ(a.csv, b.csv);
  EXPECT_EQ(sa.events.size(), sb.events.size());
  EXPECT_EQ(sa.capture_time, sb.capture_time);
  EXPECT_EQ(sa.max_abs_reaction_torque, sb.max_abs_reaction_torque);

  Scenario tight = sc;
  tight.capture.max_ee_acceleration = 2.0;
  Simulator sim_tight(tight);
  StateSink c;
  const Summary& s = sim_tight.run(c);
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  double peak = 0.0;
  for (double x : c.ee_acceleration(tight.sim.dt)) peak = std::max(peak, x);
  EXPECT_LE(peak, 2.0 + 1e-6);
  EXPECT_GT(peak, 1.99);
  ASSERT_FALSE(s.events.empty());
  EXPECT_EQ(s.events.front().kind, EventKind::kEeAccelerationLimited);
  EXPECT_NEAR(s.events.front().value, plain_command_at_start(sc, c.states.front()), 1e-9);
}

// ---- capture lost, dds at rest, reaction_torque_peak ----

/// Item 1: the paper's four cases hold within the default band (twice the
/// tolerances) for the whole hold: held, no capture_lost, hold errors inside.
TEST(PaperCases, PaperCasesAreHeldWithinTheBand) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_lse";
      SCOPED_TRACE(name);
      const Summary& s = results().at(name);
      ASSERT_TRUE(s.captured);
      EXPECT_TRUE(s.held);
      EXPECT_EQ(find_event(s, EventKind::kCaptureLost), nullptr);
      EXPECT_EQ(s.capture_lost_time, 0.0);
      EXPECT_GE(s.hold_max_position_error, s.capture_position_error);
      EXPECT_LE(s.hold_max_position_error, 2e-3);
      EXPECT_LE(s.hold_max_velocity_error, 2e-3);
    }
}

/// Item 1: the mirrored 45-degree line crosses an algorithmic singularity and
/// ends its hold ~7 mm off. It is captured, COMPLETED after the hold time, but
/// not held: a capture_lost event at the first state (of every step) whose
/// error leaves the band, and the final row stays in HOLD.
TEST(PaperCases, SingularApproachLosesTheCapture) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  sc.target.position0_world = Vector2d(1.25, 0.0) + 0.3 * Vector2d(std::sqrt(0.5), -std::sqrt(0.5)) -
                              0.6 * Vector2d(std::sqrt(0.5), std::sqrt(0.5));
  StateSink sink;
  const Summary s = Simulator(sc).run(sink);
  const double band_pos = 2.0 * sc.capture.position_tolerance, band_vel = 2.0 * sc.capture.velocity_tolerance;
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_FALSE(s.held);
  EXPECT_NEAR(s.final_time, s.capture_time + sc.capture.hold, 1e-9);  // the hold time is kept
  const Event* lost = find_event(s, EventKind::kCaptureLost);
  ASSERT_NE(lost, nullptr);
  EXPECT_GT(lost->t, s.capture_time);
  EXPECT_EQ(lost->t, s.capture_lost_time);
  EXPECT_NE(std::strstr(lost->detail.data(), "hold band"), nullptr) << lost->detail.data();
  // The event's error is the one that left its band.
  EXPECT_TRUE((lost->value == s.capture_lost_position_error && lost->value > band_pos) ||
              (lost->value == s.capture_lost_velocity_error && lost->value > band_vel))
      << lost->value;
  // Independently, from the states: the first one after capture outside the band.
  double first_out = -1, max_pos = 0;
  for (const Sample& x : sink.states) {
    if (x.t < s.capture_time) continue;
    max_pos = std::max(max_pos, x.err_pos);
    if (first_out < 0 && (x.err_pos > band_pos || x.err_vel > band_vel)) first_out = x.t;
  }
  EXPECT_EQ(first_out, s.capture_lost_time);
  EXPECT_EQ(max_pos, s.hold_max_position_error);
  EXPECT_GT(s.hold_max_position_error, 5e-3);  // the review's ~7.2 mm
  ASSERT_FALSE(sink.rows.empty());
  EXPECT_EQ(sink.rows.back().phase, Phase::kHold);
  EXPECT_GT(sink.rows.back().err_pos, band_pos);
  // A band wide enough for what the hold met: held, the same run otherwise.
  sc.capture.hold_position_band = 1.01 * s.hold_max_position_error;
  sc.capture.hold_velocity_band = 1.01 * s.hold_max_velocity_error;
  StateSink wide_sink;
  const Summary wide = Simulator(sc).run(wide_sink);
  EXPECT_TRUE(wide.held);
  EXPECT_EQ(find_event(wide, EventKind::kCaptureLost), nullptr);
  EXPECT_EQ(wide.hold_max_position_error, s.hold_max_position_error);
  EXPECT_EQ(wide_sink.rows.back().phase, Phase::kCaptured);
}

/// Item 2: at rest (ds = 0), dds is the one-sided limit d|v|/dt -> |a_ee|,
/// checked against the end-effector velocities of the next two steps
/// (v(0) = 0: a = (4 v(h) - v(2h)) / (2h) + O(h^2)).
TEST(PaperCases, DdsAtRestIsTheEndEffectorAccelerationNorm) {
  for (const char* name : {"paper_t1_45deg_free_shape_lse", "paper_t2_0deg_free_shape_lse"}) {
    SCOPED_TRACE(name);
    Scenario sc = load(name);
    sc.sim.duration = 0.01;
    StateSink sink;
    Simulator(sc).run(sink);
    ASSERT_GE(sink.states.size(), 3u);
    const Sample& r0 = sink.rows.front();
    ASSERT_EQ(r0.ds, 0.0);
    const double h = sc.sim.dt;
    const Vector2d a = (4.0 * sink.states[1].ee_velocity - sink.states[2].ee_velocity) / (2.0 * h);
    EXPECT_NEAR(r0.dds, a.norm(), 1e-4 * a.norm());
    EXPECT_NEAR(r0.dds, 4.7, 0.3);
    // The next row is no longer at rest and continues from the limit.
    EXPECT_NEAR(sink.states[1].dds, r0.dds, 0.05 * r0.dds);
  }
}

/// Item 8, digital control: rows on the sampling instants show T ~ 0, the
/// peak column shows what the stages between them met, and the largest peak
/// is the summary's max |T| (the same set of stages, each in one row).
TEST(PaperCases, ReactionTorquePeakShowsTheBetweenSampleReaction) {
  Scenario sc = load("paper_t1_45deg_parametric_lse");
  sc.sim.control_rate = 50.0;
  sc.sim.output_rate = 50.0;  // every row on a sampling instant (but the last)
  sc.sim.duration = 3.0;
  StateSink sink;
  const Summary s = Simulator(sc).run(sink);
  ASSERT_NE(s.outcome, Outcome::kFailed) << s.failure.data();
  ASSERT_GT(sink.rows.size(), 100u);
  double max_peak = 0, max_row_T = 0;
  std::size_t above = 0;  // rows whose peak exceeds 1e-6 N m
  for (std::size_t i = 0; i < sink.rows.size(); ++i) {
    const Sample& r = sink.rows[i];
    max_peak = std::max(max_peak, r.reaction_torque_peak);
    EXPECT_GE(r.reaction_torque_peak, std::abs(r.reaction[0]));
    if (i == 0 || i + 1 == sink.rows.size()) continue;
    max_row_T = std::max(max_row_T, std::abs(r.reaction[0]));
    above += r.reaction_torque_peak > 1e-6;
  }
  EXPECT_LT(max_row_T, 1e-9);                   // the rows alone hide the reaction
  EXPECT_GT(above, sink.rows.size() / 2);       // the peak column shows it (the slow start stays below)
  EXPECT_EQ(sink.rows.front().reaction_torque_peak, std::abs(sink.rows.front().reaction[0]));
  EXPECT_EQ(max_peak, s.max_abs_reaction_torque);
  // The CSV row ends with it.
  EXPECT_EQ(io::csv_header(3).substr(io::csv_header(3).rfind(',') + 1), "reaction_torque_peak");
  std::string line;
  io::append_csv_row(line, sink.rows[5]);
  std::string last;
  io::append_double(last, sink.rows[5].reaction_torque_peak);
  EXPECT_EQ(line.substr(line.rfind(',') + 1), last);
}

/// Item 8, continuous control (LS: a clear reaction): peak >= |T| on every
/// row and every live state; the rows' peaks reach the summary's max |T|.
TEST(PaperCases, ReactionTorquePeakBoundsTheRowReaction) {
  Scenario sc = load("paper_t2_0deg_free_shape_ls");
  sc.sim.duration = 2.0;
  StateSink sink;
  const Summary s = Simulator(sc).run(sink);
  double max_peak = 0;
  for (const Sample& r : sink.rows) {
    EXPECT_GE(r.reaction_torque_peak, std::abs(r.reaction[0])) << r.t;
    max_peak = std::max(max_peak, r.reaction_torque_peak);
  }
  for (const Sample& x : sink.states) EXPECT_GE(x.reaction_torque_peak, std::abs(x.reaction[0])) << x.t;
  EXPECT_GT(max_peak, 0.1);
  EXPECT_EQ(max_peak, s.max_abs_reaction_torque);
}

}  // namespace
}  // namespace capture
