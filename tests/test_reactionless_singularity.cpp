// Reactionless motion near an algorithmic singularity, over whole runs: from
// seeded start postures of servicer_7dof near a singularity of R P (the
// reaction rows restricted to the task's null space), the LSE run's peak
// reaction (the zeroed rows, XYZ, on the controller's model) is at or below
// the LS run's from the same posture toward the same target, and its joint
// rates stay bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/spatial/jacobian.h"
#include "core/spatial/simulator.h"
#include "tests/heavy.h"
#include "urdf/urdf_loader.h"
#include "tests/shipped_robot.h"

namespace capture {
namespace {

using spatial::SpatialModel;
using spatial::SpatialScenario;
using spatial::Vector3d;

using test::load_robot;

/// sigma(R P) / |R| at rest at joint positions q (POSITION task, XYZ reaction rows).
double reaction_sigma_at(const SpatialModel& m, const Eigen::VectorXd& q, int ee, double* task_sigma = nullptr) {
  spatial::VecQ qq = spatial::VecQ::Zero(7 + m.n);
  qq[3] = 1.0;
  qq.tail(m.n) = q;
  const spatial::VecV v = spatial::VecV::Zero(6 + m.n);
  spatial::SpatialWorkspace ws(m);
  IkProblem p;
  spatial::EndEffectorState es;
  spatial::generalized_jacobian(m, qq, v, spatial::EndEffectorFrame{ee, Vector3d::Zero(), Eigen::Matrix3d::Identity()},
                                spatial::TaskKind::kPosition, spatial::ReactionAxes::kXYZ, 1.0, ws, p, es);
  SolverOptions o;
  o.kind = SolverKind::kLSE;
  IkRowVec xdd = IkRowVec::Zero(3);
  IkVec lo = IkVec::Constant(m.n, -1e300), hi = IkVec::Constant(m.n, 1e300), qdd;
  SolverReport rep;
  solve_ik(o, p, xdd, lo, hi, qdd, rep);
  if (task_sigma != nullptr) *task_sigma = rep.task_sigma;
  return rep.reaction_sigma_relative;
}

struct RunFigs {
  bool completed = false, captured = false, held = false;
  double max_T = 0, max_qd = 0, max_qdd = 0, min_sigma = 0;
  std::string failure;
};

/// servicer_7dof from joint positions q (at rest), FREE_SHAPE POSITION toward a target drifting from the
/// end-effector's start + offset; the scenario layer's URDF defaults for the reaction threshold.
SpatialScenario near_singular_capture(const SpatialModel& m, const Eigen::VectorXd& q, const Vector3d& offset,
                                      SolverKind kind) {
  SpatialScenario s;
  s.name = "near_singular";
  s.model = m;
  const int n = m.n;
  s.q0.setZero(7 + n);
  s.q0[3] = 1.0;
  s.q0.tail(n) = q;
  s.v0.setZero(6 + n);
  s.ee_frame = m.find_frame("gripper_tip");
  spatial::SpatialWorkspace ws(s.model);
  spatial::forward_kinematics(s.model, s.q0, s.v0, ws);
  const Vector3d ee0 = spatial::frame_point(s.model, ws, s.ee_frame, Vector3d::Zero()).position;
  s.method = spatial::SpatialMethod::kFreeShape;
  s.task = spatial::TaskKind::kPosition;
  s.reaction_axes = spatial::ReactionAxes::kXYZ;
  s.target.position0_world = ee0 + offset;
  s.target.velocity_world = Vector3d(-0.01, 0.005, 0.004);
  s.solver.kind = kind;
  s.solver.reaction_sigma_threshold = 0.01;
  s.solver.reaction_damping = 0.03;  // scenarios/spatial/servicer_7dof_*: the URDF robots' shipped setting
  s.solver.reaction_acceleration_ratio = 1.0;  // the scenario layer's URDF default
  s.limits.assign(n, JointLimits{});
  s.sim.duration = 6.0;  // capture at ~2.5 s and the 1 s hold
  s.sim.output_rate = 100.0;
  return s;
}

RunFigs run_figs(const SpatialScenario& sc) {
  spatial::SpatialSimulator sim(sc);
  spatial::SpatialSink sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  RunFigs f;
  f.completed = s.outcome == Outcome::kCompleted;
  f.captured = s.captured;
  f.held = s.held;
  f.max_T = s.max_abs_reaction_torque;
  f.max_qd = s.max_abs_dq.maxCoeff();
  f.max_qdd = s.max_abs_ddq.maxCoeff();
  f.min_sigma = s.min_reaction_sigma;
  f.failure = s.failure.data();
  return f;
}


/// Start postures of servicer_7dof (joint positions uniform within the URDF limits, clipped to +-3 rad) with
/// sigma(R P) / |R| below the URDF robots' damping threshold (0.01) and J* well conditioned (sigma > 0.1 m),
/// each with a target offset drawn from N(0, (0.1 m)^2) per axis; seeded.
struct Start {
  Eigen::VectorXd q;
  Vector3d offset;
  double sigma = 0.0;
};
std::vector<Start> near_singular_starts(const SpatialModel& m, int count, std::uint64_t seed) {
  const int ee = m.find_frame("gripper_tip");
  std::mt19937_64 rng(seed);
  std::vector<Start> out;
  while (static_cast<int>(out.size()) < count) {
    Eigen::VectorXd q(m.n);
    for (int j = 0; j < m.n; ++j) {
      std::uniform_real_distribution<double> u(std::max(m.limits[j + 1].lower, -3.0),
                                               std::min(m.limits[j + 1].upper, 3.0));
      q[j] = u(rng);
    }
    double task_sigma = 0.0;
    const double sigma = reaction_sigma_at(m, q, ee, &task_sigma);
    if (!(task_sigma > 0.1 && sigma < 0.01)) continue;
    std::normal_distribution<double> nd(0.0, 0.1);
    const Vector3d offset(nd(rng), nd(rng), nd(rng));
    out.push_back({q, offset, sigma});
  }
  return out;
}

}  // namespace

// From 24 seeded postures near the singularity: LSE's peak reaction (the three zeroed rows, over every
// integrator stage, on the controller's model: no plant) is at or below LS's from the same start toward the
// same target, and its peak joint rate within 4 times LS's (docs/solvers.md "Near an algorithmic
// singularity"). Without the bound (ratio 0, the solver as before) some of the same runs transfer more
// reaction than LS: the sample does exercise the failure.
TEST(ReactionlessSingularity, LsePeakReactionIsAtMostLsFromNearSingularStarts) {
  CAPTURE_RELEASE_STAGE_ONLY();
  const SpatialModel m = load_robot("servicer_7dof.urdf");
  const std::vector<Start> starts = near_singular_starts(m, 24, 1);
  int worse_unbounded = 0;
  double worst_rate_ratio = 0.0, worst_T_ratio = 0.0;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    const Start& st = starts[i];
    const RunFigs ls = run_figs(near_singular_capture(m, st.q, st.offset, SolverKind::kLS));
    const RunFigs lse = run_figs(near_singular_capture(m, st.q, st.offset, SolverKind::kLSE));
    SpatialScenario off = near_singular_capture(m, st.q, st.offset, SolverKind::kLSE);
    off.solver.reaction_acceleration_ratio = 0.0;
    const RunFigs before = run_figs(off);
    if (before.max_T > ls.max_T) ++worse_unbounded;
    std::printf("[ start %2zu ] sigma %.2e  LS |T| %7.3g N m |qd| %.3g rad/s  LSE |T| %7.3g |qd| %.3g  "
                "(unbounded: |T| %9.3g |qd| %.3g)\n",
                i, st.sigma, ls.max_T, ls.max_qd, lse.max_T, lse.max_qd, before.max_T, before.max_qd);
    ASSERT_TRUE(ls.completed) << ls.failure;
    ASSERT_TRUE(lse.completed) << lse.failure;
    EXPECT_TRUE(lse.captured) << "start " << i;
    EXPECT_LE(lse.max_T, ls.max_T) << "start " << i;
    EXPECT_LE(lse.max_qd, 4.0 * ls.max_qd) << "start " << i;
    worst_T_ratio = std::max(worst_T_ratio, lse.max_T / ls.max_T);
    worst_rate_ratio = std::max(worst_rate_ratio, lse.max_qd / ls.max_qd);
  }
  std::printf("[ summary ] LSE / LS: peak |T| at most %.3f, peak |qd| at most %.2f; unbounded LSE above LS in %d "
              "of %zu\n",
              worst_T_ratio, worst_rate_ratio, worse_unbounded, starts.size());
  EXPECT_GE(worse_unbounded, 1);
}

// Per step, the bounded step never has more reaction than LS's and no more than ratio |qdd_LS| of null-space
// acceleration, on the near-singular problems themselves (at rest and with joint rates).
TEST(ReactionlessSingularity, BoundedStepHasAtMostTheLsReactionAndTheRatio) {
  const SpatialModel m = load_robot("servicer_7dof.urdf");
  const int ee = m.find_frame("gripper_tip");
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd(0.0, 1.0);
  int bounded = 0;
  for (const Start& st : near_singular_starts(m, 40, 3)) {
    spatial::VecQ q = spatial::VecQ::Zero(7 + m.n);
    q[3] = 1.0;
    q.tail(m.n) = st.q;
    spatial::VecV v = spatial::VecV::Zero(6 + m.n);
    for (int j = 0; j < m.n; ++j) v[6 + j] = 0.3 * nd(rng);
    spatial::SpatialWorkspace ws(m);
    IkProblem p;
    spatial::EndEffectorState es;
    spatial::generalized_jacobian(m, q, v, spatial::EndEffectorFrame{ee, Vector3d::Zero(), Eigen::Matrix3d::Identity()},
                                  spatial::TaskKind::kPosition, spatial::ReactionAxes::kXYZ, 1.0, ws, p, es);
    IkRowVec xdd(3);
    xdd << nd(rng), nd(rng), nd(rng);
    const IkVec lo = IkVec::Constant(m.n, -kInf), hi = IkVec::Constant(m.n, kInf);
    for (double ratio : {0.25, 1.0, 3.0}) {
      SolverOptions o;
      o.reaction_sigma_threshold = 0.01;
      o.reaction_damping = 0.03;
      o.reaction_acceleration_ratio = ratio;
      IkVec q_ls, q_lse;
      SolverReport r_ls, r_lse;
      o.kind = SolverKind::kLS;
      solve_ik(o, p, xdd, lo, hi, q_ls, r_ls);
      o.kind = SolverKind::kLSE;
      solve_ik(o, p, xdd, lo, hi, q_lse, r_lse);
      const double T_ls = (p.R_moment * q_ls + p.r_moment).norm(), T_lse = (p.R_moment * q_lse + p.r_moment).norm();
      EXPECT_LE(T_lse, T_ls * (1.0 + 1e-12) + 1e-12);
      EXPECT_LE((q_lse - q_ls).norm(), ratio * q_ls.norm() * (1.0 + 1e-12));
      EXPECT_LE((p.J * q_lse - p.J * q_ls).norm(), 1e-9 * (1.0 + (p.J * q_ls).norm()));  // the task is kept
      if (r_lse.acceleration_bounded) ++bounded;
    }
  }
  EXPECT_GT(bounded, 0);
}

}  // namespace capture
