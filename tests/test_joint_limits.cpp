// The robot's limits in spatial runs (core/spatial/limit_monitor.h, docs/scenarios.md "Joint limits"):
// MONITOR's events against the rows themselves, the summary's peaks, FAIL past its margin (closed loop only),
// OFF, LSEI's braking horizon on a position limit, and the sanity check that fails a diverging run naming the
// joint. The scenarios come through the scenario layer (the shipped files, changed field by field).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/spatial/limit_monitor.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

v1::Scenario load(const std::string& rel) { return test::load_scenario(rel); }

struct Rows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
};

struct LimitRun {
  spatial::SpatialSummary summary;
  spatial::SpatialScenario scenario;
  std::vector<spatial::SpatialSample> rows;  ///< every step
};

LimitRun run(v1::Scenario msg) {
  msg.mutable_sim()->set_output_rate(1.0 / msg.sim().dt());  // a row at every step: the monitor's instants
  for (const auto& e : io::validate(msg)) ADD_FAILURE() << e.to_string();
  spatial::SpatialSimulator sim(io::to_spatial(msg));
  Rows rows;
  LimitRun r;
  r.summary = sim.run(rows);
  r.scenario = sim.scenario();
  r.rows = std::move(rows.rows);
  return r;
}

/// The headline servicer case with the gains it first shipped with (kp 7.7, kd 5): its wrist joints pass
/// their 0.3 rad/s limits.
v1::Scenario fast_servicer() {
  v1::Scenario msg = load("spatial/servicer_7dof_free_shape_lse_position.json");
  msg.mutable_capture()->set_kp(7.7);
  msg.mutable_capture()->set_kd(5.0);
  return msg;
}

int count(const spatial::SpatialSummary& s, EventKind k) {
  int c = 0;
  for (const Event& e : s.events) c += e.kind == k;
  return c;
}

}  // namespace

// Every velocity event is at the first row (step) where |qd| passes the URDF limit, or comes back, for the
// joint it names, and its value is that row's |qd|; the summary's peaks are the rows' extremes.
TEST(JointLimits, MonitorEventsAreTheRowsCrossingsNamingJointLimitAndValue) {
  const LimitRun r = run(fast_servicer());
  ASSERT_EQ(r.summary.outcome, Outcome::kCompleted) << r.summary.failure.data();
  const spatial::SpatialModel& m = r.scenario.model;
  int crossings = 0;
  for (int j = 0; j < m.n; ++j) {
    const double lim = m.limits[j + 1].velocity;
    const std::string name = m.joint_names[j + 1];
    std::vector<const Event*> ev;
    for (const Event& e : r.summary.events)
      if ((e.kind == EventKind::kJointLimitExceeded || e.kind == EventKind::kJointLimitWithin) &&
          std::string(e.detail.data()).find("'" + name + "' velocity") != std::string::npos)
        ev.push_back(&e);
    std::size_t k = 0;
    bool outside = false;
    double q_min = spatial::kInf, q_max = -spatial::kInf, tau_max = 0.0, qd_max = 0.0;
    for (const auto& row : r.rows) {
      q_min = std::min(q_min, row.q[j]);
      q_max = std::max(q_max, row.q[j]);
      tau_max = std::max(tau_max, std::abs(row.tau[j]));
      qd_max = std::max(qd_max, std::abs(row.dq[j]));
      const bool now = std::abs(row.dq[j]) > lim;
      if (now == outside) continue;
      outside = now;
      ++crossings;
      ASSERT_LT(k, ev.size()) << name << " crosses at t = " << row.t << " without an event";
      EXPECT_EQ(ev[k]->kind, now ? EventKind::kJointLimitExceeded : EventKind::kJointLimitWithin);
      EXPECT_DOUBLE_EQ(ev[k]->t, row.t);
      EXPECT_DOUBLE_EQ(ev[k]->value, std::abs(row.dq[j]));
      if (now) {
        const std::string d = ev[k]->detail.data();
        EXPECT_NE(d.find("limit 0.3 rad/s"), std::string::npos) << d;
      }
      ++k;
    }
    EXPECT_EQ(k, ev.size()) << name;
    EXPECT_DOUBLE_EQ(r.summary.limit_peaks.q_min[j], q_min);
    EXPECT_DOUBLE_EQ(r.summary.limit_peaks.q_max[j], q_max);
    EXPECT_DOUBLE_EQ(r.summary.limit_peaks.max_abs_tau[j], tau_max);
    EXPECT_DOUBLE_EQ(r.summary.max_abs_dq[j], qd_max);
  }
  EXPECT_GE(crossings, 4);  // wrist_roll and wrist_pitch leave their limits and come back
  // The summary's per-joint entries say which joints stayed within.
  const v1::RunSummary p = io::to_proto(r.summary, r.scenario);
  ASSERT_EQ(p.joint_limits_size(), m.n);
  EXPECT_EQ(p.limit_policy(), "MONITOR");
  for (const auto& jl : p.joint_limits()) {
    const bool over = jl.max_abs_qd() > jl.velocity();
    EXPECT_EQ(jl.within(), !over) << jl.joint();
  }
}

// FAIL ends the run at the first row past the limit by the margin, naming the joint, the limit and the value;
// OFF records nothing; the shipped case (with its start blend) stays within every limit.
TEST(JointLimits, FailEndsTheRunPastTheMarginAndOffRecordsNothing) {
  const LimitRun monitored = run(fast_servicer());
  double t_fail = -1.0;
  std::string joint;
  const spatial::SpatialModel& m = monitored.scenario.model;
  for (const auto& row : monitored.rows) {
    for (int j = 0; j < m.n && t_fail < 0; ++j)
      if (std::abs(row.dq[j]) > m.limits[j + 1].velocity * (1.0 + spatial::kRateFailMargin)) {
        t_fail = row.t;
        joint = m.joint_names[j + 1];
      }
    if (t_fail >= 0) break;
  }
  ASSERT_GE(t_fail, 0.0);
  v1::Scenario msg = fast_servicer();
  msg.mutable_robot()->set_limit_policy(v1::Robot::FAIL);
  const LimitRun failed = run(msg);
  ASSERT_EQ(failed.summary.outcome, Outcome::kFailed);
  EXPECT_DOUBLE_EQ(failed.summary.final_time, t_fail);
  const std::string why = failed.summary.failure.data();
  EXPECT_NE(why.find("joint '" + joint + "' left its velocity limit"), std::string::npos) << why;
  EXPECT_NE(why.find("> 0.3 rad/s"), std::string::npos) << why;
  std::printf("[ FAIL ] %s\n", why.c_str());

  msg.mutable_robot()->set_limit_policy(v1::Robot::OFF);
  const LimitRun off = run(msg);
  EXPECT_EQ(off.summary.outcome, Outcome::kCompleted);
  EXPECT_EQ(count(off.summary, EventKind::kJointLimitExceeded), 0);
  EXPECT_EQ(io::to_proto(off.summary, off.scenario).limit_policy(), "OFF");

  v1::Scenario shipped = load("spatial/servicer_7dof_free_shape_lse_position.json");
  shipped.mutable_robot()->set_limit_policy(v1::Robot::FAIL);
  const LimitRun ok = run(shipped);
  EXPECT_EQ(ok.summary.outcome, Outcome::kCompleted) << ok.summary.failure.data();
  EXPECT_EQ(count(ok.summary, EventKind::kJointLimitExceeded), 0);
  EXPECT_TRUE(ok.summary.held);
}

// OPEN_LOOP runs are monitored, never failed: the shipped open-loop servicer passes its limits under FAIL.
TEST(JointLimits, OpenLoopIsMonitoredNeverFailed) {
  v1::Scenario msg = load("open_loop_servicer_7dof.json");
  msg.mutable_robot()->set_limit_policy(v1::Robot::FAIL);
  msg.mutable_sim()->set_duration(2.0);
  const LimitRun r = run(msg);
  EXPECT_EQ(r.summary.outcome, Outcome::kCompleted) << r.summary.failure.data();
  EXPECT_GT(count(r.summary, EventKind::kJointLimitExceeded), 0);
}

// LSEI with a position limit in the way of the free motion: the braking horizon keeps the joint inside at every
// step (the headline case's wrist_pitch travels 0.8 -> 1.31 rad; its upper limit is set to 1.0 rad).
TEST(JointLimits, LseiKeepsAPositionLimitOverTheBrakingHorizon) {
  v1::Scenario msg = fast_servicer();
  msg.mutable_solver()->set_kind(v1::Solver::LSEI);
  spatial::SpatialScenario sc = io::to_spatial(msg);
  int j = -1;
  for (int i = 0; i < sc.model.n; ++i)
    if (sc.model.joint_names[i + 1] == "wrist_pitch") j = i;
  ASSERT_GE(j, 0);
  const double upper = 1.2;  // [rad]
  sc.model.limits[j + 1].upper = upper;
  sc.limits[j].q_max = upper;
  sc.sim.output_rate = 1.0 / sc.sim.dt;
  spatial::SpatialSimulator sim(sc);
  Rows rows;
  const spatial::SpatialSummary& s = sim.run(rows);
  double q_max = -spatial::kInf, worst_braking = -spatial::kInf;
  const double Tb = sc.limits[j].braking_time;
  EXPECT_GT(Tb, 0.0);
  for (const auto& row : rows.rows) {
    q_max = std::max(q_max, row.q[j]);
    // The braking invariant at every step: the velocity toward the limit at most the distance left over T_b.
    worst_braking = std::max(worst_braking, row.dq[j] - (upper - row.q[j]) / Tb);
  }
  EXPECT_LE(worst_braking, 1e-3 * sc.limits[j].qd_max) << "T_b = " << Tb << " s";
  std::printf("[ LSEI ] wrist_pitch peak %.6f rad against its limit %.1f rad; %s %s, captured %d at %.3f s\n", q_max,
              upper, to_string(s.outcome), s.failure.data(), s.captured, s.capture_time);
  EXPECT_LE(q_max, upper);
  EXPECT_EQ(count(s, EventKind::kJointLimitExceeded), 0);
  EXPECT_GT(count(s, EventKind::kBoundsActive), 0);
}

// A robot without limits (paper_planar.urdf, continuous joints, no velocity or effort) driven by a torque that
// makes it diverge: the run fails at the first step whose state passes the sanity bound, naming the joint; every
// row before is finite and within it.
TEST(JointLimits, ADivergingRunFailsAtTheSanityBoundNamingTheJoint) {
  v1::Scenario msg = load("open_loop_paper_planar.json");
  for (auto& t : *msg.mutable_open_loop()->mutable_joints()) {
    t.set_offset(2e4);  // [N m]
    t.set_amplitude(0.0);
  }
  const LimitRun r = run(msg);
  ASSERT_EQ(r.summary.outcome, Outcome::kFailed);
  const std::string why = r.summary.failure.data();
  std::printf("[ sanity ] %s (t = %.3f s)\n", why.c_str(), r.summary.final_time);
  EXPECT_NE(why.find("sanity bound"), std::string::npos) << why;
  bool named = false;
  for (int j = 1; j <= r.scenario.model.n; ++j)
    named = named || why.find("joint '" + r.scenario.model.joint_names[j] + "'") != std::string::npos;
  EXPECT_TRUE(named) << why;
  ASSERT_FALSE(r.rows.empty());
  for (const auto& row : r.rows) {
    EXPECT_TRUE(row.dq.allFinite() && row.q.allFinite());
    EXPECT_LE(row.dq.cwiseAbs().maxCoeff(), spatial::kSanityRate);
  }
  EXPECT_NEAR(r.summary.final_time, r.rows.back().t + msg.sim().dt(), 1e-12);
  EXPECT_LT(r.summary.final_time, msg.sim().duration());
}

// Bad input names the field and the rule.
TEST(JointLimits, ValidationNamesTheField) {
  v1::Scenario planar = load("paper_t1_45deg_free_shape_lse.json");
  planar.mutable_robot()->set_limit_policy(v1::Robot::FAIL);
  bool seen = false;
  for (const auto& e : io::validate(planar)) seen = seen || e.to_string().find("robot.limit_policy") != std::string::npos;
  EXPECT_TRUE(seen);
  v1::Scenario bad = load("spatial/servicer_7dof_free_shape_lse_position.json");
  bad.mutable_robot()->set_limit_policy(static_cast<v1::Robot::LimitPolicy>(7));
  bad.mutable_solver()->set_reaction_acceleration_ratio(-1.0);
  std::string all;
  for (const auto& e : io::validate(bad)) all += e.to_string() + "\n";
  EXPECT_NE(all.find("robot.limit_policy"), std::string::npos) << all;
  EXPECT_NE(all.find("solver.reaction_acceleration_ratio: must be >= 0"), std::string::npos) << all;
}

}  // namespace capture
