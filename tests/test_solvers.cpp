// LS / LSE / LSEI / WEIGHTED at random non-singular states.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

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

/// Attitude recovery: with a desired reaction T_des, LSE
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
    const MatX P = MatX::Identity(n, n) - f.ws.J_star.transpose() * JJt.inverse() * f.ws.J_star;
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

// ---- The shared solvers at general k, r, f ----------------------
// Random problems on IkProblem directly, checked against independent dense
// computations (Eigen's CompleteOrthogonalDecomposition and JacobiSVD on
// heap matrices), not against numbers the solver printed.

using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd dense(const IkMat& A) { return MatrixXd(A); }
VectorXd dense(const IkRowVec& v) { return VectorXd(v); }
VectorXd dense(const IkVec& v) { return VectorXd(v); }

/// Orthonormal basis (n x (n - rank)) of the null space of A, from a full SVD.
MatrixXd null_basis(const MatrixXd& A) {
  Eigen::JacobiSVD<MatrixXd> svd(A, Eigen::ComputeFullV);
  const int rank = static_cast<int>(std::min(A.rows(), A.cols()));
  return svd.matrixV().rightCols(A.cols() - rank);
}

double sigma_min(const MatrixXd& A) {
  if (A.size() == 0) return 0.0;
  return Eigen::JacobiSVD<MatrixXd>(A).singularValues().tail(1)[0];
}

/// Minimum-norm least-squares solution of A x = b.
VectorXd min_norm_solve(const MatrixXd& A, const VectorXd& b) {
  return Eigen::CompleteOrthogonalDecomposition<MatrixXd>(A).solve(b);
}

struct General {
  IkProblem p;
  IkRowVec xdd;
};

/// A random problem: J (k x n) well conditioned (sigma_min >= 0.2, 10x the
/// default threshold) and, when n >= k + r, R_moment restricted to the null
/// space of J far from the reaction threshold (sigma_min(R N) >= 0.25 |R|).
General general_problem(int k, int r, int f, int n, std::mt19937& rng, bool conditioned = true) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  auto fill = [&](IkMat& M, int rows, double s) {
    M.resize(rows, n);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < n; ++j) M(i, j) = s * U(rng);
  };
  auto fillv = [&](IkRowVec& v, int rows, double s) {
    v.resize(rows);
    for (int i = 0; i < rows; ++i) v[i] = s * U(rng);
  };
  for (int attempt = 0;; ++attempt) {
    General g;
    g.p.n = n;
    fill(g.p.J, k, 1.0);
    fill(g.p.R_moment, r, 5.0);   // [N m per rad/s^2]
    fill(g.p.R_force, f, 20.0);   // [N per rad/s^2]
    fillv(g.p.b, k, 0.3);
    fillv(g.p.r_moment, r, 2.0);
    fillv(g.p.r_force, f, 10.0);
    fillv(g.xdd, k, 1.0);
    if (!conditioned || attempt > 2000) return g;
    const MatrixXd J = dense(g.p.J);
    if (sigma_min(J) < 0.2) continue;
    if (n >= k + r) {
      const MatrixXd RN = dense(g.p.R_moment) * null_basis(J);
      if (sigma_min(RN) < 0.25 * g.p.R_moment.norm()) continue;
    }
    return g;
  }
}

/// The n of a sweep: k + r .. 20, and 64.
std::vector<int> joint_counts(int from) {
  std::vector<int> ns;
  for (int n = from; n <= 20; ++n) ns.push_back(n);
  ns.push_back(64);
  return ns;
}

IkVec unbounded(int n, double sign) { return IkVec::Constant(n, sign * kInf); }

TEST(SharedSolver, LseIsReactionlessAndTheMinimumNormSolutionAtGeneralKAndR) {
  std::mt19937 rng(1501);
  int cases = 0;
  for (int k : {2, 3, 6})
    for (int r : {1, 3})
      for (int n : joint_counts(k + r)) {
        const General g = general_problem(k, r, 0, n, rng);
        const IkProblem& p = g.p;
        SolverOptions opt;
        IkVec qdd;
        SolverReport rep;
        ASSERT_EQ(solve_ik(opt, p, g.xdd, unbounded(n, -1), unbounded(n, 1), qdd, rep), SolveStatus::kOk);
        SCOPED_TRACE(testing::Message() << "k=" << k << " r=" << r << " n=" << n);
        EXPECT_FALSE(rep.task_damped);
        EXPECT_FALSE(rep.reaction_damped);
        const MatrixXd J = dense(p.J), R = dense(p.R_moment);
        const VectorXd q = dense(qdd), d = dense(g.xdd) - dense(p.b);
        const double q_norm = q.norm();
        // Reactionless and exact on the task, relative to the problem's scale.
        const VectorXd T = R * q + dense(p.r_moment);
        EXPECT_LE(T.norm(), 1e-10 * (R.norm() * q_norm + p.r_moment.norm()));
        EXPECT_LE((J * q - d).norm(), 1e-10 * (J.norm() * q_norm + d.norm()));
        // The minimum-norm solution of the stacked system [J; R] qdd = [d; -r].
        MatrixXd A(k + r, n);
        A << J, R;
        VectorXd rhs(k + r);
        rhs << d, -dense(p.r_moment);
        const VectorXd q_ref = min_norm_solve(A, rhs);
        EXPECT_LE((q - q_ref).norm(), 1e-10 * q_ref.norm());
        // The reported singular values, independently: sigma_min(J) and sigma_min(R N).
        EXPECT_NEAR(rep.task_sigma, sigma_min(J), 1e-10 * sigma_min(J));
        const double s_rn = sigma_min(R * null_basis(J));
        EXPECT_NEAR(rep.reaction_sigma, s_rn, 1e-10 * R.norm());
        EXPECT_NEAR(rep.reaction_sigma_relative, s_rn / R.norm(), 1e-10);
        // A desired moment: T = T_des exactly, still on the task.
        IkRowVec T_des(r);
        for (int i = 0; i < r; ++i) T_des[i] = 0.5 * (i + 1) * (n % 2 ? 1.0 : -1.0);
        IkVec qt;
        solve_ik(opt, p, g.xdd, unbounded(n, -1), unbounded(n, 1), qt, rep, &T_des);
        const VectorXd Tt = R * dense(qt) + dense(p.r_moment);
        EXPECT_LE((Tt - dense(T_des)).norm(), 1e-10 * (R.norm() * dense(qt).norm() + p.r_moment.norm()));
        EXPECT_LE((J * dense(qt) - d).norm(), 1e-10 * (J.norm() * dense(qt).norm() + d.norm()));
        ++cases;
      }
  EXPECT_EQ(cases, 19 + 17 + 18 + 16 + 15 + 13);  // every (k, r, n) visited: n = k + r .. 20, and 64
}

// Ill conditioned but full rank: sigma(R P) / |R| ~ 1e-6 (arm6_on_base has
// 1e-5..1e-3). R = U diag(s) V^T N^T + C J with N an orthonormal basis of
// null(J), so R N = U diag(s) V^T exactly and the row-space part C J is large
// (|C J| ~ 5 |R N|): the reaction the particular solution leaves is large and
// must cancel to round-off of the problem scale, the conditioning entering
// once (the eigenpairs of (R P)(R P)^T gave |T| ~ 1e-16 (|R| / sigma)^2 relative).
TEST(SharedSolver, LseIsReactionlessWhenRPIsIllConditionedButFullRank) {
  std::mt19937 rng(1515);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  double worst = 0.0;
  for (int k : {2, 3, 6})
    for (int r : {2, 3})
      for (int n : {k + r, k + r + 1, k + r + 5, 40}) {
        const General g0 = general_problem(k, r, 0, n, rng);
        const MatrixXd J = dense(g0.p.J), N = null_basis(J);
        const MatrixXd Uo = Eigen::HouseholderQR<MatrixXd>(MatrixXd::NullaryExpr(r, r, [&] { return U(rng); }))
                                .householderQ();
        const MatrixXd Vo = Eigen::HouseholderQR<MatrixXd>(MatrixXd::NullaryExpr(n - k, r, [&] { return U(rng); }))
                                .householderQ() * MatrixXd::Identity(n - k, r);
        VectorXd sv = VectorXd::LinSpaced(r, 1.0, 0.3);
        sv[r - 1] = 1e-6 * 5.0;  // relative to |R| ~ 5: sigma / |R| ~ 1e-6 (measured below)
        const MatrixXd C = MatrixXd::NullaryExpr(r, k, [&] { return 3.0 * U(rng); });
        const MatrixXd Rd = Uo * sv.asDiagonal() * Vo.transpose() * N.transpose() + C * J;
        IkProblem p = g0.p;
        p.R_moment = Rd;
        SCOPED_TRACE(testing::Message() << "k=" << k << " r=" << r << " n=" << n);
        const double rel = sigma_min(Rd * N) / Rd.norm();
        ASSERT_GT(rel, 1e-7);
        ASSERT_LT(rel, 1e-5);
        SolverOptions opt;
        opt.reaction_sigma_threshold = 1e-8;  // the rank holds: no damping
        opt.reaction_damping = 1e-8;
        IkVec qdd;
        SolverReport rep;
        ASSERT_EQ(solve_ik(opt, p, g0.xdd, unbounded(n, -1), unbounded(n, 1), qdd, rep), SolveStatus::kOk);
        EXPECT_FALSE(rep.task_damped);
        EXPECT_FALSE(rep.reaction_damped);
        EXPECT_NEAR(rep.reaction_sigma_relative, rel, 1e-6 * rel);
        const VectorXd q = dense(qdd), d = dense(g0.xdd) - dense(p.b);
        const double T_scale = Rd.norm() * q.norm() + p.r_moment.norm();
        const double T = (Rd * q + dense(p.r_moment)).norm();
        EXPECT_LE(T, 1e-12 * T_scale);
        EXPECT_LE((J * q - d).norm(), 1e-12 * (J.norm() * q.norm() + d.norm()));
        // the minimiser is the minimum-norm one: no component in null(J) outside the
        // one (R N) z = -(R q0 + r) needs, i.e. q lies in range(J^T) + range(N (R N)^T)
        const MatrixXd RN = Rd * N;
        const VectorXd zq = N.transpose() * q;
        const VectorXd z_ref = min_norm_solve(RN, -(Rd * (q - N * zq) + dense(p.r_moment)));
        EXPECT_LE((zq - z_ref).norm(), 1e-8 * z_ref.norm());
        worst = std::max(worst, T / T_scale);
      }
  if (std::getenv("SOLVER_VERBOSE")) std::printf("ill-conditioned LSE: max |T| / (|R||qdd| + |r|) = %.3g\n", worst);
}

// WEIGHTED with a zero weight stacks only the blocks with a non-zero weight:
// no false singularity from zero rows, and the result is LSE (force weight 0)
// or LSE on the force rows (torque weight 0).
TEST(SharedSolver, WeightedWithAZeroWeightReportsNoFalseSingularity) {
  std::mt19937 rng(1516);
  for (int n : {9, 12, 20}) {
    const General g = general_problem(3, 3, 3, n, rng);
    SolverOptions opt;
    opt.kind = SolverKind::kWeighted;
    opt.torque_weight = 1.0;
    opt.force_weight = 0.0;
    IkVec qw, ql;
    SolverReport rw, rl;
    solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qw, rw);
    EXPECT_FALSE(rw.reaction_damped) << n;
    EXPECT_GT(rw.reaction_sigma, 0.0) << n;
    SolverOptions lse = opt;
    lse.kind = SolverKind::kLSE;
    solve_ik(lse, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), ql, rl);
    EXPECT_LE((dense(qw) - dense(ql)).norm(), 1e-12 * dense(ql).norm()) << n;
    EXPECT_NEAR(rw.reaction_sigma, rl.reaction_sigma, 1e-12 * g.p.R_moment.norm()) << n;
    // torque weight 0: the force rows alone, F = 0 on the task
    opt.torque_weight = 0.0;
    opt.force_weight = 1.0;
    solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qw, rw);
    EXPECT_FALSE(rw.reaction_damped) << n;
    const VectorXd F = dense(g.p.R_force) * dense(qw) + dense(g.p.r_force);
    EXPECT_LE(F.norm(), 1e-10 * (g.p.R_force.norm() * dense(qw).norm() + g.p.r_force.norm())) << n;
    // both zero: LS
    opt.force_weight = 0.0;
    IkVec qls;
    SolverOptions ls = opt;
    ls.kind = SolverKind::kLS;
    solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qw, rw);
    solve_ik(ls, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qls, rl);
    EXPECT_EQ(dense(qw), dense(qls)) << n;
    EXPECT_FALSE(rw.reaction_damped) << n;
  }
}

TEST(SharedSolver, LsIsTheMinimumNormTaskSolution) {
  std::mt19937 rng(1502);
  for (int k : {2, 3, 6})
    for (int n : {k, k + 1, 12, 64}) {
      const General g = general_problem(k, 1, 0, n, rng);
      SolverOptions opt;
      opt.kind = SolverKind::kLS;
      IkVec qdd;
      SolverReport rep;
      solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qdd, rep);
      const VectorXd q_ref = min_norm_solve(dense(g.p.J), dense(g.xdd) - dense(g.p.b));
      EXPECT_LE((dense(qdd) - q_ref).norm(), 1e-11 * q_ref.norm()) << "k=" << k << " n=" << n;
    }
}

TEST(SharedSolver, LseiEqualsLseBitForBitWhenTheBoundsAreInactive) {
  std::mt19937 rng(1503);
  for (int k : {2, 3, 6})
    for (int r : {1, 3})
      for (int n : joint_counts(k + r)) {
        const General g = general_problem(k, r, 0, n, rng);
        SolverOptions opt;
        IkVec q_lse, q_lsei;
        SolverReport rep;
        solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), q_lse, rep);
        const double big = 2.0 * q_lse.lpNorm<Eigen::Infinity>() + 1.0;
        opt.kind = SolverKind::kLSEI;
        ASSERT_EQ(solve_ik(opt, g.p, g.xdd, IkVec::Constant(n, -big), IkVec::Constant(n, big), q_lsei, rep),
                  SolveStatus::kOk);
        EXPECT_FALSE(rep.bounds_active);
        for (int i = 0; i < n; ++i) ASSERT_EQ(q_lsei[i], q_lse[i]) << "k=" << k << " r=" << r << " n=" << n;
      }
}

/// KKT conditions of min 1/2 |x|^2 s.t. A x = b, lo <= x <= hi at x:
/// primal feasibility, a multiplier y with x_i = (A^T y)_i on the free
/// joints (the projected gradient vanishes), and at a bound the unconstrained
/// value (A^T y)_i beyond it (non-negative bound multipliers, complementarity).
void expect_kkt(const MatrixXd& A, const VectorXd& b, const VectorXd& lo, const VectorXd& hi, const VectorXd& x) {
  const int n = static_cast<int>(x.size());
  const double xs = 1.0 + x.lpNorm<Eigen::Infinity>();
  EXPECT_LE((A * x - b).lpNorm<Eigen::Infinity>(), 1e-9 * (1.0 + b.lpNorm<Eigen::Infinity>() + A.norm() * xs));
  std::vector<int> free, at_hi, at_lo;
  const double tol = 1e-9 * xs;
  for (int i = 0; i < n; ++i) {
    EXPECT_GE(x[i], lo[i] - 1e-12 * xs);
    EXPECT_LE(x[i], hi[i] + 1e-12 * xs);
    if (x[i] >= hi[i] - tol) at_hi.push_back(i);
    else if (x[i] <= lo[i] + tol) at_lo.push_back(i);
    else free.push_back(i);
  }
  ASSERT_GE(static_cast<int>(free.size()), static_cast<int>(A.rows()));
  MatrixXd AtF(free.size(), A.rows());
  VectorXd xF(free.size());
  for (size_t j = 0; j < free.size(); ++j) {
    AtF.row(j) = A.col(free[j]).transpose();
    xF[j] = x[free[j]];
  }
  const VectorXd y = min_norm_solve(AtF, xF);
  EXPECT_LE((AtF * y - xF).norm(), 1e-9 * xs);  // projected gradient x - A^T y = 0 on the free joints
  const VectorXd u = A.transpose() * y;
  for (int i : at_hi) EXPECT_GE(u[i] - x[i], -1e-8 * xs) << "joint " << i << " at its upper bound";
  for (int i : at_lo) EXPECT_LE(u[i] - x[i], 1e-8 * xs) << "joint " << i << " at its lower bound";
}

TEST(SharedSolver, LseiSatisfiesTheKktConditionsWhenBoundsAreActive) {
  std::mt19937 rng(1504);
  int checked = 0, raised = 0;
  for (int k : {2, 3, 6})
    for (int r : {1, 3})
      for (int n : joint_counts(k + r + 4)) {
        const General g = general_problem(k, r, 0, n, rng);
        SolverOptions opt;
        IkVec q_lse, qdd;
        SolverReport rep;
        solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), q_lse, rep);
        // Cut the largest LSE component and every fourth joint to 70 %.
        IkVec lo = unbounded(n, -1), hi = unbounded(n, 1);
        int imax = 0;
        q_lse.cwiseAbs().maxCoeff(&imax);
        for (int i = 0; i < n; ++i)
          if (i == imax || i % 4 == 1) (q_lse[i] > 0 ? hi[i] : lo[i]) = 0.7 * q_lse[i];
        opt.kind = SolverKind::kLSEI;
        ASSERT_EQ(solve_ik(opt, g.p, g.xdd, lo, hi, qdd, rep), SolveStatus::kOk);
        EXPECT_TRUE(rep.bounds_active);
        if (rep.reaction_raised) {
          ++raised;
          continue;
        }
        SCOPED_TRACE(testing::Message() << "k=" << k << " r=" << r << " n=" << n);
        MatrixXd A(k + r, n);
        A << dense(g.p.J), dense(g.p.R_moment);
        VectorXd b(k + r);
        b << dense(g.xdd) - dense(g.p.b), -dense(g.p.r_moment);
        expect_kkt(A, b, dense(lo), dense(hi), dense(qdd));
        ++checked;
      }
  EXPECT_GT(checked, 3 * raised);
  EXPECT_GT(checked, 40);
}

TEST(SharedSolver, LseiRaisedReactionStaysOnTheTaskWithinTheBounds) {
  std::mt19937 rng(1505);
  for (int k : {2, 3, 6})
    for (int r : {1, 3}) {
      const int n = k + r + 6;
      const General g = general_problem(k, r, 0, n, rng);
      SolverOptions opt;
      opt.kind = SolverKind::kLSEI;
      IkVec qdd;
      SolverReport rep;
      IkRowVec T_des = IkRowVec::Constant(r, 1e4);  // far out of reach of the bounds
      IkVec lo = IkVec::Constant(n, -3.0), hi = IkVec::Constant(n, 3.0);
      ASSERT_EQ(solve_ik(opt, g.p, g.xdd, lo, hi, qdd, rep, &T_des), SolveStatus::kOk);
      EXPECT_TRUE(rep.reaction_raised);
      const VectorXd q = dense(qdd);
      // On the task to min_norm_in_box's convergence criterion (its b holds T_des - r: 1e4 N m).
      MatrixXd A(k + r, n);
      A << dense(g.p.J), dense(g.p.R_moment);
      const double tol = 1e-12 * (1.0 + 1e4) * (1.0 + A.lpNorm<Eigen::Infinity>() * q.lpNorm<Eigen::Infinity>());
      EXPECT_LE((dense(g.p.J) * q - dense(g.xdd) + dense(g.p.b)).lpNorm<Eigen::Infinity>(), tol);
      EXPECT_LE(q.maxCoeff(), 3.0 + 1e-12);
      EXPECT_GE(q.minCoeff(), -3.0 - 1e-12);
      // The moment lies on the segment from T_des to the task-only box solution's moment.
      const VectorXd T = dense(g.p.R_moment) * q + dense(g.p.r_moment);
      if (r > 1) {
        IkVec x_task;
        ASSERT_TRUE(min_norm_in_box(g.p.J, g.xdd - g.p.b, lo, hi, x_task));
        const VectorXd T_feas = dense(g.p.R_moment) * dense(x_task) + dense(g.p.r_moment);
        const VectorXd seg = T_feas - dense(T_des), off = T - dense(T_des);
        const double t = off.dot(seg) / seg.squaredNorm();
        EXPECT_LE((off - t * seg).norm(), 1e-9 * seg.norm());
        EXPECT_GT(t, 0.0);
        EXPECT_LE(t, 1.0 + 1e-12);
      }
    }
}

TEST(SharedSolver, WeightedEqualsTheWeightedLeastSquaresWithTheTaskAsEquality) {
  std::mt19937 rng(1506);
  int checked = 0, skipped = 0;
  for (int k : {2, 3, 6})
    for (int r : {1, 3})
      for (int f : {0, 2, 3})
        for (int n : joint_counts(k + 1)) {
          const General g = general_problem(k, r, f, n, rng);
          SolverOptions opt;
          opt.kind = SolverKind::kWeighted;
          opt.torque_weight = 1.7;
          opt.force_weight = 0.3;
          IkRowVec T_des(r);
          for (int i = 0; i < r; ++i) T_des[i] = 0.4 - 0.3 * i;
          IkVec qdd;
          SolverReport rep;
          solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qdd, rep, &T_des);
          if (rep.reaction_damped) {  // the threshold, not the algorithm: compare undamped solves only
            ++skipped;
            continue;
          }
          // Independent: qdd = x0 + N z, x0 the min-norm task solution, z the
          // min-norm minimiser of |W (R (x0 + N z) + r - [T_des; 0])|.
          MatrixXd W_R(r + f, n);
          W_R << opt.torque_weight * dense(g.p.R_moment), opt.force_weight * dense(g.p.R_force);
          VectorXd W_r(r + f);
          W_r << opt.torque_weight * (dense(g.p.r_moment) - dense(T_des)), opt.force_weight * dense(g.p.r_force);
          const MatrixXd J = dense(g.p.J), N = null_basis(J);
          const VectorXd x0 = min_norm_solve(J, dense(g.xdd) - dense(g.p.b));
          const VectorXd z = min_norm_solve(W_R * N, -(W_R * x0 + W_r));
          const VectorXd q_ref = x0 + N * z;
          EXPECT_LE((dense(qdd) - q_ref).norm(), 1e-9 * q_ref.norm())
              << "k=" << k << " r=" << r << " f=" << f << " n=" << n;
          ++checked;
        }
  EXPECT_GT(checked, 4 * skipped);
}

TEST(SharedSolver, UndampedSolutionDoesNotDependOnTheTaskRowScale) {
  std::mt19937 rng(1507);
  std::uniform_real_distribution<double> S(0.5, 3.0);
  for (int k : {2, 3, 6})
    for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kWeighted})
      for (int n : {k + 3, 15, 64}) {
        const General g = general_problem(k, 3, 3, n, rng);
        IkProblem scaled = g.p;
        scaled.task_row_scale.resize(k);
        for (int i = 0; i < k; ++i) scaled.task_row_scale[i] = S(rng);
        SolverOptions opt;
        opt.kind = kind;
        IkVec q1, q2;
        SolverReport r1, r2;
        solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), q1, r1);
        solve_ik(opt, scaled, g.xdd, unbounded(n, -1), unbounded(n, 1), q2, r2);
        ASSERT_FALSE(r1.task_damped || r2.task_damped);
        EXPECT_LE((q1 - q2).norm(), 1e-12 * q1.norm()) << to_string(kind) << " k=" << k << " n=" << n;
        // The reported sigma is that of diag(scale) J.
        const MatrixXd SJ = dense(scaled.task_row_scale).asDiagonal() * dense(g.p.J);
        EXPECT_NEAR(r2.task_sigma, sigma_min(SJ), 1e-10 * sigma_min(SJ));
      }
}

TEST(SharedSolver, TaskDampingEngagesNearASingularJacobianAndTheLengthScaleMovesTheThreshold) {
  std::mt19937 rng(1508);
  for (int k : {2, 3, 6}) {
    General g = general_problem(k, 1, 0, 12, rng);
    // Near-parallel rows: sigma_min ~ 1e-5 m.
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    for (int j = 0; j < 12; ++j) g.p.J(k - 1, j) = g.p.J(0, j) + 1e-5 * U(rng);
    SolverOptions opt;
    IkVec qdd;
    SolverReport rep;
    solve_ik(opt, g.p, g.xdd, unbounded(12, -1), unbounded(12, 1), qdd, rep);
    EXPECT_TRUE(rep.task_damped) << "k=" << k;
    EXPECT_NEAR(rep.task_sigma, sigma_min(dense(g.p.J)), 1e-8);
    EXPECT_LT(rep.task_sigma, opt.task_sigma_threshold);
    EXPECT_TRUE(qdd.allFinite());
    EXPECT_LT(qdd.norm(), 1e4 * (g.xdd - g.p.b).norm());  // damped: bounded
  }
  // POSE-like rows: rotation rows [rad per rad] of size 0.005 are below the
  // 0.02 m threshold; with a length scale of 10 m they count as 0.05 m.
  General g = general_problem(6, 3, 0, 12, rng);
  g.p.J.bottomRows(3) *= 0.005 / sigma_min(MatrixXd(g.p.J.bottomRows(3)));
  SolverOptions opt;
  IkVec qdd;
  SolverReport rep;
  solve_ik(opt, g.p, g.xdd, unbounded(12, -1), unbounded(12, 1), qdd, rep);
  EXPECT_TRUE(rep.task_damped);
  IkProblem scaled = g.p;
  scaled.task_row_scale = IkRowVec::Ones(6);
  scaled.task_row_scale.tail(3).setConstant(10.0);
  solve_ik(opt, scaled, g.xdd, unbounded(12, -1), unbounded(12, 1), qdd, rep);
  EXPECT_FALSE(rep.task_damped);
  EXPECT_NEAR(rep.task_sigma, sigma_min(dense(scaled.task_row_scale).asDiagonal() * dense(g.p.J)), 1e-10);
  EXPECT_GT(rep.task_sigma, opt.task_sigma_threshold);
}

TEST(SharedSolver, TooFewJointsDoNotCrashAndReportTheReaction) {
  std::mt19937 rng(1509);
  for (int k : {2, 3, 6})
    for (int r : {1, 3})
      for (int n = 1; n < k + r; ++n)
        for (auto kind : {SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted}) {
          const General g = general_problem(k, r, 3, n, rng, false);
          SolverOptions opt;
          opt.kind = kind;
          IkVec qdd;
          SolverReport rep;
          ASSERT_EQ(solve_ik(opt, g.p, g.xdd, unbounded(n, -1), unbounded(n, 1), qdd, rep), SolveStatus::kOk);
          ASSERT_TRUE(qdd.allFinite()) << "k=" << k << " r=" << r << " n=" << n;
          const VectorXd T = dense(g.p.R_moment) * dense(qdd) + dense(g.p.r_moment);
          const double T_scale = g.p.R_moment.norm() * qdd.norm() + g.p.r_moment.norm();
          EXPECT_TRUE(rep.reaction_damped || T.norm() > 1e-6 * T_scale)
              << to_string(kind) << " k=" << k << " r=" << r << " n=" << n;
        }
}

TEST(SharedSolver, MinJointsRule) {
  EXPECT_EQ(min_joints(SolverKind::kLS, 6, 3), 6);
  EXPECT_EQ(min_joints(SolverKind::kLSE, 6, 3), 9);
  EXPECT_EQ(min_joints(SolverKind::kLSEI, 3, 1), 4);
  EXPECT_EQ(min_joints(SolverKind::kWeighted, 6, 3), 7);
  for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted})
    EXPECT_EQ(min_links(kind), min_joints(kind, 2, 1));
  EXPECT_EQ(min_links(SolverKind::kLS), 2);
  EXPECT_EQ(min_links(SolverKind::kLSE), 3);
}

/// The planar glue: the IkProblem of a planar workspace is its generalized
/// Jacobian and reaction map, and the planar call equals the shared call.
TEST(SharedSolver, PlanarProblemIsTheWorkspaceMapsAndThePlanarCallTheSharedOne) {
  std::mt19937 rng(1510);
  Fixture f = random_case(5, rng);
  IkProblem p;
  planar_ik_problem(f.ws, p);
  EXPECT_EQ(p.n, 5);
  EXPECT_EQ(dense(p.J), MatrixXd(f.ws.J_star));
  EXPECT_EQ(dense(p.R_moment), MatrixXd(f.ws.R_map.topRows(1)));
  EXPECT_EQ(dense(p.R_force), MatrixXd(f.ws.R_map.bottomRows(2)));
  EXPECT_EQ(p.r_moment[0], f.ws.r_bias[0]);
  EXPECT_EQ(p.r_force, f.ws.r_bias.tail<2>());
  EXPECT_EQ(p.b, f.ws.b_star);
  for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted}) {
    SolverOptions opt;
    opt.kind = kind;
    VecX lo = VecX::Constant(5, -0.2), hi = VecX::Constant(5, 0.2), q_planar;
    SolverReport rep;
    solve_ik(opt, f.ws, f.xdd, lo, hi, q_planar, rep, 0.3);
    IkVec q_shared;
    IkRowVec T(1);
    T << 0.3;
    solve_ik(opt, p, IkRowVec(f.xdd), IkVec(lo), IkVec(hi), q_shared, rep, &T);
    EXPECT_EQ(dense(q_shared), VectorXd(q_planar)) << to_string(kind);
  }
}

TEST(SolverEdges, CrossedLseiBoundsGiveNaNNeverUnsetMemory) {
  std::mt19937 rng(99);
  Fixture f = random_case(4, rng);
  SolverOptions opt;
  opt.kind = SolverKind::kLSEI;
  const int n = f.m.n();
  VecX lo = VecX::Constant(n, -10.0), hi = VecX::Constant(n, 10.0);
  lo[2] = 1.0;
  hi[2] = -1.0;  // crossed
  VecX qdd = VecX::Constant(n, 1.0);  // what the caller's vector held before
  SolverReport rep;
  ASSERT_EQ(solve_ik(opt, f.ws, f.xdd, lo, hi, qdd, rep), SolveStatus::kBoundsInconsistent);
  EXPECT_EQ(rep.infeasible_joint, 2);
  ASSERT_EQ(qdd.size(), n);
  for (int i = 0; i < n; ++i) EXPECT_TRUE(std::isnan(qdd[i])) << "qdd[" << i << "] = " << qdd[i];
}

}  // namespace
}  // namespace capture
