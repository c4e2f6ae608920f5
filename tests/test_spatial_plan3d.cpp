// The 3D parametric plan and the free-floating reach shell (core/spatial/plan3d.h)
// against independent computations:
// - the plan: tangency, speed and position at capture against the target's
//   closed form; the arc in the plane of the target line and the start, on the
//   start's side; the derivatives of evaluate against finite differences of
//   its position and orientation; the planar embedding against the 2D planner;
// - the shell: r_ee - C of the full dynamics (frame_point, system_com) against
//   the sum of the body vectors and against the radii, on the shipped robots
//   and on random revolute trees; the planar robot against reach.h.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>
#include <random>
#include <sstream>
#include <string>

#include "core/planar/model.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/reach.h"
#include "tests/spatial_tree_util.h"
#include "urdf/urdf_loader.h"

#include "counting_new.h"  // the allocation check of evaluate and plan_capture_3d
#include "tests/shipped_robot.h"

namespace capture::spatial {
namespace {

using capture::test::load_robot;

EndEffectorFrame ee_at(const SpatialModel& m, const std::string& link, const Vector3d& offset = Vector3d::Zero()) {
  EndEffectorFrame e;
  e.frame = m.find_frame(link);
  EXPECT_GE(e.frame, 0) << link;
  e.offset = offset;
  return e;
}

/// A shell that never limits (the plan tests are about the geometry).
ReachShell huge_shell() {
  ReachShell s;
  s.r_max = 1e9;
  return s;
}

/// A moving, non-tumbling target with a grasp offset and grasp frame.
SpatialTarget drifting_target() {
  SpatialTarget T;
  T.position0_world = Vector3d(0.4, -0.3, 1.2);
  T.velocity_world = Vector3d(0.03, 0.02, -0.015);
  T.orientation0 = Quaterniond(Eigen::AngleAxisd(0.8, Vector3d(1, -2, 0.5).normalized()));
  T.grasp_position_body = Vector3d(0.05, 0.1, -0.02);
  T.grasp_orientation_body = Quaterniond(Eigen::AngleAxisd(0.4, Vector3d(0, 1, 1).normalized()));
  return T;
}

/// Rotation vector of q_b q_a^-1 (world), the shortest way.
Vector3d rotvec(const Quaterniond& qb, const Quaterniond& qa) {
  Eigen::AngleAxisd aa(qb * qa.conjugate());
  if (aa.angle() > M_PI) aa.angle() -= 2 * M_PI;
  return aa.angle() * aa.axis();
}

TEST(Plan3d, TangencySpeedPlaneAndDerivatives) {
  const SpatialTarget T = drifting_target();
  const double t0 = 0.5;
  const Vector3d x0(0.9, 0.3, 1.0);
  const Quaterniond q0(Eigen::AngleAxisd(-1.1, Vector3d(0.3, 0.2, 1).normalized()));
  CapturePlan3 plan;
  const PlanOutcome po = plan_capture_3d(T, x0, q0, true, t0, huge_shell(), Quaterniond::Identity(), Vector3d::Zero(),
                                         Vector3d::Zero(), Vector3d::Zero(), plan);
  ASSERT_EQ(po.error, PlanError::kNone) << po.reason.data();
  const double tc = plan.arc.t_capture, ts = plan.arc.t_start;
  ASSERT_GT(tc, ts);
  ASSERT_GE(ts, t0);

  // Capture: the grasp point, its velocity (direction and magnitude), the goal orientation.
  const GraspState g = T.grasp(tc);
  const PathSample3 at_c = evaluate(plan, T, tc);
  EXPECT_LT((at_c.x - g.position).norm(), 1e-9);
  EXPECT_LT((at_c.v - g.velocity).norm(), 1e-9);
  EXPECT_LT(rotvec(at_c.q, g.orientation).norm(), 1e-9);
  // The shortest way: the angle is the distance of the two rotations, 2 acos |<q_goal, q_start>|.
  EXPECT_NEAR(plan.angle, 2.0 * std::acos(std::min(1.0, std::abs(g.orientation.dot(q0)))), 1e-9);
  EXPECT_LE(plan.angle, M_PI);
  // Start: x0 at rest, q0.
  for (double t : {t0 - 0.2, t0, ts}) {
    const PathSample3 p = evaluate(plan, T, t);
    EXPECT_LT((p.x - x0).norm(), 1e-12) << t;
    EXPECT_LT(p.v.norm(), 1e-12) << t;
    EXPECT_LT(rotvec(p.q, q0).norm(), 1e-12) << t;
  }

  // The plane of the target line and the start: normal N, the start's side.
  const Vector3d c0 = T.grasp(t0).position;
  const Vector3d u = T.velocity_world.normalized();
  const Vector3d N = u.cross(x0 - c0).normalized();
  const Vector3d side = N.cross(u);  // in the plane, normal to the line
  const double side_x0 = (x0 - c0).dot(side);
  ASSERT_GT(side_x0, 0.0);
  for (int k = 0; k <= 100; ++k) {
    const double t = ts + (tc - ts) * k / 100.0;
    const PathSample3 p = evaluate(plan, T, t);
    EXPECT_LT(std::abs((p.x - c0).dot(N)), 1e-12) << t;
    EXPECT_GE((p.x - c0).dot(side), -1e-12) << t;
    EXPECT_LT(std::abs(p.v.dot(N)) + std::abs(p.a.dot(N)), 1e-12) << t;
  }

  // Derivatives against central differences of the position and the orientation.
  const double h = 1e-5;
  for (int k = 1; k < 20; ++k) {
    const double t = ts + (tc - ts) * k / 20.0;
    const PathSample3 p = evaluate(plan, T, t), pp = evaluate(plan, T, t + h), pm = evaluate(plan, T, t - h);
    EXPECT_LT((p.v - (pp.x - pm.x) / (2 * h)).norm(), 1e-8) << t;
    EXPECT_LT((p.a - (pp.v - pm.v) / (2 * h)).norm(), 1e-8) << t;
    EXPECT_LT((p.omega - rotvec(pp.q, pm.q) / (2 * h)).norm(), 1e-8) << t;
    EXPECT_LT((p.alpha - (pp.omega - pm.omega) / (2 * h)).norm(), 1e-8) << t;
    EXPECT_NEAR(p.q.norm(), 1.0, 1e-14);
  }
  // At capture the orientation reference arrives at rest (lambda = 1 - (1 - s/L)^3): omega and alpha
  // vanish, matching the goal's state, and they are continuous into the hold (central difference there).
  const PathSample3 at_end = evaluate(plan, T, tc);
  EXPECT_LT(at_end.omega.norm(), 1e-12);
  EXPECT_LT(at_end.alpha.norm(), 1e-9);
  {
    const PathSample3 pm = evaluate(plan, T, tc - 1e-4);
    EXPECT_LT(pm.omega.norm(), 1e-6);  // O(h^2) near the end
    EXPECT_GT(evaluate(plan, T, 0.5 * (ts + tc)).omega.norm(), 1e-3);  // it does turn in between
  }
  // After capture: the grasp point's motion, the goal at rest.
  const PathSample3 after = evaluate(plan, T, tc + 1.5);
  EXPECT_LT((after.x - T.grasp(tc + 1.5).position).norm(), 1e-12);
  EXPECT_LT((after.v - T.velocity_world).norm(), 1e-12);
  EXPECT_LT(rotvec(after.q, g.orientation).norm(), 1e-12);
  EXPECT_EQ(after.omega.norm(), 0.0);

  // Neither the plan nor the reference allocates.
  CapturePlan3 again;
  g_allocs = 0;
  g_counting = true;
  double sum = 0.0;
  for (int k = 0; k <= 200; ++k) sum += evaluate(plan, T, t0 + (tc + 1.0 - t0) * k / 200.0).x.sum();
  const PlanOutcome po2 = plan_capture_3d(T, x0, q0, true, t0, huge_shell(), Quaterniond::Identity(), Vector3d::Zero(),
                                          Vector3d::Zero(), Vector3d::Zero(), again);
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(po2.error, PlanError::kNone);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(Plan3d, PlanarEmbeddingIsThePlanarArc) {
  const double z = 0.7;
  // Two starts: one with a start delay (a short arc for the time), one without.
  int delayed = 0;
  for (const Vector2d& x0 : {Vector2d(1.5, 0.2), Vector2d(0.0, 0.6)}) {
    TargetMotion line;
    line.position0_world = Vector2d(0.3, -0.4);
    line.heading = 0.6;
    line.speed = 0.04;
    SpatialTarget T;
    T.position0_world = Vector3d(line.position0_world.x(), line.position0_world.y(), z);
    T.velocity_world << line.velocity(), 0.0;
    const double t0 = 0.25;
    VirtualWorkspace vw;
    vw.r_max = kInf;
    BaseAnglePrediction base;
    base.t0 = t0;
    HalfCirclePlan flat;
    ASSERT_EQ(plan_capture_arc(line, x0, t0, vw, Vector2d::Zero(), Vector2d::Zero(), base, 0.0, flat).error,
              PlanError::kNone);
    CapturePlan3 plan;
    ASSERT_EQ(plan_capture_3d(T, Vector3d(x0.x(), x0.y(), z), Quaterniond::Identity(), false, t0, huge_shell(),
                              Quaterniond::Identity(), Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero(), plan)
                  .error,
              PlanError::kNone);
    EXPECT_NEAR(plan.arc.radius, flat.radius, 1e-12);
    EXPECT_NEAR(plan.arc.length, flat.length, 1e-12);
    EXPECT_NEAR(plan.arc.t_capture, flat.t_capture, 1e-12);
    EXPECT_NEAR(plan.arc.t_start, flat.t_start, 1e-12);
    delayed += flat.delay > 0.0 ? 1 : 0;
    for (int k = 0; k <= 50; ++k) {
      const double t = t0 + (flat.t_capture - t0) * k / 50.0;
      const PathSample a = evaluate(flat, t);
      const PathSample3 b = evaluate(plan, T, t);
      EXPECT_LT((b.x.head<2>() - a.x).norm(), 1e-12) << t;
      EXPECT_LT((b.v.head<2>() - a.v).norm() + (b.a.head<2>() - a.a).norm(), 1e-12) << t;
      EXPECT_NEAR(b.x.z(), z, 1e-12);
      EXPECT_LT(std::abs(b.v.z()) + std::abs(b.a.z()), 1e-14);
    }
  }
  EXPECT_EQ(delayed, 1);
}

/// r_ee - C by the dynamics (frame_point, system_com) at configuration q.
Vector3d ee_from_com(const SpatialModel& m, const EndEffectorFrame& ee, const VecQ& q, SpatialWorkspace& ws) {
  forward_kinematics(m, q, ws);
  const Vector3d r = frame_point(m, ws, ee.frame, ee.offset).position;
  return r - system_com(m, q, ws);
}

struct ShellCase {
  std::string label;
  SpatialModel m;
  EndEffectorFrame ee;
};

std::vector<ShellCase> shell_cases() {
  std::vector<ShellCase> c;
  const Vector3d off(0.03, -0.05, 0.08);
  SpatialModel s7 = load_robot("servicer_7dof.urdf");
  EndEffectorFrame e7 = ee_at(s7, "gripper_tip", off);
  c.push_back({"servicer_7dof", std::move(s7), e7});
  for (const char* tip : {"left_tool_tip", "right_tool_tip"}) {
    SpatialModel d = load_robot("dual_arm_servicer.urdf");
    EndEffectorFrame e = ee_at(d, tip, off);
    c.push_back({std::string("dual_arm_servicer ") + tip, std::move(d), e});
  }
  std::mt19937 rng(1601);
  for (int n : {6, 12}) {  // branching revolute trees, the end-effector on a middle body
    test::TreeOptions o;
    o.n = n;
    o.prismatic = 0.0;
    o.chain_bias = 0.5;
    SpatialModel m = test::random_tree(o, rng);
    EndEffectorFrame e;
    e.frame = 2 * (n / 2) + 1;  // body n/2's "_tip" frame
    e.offset = off;
    c.push_back({"random_tree_" + std::to_string(n), std::move(m), e});
  }
  return c;
}

TEST(ReachShell3d, SumOfBodyVectorsAndRadii) {
  std::mt19937 rng(1602);
  std::uniform_real_distribution<double> U(-M_PI, M_PI);
  for (const ShellCase& c : shell_cases()) {
    const SpatialModel& m = c.m;
    ReachShell shell;
    std::array<char, 200> why{};
    ASSERT_TRUE(free_floating_shell(m, c.ee, shell, why)) << c.label << ": " << why.data();
    ASSERT_EQ(shell.bodies, m.n + 1);
    ASSERT_GT(shell.r_max, 0.0);
    SpatialWorkspace ws(m);
    double r_lo = kInf, r_hi = 0.0;
    for (int trial = 0; trial < 40; ++trial) {
      VecQ q = test::random_state(m, rng).q;  // random base pose
      for (int i = 1; i <= m.n; ++i) q[6 + i] = U(rng);
      // The sum: r_ee - C = sum_b R_b w_b exactly.
      const Vector3d d = ee_from_com(m, c.ee, q, ws);
      forward_kinematics(m, q, ws);
      Vector3d sum = Vector3d::Zero();
      for (int b = 0; b <= m.n; ++b) sum += ws.X_world[b].R * shell.w_body[b];
      EXPECT_LT((d - sum).norm(), 1e-12) << c.label;
      // The radii, base at identity (zero momentum: C and the base attitude fixed).
      q.head<3>().setZero();
      q[3] = 1.0, q[4] = q[5] = q[6] = 0.0;
      const double r = (ee_from_com(m, c.ee, q, ws) - shell.w0_base).norm();
      EXPECT_LE(r, shell.r_max + 1e-12) << c.label;
      EXPECT_GE(r, shell.r_min - 1e-12) << c.label;
      r_lo = std::min(r_lo, r);
      r_hi = std::max(r_hi, r);
    }
    // Not vacuous: random configurations use a good part of the shell.
    EXPECT_GT(r_hi, 0.3 * shell.r_max) << c.label;
  }
}

TEST(ReachShell3d, PlanarChainEqualsPlanarWorkspace) {
  const SpatialModel m = load_robot("paper_planar.urdf");
  const EndEffectorFrame ee = ee_at(m, "end_effector");
  ReachShell shell;
  VirtualWorkspace vw;
  std::array<char, 200> why{};
  ASSERT_TRUE(free_floating_shell(m, ee, shell, why)) << why.data();
  ASSERT_TRUE(planar_virtual_workspace(m, ee, vw, why)) << why.data();
  EXPECT_NEAR(shell.r_max, vw.r_max, 1e-14);
  EXPECT_NEAR(shell.r_min, vw.r_min, 1e-14);
  EXPECT_LT((shell.w0_base.head<2>() - vw.w0_base).norm(), 1e-14);
  EXPECT_EQ(shell.w0_base.z(), 0.0);
  // The paper's numbers (core/planners.h virtual_workspace of the planar model).
  const VirtualWorkspace paper = virtual_workspace(reference_robot());
  EXPECT_NEAR(shell.r_max, paper.r_max, 1e-12);
}

TEST(ReachShell3d, RefusesPrismaticAndBadFrame) {
  SpatialModel m = load_robot("servicer_7dof.urdf");
  const EndEffectorFrame ee = ee_at(m, "gripper_tip");
  ReachShell shell;
  shell.r_max = 42.0;
  std::array<char, 200> why{};
  m.joint_type[3] = JointType::kPrismatic;
  EXPECT_FALSE(free_floating_shell(m, ee, shell, why));
  EXPECT_NE(std::string(why.data()).find("prismatic"), std::string::npos) << why.data();
  EXPECT_NE(std::string(why.data()).find(m.joint_names[3]), std::string::npos) << why.data();
  EXPECT_EQ(shell.r_max, 42.0);
  m.joint_type[3] = JointType::kRevolute;
  EndEffectorFrame bad = ee;
  bad.frame = static_cast<int>(m.frames.size());
  EXPECT_FALSE(free_floating_shell(m, bad, shell, why));
  EXPECT_NE(std::string(why.data()).find("out of range"), std::string::npos) << why.data();
}

/// The servicer's start: the initial state of scenarios/spatial/servicer_7dof_free_shape_lse_position.json.
struct ServicerStart {
  SpatialModel m = load_robot("servicer_7dof.urdf");
  EndEffectorFrame ee = ee_at(m, "gripper_tip");
  VecQ q;
  Vector3d x0, com;
  ReachShell shell;
  ServicerStart() {
    q.setZero(m.nq());
    q[3] = 1.0;
    const double joints[7] = {0.0, 1.0, 0.0, -1.8, 0.0, 0.8, 0.0};
    for (int i = 0; i < 7; ++i) q[7 + i] = joints[i];
    SpatialWorkspace ws(m);
    forward_kinematics(m, q, ws);
    x0 = frame_point(m, ws, ee.frame, ee.offset).position;
    com = system_com(m, q, ws);
    std::array<char, 200> why{};
    EXPECT_TRUE(free_floating_shell(m, ee, shell, why)) << why.data();
  }
  PlanOutcome plan(const SpatialTarget& T, CapturePlan3& p) const {
    return plan_capture_3d(T, x0, Quaterniond::Identity(), false, 0.0, shell, Quaterniond::Identity(), Vector3d::Zero(),
                           com, Vector3d::Zero(), p);
  }
};

TEST(Plan3d, UnreachableTargetLine) {
  const ServicerStart s;
  SpatialTarget T;
  T.position0_world = s.x0 + Vector3d(-0.5, 6.0 * s.shell.r_max, 0.0);  // the half circle's far side is out
  T.velocity_world = Vector3d(0.05, 0.0, 0.0);
  CapturePlan3 p;
  p.angle = -1.0;  // untouched on failure
  const PlanOutcome po = s.plan(T, p);
  EXPECT_EQ(po.error, PlanError::kUnreachable);
  const std::string why = po.reason.data();
  EXPECT_NE(why.find("leaves the reach shell"), std::string::npos) << why;
  EXPECT_NE(why.find("beyond"), std::string::npos) << why;
  EXPECT_EQ(p.angle, -1.0);
}

TEST(Plan3d, DegenerateInputs) {
  SpatialTarget T;
  T.position0_world = Vector3d(1.0, 2.0, 3.0);
  CapturePlan3 p;
  auto plan = [&](const Vector3d& x0) {
    return plan_capture_3d(T, x0, Quaterniond::Identity(), false, 0.0, huge_shell(), Quaterniond::Identity(),
                           Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero(), p);
  };
  EXPECT_EQ(plan(Vector3d(2.0, 2.0, 3.0)).error, PlanError::kNoSpeed);
  T.velocity_world = Vector3d(0.0, 0.0, 0.1);
  EXPECT_EQ(plan(Vector3d(1.0, 2.0, 4.0)).error, PlanError::kOnTargetLine);  // on the line, ahead
  EXPECT_EQ(plan(Vector3d(1.0, 2.5, 2.0)).error, PlanError::kTargetPassed);  // behind the target
  EXPECT_EQ(plan(Vector3d(1.0, 2.5, 4.0)).error, PlanError::kNone);
}

TEST(Plan3d, InnerRadiusAndTurningBase) {
  // A shell about C + R_0 w0 = (1, 0, 0) with a hole of 0.5 m; the arc from (1, 0.3, 0) to the x axis passes
  // within 0.3 m of (1, 0, 0): refused with the base's attitude fixed, accepted in the ball of radius
  // |w0| + r_max about C (r_min = 0) when the base turns.
  ReachShell shell;
  shell.w0_base = Vector3d(1.0, 0.0, 0.0);
  shell.r_min = 0.5;
  shell.r_max = 3.0;
  SpatialTarget T;
  T.position0_world = Vector3d(0.8, 0.0, 0.0);
  T.velocity_world = Vector3d(0.05, 0.0, 0.0);
  const Vector3d x0(1.0, 0.3, 0.0);
  CapturePlan3 p;
  PlanOutcome po = plan_capture_3d(T, x0, Quaterniond::Identity(), false, 0.0, shell, Quaterniond::Identity(),
                                   Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero(), p);
  EXPECT_EQ(po.error, PlanError::kUnreachable);
  EXPECT_NE(std::string(po.reason.data()).find("inside"), std::string::npos) << po.reason.data();
  po = plan_capture_3d(T, x0, Quaterniond::Identity(), false, 0.0, shell, Quaterniond::Identity(),
                       Vector3d(0.0, 0.0, 0.01), Vector3d::Zero(), Vector3d::Zero(), p);
  EXPECT_EQ(po.error, PlanError::kNone) << po.reason.data();
  // The base attitude turns the hole away: R_0 = 180 deg about z puts the centre at (-1, 0, 0).
  po = plan_capture_3d(T, x0, Quaterniond::Identity(), false, 0.0, shell,
                       Quaterniond(Eigen::AngleAxisd(M_PI, Vector3d::UnitZ())), Vector3d::Zero(), Vector3d::Zero(),
                       Vector3d::Zero(), p);
  EXPECT_EQ(po.error, PlanError::kNone) << po.reason.data();
}

TEST(Plan3d, ServicerScenarioPlans) {
  // The proposed 7-DOF PARAMETRIC scenario: a target line in
  // front of the gripper, passing 0.2 m from it.
  const ServicerStart s;
  SpatialTarget T;
  T.velocity_world = Vector3d(0.03, 0.02, -0.01);
  const Vector3d u = T.velocity_world.normalized();
  const Vector3d side = u.cross(Vector3d::UnitZ()).cross(u).normalized();
  T.position0_world = s.x0 - 0.12 * u - 0.2 * side;
  CapturePlan3 p;
  const PlanOutcome po = s.plan(T, p);
  ASSERT_EQ(po.error, PlanError::kNone) << po.reason.data();
  EXPECT_GT(p.arc.t_capture, 1.0);
  EXPECT_LT(p.arc.t_capture, 8.0);
  std::printf(
      "servicer: x0 = (%.6f, %.6f, %.6f), target.position = (%.6f, %.6f, %.6f), t_capture = %.4f s, "
      "delay %.4f s, shell %.4f..%.4f m\n",
      s.x0.x(), s.x0.y(), s.x0.z(), T.position0_world.x(), T.position0_world.y(), T.position0_world.z(),
      p.arc.t_capture, p.arc.delay, s.shell.r_min, s.shell.r_max);
}

}  // namespace
}  // namespace capture::spatial
