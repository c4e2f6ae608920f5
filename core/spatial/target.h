// The target in 3D: a rigid body in free flight, its motion in
// closed form, and the grasp frame fixed in its body.
//
//   R(t)   = exp([omega] t) R0                         body -> world
//   c(t)   = c0 + v t                                  body origin [m], world
//   p(t)   = c(t) + R(t) r_g                           grasp point [m]
//   p'(t)  = v + omega x R(t) r_g                      [m/s]
//   p''(t) = omega x (omega x R(t) r_g)                [m/s^2] (centripetal)
//   R_grasp(t) = R(t) R_g,  angular velocity omega,  angular acceleration 0.
//
// omega is constant in the world frame (a torque-free axisymmetric spin about
// its symmetry axis, or any body whose spin is about a principal axis). With
// omega = 0 and r_g = 0 the grasp point is the body origin and the target is
// the straight-line target, bit for bit.
//
// With mass properties (target.inertial: mass m, centre of mass c in the body
// frame, inertia I about it) the target is a rigid body in torque-free
// motion instead. Its centre of mass moves on a line,
//   c_com(t) = c0 + R0 c + (v + omega0 x R0 c) t       [m]
// (target.velocity stays the velocity of the body origin at t = 0), and its
// rotation follows Euler's equations in the body frame,
//   I w_b' = -w_b x (I w_b),   R' = R [w_b],   omega = R w_b (world),
// integrated by the simulator's RK4 step by step (TargetTrack). An
// axisymmetric body spun off its axis precesses; a spin about the
// intermediate axis is unstable. The grasp point p = c_com + R (r_g - c) then
// moves at v_com + omega x d and accelerates at alpha x d + omega x (omega x d),
// d = R (r_g - c), alpha = R w_b' (world).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/spatial/model.h"

namespace capture::spatial {

/// The target's mass properties (target.inertial).
struct TargetInertia {
  double mass = 0.0;                       ///< [kg]
  Vector3d com_body = Vector3d::Zero();    ///< [m] centre of mass, body frame
  Matrix3d I_com_body = Matrix3d::Zero();  ///< [kg m^2] about the centre of mass, body axes (symmetric, positive definite)
};

/// The rotational state of a rigid target.
struct TargetSpin {
  Eigen::Vector4d quat_wxyz = Eigen::Vector4d(1, 0, 0, 0);  ///< body -> world (RK4 stages: not normalised)
  Vector3d omega_body = Vector3d::Zero();                   ///< [rad/s] body frame
};

/// The grasp frame's state at t, world.
struct GraspState {
  Vector3d position = Vector3d::Zero();      ///< [m] grasp point
  Vector3d velocity = Vector3d::Zero();      ///< [m/s]
  Vector3d acceleration = Vector3d::Zero();  ///< [m/s^2]
  Quaterniond orientation = Quaterniond::Identity();  ///< grasp frame -> world (unit)
  Vector3d omega = Vector3d::Zero();         ///< [rad/s] world (= SpatialTarget::omega_world)
  Vector3d alpha = Vector3d::Zero();         ///< [rad/s^2] world; 0 unless the target is a rigid body
};

struct SpatialTarget {
  Vector3d position0_world = Vector3d::Zero();  ///< [m] body origin at t = 0 (target.position)
  Vector3d velocity_world = Vector3d::Zero();   ///< [m/s] constant (target.velocity)
  Quaterniond orientation0 = Quaterniond::Identity();  ///< body -> world at t = 0, unit (target.orientation)
  Vector3d omega_world = Vector3d::Zero();      ///< [rad/s] constant, world (target.angular_velocity)
  Vector3d grasp_position_body = Vector3d::Zero();  ///< [m] grasp point, body frame (target.grasp.position)
  Quaterniond grasp_orientation_body = Quaterniond::Identity();  ///< grasp frame -> body, unit (target.grasp.orientation)

  /// Mass properties (target.inertial); rigid false: the kinematic target above.
  bool rigid = false;
  TargetInertia inertial;
  Matrix3d I_inv_body = Matrix3d::Zero();  ///< [1/(kg m^2)] inertial.I_com_body^-1 (set_inertia)

  bool tumbling() const { return omega_world.squaredNorm() > 0.0; }
  /// [m] body origin c(t) (kinematic target).
  Vector3d position(double t) const { return position0_world + t * velocity_world; }
  /// Body orientation R(t) = exp([omega] t) R0 (unit; kinematic target).
  Quaterniond orientation(double t) const;
  /// The grasp frame at t (closed form above; kinematic target). Allocates nothing.
  GraspState grasp(double t) const;

  /// Declares the mass properties: the target becomes a rigid body.
  void set_inertia(const TargetInertia& in);
  /// The rigid target's spin at t = 0 (orientation0, omega_world in the body frame).
  TargetSpin spin0() const;
  /// d/dt of a spin: quat' = 1/2 quat (x) (0, w_b), w_b' = I^-1 (-w_b x I w_b).
  void spin_rate(const TargetSpin& s, TargetSpin& rate) const;
  /// [m], [m/s] the point that moves on a straight line (the centre of mass of a
  /// rigid target, the body origin of a kinematic one), and the grasp point's
  /// distance from it [m].
  Vector3d line_point(double t) const { return line_point0() + t * line_velocity(); }
  Vector3d line_point0() const { return rigid ? Vector3d(position0_world + orientation0 * inertial.com_body) : position0_world; }
  Vector3d line_velocity() const {
    return rigid ? Vector3d(velocity_world + omega_world.cross(orientation0 * inertial.com_body)) : velocity_world;
  }
  double grasp_radius() const { return rigid ? (grasp_position_body - inertial.com_body).norm() : grasp_position_body.norm(); }
  /// The rigid target's grasp frame at t with spin s (s's quaternion normalised here).
  GraspState grasp(double t, const TargetSpin& s) const;
};

/// A rigid target's rotation integrated by the simulator's RK4, stage by stage
/// beside the robot's state (the target is not coupled to the robot, so its
/// states are those it would have inside the robot's state vector). Keeps the
/// states of the last steps, so that a measurement taken a latency ago sees
/// the truth of its time. Allocates only in init.
class TargetTrack {
 public:
  /// history_s [s]: how far back grasp_at reaches (the sensor's latency).
  void init(const SpatialTarget& target, double dt, double history_s);
  bool active() const { return target_.rigid; }
  /// RK4 stage k of the step from the current state y_n: k = 0 at y_n, then
  /// y_n + h k_(k-1) with the simulator's h (dt/2, dt/2, dt).
  void stage(int k, double h);
  /// The grasp frame at the last stage's state, time t.
  GraspState stage_grasp(double t) const { return target_.grasp(t, cur_); }
  /// y_(n+1) = y_n + dt/6 (k_0 + 2 k_1 + 2 k_2 + k_3), the quaternion normalised.
  void integrate();
  /// The grasp frame at the step boundary t_n (the current state).
  GraspState grasp_now(double t) const { return target_.grasp(t, y_); }
  /// The grasp frame at any t in [t_n - history, t_n]: one RK4 step of t - t_j from the state at the step t_j <= t.
  GraspState grasp_at(double t) const;
  const TargetSpin& spin() const { return y_; }
  const SpatialTarget& target() const { return target_; }

 private:
  SpatialTarget target_;
  double dt_ = 0.0;
  TargetSpin y_, cur_, k_[4];
  std::vector<TargetSpin> hist_;  ///< the state at step j in hist_[j % size]
  std::int64_t n_ = 0;            ///< steps taken
};

}  // namespace capture::spatial
