// The parametric capture method in 3D: the planar half circle
// (core/planners.h) laid in the plane spanned by the target line and the
// end-effector's start, with the planar method's profile, delay and
// reachability test, and for POSE tasks the orientation carried from the
// end-effector's start to the grasp orientation by slerp on the same
// normalised abscissa s / s_T.
//
// The plane. u = v_T / |v_T| (the target line's direction), d = x0 - c0
// (x0 the end-effector's start, c0 the grasp point at t0), n = unit(d - (d.u) u)
// (toward the start's side of the line). Plane coordinates (a, b) of a world
// point p are a = (p - c0).u, b = (p - c0).n; the target moves along b = 0 at
// |v_T|, the start is at (d.u, |d - (d.u) u|). plan_capture_arc (core/planners.h)
// plans in those coordinates with heading 0; world points map back as
// c0 + a u + b n. A start on the target line (b below 1e-9 m) is an error.
//
// Reachability. The free-floating workspace of a tree of revolute joints with
// the base's attitude fixed (reactionless), by the virtual-manipulator
// construction carried to 3D: with no external force the system centre of
// mass C moves at constant velocity, and
//   r_ee - C = R_0 w_0 + sum_b R_b w_b,
// one body-fixed vector w_b per moving body b (R_b: body b's frame -> world).
//
// Derivation (a tree). Body k's frame origin o_k is its joint's origin (a
// revolute joint turns about a line through it, so the origin is fixed in the
// parent), R_k its orientation, m_k its mass, a_k its centre of mass in its
// frame, M the total mass. For the joint j of child body j with parent
// p(j), t_j = X_tree[j].p is the joint's origin in body p(j)'s frame, so
//   o_j = o_{p(j)} + R_{p(j)} t_j,   o_k = o_0 + sum_{j in chain(k)} R_{p(j)} t_j,
// chain(k) the joints from the base to body k. The end-effector point is
// r_ee = o_e + R_e l_e (e its body, l_e the point in e's frame) and body k's
// centre of mass g_k = o_k + R_k a_k; C = sum_k m_k g_k / M. In
//   r_ee - C = r_ee - sum_k (m_k / M) g_k
// o_0 cancels (sum m_k / M = 1) and t_j appears once in r_ee if j is on the
// end-effector's chain and in g_k for every body k of the subtree below j,
// of mass S_j = sum_{k: j in chain(k)} m_k:
//   r_ee - C = sum_j R_{p(j)} t_j ([j in chain(e)] - S_j / M)
//            + R_e l_e - sum_k R_k a_k m_k / M.
// Collecting the terms fixed in body b:
//   w_b = sum_{j child of b} t_j ([j in chain(e)] - S_j / M) - a_b m_b / M + [b = e] l_e.
// A joint on the chain gets 1 - S_j / M (the mass above it over M), one off the
// chain - S_j / M (its subtree's mass pulls C away), every centre of mass
// - m_b / M. For a serial chain (S_{i+1} = M - cum_i, cum_i = m_0 + ... + m_i)
// it is reach.h's w_i = l_i cum_i / M - a_i m_i / M, w_0 = (mount - c_0) m_0 / M.
//
// Since |R_b w_b| = |w_b|, the end-effector is within the spherical shell about
// C + R_0 w_0 of radii r_max = sum_{b >= 1} |w_b| and r_min = max(0, 2 max_b |w_b| -
// r_max) (triangle inequalities): a necessary condition (for a planar chain,
// all axes along z and every w_b normal to z, also sufficient, and then
// exactly reach.h's planar_virtual_workspace). The plan is
// refused when any of 65 instants of the planned motion (t_start .. t_capture)
// or 16 of a start delay (the reference holds x0 while C drifts) lies outside.
#pragma once

#include <array>

#include "core/planners.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/target.h"

namespace capture::spatial {

/// The free-floating workspace shell of the end-effector point (see above).
struct ReachShell {
  Vector3d w0_base = Vector3d::Zero();  ///< [m] base virtual link, base frame
  double r_min = 0.0;                   ///< [m]
  double r_max = 0.0;                   ///< [m]
  /// [m] w_b, body b's frame, b = 0..n (w_body[0] = w0_base): r_ee - C = sum_b R_b w_b.
  std::array<Vector3d, kMaxBodies> w_body{};
  int bodies = 0;  ///< n + 1 (entries of w_body in use)
};

/// The shell of ee on m. False (shell untouched) when the model has a
/// prismatic joint (its vectors change length) or the end-effector frame is
/// out of range, with the reason in `why`.
bool free_floating_shell(const SpatialModel& m, const EndEffectorFrame& ee, ReachShell& shell,
                         std::array<char, 200>& why);

/// A planned 3D capture: the planar arc in plane coordinates and its plane.
struct CapturePlan3 {
  HalfCirclePlan arc;                        ///< in plane coordinates (a, b), heading 0
  Vector3d origin_world = Vector3d::Zero();  ///< [m] c0: the grasp point at t0
  Vector3d u = Vector3d::Zero();             ///< unit, world: the target's direction of travel
  Vector3d n = Vector3d::Zero();             ///< unit, world: normal to u in the plane, toward the start
  // POSE: the orientation reference q(lambda) = exp(lambda angle axis) q_start, lambda = 1 - (1 - s / s_T)^3.
  bool orient = false;
  Quaterniond q_start = Quaterniond::Identity();  ///< end-effector at t0 (frame -> world)
  Quaterniond q_goal = Quaterniond::Identity();   ///< the grasp orientation (constant: the target does not tumble)
  Vector3d axis_world = Vector3d::UnitZ();        ///< unit: q_goal q_start^-1 = exp(angle axis)
  double angle = 0.0;                             ///< [rad] in [0, pi]
};

/// The reference at t, world: the point (x, v, a) on the arc and, when
/// plan.orient, the orientation q, angular velocity omega = angle axis
/// lambda', angular acceleration alpha = angle axis lambda''. Before the
/// motion starts it holds the start; after t_capture it is the grasp point's
/// straight-line motion (s = L + |v_T| (t - t_capture), sd = |v_T|) and the
/// goal orientation at rest. Without plan.orient, q = q_start, omega = alpha = 0.
/// lambda = 1 - (1 - u)^3 of the normalised abscissa u = s / s_T (s_T = L,
/// the arc length): lambda(0) = 0, lambda(1) = 1, and dlambda/du = 0 and
/// d2lambda/du2 = 0 at u = 1, so the reference arrives at the grasp
/// orientation with omega = 0 and alpha = 0, the goal's own state (the
/// target does not turn). With lambda = u (a plain slerp on s / s_T) it
/// would arrive at angle |v_T| / L [rad/s], ~0.1 rad/s for 1 rad over 0.3 m
/// at 0.037 m/s, a hundred times the 1 mrad/s capture tolerance, and then step.
/// At u = 0, dlambda/du = 3 but sd = 0, so omega starts at 0 too.
struct PathSample3 {
  Vector3d x = Vector3d::Zero(), v = Vector3d::Zero(), a = Vector3d::Zero();  ///< [m], [m/s], [m/s^2]
  Quaterniond q = Quaterniond::Identity();
  Vector3d omega = Vector3d::Zero(), alpha = Vector3d::Zero();  ///< [rad/s], [rad/s^2]
  double s = 0.0, sd = 0.0, sdd = 0.0;                          ///< [m], [m/s], [m/s^2] abscissa
};

/// Plans from the end-effector's start (x0, q0_ee at t0) to the grasp point of
/// a non-tumbling target (precondition: !target.tumbling(); the scenario
/// layer refuses PARAMETRIC for a tumbling target, naming capture.method).
/// pose: plan the orientation too. base_orientation: the base's attitude at t0
/// (held constant by the reactionless motion); base_rate_world: the base's
/// angular velocity at t0, when non-zero the shell's centre may turn, so the
/// check uses the ball about C of radius |w0| + r_max (and r_min = 0).
/// com_world, com_velocity: system centre of mass and its constant velocity.
/// POSE: q_goal = target.grasp(t_capture).orientation, the angle and axis of
/// q_goal q_start^-1 the shortest way (angle in [0, pi]).
/// Errors as plan_capture_arc (kTargetPassed, kOnTargetLine, kUnreachable,
/// kNoSpeed), with the reason (kUnreachable: the instant, the point, its
/// distance from the shell's centre and by how much it is out). plan is
/// written only on success.
PlanOutcome plan_capture_3d(const SpatialTarget& target, const Vector3d& x0, const Quaterniond& q0_ee, bool pose,
                            double t0, const ReachShell& shell, const Quaterniond& base_orientation,
                            const Vector3d& base_rate_world, const Vector3d& com_world, const Vector3d& com_velocity,
                            CapturePlan3& plan);

/// The reference at t (see PathSample3). Allocates nothing.
PathSample3 evaluate(const CapturePlan3& plan, const SpatialTarget& target, double t);

}  // namespace capture::spatial
