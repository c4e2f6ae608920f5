// The free-floating workspace of a spatial robot for the planar planner
// (core/planners.h): the virtual-manipulator construction of
// core/planners.cpp virtual_workspace(Model), carried to a URDF serial chain
// whose joints all turn about the base's z axis.
//
// Derivation. Let body i (1..n) have mass m_i, centre of mass a_i and the
// next joint (for i = n: the end-effector point) at l_i, both from joint i in
// body i's frame; the base (mass m_0) its centre of mass c_0 and joint 1 at
// mount, base frame; M the total mass and cum_i = m_0 + ... + m_i. With no
// external force the system CoM C is where the momentum puts it, and
//   r_ee - C = R_0 (mount - c_0) m_0 / M + sum_i R_i (l_i cum_i / M - a_i m_i / M)
// (the planar model's identity, the sums exchanged; the same in 3-D). When
// every joint axis is the base z axis and the base turns about z only, each
// R_i is a rotation about z: the xy part of the i-th term is a fixed vector
// of the body's plane turned by the body's angle, so only its length
//   w_i = |P_i (l_i cum_i / M - a_i m_i / M)|,  P_i the projection normal to z in body i,
// matters (the z parts only shift r_ee's height). The end-effector's xy then
// reaches the annulus of radii r_max = sum w_i, r_min = max(0, 2 max w_i - r_max)
// about C + R(theta_b) w0_base, w0_base = P_0 (mount - c_0) m_0 / M: for the
// planar model (a_i, l_i on the link's x axis, c_0 = 0) exactly virtual_workspace(Model).
#pragma once

#include <array>

#include "core/planners.h"
#include "core/spatial/jacobian.h"

namespace capture::spatial {

/// The planar virtual workspace of a serial chain (parent[i] = i - 1, all
/// joints revolute about the base z axis, the end-effector on the last body).
/// Returns false (vw untouched) otherwise, with the reason in `why`.
bool planar_virtual_workspace(const SpatialModel& m, const EndEffectorFrame& ee, VirtualWorkspace& vw,
                              std::array<char, 200>& why);

}  // namespace capture::spatial
