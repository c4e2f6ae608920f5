// The spatial Generalized Jacobian and reaction model (core/spatial/jacobian.h)
// against independent computations, on the shipped robots (robots/*.urdf)
// and on random trees, always with a moving base (momentum != 0):
// - J* qdd + b against the end-effector acceleration of the full
//   free-floating dynamics (inverse dynamics for qdd, then forward dynamics
//   of those torques: an nv x nv solve, not the base elimination);
// - the same against finite differences in time of the end-effector
//   velocity (independent classical kinematics) along an RK4 motion;
// - R qdd + r against base_reaction of the integrated accelerations;
// - orientation_error against closed-form rotations;
// - LSE through the shared solve_ik: zero reaction of the integrated motion
//   and the task met, wherever n >= k + r.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/spatial/jacobian.h"
#include "tests/spatial_random.h"
#include "tests/spatial_tree_util.h"
#include "urdf/urdf_loader.h"

namespace capture::spatial {
namespace {

using test::State;
constexpr double kPi = 3.14159265358979323846;
constexpr TaskKind kTasks[] = {TaskKind::kPosition, TaskKind::kPose, TaskKind::kPositionXY};
constexpr ReactionAxes kAxes[] = {ReactionAxes::kXYZ, ReactionAxes::kZ};

SpatialModel load_text(const std::string& text, const std::string& what) {
  SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  if (!urdf_io::load_urdf(text, m, errors)) {
    std::string all;
    for (const auto& e : errors) all += e.to_string() + "; ";
    ADD_FAILURE() << what << ": " << all;
  }
  return m;
}

SpatialModel load_robot(const std::string& file) {
  std::ifstream f(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + file);
  std::stringstream ss;
  ss << f.rdbuf();
  return load_text(ss.str(), file);
}

/// A robot and its end-effector.
struct Case {
  std::string label;
  SpatialModel m;
  EndEffectorFrame ee;
};

EndEffectorFrame ee_at(const SpatialModel& m, const std::string& link, const Vector3d& offset, const Matrix3d& R) {
  EndEffectorFrame e;
  e.frame = m.find_frame(link);
  EXPECT_GE(e.frame, 0) << link;
  e.offset = offset;
  e.rotation = R;
  return e;
}

/// Shipped robots (their tool frames, with an extra offset and rotation) and
/// random trees: direct SpatialModels (tests/spatial_tree_util.h, the tip
/// frame of the last body) and URDF trees with fixed joints
/// (tests/spatial_random.h, the last link, often a merged one).
std::vector<Case> cases() {
  std::vector<Case> c;
  const Vector3d off(0.05, -0.02, 0.1);
  const Matrix3d rot = Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  auto add = [&](std::string label, SpatialModel m, const std::string& link) {
    const EndEffectorFrame e = ee_at(m, link, off, rot);
    c.push_back(Case{std::move(label), std::move(m), e});
  };
  add("servicer_7dof", load_robot("servicer_7dof.urdf"), "gripper_tip");
  add("dual_arm_servicer_left", load_robot("dual_arm_servicer.urdf"), "left_tool_tip");
  add("dual_arm_servicer_right", load_robot("dual_arm_servicer.urdf"), "right_tool_tip");
  add("paper_planar", load_robot("paper_planar.urdf"), "end_effector");
  add("arm6_on_base", load_robot("arm6_on_base.urdf"), "tool0");
  std::mt19937 rng(1501);
  for (int n : {7, 12, 20}) {
    test::TreeOptions o;
    o.n = n;
    SpatialModel m = test::random_tree(o, rng);
    const std::string tip = m.frames.back().name;
    add("random_tree_" + std::to_string(n), std::move(m), tip);
  }
  for (std::uint32_t seed : {3u, 4u}) {
    SpatialModel m = load_text(capture::test::random_tree_urdf(seed, 10, 100.0), "random_tree_urdf");
    const std::string last = "link_" + std::to_string(m.frames.size() - 1);
    add("random_tree_urdf_" + std::to_string(seed), std::move(m), last);
  }
  return c;
}

const std::vector<Case>& all_cases() {
  static const std::vector<Case> c = cases();
  return c;
}

VecV random_vec(int n, std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> U(-scale, scale);
  VecV x(n);
  for (int i = 0; i < n; ++i) x[i] = U(rng);
  return x;
}

/// The end-effector by the tests' classical kinematics (no Plücker algebra):
/// [angular velocity; point velocity], point, orientation.
struct EeKin {
  Vector3d p, v, omega;
  Matrix3d R;
};
EeKin classical_ee(const SpatialModel& m, const EndEffectorFrame& e, const VecQ& q, const VecV& v) {
  const auto K = test::classical_kinematics(m, q, v);
  const Frame& F = m.frames[e.frame];
  const test::BodyKin& B = K[F.body];
  EeKin r;
  r.p = B.R * (F.X_body.R * e.offset + F.X_body.p) + B.p;
  r.v = B.v + B.omega.cross(r.p - B.p);
  r.omega = B.omega;
  r.R = B.R * F.X_body.R * e.rotation;
  return r;
}

/// [angular acceleration; point acceleration] of the end-effector for the
/// full accelerations vdot (nv), from the library's acceleration pass.
Vector6d ee_acceleration(const Case& c, const State& s, const VecV& vdot, SpatialWorkspace& ws) {
  const PointState ps = frame_point_acceleration(c.m, s.q, s.v, vdot, ws, c.ee.frame, c.ee.offset);
  Vector6d a;
  a.head<3>() = ws.a_body[c.m.frames[c.ee.frame].body].head<3>();  // spatial = classical angular acceleration
  a.tail<3>() = ps.acceleration;
  return a;
}

/// The free-floating accelerations for joint accelerations qdd, the long way:
/// the torques of inverse dynamics, then forward dynamics (nv x nv Cholesky).
VecV integrated_vdot(const SpatialModel& m, const State& s, const VecV& qdd, SpatialWorkspace& ws) {
  inverse_dynamics_free_floating(m, s.q, s.v, qdd, ws);
  const VecV tau = ws.tau;
  forward_dynamics(m, s.q, s.v, tau, ws);
  return ws.vdot;
}

/// The task rows of a [angular; point] 6-vector.
IkRowVec task_of(TaskKind t, const Vector6d& a6) {
  IkRowVec x(task_rows(t));
  if (t == TaskKind::kPositionXY) x = a6.segment<2>(3);
  if (t == TaskKind::kPosition) x = a6.tail<3>();
  if (t == TaskKind::kPose) x << a6.tail<3>(), a6.head<3>();
  return x;
}

IkVec as_ik(const VecV& x) { return IkVec(x); }

// (1) xdd = J* qdd + b equals the end-effector acceleration of the full
// dynamics for random qdd, every task and reaction choice, and the
// end-effector state equals the classical kinematics.
TEST(GeneralizedJacobian, MatchesFreeFloatingAcceleration) {
  std::mt19937 rng(15);
  for (const Case& c : all_cases()) {
    SCOPED_TRACE(c.label);
    SpatialWorkspace ws(c.m), ws2(c.m);
    for (int trial = 0; trial < 5; ++trial) {
      const State s = test::random_state(c.m, rng);
      EXPECT_GT(momentum(c.m, s.q, s.v, ws2).linear.norm(), 0.0);
      const VecV qdd = random_vec(c.m.n, rng, 2.0);
      const VecV vdot = integrated_vdot(c.m, s, qdd, ws2);
      ASSERT_LT((vdot.tail(c.m.n) - qdd).norm(), 1e-9 * (1 + qdd.norm()));
      const Vector6d a6 = ee_acceleration(c, s, vdot, ws2);
      const EeKin K = classical_ee(c.m, c.ee, s.q, s.v);
      for (TaskKind t : kTasks)
        for (ReactionAxes ax : kAxes) {
          IkProblem p;
          EndEffectorState ee;
          generalized_jacobian(c.m, s.q, s.v, c.ee, t, ax, 1.0, ws, p, ee);
          ASSERT_EQ(p.n, c.m.n);
          ASSERT_EQ(p.k(), task_rows(t));
          ASSERT_EQ(p.r(), reaction_rows(ax));
          const IkRowVec x = p.J * as_ik(qdd) + p.b;
          const IkRowVec want = task_of(t, a6);
          const double scale = p.J.norm() * qdd.norm() + p.b.norm() + want.norm();
          EXPECT_LT((x - want).norm(), 1e-10 * scale) << to_string(t) << " " << to_string(ax);
          const double ps = 1 + K.p.norm(), vs = 1 + K.v.norm() + K.omega.norm();
          EXPECT_LT((ee.position - K.p).norm(), 1e-12 * ps);
          EXPECT_LT((ee.velocity - K.v).norm(), 1e-12 * vs);
          EXPECT_LT((ee.omega - K.omega).norm(), 1e-12 * vs);
          EXPECT_LT((ee.orientation.toRotationMatrix() - K.R).norm(), 1e-12);
          EXPECT_NEAR(ee.orientation.norm(), 1.0, 1e-15);
        }
    }
  }
}

// A 64-joint tree (IkMat's full width): the same identity.
TEST(GeneralizedJacobian, SixtyFourJoints) {
  std::mt19937 rng(64);
  test::TreeOptions o;
  o.n = 64;
  const SpatialModel m = test::random_tree(o, rng);
  Case c{"random_tree_64", m, EndEffectorFrame{}};
  c.ee.frame = static_cast<int>(m.frames.size()) - 1;
  SpatialWorkspace ws(m), ws2(m);
  const State s = test::random_state(m, rng, 0.3);
  const VecV qdd = random_vec(m.n, rng, 1.0);
  const Vector6d a6 = ee_acceleration(c, s, integrated_vdot(m, s, qdd, ws2), ws2);
  IkProblem p;
  EndEffectorState ee;
  generalized_jacobian(m, s.q, s.v, c.ee, TaskKind::kPose, ReactionAxes::kXYZ, 1.0, ws, p, ee);
  const IkRowVec x = p.J * as_ik(qdd) + p.b;
  const IkRowVec want = task_of(TaskKind::kPose, a6);
  EXPECT_LT((x - want).norm(), 1e-10 * (p.J.norm() * qdd.norm() + p.b.norm() + want.norm()));
}

// (2) Finite differences in time: the end-effector's velocity (classical
// kinematics) along the free-floating motion under the torques that give qdd
// (RK4 steps of +-h from the state), central difference / 2h, against
// J* qdd + b. The central difference errs by h^2/6 |d^3 x/dt^3|; the error
// must fall 4x when h halves (it does, to 3 digits, on every case here).
TEST(GeneralizedJacobian, MatchesFiniteDifferencesInTime) {
  std::mt19937 rng(16);
  for (const Case& c : all_cases()) {
    SCOPED_TRACE(c.label);
    SpatialWorkspace ws(c.m), ws2(c.m);
    for (int trial = 0; trial < 3; ++trial) {
      const State s = test::random_state(c.m, rng);
      const VecV qdd = random_vec(c.m.n, rng, 2.0);
      inverse_dynamics_free_floating(c.m, s.q, s.v, qdd, ws2);
      const VecV tau = ws2.tau;
      IkProblem p;
      EndEffectorState ee;
      generalized_jacobian(c.m, s.q, s.v, c.ee, TaskKind::kPose, ReactionAxes::kXYZ, 1.0, ws, p, ee);
      const IkRowVec x = p.J * as_ik(qdd) + p.b;  // [a_point; alpha]
      auto fd_error = [&](double h) {
        State sp = s, sm = s;
        test::rk4_step(c.m, ws2, tau, h, sp);
        test::rk4_step(c.m, ws2, tau, -h, sm);
        const EeKin Kp = classical_ee(c.m, c.ee, sp.q, sp.v), Km = classical_ee(c.m, c.ee, sm.q, sm.v);
        IkRowVec fd(6);
        fd << (Kp.v - Km.v) / (2 * h), (Kp.omega - Km.omega) / (2 * h);
        return (fd - x).norm();
      };
      const double scale = 1 + x.norm();
      const double e1 = fd_error(2e-4), e2 = fd_error(1e-4);
      EXPECT_LT(e2, 1e-6 * scale);
      if (e1 > 1e-9 * scale) {
        EXPECT_NEAR(e1 / e2, 4.0, 0.5) << "h^2 order: " << e1 << " -> " << e2;
      }
    }
  }
}

// (3) The reaction rows equal base_reaction of the integrated accelerations;
// Z is the z row of XYZ; the task rows are consistent between tasks; the row
// scale follows length_scale on rotation rows only, and J*, b do not.
TEST(GeneralizedJacobian, ReactionMatchesBaseReaction) {
  std::mt19937 rng(17);
  for (const Case& c : all_cases()) {
    SCOPED_TRACE(c.label);
    SpatialWorkspace ws(c.m), ws2(c.m);
    for (int trial = 0; trial < 5; ++trial) {
      const State s = test::random_state(c.m, rng);
      const VecV qdd = random_vec(c.m.n, rng, 2.0);
      const Wrench W = base_reaction(c.m, s.q, s.v, integrated_vdot(c.m, s, qdd, ws2));
      IkProblem pxyz, pz, ppos, pxy, ppose;
      EndEffectorState ee;
      generalized_jacobian(c.m, s.q, s.v, c.ee, TaskKind::kPosition, ReactionAxes::kXYZ, 1.0, ws, pxyz, ee);
      generalized_jacobian(c.m, s.q, s.v, c.ee, TaskKind::kPosition, ReactionAxes::kZ, 1.0, ws, pz, ee);
      generalized_jacobian(c.m, s.q, s.v, c.ee, TaskKind::kPositionXY, ReactionAxes::kXYZ, 1.0, ws, pxy, ee);
      generalized_jacobian(c.m, s.q, s.v, c.ee, TaskKind::kPose, ReactionAxes::kZ, 2.5, ws, ppose, ee);
      const IkVec x = as_ik(qdd);
      const IkRowVec T = pxyz.R_moment * x + pxyz.r_moment;
      const IkRowVec F = pxyz.R_force * x + pxyz.r_force;
      const double Ts = pxyz.R_moment.norm() * x.norm() + pxyz.r_moment.norm() + W.moment.norm();
      const double Fs = pxyz.R_force.norm() * x.norm() + pxyz.r_force.norm() + W.force.norm();
      EXPECT_LT((T - IkRowVec(W.moment)).norm(), 1e-10 * Ts);
      EXPECT_LT((F - IkRowVec(W.force)).norm(), 1e-10 * Fs);
      // Z: the z row of XYZ (evaluated separately: round-off apart)
      ASSERT_EQ(pz.r(), 1);
      EXPECT_LT((pz.R_moment.row(0) - pxyz.R_moment.row(2)).norm(), 1e-14 * pxyz.R_moment.norm());
      EXPECT_NEAR(pz.r_moment[0], pxyz.r_moment[2], 1e-14 * (pxyz.r_moment.norm() + pxyz.R_moment.norm()));
      EXPECT_NEAR((pz.R_moment * x + pz.r_moment)[0], W.moment.z(), 1e-10 * Ts);
      // force rows do not depend on the axes, task rows neither
      EXPECT_EQ(pz.R_force, pxyz.R_force);
      EXPECT_EQ(pz.r_force, pxyz.r_force);
      EXPECT_EQ(pz.J, pxyz.J);
      EXPECT_EQ(pz.b, pxyz.b);
      // POSITION_XY = the first two POSITION rows; POSE = [POSITION; rotation]
      EXPECT_EQ(pxy.J, pxyz.J.topRows(2));
      EXPECT_EQ(pxy.b, pxyz.b.head(2));
      EXPECT_EQ(IkMat(ppose.J.topRows(3)), pxyz.J);
      EXPECT_EQ(IkRowVec(ppose.b.head(3)), pxyz.b);
      // row scale: 1 on position rows, length_scale on rotation rows
      EXPECT_EQ(pxyz.task_row_scale, IkRowVec::Ones(3));
      EXPECT_EQ(pxy.task_row_scale, IkRowVec::Ones(2));
      IkRowVec want_scale(6);
      want_scale << 1, 1, 1, 2.5, 2.5, 2.5;
      EXPECT_EQ(ppose.task_row_scale, want_scale);
    }
  }
}

// (5) LSE through the shared solver (core/solvers.h) wherever n >= k + r:
// the reaction moment of the integrated motion (inverse dynamics for the
// solver's qdd, forward dynamics of those torques, base_reaction) vanishes on
// the selected axes, and the end-effector meets xdd_des.
TEST(GeneralizedJacobian, LseIsReactionlessAndMeetsTheTask) {
  struct Setup {
    std::string label;
    TaskKind task;
    ReactionAxes axes;
  };
  const Setup setups[] = {
      {"servicer_7dof", TaskKind::kPosition, ReactionAxes::kXYZ},            // 3 + 3 <= 7
      {"servicer_7dof", TaskKind::kPosition, ReactionAxes::kZ},              // 3 + 1 <= 7
      {"dual_arm_servicer_left", TaskKind::kPose, ReactionAxes::kXYZ},       // 6 + 3 <= 14
      {"dual_arm_servicer_right", TaskKind::kPose, ReactionAxes::kXYZ},
      {"paper_planar", TaskKind::kPositionXY, ReactionAxes::kZ},             // 2 + 1 <= 3
      // arm6_on_base POSITION + XYZ (3 + 3 = 6) keeps its rank but is ill
      // conditioned on every draw (sigma(R P) / |R| ~ 1.5e-6..1e-3).
      {"arm6_on_base", TaskKind::kPosition, ReactionAxes::kXYZ},             // 3 + 3 <= 6
      {"arm6_on_base", TaskKind::kPosition, ReactionAxes::kZ},               // 3 + 1 <= 6
      {"random_tree_7", TaskKind::kPosition, ReactionAxes::kXYZ},            // 3 + 3 <= 7
      {"random_tree_12", TaskKind::kPose, ReactionAxes::kXYZ},               // 6 + 3 <= 12
      {"random_tree_20", TaskKind::kPose, ReactionAxes::kXYZ},
      {"random_tree_urdf_3", TaskKind::kPosition, ReactionAxes::kXYZ},       // 3 + 3 <= 10
      {"random_tree_urdf_4", TaskKind::kPositionXY, ReactionAxes::kXYZ},     // 2 + 3 <= 10
  };
  std::mt19937 rng(19);
  for (const Setup& su : setups) {
    const Case* cp = nullptr;
    for (const Case& c : all_cases())
      if (c.label == su.label) cp = &c;
    ASSERT_NE(cp, nullptr) << su.label;
    const Case& c = *cp;
    SCOPED_TRACE(su.label + " " + to_string(su.task) + " " + to_string(su.axes));
    ASSERT_GE(c.m.n, min_joints(SolverKind::kLSE, task_rows(su.task), reaction_rows(su.axes)));
    SpatialWorkspace ws(c.m), ws2(c.m);
    // The exact solution wherever the rank holds, read as: J* well
    // conditioned (sigma >= 1e-3 m) and sigma(R P) / |R| >= 1e-8 (below that a
    // lost rank is no longer told from round-off); the solver damps below and
    // reports it, those draws are skipped. arm6_on_base has n = k + r exactly
    // and sigma(R P) / |R| ~ 1.5e-6..1e-3, the servicer ~8e-4..0.9. The
    // reaction step solves (R N) z = -(R q0 + r) on an orthonormal basis N of
    // null(J) by an SVD, so the conditioning enters |T| once (~1e-16 |R| /
    // sigma relative; the eigenpairs of (R P)(R P)^T gave ~1e-7 N m here).
    SolverOptions opt;
    opt.kind = SolverKind::kLSE;
    opt.task_sigma_threshold = 1e-3;
    opt.task_damping = 1e-3;
    opt.reaction_sigma_threshold = 1e-8;
    opt.reaction_damping = 1e-8;
    const IkVec lo = IkVec::Constant(c.m.n, -kInf), hi = IkVec::Constant(c.m.n, kInf);
    int solved = 0;
    const int trials = std::getenv("JAC_TRIALS") ? std::atoi(std::getenv("JAC_TRIALS")) : 10;  // more: a wider sample
    double worst_abs = 0, worst_rel = 0, worst_abs_fast = 0, worst_task = 0, min_sigma_rel = kInf;
    // Two regimes: a capture-like state (base and joint rates up to 0.1
    // rad/s, the shipped arms' limits are 0.2-0.3; xdd_des up to 0.1), where
    // |T| <= 1e-10 N m absolutely on every draw, and a violent one (rates up
    // to 1 rad/s on every axis, xdd_des up to 1, |qdd| up to ~230 rad/s^2).
    // In both, relative to the size of the terms that cancel in it, T_scale =
    // |R| |qdd| + |r|, to 5e-11. Over JAC_TRIALS=300 (600 draws per setup) the
    // worst are 8.5e-11 N m (slow, paper_planar) and 1.3e-11 relative (the
    // one-row closed form kept for Z, bit-identical to the planar engine; the
    // SVD step for XYZ ~1e-15), and the violent regime reaches 9e-10 N m
    // absolutely, which is why it is bound relatively only.
    for (const double vscale : {0.1, 1.0})
      for (int trial = 0; trial < trials; ++trial) {
        const State s = test::random_state(c.m, rng, vscale);
        IkProblem p;
        EndEffectorState ee;
        generalized_jacobian(c.m, s.q, s.v, c.ee, su.task, su.axes, 1.0, ws, p, ee);
        std::uniform_real_distribution<double> U(-vscale, vscale);
        IkRowVec xdd_des(p.k());
        for (int i = 0; i < p.k(); ++i) xdd_des[i] = U(rng);
        IkVec qdd;
        SolverReport rep;
        ASSERT_EQ(solve_ik(opt, p, xdd_des, lo, hi, qdd, rep), SolveStatus::kOk);
        ASSERT_EQ(qdd.size(), c.m.n);
        if (rep.task_damped || rep.reaction_damped) continue;  // the rank condition fails here
        ++solved;
        const VecV vdot = integrated_vdot(c.m, s, VecV(qdd), ws2);
        const Wrench W = base_reaction(c.m, s.q, s.v, vdot);
        const double T = su.axes == ReactionAxes::kXYZ ? W.moment.norm() : std::abs(W.moment.z());
        const double T_scale = p.R_moment.norm() * qdd.norm() + p.r_moment.norm();
        if (vscale < 0.5) EXPECT_LE(T, 1e-10) << "trial " << trial << " |qdd| " << qdd.norm();
        if (vscale < 0.5) worst_abs = std::max(worst_abs, T);
        EXPECT_LE(T, 5e-11 * T_scale) << "trial " << trial << " |qdd| " << qdd.norm();
        worst_rel = std::max(worst_rel, T / T_scale);
        if (vscale > 0.5) worst_abs_fast = std::max(worst_abs_fast, T);
        min_sigma_rel = std::min(min_sigma_rel, rep.reaction_sigma_relative);
        // the task, from the model and from the integrated accelerations
        const double scale = p.J.norm() * qdd.norm() + p.b.norm() + xdd_des.norm();
        const double task_rel = (p.J * qdd + p.b - xdd_des).norm() / scale;
        worst_task = std::max(worst_task, task_rel);
        // the one-row closed form (Z) up to 2.8e-11 over 600 draws (paper_planar), the QR route ~4e-16
        EXPECT_LT(task_rel, su.axes == ReactionAxes::kZ ? 1e-10 : 1e-13);
        EXPECT_LT((task_of(su.task, ee_acceleration(c, s, vdot, ws2)) - xdd_des).norm(), 1e-10 * scale);
      }
    if (std::getenv("JAC_VERBOSE"))
      std::printf("%-24s %-11s %-3s n=%2d undamped %2d/%d  max|T| (slow) %.2g N m  max|T|/(|R||qdd|+|r|) %.2g  max|T| (fast) %.2g N m  min sigma(RP)/|R| %.2g  task %.2g\n",
                  su.label.c_str(), to_string(su.task), to_string(su.axes), c.m.n, solved, 2 * trials, worst_abs,
                  worst_rel, worst_abs_fast, min_sigma_rel, worst_task);
    EXPECT_GE(solved, trials) << "too many damped solves (rank lost)";
  }
}

// (4) orientation_error = 2 Log(q_ee q_goal^-1), world frame, shortest way.
TEST(OrientationError, ClosedFormRotations) {
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Quaterniond goal(test::random_rotation(rng));
    const Vector3d axis = test::random_unit(rng);
    // exp(w h) q_goal for small and large angles below pi: the error is w h
    for (double angle : {1e-12, 1e-9, 1e-6, 1e-3, 0.1, 1.0, 2.0, 3.0, kPi - 1e-6}) {
      const Quaterniond qe = Quaterniond(Eigen::AngleAxisd(angle, axis)) * goal;
      const Vector3d e = orientation_error(qe, goal);
      EXPECT_LT((e - angle * axis).norm(), 1e-12 * (1 + angle)) << angle;
      // q and -q: the same rotation, the same error (either argument)
      const Quaterniond nqe(-qe.w(), -qe.x(), -qe.y(), -qe.z());
      const Quaterniond ngoal(-goal.w(), -goal.x(), -goal.y(), -goal.z());
      EXPECT_LT((orientation_error(nqe, goal) - e).norm(), 1e-15 * (1 + angle));
      EXPECT_LT((orientation_error(qe, ngoal) - e).norm(), 1e-15 * (1 + angle));
      EXPECT_LT((orientation_error(nqe, ngoal) - e).norm(), 1e-15 * (1 + angle));
      // error in the world frame: q_goal exp(y) has error R_goal y
      const Quaterniond qb = goal * Quaterniond(Eigen::AngleAxisd(angle, axis));
      EXPECT_LT((orientation_error(qb, goal) - goal.toRotationMatrix() * (angle * axis)).norm(),
                1e-12 * (1 + angle));
    }
    // beyond pi the shortest way is the other one: angle - 2 pi
    const double big = kPi + 1.0 + 0.5 * U(rng);
    const Quaterniond qe = Quaterniond(Eigen::AngleAxisd(big, axis)) * goal;
    EXPECT_LT((orientation_error(qe, goal) - (big - 2 * kPi) * axis).norm(), 1e-12);
    // the antipode: |e| = pi about the axis (either sign)
    const Quaterniond qa = Quaterniond(Eigen::AngleAxisd(kPi, axis)) * goal;
    const Vector3d ea = orientation_error(qa, goal);
    EXPECT_NEAR(ea.norm(), kPi, 1e-12);
    EXPECT_NEAR(std::abs(ea.normalized().dot(axis)), 1.0, 1e-12);
    // identical rotations: zero
    EXPECT_EQ(orientation_error(goal, goal).norm(), 0.0);
  }
  // Known cases: 90 deg about z; 270 deg about z is -90; 180 deg about x.
  const Quaterniond I = Quaterniond::Identity();
  const Quaterniond z90(std::cos(kPi / 4), 0, 0, std::sin(kPi / 4));
  EXPECT_LT((orientation_error(z90, I) - Vector3d(0, 0, kPi / 2)).norm(), 1e-15);
  EXPECT_LT((orientation_error(I, z90) - Vector3d(0, 0, -kPi / 2)).norm(), 1e-15);
  const Quaterniond z270(std::cos(3 * kPi / 4), 0, 0, std::sin(3 * kPi / 4));
  EXPECT_LT((orientation_error(z270, I) - Vector3d(0, 0, -kPi / 2)).norm(), 1e-15);
  const Quaterniond x180(0, 1, 0, 0);
  EXPECT_LT((orientation_error(x180, I) - Vector3d(kPi, 0, 0)).norm(), 1e-15);
  // A common scale of the inputs does not change the rotation's error.
  const Quaterniond z90x2(2 * z90.w(), 0, 0, 2 * z90.z());
  EXPECT_LT((orientation_error(z90x2, I) - Vector3d(0, 0, kPi / 2)).norm(), 1e-15);
  // The error is the rotation vector of the integrated motion: rotating at
  // omega for t from q_goal gives e = omega t (world).
  const Vector3d w(0.3, -0.2, 0.5);
  const double t = 2.0;
  const Quaterniond qt = Quaterniond(Eigen::AngleAxisd(w.norm() * t, w.normalized())) * z90;
  EXPECT_LT((orientation_error(qt, z90) - w * t).norm(), 1e-14);
}

}  // namespace
}  // namespace capture::spatial
