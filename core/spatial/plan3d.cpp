// The parametric capture method in 3D: see plan3d.h.
#include "core/spatial/plan3d.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace capture::spatial {
namespace {

/// A start closer to the target line than this [m] is on it (as plan_capture_arc).
constexpr double kOnLine = 1e-9;

template <class... Args>
PlanOutcome fail(PlanError e, const char* fmt, Args... args) {
  PlanOutcome o;
  o.error = e;
  std::snprintf(o.reason.data(), o.reason.size(), fmt, args...);
  return o;
}

Vector3d to_world(const CapturePlan3& plan, const Vector2d& ab) { return ab.x() * plan.u + ab.y() * plan.n; }

}  // namespace

bool free_floating_shell(const SpatialModel& m, const EndEffectorFrame& ee, ReachShell& shell,
                         std::array<char, 200>& why) {
  auto refuse = [&](const char* detail, int joint) {
    std::snprintf(why.data(), why.size(), "the 3D reach shell needs a tree of revolute joints: %s%s%s", detail,
                  joint > 0 ? " at joint " : "", joint > 0 ? m.joint_names[joint].c_str() : "");
    return false;
  };
  if (ee.frame < 0 || ee.frame >= static_cast<int>(m.frames.size()))
    return refuse("the end-effector frame is out of range", 0);
  for (int j = 1; j <= m.n; ++j)
    if (m.joint_type[j] != JointType::kRevolute)
      return refuse("a prismatic joint changes the length of its vectors", j);
  const double M = m.total_mass();
  if (!(M > 0.0)) return refuse("the total mass is not positive", 0);
  const int e = m.frames[ee.frame].body;
  // S_j: mass of the subtree rooted at body j (parent[j] < j: one backward pass).
  std::array<double, kMaxBodies> subtree{};
  for (int k = 0; k <= m.n; ++k) subtree[k] = m.inertia[k].mass;
  for (int k = m.n; k >= 1; --k) subtree[m.parent[k]] += subtree[k];
  // on_chain[j]: joint j is on the end-effector's chain (body e is j or below it).
  std::array<bool, kMaxBodies> on_chain{};
  for (int k = e; k > 0; k = m.parent[k]) on_chain[k] = true;
  ReachShell out;
  out.bodies = m.n + 1;
  for (int b = 0; b <= m.n; ++b) out.w_body[b] = -m.inertia[b].com * (m.inertia[b].mass / M);
  for (int j = 1; j <= m.n; ++j)
    out.w_body[m.parent[j]] += m.X_tree[j].p * ((on_chain[j] ? 1.0 : 0.0) - subtree[j] / M);
  const Frame& f = m.frames[ee.frame];
  out.w_body[e] += f.X_body.R * ee.offset + f.X_body.p;
  double sum = 0.0, longest = 0.0;
  for (int b = 1; b <= m.n; ++b) {
    const double w = out.w_body[b].norm();
    sum += w;
    longest = std::max(longest, w);
  }
  out.w0_base = out.w_body[0];
  out.r_max = sum;
  out.r_min = std::max(0.0, 2.0 * longest - sum);
  shell = out;
  return true;
}

PlanOutcome plan_capture_3d(const SpatialTarget& target, const Vector3d& x0, const Quaterniond& q0_ee, bool pose,
                            double t0, const ReachShell& shell, const Quaterniond& base_orientation,
                            const Vector3d& base_rate_world, const Vector3d& com_world, const Vector3d& com_velocity,
                            CapturePlan3& plan) {
  const double speed = target.velocity_world.norm();
  if (!(speed > 0.0))
    return fail(PlanError::kNoSpeed, "the half circle needs a moving target (target.velocity non-zero)");
  const GraspState g0 = target.grasp(t0);
  const Vector3d u = target.velocity_world / speed;
  const Vector3d d = x0 - g0.position;
  const double along = d.dot(u);
  const Vector3d normal_part = d - along * u;
  const double D = normal_part.norm();
  if (D < kOnLine)
    return fail(PlanError::kOnTargetLine, "the end-effector starts on the target line: the half circle degenerates");
  CapturePlan3 p;
  p.origin_world = g0.position;
  p.u = u;
  p.n = normal_part / D;

  // The planar plan in (a, b): the target passes (0, 0) at t0, heading 0.
  TargetMotion line;
  line.position0_world = Vector2d(-speed * t0, 0.0);
  line.heading = 0.0;
  line.speed = speed;
  VirtualWorkspace unlimited;
  unlimited.r_min = 0.0;
  unlimited.r_max = kInf;
  BaseAnglePrediction no_turn;
  no_turn.t0 = t0;
  const PlanOutcome po = plan_capture_arc(line, Vector2d(along, D), t0, unlimited, Vector2d::Zero(),
                                          Vector2d::Zero(), no_turn, 0.0, p.arc);
  if (po.error != PlanError::kNone) return po;

  // POSE: the shortest rotation from the start to the grasp orientation.
  p.orient = pose;
  p.q_start = q0_ee.normalized();
  p.q_goal = pose ? target.grasp(p.arc.t_capture).orientation.normalized() : p.q_start;
  Quaterniond dq = p.q_goal * p.q_start.conjugate();
  if (dq.w() < 0.0) dq.coeffs() = -dq.coeffs();
  const double vn = dq.vec().norm();
  p.angle = 2.0 * std::atan2(vn, dq.w());
  p.axis_world = vn > 0.0 ? Vector3d(dq.vec() / vn) : Vector3d::UnitZ();

  // The 3D shell about C(t) + R_0 w0 (or, with the base turning, the ball about C of radius |w0| + r_max).
  const bool turning = base_rate_world.squaredNorm() > 0.0;
  const Vector3d w0_world = turning ? Vector3d::Zero() : Vector3d(base_orientation.normalized() * shell.w0_base);
  const double r_max = turning ? shell.w0_base.norm() + shell.r_max : shell.r_max;
  const double r_min = turning ? 0.0 : shell.r_min;
  const HalfCirclePlan& arc = p.arc;
  const int delay_samples = arc.delay > 0.0 ? 16 : 0;
  for (int k = 0; k <= delay_samples + 64; ++k) {
    const double t = k < delay_samples ? t0 + arc.delay * k / delay_samples
                                       : arc.t_start + (arc.t_capture - arc.t_start) * (k - delay_samples) / 64.0;
    const Vector3d x = p.origin_world + to_world(p, evaluate(arc, t).x);
    const Vector3d centre = com_world + com_velocity * (t - t0) + w0_world;
    const double r = (x - centre).norm();
    if (r >= r_max || r <= r_min) {
      const bool out = r >= r_max;
      return fail(PlanError::kUnreachable,
                  "the capture arc leaves the free-floating reach shell at t = %.4g s, point (%.4g, %.4g, %.4g) m: "
                  "%.4g m from its centre, %.4g m %s its reach %.4g..%.4g m",
                  t, x.x(), x.y(), x.z(), r, out ? r - r_max : r_min - r, out ? "beyond" : "inside", r_min, r_max);
    }
  }
  plan = p;
  return {};
}

PathSample3 evaluate(const CapturePlan3& plan, const SpatialTarget& target, double t) {
  PathSample3 out;
  const HalfCirclePlan& arc = plan.arc;
  if (t > arc.t_capture) {  // the grasp point's motion, the goal at rest
    const GraspState g = target.grasp(t);
    out.x = g.position;
    out.v = g.velocity;
    out.a = g.acceleration;
    out.q = plan.q_goal;
    out.sd = arc.speed;
    out.s = arc.length + arc.speed * (t - arc.t_capture);
    return out;
  }
  const PathSample ps = evaluate(arc, t);
  out.x = plan.origin_world + to_world(plan, ps.x);
  out.v = to_world(plan, ps.v);
  out.a = to_world(plan, ps.a);
  out.s = ps.s;
  out.sd = ps.sd;
  out.sdd = ps.sdd;
  if (!plan.orient) {
    out.q = plan.q_start;
    return out;
  }
  // lambda = s / L: q = exp(lambda angle axis) q_start, omega = angle axis lambda', alpha = angle axis lambda''.
  const double inv_L = 1.0 / arc.length;
  out.q = Quaterniond(Eigen::AngleAxisd(ps.s * inv_L * plan.angle, plan.axis_world)) * plan.q_start;
  out.omega = (plan.angle * ps.sd * inv_L) * plan.axis_world;
  out.alpha = (plan.angle * ps.sdd * inv_L) * plan.axis_world;
  return out;
}

}  // namespace capture::spatial
