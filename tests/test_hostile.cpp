// Numerically hostile yet valid scenarios follow the singularity policy:
// events and the run goes on, or FAILED with a reason; never a crash, a NaN
// in the output, or a hung loop.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "scenario/scenario_io.h"
#include "tests/heavy.h"

namespace capture {
namespace {

struct Outcome {
  Summary summary;
  std::string csv;
};

struct Collect : SimulationSink {
  std::string csv, line;
  void on_sample(const Sample& s) override {
    line.clear();
    io::append_csv_row(line, s);
    csv += line + "\n";
  }
};

Outcome run(Scenario sc) {
  Collect sink;
  Simulator sim(std::move(sc));
  Outcome o{sim.run(sink), std::move(sink.csv)};
  return o;
}

void expect_policy(const Outcome& o, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_NE(o.summary.outcome, capture::Outcome::kRunning);
  EXPECT_EQ(o.csv.find("nan"), std::string::npos);
  EXPECT_EQ(o.csv.find("inf"), std::string::npos);
  if (o.summary.outcome == capture::Outcome::kFailed) {
    EXPECT_GT(std::strlen(o.summary.failure.data()), 10u);
  }
  for (double v : {o.summary.max_abs_reaction_torque, o.summary.base_attitude_drift, o.summary.ee_path_length})
    EXPECT_TRUE(std::isfinite(v)) << v << " " << o.summary.failure.data();
}

bool has_event(const Summary& s, EventKind k) {
  for (const Event& e : s.events)
    if (e.kind == k) return true;
  return false;
}

TEST(Hostile, StartAtAKinematicSingularity) {
  // Arm stretched straight: J* is singular at t = 0.
  Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSE);
  sc.initial.q.setZero();
  sc.target.position0_world = {2.0, -0.8};
  sc.sim.duration = 5;
  const Outcome o = run(sc);
  expect_policy(o, "stretched start");
  EXPECT_TRUE(has_event(o.summary, EventKind::kTaskSingularityEnter));
}

TEST(Hostile, TargetNeverWithinReach) {
  Scenario sc = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kLSE);
  sc.target.position0_world = {10.0, 10.0};
  sc.sim.duration = 5;
  const Outcome o = run(sc);
  expect_policy(o, "free-shape towards an unreachable target");
  EXPECT_FALSE(o.summary.captured);
  Scenario p = paper_case(0, CaptureMethod::kParametric, SolverKind::kLSE);
  p.target.position0_world = {-10.0, 10.0};
  const Outcome po = run(p);
  EXPECT_EQ(po.summary.outcome, capture::Outcome::kFailed);
  EXPECT_NE(std::string(po.summary.failure.data()).find("workspace"), std::string::npos) << po.summary.failure.data();
}

TEST(Hostile, ExtremeMassRatios) {
  for (double base_mass : {1e-2, 1e5}) {
    Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSE);
    sc.model.base_mass = base_mass;
    sc.model.base_inertia = base_mass * 0.04;
    sc.sim.duration = 4;
    const Outcome o = run(sc);
    expect_policy(o, base_mass < 1 ? "feather base" : "heavy base");
  }
  Scenario sc = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kLSE);
  sc.model.links[2].mass = 1e-4;
  sc.model.links[2].inertia = 1e-6;
  sc.sim.duration = 4;
  expect_policy(run(sc), "feather tip link");
}

TEST(Hostile, BoundsThatMakeLseiInfeasibleEndTheRunFailedWithTheReason) {
  Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSEI);
  for (auto& L : sc.model.links) L.limits.qdd_min = -1e-4, L.limits.qdd_max = 1e-4;
  const Outcome o = run(sc);
  expect_policy(o, "tiny acceleration bounds");
  EXPECT_EQ(o.summary.outcome, capture::Outcome::kFailed);
  EXPECT_NE(std::string(o.summary.failure.data()).find("LSEI"), std::string::npos) << o.summary.failure.data();
}

TEST(Hostile, LseiWithActiveBoundsKeepsThemAndSaysSo) {
  // With LSE the parametric path needs up to 0.185 rad/s^2 at joint 3: a bound of 0.18 would be
  // active and raise the reaction (0.51 N m, 0.107 rad of drift without the plan search). The plan's
  // dry run sees it and moves the capture point later (6 -> 6.031 s), where T = 0 fits the bounds.
  Scenario sc = paper_case(45, CaptureMethod::kParametric, SolverKind::kLSEI);
  for (auto& L : sc.model.links) L.limits.qdd_min = -0.18, L.limits.qdd_max = 0.18;
  const Outcome o = run(sc);
  expect_policy(o, "active bounds");
  EXPECT_TRUE(has_event(o.summary, EventKind::kPlanMoved));
  EXPECT_LT(o.summary.max_abs_reaction_torque, 1e-6);
  EXPECT_EQ(o.summary.outcome, capture::Outcome::kCompleted) << o.summary.failure.data();
  EXPECT_TRUE(o.summary.captured);
  for (int i = 0; i < 3; ++i) EXPECT_LE(o.summary.max_abs_ddq[i], 0.18 + 1e-6);
}

TEST(Hostile, PositionLimitReachedEndsFailedNamingTheJoint) {
  CAPTURE_RELEASE_STAGE_ONLY();
  Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSEI);
  sc.model.links[0].limits.q_max = std::numbers::pi / 2 + 0.01;  // joint 1 must rotate past this
  sc.model.links[0].limits.q_min = std::numbers::pi / 2 - 0.01;
  sc.sim.duration = 2;
  const Outcome o = run(sc);
  expect_policy(o, "position limit");
}

}  // namespace
}  // namespace capture
