// The target as a rigid body (target.inertial): torque-free motion by Euler's
// equations, integrated with the robot's RK4 (core/spatial/target.h), checked
// against conservation laws, closed forms and finite differences; the scenario
// field's rules; a POSE capture that feeds the grasp frame's angular
// acceleration forward.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/spatial/simulator.h"
#include "core/spatial/target.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

using spatial::GraspState;
using spatial::SpatialTarget;
using spatial::TargetInertia;
using spatial::TargetSpin;
using spatial::TargetTrack;

/// An asymmetric body (principal moments 1, 2, 3 kg m^2 about axes tilted in the body frame), its centre of
/// mass off the origin, tumbling about no principal axis.
SpatialTarget asymmetric_target() {
  SpatialTarget T;
  T.position0_world = Vector3d(1.0, -0.5, 2.0);
  T.velocity_world = Vector3d(0.01, 0.02, -0.005);
  T.orientation0 = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Vector3d(0.2, -0.4, 1.0).normalized()));
  T.omega_world = Vector3d(0.3, 0.5, -0.4);
  T.grasp_position_body = Vector3d(0.4, 0.1, -0.2);
  T.grasp_orientation_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vector3d::UnitX()));
  TargetInertia in;
  in.mass = 120.0;
  in.com_body = Vector3d(0.05, -0.1, 0.15);
  const Matrix3d Q = Eigen::AngleAxisd(0.4, Vector3d(1.0, 1.0, 0.0).normalized()).toRotationMatrix();
  in.I_com_body = Q * Vector3d(1.0, 2.0, 3.0).asDiagonal() * Q.transpose();
  T.set_inertia(in);
  return T;
}

/// One simulator step of the track (the simulator's stage sequence).
void step(TargetTrack& tr, double dt) {
  tr.stage(0, 0.0);
  tr.stage(1, 0.5 * dt);
  tr.stage(2, 0.5 * dt);
  tr.stage(3, dt);
  tr.integrate();
}

Matrix3d rotation(const TargetSpin& s) {
  return Eigen::Quaterniond(s.quat_wxyz[0], s.quat_wxyz[1], s.quat_wxyz[2], s.quat_wxyz[3]).normalized().toRotationMatrix();
}

struct Drift {
  double momentum = 0.0;  ///< max |L(t) - L(0)| / |L(0)|, world
  double energy = 0.0;    ///< max |E(t) - E(0)| / E(0)
};
Drift conservation(const SpatialTarget& T, double dt, double duration) {
  TargetTrack tr;
  tr.init(T, dt, 0.0);
  const Matrix3d& I = T.inertial.I_com_body;
  auto L = [&](const TargetSpin& s) { return Vector3d(rotation(s) * (I * s.omega_body)); };
  auto E = [&](const TargetSpin& s) { return 0.5 * s.omega_body.dot(I * s.omega_body); };
  const Vector3d L0 = L(tr.spin());
  const double E0 = E(tr.spin());
  Drift d;
  const int steps = static_cast<int>(std::lround(duration / dt));
  for (int i = 0; i < steps; ++i) {
    step(tr, dt);
    d.momentum = std::max(d.momentum, (L(tr.spin()) - L0).norm() / L0.norm());
    d.energy = std::max(d.energy, std::abs(E(tr.spin()) - E0) / E0);
  }
  return d;
}

TEST(RigidTarget, TorqueFreeMotionConservesMomentumAndEnergyToTheIntegratorsOrder) {
  const SpatialTarget T = asymmetric_target();
  const Drift coarse = conservation(T, 0.02, 40.0), fine = conservation(T, 0.01, 40.0);
  std::printf("[ rigid target ] drift over 40 s: dt 0.02 s: |dL|/|L| %.2e, |dE|/E %.2e; dt 0.01 s: %.2e, %.2e\n",
              coarse.momentum, coarse.energy, fine.momentum, fine.energy);
  EXPECT_LT(fine.momentum, 1e-8);
  EXPECT_LT(fine.energy, 1e-8);
  // Fourth order: halving dt divides the drift by about 16 (at least 10 here).
  EXPECT_GT(coarse.momentum / fine.momentum, 10.0);
  EXPECT_GT(coarse.energy / fine.energy, 10.0);
  // And the body really tumbles: its world angular velocity changes (a constant one would be the kinematic target).
  TargetTrack tr;
  tr.init(T, 0.01, 0.0);
  for (int i = 0; i < 500; ++i) step(tr, 0.01);
  EXPECT_GT((tr.grasp_now(5.0).omega - T.omega_world).norm(), 0.05);
}

TEST(RigidTarget, GraspFrameKinematicsMatchFiniteDifferences) {
  const SpatialTarget T = asymmetric_target();
  const double dt = 1e-3;
  TargetTrack tr;
  tr.init(T, dt, 0.0);
  std::vector<GraspState> g;
  for (int i = 0; i <= 3000; ++i) {
    g.push_back(tr.grasp_now(i * dt));
    step(tr, dt);
  }
  double worst_v = 0.0, worst_a = 0.0, worst_alpha = 0.0, worst_w = 0.0;
  for (std::size_t i = 1; i + 1 < g.size(); i += 97) {
    const Vector3d v_fd = (g[i + 1].position - g[i - 1].position) / (2 * dt);
    const Vector3d a_fd = (g[i + 1].velocity - g[i - 1].velocity) / (2 * dt);
    const Vector3d alpha_fd = (g[i + 1].omega - g[i - 1].omega) / (2 * dt);
    // omega from the orientation: R' R^T = [omega].
    const Matrix3d Rd = (g[i + 1].orientation.toRotationMatrix() - g[i - 1].orientation.toRotationMatrix()) / (2 * dt);
    const Matrix3d W = Rd * g[i].orientation.toRotationMatrix().transpose();
    const Vector3d w_fd(W(2, 1), W(0, 2), W(1, 0));
    worst_v = std::max(worst_v, (v_fd - g[i].velocity).norm());
    worst_a = std::max(worst_a, (a_fd - g[i].acceleration).norm());
    worst_alpha = std::max(worst_alpha, (alpha_fd - g[i].alpha).norm());
    worst_w = std::max(worst_w, (w_fd - g[i].omega).norm());
  }
  // Central differences: O(dt^2) with |derivatives| ~ 1, so ~1e-6 and far below the quantities (~0.1-1).
  EXPECT_LT(worst_v, 1e-6);
  EXPECT_LT(worst_a, 1e-6);
  EXPECT_LT(worst_alpha, 1e-6);
  EXPECT_LT(worst_w, 1e-6);
  // At t = 0: the body origin moves at target.velocity, the centre of mass at v + omega x R0 c.
  const Vector3d c_world = T.orientation0 * T.inertial.com_body;
  const Vector3d origin_velocity = g[0].velocity - g[0].omega.cross(T.orientation0 * T.grasp_position_body);
  EXPECT_LT((origin_velocity - T.velocity_world).norm(), 1e-15);
  EXPECT_LT((T.line_velocity() - (T.velocity_world + T.omega_world.cross(c_world))).norm(), 1e-15);
}

TEST(RigidTarget, APrincipalAxisSpinIsTheClosedForm) {
  // The spin about the body's third principal axis, the centre of mass on that axis: the kinematic target's
  // closed form (constant world omega, R(t) = exp([omega] t) R0) to round-off.
  SpatialTarget T;
  T.position0_world = Vector3d(0.5, 0.2, 1.0);
  T.velocity_world = Vector3d(0.02, 0.0, 0.01);
  T.orientation0 = Eigen::Quaterniond(Eigen::AngleAxisd(1.1, Vector3d(0.3, 1.0, -0.2).normalized()));
  T.omega_world = 0.6 * (T.orientation0 * Vector3d::UnitZ());
  T.grasp_position_body = Vector3d(0.3, -0.2, 0.1);
  SpatialTarget R = T;
  TargetInertia in;
  in.mass = 50.0;
  in.com_body = Vector3d(0.0, 0.0, 0.25);
  in.I_com_body = Vector3d(2.0, 3.0, 4.0).asDiagonal();
  R.set_inertia(in);
  const double dt = 1e-3;
  TargetTrack tr;
  tr.init(R, dt, 0.0);
  double worst_p = 0.0, worst_v = 0.0, worst_q = 0.0, worst_w = 0.0, worst_alpha = 0.0;
  for (int i = 0; i <= 10000; ++i) {
    const double t = i * dt;
    const GraspState a = tr.grasp_now(t), b = T.grasp(t);
    worst_p = std::max(worst_p, (a.position - b.position).norm());
    worst_v = std::max(worst_v, (a.velocity - b.velocity).norm());
    worst_q = std::max(worst_q, a.orientation.angularDistance(b.orientation));
    worst_w = std::max(worst_w, (a.omega - b.omega).norm());
    worst_alpha = std::max(worst_alpha, a.alpha.norm());
    step(tr, dt);
  }
  EXPECT_LT(worst_p, 1e-12);
  EXPECT_LT(worst_v, 1e-12);
  EXPECT_LT(worst_q, 1e-12);
  EXPECT_LT(worst_w, 1e-13);
  EXPECT_LT(worst_alpha, 1e-15);  // round-off of R0^T omega off the axis
}

/// K(k) = pi / (2 AGM(1, sqrt(1 - k^2))), the complete elliptic integral of the first kind.
double elliptic_k(double k2) {
  double a = 1.0, b = std::sqrt(1.0 - k2);
  for (int i = 0; i < 40 && std::abs(a - b) > 1e-16 * a; ++i) {
    const double an = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = an;
  }
  return std::numbers::pi / (2.0 * a);
}

TEST(RigidTarget, AnIntermediateAxisSpinFlipsWithTheEllipticPeriod) {
  // I1 < I2 < I3, spun about axis 2 with a small component about axis 3: unstable, omega_2 flips sign.
  // Landau-Lifshitz (section 37), L^2 > 2 E I2: omega_2 = A sn(lambda t), so omega_2 crosses zero every
  // 2 K(k) / lambda, lambda = sqrt((I3 - I2)(L^2 - 2 E I1) / (I1 I2 I3)),
  // k^2 = (I2 - I1)(2 E I3 - L^2) / ((I3 - I2)(L^2 - 2 E I1)).
  const double I1 = 1.0, I2 = 2.0, I3 = 3.0;
  SpatialTarget T;
  T.omega_world = Vector3d(0.0, 0.5, 0.01);  // orientation0 = identity: body = world at t = 0
  TargetInertia in;
  in.mass = 10.0;
  in.I_com_body = Vector3d(I1, I2, I3).asDiagonal();
  T.set_inertia(in);
  const Vector3d w = T.omega_world;
  const double L2 = I1 * I1 * w.x() * w.x() + I2 * I2 * w.y() * w.y() + I3 * I3 * w.z() * w.z();
  const double E2 = I1 * w.x() * w.x() + I2 * w.y() * w.y() + I3 * w.z() * w.z();  // 2 E
  ASSERT_GT(L2, E2 * I2);
  const double lambda = std::sqrt((I3 - I2) * (L2 - E2 * I1) / (I1 * I2 * I3));
  const double k2 = (I2 - I1) * (E2 * I3 - L2) / ((I3 - I2) * (L2 - E2 * I1));
  const double half_period = 2.0 * elliptic_k(k2) / lambda;  // [s]
  const double dt = 1e-3;
  TargetTrack tr;
  tr.init(T, dt, 0.0);
  std::vector<double> crossings;
  double prev = tr.spin().omega_body.y();
  for (int i = 1; i <= static_cast<int>(3.6 * half_period / dt); ++i) {
    step(tr, dt);
    const double cur = tr.spin().omega_body.y();
    if ((prev > 0.0) != (cur > 0.0)) crossings.push_back((i - 1) * dt + dt * prev / (prev - cur));
    prev = cur;
  }
  ASSERT_GE(crossings.size(), 3u) << "half period " << half_period << " s";
  for (std::size_t i = 1; i < crossings.size(); ++i) {
    const double gap = crossings[i] - crossings[i - 1];
    std::printf("[ rigid target ] omega_2 flip %zu after %.6f s (closed form %.6f s)\n", i, gap, half_period);
    EXPECT_NEAR(gap, half_period, 1e-6 * half_period);
  }
}

TEST(RigidTarget, TheSensorsTruthALatencyBackIsTheTrajectorysOwn) {
  // grasp_at(t) for a t between past steps: one RK4 step from the state before it, against a run whose
  // step lands on t exactly (dt / 8, the same t).
  const SpatialTarget T = asymmetric_target();
  const double dt = 0.008;
  TargetTrack tr, fine;
  tr.init(T, dt, 0.1);
  fine.init(T, dt / 8, 0.0);
  for (int i = 0; i < 200; ++i) step(tr, dt);  // t = 1.6 s
  const double t_past = 1.6 - 0.077;           // a latency back, between steps
  for (int i = 0; i < static_cast<int>(std::lround(t_past / (dt / 8))); ++i) step(fine, dt / 8);
  const GraspState a = tr.grasp_at(t_past), b = fine.grasp_now(t_past);
  EXPECT_LT((a.position - b.position).norm(), 1e-9);
  EXPECT_LT(a.orientation.angularDistance(b.orientation), 1e-9);
  EXPECT_LT((a.omega - b.omega).norm(), 1e-9);
  // At a step boundary it is the stored state itself.
  const GraspState s = tr.grasp_at(1.6), now = tr.grasp_now(1.6);
  EXPECT_EQ(s.position, now.position);
  EXPECT_EQ(s.omega, now.omega);
}

// The scenario field: parsed, checked field by field, and a POSE capture with the precessing body.
v1::Scenario dual_arm_case() { return test::load_scenario("spatial/dual_arm_servicer_tumbling_free_shape_lse_pose.json"); }

/// The errors of a scenario for one field, joined.
std::string errors_for(const v1::Scenario& s, const std::string& field) {
  std::string out;
  for (const auto& e : io::validate(s))
    if (e.field == field) out += e.rule + "\n";
  return out;
}

void set_inertia(v1::Scenario& s, double mass, const Vector3d& moments) {
  v1::TargetInertial* in = s.mutable_target()->mutable_inertial();
  in->set_mass(mass);
  in->mutable_com()->set_x(0.05);
  in->mutable_com()->set_y(-0.02);
  in->mutable_inertia()->set_ixx(moments.x());
  in->mutable_inertia()->set_iyy(moments.y());
  in->mutable_inertia()->set_izz(moments.z());
  in->mutable_inertia()->set_ixy(0.3);
}

TEST(RigidTarget, TheInertialFieldIsCheckedFieldByField) {
  v1::Scenario s = dual_arm_case();
  set_inertia(s, 200.0, Vector3d(20.0, 35.0, 45.0));
  for (const auto& e : io::validate(s)) ADD_FAILURE() << e.to_string();
  v1::Scenario bad = s;
  bad.mutable_target()->mutable_inertial()->set_mass(0.0);
  EXPECT_NE(errors_for(bad, "target.inertial.mass").find("must be > 0"), std::string::npos);
  bad = s;
  bad.mutable_target()->mutable_inertial()->mutable_inertia()->set_izz(80.0);  // 20 + 35 < 80
  EXPECT_NE(errors_for(bad, "target.inertial.inertia").find("triangle inequality"), std::string::npos);
  bad = s;
  bad.mutable_target()->mutable_inertial()->mutable_inertia()->set_ixy(40.0);  // |ixy| > sqrt(ixx iyy)
  EXPECT_NE(errors_for(bad, "target.inertial.inertia").find("positive definite"), std::string::npos);
  bad = s;
  bad.mutable_target()->mutable_inertial()->mutable_inertia()->set_iyz(std::nan(""));
  EXPECT_NE(errors_for(bad, "target.inertial.inertia.iyz").find("finite"), std::string::npos);
  bad = s;
  bad.mutable_target()->mutable_inertial()->mutable_com()->set_z(500.0);
  EXPECT_NE(errors_for(bad, "target.inertial.com").find("at most 100"), std::string::npos);
  // A planar robot's target is a point.
  v1::Scenario planar = test::load_scenario("paper_t1_45deg_free_shape_lse.json");
  set_inertia(planar, 200.0, Vector3d(20.0, 35.0, 45.0));
  EXPECT_NE(errors_for(planar, "target.inertial").find("URDF robots only"), std::string::npos);
}

struct Rows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
};

TEST(RigidTarget, APoseCaptureOfAPrecessingBodyFeedsItsAngularAccelerationForward) {
  v1::Scenario s = dual_arm_case();
  set_inertia(s, 200.0, Vector3d(12.0, 30.0, 40.0));
  s.mutable_sim()->set_output_rate(1000);  // every step (dt = 1 ms)
  for (const auto& e : io::validate(s)) ADD_FAILURE() << e.to_string();
  const spatial::SpatialScenario sc = io::to_spatial(s);
  ASSERT_TRUE(sc.target.rigid);
  spatial::SpatialSimulator sim(sc);
  Rows out;
  sim.run(out);
  const spatial::SpatialSummary& sum = sim.summary();
  ASSERT_EQ(sum.outcome, Outcome::kCompleted) << sum.failure.data();
  EXPECT_TRUE(sum.captured);
  EXPECT_TRUE(sum.held);
  ASSERT_GT(out.rows.size(), 100u);
  // From the rows alone: the body's world angular momentum is conserved while its angular velocity turns
  // (the target columns: grasp frame q_g = R R_g, so R = q_g R_g^-1).
  const Matrix3d& I = sc.target.inertial.I_com_body;
  auto momentum = [&](const spatial::SpatialSample& r) {
    const Eigen::Quaterniond qg(r.target_quat[0], r.target_quat[1], r.target_quat[2], r.target_quat[3]);
    const Matrix3d R = (qg * sc.target.grasp_orientation_body.conjugate()).normalized().toRotationMatrix();
    return Vector3d(R * I * R.transpose() * r.target_omega);
  };
  const Vector3d L0 = momentum(out.rows.front());
  double drift = 0.0;
  for (const auto& r : out.rows) drift = std::max(drift, (momentum(r) - L0).norm() / L0.norm());
  EXPECT_LT(drift, 1e-9);
  const Vector3d w0 = out.rows.front().target_omega, w1 = out.rows.back().target_omega;
  EXPECT_GT((w1 - w0).norm(), 0.05 * w0.norm()) << "the body should precess";  // 7% over 8 s at 0.07 rad/s
  // The rotation error decays to far below the PD's steady lag |alpha| / kp_rot (what it would settle at
  // without the angular feed-forward); alpha from the rows by a central difference.
  const std::size_t n = out.rows.size();
  const double h = out.rows[n - 1].t - out.rows[n - 2].t;
  const Vector3d alpha = (out.rows[n - 1].target_omega - out.rows[n - 3].target_omega) / (2 * h);
  const double lag = alpha.norm() / sc.capture.kp_rot;  // [rad]
  std::printf("[ rigid target ] POSE capture at %.3f s; final |e_R| %.2e rad, PD lag without feed-forward %.2e rad\n",
              sum.capture_time, out.rows.back().err_rot, lag);
  EXPECT_GT(lag, 1e-5);
  EXPECT_LT(out.rows.back().err_rot, 0.01 * lag);
  EXPECT_LE(sum.max_abs_reaction_torque, 1e-9);  // LSE: still reactionless
}

TEST(RigidTarget, ASensedPrecessingBodyIsMeasuredAtItsTrueState) {
  // The RIGID_BODY filter (a constant-rate model: the precession is a model error it does not know) on a
  // rigid target, measurements a latency old: the run captures, and the estimation errors it reports stay
  // at the scale of the noise (measured against the integrated truth, not the kinematic closed form).
  v1::Scenario s = dual_arm_case();
  set_inertia(s, 200.0, Vector3d(12.0, 30.0, 40.0));
  v1::Sensing* se = s.mutable_sensing();
  se->set_rate(100);
  se->set_latency(0.02);
  se->set_position_noise(1e-4);
  se->set_orientation_noise(1e-4);
  se->set_seed(7);
  se->set_process_noise(1e-6);
  for (const auto& e : io::validate(s)) ADD_FAILURE() << e.to_string();
  spatial::SpatialSimulator sim(io::to_spatial(s));
  Rows out;
  sim.run(out);
  const spatial::SpatialSummary& sum = sim.summary();
  ASSERT_EQ(sum.outcome, Outcome::kCompleted) << sum.failure.data();
  EXPECT_TRUE(sum.captured);
  const UncertaintyFigures& u = sum.uncertainty;
  std::printf("[ rigid target ] sensed: %lld measurements, max estimation errors %.2e m, %.2e m/s\n",
              static_cast<long long>(u.measurements), u.max_estimation_position_error, u.max_estimation_velocity_error);
  // One measurement every 10 ms, each used once it is 20 ms old, until the run ends (held).
  const double t_end = out.rows.back().t;
  EXPECT_NEAR(static_cast<double>(u.measurements), (t_end - 0.02) * 100.0 + 1.0, 1.01);
  EXPECT_TRUE(std::isfinite(u.max_estimation_position_error));
  EXPECT_LT(u.max_estimation_position_error, 0.05);  // [m] the prior's 1 cm draw and the model error, not metres
}

TEST(RigidTarget, ARigidTargetThatDoesNotTurnMovesAsTheKinematicOne) {
  // The same scenario twice: without inertial, and with it but zero angular velocity (no rotation, so the centre
  // of mass and the body origin move alike): the same run up to the round-off of the two grasp-point sums.
  v1::Scenario a = dual_arm_case();
  a.mutable_target()->clear_angular_velocity();
  a.mutable_sim()->set_duration(2.0);
  v1::Scenario b = a;
  set_inertia(b, 200.0, Vector3d(12.0, 30.0, 40.0));
  Rows ra, rb;
  spatial::SpatialSimulator sa(io::to_spatial(a)), sb(io::to_spatial(b));
  sa.run(ra);
  sb.run(rb);
  ASSERT_EQ(ra.rows.size(), rb.rows.size());
  double dq = 0.0, dp = 0.0;
  for (std::size_t i = 0; i < ra.rows.size(); ++i) {
    dq = std::max(dq, (ra.rows[i].q - rb.rows[i].q).cwiseAbs().maxCoeff());
    dp = std::max(dp, (ra.rows[i].target_position - rb.rows[i].target_position).norm());
  }
  EXPECT_LT(dp, 1e-14);
  EXPECT_LT(dq, 1e-10);
  EXPECT_EQ(sa.summary().captured, sb.summary().captured);
  EXPECT_EQ(sa.summary().capture_time, sb.summary().capture_time);
}

}  // namespace
}  // namespace capture
