// Dynamics: H symmetric positive definite; forward dynamics inverts inverse
// dynamics; CRBA agrees with an independent Newton-Euler pass; the logged
// base reaction equals the wrench joint 1 transmits; momentum and energy are
// conserved with zero torque, with RK4's fourth-order convergence.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "tests/dynamics_util.h"

namespace capture {
namespace {

class DynamicsTest : public ::testing::TestWithParam<int> {};

TEST_P(DynamicsTest, InertiaIsSymmetricPositiveDefinite) {
  std::mt19937 rng(100 + GetParam());
  for (int trial = 0; trial < 20; ++trial) {
    const test::RandomCase rc = test::random_case(GetParam(), rng);
    const Workspace& ws = rc.ws;
    EXPECT_LT((ws.H - ws.H.transpose()).norm(), 1e-12 * ws.H.norm());
    Eigen::SelfAdjointEigenSolver<MatX> es(ws.H);
    EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
  }
}

TEST_P(DynamicsTest, ForwardDynamicsInvertsFreeFloatingInverseDynamics) {
  std::mt19937 rng(200 + GetParam());
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    test::RandomCase rc = test::random_case(GetParam(), rng);
    const Model& m = rc.m;
    Workspace& ws = rc.ws;
    VecX qdd(m.n());
    for (int i = 0; i < m.n(); ++i) qdd[i] = U(rng);
    Vector3d a_base;
    VecX tau(m.n());
    inverse_dynamics_free_floating(m, ws, qdd, a_base, tau);
    const VecX& vd = forward_dynamics(m, ws, tau);
    EXPECT_LT((vd.tail(m.n()) - qdd).norm(), 1e-10 * (1 + qdd.norm()));
    EXPECT_LT((vd.head<3>() - a_base).norm(), 1e-10 * (1 + a_base.norm()));
  }
}

TEST_P(DynamicsTest, CrbaAndBiasAgreeWithNewtonEuler) {
  std::mt19937 rng(300 + GetParam());
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    test::RandomCase rc = test::random_case(GetParam(), rng);
    const Model& m = rc.m;
    Workspace& ws = rc.ws;
    VecX vd(m.nv());
    for (int i = 0; i < m.nv(); ++i) vd[i] = U(rng);
    VecX gen;
    Force w1;
    rnea(m, ws, vd, gen, w1);
    const VecX expect = ws.H * vd + ws.c;
    EXPECT_LT((gen - expect).norm(), 1e-10 * (1 + expect.norm()));
  }
}

TEST_P(DynamicsTest, BaseReactionEqualsWrenchTransmittedByJointOne) {
  std::mt19937 rng(400 + GetParam());
  std::uniform_real_distribution<double> U(-5.0, 5.0);
  for (int trial = 0; trial < 20; ++trial) {
    test::RandomCase rc = test::random_case(GetParam(), rng);
    const Model& m = rc.m;
    Workspace& ws = rc.ws;
    VecX tau(m.n());
    for (int i = 0; i < m.n(); ++i) tau[i] = U(rng);
    const VecX vd = forward_dynamics(m, ws, tau);
    const Vector3d reaction = base_reaction(m, vd);  // [T about base CoM, Fx, Fy]
    VecX gen;
    Force w1;  // wrench into link 1, about the world origin
    rnea(m, ws, vd, gen, w1);
    // The arm pushes on the base with -w1; move the moment to the base CoM.
    const Vector2d F = -w1.tail<2>();
    const double T = -w1[0] - cross2(ws.com_world[0], -w1.tail<2>());
    EXPECT_NEAR(reaction[0], T, 1e-9 * (1 + std::abs(T)));
    EXPECT_LT((reaction.tail<2>() - F).norm(), 1e-9 * (1 + F.norm()));
    // And the generalized forces of the pass reproduce the applied torques.
    EXPECT_LT(gen.head<3>().norm(), 1e-9 * (1 + tau.norm()));
    EXPECT_LT((gen.tail(m.n()) - tau).norm(), 1e-9 * (1 + tau.norm()));
  }
}

/// Zero-torque free motion by RK4 of forward_dynamics; returns the largest
/// drift of kinetic energy, angular and linear momentum over [0, T].
struct Drift {
  double energy = 0, angular = 0, linear = 0;
};
Drift free_motion_drift(const Model& m, const VecX& pos0, const VecX& vel0, double dt, double T) {
  Workspace ws = make_workspace(m);
  const VecX tau = VecX::Zero(m.n());
  auto invariants = [&](const VecX& p, const VecX& v) {
    forward_kinematics(m, ws, p, v);
    compute_dynamics(m, ws);
    const Momentum h = momentum(ws);
    return Eigen::Vector4d(kinetic_energy(ws, v), h.angular_world, h.linear.x(), h.linear.y());
  };
  VecX p = pos0, v = vel0;
  const Eigen::Vector4d I0 = invariants(p, v);
  Drift d;
  const int steps = static_cast<int>(std::llround(T / dt));
  for (int s = 0; s < steps; ++s) {
    test::rk4_step(m, ws, tau, dt, p, v);
    const Eigen::Vector4d I = invariants(p, v);
    d.energy = std::max(d.energy, std::abs(I[0] - I0[0]));
    d.angular = std::max(d.angular, std::abs(I[1] - I0[1]));
    d.linear = std::max(d.linear, (I.tail<2>() - I0.tail<2>()).norm());
  }
  return d;
}

TEST_P(DynamicsTest, ZeroTorqueConservesMomentumAndEnergyAtFourthOrder) {
  std::mt19937 rng(500 + GetParam());
  const Model m = test::random_model(GetParam(), rng);
  VecX pos, vel;
  // Scale rates so the tip spins at ~2 rad/s whatever n: dt = 0.02 s is then
  // in RK4's asymptotic range.
  test::random_state(m, rng, pos, vel, 2.0 / GetParam());
  const double T = 3.0;
  const Drift coarse = free_motion_drift(m, pos, vel, 0.02, T);
  const Drift fine = free_motion_drift(m, pos, vel, 0.01, T);
  const Drift finest = free_motion_drift(m, pos, vel, 0.001, T);
  // Conserved over the long run at the simulator's own step.
  Workspace ws = make_workspace(m);
  forward_kinematics(m, ws, pos, vel);
  compute_dynamics(m, ws);
  const double E0 = kinetic_energy(ws, vel);
  EXPECT_LT(finest.energy, 1e-9 * E0);
  const Momentum h0 = momentum(ws);
  const double L_scale = std::abs(h0.angular_world) + h0.linear.norm() + 1e-3;
  EXPECT_LT(finest.angular, 1e-9 * L_scale);
  EXPECT_LT(finest.linear, 1e-9 * L_scale);
  // The error shrinks ~16x when dt halves (RK4).
  const double ratio = coarse.energy / fine.energy;
  EXPECT_GT(ratio, 10.0) << coarse.energy << " " << fine.energy;
  EXPECT_LT(ratio, 24.0) << coarse.energy << " " << fine.energy;
  const double ratio_L = coarse.angular / fine.angular;
  EXPECT_GT(ratio_L, 10.0) << coarse.angular << " " << fine.angular;
  EXPECT_LT(ratio_L, 24.0);
}

INSTANTIATE_TEST_SUITE_P(LinkCounts, DynamicsTest, ::testing::Values(1, 2, 3, 5, 7, 12));

}  // namespace
}  // namespace capture
