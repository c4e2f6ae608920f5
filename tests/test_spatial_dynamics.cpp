// Spatial free-floating dynamics (core/spatial/dynamics.h) against
// independent computations: classical-vector kinematics and finite
// differences of body poses and momenta, conservation laws under RK4 with
// fourth-order convergence, the power balance, body-by-body Newton-Euler,
// and the planar core on the paper's robot.
#include <gtest/gtest.h>

#include <limits>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "core/planar/model.h"
#include "tests/spatial_tree_util.h"

namespace capture::spatial {
namespace {

using test::BodyKin;
using test::State;

Vector3d vee(const Matrix3d& W) { return 0.5 * Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)); }

/// The state at time t on the path of constant acceleration a (nv) from s:
/// base origin and joints by Taylor (exact), base rotation exp(t w + t^2/2 alpha) R0
/// (O(t^3), odd in t, so central differences stay O(h^2)).
State path(const SpatialModel& m, const State& s, const VecV& a, double t) {
  State r = s;
  r.q.head<3>() += t * s.v.head<3>() + 0.5 * t * t * a.head<3>();
  const Vector3d phi = t * s.v.segment<3>(3) + 0.5 * t * t * a.segment<3>(3);
  Quaterniond q0(s.q[3], s.q[4], s.q[5], s.q[6]);
  Quaterniond q1 = q0;
  if (phi.norm() > 0) q1 = Quaterniond(Eigen::AngleAxisd(phi.norm(), phi.normalized())) * q0;
  r.q[3] = q1.w(), r.q[4] = q1.x(), r.q[5] = q1.y(), r.q[6] = q1.z();
  r.q.tail(m.n) += t * s.v.tail(m.n) + 0.5 * t * t * a.tail(m.n);
  r.v = s.v + t * a;
  return r;
}

double total_energy(const SpatialModel& m, const State& s) {
  const auto K = test::classical_kinematics(m, s.q, s.v);
  double T = 0;
  for (int i = 0; i <= m.n; ++i) T += test::body_energy(m, K[i], i);
  return T;
}

Vector6d total_momentum(const SpatialModel& m, const State& s) {
  const auto K = test::classical_kinematics(m, s.q, s.v);
  Vector6d h = Vector6d::Zero();
  for (int i = 0; i <= m.n; ++i) h += test::body_momentum(m, K[i], i);
  return h;
}

VecV random_vec(int n, std::mt19937& rng, double scale = 1.0) {
  std::uniform_real_distribution<double> U(-scale, scale);
  VecV x(n);
  for (int i = 0; i < n; ++i) x[i] = U(rng);
  return x;
}

test::TreeOptions opts(int n) {
  test::TreeOptions o;
  o.n = n;
  return o;
}

class SpatialDynamics : public ::testing::TestWithParam<int> {};

// The test's classical kinematics against finite differences of the poses
// (checks the velocity coordinates: v_base = velocity of the base origin,
// omega world); then H symmetric positive definite with 1/2 v^T H v the sum
// of the bodies' energies.
TEST_P(SpatialDynamics, InertiaMatchesBodyEnergies) {
  std::mt19937 rng(10 + GetParam());
  for (int trial = 0; trial < 10; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const auto K = test::classical_kinematics(m, s.q, s.v);
    const double eps = 1e-6;
    const VecV zero = VecV::Zero(m.nv());
    const auto Kp = test::classical_kinematics(m, path(m, s, zero, eps).q, s.v);
    const auto Km = test::classical_kinematics(m, path(m, s, zero, -eps).q, s.v);
    double T = 0;
    for (int i = 0; i <= m.n; ++i) {
      const Vector3d v_fd = (Kp[i].com - Km[i].com) / (2 * eps);
      const Vector3d w_fd = vee((Kp[i].R - Km[i].R) / (2 * eps) * K[i].R.transpose());
      EXPECT_LT((v_fd - K[i].v_com).norm(), 1e-7 * (1 + K[i].v_com.norm())) << "body " << i;
      EXPECT_LT((w_fd - K[i].omega).norm(), 1e-7 * (1 + K[i].omega.norm())) << "body " << i;
      T += test::body_energy(m, K[i], i);
    }
    mass_matrix(m, s.q, ws);
    const MatV H = ws.H;
    EXPECT_LT((H - H.transpose()).norm(), 1e-13 * H.norm());
    Eigen::SelfAdjointEigenSolver<MatV> es(H);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
    EXPECT_NEAR(0.5 * s.v.dot(H * s.v), T, 1e-12 * T);
    EXPECT_NEAR(kinetic_energy(m, s.q, s.v, ws), T, 1e-12 * T);
    EXPECT_NEAR(m.total_mass(), H(0, 0), 1e-12 * H(0, 0));
  }
}

// Momentum: the library's, H's base rows times v (linear momentum; angular
// about the base origin) and the sum of the bodies' momenta agree.
TEST_P(SpatialDynamics, MomentumMatchesBaseRowsAndBodySum) {
  std::mt19937 rng(20 + GetParam());
  for (int trial = 0; trial < 10; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const Vector6d h = total_momentum(m, s);
    const Momentum M = momentum(m, s.q, s.v, ws);
    const double scale = 1 + h.norm();
    EXPECT_LT((M.linear - h.tail<3>()).norm(), 1e-12 * scale);
    EXPECT_LT((M.angular - h.head<3>()).norm(), 1e-12 * scale);
    mass_matrix(m, s.q, ws);
    const Vector6d hb = ws.H.topRows<6>() * s.v;
    const Vector3d p_b = s.q.head<3>();
    EXPECT_LT((hb.head<3>() - h.tail<3>()).norm(), 1e-12 * scale);
    EXPECT_LT((hb.tail<3>() + p_b.cross(hb.head<3>()) - h.head<3>()).norm(), 1e-12 * scale);
    // system CoM velocity = P / M, by finite differences of system_com
    const double eps = 1e-6;
    const VecV zero = VecV::Zero(m.nv());
    const Vector3d c_fd = (system_com(m, path(m, s, zero, eps).q, ws) - system_com(m, path(m, s, zero, -eps).q, ws)) /
                          (2 * eps);
    EXPECT_LT((c_fd * m.total_mass() - h.tail<3>()).norm(), 1e-7 * scale);
  }
}

// (e) Free-floating inverse dynamics inverts forward dynamics.
TEST_P(SpatialDynamics, InverseDynamicsInvertsForwardDynamics) {
  std::mt19937 rng(30 + GetParam());
  for (int trial = 0; trial < 10; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const VecV tau = random_vec(m.n, rng, 5.0);
    forward_dynamics(m, s.q, s.v, tau, ws);
    const VecV vd = ws.vdot;
    inverse_dynamics_free_floating(m, s.q, s.v, VecV(vd.tail(m.n)), ws);
    EXPECT_LT((ws.tau - tau).norm(), 1e-9 * (1 + tau.norm()));
    EXPECT_LT((ws.vdot - vd).norm(), 1e-9 * (1 + vd.norm()));
    // and the generalized force of a full Newton-Euler pass is [0; tau]
    VecV gen(m.nv());
    rnea(m, s.q, s.v, vd, ws, gen);
    EXPECT_LT(gen.head<6>().norm(), 1e-9 * (1 + tau.norm() + ws.H.norm() * vd.norm()));
    EXPECT_LT((gen.tail(m.n) - tau).norm(), 1e-9 * (1 + tau.norm() + ws.H.norm() * vd.norm()));
  }
}

// (g) Body by body: the net wrench RNEA puts on each body (its joint wrench
// minus its children's, about the base origin p_b at this instant) equals the
// finite-difference rate of the body's momentum (about the world origin,
// moved to the fixed point p_b) along a path of the given acceleration; the generalized force
// does the work: gen . v = dT/dt; and it equals H vdot + c.
TEST_P(SpatialDynamics, NewtonEulerBodyByBody) {
  std::mt19937 rng(40 + GetParam());
  for (int trial = 0; trial < 10; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const VecV a = random_vec(m.nv(), rng, 2.0);
    VecV gen(m.nv());
    rnea(m, s.q, s.v, a, ws, gen);
    std::vector<Vector6d> net(ws.f_body.begin(), ws.f_body.end());
    for (int i = 1; i <= m.n; ++i) net[m.parent[i]] -= ws.f_body[i];
    const double h = 1e-4;
    const State sp = path(m, s, a, h), sm = path(m, s, a, -h);
    const auto Kp = test::classical_kinematics(m, sp.q, sp.v);
    const auto Km = test::classical_kinematics(m, sm.q, sm.v);
    const Vector3d p_b = s.q.head<3>();
    for (int i = 0; i <= m.n; ++i) {
      Vector6d rate = (test::body_momentum(m, Kp[i], i) - test::body_momentum(m, Km[i], i)) / (2 * h);
      rate.head<3>() -= p_b.cross(rate.tail<3>());
      EXPECT_LT((rate - net[i]).norm(), 1e-6 * (1 + rate.norm())) << "body " << i;
    }
    const double Tdot = (total_energy(m, sp) - total_energy(m, sm)) / (2 * h);
    EXPECT_NEAR(gen.dot(s.v), Tdot, 1e-6 * (1 + std::abs(Tdot) + gen.norm() * s.v.norm()));
    mass_matrix(m, s.q, ws);
    bias_forces(m, s.q, s.v, ws);
    const VecV expect = ws.H * a + ws.c;
    EXPECT_LT((gen - expect).norm(), 1e-10 * (1 + expect.norm()));
  }
}

// (g) The accelerations of forward_dynamics are the rate of v along the
// motion: a short RK4 step forward and back.
TEST_P(SpatialDynamics, ForwardDynamicsIsTheRateOfV) {
  std::mt19937 rng(50 + GetParam());
  for (int trial = 0; trial < 5; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const VecV tau = random_vec(m.n, rng, 3.0);
    forward_dynamics(m, s.q, s.v, tau, ws);
    const VecV vd = ws.vdot;
    const double h = 1e-5;
    State p = s, n = s;
    test::rk4_step(m, ws, tau, h, p);
    test::rk4_step(m, ws, tau, -h, n);
    const VecV fd = (p.v - n.v) / (2 * h);
    EXPECT_LT((fd - vd).norm(), 1e-6 * (1 + vd.norm()));
  }
}

// (f) The base reaction is the rate of the base body's own momenta (linear,
// and angular about its CoM) along the dynamic motion, and it is the wrench
// the arm's joints put on the base.
TEST_P(SpatialDynamics, BaseReactionIsTheBaseMomentumRate) {
  std::mt19937 rng(60 + GetParam());
  for (int trial = 0; trial < 5; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const VecV tau = random_vec(m.n, rng, 3.0);
    forward_dynamics(m, s.q, s.v, tau, ws);
    const VecV vd = ws.vdot;
    const Wrench w = base_reaction(m, s.q, s.v, vd);
    const double h = 1e-4;
    State p = s, n = s;
    test::rk4_step(m, ws, tau, h, p);
    test::rk4_step(m, ws, tau, -h, n);
    auto base_momenta = [&](const State& x) {
      const BodyKin B = test::classical_kinematics(m, x.q, x.v)[0];
      const Matrix3d I_W = B.R * m.inertia[0].I_com * B.R.transpose();
      Vector6d r;
      r.head<3>() = m.inertia[0].mass * B.v_com;
      r.tail<3>() = I_W * B.omega;
      return r;
    };
    const Vector6d rate = (base_momenta(p) - base_momenta(n)) / (2 * h);
    const double scale = 1 + rate.norm();
    EXPECT_LT((w.force - rate.head<3>()).norm(), 1e-6 * scale);
    EXPECT_LT((w.moment - rate.tail<3>()).norm(), 1e-6 * scale);
    // minus the wrenches into the base's children, moment moved to the base CoM
    VecV gen(m.nv());
    rnea(m, s.q, s.v, vd, ws, gen);
    Vector6d f = Vector6d::Zero();
    for (int i = 1; i <= m.n; ++i)
      if (m.parent[i] == 0) f -= ws.f_body[i];
    const Vector3d c_b = ws.X_world[0].R * m.inertia[0].com;  // from p_b, about which f_body's moments are
    EXPECT_LT((f.tail<3>() - w.force).norm(), 1e-9 * scale);
    EXPECT_LT((f.head<3>() - c_b.cross(f.tail<3>()) - w.moment).norm(), 1e-9 * scale);
  }
}

// Frame points: position and velocity against the classical kinematics,
// acceleration against finite differences of the velocity along a path.
TEST_P(SpatialDynamics, FramePointKinematics) {
  std::mt19937 rng(70 + GetParam());
  for (int trial = 0; trial < 5; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace ws(m);
    const State s = test::random_state(m, rng);
    const VecV a = random_vec(m.nv(), rng, 2.0);
    const Vector3d off(0.1, -0.2, 0.3);
    const auto K = test::classical_kinematics(m, s.q, s.v);
    const double h = 1e-4;
    const State sp = path(m, s, a, h), sm = path(m, s, a, -h);
    const auto Kp = test::classical_kinematics(m, sp.q, sp.v);
    const auto Km = test::classical_kinematics(m, sm.q, sm.v);
    for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) {
      const Frame& F = m.frames[f];
      auto at = [&](const BodyKin& B) {
        const Vector3d x = B.R * (F.X_body.R * off + F.X_body.p) + B.p;
        return std::pair<Vector3d, Vector3d>(x, B.v + B.omega.cross(x - B.p));
      };
      const auto [x, xd] = at(K[F.body]);
      const Vector3d xdd = (at(Kp[F.body]).second - at(Km[F.body]).second) / (2 * h);
      const PointState P = frame_point_acceleration(m, s.q, s.v, a, ws, f, off);
      EXPECT_LT((P.position - x).norm(), 1e-12 * (1 + x.norm()));
      EXPECT_LT((P.velocity - xd).norm(), 1e-12 * (1 + xd.norm()));
      EXPECT_LT((P.acceleration - xdd).norm(), 1e-6 * (1 + xdd.norm()));
      forward_kinematics(m, s.q, s.v, ws);
      const PointState Q = frame_point(m, ws, f, off);
      EXPECT_EQ(Q.position, P.position);
      EXPECT_EQ(Q.velocity, P.velocity);
      // the Jacobian maps v to [omega; point velocity], and J a + bias to the acceleration
      Mat6V J;
      frame_jacobian(m, ws, f, off, J);
      const Vector6d Jv = J * s.v;
      EXPECT_LT((Jv.tail<3>() - xd).norm(), 1e-12 * (1 + xd.norm()));
      EXPECT_LT((Jv.head<3>() - K[F.body].omega).norm(), 1e-12 * (1 + Jv.norm()));
      const Vector3d bias = frame_point_acceleration(m, s.q, s.v, VecV::Zero(m.nv()), ws, f, off).acceleration;
      EXPECT_LT(((J * a).tail<3>() + bias - xdd).norm(), 1e-6 * (1 + xdd.norm()));
    }
    EXPECT_EQ(m.find_frame("link1_tip"), 3);
    EXPECT_EQ(m.find_frame("nope"), -1);
  }
}

// Free-floating dynamics do not depend on where the robot is: translating the
// base by an orbit-sized d changes no inertia, bias, acceleration, joint
// force, reaction, energy, linear momentum or frame velocity/acceleration
// beyond round-off of the quantities themselves (the algebra works about the
// base origin); positions shift by d and the angular momentum about the world
// origin by d x P.
TEST_P(SpatialDynamics, TranslationInvariance) {
  std::mt19937 rng(80 + GetParam());
  const Vector3d d(7e6, -3e6, 2e6);  // [m]
  auto rel = [](const auto& a, const auto& b) { return (a - b).norm() / (1e-300 + b.norm()); };
  for (int trial = 0; trial < 5; ++trial) {
    const SpatialModel m = test::random_tree(opts(GetParam()), rng);
    SpatialWorkspace w0(m), w1(m);
    const State s0 = test::random_state(m, rng);
    State s1 = s0;
    s1.q.head<3>() += d;
    const VecV tau = random_vec(m.n, rng, 3.0);
    const VecV a = random_vec(m.nv(), rng, 2.0);
    const double tol = 1e-12;
    forward_dynamics(m, s0.q, s0.v, tau, w0);
    forward_dynamics(m, s1.q, s1.v, tau, w1);
    EXPECT_LT(rel(w1.H, w0.H), tol);
    EXPECT_LT(rel(w1.c, w0.c), tol);
    EXPECT_LT(rel(w1.vdot, w0.vdot), 1e-11);  // through the Cholesky solve (cond(H))
    const VecV vd = w0.vdot;
    const Wrench r0 = base_reaction(m, s0.q, s0.v, vd), r1 = base_reaction(m, s1.q, s1.v, vd);
    EXPECT_LT(rel(r1.force, r0.force), tol);
    EXPECT_LT(rel(r1.moment, r0.moment), tol);
    const VecV qdd = vd.tail(m.n);
    inverse_dynamics_free_floating(m, s0.q, s0.v, qdd, w0);
    inverse_dynamics_free_floating(m, s1.q, s1.v, qdd, w1);
    EXPECT_LT(rel(w1.tau, w0.tau), tol);
    EXPECT_LT(rel(w1.vdot, w0.vdot), tol);
    VecV g0(m.nv()), g1(m.nv());
    rnea(m, s0.q, s0.v, a, w0, g0);
    rnea(m, s1.q, s1.v, a, w1, g1);
    EXPECT_LT(rel(g1, g0), tol);
    const double T0 = kinetic_energy(m, s0.q, s0.v, w0), T1 = kinetic_energy(m, s1.q, s1.v, w1);
    EXPECT_LT(std::abs(T1 - T0), tol * T0);
    const Momentum M0 = momentum(m, s0.q, s0.v, w0), M1 = momentum(m, s1.q, s1.v, w1);
    EXPECT_LT(rel(M1.linear, M0.linear), tol);
    const Vector3d dL = M1.angular - M0.angular - d.cross(M0.linear);
    EXPECT_LT(dL.norm(), tol * d.norm() * M0.linear.norm());
    // about the system CoM: L_world - c x P (at the origin), and unchanged by d
    const Momentum C0 = momentum_about_com(m, s0.q, s0.v, w0), C1 = momentum_about_com(m, s1.q, s1.v, w1);
    const Vector3d c0 = system_com(m, s0.q, w0);
    EXPECT_LT(rel(C0.angular, Vector3d(M0.angular - c0.cross(M0.linear))), tol);
    EXPECT_EQ(C0.linear, M0.linear);
    EXPECT_LT(rel(C1.angular, C0.angular), tol);
    // world positions shift by d, to the spacing of doubles at |d| (~1e-9 m here)
    const double ulp_d = 4e-16 * d.norm();
    EXPECT_LT((system_com(m, s1.q, w1) - d - system_com(m, s0.q, w0)).norm(), ulp_d);
    const Vector3d off(0.1, -0.2, 0.3);
    for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) {
      const PointState P0 = frame_point_acceleration(m, s0.q, s0.v, a, w0, f, off);
      const PointState P1 = frame_point_acceleration(m, s1.q, s1.v, a, w1, f, off);
      EXPECT_LT((P1.position - d - P0.position).norm(), ulp_d);
      EXPECT_LT(rel(P1.velocity, P0.velocity), tol);
      EXPECT_LT(rel(P1.acceleration, P0.acceleration), tol);
      forward_kinematics(m, s0.q, w0);
      forward_kinematics(m, s1.q, w1);
      Mat6V J0, J1;
      frame_jacobian(m, w0, f, off, J0);
      frame_jacobian(m, w1, f, off, J1);
      EXPECT_LT(rel(J1, J0), tol);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Trees, SpatialDynamics, ::testing::Values(1, 3, 7, 20));

struct Drift {
  double energy = 0, linear = 0, angular = 0;
};

/// Largest relative drifts of energy and momenta over T seconds of torque-free RK4 at dt.
Drift rk4_drift(const SpatialModel& m, const State& s0, double T, double dt) {
  SpatialWorkspace ws(m);
  State s = s0;
  const double E0 = total_energy(m, s0);
  const Vector6d h0 = total_momentum(m, s0);
  const double hs = h0.norm() + std::sqrt(2 * E0 * m.total_mass());  // momentum scale
  Drift d;
  const VecV tau = VecV::Zero(m.n);
  const int steps = static_cast<int>(std::lround(T / dt));
  for (int k = 0; k < steps; ++k) {
    test::rk4_step(m, ws, tau, dt, s);
    const Vector6d h = total_momentum(m, s);
    d.energy = std::max(d.energy, std::abs(total_energy(m, s) - E0) / E0);
    d.linear = std::max(d.linear, (h.tail<3>() - h0.tail<3>()).norm() / hs);
    d.angular = std::max(d.angular, (h.head<3>() - h0.head<3>()).norm() / hs);
  }
  return d;
}

// (c) Torque-free motion: RK4 conserves energy and both momenta up to its
// truncation error, which falls as dt^4 (halving dt divides it by ~16).
TEST(SpatialConservation, TorqueFreeRk4IsFourthOrder) {
  std::mt19937 rng(80);
  for (int n : {3, 7, 7, 7, 20}) {
    const SpatialModel m = test::random_tree(opts(n), rng);
    const State s = test::random_state(m, rng, 3.0);
    const Drift a = rk4_drift(m, s, 2.0, 0.01);
    const Drift b = rk4_drift(m, s, 2.0, 0.005);
    EXPECT_LT(a.energy, 1e-3) << n;
    EXPECT_LT(b.energy, 1e-4) << n;
    EXPECT_LT(b.linear, 1e-4) << n;
    EXPECT_LT(b.angular, 1e-4) << n;
    for (auto [x, y] : {std::pair{a.energy, b.energy}, {a.linear, b.linear}, {a.angular, b.angular}}) {
      EXPECT_GT(y, 1e-13) << n;  // above round-off, so the ratio means something
      EXPECT_GT(x / y, 12.0) << n;
      EXPECT_LT(x / y, 20.0) << n;
    }
  }
}

// (d) Sinusoidal joint torques: dT/dt = tau . qd along the motion (central
// differences of the energy), the work integral matches the energy change,
// and the momenta stay conserved (internal forces).
TEST(SpatialConservation, JointTorquesDoTheWork) {
  std::mt19937 rng(90);
  for (int n : {3, 7, 20}) {
    const SpatialModel m = test::random_tree(opts(n), rng);
    const State s0 = test::random_state(m, rng, 1.0);
    const VecV amp = random_vec(m.n, rng, 5.0), w = random_vec(m.n, rng, 6.0), ph = random_vec(m.n, rng, 3.0);
    auto tau_of = [&](double t, VecV& tau) {
      for (int i = 0; i < m.n; ++i) tau[i] = amp[i] * std::sin(w[i] * t + ph[i]);
    };
    SpatialWorkspace ws(m);
    const double dt = 1e-3;
    const int steps = 2000;
    std::vector<double> E(steps + 1), P(steps + 1);
    std::vector<Vector6d> h(steps + 1);
    State s = s0;
    VecV tau(m.n);
    for (int k = 0; k <= steps; ++k) {
      if (k > 0) test::rk4_step_t(m, ws, tau_of, (k - 1) * dt, dt, s);
      tau_of(k * dt, tau);
      E[k] = total_energy(m, s);
      P[k] = tau.dot(s.v.tail(m.n));
      h[k] = total_momentum(m, s);
    }
    double Pmax = 0, err = 0, work = 0;
    for (int k = 1; k < steps; ++k) {
      Pmax = std::max(Pmax, std::abs(P[k]));
      err = std::max(err, std::abs((E[k + 1] - E[k - 1]) / (2 * dt) - P[k]));
    }
    for (int k = 0; k + 2 <= steps; k += 2) work += dt / 3 * (P[k] + 4 * P[k + 1] + P[k + 2]);  // Simpson
    EXPECT_LT(err, 1e-3 * Pmax) << n;  // O(dt^2) of the central difference
    EXPECT_GT(std::abs(E[steps] - E[0]), 1e-3 * E[0]) << n;  // the torques did change the energy
    EXPECT_NEAR(E[steps] - E[0], work, 1e-7 * (E[0] + std::abs(work))) << n;
    const double hs = h[0].norm() + std::sqrt(2 * E[0] * m.total_mass());
    for (int k = 0; k <= steps; ++k) EXPECT_LT((h[k] - h[0]).norm(), 1e-7 * hs) << n << " step " << k;
  }
}

/// The paper's planar robot (core/planar/model.h reference_robot) as a spatial tree
/// of z-axis revolute joints. The out-of-plane inertias are arbitrary: planar
/// motion does not excite them.
SpatialModel planar_reference_as_spatial(const capture::Model& pm) {
  SpatialModel m;
  m.n = pm.n();
  m.parent.assign(m.n + 1, -1);
  m.inertia.resize(m.n + 1);
  m.body_names.assign(m.n + 1, "b");
  m.joint_names.assign(m.n + 1, "j");
  m.joint_type.assign(m.n + 1, JointType::kRevolute);
  m.X_tree.resize(m.n + 1);
  m.axis.assign(m.n + 1, Vector3d::UnitZ());
  m.limits.resize(m.n + 1);
  m.inertia[0].mass = pm.base_mass;
  m.inertia[0].I_com = Vector3d(7.0, 9.0, pm.base_inertia).asDiagonal();
  for (int i = 1; i <= m.n; ++i) {
    const capture::LinkParams& L = pm.links[i - 1];
    m.parent[i] = i - 1;
    m.X_tree[i].p = i == 1 ? Vector3d(pm.mount_base.x(), pm.mount_base.y(), 0) : Vector3d(pm.links[i - 2].length, 0, 0);
    m.inertia[i].mass = L.mass;
    m.inertia[i].com = Vector3d(L.com, 0, 0);
    m.inertia[i].I_com = Vector3d(0.3, 1.1, L.inertia).asDiagonal();
  }
  return m;
}

// (h) The spatial engine on planar states equals the planar core (base pose
// at the base CoM, which is the spatial base origin here).
TEST(SpatialPlanar, MatchesThePlanarCoreOnTheReferenceRobot) {
  const capture::Model pm = capture::reference_robot();
  const SpatialModel m = planar_reference_as_spatial(pm);
  ASSERT_EQ(m.n, 3);
  EXPECT_DOUBLE_EQ(m.total_mass(), pm.total_mass());
  std::mt19937 rng(100);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  capture::Workspace pws = capture::make_workspace(pm);
  SpatialWorkspace ws(m);
  const int map[6] = {0, 1, 5, 6, 7, 8};  // planar coordinate -> spatial velocity index
  for (int trial = 0; trial < 50; ++trial) {
    capture::VecX pos(pm.nv()), vel(pm.nv()), tau(pm.n());
    for (int k = 0; k < pm.nv(); ++k) pos[k] = U(rng), vel[k] = U(rng);
    for (int k = 0; k < pm.n(); ++k) tau[k] = 10 * U(rng);
    State s;
    s.q = VecQ::Zero(m.nq());
    s.v = VecV::Zero(m.nv());
    s.q.head<2>() = pos.head<2>();
    const Quaterniond qb(Eigen::AngleAxisd(pos[2], Vector3d::UnitZ()));
    s.q[3] = qb.w(), s.q[4] = qb.x(), s.q[5] = qb.y(), s.q[6] = qb.z();
    s.q.tail(3) = pos.tail(3);
    for (int k = 0; k < 6; ++k) s.v[map[k]] = vel[k];
    capture::forward_kinematics(pm, pws, pos, vel);
    capture::compute_dynamics(pm, pws);
    const capture::VecX pvd = capture::forward_dynamics(pm, pws, tau);
    forward_dynamics(m, s.q, s.v, VecV(tau), ws);
    const double sc = pvd.norm();
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(ws.vdot[map[k]], pvd[k], 1e-12 * sc) << "coordinate " << k;
    for (int k : {2, 3, 4}) EXPECT_NEAR(ws.vdot[k], 0.0, 1e-12 * sc);  // stays planar
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) EXPECT_NEAR(ws.H(map[r], map[c]), pws.H(r, c), 1e-12 * pws.H.norm());
    const capture::Momentum pM = capture::momentum(pws);
    const Momentum M = momentum(m, s.q, s.v, ws);
    const double hs = 1 + pM.linear.norm() + std::abs(pM.angular_world);
    EXPECT_NEAR(M.linear.x(), pM.linear.x(), 1e-12 * hs);
    EXPECT_NEAR(M.linear.y(), pM.linear.y(), 1e-12 * hs);
    EXPECT_NEAR(M.angular.z(), pM.angular_world, 1e-12 * hs);
    EXPECT_NEAR(kinetic_energy(m, s.q, s.v, ws), capture::kinetic_energy(pws, vel), 1e-12 * (1 + vel.squaredNorm()));
    const capture::Vector3d pr = capture::base_reaction(pm, pvd);  // [T about base CoM, Fx, Fy]
    const Wrench w = base_reaction(m, s.q, s.v, ws.vdot);
    const double rs = 1 + pr.norm();
    EXPECT_NEAR(w.moment.z(), pr[0], 1e-12 * rs);
    EXPECT_NEAR(w.force.x(), pr[1], 1e-12 * rs);
    EXPECT_NEAR(w.force.y(), pr[2], 1e-12 * rs);
  }
}

// A massless body on a moving joint makes H singular: forward dynamics says
// so (llt.info) and returns NaN rather than finite garbage.
TEST(SpatialModelErrors, SingularInertiaIsReported) {
  std::mt19937 rng(120);
  SpatialModel m = test::random_tree(opts(3), rng);
  m.inertia[3] = BodyInertia{};
  bool leaf = true;
  for (int i = 1; i <= m.n; ++i) leaf = leaf && m.parent[i] != 3;
  ASSERT_TRUE(leaf);
  SpatialWorkspace ws(m);
  const State s = test::random_state(m, rng);
  forward_dynamics(m, s.q, s.v, VecV::Constant(m.n, 1.0), ws);
  EXPECT_NE(ws.llt.info(), Eigen::Success);
  EXPECT_TRUE(ws.vdot.array().isNaN().all());
}

// (i) The configuration update: unit quaternion to round-off over 1e5 steps,
// the closed-form rotation for constant omega, and config_rate its derivative.
TEST(SpatialConfig, IntegrateConfigIsTheExponentialMap) {
  std::mt19937 rng(110);
  const SpatialModel m = test::random_tree(opts(4), rng);
  const State s = test::random_state(m, rng, 2.0);
  const double h = 1e-3;
  const int steps = 100000;
  VecQ q = s.q, next(m.nq());
  double worst = 0;
  for (int k = 0; k < steps; ++k) {
    integrate_config(m, q, s.v, h, next);
    q = next;
    worst = std::max(worst, std::abs(q.segment<4>(3).norm() - 1.0));
  }
  EXPECT_LT(worst, 1e-15);
  const Vector3d w = s.v.segment<3>(3);
  const double T = steps * h;
  const Quaterniond expect = Quaterniond(Eigen::AngleAxisd(w.norm() * T, w.normalized())) *
                             Quaterniond(s.q[3], s.q[4], s.q[5], s.q[6]);
  const Quaterniond got(q[3], q[4], q[5], q[6]);
  EXPECT_LT(expect.angularDistance(got), 1e-10);
  EXPECT_LT((q.head<3>() - (s.q.head<3>() + T * s.v.head<3>())).norm(), 1e-9);
  EXPECT_LT((q.tail(m.n) - (s.q.tail(m.n) + T * s.v.tail(m.n))).norm(), 1e-9);
  // a zero rotation is exact, a tiny one is smooth
  VecV v0 = s.v;
  v0.segment<3>(3).setZero();
  integrate_config(m, s.q, v0, h, next);
  // Normalised (two sums of squares in different element orders: equal to 2 ulp, whatever Eigen vectorises).
  EXPECT_LE((next.segment<4>(3) - s.q.segment<4>(3) / s.q.segment<4>(3).norm()).cwiseAbs().maxCoeff(),
            2 * std::numeric_limits<double>::epsilon());
  // config_rate = d/dh integrate_config at h = 0
  VecQ qp(m.nq()), qm(m.nq()), rate(m.nq());
  const double eps = 1e-6;
  integrate_config(m, s.q, s.v, eps, qp);
  integrate_config(m, s.q, s.v, -eps, qm);
  config_rate(m, s.q, s.v, rate);
  EXPECT_LT(((qp - qm) / (2 * eps) - rate).norm(), 1e-8);
  // the rotation rate it encodes is omega, world: dR/dt R^T = [omega]
  const Matrix3d Rp = Quaterniond(qp[3], qp[4], qp[5], qp[6]).toRotationMatrix();
  const Matrix3d Rm = Quaterniond(qm[3], qm[4], qm[5], qm[6]).toRotationMatrix();
  const Matrix3d R0 = Quaterniond(s.q[3], s.q[4], s.q[5], s.q[6]).toRotationMatrix();
  EXPECT_LT((vee((Rp - Rm) / (2 * eps) * R0.transpose()) - w).norm(), 1e-8);
}

// The workspace's reuse of its passes (SpatialWorkspace::Memo) never
// serves a stale result. One workspace runs a random sequence of calls over a
// few states (repeated states, so the reuse is exercised, and calls that
// overwrite the bias accelerations in between); each result must equal, bit
// for bit, the same call on a fresh workspace (which reuses nothing). Forward
// dynamics (the tree L^T L factorisation) also against Eigen's dense LLT.
TEST(SpatialWorkspaceReuse, ResultsEqualAFreshWorkspaceBitForBit) {
  std::mt19937 rng(16);
  const SpatialModel m = test::random_tree(opts(9), rng);
  const SpatialModel m2 = test::random_tree(opts(9), rng);  // same size, another model: never mixed up
  std::vector<State> states;
  for (int k = 0; k < 3; ++k) states.push_back(test::random_state(m, rng));
  State vonly = states[0];  // same q, another v
  vonly.v = test::random_state(m, rng).v;
  states.push_back(vonly);
  const VecV tau = VecV::Constant(m.n, 0.7), qdd = VecV::Constant(m.n, -0.3), vdot = VecV::Constant(m.nv(), 0.2);
  SpatialWorkspace ws(m);
  std::uniform_int_distribution<int> pick_state(0, static_cast<int>(states.size()) - 1), pick_call(0, 6);
  auto same = [](const auto& a, const auto& b) { return a.size() == b.size() && (a.array() == b.array()).all(); };
  for (int trial = 0; trial < 400; ++trial) {
    const State& s = states[pick_state(rng)];
    const int call = pick_call(rng);
    const bool other_model = call == 6;
    const SpatialModel& mm = other_model ? m2 : m;
    SpatialWorkspace fresh(mm);
    SCOPED_TRACE("trial " + std::to_string(trial) + " call " + std::to_string(call));
    switch (call) {
      case 0:
        forward_dynamics(mm, s.q, s.v, tau, ws);
        forward_dynamics(mm, s.q, s.v, tau, fresh);
        ASSERT_TRUE(same(ws.vdot, fresh.vdot));
        {
          const Eigen::LLT<MatV> dense(fresh.H);
          VecV rhs = -fresh.c;
          rhs.tail(mm.n) += tau;
          const VecV ref = dense.solve(rhs);
          EXPECT_LE((fresh.vdot - ref).norm(), 1e-12 * ref.norm());
        }
        break;
      case 1:
        inverse_dynamics_free_floating(mm, s.q, s.v, qdd, ws);
        inverse_dynamics_free_floating(mm, s.q, s.v, qdd, fresh);
        ASSERT_TRUE(same(ws.vdot, fresh.vdot));
        ASSERT_TRUE(same(ws.tau, fresh.tau));
        break;
      case 2: {
        VecV g1(mm.nv()), g2(mm.nv());
        rnea(mm, s.q, s.v, vdot, ws, g1);
        rnea(mm, s.q, s.v, vdot, fresh, g2);
        ASSERT_TRUE(same(g1, g2));
        break;
      }
      case 3:
        mass_matrix_and_bias(mm, s.q, s.v, ws);
        mass_matrix_and_bias(mm, s.q, s.v, fresh);
        ASSERT_TRUE(same(ws.H, fresh.H));
        ASSERT_TRUE(same(ws.c, fresh.c));
        for (int i = 0; i <= mm.n; ++i) ASSERT_TRUE(same(ws.a_body[i], fresh.a_body[i])) << "body " << i;
        break;
      case 4: {
        const PointState a = frame_point_acceleration(mm, s.q, s.v, vdot, ws, mm.n, Vector3d(0.1, 0, 0));
        const PointState b = frame_point_acceleration(mm, s.q, s.v, vdot, fresh, mm.n, Vector3d(0.1, 0, 0));
        ASSERT_TRUE(same(a.acceleration, b.acceleration));
        break;
      }
      case 5: {
        const Momentum a = momentum_about_com(mm, s.q, s.v, ws), b = momentum_about_com(mm, s.q, s.v, fresh);
        ASSERT_TRUE(same(a.angular, b.angular));
        ASSERT_TRUE(same(system_com(mm, s.q, ws), system_com(mm, s.q, fresh)));
        break;
      }
      case 6:  // the other model at the same state vectors
        forward_dynamics(mm, s.q, s.v, tau, ws);
        forward_dynamics(mm, s.q, s.v, tau, fresh);
        ASSERT_TRUE(same(ws.vdot, fresh.vdot));
        break;
    }
  }
}

}  // namespace
}  // namespace capture::spatial
