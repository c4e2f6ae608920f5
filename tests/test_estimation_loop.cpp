// Sensing in closed loop: the controller sees the target only
// through the sensor and the filter; capture, errors and the CSV's target
// columns stay on the true state (scenarios/uncertainty/*_sensed.json, the
// spatial tumbling POSE case with the RIGID_BODY filter), the seed decides
// the bits, and the section's validation names field and rule.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "core/spatial/jacobian.h"
#include "core/uncertainty/rng.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

v1::Scenario load(const std::string& rel) { return test::load_scenario(rel); }

/// sensing: rate [Hz], latency [s], position noise [m], seed; orientation noise [rad] if > 0.
void add_sensing(v1::Scenario& s, double rate, double latency, double noise, std::uint64_t seed, double rot = 0.0) {
  v1::Sensing* se = s.mutable_sensing();
  se->set_rate(rate);
  se->set_latency(latency);
  se->set_position_noise(noise);
  se->set_seed(seed);
  if (rot > 0.0) se->set_orientation_noise(rot);
}

void expect_valid(const v1::Scenario& s) {
  for (const auto& e : io::validate(s)) ADD_FAILURE() << e.to_string();
}

struct Rows : SimulationSink {
  std::vector<Sample> rows;
  void on_state(const Sample& s) override { rows.push_back(s); }
};

struct PlanarRun {
  explicit PlanarRun(const Scenario& sc) : sim(sc) { sim.run(rows); }
  Rows rows;
  Simulator sim;
};

/// Every double of the figures and of the states, bit for bit.
bool same_bits(const PlanarRun& a, const PlanarRun& b) {
  if (a.rows.rows.size() != b.rows.rows.size()) return false;
  for (std::size_t i = 0; i < a.rows.rows.size(); ++i) {
    const Sample &x = a.rows.rows[i], &y = b.rows.rows[i];
    if (std::memcmp(x.ee_position.data(), y.ee_position.data(), sizeof(double) * 2) != 0 ||
        std::memcmp(x.tau.data(), y.tau.data(), sizeof(double) * x.tau.size()) != 0)
      return false;
  }
  const UncertaintyFigures &u = a.sim.summary().uncertainty, &v = b.sim.summary().uncertainty;
  return std::memcmp(&u.estimation_position_error_at_capture, &v.estimation_position_error_at_capture,
                     sizeof(double)) == 0 &&
         std::memcmp(&u.max_estimation_velocity_error, &v.max_estimation_velocity_error, sizeof(double)) == 0 &&
         a.sim.summary().capture_time == b.sim.summary().capture_time;
}

TEST(SensedCapture, PaperFreeShapeLseCapturesOnTheTrueStateAndReportsTheEstimationError) {
  const v1::Scenario msg = load("uncertainty/paper_t1_45deg_free_shape_lse_sensed.json");
  expect_valid(msg);
  const Scenario sc = io::to_core(msg);
  ASSERT_TRUE(sc.sensing.enabled);
  EXPECT_EQ(sc.sensing.filter, FilterKind::kConstantVelocity);
  EXPECT_EQ(sc.sensing.rate, 20.0);
  EXPECT_EQ(sc.sensing.latency, 0.05);
  EXPECT_EQ(sc.sensing.position_noise, 1e-3);
  PlanarRun run(sc);
  const Summary& s = run.sim.summary();
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  const UncertaintyFigures& u = s.uncertainty;
  // Measurements k with 0.05 k + 0.05 <= the final time.
  EXPECT_EQ(u.measurements, static_cast<std::int64_t>(std::floor((s.final_time - 0.05) * 20.0 + 1e-6)) + 1);
  // The target columns are the true target's, and the errors are measured against them.
  const Sample* at_capture = nullptr;
  for (const Sample& r : run.rows.rows) {
    const Vector2d p = sc.target.position(r.t);
    ASSERT_NEAR((r.target_position - p).norm(), 0.0, 1e-12) << r.t;
    ASSERT_NEAR(r.err_pos, (r.ee_position - p).norm(), 1e-12);
    if (r.t == s.capture_time) at_capture = &r;
  }
  ASSERT_NE(at_capture, nullptr);
  EXPECT_LE((at_capture->ee_position - sc.target.position(s.capture_time)).norm(), sc.capture.position_tolerance);
  EXPECT_LE((at_capture->ee_velocity - sc.target.velocity()).norm(), sc.capture.velocity_tolerance);
  // The estimation figures: below the tolerance at capture (many measurements in), the peak at least the prior's
  // error at t = 0 (no measurement has arrived before 0.05 s): sigma_p times the first two normal draws.
  Rng prior(derive_seed(sc.sensing.seed, 0));
  const double n1 = prior.normal(), n2 = prior.normal();
  const double e0 = sc.sensing.prior_position_sigma * std::hypot(n1, n2);
  EXPECT_GE(u.max_estimation_position_error, e0);
  EXPECT_GT(u.estimation_position_error_at_capture, 0.0);
  EXPECT_LT(u.estimation_position_error_at_capture, sc.capture.position_tolerance);
  EXPECT_LE(u.estimation_position_error_at_capture, u.max_estimation_position_error);
  EXPECT_LE(u.estimation_velocity_error_at_capture, u.max_estimation_velocity_error);
  EXPECT_EQ(u.estimation_orientation_error_at_capture, 0.0);
  // LSE keeps the reaction null on the estimate as on the truth (the plant is the model here).
  EXPECT_LT(s.max_abs_reaction_torque, 1e-10);
  // The summary message carries them.
  const v1::RunSummary p = io::to_proto(s, sc);
  EXPECT_EQ(p.measurements(), u.measurements);
  EXPECT_EQ(p.estimation_position_error_at_capture(), u.estimation_position_error_at_capture);
  EXPECT_EQ(p.max_estimation_velocity_error(), u.max_estimation_velocity_error);
}

TEST(SensedCapture, SameSeedSameBitsAnotherSeedOtherBitsAndNoSectionTheOldRun) {
  v1::Scenario msg = load("uncertainty/paper_t1_45deg_free_shape_lse_sensed.json");
  msg.mutable_sim()->set_duration(3.0);
  const Scenario sc = io::to_core(msg);
  PlanarRun a(sc), b(sc);
  EXPECT_TRUE(same_bits(a, b));
  Scenario other = sc;
  other.sensing.seed = sc.sensing.seed + 1;
  PlanarRun c(other);
  EXPECT_FALSE(same_bits(a, c));
  // Without the section: the plain paper case, whose figures say nothing was sensed.
  Scenario plain = sc;
  plain.sensing = SensingOptions{};
  PlanarRun d(plain);
  v1::Scenario plain_msg = load("paper_t1_45deg_free_shape_lse.json");
  plain_msg.mutable_sim()->set_duration(3.0);
  PlanarRun e(io::to_core(plain_msg));
  EXPECT_TRUE(same_bits(d, e));
  EXPECT_FALSE(same_bits(a, d));
  EXPECT_EQ(d.sim.summary().uncertainty.measurements, 0);
  EXPECT_EQ(d.sim.summary().uncertainty.max_estimation_position_error, 0.0);
}

TEST(SensedCapture, ParametricPlanIsMadeFromThePriorAndNotReplanned) {
  v1::Scenario msg = load("paper_t1_45deg_parametric_lse.json");
  add_sensing(msg, 20, 0.05, 1e-3, 4);
  expect_valid(msg);
  const Scenario sc = io::to_core(msg);
  PlanarRun run(sc);
  const Summary& s = run.sim.summary();
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  // The prior's line (mean = truth + sigma n, the draws of derive_seed(seed, 0)) holds the capture point.
  Rng prior(derive_seed(sc.sensing.seed, 0));
  Vector2d p0 = sc.target.position0_world, v0 = sc.target.velocity();
  p0.x() += sc.sensing.prior_position_sigma * prior.normal();
  p0.y() += sc.sensing.prior_position_sigma * prior.normal();
  v0.x() += sc.sensing.prior_velocity_sigma * prior.normal();
  v0.y() += sc.sensing.prior_velocity_sigma * prior.normal();
  const HalfCirclePlan& plan = run.sim.plan();
  const Vector2d d = plan.capture_world - p0;
  EXPECT_NEAR(d.x() * v0.y() - d.y() * v0.x(), 0.0, 1e-9) << "the capture point is on the prior's line";
  EXPECT_NEAR((p0 + plan.t_capture * v0 - plan.capture_world).norm(), 0.0, 1e-9) << "and is reached at t_capture";
  int planned = 0;
  for (const Event& e : s.events) planned += e.kind == EventKind::kPlanned;
  EXPECT_EQ(planned, 1);
}

TEST(SensedCapture, SpatialTumblingPoseRunsWithTheRigidBodyFilter) {
  v1::Scenario msg = load("spatial/dual_arm_servicer_tumbling_free_shape_lse_pose.json");
  add_sensing(msg, 20, 0.05, 1e-3, 3, 1e-3);
  expect_valid(msg);
  const spatial::SpatialScenario sc = io::to_spatial(msg);
  ASSERT_EQ(sc.sensing.filter, FilterKind::kRigidBody) << "FILTER_UNSPECIFIED: a tumbling target, a POSE task";
  spatial::SpatialSimulator sim(sc);
  struct Sink : spatial::SpatialSink {
    const spatial::SpatialScenario* sc = nullptr;
    double worst = 0.0;
    void on_sample(const spatial::SpatialSample& r) override {
      worst = std::max(worst, (r.target_position - sc->target.grasp(r.t).position).norm());
    }
  } sink;
  sink.sc = &sc;
  sim.run(sink);
  const spatial::SpatialSummary& s = sim.summary();
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_EQ(sink.worst, 0.0) << "the target columns are the true grasp point";
  EXPECT_TRUE(s.captured);
  const UncertaintyFigures& u = s.uncertainty;
  EXPECT_GT(u.measurements, 20);
  EXPECT_GT(u.estimation_orientation_error_at_capture, 0.0);
  EXPECT_LT(u.estimation_orientation_error_at_capture, sc.capture.orientation_tolerance);
  EXPECT_LT(u.estimation_position_error_at_capture, sc.capture.position_tolerance);
  EXPECT_GE(u.max_estimation_orientation_error, u.estimation_orientation_error_at_capture);
  EXPECT_LE(s.capture_orientation_error, sc.capture.orientation_tolerance);
  EXPECT_LT(s.max_abs_reaction_torque, 1e-9);
}

TEST(SensingValidation, EveryRuleNamesItsField) {
  auto errors_of = [](v1::Scenario s) {
    std::string all;
    for (const auto& e : io::validate(s)) all += e.to_string() + "\n";
    return all;
  };
  v1::Scenario base = load("paper_t1_45deg_free_shape_lse.json");
  add_sensing(base, 20, 0.0, 1e-3, 0);
  EXPECT_EQ(errors_of(base), "");
  struct Case {
    const char* field;
    void (*edit)(v1::Sensing&);
  };
  const Case cases[] = {
      {"sensing.rate: must be > 0", [](v1::Sensing& s) { s.set_rate(0); }},
      {"sensing.rate: must be at most 1 / sim.dt", [](v1::Sensing& s) { s.set_rate(2000); }},
      {"sensing.latency: must be >= 0", [](v1::Sensing& s) { s.set_latency(-0.1); }},
      {"sensing.latency: must be < sim.duration", [](v1::Sensing& s) { s.set_latency(20); }},
      {"sensing.position_noise: must be > 0", [](v1::Sensing& s) { s.set_position_noise(0); }},
      {"sensing.position_noise: must be at most", [](v1::Sensing& s) { s.set_position_noise(11); }},
      {"sensing.orientation_noise: applies to the RIGID_BODY filter only",
       [](v1::Sensing& s) { s.set_orientation_noise(1e-3); }},
      {"sensing.filter: RIGID_BODY needs a URDF robot", [](v1::Sensing& s) { s.set_filter(v1::Sensing::RIGID_BODY); }},
      {"sensing.process_noise: must be >= 0", [](v1::Sensing& s) { s.set_process_noise(-1); }},
      {"sensing.prior.position_sigma: must be > 0", [](v1::Sensing& s) { s.mutable_prior()->set_position_sigma(0); }},
      {"sensing.prior.velocity_sigma: must be a finite number",
       [](v1::Sensing& s) { s.mutable_prior()->set_velocity_sigma(NAN); }},
      {"sensing.prior.orientation_sigma: applies to the RIGID_BODY filter only",
       [](v1::Sensing& s) { s.mutable_prior()->set_orientation_sigma(0.1); }},
  };
  for (const Case& c : cases) {
    v1::Scenario s = base;
    c.edit(*s.mutable_sensing());
    EXPECT_NE(errors_of(s).find(c.field), std::string::npos) << c.field << "\n got: " << errors_of(s);
  }
  // URDF robots: RIGID_BODY needs orientation_noise; CONSTANT_VELOCITY cannot serve a POSE task.
  v1::Scenario pose = load("spatial/dual_arm_servicer_tumbling_free_shape_lse_pose.json");
  add_sensing(pose, 20, 0.0, 1e-3, 0);
  EXPECT_NE(errors_of(pose).find("sensing.orientation_noise: required"), std::string::npos) << errors_of(pose);
  pose.mutable_sensing()->set_orientation_noise(1e-3);
  EXPECT_EQ(errors_of(pose), "");
  pose.mutable_sensing()->set_filter(v1::Sensing::CONSTANT_VELOCITY);
  EXPECT_NE(errors_of(pose).find("sensing.filter: CONSTANT_VELOCITY estimates the grasp point only"),
            std::string::npos);
  v1::Scenario open = load("open_loop_servicer_7dof.json");
  add_sensing(open, 20, 0.0, 1e-3, 0);
  EXPECT_NE(errors_of(open).find("sensing: needs a target to sense"), std::string::npos) << errors_of(open);
}

}  // namespace
}  // namespace capture
