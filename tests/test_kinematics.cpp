// Forward kinematics and the Generalized Jacobian against finite differences
// along free-floating motion.
#include <gtest/gtest.h>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "tests/dynamics_util.h"

namespace capture {
namespace {

class KinematicsTest : public ::testing::TestWithParam<int> {};

TEST_P(KinematicsTest, EndEffectorJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(20 + GetParam());
  const Model m = test::random_model(GetParam(), rng);
  Workspace ws = make_workspace(m);
  VecX pos, vel;
  test::random_state(m, rng, pos, vel);
  forward_kinematics(m, ws, pos, vel);
  const Mat2X J = ws.J_ee;
  const double h = 1e-6;
  for (int i = 0; i < m.nv(); ++i) {
    VecX p = pos;
    p[i] += h;
    forward_kinematics(m, ws, p, vel);
    const Vector2d xp = ws.r_ee_world;
    p[i] -= 2 * h;
    forward_kinematics(m, ws, p, vel);
    const Vector2d xm = ws.r_ee_world;
    EXPECT_LT(((xp - xm) / (2 * h) - J.col(i)).norm(), 1e-8) << "column " << i;
  }
  forward_kinematics(m, ws, pos, vel);
  EXPECT_LT((ws.v_ee_world - J * vel).norm(), 1e-12);
}

/// Integrates free-floating motion under constant random torques with fine
/// RK4 and checks, at several instants, that the central second difference
/// of r_ee equals J* qdd + b, and (zero momentum) the first difference J* qd.
TEST_P(KinematicsTest, GeneralizedJacobianAndBiasMatchFiniteDifferencesAlongMotion) {
  const int n = GetParam();
  std::mt19937 rng(40 + n);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  const Model m = test::random_model(n, rng);
  Workspace ws = make_workspace(m);
  VecX pos, vel;
  test::random_state(m, rng, pos, vel);
  // Start with zero total momentum: base velocity from the joint rates.
  vel.head<3>().setZero();
  forward_kinematics(m, ws, pos, vel);
  compute_dynamics(m, ws);
  vel.head<3>() = -ws.H.topLeftCorner<3, 3>().ldlt().solve(ws.H.topRightCorner(3, n) * vel.tail(n));
  VecX tau(n);
  for (int i = 0; i < n; ++i) tau[i] = U(rng);

  const double dt = 1e-4;
  const int stride = 10;  // finite-difference step h = 1e-3 s
  const double h = dt * stride;
  std::vector<Vector2d> x;
  std::vector<VecX> states_p, states_v;
  VecX p = pos, v = vel;
  for (int s = 0; s <= 3000; ++s) {
    if (s % stride == 0) {
      forward_kinematics(m, ws, p, v);
      x.push_back(ws.r_ee_world);
      states_p.push_back(p);
      states_v.push_back(v);
    }
    test::rk4_step(m, ws, tau, dt, p, v);
  }
  for (std::size_t k = 10; k + 1 < x.size(); k += 37) {
    forward_kinematics(m, ws, states_p[k], states_v[k]);
    compute_dynamics(m, ws);
    generalized_jacobian(m, ws);
    const VecX vd = forward_dynamics(m, ws, tau);
    const Vector2d predicted = ws.J_star * vd.tail(n) + ws.b_star;
    const Vector2d fd = (x[k + 1] - 2 * x[k] + x[k - 1]) / (h * h);
    EXPECT_LT((predicted - fd).norm(), 1e-4 * (1 + predicted.norm())) << "k=" << k;
    // Exact identity with the full Jacobian at the same state.
    EXPECT_LT((predicted - (ws.J_ee * vd + ws.Jdot_v)).norm(), 1e-10 * (1 + predicted.norm()));
    // Zero momentum: xdot = J* qd (Umetani-Yoshida).
    const Vector2d vfd = (x[k + 1] - x[k - 1]) / (2 * h);
    EXPECT_LT((ws.J_star * states_v[k].tail(n) - vfd).norm(), 1e-5 * (1 + vfd.norm())) << "k=" << k;
  }
}

INSTANTIATE_TEST_SUITE_P(LinkCounts, KinematicsTest, ::testing::Values(1, 3, 6, 12));

}  // namespace
}  // namespace capture
