// The constant robot model: a planar free-floating base and a serial chain of
// n revolute links.
//
// Conventions (docs/conventions.md): x right, y up, angles counter-clockwise,
// SI units, radians. The base pose is the pose of its centre of mass
// (x, y, theta) and its inertia is about that centre. Joint 1 sits at `mount`
// in the base frame. q_i is measured from the x axis of body i-1 (the base for
// i = 1). Link i has its centre of mass at `com` along its own x axis and the
// next joint (or the end-effector, for the last link) at `length`.
#pragma once

#include <string>
#include <vector>

#include "core/solvers.h"  // JointLimits
#include "core/types.h"

namespace capture {

struct LinkParams {
  double length = 1.0;   ///< [m] joint i to joint i+1 (or end-effector)
  double mass = 1.0;     ///< [kg]
  double com = 0.5;      ///< [m] along the link x axis, from joint i
  double inertia = 0.1;  ///< [kg m^2] about the link centre of mass
  JointLimits limits;
};

struct Model {
  double base_mass = 100.0;             ///< [kg]
  double base_inertia = 4.1667;         ///< [kg m^2] about the base centre of mass
  Vector2d mount_base{0.25, 0.0};       ///< [m] joint 1 in the base frame
  std::vector<LinkParams> links;        ///< n links, 1 <= n <= kMaxLinks

  int n() const { return static_cast<int>(links.size()); }
  int nv() const { return kBaseDof + n(); }
  double total_mass() const;
};

/// The reference robot (SPART toolkit planar example): base 100 kg,
/// 4.1667 kg m^2, mount (0.25, 0) m; three 1 m, 10 kg links, com 0.5 m,
/// 0.8354 kg m^2.
Model reference_robot();

}  // namespace capture
