// The half-circle plan and its cosine-combination profile.
#include <gtest/gtest.h>

#include <numbers>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "core/planners.h"

namespace capture {
namespace {

constexpr double kPi = std::numbers::pi;

HalfCirclePlan make_plan(const TargetMotion& tg, const Vector2d& x0, PlanOutcome* out = nullptr) {
  HalfCirclePlan plan;
  const PlanOutcome o = plan_half_circle(tg, x0, 0.0, virtual_workspace(reference_robot()), Vector2d(0.1, 0.0),
                                         Vector2d::Zero(), 0.0, plan);
  if (out) *out = o;
  return plan;
}

TargetMotion paper_target(double heading_deg, double speed = 0.1) {
  TargetMotion t;
  t.heading = heading_deg * kPi / 180;
  t.speed = speed;
  t.position0_world = heading_deg == 0 ? Vector2d(0.65, 0.3) : Vector2d(0.613604, -0.212132);
  return t;
}

TEST(HalfCircle, GeometryOfThePaperCase) {
  for (double hd : {45.0, 0.0}) {
    PlanOutcome o;
    const HalfCirclePlan p = make_plan(paper_target(hd), Vector2d(1.25, 0.0), &o);
    ASSERT_EQ(o.error, PlanError::kNone) << o.reason.data();
    EXPECT_NEAR(p.t_capture, 6.0, 1e-5);
    EXPECT_NEAR(p.radius, 0.15, 1e-6);
    EXPECT_DOUBLE_EQ(p.delay, 0.0);
    // Capture point on the target line, reached by the target at t_capture.
    EXPECT_LT((p.capture_world - paper_target(hd).position(p.t_capture)).norm(), 1e-12);
    const PathSample s0 = evaluate(p, 0.0), sT = evaluate(p, p.t_capture);
    EXPECT_LT((s0.x - Vector2d(1.25, 0.0)).norm(), 1e-12);
    EXPECT_LT(s0.v.norm(), 1e-15);
    EXPECT_LT((sT.x - p.capture_world).norm(), 1e-9);
    // Tangent to the target line with the target's velocity.
    EXPECT_LT((sT.v - paper_target(hd).velocity()).norm(), 1e-9);
    EXPECT_NEAR(sT.s, kPi * p.radius, 1e-9);
    EXPECT_NEAR(sT.sdd, 0.0, 1e-12);
  }
}

TEST(HalfCircle, ProfileDerivativesAreConsistent) {
  const HalfCirclePlan p = make_plan(paper_target(45), Vector2d(1.25, 0.0));
  const double h = 1e-5;
  for (double t = 0.1; t < 5.9; t += 0.37) {
    const PathSample a = evaluate(p, t - h), b = evaluate(p, t), c = evaluate(p, t + h);
    EXPECT_NEAR((c.s - a.s) / (2 * h), b.sd, 1e-8);
    EXPECT_NEAR((c.sd - a.sd) / (2 * h), b.sdd, 1e-8);
    EXPECT_LT(((c.x - a.x) / (2 * h) - b.v).norm(), 1e-8);
    EXPECT_LT(((c.v - a.v) / (2 * h) - b.a).norm(), 1e-7);
    EXPECT_GE(b.sd, 0.0);
  }
}

TEST(HalfCircle, LateTargetDelaysTheStartJustEnoughToKeepSdotNonNegative) {
  TargetMotion tg = paper_target(0);
  tg.position0_world = {-3.0, 0.3};  // far up the line: pi R is short for the travel time, the plain profile would back up
  PlanOutcome o;
  const HalfCirclePlan p = make_plan(tg, Vector2d(1.25, 0.0), &o);
  ASSERT_EQ(o.error, PlanError::kNone);
  EXPECT_GT(p.delay, 0.0);
  double min_sd = kInf;
  for (double t = p.t_start; t <= p.t_capture; t += 1e-3) min_sd = std::min(min_sd, evaluate(p, t).sd);
  EXPECT_GE(min_sd, -1e-12);
  EXPECT_LT(min_sd, 1e-3 * tg.speed);  // the least delay: sdot touches zero
  // One percent less delay and sdot goes negative.
  HalfCirclePlan q = p;
  q.t_start -= 0.01 * p.delay;
  const double T = q.t_capture - q.t_start;
  q.A = tg.speed / T;
  q.B = 9 * kPi * kPi * (kPi * q.radius - tg.speed * T / 2) / (16 * T * T);
  double min_q = kInf;
  for (double t = q.t_start; t <= q.t_capture; t += 1e-3) min_q = std::min(min_q, evaluate(q, t).sd);
  EXPECT_LT(min_q, 0.0);
}

TEST(HalfCircle, InfeasiblePlansSayWhy) {
  PlanOutcome o;
  TargetMotion passed = paper_target(0);
  passed.heading = kPi;  // moving away
  make_plan(passed, Vector2d(1.25, 0.0), &o);
  EXPECT_EQ(o.error, PlanError::kTargetPassed);
  EXPECT_NE(std::string(o.reason.data()).find("already passed"), std::string::npos);

  TargetMotion far = paper_target(0);
  far.position0_world = {-5.0, 4.0};
  make_plan(far, Vector2d(1.25, 0.0), &o);
  EXPECT_EQ(o.error, PlanError::kUnreachable);
  EXPECT_NE(std::string(o.reason.data()).find("workspace"), std::string::npos);

  TargetMotion on_line = paper_target(0);
  on_line.position0_world = {0.0, 0.0};
  make_plan(on_line, Vector2d(1.25, 0.0), &o);
  EXPECT_EQ(o.error, PlanError::kOnTargetLine);
}

TEST(VirtualWorkspace, ReachMatchesTheStretchedArmAboutTheSystemCom) {
  // Stretched arm: q = 0 in a line. The distance from the CoM-anchored
  // virtual base to the end-effector equals r_max.
  const Model m = reference_robot();
  Workspace ws = make_workspace(m);
  VecX pos = VecX::Zero(6), vel = VecX::Zero(6);
  forward_kinematics(m, ws, pos, vel);
  const VirtualWorkspace vw = virtual_workspace(m);
  const Vector2d anchor = system_com(m, ws) + vw.w0_base;
  EXPECT_NEAR((ws.r_ee_world - anchor).norm(), vw.r_max, 1e-12);
}

// The arc to a later capture point, checked against its
// closed form (centre on the normal through p_c, rho = |d|^2 / (2 n.d)) by
// finite differences of evaluate().
TEST(CaptureArc, LaterCapturePointStartsAtX0AndArrivesTangentToTheLineOnOneCircle) {
  const VirtualWorkspace vw = virtual_workspace(reference_robot());
  const Vector2d x0(1.25, 0.0);
  for (double hd : {45.0, 0.0})
    for (double later : {0.02, 0.3, 1.0}) {
      SCOPED_TRACE(std::to_string(hd) + " deg, later " + std::to_string(later));
      const TargetMotion tg = paper_target(hd);
      HalfCirclePlan p;
      const PlanOutcome o =
          plan_capture_arc(tg, x0, 0.0, vw, Vector2d(0.1, 0.0), Vector2d::Zero(), BaseAnglePrediction{}, later, p);
      ASSERT_EQ(o.error, PlanError::kNone) << o.reason.data();
      const Vector2d u = tg.direction();
      const double along = (x0 - tg.position0_world).dot(u);
      const Vector2d nearest = tg.position0_world + along * u;
      const Vector2d pc = nearest + later * u;
      const Vector2d n = (x0 - nearest).normalized();
      const Vector2d d = x0 - pc;
      const double rho = d.squaredNorm() / (2 * n.dot(d));
      const Vector2d centre = pc + rho * n;
      EXPECT_NEAR(p.t_capture, (along + later) / tg.speed, 1e-9);
      EXPECT_LT((tg.position(p.t_capture) - pc).norm(), 1e-12);
      const PathSample s0 = evaluate(p, 0.0), sT = evaluate(p, p.t_capture);
      EXPECT_LT((s0.x - x0).norm(), 1e-12);
      EXPECT_LT(s0.v.norm(), 1e-15);
      EXPECT_LT((sT.x - pc).norm(), 1e-9);
      EXPECT_LT((sT.v - tg.velocity()).norm(), 1e-9);  // tangent to the line, in the target direction, at its speed
      EXPECT_NEAR(sT.sdd, 0.0, 1e-12);
      const double h = 1e-3, T = p.t_capture - p.t_start;
      double arc = 0.0;
      Vector2d prev = s0.x;
      for (int k = 1; k <= 2000; ++k) {  // path length by chords
        const Vector2d x = evaluate(p, p.t_start + T * k / 2000.0).x;
        arc += (x - prev).norm();
        prev = x;
      }
      EXPECT_NEAR(sT.s, arc, 1e-6);
      for (double t = p.t_start + 0.2 * T; t < p.t_capture - 0.05; t += 0.31) {
        const PathSample b = evaluate(p, t);
        const Vector2d xm = evaluate(p, t - h).x, xp = evaluate(p, t + h).x;
        const Vector2d v = (xp - xm) / (2 * h), a = (xp - 2 * b.x + xm) / (h * h);
        const double curvature = (v.x() * a.y() - v.y() * a.x()) / std::pow(v.norm(), 3);
        EXPECT_NEAR(std::abs(curvature) * rho, 1.0, 1e-4) << t;  // constant radius rho
        EXPECT_NEAR((b.x - centre).norm(), rho, 1e-12);
        EXPECT_LT((v - b.v).norm(), 1e-6);
        EXPECT_GE(b.sd, 0.0);
      }
    }
  // Later travel 0 is the paper's half circle, bit for bit.
  for (double hd : {45.0, 0.0}) {
    const HalfCirclePlan hc = make_plan(paper_target(hd), x0);
    HalfCirclePlan a0;
    plan_capture_arc(paper_target(hd), x0, 0.0, vw, Vector2d(0.1, 0.0), Vector2d::Zero(), BaseAnglePrediction{}, 0.0, a0);
    EXPECT_EQ(a0.radius, hc.radius);
    EXPECT_EQ(a0.A, hc.A);
    EXPECT_EQ(a0.B, hc.B);
    EXPECT_EQ(a0.t_capture, hc.t_capture);
    EXPECT_EQ(a0.e2, paper_target(hd).direction());
    EXPECT_EQ(a0.length, kPi * hc.radius);
    EXPECT_EQ(a0.center_world, 0.5 * (x0 + hc.capture_world));
  }
}

// The reachability check turns the base virtual link with
// the predicted base angle; the envelope covers every angle within
// theta0 +- |omega0| (t - t0).
TEST(CaptureArc, ReachabilityFollowsThePredictedBaseAngle) {
  const Model m = reference_robot();
  const VirtualWorkspace vw = virtual_workspace(m);
  const Vector2d x0(1.25, 0.0), com(0.1, 0.0);
  TargetMotion tg;
  tg.heading = kPi;
  tg.speed = 0.1;
  tg.position0_world = {1.85, 2.1};  // far line: near the edge of the reach
  auto plan = [&](double omega0, bool envelope) {
    BaseAnglePrediction base;
    base.omega0 = omega0;
    base.envelope = envelope;
    HalfCirclePlan p;
    return plan_capture_arc(tg, x0, 0.0, vw, com, Vector2d::Zero(), base, 0.0, p);
  };
  ASSERT_EQ(plan(0.0, false).error, PlanError::kNone);
  ASSERT_EQ(plan(0.0, true).error, PlanError::kNone);
  const PlanOutcome turned = plan(-0.4, false);
  EXPECT_EQ(turned.error, PlanError::kUnreachable);
  EXPECT_NE(std::string(turned.reason.data()).find("base angle"), std::string::npos) << turned.reason.data();
  // The envelope covers both senses of rotation: it refuses +0.4 rad/s too,
  // whose own constant-rate prediction passes.
  EXPECT_EQ(plan(0.4, false).error, PlanError::kNone);
  EXPECT_EQ(plan(0.4, true).error, PlanError::kUnreachable);
  // A custom prediction is used as given: holding the angle constant passes.
  BaseAnglePrediction held;
  held.omega0 = -0.4;
  held.predict = [](double) { return 0.0; };
  HalfCirclePlan p;
  EXPECT_EQ(plan_capture_arc(tg, x0, 0.0, vw, com, Vector2d::Zero(), held, 0.0, p).error, PlanError::kNone);
}

}  // namespace
}  // namespace capture
