// Malformed or physically invalid scenarios are rejected with messages that
// name the field and the rule.
#include <gtest/gtest.h>

#include "scenario/scenario_io.h"

namespace capture {
namespace {

std::string paper_json() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_parametric_lse.json", text, err));
  return text;
}

v1::Scenario paper() {
  v1::Scenario s;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(paper_json(), s, fe)) << fe.to_string();
  return s;
}

/// The errors of a scenario, joined.
std::string errors_of(const v1::Scenario& s) {
  std::string out;
  for (const auto& e : io::validate(s)) out += e.to_string() + "\n";
  return out;
}

::testing::AssertionResult rejects(const v1::Scenario& s, const std::string& field, const std::string& rule_part) {
  for (const auto& e : io::validate(s))
    if (e.field == field && e.rule.find(rule_part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "expected " << field << " (" << rule_part << "), got:\n" << errors_of(s);
}

TEST(Validation, ThePaperCaseIsValid) { EXPECT_EQ(errors_of(paper()), ""); }

TEST(Validation, MassMustBePositive) {
  v1::Scenario s = paper();
  s.mutable_robot()->mutable_links(2)->set_mass(-1.0);
  EXPECT_TRUE(rejects(s, "robot.links[2].mass", "must be > 0"));
  s = paper();
  s.mutable_robot()->mutable_base()->set_mass(0.0);
  EXPECT_TRUE(rejects(s, "robot.base.mass", "must be > 0"));
}

TEST(Validation, NaNIsRejectedByName) {
  std::string j = paper_json();
  const std::string key = "\"inertia\": 0.8354";
  j.replace(j.find(key), key.size(), "\"inertia\": \"NaN\"");
  v1::Scenario s;
  io::FieldError fe;
  ASSERT_TRUE(io::parse_scenario_json(j, s, fe)) << fe.to_string();
  EXPECT_TRUE(rejects(s, "robot.links[0].inertia", "finite"));
}

TEST(Validation, UnknownEnumValueNamesTheField) {
  std::string j = paper_json();
  const std::string key = "\"PARAMETRIC\"";
  j.replace(j.find(key), key.size(), "\"SPIRAL\"");
  v1::Scenario s;
  io::FieldError fe;
  EXPECT_FALSE(io::parse_scenario_json(j, s, fe));
  EXPECT_NE(fe.to_string().find("method"), std::string::npos) << fe.to_string();
  EXPECT_NE(fe.to_string().find("SPIRAL"), std::string::npos) << fe.to_string();
}

TEST(Validation, UnknownFieldNamesTheField) {
  std::string j = paper_json();
  j.insert(j.find("\"sim\""), "\"simm\": {\"dt\": 1},");
  v1::Scenario s;
  io::FieldError fe;
  EXPECT_FALSE(io::parse_scenario_json(j, s, fe));
  EXPECT_NE(fe.to_string().find("simm"), std::string::npos) << fe.to_string();
}

TEST(Validation, StepMustBePositiveAndBounded) {
  v1::Scenario s = paper();
  s.mutable_sim()->set_dt(0.0);
  EXPECT_TRUE(rejects(s, "sim.dt", "must be > 0"));
  s.mutable_sim()->set_dt(-1e-3);
  EXPECT_TRUE(rejects(s, "sim.dt", "must be > 0"));
  s.mutable_sim()->set_dt(0.5);
  EXPECT_TRUE(rejects(s, "sim.dt", "within"));
}

TEST(Validation, DurationLimits) {
  v1::Scenario s = paper();
  s.mutable_sim()->set_duration(1e6);
  EXPECT_TRUE(rejects(s, "sim.duration", "at most 3600"));
  s.mutable_sim()->set_duration(3000);
  s.mutable_sim()->set_dt(1e-5);
  EXPECT_TRUE(rejects(s, "sim.duration", "steps exceeds the limit"));
  s = paper();
  s.mutable_sim()->clear_duration();
  EXPECT_TRUE(rejects(s, "sim.duration", "must be > 0"));
}

TEST(Validation, ArrayLengthsMatchTheLinks) {
  v1::Scenario s = paper();
  s.mutable_initial_state()->add_q(0.0);
  EXPECT_TRUE(rejects(s, "initial_state.q", "one angle per link (3), got 4"));
  s = paper();
  s.mutable_initial_state()->add_qd(0.0);
  EXPECT_TRUE(rejects(s, "initial_state.qd", "one rate per link"));
  s = paper();
  for (int i = 0; i < 13; ++i) *s.mutable_robot()->add_links() = s.robot().links(0);
  EXPECT_TRUE(rejects(s, "robot.links", "1 to 12 links"));
}

TEST(Validation, LimitsMustBeConsistent) {
  v1::Scenario s = paper();
  auto* lim = s.mutable_robot()->mutable_links(1)->mutable_limits();
  lim->set_q_min(1.0);
  lim->set_q_max(-1.0);
  EXPECT_TRUE(rejects(s, "robot.links[1].limits", "q_min must be < q_max"));
  lim->clear_q_min();
  lim->clear_q_max();
  lim->set_qdd_min(2.0);
  lim->set_qdd_max(1.0);
  EXPECT_TRUE(rejects(s, "robot.links[1].limits", "qdd_min must be < qdd_max"));
  lim->clear_qdd_min();
  lim->clear_qdd_max();
  lim->set_qd_max(-1.0);
  EXPECT_TRUE(rejects(s, "robot.links[1].limits.qd_max", "must be > 0"));
}

TEST(Validation, SolverNeedsEnoughLinks) {
  v1::Scenario s = paper();
  s.mutable_robot()->mutable_links()->RemoveLast();
  s.mutable_initial_state()->mutable_q()->RemoveLast();
  EXPECT_TRUE(rejects(s, "solver.kind", "LSE needs at least 3 links"));
  s.mutable_solver()->set_kind(v1::Solver::LS);
  EXPECT_EQ(errors_of(s), "");
}

TEST(Validation, RequiredEnumsAndRates) {
  v1::Scenario s = paper();
  s.mutable_capture()->clear_method();
  s.mutable_solver()->clear_kind();
  s.mutable_sim()->set_control_rate(300.0);  // 3.33 ms is not a whole number of 1 ms steps
  s.mutable_sim()->set_output_rate(-1.0);
  EXPECT_TRUE(rejects(s, "capture.method", "required"));
  EXPECT_TRUE(rejects(s, "solver.kind", "required"));
  EXPECT_TRUE(rejects(s, "sim.control_rate", "whole multiple"));
  EXPECT_TRUE(rejects(s, "sim.output_rate", "must be > 0"));
  EXPECT_GE(io::validate(s).size(), 4u);  // every problem, not the first
}

TEST(Validation, DefaultsApplyOnlyWhenAbsent) {
  v1::Scenario s = paper();
  s.mutable_capture()->clear_kp();
  s.mutable_capture()->set_hold(0.0);
  const Scenario c = io::to_core(s);
  EXPECT_DOUBLE_EQ(c.capture.kp, 7.7);
  EXPECT_DOUBLE_EQ(c.capture.hold, 0.0);  // explicit zero stays zero
}

TEST(Validation, AttitudeRecoveryFieldsAndSolver) {
  v1::Scenario s = paper();
  s.mutable_solver()->mutable_attitude_recovery();  // present with defaults: valid for LSE
  EXPECT_EQ(errors_of(s), "");
  EXPECT_TRUE(io::to_core(s).solver.recovery.enabled);
  EXPECT_FALSE(io::to_core(paper()).solver.recovery.enabled);  // absent: off
  s.mutable_solver()->set_kind(v1::Solver::LS);
  EXPECT_TRUE(rejects(s, "solver.attitude_recovery", "not applicable to LS"));
  s.mutable_solver()->set_kind(v1::Solver::WEIGHTED);
  s.mutable_solver()->set_torque_weight(0.0);
  EXPECT_TRUE(rejects(s, "solver.attitude_recovery", "non-zero solver.torque_weight"));
  s = paper();
  auto* rec = s.mutable_solver()->mutable_attitude_recovery();
  rec->set_k_omega(0.0);
  rec->set_k_theta(-1.0);
  rec->set_max_torque(0.0);
  EXPECT_TRUE(rejects(s, "solver.attitude_recovery.k_omega", "must be > 0"));
  EXPECT_TRUE(rejects(s, "solver.attitude_recovery.k_theta", "must be >= 0"));
  EXPECT_TRUE(rejects(s, "solver.attitude_recovery.max_torque", "must be > 0"));
  rec->set_k_omega(2.0);
  rec->set_k_theta(1.0);
  rec->set_max_torque(0.5);
  EXPECT_EQ(errors_of(s), "");
  const Scenario c = io::to_core(s);
  EXPECT_EQ(c.solver.recovery.k_omega, 2.0);
  EXPECT_EQ(c.solver.recovery.k_theta, 1.0);
  EXPECT_EQ(c.solver.recovery.max_torque, 0.5);
}

// Free-shape only, >= 0, start_blend within the run.
TEST(Validation, StartBlendAndEeAccelerationBound) {
  v1::Scenario s = paper();  // PARAMETRIC
  s.mutable_capture()->set_start_blend(1.0);
  EXPECT_TRUE(rejects(s, "capture.start_blend", "applies to FREE_SHAPE only"));
  s.mutable_capture()->set_max_ee_acceleration(2.0);
  EXPECT_TRUE(rejects(s, "capture.max_ee_acceleration", "applies to FREE_SHAPE only"));
  s.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);
  EXPECT_EQ(errors_of(s), "");
  s.mutable_capture()->set_start_blend(-0.5);
  EXPECT_TRUE(rejects(s, "capture.start_blend", "must be >= 0"));
  s.mutable_capture()->set_start_blend(s.sim().duration() + 1.0);
  EXPECT_TRUE(rejects(s, "capture.start_blend", "must be <= sim.duration"));
  s.mutable_capture()->set_max_ee_acceleration(-1.0);
  EXPECT_TRUE(rejects(s, "capture.max_ee_acceleration", "must be >= 0"));
  s = paper();  // shorter than a step: 1/Tb^2 would underflow to 0 and the blend give NaN
  s.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);
  s.mutable_capture()->set_start_blend(1e-200);
  EXPECT_TRUE(rejects(s, "capture.start_blend", "must be 0 (off) or >= sim.dt"));
  s = paper();  // 0 is "off" and valid for either method
  s.mutable_capture()->set_start_blend(0.0);
  s.mutable_capture()->set_max_ee_acceleration(0.0);
  EXPECT_EQ(errors_of(s), "");
}

/// The hold band is > 0 and no tighter than its tolerance.
TEST(Validation, HoldBandIsPositiveAndNoTighterThanTheTolerance) {
  v1::Scenario s = paper();
  s.mutable_capture()->set_hold_position_band(5e-4);  // tolerance 1e-3
  EXPECT_TRUE(rejects(s, "capture.hold_position_band", "must be >= capture.position_tolerance"));
  s = paper();
  s.mutable_capture()->set_hold_velocity_band(0.0);
  EXPECT_TRUE(rejects(s, "capture.hold_velocity_band", "must be > 0"));
  s = paper();
  s.mutable_capture()->clear_velocity_tolerance();  // the default 1e-3 applies
  s.mutable_capture()->set_hold_velocity_band(9e-4);
  EXPECT_TRUE(rejects(s, "capture.hold_velocity_band", "must be >= capture.velocity_tolerance"));
  s = paper();
  s.mutable_capture()->set_hold_position_band(1e-3);  // equal to the tolerance: allowed
  s.mutable_capture()->set_hold_velocity_band(0.01);
  EXPECT_EQ(errors_of(s), "");
  const Scenario c = io::to_core(s);
  EXPECT_EQ(c.capture.hold_position_band, 1e-3);
  EXPECT_EQ(c.capture.hold_velocity_band, 0.01);
  EXPECT_EQ(io::to_core(paper()).capture.hold_position_band, 0.0);  // absent: 0, twice the tolerance in the core
}

}  // namespace
}  // namespace capture
