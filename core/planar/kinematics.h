// Forward kinematics, the end-effector Jacobian and the Generalized Jacobian.
#pragma once

#include "core/planar/workspace.h"

namespace capture {

/// Positions of every joint, body CoM and the end-effector; spatial body
/// velocities; end-effector velocity, Jacobian and bias acceleration.
/// pos, vel: dim nv. Results in ws.angle, ws.joint_world, ws.com_world,
/// ws.r_ee_world, ws.V, ws.v_ee_world, ws.J_ee (2 x nv), ws.Jdot_v.
void forward_kinematics(const Model& model, Workspace& ws, const VecX& pos, const VecX& vel);

/// Fixed-base Jacobian of the end-effector (2 x n): the joint columns of
/// ws.J_ee. Requires forward_kinematics.
inline auto fixed_base_jacobian(const Workspace& ws) { return ws.J_ee.rightCols(ws.n); }

/// The Umetani-Yoshida Generalized Jacobian and the acceleration bias of the
/// free-floating system, so that xdd_ee = J_star qdd + b_star holds exactly,
/// and the maps of the reaction on the base, [T; Fx; Fy] = R_map qdd + r_bias,
/// with T [N m] about the base CoM and F [N] in world.
///
/// From the unactuated base rows H_bb a_b + H_bm qdd + c_b = 0:
///   a_b = -H_bb^-1 (H_bm qdd + c_b),  xdd = J_b a_b + J_m qdd + Jdot_v.
/// Requires forward_kinematics and compute_dynamics. Results in ws.X_base,
/// ws.y_base, ws.J_star, ws.b_star, ws.R_map, ws.r_bias.
void generalized_jacobian(const Model& model, Workspace& ws);

/// Position of the system centre of mass [m], world. Requires forward_kinematics.
Vector2d system_com(const Model& model, const Workspace& ws);

}  // namespace capture
