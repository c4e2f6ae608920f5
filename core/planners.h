// Target motion and the two capture methods' end-effector references.
#pragma once

#include <array>

#include "core/workspace.h"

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

/// The parametric half circle (paper, first method).
struct HalfCirclePlan {
  Vector2d start_world = Vector2d::Zero();    ///< [m] end-effector start x0
  Vector2d capture_world = Vector2d::Zero();  ///< [m] nearest point of the target line to x0
  Vector2d center_world = Vector2d::Zero();   ///< [m]
  Vector2d w = Vector2d::Zero();              ///< unit, centre -> start
  Vector2d u = Vector2d::Zero();              ///< unit, target direction
  double radius = 0.0;                        ///< [m]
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

/// Plans the half circle from x0 at time t0. com_world, com_velocity: system
/// CoM and its (constant) velocity; theta_b: base angle.
PlanOutcome plan_half_circle(const TargetMotion& target, const Vector2d& x0, double t0, const VirtualWorkspace& vw,
                             const Vector2d& com_world, const Vector2d& com_velocity, double theta_b,
                             HalfCirclePlan& plan);

/// The smallest ratio pi R / (v T) for which the profile keeps sdot >= 0.
double min_length_ratio();

struct PathSample {
  Vector2d x = Vector2d::Zero(), v = Vector2d::Zero(), a = Vector2d::Zero();  ///< world
  double s = 0.0, sd = 0.0, sdd = 0.0;
};

/// Curvilinear abscissa s(tau), tau in [0, T]:
///   sdd = A (1 - cos 2 pi tau/T) + B (cos pi tau/T - cos 3 pi tau/T),
///   A = v / T, B = 9 pi^2 (pi R - v T / 2) / (16 T^2).
/// s(0) = sd(0) = sdd(0) = 0, s(T) = pi R, sd(T) = v, sdd(T) = 0.
void profile(const HalfCirclePlan& plan, double tau, double& s, double& sd, double& sdd);

/// Reference point on the half circle at time t (holds x0 before t_start).
PathSample evaluate(const HalfCirclePlan& plan, double t);

}  // namespace capture
