// Target motion and the two capture methods' end-effector references.
#pragma once

#include <array>
#include <functional>

#include "core/planar/workspace.h"

namespace capture {

/// A target moving on a straight line at constant velocity.
struct TargetMotion {
  Vector2d position0_world = Vector2d::Zero();  ///< [m] at t = 0
  double heading = 0.0;                         ///< [rad] from world x
  double speed = 0.0;                           ///< [m/s]

  Vector2d direction() const;                   ///< unit vector of travel
  Vector2d position(double t) const;            ///< [m]
  Vector2d velocity() const;                    ///< [m/s]
};

/// Free-floating workspace of the arm by the virtual-manipulator
/// construction: with the system CoM C fixed (zero linear momentum), the
/// end-effector is C + R(theta_b) w0_base + sum_i R(phi_i) [w_i, 0], and with
/// theta_b held constant (reactionless) it reaches the annulus centred at
/// C + R(theta_b) w0_base with radii [r_min, r_max].
struct VirtualWorkspace {
  Vector2d w0_base = Vector2d::Zero();  ///< [m] base virtual link, base frame
  double r_min = 0.0;                   ///< [m]
  double r_max = 0.0;                   ///< [m]
};
VirtualWorkspace virtual_workspace(const Model& model);

/// The parametric half circle (paper, first method), generalized to a later
/// capture point: the circular arc from x0 that arrives at
/// the capture point p_c tangent to the target line, travelling in the target
/// direction. Its centre is on the line's normal through p_c, radius
/// rho = |d|^2 / (2 n.d) (d = x0 - p_c, n the unit normal toward x0), arc
/// angle 2 atan2(D, a) (D: distance of x0 to the line, a: the target travel
/// past the nearest point). For a = 0 it is the paper's half circle (radius
/// D/2, angle pi). Points: centre + radius (cos sig w - sin sig e2).
struct HalfCirclePlan {
  Vector2d start_world = Vector2d::Zero();    ///< [m] end-effector start x0
  Vector2d capture_world = Vector2d::Zero();  ///< [m] capture point p_c (the nearest point of the target line to x0 unless moved later)
  Vector2d center_world = Vector2d::Zero();   ///< [m]
  Vector2d w = Vector2d::Zero();              ///< unit, centre -> start
  Vector2d u = Vector2d::Zero();              ///< unit, target direction
  Vector2d e2 = Vector2d::Zero();             ///< unit, minus the start tangent (= u for the half circle)
  double radius = 0.0;                        ///< [m]
  double angle = 0.0;                         ///< [rad] arc angle (pi for the half circle)
  double length = 0.0;                        ///< [m] path length L = radius * angle
  double later_travel = 0.0;                  ///< [m] target travel from the nearest point to p_c (0: half circle)
  double t_capture = 0.0;                     ///< [s] when the target reaches capture_world
  double t_start = 0.0;                       ///< [s] motion start (t0 + delay)
  double delay = 0.0;                         ///< [s] added so that sdot >= 0
  double A = 0.0, B = 0.0;                    ///< profile coefficients, see profile()
  double speed = 0.0;                         ///< [m/s] sdot at capture
};

enum class PlanError { kNone, kTargetPassed, kOnTargetLine, kUnreachable, kNoSpeed };

struct PlanOutcome {
  PlanError error = PlanError::kNone;
  std::array<char, 200> reason{};  ///< NUL-terminated explanation when error != kNone
};

/// The base angle theta_b(t) [rad] that the reachability check assumes (issue
/// 13 item 7): the workspace's base virtual link w0 rotates with it. Default:
/// the reactionless prediction theta0 + omega0 (t - t0), exact while T = 0
/// (the planar base's angular rate then stays constant). A law that changes
/// the base rate (attitude recovery) sets `predict` to its own prediction: the
/// check is only as good as the prediction it is given (it is not
/// conservative against a different base motion). With `envelope`, every
/// base angle within theta0 +- |omega0| (t - t0) must reach instead: that
/// holds any base motion whose rate stays within |omega0|, e.g. an
/// attitude-recovery law theta'' = -k_w theta' - k_th (theta - theta0) without
/// saturation (its energy theta'^2/2 + k_th (theta - theta0)^2/2 does not
/// grow, so |theta'| <= |omega0|), whose angle is not the constant-rate one.
struct BaseAnglePrediction {
  double theta0 = 0.0;  ///< [rad] base angle at t0
  double omega0 = 0.0;  ///< [rad/s] base angular rate at t0
  double t0 = 0.0;      ///< [s]
  bool envelope = false;  ///< check the whole interval theta0 +- |omega0| (t - t0), not one angle
  std::function<double(double)> predict;  ///< optional override: theta_b [rad] at t [s] (ignored with envelope)
  double at(double t) const { return predict ? predict(t) : theta0 + omega0 * (t - t0); }
};

/// Plans the capture arc from x0 at time t0 to the point of the target line
/// `later_travel` [m] (>= 0) of target travel past the nearest point (0: the
/// paper's half circle). com_world, com_velocity: system CoM and its
/// (constant) velocity; base: the predicted base angle. Checks reachability
/// in the free-floating workspace at 65 instants of the planned motion.
PlanOutcome plan_capture_arc(const TargetMotion& target, const Vector2d& x0, double t0, const VirtualWorkspace& vw,
                             const Vector2d& com_world, const Vector2d& com_velocity, const BaseAnglePrediction& base,
                             double later_travel, HalfCirclePlan& plan);

/// The half circle with a constant base angle theta_b [rad].
PlanOutcome plan_half_circle(const TargetMotion& target, const Vector2d& x0, double t0, const VirtualWorkspace& vw,
                             const Vector2d& com_world, const Vector2d& com_velocity, double theta_b,
                             HalfCirclePlan& plan);

/// The smallest ratio L / (v T) for which the profile keeps sdot >= 0.
double min_length_ratio();

struct PathSample {
  Vector2d x = Vector2d::Zero(), v = Vector2d::Zero(), a = Vector2d::Zero();  ///< world
  double s = 0.0, sd = 0.0, sdd = 0.0;
};

/// Curvilinear abscissa s(tau), tau in [0, T]:
///   sdd = A (1 - cos 2 pi tau/T) + B (cos pi tau/T - cos 3 pi tau/T),
///   A = v / T, B = 9 pi^2 (L - v T / 2) / (16 T^2), L the path length (pi R for the half circle).
/// s(0) = sd(0) = sdd(0) = 0, s(T) = L, sd(T) = v, sdd(T) = 0.
void profile(const HalfCirclePlan& plan, double tau, double& s, double& sd, double& sdd);

/// Reference point on the arc at time t (holds x0 before t_start).
PathSample evaluate(const HalfCirclePlan& plan, double t);

}  // namespace capture
