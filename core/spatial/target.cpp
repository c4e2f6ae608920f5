#include "core/spatial/target.h"

#include <cmath>

namespace capture::spatial {

Quaterniond SpatialTarget::orientation(double t) const {
  if (!tumbling()) return orientation0;
  const double w = omega_world.norm();
  const Quaterniond spin(Eigen::AngleAxisd(w * t, omega_world / w));  // exp([omega] t), world frame: left factor
  return (spin * orientation0).normalized();
}

GraspState SpatialTarget::grasp(double t) const {
  GraspState g;
  const Quaterniond R = orientation(t);
  const Vector3d r = R * grasp_position_body;  // [m] body origin -> grasp point, world
  g.position = position(t) + r;
  g.velocity = velocity_world + omega_world.cross(r);
  g.acceleration = omega_world.cross(omega_world.cross(r));
  g.orientation = (R * grasp_orientation_body).normalized();
  g.omega = omega_world;
  return g;
}

}  // namespace capture::spatial
