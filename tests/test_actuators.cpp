// Joint torque limits on the plant (docs/uncertainty.md
// "Actuators"). The figures the engines report (time_saturated,
// saturation_events, the torque_saturated events) are checked against an
// independent count over the per-step states the sinks receive; the applied
// torques against the limits; the reaction the saturation causes against the
// unsaturated LSE run (|T| ~ 1e-13 there); and the saturation is internal, so
// the plant's momentum stays conserved.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/test_actuators_util.h"
#include "scenario/uncertainty_io.h"

namespace capture {
namespace {

using test_act::errors_at;
using test_act::expect_valid;
using test_act::load_case;

void add_limit(v1::Scenario& s, const std::string& joint, double max_torque) {
  auto* j = s.mutable_actuators()->add_joints();
  j->set_joint(joint);
  j->set_max_torque(max_torque);
}

/// An independent count over the states: steps with any |tau_i| at its limit, entries into that state per joint.
struct Count {
  std::vector<double> limit;
  std::vector<char> was;
  long saturated_steps = 0, entries = 0, steps = 0;
  double max_excess = -1e300;  ///< max over steps and joints of |tau_i| - limit_i [N m]
  void add(const double* tau, int n) {
    bool any = false;
    ++steps;
    if (was.empty()) was.assign(n, 0);
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(limit[i])) continue;
      const bool at = std::abs(tau[i]) >= limit[i] * (1.0 - 1e-12);
      max_excess = std::max(max_excess, std::abs(tau[i]) - limit[i]);
      if (at && !was[i]) ++entries;
      was[i] = at;
      any = any || at;
    }
    if (any) ++saturated_steps;
  }
};

struct PlanarCounter : SimulationSink {
  Count c;
  std::vector<Event> events;
  void on_state(const Sample& s) override { c.add(s.tau.data(), static_cast<int>(s.tau.size())); }
  void on_event(const Event& e) override { events.push_back(e); }
};

struct SpatialCounter : spatial::SpatialSink {
  Count c;
  std::vector<Event> events;
  void on_sample(const spatial::SpatialSample& s) override { c.add(s.tau.data(), static_cast<int>(s.tau.size())); }
  void on_event(const Event& e) override { events.push_back(e); }
};

/// A validated URDF scenario run with the independent count on every row.
struct SpatialRun {
  spatial::SpatialScenario sc;
  SpatialCounter cnt;
  spatial::SpatialSummary summary;
};
SpatialRun run_counted(const v1::Scenario& s) {
  expect_valid(s);
  SpatialRun out;
  out.sc = io::to_spatial(s);
  spatial::SpatialSimulator sim(out.sc);
  out.cnt.c.limit = out.sc.actuators.max_torque;
  sim.run(out.cnt);
  out.summary = sim.summary();
  return out;
}

int count_kind(const std::vector<Event>& ev, EventKind k) {
  int n = 0;
  for (const auto& e : ev) n += e.kind == k;
  return n;
}

TEST(Actuators, AbsentSectionIsOffAndBitIdentical) {
  const v1::Scenario s = load_case("paper_t1_45deg_free_shape_lse");
  const Scenario off = io::to_core(s);
  EXPECT_FALSE(off.actuators.enabled);
  // A section with only infinite limits (planar robot, empty list) is on but never saturates: the same bits.
  v1::Scenario on_msg = s;
  on_msg.mutable_actuators();
  expect_valid(on_msg);
  const Scenario on = io::to_core(on_msg);
  ASSERT_TRUE(on.actuators.enabled);
  ASSERT_EQ(on.actuators.max_torque.size(), 3u);
  for (double L : on.actuators.max_torque) EXPECT_TRUE(std::isinf(L));
  Simulator a(off), b(on);
  SimulationSink none;
  a.run(none);
  b.run(none);
  EXPECT_EQ(a.summary().max_abs_reaction_torque, b.summary().max_abs_reaction_torque);
  EXPECT_EQ(a.summary().capture_time, b.summary().capture_time);
  EXPECT_EQ(a.summary().final_attitude_error, b.summary().final_attitude_error);
  EXPECT_EQ(b.summary().uncertainty.time_saturated, 0.0);
  EXPECT_EQ(b.summary().uncertainty.saturation_events, 0);
}

TEST(Actuators, PlanarSaturationIsReportedCountedAndCausesAReaction) {
  v1::Scenario s = load_case("paper_t1_45deg_free_shape_lse");
  Simulator free_run(io::to_core(s));
  PlanarCounter peak;
  peak.c.limit.assign(3, std::numeric_limits<double>::infinity());
  double tau2_max = 0.0;
  struct Peak : SimulationSink {
    double* m;
    void on_state(const Sample& x) override { *m = std::max(*m, std::abs(x.tau[1])); }
  } pk;
  pk.m = &tau2_max;
  free_run.run(pk);
  ASSERT_GT(tau2_max, 0.0);
  EXPECT_LT(free_run.summary().max_abs_reaction_torque, 1e-10);  // LSE: reactionless without the limit

  const double limit = 0.5 * tau2_max;  // [N m] joint 2 saturates around its peak
  add_limit(s, "joint_2", limit);
  expect_valid(s);
  const Scenario sc = io::to_core(s);
  ASSERT_TRUE(sc.actuators.enabled);
  EXPECT_EQ(sc.actuators.max_torque[1], limit);
  EXPECT_TRUE(std::isinf(sc.actuators.max_torque[0]));
  Simulator sim(sc);
  PlanarCounter cnt;
  cnt.c.limit = sc.actuators.max_torque;
  sim.run(cnt);
  const Summary& r = sim.summary();
  const UncertaintyFigures& u = r.uncertainty;
  EXPECT_GT(cnt.c.saturated_steps, 0);
  EXPECT_NEAR(u.time_saturated, cnt.c.saturated_steps * sc.sim.dt, 1e-9);
  EXPECT_EQ(u.saturation_events, cnt.c.entries);
  EXPECT_EQ(count_kind(cnt.events, EventKind::kTorqueSaturatedEnter), cnt.c.entries);
  EXPECT_GE(count_kind(cnt.events, EventKind::kTorqueSaturatedLeave), cnt.c.entries - 1);
  EXPECT_LE(cnt.c.max_excess, 1e-12 * limit);  // applied torques never exceed the limit
  for (const auto& e : cnt.events)
    if (e.kind == EventKind::kTorqueSaturatedEnter) {
      EXPECT_STREQ(std::string(e.detail.data()).substr(0, 7).c_str(), "joint_2");
      EXPECT_GT(std::abs(e.value), limit);  // the commanded torque
    }
  std::printf("[planar] joint_2 limit %.4g N m: %ld saturated steps, %ld entries, max |T| %.4g N m (unlimited %.3g), "
              "captured %d, angular momentum drift %.3g\n",
              limit, cnt.c.saturated_steps, cnt.c.entries, r.max_abs_reaction_torque,
              free_run.summary().max_abs_reaction_torque, r.captured, r.angular_momentum_drift);
  // The reaction the saturation causes: the torque missing from the reactionless solution reaches the base.
  EXPECT_GT(r.max_abs_reaction_torque, 1e-3 * limit);
  // Internal: the plant's momentum is conserved all the same.
  EXPECT_LT(r.angular_momentum_drift, 1e-9);
  EXPECT_LT(r.linear_momentum_drift, 1e-9);
}

TEST(Actuators, PlanarDigitalControlSaturatesTheHeldTorque) {
  v1::Scenario s = load_case("paper_t1_45deg_free_shape_lse");
  s.mutable_sim()->set_control_rate(100);
  add_limit(s, "joint_2", 0.05);
  expect_valid(s);
  const Scenario sc = io::to_core(s);
  Simulator sim(sc);
  PlanarCounter cnt;
  cnt.c.limit = sc.actuators.max_torque;
  sim.run(cnt);
  EXPECT_GT(cnt.c.saturated_steps, 0);
  EXPECT_NEAR(sim.summary().uncertainty.time_saturated, cnt.c.saturated_steps * sc.sim.dt, 1e-9);
  EXPECT_EQ(sim.summary().uncertainty.saturation_events, cnt.c.entries);
  EXPECT_LE(cnt.c.max_excess, 1e-12);
}

TEST(Actuators, UrdfEffortsAreTheDefaultAndTheListOverrides) {
  v1::Scenario s = load_case("spatial/servicer_7dof_free_shape_lse_position");
  s.mutable_actuators();
  expect_valid(s);
  const spatial::SpatialScenario sc = io::to_spatial(s);
  ASSERT_TRUE(sc.actuators.enabled);
  ASSERT_EQ(static_cast<int>(sc.actuators.max_torque.size()), sc.model.n);
  for (int i = 0; i < sc.model.n; ++i) EXPECT_EQ(sc.actuators.max_torque[i], sc.model.limits[i + 1].effort);
  EXPECT_EQ(sc.actuators.max_torque[0], 200.0);  // robots/servicer_7dof.urdf, joint 1: effort="200"
  add_limit(s, sc.model.joint_names[4], 3.0);
  expect_valid(s);
  const spatial::SpatialScenario over = io::to_spatial(s);
  EXPECT_EQ(over.actuators.max_torque[3], 3.0);
  EXPECT_EQ(over.actuators.max_torque[0], 200.0);
}

TEST(Actuators, UrdfSaturationIsReportedCountedAndCausesAReaction) {
  v1::Scenario s = load_case("spatial/servicer_7dof_free_shape_lse_position");
  s.mutable_sim()->set_output_rate(1000);  // a row at every step (dt = 1 ms): the count sees every state
  const spatial::SpatialScenario probe = io::to_spatial(s);
  // The URDF efforts (150-200 N m) never bind here; the elbow's is lowered to 40 % of its unlimited peak.
  spatial::SpatialSimulator free_run(probe);
  struct Peak : spatial::SpatialSink {
    double m = 0.0;
    void on_sample(const spatial::SpatialSample& x) override { m = std::max(m, std::abs(x.tau[3])); }
  } pk;
  free_run.run(pk);
  ASSERT_GT(pk.m, 0.0);
  const double limit = 0.4 * pk.m;
  add_limit(s, probe.model.joint_names[4], limit);
  const SpatialRun run = run_counted(s);
  const spatial::SpatialScenario& sc = run.sc;
  const SpatialCounter& cnt = run.cnt;
  const spatial::SpatialSummary& r = run.summary;
  EXPECT_GT(cnt.c.saturated_steps, 0);
  EXPECT_EQ(cnt.c.steps, r.steps + 1);
  EXPECT_NEAR(r.uncertainty.time_saturated, cnt.c.saturated_steps * sc.sim.dt, 1e-9);
  EXPECT_EQ(r.uncertainty.saturation_events, cnt.c.entries);
  EXPECT_EQ(count_kind(cnt.events, EventKind::kTorqueSaturatedEnter), cnt.c.entries);
  EXPECT_LE(cnt.c.max_excess, 1e-12 * 200.0);
  for (const auto& e : cnt.events)
    if (e.kind == EventKind::kTorqueSaturatedEnter)
      EXPECT_EQ(std::string(e.detail.data()).rfind(probe.model.joint_names[4], 0), 0u) << e.detail.data();
  std::printf("[urdf] %s limit %.4g N m: %ld saturated steps, %ld entries, max |T| %.4g N m (unlimited %.3g), "
              "captured %d, attitude drift %.3g rad (unlimited %.3g), angular momentum drift %.3g\n",
              probe.model.joint_names[4].c_str(), limit, cnt.c.saturated_steps, cnt.c.entries, r.max_abs_reaction_torque,
              free_run.summary().max_abs_reaction_torque, r.captured, r.base_attitude_drift,
              free_run.summary().base_attitude_drift, r.angular_momentum_drift);
  EXPECT_LT(free_run.summary().max_abs_reaction_torque, 1e-8);
  EXPECT_GT(r.max_abs_reaction_torque, 1e-2 * limit);
  EXPECT_LT(r.angular_momentum_drift, 1e-8);
  EXPECT_LT(r.linear_momentum_drift, 1e-8);
  // The summary carries the figures (RunSummary 57, 58).
  const v1::RunSummary p = io::to_proto(r, sc);
  EXPECT_EQ(p.time_saturated(), r.uncertainty.time_saturated);
  EXPECT_EQ(p.saturation_events(), r.uncertainty.saturation_events);
}

TEST(Actuators, OpenLoopTorquesAreClampedAsTheClosedFormSays) {
  // shoulder_yaw's open-loop torque is 6 sin(2 pi 0.4 t) N m; at a 3 N m limit it is clamped while
  // |sin(2 pi 0.4 t)| > 1/2: over t in [0, 3] s (phase 0 .. 2.4 pi) that is 4 pi / 3 + (0.4 pi - pi / 6) rad
  // of phase, i.e. 1.5667 pi / (0.8 pi) = 1.958 s, entered three times (phase pi/6, 7 pi/6, 13 pi/6).
  v1::Scenario s = load_case("open_loop_servicer_7dof");
  ASSERT_EQ(s.open_loop().joints(0).amplitude(), 6.0);
  ASSERT_EQ(s.open_loop().joints(0).frequency(), 0.4);
  s.mutable_sim()->set_output_rate(1000);
  add_limit(s, "shoulder_yaw", 3.0);
  const SpatialRun run = run_counted(s);
  const SpatialCounter& cnt = run.cnt;
  const double expect_time = (4.0 * M_PI / 3.0 + 0.4 * M_PI - M_PI / 6.0) / (2.0 * M_PI * 0.4);
  EXPECT_NEAR(run.summary.uncertainty.time_saturated, expect_time, 2.5e-3);
  EXPECT_NEAR(run.summary.uncertainty.time_saturated, cnt.c.saturated_steps * run.sc.sim.dt, 1e-9);
  EXPECT_EQ(run.summary.uncertainty.saturation_events, 3);
  EXPECT_EQ(cnt.c.entries, 3);
  EXPECT_LE(cnt.c.max_excess, 1e-12);
  EXPECT_LT(run.summary.angular_momentum_drift, 1e-8);
}

TEST(Actuators, ValidationNamesTheFieldAndTheRule) {
  v1::Scenario planar = load_case("paper_t1_45deg_free_shape_lse");
  add_limit(planar, "joint_4", 1.0);   // 3 links
  add_limit(planar, "joint_1", 0.0);   // not > 0
  add_limit(planar, "joint_1", 2.0);   // twice
  add_limit(planar, "", 1.0);          // no name
  add_limit(planar, "joint_2", std::numeric_limits<double>::infinity());
  add_limit(planar, "joint_3", std::nan(""));
  add_limit(planar, "joint_3x", -1.0);
  EXPECT_EQ(errors_at(planar, "actuators.joints[0].joint", "not a moving joint"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[1].max_torque", "> 0 and finite"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[2].joint", "listed twice"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[2].max_torque"), 0);
  EXPECT_EQ(errors_at(planar, "actuators.joints[3].joint", "must name"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[4].max_torque", "finite"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[5].max_torque", "finite"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[6].joint", "not a moving joint"), 1);
  EXPECT_EQ(errors_at(planar, "actuators.joints[6].max_torque"), 1);

  v1::Scenario urdf = load_case("spatial/servicer_7dof_free_shape_lse_position");
  add_limit(urdf, "gripper_tip", 1.0);  // a link, not a joint
  add_limit(urdf, "joint_1", 1.0);      // the planar naming does not apply to a URDF robot
  EXPECT_EQ(errors_at(urdf, "actuators.joints[0].joint", "not a moving joint"), 1);
  EXPECT_EQ(errors_at(urdf, "actuators.joints[1].joint", "not a moving joint"), 1);
}

}  // namespace
}  // namespace capture
