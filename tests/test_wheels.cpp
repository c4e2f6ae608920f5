// Reaction wheels and the attitude controller after the grasp (attitude_control,
// core/spatial/wheels.h): the wheels' dynamics against the same robot with each
// wheel an explicit revolute child body of the base (its full inertia, the tree's
// own gyroscopic terms), the stack's total angular momentum (base, arm, target,
// wheels) over a post-capture phase with the wheels acting rebuilt from the rows,
// the controller off at rest leaving the run as it was, and the fields' rules.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/spatial/dynamics.h"
#include "core/spatial/grasp.h"
#include "core/spatial/simulator.h"
#include "core/spatial/wheels.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_scenario.h"
#include "tests/spatial_tree_util.h"

namespace capture {
namespace {

using spatial::Momentum;
using spatial::VecQ;
using spatial::VecV;
using spatial::VecW;

/// An axisymmetric rotor: axial inertia J about a, transverse T, centre of mass on the axis.
Matrix3d rotor_inertia(const Vector3d& a, double J, double T) {
  return J * a * a.transpose() + T * (Matrix3d::Identity() - a * a.transpose());
}

struct WheelCase {
  spatial::SpatialModel explicit_model;  ///< base + arm + one revolute body per wheel (joints n+1..n+nw)
  spatial::SpatialModel merged;          ///< base (wheels locked into it) + arm
  std::vector<spatial::ReactionWheel> wheels;
};

/// A random arm on a random base, and 4 wheels (the fourth skewed) at random places on the base.
WheelCase wheel_case(std::mt19937& rng) {
  spatial::test::TreeOptions o;
  o.n = 4;
  o.prismatic = 0.0;
  WheelCase c;
  c.merged = spatial::test::random_tree(o, rng);
  c.merged.inertia[0].mass = 200.0;
  c.merged.inertia[0].I_com = Vector3d(40.0, 55.0, 70.0).asDiagonal();
  c.explicit_model = c.merged;
  spatial::SpatialModel& e = c.explicit_model;
  std::uniform_real_distribution<double> P(-0.5, 0.5);
  const Vector3d axes[4] = {Vector3d::UnitX(), Vector3d::UnitY(), Vector3d::UnitZ(), Vector3d(1, 1, 1).normalized()};
  for (int i = 0; i < 4; ++i) {
    spatial::ReactionWheel w;
    w.axis = axes[i];
    w.inertia = 0.05 + 0.02 * i;
    c.wheels.push_back(w);
    const double mass = 3.0 + i, T = 0.6 * w.inertia;
    const Vector3d at(P(rng), P(rng), P(rng));
    // Explicit: a revolute child of the base about its axis through `at`.
    e.parent.push_back(0);
    spatial::BodyInertia B;
    B.mass = mass;
    B.I_com = rotor_inertia(w.axis, w.inertia, T);
    e.inertia.push_back(B);
    e.body_names.push_back("wheel" + std::to_string(i));
    e.joint_names.push_back("wheel_joint" + std::to_string(i));
    e.joint_type.push_back(spatial::JointType::kRevolute);
    spatial::Placement X;
    X.p = at;
    e.X_tree.push_back(X);
    e.axis.push_back(w.axis);
    e.limits.push_back({});
    ++e.n;
    // Merged: the rotor locked into the base.
    spatial::attach_to_link(c.merged.inertia[0], mass, at, B.I_com);
  }
  return c;
}

// The wheels' equations (the base less the rotors' axial inertia, the motor torques, omega x h_r) against the
// tree with each wheel an explicit body: the same accelerations and wheel rates to round-off, driven (motor
// torques given) and holding (the relative speeds kept: the torques that takes, fed to the explicit tree, give
// zero wheel acceleration).
TEST(Wheels, DynamicsMatchTheWheelsAsExplicitBodies) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const WheelCase c = wheel_case(rng);
    spatial::WheelAssembly wa;
    wa.init(c.wheels);
    const int n = c.merged.n, nw = wa.nw;
    const spatial::test::State s = spatial::test::random_state(c.merged, rng, 0.5);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    VecW Omega(nw), tau_w(nw);
    for (int i = 0; i < nw; ++i) Omega[i] = 50.0 * U(rng), tau_w[i] = 0.2 * U(rng);
    VecV tau(n);
    for (int i = 0; i < n; ++i) tau[i] = U(rng);
    // Explicit: q_wheel arbitrary (axisymmetric rotors), qd_wheel = Omega.
    VecQ qe(c.explicit_model.nq());
    VecV ve(c.explicit_model.nv()), taue(c.explicit_model.n);
    qe << s.q, VecV::Constant(nw, 0.3);
    ve << s.v, Omega;
    taue << tau, tau_w;
    spatial::SpatialWorkspace we(c.explicit_model), wm(c.merged);
    spatial::forward_dynamics(c.explicit_model, qe, ve, taue, we);
    const VecV vdot_e = we.vdot;

    spatial::WheelWorkspace ww;
    ww.init(c.merged.nv());
    const Matrix3d R = Eigen::Quaterniond(s.q[3], s.q[4], s.q[5], s.q[6]).normalized().toRotationMatrix();
    spatial::forward_dynamics(c.merged, s.q, s.v, tau, wm);
    VecV vdot = wm.vdot;
    VecW t = tau_w, Omegadot(nw);
    ASSERT_TRUE(spatial::wheel_dynamics(wa, R, s.v.segment<3>(3), Omega, true, wm.H, vdot, t, Omegadot, ww));
    const double scale = vdot_e.cwiseAbs().maxCoeff();
    EXPECT_LE((vdot - vdot_e.head(c.merged.nv())).cwiseAbs().maxCoeff(), 1e-11 * scale) << "trial " << trial;
    EXPECT_LE((Omegadot - vdot_e.tail(nw)).cwiseAbs().maxCoeff(), 1e-11 * scale) << "trial " << trial;
    // The momentum: the merged robot's plus h_r is the explicit tree's.
    const Momentum Me = spatial::momentum(c.explicit_model, qe, ve, we);
    const Momentum Mm = spatial::momentum(c.merged, s.q, s.v, wm);
    EXPECT_LE((Mm.angular + wa.momentum(R, Omega) - Me.angular).norm(), 1e-11 * Me.angular.norm());
    EXPECT_NEAR(spatial::kinetic_energy(c.merged, s.q, s.v, wm) + wa.energy(R, s.v.segment<3>(3), Omega),
                spatial::kinetic_energy(c.explicit_model, qe, ve, we), 1e-11 * spatial::kinetic_energy(c.explicit_model, qe, ve, we));

    // Holding: the torques returned keep the wheels' relative speeds in the explicit tree.
    vdot = wm.vdot;
    ASSERT_TRUE(spatial::wheel_dynamics(wa, R, s.v.segment<3>(3), Omega, false, wm.H, vdot, t, Omegadot, ww));
    EXPECT_EQ(Omegadot.cwiseAbs().maxCoeff(), 0.0);
    taue << tau, t;
    spatial::forward_dynamics(c.explicit_model, qe, ve, taue, we);
    EXPECT_LE(we.vdot.tail(nw).cwiseAbs().maxCoeff(), 1e-11 * scale) << "trial " << trial;
    EXPECT_LE((vdot - we.vdot.head(c.merged.nv())).cwiseAbs().maxCoeff(), 1e-11 * scale) << "trial " << trial;
  }
}

// The law: the torque the motors put on the base is -A tau = T asked (4 wheels: the least-norm split), and
// the common scale onto the bound of the wheel that needs it most.
TEST(Wheels, CommandGivesTheAskedTorqueOrScalesItWhole) {
  std::vector<spatial::ReactionWheel> w = spatial::default_wheels();
  w.push_back(w[0]);
  w.back().axis = Vector3d(1, 1, 1).normalized();
  spatial::WheelAssembly wa;
  wa.init(w);
  spatial::AttitudeControlOptions o;
  const Matrix3d I = Vector3d(100.0, 150.0, 200.0).asDiagonal();
  spatial::WheelCommand cmd;
  VecW Omega = VecW::Zero(wa.nw);
  wheel_command(wa, o, I, Vector3d(1e-4, -2e-4, 3e-4), Vector3d(1e-4, 0.0, -1e-4), Omega, cmd);
  EXPECT_EQ(cmd.torque_wheel, -1);
  EXPECT_LE((-(wa.A * cmd.tau) - cmd.T_asked).norm(), 1e-15);
  EXPECT_LE((cmd.T_asked + I * (o.kp * Vector3d(1e-4, -2e-4, 3e-4) + o.kd * Vector3d(1e-4, 0.0, -1e-4))).norm(), 1e-15);
  wheel_command(wa, o, I, Vector3d(0.05, -0.02, 0.01), Vector3d::Zero(), Omega, cmd);
  ASSERT_GE(cmd.torque_wheel, 0);
  EXPECT_NEAR(cmd.tau.cwiseAbs().cwiseQuotient(wa.max_torque).maxCoeff(), 1.0, 1e-15);
  EXPECT_LE((cmd.tau - cmd.torque_scale * cmd.tau_asked).norm(), 1e-15);
  // A wheel at its speed limit gets no torque that would speed it further, and keeps one that slows it.
  spatial::WheelAssembly w3;
  w3.init(spatial::default_wheels());
  VecW Om3 = VecW::Zero(3);
  Om3[2] = w[2].max_speed;
  wheel_command(w3, o, I, Vector3d(0.0, 0.0, 1e-3), Vector3d::Zero(), Om3, cmd);  // T_z < 0: tau_z = -T_z > 0
  ASSERT_GT(cmd.tau_asked[2], 0.0);
  EXPECT_EQ(cmd.speed_wheel, 2);
  EXPECT_EQ(cmd.tau[2], 0.0);
  wheel_command(w3, o, I, Vector3d(0.0, 0.0, -1e-3), Vector3d::Zero(), Om3, cmd);
  EXPECT_EQ(cmd.speed_wheel, -1);
  EXPECT_LT(cmd.tau[2], 0.0);
}

/// Every row of a run.
struct Rows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  std::vector<Event> events;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
  void on_event(const Event& e) override { events.push_back(e); }
};

const Event* find(const std::vector<Event>& ev, EventKind k) {
  for (const Event& e : ev)
    if (e.kind == k) return &e;
  return nullptr;
}

/// The robot's bodies at a row, classical kinematics (not the library's spatial algebra).
std::vector<spatial::test::BodyKin> row_kinematics(const spatial::SpatialScenario& sc, const spatial::SpatialSample& r) {
  VecQ q(sc.model.nq());
  VecV v(sc.model.nv());
  q << r.base_position, r.base_quat, r.q;
  v << r.base_velocity, r.base_omega, r.dq;
  return spatial::test::classical_kinematics(sc.model, q, v);
}

/// Angular momentum about the world origin of robot (the URDF's bodies, classical kinematics, not the
/// library's spatial algebra), target body and wheels (h_r from the wheel columns), from a row.
Vector3d stack_angular_momentum(const spatial::SpatialScenario& sc, const spatial::SpatialSample& r) {
  const auto K = row_kinematics(sc, r);
  Vector3d L = Vector3d::Zero();
  for (int i = 0; i <= sc.model.n; ++i) L += spatial::test::body_momentum(sc.model, K[i], i).head<3>();
  const Matrix3d Rt = Eigen::Quaterniond(r.body_quat[0], r.body_quat[1], r.body_quat[2], r.body_quat[3]).toRotationMatrix();
  const double mt = sc.target.inertial.mass;
  L += r.body_position.cross(mt * r.body_velocity) + Rt * sc.target.inertial.I_com_body * Rt.transpose() * r.body_omega;
  for (std::size_t i = 0; i < sc.attitude.wheels.size(); ++i)
    L += K[0].R * (sc.attitude.wheels[i].inertia * r.wheel_speed[i] * sc.attitude.wheels[i].axis);
  return L;
}

spatial::SpatialScenario compliant_with_wheels(double duration) {
  v1::Scenario m = test::load_scenario("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  m.mutable_attitude_control();  // the defaults
  EXPECT_TRUE(io::validate(m).empty());
  spatial::SpatialScenario sc = io::to_spatial(m);
  sc.sim.duration = duration;
  sc.sim.output_rate = 0;  // every step a row
  return sc;
}

struct MomentumRun {
  double drift = 0.0, L = 0.0, peak_wheel_momentum = 0.0, peak_tau = 0.0;
};

MomentumRun momentum_run(spatial::SpatialScenario sc) {
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.grasp.made);
  EXPECT_NE(find(sink.events, EventKind::kAttitudeControlOn), nullptr);
  MomentumRun out;
  const Vector3d L0 = stack_angular_momentum(sc, sink.rows.front());
  out.L = L0.norm();
  for (const auto& r : sink.rows) {
    out.drift = std::max(out.drift, (stack_angular_momentum(sc, r) - L0).norm());
    for (int i = 0; i < r.wheel_speed.size(); ++i) {
      out.peak_wheel_momentum = std::max(out.peak_wheel_momentum, std::abs(sc.attitude.wheels[i].inertia * r.wheel_speed[i]));
      out.peak_tau = std::max(out.peak_tau, std::abs(r.wheel_torque[i]));
    }
  }
  EXPECT_NEAR(out.peak_wheel_momentum, s.wheels.peak_wheel_momentum, 1e-12);
  return out;
}

// The shipped tumbling COMPLIANT capture with the default wheels: after contact the controller drives the
// wheels (they take momentum, the motors work at their torque bound); the total angular momentum of base,
// arms, target and wheels rebuilt from every row stays that before contact, to the integrator's order.
TEST(Wheels, StackMomentumWithTheWheelsActingIsConserved) {
  spatial::SpatialScenario sc = compliant_with_wheels(4.0);
  // DISTRIBUTED: the wheels take the momentum the arm hands them (under HOLD with LSE and the measured wrist
  // wrench the base feels nothing, and the wheels would have nothing to do).
  sc.post_capture.method = spatial::PostCaptureMethod::kDistributed;
  const MomentumRun a = momentum_run(sc);
  sc.sim.dt *= 0.5;
  const MomentumRun b = momentum_run(sc);
  EXPECT_GT(a.peak_wheel_momentum, 1e-3);  // the wheels do take momentum: the check has teeth
  EXPECT_GT(a.peak_tau, 1e-3);
  const bool order = a.drift > 1e-9 * a.L ? a.drift / b.drift > 12.0 : b.drift <= 1e-9 * b.L;
  EXPECT_TRUE(order) << "drift " << a.drift << " (dt 1 ms), " << b.drift << " (0.5 ms) of |L| " << a.L;
  EXPECT_LE(a.drift, 1e-9 * a.L);
  std::printf("[ figures ] |L| %.6g N m s: drift %.3g (dt 1 ms), %.3g (0.5 ms); peak wheel momentum %.4g N m s, "
              "peak motor torque %.4g N m\n",
              a.L, a.drift, b.drift, a.peak_wheel_momentum, a.peak_tau);
}

// attitude_control with the controller never on (delay past the run) and the wheels at rest: the rotors are
// part of the base, the run is the one without the section, row for row.
TEST(Wheels, ControllerOffAtRestKeepsTheRunAsItWas) {
  spatial::SpatialScenario with = compliant_with_wheels(3.0);
  with.attitude.delay = 100.0;
  spatial::SpatialScenario without = with;
  without.attitude = spatial::AttitudeControlOptions{};
  Rows a, b;
  spatial::SpatialSimulator sa(with), sb(without);
  sa.run(a);
  sb.run(b);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  ASSERT_TRUE(sa.summary().grasp.made);
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    ASSERT_EQ(a.rows[k].base_omega, b.rows[k].base_omega) << "row " << k;
    ASSERT_EQ(a.rows[k].dq, b.rows[k].dq) << "row " << k;
    ASSERT_EQ(a.rows[k].body_omega, b.rows[k].body_omega) << "row " << k;
  }
}

/// The shipped tumbling COMPLIANT dual-arm capture with the default wheels and post_capture.method.
spatial::SpatialScenario compliant_after(spatial::PostCaptureMethod method, double duration) {
  spatial::SpatialScenario sc = compliant_with_wheels(duration);
  sc.post_capture.method = method;
  sc.sim.output_rate = 100.0;
  return sc;
}

/// [kg m^2/s] The stack's angular momentum about its centre of mass (robot, target body, wheels) from a row.
Vector3d angular_momentum_about_com(const spatial::SpatialScenario& sc, const spatial::SpatialSample& r) {
  const auto K = row_kinematics(sc, r);
  double M = sc.target.inertial.mass;
  Vector3d c = M * r.body_position, P = M * r.body_velocity;
  for (int i = 0; i <= sc.model.n; ++i) {
    M += sc.model.inertia[i].mass;
    c += sc.model.inertia[i].mass * K[i].com;
    P += sc.model.inertia[i].mass * K[i].v_com;
  }
  c /= M;
  return stack_angular_momentum(sc, r) - c.cross(P);
}

// REACTIONLESS after the COMPLIANT grasp: the base's attitude does not move while the reaction null space
// lasts (the arm carries the momentum), until a joint's range or the null space runs out: the event names
// which, and the wheels take over (DISTRIBUTED).
TEST(Wheels, ReactionlessKeepsTheBaseStillUntilItsRangeRunsOut) {
  spatial::SpatialScenario sc = compliant_after(spatial::PostCaptureMethod::kReactionless, 12.0);
  // The default damping (the shipped HOLD case is gentler, 0.3 1/s): the arm's range runs out within the run.
  sc.grasp.post_contact_damping = 1.0;
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.grasp.made);
  const Event* end = find(sink.events, EventKind::kReactionlessEnded);
  ASSERT_NE(end, nullptr);
  const std::string why = end->detail.data();
  EXPECT_TRUE(why.find("joint '") != std::string::npos || why.find("null space") != std::string::npos) << why;
  const Event* on = find(sink.events, EventKind::kAttitudeControlOn);
  ASSERT_NE(on, nullptr);
  EXPECT_GE(on->t, end->t);  // the wheels take over at the hand-over, not at contact + delay
  Eigen::Vector4d q_contact = Eigen::Vector4d::Zero();
  double moved = 0.0;
  int during = 0;
  for (const auto& r : sink.rows) {
    if (r.t < s.grasp.time - 1e-12) continue;
    if (q_contact.isZero()) q_contact = r.base_quat;
    if (r.t > end->t - 1e-12) break;
    moved = std::max(moved, spatial::rotation_angle(q_contact, r.base_quat));
    ++during;
  }
  EXPECT_GT(during, 100);
  EXPECT_LT(moved, 1e-9);
  std::printf("[ figures ] REACTIONLESS: base attitude change %.3g rad over %.4g s after contact; %s at t = %.4g s\n",
              moved, end->t - s.grasp.time, why.c_str(), end->t);
}

// DISTRIBUTED: the wheels hold the base while the arm hands them the stack's momentum within their torque:
// at rest, and the wheels hold most of the angular momentum the stack had about its centre of mass; no faster than
// the wheels' torque allows (|L| / (sqrt(3) max_torque) for three orthogonal wheels).
TEST(Wheels, DistributedBringsTheStackToRestIntoTheWheels) {
  const spatial::SpatialScenario sc = compliant_after(spatial::PostCaptureMethod::kDistributed, 30.0);
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  const Event* rest = find(sink.events, EventKind::kAtRest);
  ASSERT_NE(rest, nullptr);
  ASSERT_TRUE(s.wheels.at_rest);
  EXPECT_NEAR(s.wheels.time_to_rest, rest->t - s.grasp.time, 1e-12);
  const Vector3d L = angular_momentum_about_com(sc, sink.rows.front());
  const auto& last = sink.rows.back();
  const Matrix3d R = Eigen::Quaterniond(last.base_quat[0], last.base_quat[1], last.base_quat[2], last.base_quat[3]).toRotationMatrix();
  Vector3d h = Vector3d::Zero();
  for (std::size_t i = 0; i < sc.attitude.wheels.size(); ++i)
    h += R * (sc.attitude.wheels[i].inertia * last.wheel_speed[i] * sc.attitude.wheels[i].axis);
  // At rest, checked on the row itself: base and target rates below 1e-3 rad/s, every joint below its
  // tolerance. That still leaves momentum in the bodies' motion (1e-3 rad/s on a stack of some 2000 kg m^2
  // about its centre of mass is up to ~2 N m s), so the wheels' share is checked by conservation, not by
  // |h - L|: h plus the bodies' own angular momentum is L, and the wheels hold most of it along L.
  const spatial::SpatialSample* at = nullptr;
  for (const auto& r : sink.rows)
    if (r.t >= rest->t - 1e-12) {
      at = &r;
      break;
    }
  ASSERT_NE(at, nullptr);
  EXPECT_LT(at->base_omega.norm(), 1e-3);
  EXPECT_LT(at->body_omega.norm(), 1e-3);
  EXPECT_LT(at->dq.cwiseAbs().maxCoeff(), 1e-3);
  const Vector3d L_end = angular_momentum_about_com(sc, last);  // bodies and wheels
  EXPECT_LE((L_end - L).norm(), 1e-9 * L.norm());
  EXPECT_GE(h.dot(L.normalized()), 0.5 * L.norm()) << "h " << h.transpose() << " L " << L.transpose();
  const double bound = L.norm() / (std::sqrt(3.0) * 0.2);
  EXPECT_GE(s.wheels.time_to_rest, bound);
  EXPECT_LE(s.wheels.peak_wheel_torque, 0.2 * (1.0 + 1e-12));
  std::printf("[ figures ] DISTRIBUTED: at rest %.4g s after contact (bound %.4g s); |L_com| %.4g N m s, the wheels "
              "hold %.4g (miss %.3g); peak attitude error %.3g rad, peak wheel momentum %.4g N m s\n",
              s.wheels.time_to_rest, bound, L.norm(), h.norm(), (h - L).norm(), s.wheels.peak_attitude_error,
              s.wheels.peak_wheel_momentum);
}

// Wheels too small for the momentum: the speed limit is met, an event wheel_saturated names the wheel and the
// limit, the figures say so (speed at its bound), and the stack is not at rest.
TEST(Wheels, SaturatedWheelsEndWithAnEventAndHonestFigures) {
  spatial::SpatialScenario sc = compliant_after(spatial::PostCaptureMethod::kDistributed, 20.0);
  for (auto& w : sc.attitude.wheels) w.max_speed = 10.0;  // 0.5 N m s each, against |L_com| of several
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  const Event* sat = nullptr;
  for (const Event& e : sink.events)
    if (e.kind == EventKind::kWheelSaturated && std::string(e.detail.data()).find("speed limit") != std::string::npos) {
      sat = &e;
      break;
    }
  ASSERT_NE(sat, nullptr);
  EXPECT_GE(sat->value, 1.0);
  EXPECT_GE(s.wheels.peak_speed_fraction, 1.0);
  EXPECT_GT(s.wheels.saturation_events, 0);
  EXPECT_FALSE(s.wheels.at_rest);
  EXPECT_NEAR(s.wheels.peak_wheel_momentum, 0.05 * 10.0 * s.wheels.peak_speed_fraction, 1e-9);
  std::printf("[ figures ] saturated: %s at t = %.4g s; peak speed %.4g of the limit\n", sat->detail.data(), sat->t,
              s.wheels.peak_speed_fraction);
}

std::string all_errors(const v1::Scenario& s) {
  std::string out;
  for (const auto& e : io::validate(s)) out += e.to_string() + "\n";
  return out;
}

// REACTIONLESS after the RIGID weld (the 7-DOF servicer, no wheels): after the impulse the arm puts no moment
// on the base while the null space lasts, so the base turns torque-free: its angular momentum about its own
// centre of mass |I_W omega| and its rotational energy stay those just after the weld; then the hand-over to
// HOLD (no attitude_control).
TEST(Wheels, ReactionlessAfterARigidWeldLeavesTheBaseTorqueFree) {
  v1::Scenario m = test::load_scenario("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  m.mutable_post_capture()->set_method(v1::PostCapture::REACTIONLESS);
  ASSERT_TRUE(io::validate(m).empty()) << all_errors(m);
  spatial::SpatialScenario sc = io::to_spatial(m);
  sc.sim.output_rate = 0;
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.grasp.made);
  const Event* end = find(sink.events, EventKind::kReactionlessEnded);
  const double t_end = end ? end->t : sc.sim.duration;
  auto base = [&](const spatial::SpatialSample& r, double& E) {
    const Matrix3d R = Eigen::Quaterniond(r.base_quat[0], r.base_quat[1], r.base_quat[2], r.base_quat[3]).toRotationMatrix();
    const Matrix3d I = R * sc.model.inertia[0].I_com * R.transpose();
    E = 0.5 * r.base_omega.dot(I * r.base_omega);
    return Vector3d(I * r.base_omega).norm();
  };
  double L0 = -1.0, E0 = 0.0, dL = 0.0, dE = 0.0;
  int during = 0;
  for (const auto& r : sink.rows) {
    if (r.t <= s.grasp.time + 1e-12 || r.t > t_end - 1e-12) continue;  // the first row after the weld on
    double E = 0.0;
    const double L = base(r, E);
    if (L0 < 0.0) {
      L0 = L;
      E0 = E;
    }
    dL = std::max(dL, std::abs(L - L0));
    dE = std::max(dE, std::abs(E - E0));
    ++during;
  }
  ASSERT_GT(during, 100);
  EXPECT_GT(s.grasp.base_omega_after.norm(), 1e-6);  // the weld's impulse set the base turning
  EXPECT_LE(dL, 1e-9 * L0);
  EXPECT_LE(dE, 1e-9 * E0);
  std::printf("[ figures ] REACTIONLESS after RIGID: |I_W w_b| %.6g N m s kept to %.3g, energy %.6g J to %.3g, over "
              "%.4g s (%s)\n",
              L0, dL, E0, dE, t_end - s.grasp.time, end ? end->detail.data() : "to the run's end");
}

// The output: summary.json's wheel figures and the wheel columns appended last in trajectory.csv, only with
// attitude_control.
TEST(Wheels, FiguresAndColumnsOnlyWithTheSection) {
  spatial::SpatialScenario sc = compliant_after(spatial::PostCaptureMethod::kDistributed, 3.0);
  const std::string h0 = io::spatial_csv_header(14, true, true), h = io::spatial_csv_header(14, true, true, 3);
  EXPECT_EQ(h.substr(0, h0.size()), h0);
  EXPECT_EQ(h.substr(h0.size()), ",wheel1_speed,wheel2_speed,wheel3_speed,wheel1_torque,wheel2_torque,wheel3_torque");
  EXPECT_EQ(std::count(h.begin(), h.end(), ',') + 1, io::spatial_columns(14, true, true, 3));
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  std::string row;
  io::append_spatial_csv_row(row, sink.rows.back(), true, true, 3);
  EXPECT_EQ(std::count(row.begin(), row.end(), ',') + 1, io::spatial_columns(14, true, true, 3));
  const v1::RunSummary p = io::to_proto(s, sc);
  EXPECT_TRUE(p.has_peak_wheel_momentum());
  EXPECT_TRUE(p.has_peak_net_moment());
  EXPECT_FALSE(p.has_time_to_rest());  // 3 s: not at rest yet
  EXPECT_EQ(p.wheel_torque_capacity(), 0.2);
  spatial::SpatialScenario none = sc;
  none.attitude = spatial::AttitudeControlOptions{};
  none.post_capture = spatial::PostCaptureOptions{};
  EXPECT_EQ(io::spatial_wheel_columns(none), 0);
  spatial::SpatialSimulator sim0(none);
  Rows sink0;
  const v1::RunSummary p0 = io::to_proto(sim0.run(sink0), none);
  EXPECT_FALSE(p0.has_peak_wheel_momentum());
  EXPECT_FALSE(p0.has_energy_dissipated());
}

bool has_error(const v1::Scenario& s, const std::string& field, const std::string& part) {
  for (const auto& e : io::validate(s))
    if (e.field == field && e.rule.find(part) != std::string::npos) return true;
  return false;
}

TEST(Wheels, FieldRules) {
  v1::Scenario ok = test::load_scenario("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  ok.mutable_attitude_control();
  EXPECT_TRUE(io::validate(ok).empty()) << all_errors(ok);
  EXPECT_EQ(io::to_spatial(ok).attitude.wheels.size(), 3u);  // the defaults
  EXPECT_EQ(io::spatial_wheel_columns(ok), 3);
  auto wheel = [](v1::Scenario& s, double x, double y, double z) {
    auto* w = s.mutable_attitude_control()->add_wheels();
    w->mutable_axis()->set_x(x);
    w->mutable_axis()->set_y(y);
    w->mutable_axis()->set_z(z);
    return w;
  };
  {
    v1::Scenario s = ok;
    wheel(s, 1, 0, 0);
    wheel(s, 0, 1, 0);
    wheel(s, std::sqrt(0.5), std::sqrt(0.5), 0);  // all in the xy plane
    EXPECT_TRUE(has_error(s, "attitude_control.wheels", "must span 3D")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    wheel(s, 1, 0, 0);
    wheel(s, 0, 2, 0);
    wheel(s, 0, 0, 1)->set_inertia(-1.0);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels[1].axis", "unit vector")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels[2].inertia", "must be > 0")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    wheel(s, 1, 0, 0)->set_max_torque(0.0);
    wheel(s, 0, 1, 0)->set_max_speed(std::nan(""));
    auto* w = wheel(s, 0, 0, 1);
    w->set_max_speed(100.0);
    w->set_initial_speed(150.0);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels[0].max_torque", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels[1].max_speed", "finite")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels[2].initial_speed", "within +-max_speed")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    for (int i = 0; i < 3; ++i) wheel(s, i == 0, i == 1, i == 2)->set_inertia(400.0);  // more than the base's
    EXPECT_TRUE(has_error(s, "attitude_control.wheels", "exceeds the base's")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_attitude_control()->set_kp(0.0);
    s.mutable_attitude_control()->set_kd(-1.0);
    s.mutable_attitude_control()->set_delay(0.5);
    s.mutable_attitude_control()->set_off_time(0.2);
    EXPECT_TRUE(has_error(s, "attitude_control.kp", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "attitude_control.kd", "must be >= 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "attitude_control.off_time", "after attitude_control.delay")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->set_grasp_model(v1::Capture::NONE);
    s.mutable_capture()->clear_compliance();
    EXPECT_TRUE(has_error(s, "attitude_control", "needs capture.grasp_model RIGID or COMPLIANT")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.clear_attitude_control();
    s.mutable_post_capture()->set_method(v1::PostCapture::DISTRIBUTED);
    s.mutable_post_capture()->set_joint_damping(0.0);
    s.mutable_post_capture()->set_joint_limit_margin(-1.0);
    EXPECT_TRUE(has_error(s, "post_capture.method", "DISTRIBUTED needs attitude_control")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "post_capture.joint_damping", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "post_capture.joint_limit_margin", "must be >= 0")) << all_errors(s);
    s.mutable_post_capture()->set_method(static_cast<v1::PostCapture::Method>(7));
    EXPECT_TRUE(has_error(s, "post_capture.method", "must be HOLD, REACTIONLESS or DISTRIBUTED")) << all_errors(s);
    s.mutable_post_capture()->set_method(v1::PostCapture::REACTIONLESS);
    s.mutable_post_capture()->clear_joint_damping();
    s.mutable_post_capture()->clear_joint_limit_margin();
    EXPECT_TRUE(io::validate(s).empty()) << all_errors(s);
    EXPECT_EQ(io::to_spatial(s).post_capture.method, spatial::PostCaptureMethod::kReactionless);
    s.mutable_capture()->set_grasp_model(v1::Capture::NONE);
    s.mutable_capture()->clear_compliance();
    EXPECT_TRUE(has_error(s, "post_capture", "needs capture.grasp_model RIGID or COMPLIANT")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    for (int i = 0; i < 9; ++i) wheel(s, i % 3 == 0, i % 3 == 1, i % 3 == 2);
    EXPECT_TRUE(has_error(s, "attitude_control.wheels", "at most 8")) << all_errors(s);
  }
}

}  // namespace
}  // namespace capture
