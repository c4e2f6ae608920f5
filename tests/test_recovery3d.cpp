// Attitude recovery in 3D (docs/uncertainty.md "Attitude
// recovery in 3D"). While T = T_d holds and |T_d| is not clipped, the base
// obeys alpha = -k_omega omega - k_theta dtheta; for small angles each world
// axis follows theta'' + k_omega theta' + k_theta theta = 0. The simulated
// base rate and attitude error are compared with that ODE's closed form
// (critically damped, theta(0) = 0, theta'(0) = omega0:
// theta(t) = omega0 t e^(-w t), theta'(t) = omega0 (1 - w t) e^(-w t)),
// computed here, not by the code under test.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/spatial/simulator.h"
#include "core/uncertainty/recovery3d.h"
#include "scenario/scenario_io.h"
#include "tests/test_actuators_util.h"

namespace capture {
namespace {

using test_act::errors_at;
using test_act::expect_valid;
using test_act::load_case;

struct Rows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  std::vector<Event> events;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
  void on_event(const Event& e) override { events.push_back(e); }
};

bool has_event(const std::vector<Event>& ev, EventKind k) {
  for (const auto& e : ev)
    if (e.kind == k) return true;
  return false;
}

TEST(Recovery3d, LawMatchesItsDefinition) {
  AttitudeRecovery rec;
  rec.enabled = true;
  rec.k_omega = 3.0;
  rec.k_theta = 2.0;
  rec.max_torque = 100.0;
  Eigen::Matrix3d I;
  I << 10, 1, 0.5, 1, 12, -0.3, 0.5, -0.3, 8;
  const Eigen::Vector3d w(0.1, -0.2, 0.05);
  // q_b = exp(dtheta / 2) q_ref: the error comes back as the rotation vector.
  const Eigen::Vector3d dth(0.02, -0.01, 0.03);
  const Eigen::Quaterniond q_ref(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Quaterniond q_b = Eigen::Quaterniond(Eigen::AngleAxisd(dth.norm(), dth.normalized())) * q_ref;
  const Eigen::Vector3d e = attitude_error_world(q_b, q_ref);
  EXPECT_LT((e - dth).norm(), 1e-14);
  bool sat = true;
  const Eigen::Vector3d T = recovery_torque_3d(rec, I, w, dth, sat);
  EXPECT_FALSE(sat);
  const Eigen::Vector3d expect = I * (-3.0 * w - 2.0 * dth) + w.cross(I * w);
  EXPECT_LT((T - expect).norm(), 1e-14);
  rec.max_torque = 0.5 * expect.norm();
  const Eigen::Vector3d Ts = recovery_torque_3d(rec, I, w, dth, sat);
  EXPECT_TRUE(sat);
  EXPECT_NEAR(Ts.norm(), rec.max_torque, 1e-14);
  EXPECT_LT((Ts.normalized() - expect.normalized()).norm(), 1e-14);  // direction kept
}

TEST(Recovery3d, BaseRateDecaysAsTheClosedFormAndTheRunCaptures) {
  const v1::Scenario s = load_case("spatial/servicer_7dof_recovery_lse_slow");
  expect_valid(s);
  v1::Scenario fine = s;
  fine.mutable_sim()->set_output_rate(100);
  const spatial::SpatialScenario sc = io::to_spatial(fine);
  ASSERT_TRUE(sc.solver.recovery.enabled);
  const double k_w = sc.solver.recovery.k_omega, k_th = sc.solver.recovery.k_theta;
  ASSERT_EQ(k_w * k_w, 4.0 * k_th);  // critically damped: the closed form below
  const double w = 0.5 * k_w;
  const Eigen::Vector3d omega0 = sc.v0.segment<3>(3);
  ASSERT_NEAR(omega0.norm(), 0.005, 1e-15);
  spatial::SpatialSimulator sim(sc);
  Rows out;
  sim.run(out);
  const spatial::SpatialSummary& r = sim.summary();
  ASSERT_EQ(r.outcome, Outcome::kCompleted);
  EXPECT_TRUE(r.captured);
  EXPECT_TRUE(r.held);
  EXPECT_LT(r.final_base_rate, 1e-3);
  EXPECT_LT(r.final_base_rate, 0.01 * omega0.norm());
  EXPECT_FALSE(has_event(out.events, EventKind::kRecoveryLimitedEnter));  // T = T_d held exactly throughout
  EXPECT_FALSE(has_event(out.events, EventKind::kRecoverySaturatedEnter));
  EXPECT_GT(r.max_recovery_torque, 0.0);
  EXPECT_LE(r.max_recovery_torque, sc.solver.recovery.max_torque);
  EXPECT_LT(r.angular_momentum_drift, 1e-8);  // the base's momentum went to the arm
  const Eigen::Quaterniond q_ref(sc.q0[3], sc.q0[4], sc.q0[5], sc.q0[6]);
  double worst_rate = 0.0, worst_angle = 0.0;
  for (const auto& row : out.rows) {
    const double t = row.t, ex = std::exp(-w * t);
    const Eigen::Vector3d rate_cf = omega0 * (1.0 - w * t) * ex;
    const Eigen::Vector3d angle_cf = omega0 * t * ex;
    const Eigen::Quaterniond q_b(row.base_quat[0], row.base_quat[1], row.base_quat[2], row.base_quat[3]);
    worst_rate = std::max(worst_rate, (row.base_omega - rate_cf).norm());
    worst_angle = std::max(worst_angle, (attitude_error_world(q_b, q_ref) - angle_cf).norm());
  }
  std::printf("[recovery3d] omega0 %.3g rad/s: worst |omega - closed form| %.3g rad/s, worst |dtheta - closed form| %.3g "
              "rad; final rate %.3g rad/s; capture %.4g s\n",
              omega0.norm(), worst_rate, worst_angle, r.final_base_rate, r.capture_time);
  // The initial rate sets the axis and dtheta stays parallel to omega: a rotation about one fixed axis, for
  // which 2 Log is exactly the angle and the ODE holds exactly; what is left is RK4's error.
  EXPECT_LT(worst_rate, 1e-9 * omega0.norm()) << worst_rate;
  EXPECT_LT(worst_angle, 1e-9 * omega0.norm() / w) << worst_angle;
  // The joint travel that stopping the base costs: more than without recovery.
  v1::Scenario off = s;
  off.mutable_solver()->clear_attitude_recovery();
  spatial::SpatialSimulator plain(io::to_spatial(off));
  spatial::SpatialSink none;
  plain.run(none);
  EXPECT_GT(r.joint_travel, plain.summary().joint_travel);
  EXPECT_NEAR(plain.summary().final_base_rate, omega0.norm(), 1e-9);  // T = 0 keeps the rate
}

TEST(Recovery3d, ShippedCaseStopsAFiftyMilliradianPerSecondSpin) {
  // scenarios/spatial/servicer_7dof_recovery_lse.json: 0.05 rad/s about z, the arm stretched out (it must take
  // |I_W omega0| = 6 N m s of angular momentum from the base); it passes two damped algorithmic singularities.
  const v1::Scenario s = load_case("spatial/servicer_7dof_recovery_lse");
  expect_valid(s);
  const spatial::SpatialScenario sc = io::to_spatial(s);
  ASSERT_NEAR(sc.v0.segment<3>(3).norm(), 0.05, 1e-15);
  spatial::SpatialSimulator sim(sc);
  Rows out;
  sim.run(out);
  const spatial::SpatialSummary& r = sim.summary();
  EXPECT_TRUE(r.captured);
  EXPECT_TRUE(r.held);
  EXPECT_LT(r.final_base_rate, 1e-3);
  EXPECT_TRUE(has_event(out.events, EventKind::kRecoveryLimitedEnter));  // the singular passages are reported
  const Eigen::Vector3d L0 = Eigen::Vector3d(0, 0, 120.0 * 0.05);  // base izz 120 kg m^2 (robots/servicer_7dof.urdf)
  EXPECT_LT(r.angular_momentum_drift, 1e-5 * L0.norm());
  v1::Scenario off = s;
  off.mutable_solver()->clear_attitude_recovery();
  spatial::SpatialSimulator plain(io::to_spatial(off));
  spatial::SpatialSink none;
  plain.run(none);
  EXPECT_NEAR(plain.summary().final_base_rate, 0.05, 1e-9);
  EXPECT_GT(r.joint_travel, plain.summary().joint_travel);
  std::printf("[recovery3d] 0.05 rad/s: final rate %.3g rad/s, joint travel %.4g rad (without recovery %.4g)\n",
              r.final_base_rate, r.joint_travel, plain.summary().joint_travel);
}

TEST(Recovery3d, ClippedDemandReportsRecoverySaturated) {
  v1::Scenario s = load_case("spatial/servicer_7dof_recovery_lse_slow");
  s.mutable_solver()->mutable_attitude_recovery()->set_max_torque(0.5);  // the first demand is ~2.3 N m
  s.mutable_sim()->set_duration(1.0);
  s.mutable_capture()->clear_start_blend();  // the shipped 4 s blend is longer than this run
  expect_valid(s);
  const spatial::SpatialScenario sc = io::to_spatial(s);
  spatial::SpatialSimulator sim(sc);
  Rows out;
  sim.run(out);
  EXPECT_TRUE(has_event(out.events, EventKind::kRecoverySaturatedEnter));
  EXPECT_NEAR(sim.summary().max_recovery_torque, 0.5, 1e-12);
  // Clipped, still met: the reaction is the clipped T_d, |T| = 0.5 N m at t = 0.
  ASSERT_FALSE(out.rows.empty());
  EXPECT_NEAR(out.rows.front().reaction_moment.norm(), 0.5, 1e-6);
}

TEST(Recovery3d, ValidationAppliesThePlanarRulesAndNamesTheField) {
  const v1::Scenario good = load_case("spatial/servicer_7dof_recovery_lse_slow");
  expect_valid(good);
  v1::Scenario ls = good;
  ls.mutable_solver()->set_kind(v1::Solver::LS);
  ls.mutable_solver()->clear_reaction_axes();
  EXPECT_EQ(errors_at(ls, "solver.attitude_recovery", "not applicable to LS"), 1);
  v1::Scenario wt = good;
  wt.mutable_solver()->set_kind(v1::Solver::WEIGHTED);
  wt.mutable_solver()->set_torque_weight(0.0);
  EXPECT_EQ(errors_at(wt, "solver.attitude_recovery", "torque_weight"), 1);
  v1::Scenario z = good;
  z.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  EXPECT_EQ(errors_at(z, "solver.reaction_axes", "XYZ"), 1);
  v1::Scenario par = good;
  par.mutable_capture()->set_method(v1::Capture::PARAMETRIC);
  EXPECT_EQ(errors_at(par, "solver.attitude_recovery", "FREE_SHAPE"), 1);
  v1::Scenario gains = good;
  gains.mutable_solver()->mutable_attitude_recovery()->set_k_omega(0.0);
  gains.mutable_solver()->mutable_attitude_recovery()->set_k_theta(-1.0);
  gains.mutable_solver()->mutable_attitude_recovery()->set_max_torque(-2.0);
  EXPECT_EQ(errors_at(gains, "solver.attitude_recovery.k_omega"), 1);
  EXPECT_EQ(errors_at(gains, "solver.attitude_recovery.k_theta"), 1);
  EXPECT_EQ(errors_at(gains, "solver.attitude_recovery.max_torque"), 1);
}

}  // namespace
}  // namespace capture
