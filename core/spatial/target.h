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
#pragma once

#include <Eigen/Geometry>

#include "core/spatial/model.h"

namespace capture::spatial {

/// The grasp frame's state at t, world.
struct GraspState {
  Vector3d position = Vector3d::Zero();      ///< [m] grasp point
  Vector3d velocity = Vector3d::Zero();      ///< [m/s]
  Vector3d acceleration = Vector3d::Zero();  ///< [m/s^2]
  Quaterniond orientation = Quaterniond::Identity();  ///< grasp frame -> world (unit)
  Vector3d omega = Vector3d::Zero();         ///< [rad/s] world (= SpatialTarget::omega_world)
};

struct SpatialTarget {
  Vector3d position0_world = Vector3d::Zero();  ///< [m] body origin at t = 0 (target.position)
  Vector3d velocity_world = Vector3d::Zero();   ///< [m/s] constant (target.velocity)
  Quaterniond orientation0 = Quaterniond::Identity();  ///< body -> world at t = 0, unit (target.orientation)
  Vector3d omega_world = Vector3d::Zero();      ///< [rad/s] constant, world (target.angular_velocity)
  Vector3d grasp_position_body = Vector3d::Zero();  ///< [m] grasp point, body frame (target.grasp.position)
  Quaterniond grasp_orientation_body = Quaterniond::Identity();  ///< grasp frame -> body, unit (target.grasp.orientation)

  bool tumbling() const { return omega_world.squaredNorm() > 0.0; }
  /// [m] body origin c(t).
  Vector3d position(double t) const { return position0_world + t * velocity_world; }
  /// Body orientation R(t) = exp([omega] t) R0 (unit).
  Quaterniond orientation(double t) const;
  /// The grasp frame at t (closed form above). Allocates nothing.
  GraspState grasp(double t) const;
};

}  // namespace capture::spatial
