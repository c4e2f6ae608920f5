// LS / LSE / LSEI / WEIGHTED at random non-singular states.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "core/planar/ik.h"
#include "core/solvers.h"
#include "tests/test_util.h"

namespace capture {
namespace {

struct Fixture {
  Model m;
  Workspace ws;
  VecX pos, vel;
  Vector2d xdd;
};

/// A random state where J* and R P are far from singular.
Fixture random_case(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (;;) {
    Fixture f{test::random_model(n, rng), {}, {}, {}, {}};
    f.ws = make_workspace(f.m);
    test::random_state(f.m, rng, f.pos, f.vel);
    forward_kinematics(f.m, f.ws, f.pos, f.vel);
    compute_dynamics(f.m, f.ws);
    generalized_jacobian(f.m, f.ws);
    f.xdd = Vector2d(U(rng), U(rng));
    SolverOptions opt;
    VecX qdd, lo, hi;
    SolverReport rep;
    solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep);
    if (!rep.task_damped && !rep.reaction_damped && rep.task_sigma > 0.05 &&
        rep.reaction_sigma > 0.05 * f.ws.R_map.row(0).norm())
      return f;
  }
}

/// Reaction torque [N m] on the base that the dynamics produce for qdd: via
/// inverse dynamics -> torques -> forward dynamics -> I_b alpha_b.
double physical_torque(Fixture& f, const VecX& qdd) {
  Vector3d a_base;
  VecX tau(f.m.n());
  inverse_dynamics_free_floating(f.m, f.ws, qdd, a_base, tau);
  return base_reaction(f.m, forward_dynamics(f.m, f.ws, tau))[0];
}

class SolverTest : public ::testing::TestWithParam<int> {};

TEST_P(SolverTest, LseIsReactionlessAndMeetsTheTaskWhileLsIsNot) {
  std::mt19937 rng(7 + GetParam());
  for (int trial = 0; trial < 30; ++trial) {
    Fixture f = random_case(GetParam(), rng);
    VecX qdd, qls, lo, hi;
    SolverReport rep;
    SolverOptions opt;
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep), SolveStatus::kOk);
    const double T = f.ws.R_map.row(0).dot(qdd) + f.ws.r_bias[0];
    EXPECT_LT(std::abs(T), 1e-9);
    EXPECT_LT(std::abs(physical_torque(f, qdd)), 1e-9);
    EXPECT_LT((f.ws.J_star * qdd + f.ws.b_star - f.xdd).norm(), 1e-9);
    opt.kind = SolverKind::kLS;
    solve_ik(opt, f.ws, f.xdd, lo, hi, qls, rep);
    EXPECT_LT((f.ws.J_star * qls + f.ws.b_star - f.xdd).norm(), 1e-9);
    EXPECT_GT(std::abs(physical_torque(f, qls)), 1e-4) << "LS happens to be reactionless here";
  }
}

TEST(Solver, LseIsTheMinimumNormReactionlessSolutionForRedundancyAboveOne) {
  std::mt19937 rng(77);
  for (int trial = 0; trial < 20; ++trial) {
    Fixture f = random_case(6, rng);
    VecX qdd, lo, hi;
    SolverReport rep;
    solve_ik(SolverOptions{}, f.ws, f.xdd, lo, hi, qdd, rep);
    // Independent route: min |x| s.t. [J*; M] x = [xdd - b; -n] by the normal equations.
    MatRX A(3, 6);
    A.topRows<2>() = f.ws.J_star;
    A.row(2) = f.ws.R_map.row(0);
    VecR b(3);
    b << f.xdd - f.ws.b_star, -f.ws.r_bias[0];
    const MatRX AAt = A * A.transpose();
    const VecX x = A.transpose() * AAt.ldlt().solve(b);
    EXPECT_LT((qdd - x).norm(), 1e-9 * (1 + x.norm()));
  }
}

TEST_P(SolverTest, LseiHoldsBoundsAndEqualsLseWhereTheyAreInactive) {
  const int n = GetParam();
  std::mt19937 rng(11 + n);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int active = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Fixture f = random_case(n, rng);
    VecX q_lse, q_lsei, lo(n), hi(n);
    SolverReport rep;
    SolverOptions opt;
    solve_ik(opt, f.ws, f.xdd, lo, hi, q_lse, rep);
    // Loose bounds: inactive, LSEI must return LSE exactly.
    for (int i = 0; i < n; ++i) {
      lo[i] = -std::abs(q_lse[i]) - 1.0;
      hi[i] = std::abs(q_lse[i]) + 1.0;
    }
    opt.kind = SolverKind::kLSEI;
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, q_lsei, rep), SolveStatus::kOk);
    EXPECT_FALSE(rep.bounds_active);
    EXPECT_EQ(q_lsei, q_lse);
    // Tight bounds on one joint: they must hold, the task too.
    const int j = trial % n;
    hi[j] = std::abs(q_lse[j]) * U(rng) * 0.9;
    lo[j] = -hi[j];
    const SolveStatus st = solve_ik(opt, f.ws, f.xdd, lo, hi, q_lsei, rep);
    if (st != SolveStatus::kOk) continue;  // infeasible is a legitimate answer; checked below
    ++active;
    for (int i = 0; i < n; ++i) {
      EXPECT_GE(q_lsei[i], lo[i] - 1e-9);
      EXPECT_LE(q_lsei[i], hi[i] + 1e-9);
    }
    EXPECT_LT((f.ws.J_star * q_lsei + f.ws.b_star - f.xdd).norm(), 1e-8);
  }
  EXPECT_GT(active, 10);
}

/// n = 3: the task solutions form the line q0 + z N (N spans the null space
/// of J*); with random box bounds lo, hi, the feasible z are [zlo, zhi].
struct TaskLine {
  Eigen::Vector3d q0, N;
  VecX lo, hi;
  double zlo = -kInf, zhi = kInf;
  bool feasible = true;
};

TaskLine task_line_in_box(const Fixture& f, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  TaskLine L;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(f.ws.J_star, Eigen::ComputeFullV);
  L.N = svd.matrixV().col(2);
  const Matrix2d JJt = f.ws.J_star * f.ws.J_star.transpose();
  L.q0 = f.ws.J_star.transpose() * (JJt.inverse() * (f.xdd - f.ws.b_star));
  L.lo.resize(3);
  L.hi.resize(3);
  for (int i = 0; i < 3; ++i) {
    L.hi[i] = 0.2 + 3 * U(rng);
    L.lo[i] = -(0.2 + 3 * U(rng));
  }
  for (int i = 0; i < 3; ++i) {
    if (std::abs(L.N[i]) < 1e-12) {
      L.feasible &= L.q0[i] >= L.lo[i] && L.q0[i] <= L.hi[i];
      continue;
    }
    double a = (L.lo[i] - L.q0[i]) / L.N[i], b = (L.hi[i] - L.q0[i]) / L.N[i];
    if (a > b) std::swap(a, b);
    L.zlo = std::max(L.zlo, a);
    L.zhi = std::min(L.zhi, b);
  }
  return L;
}

/// n = 3 has a one-dimensional null space: the LSEI optimum can be computed
/// exactly by hand, as a clamp on a line.
TEST(Solver, LseiMatchesTheExactOneDimensionalSolution) {
  std::mt19937 rng(5);
  int compared = 0, raised = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Fixture f = random_case(3, rng);
    const TaskLine L = task_line_in_box(f, rng);
    const Eigen::Vector3d &N = L.N, &q0 = L.q0;
    const VecX &lo = L.lo, &hi = L.hi;
    const double zlo = L.zlo, zhi = L.zhi;
    const bool feasible = L.feasible;
    VecX qdd;
    SolverReport rep;
    SolverOptions opt;
    opt.kind = SolverKind::kLSEI;
    const SolveStatus st = solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep);
    if (!feasible || zlo > zhi) {
      EXPECT_EQ(st, SolveStatus::kTaskInfeasible);
      continue;
    }
    ASSERT_EQ(st, SolveStatus::kOk);
    const double a = f.ws.R_map.row(0).dot(N), b = f.ws.R_map.row(0).dot(q0) + f.ws.r_bias[0];
    const double z = std::clamp(-b / a, zlo, zhi);
    const Eigen::Vector3d expect = q0 + z * N;
    EXPECT_LT((qdd - expect).norm(), 1e-7 * (1 + expect.norm())) << qdd.transpose() << " vs " << expect.transpose();
    raised += rep.reaction_raised;
    ++compared;
  }
  EXPECT_GT(compared, 50);
  EXPECT_GT(raised, 5);
}

TEST(Solver, WeightedZeroesTorqueAndForceWithFiveLinks) {
  std::mt19937 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    Fixture f = random_case(5, rng);
    VecX qdd, lo, hi;
    SolverReport rep;
    SolverOptions opt;
    opt.kind = SolverKind::kWeighted;
    opt.torque_weight = 1.0;
    opt.force_weight = 0.3;
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep), SolveStatus::kOk);
    if (rep.reaction_damped) continue;
    const Vector3d R = f.ws.R_map * qdd + f.ws.r_bias;
    EXPECT_LT(R.norm(), 1e-8) << R.transpose();
    EXPECT_LT((f.ws.J_star * qdd + f.ws.b_star - f.xdd).norm(), 1e-9);
  }
}

TEST(Solver, WeightedWithZeroForceWeightIsLse) {
  std::mt19937 rng(19);
  for (int trial = 0; trial < 20; ++trial) {
    Fixture f = random_case(4, rng);
    VecX q_lse, q_w, lo, hi;
    SolverReport rep;
    SolverOptions opt;
    solve_ik(opt, f.ws, f.xdd, lo, hi, q_lse, rep);
    opt.kind = SolverKind::kWeighted;
    opt.force_weight = 0.0;
    solve_ik(opt, f.ws, f.xdd, lo, hi, q_w, rep);
    EXPECT_LT((q_lse - q_w).norm(), 1e-9 * (1 + q_lse.norm()));
  }
}

TEST(Solver, WeightedWithThreeLinksMinimisesTheWeightedReaction) {
  std::mt19937 rng(29);
  std::normal_distribution<double> G(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Fixture f = random_case(3, rng);
    VecX qdd, lo, hi;
    SolverReport rep;
    SolverOptions opt;
    opt.kind = SolverKind::kWeighted;
    opt.force_weight = 0.05;
    solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep);
    const Vector3d w(1.0, 0.05, 0.05);
    const double best = (w.asDiagonal() * (f.ws.R_map * qdd + f.ws.r_bias)).norm();
    // Any other task-consistent qdd (along the null space) is no better.
    const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(f.ws.J_star, Eigen::ComputeFullV);
    const Eigen::Vector3d N = svd.matrixV().col(2);
    for (double z : {-1e-3, 1e-3, -0.1, 0.1, 1.0}) {
      const VecX other = qdd + z * N;
      EXPECT_GE((w.asDiagonal() * (f.ws.R_map * other + f.ws.r_bias)).norm(), best - 1e-12);
    }
  }
}

TEST(Solver, AccelerationBoundsFromLimits) {
  Model m = reference_robot();
  m.links[0].limits = {-1.0, 1.0, 0.5, -2.0, 3.0};
  VecX q(3), qd(3), lo, hi;
  q << 0.9999, 0.0, 0.0;
  qd << 0.1, 0.0, 0.0;
  const double h = 1e-3;
  acceleration_bounds(m, q, qd, h, lo, hi);
  // Position: 0.9999 + 1e-4 + h^2/2 qdd <= 1  ->  qdd <= 0.
  EXPECT_NEAR(hi[0], 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(lo[0], -2.0);
  EXPECT_EQ(hi[1], kInf);
  // Velocity: 0.1 + h qdd >= -0.5 -> qdd >= -600 (looser than qdd_min here).
  q[0] = 0.0;
  qd[0] = 0.499;
  acceleration_bounds(m, q, qd, h, lo, hi);
  EXPECT_NEAR(hi[0], 1.0, 1e-9);
}

TEST(Solver, MinNormInBoxDetectsAnEmptySet) {
  IkMat A(1, 2);
  A << 1.0, 1.0;
  IkRowVec b(1);
  b << 5.0;
  IkVec lo(2), hi(2), x;
  lo << -1.0, -1.0;
  hi << 1.0, 1.0;
  EXPECT_FALSE(min_norm_in_box(A, b, lo, hi, x));
  b << 1.5;
  ASSERT_TRUE(min_norm_in_box(A, b, lo, hi, x));
  EXPECT_NEAR(x[0], 0.75, 1e-12);
  EXPECT_NEAR(x[1], 0.75, 1e-12);
  hi[0] = 0.5;  // one bound active: x = (0.5, 1.0)
  ASSERT_TRUE(min_norm_in_box(A, b, lo, hi, x));
  EXPECT_NEAR(x[0], 0.5, 1e-12);
  EXPECT_NEAR(x[1], 1.0, 1e-12);
}

/// Attitude recovery (issue 13 item 6): with a desired reaction T_des, LSE
/// meets T = R qdd + r = T_des and the task exactly while R P has rank; the
/// solution is the reactionless one moved along G^T = (R P)^T by
/// T_des / |G|^2 (independent closed form), and the dynamics give that torque.
TEST_P(SolverTest, LseMeetsADesiredReactionAndTheTask) {
  const int n = GetParam();
  std::mt19937 rng(101 + n);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (int trial = 0; trial < 30; ++trial) {
    Fixture f = random_case(n, rng);
    const double T_des = U(rng);
    VecX q0, qdd, lo, hi;
    SolverReport rep;
    SolverOptions opt;
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, q0, rep), SolveStatus::kOk);
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep, T_des), SolveStatus::kOk);
    const double T = f.ws.R_map.row(0).dot(qdd) + f.ws.r_bias[0];
    EXPECT_NEAR(T, T_des, 1e-9 * (1 + std::abs(T_des)));
    EXPECT_NEAR(physical_torque(f, qdd), T_des, 1e-9 * (1 + std::abs(T_des)));
    EXPECT_LT((f.ws.J_star * qdd + f.ws.b_star - f.xdd).norm(), 1e-9);
    const Matrix2d JJt = f.ws.J_star * f.ws.J_star.transpose();
    const MatRX P = MatRX::Identity(n, n) - f.ws.J_star.transpose() * JJt.inverse() * f.ws.J_star;
    const VecX G = P * f.ws.R_map.row(0).transpose();
    const VecX expect = q0 + G * (T_des / G.squaredNorm());
    EXPECT_LT((qdd - expect).norm(), 1e-9 * (1 + expect.norm()));
    // WEIGHTED: torque row target T_des, force rows 0; with force weight 0 it is LSE.
    opt.kind = SolverKind::kWeighted;
    opt.force_weight = 0.0;
    VecX qw;
    solve_ik(opt, f.ws, f.xdd, lo, hi, qw, rep, T_des);
    EXPECT_LT((qw - qdd).norm(), 1e-9 * (1 + qdd.norm()));
    if (n >= 5) {  // enough redundancy to meet [T_des, 0, 0] exactly
      opt.force_weight = 0.3;
      solve_ik(opt, f.ws, f.xdd, lo, hi, qw, rep, T_des);
      if (!rep.reaction_damped) {
        const Vector3d R = f.ws.R_map * qw + f.ws.r_bias;
        EXPECT_LT((R - Vector3d(T_des, 0.0, 0.0)).norm(), 1e-8) << R.transpose();
      }
    }
  }
}

/// LSEI with T_des, n = 3: the feasible reactions on the task line q0 + z N
/// within the box form the interval T([zlo, zhi]); the solver must return the
/// one closest to T_des (T_des itself when feasible), computed here by hand.
TEST(Solver, LseiReturnsTheFeasibleReactionClosestToTheDesiredOne) {
  std::mt19937 rng(55);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int inside = 0, clipped = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Fixture f = random_case(3, rng);
    const TaskLine L = task_line_in_box(f, rng);
    if (!L.feasible || L.zlo > L.zhi) continue;
    const double a = f.ws.R_map.row(0).dot(L.N), b = f.ws.R_map.row(0).dot(L.q0) + f.ws.r_bias[0];
    const double T_lo = std::min(a * L.zlo + b, a * L.zhi + b), T_hi = std::max(a * L.zlo + b, a * L.zhi + b);
    const double T_des = T_lo + (T_hi - T_lo) * (3.0 * U(rng) - 1.0);  // a third inside, two thirds outside
    VecX qdd;
    SolverReport rep;
    SolverOptions opt;
    opt.kind = SolverKind::kLSEI;
    ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, L.lo, L.hi, qdd, rep, T_des), SolveStatus::kOk);
    const double T_expect = std::clamp(T_des, T_lo, T_hi);
    const double T = f.ws.R_map.row(0).dot(qdd) + f.ws.r_bias[0];
    EXPECT_NEAR(T, T_expect, 1e-7 * (1 + std::abs(T_expect)));
    const Eigen::Vector3d expect = L.q0 + ((T_expect - b) / a) * L.N;
    EXPECT_LT((qdd - expect).norm(), 1e-7 * (1 + expect.norm()));
    for (int i = 0; i < 3; ++i) {
      EXPECT_GE(qdd[i], L.lo[i] - 1e-9);
      EXPECT_LE(qdd[i], L.hi[i] + 1e-9);
    }
    EXPECT_LT((f.ws.J_star * qdd + f.ws.b_star - f.xdd).norm(), 1e-8);
    EXPECT_EQ(rep.reaction_raised, T_des < T_lo || T_des > T_hi);
    (T_des < T_lo || T_des > T_hi ? clipped : inside)++;
  }
  EXPECT_GT(inside, 20);
  EXPECT_GT(clipped, 40);
}

TEST(Solver, RecoveryTorqueIsTheDampedLawSaturatedAtTheLimit) {
  AttitudeRecovery rec;  // defaults: k_omega = 4 1/s, k_theta = 4 1/s^2, max 1 N m
  bool sat = true;
  EXPECT_DOUBLE_EQ(recovery_torque(rec, 4.0, 0.05, 0.01, sat), -4.0 * (4.0 * 0.05 + 4.0 * 0.01));
  EXPECT_FALSE(sat);
  EXPECT_DOUBLE_EQ(recovery_torque(rec, 4.0, -0.5, 0.0, sat), 1.0);
  EXPECT_TRUE(sat);
  EXPECT_DOUBLE_EQ(recovery_torque(rec, 4.0, 0.5, 0.0, sat), -1.0);
  EXPECT_TRUE(sat);
  EXPECT_EQ(recovery_torque(rec, 4.0, 0.0, 0.0, sat), 0.0);
  EXPECT_FALSE(sat);
}

INSTANTIATE_TEST_SUITE_P(LinkCounts, SolverTest, ::testing::Values(3, 4, 6, 12));

}  // namespace
}  // namespace capture
