// Free-floating dynamics of the base plus arm (3 + n DOF, no gravity, no
// external force), by the composite-rigid-body algorithm and recursive
// Newton-Euler in planar spatial algebra (world-frame Plücker coordinates).
#pragma once

#include "core/planar/workspace.h"

namespace capture {

/// H(q) (nv x nv) by CRBA and c(q, qd) (nv) by RNEA at vel_dot = 0.
/// Requires forward_kinematics. Results in ws.H, ws.c, ws.H_bb_inv (H_chol: forward_dynamics factors H once).
void compute_dynamics(const Model& model, Workspace& ws);

/// Forward dynamics: vel_dot = H^-1 ([0; 0; 0; tau] - c).
/// tau: dim n, joint torques [N m]. Requires compute_dynamics. Result in ws.vel_dot.
const VecX& forward_dynamics(const Model& model, Workspace& ws, const VecX& tau);

/// Free-floating inverse dynamics: for joint accelerations qdd (dim n), the
/// base acceleration the free base takes (a_b, 3) and the joint torques
/// (tau, n) that produce them. Requires compute_dynamics.
void inverse_dynamics_free_floating(const Model& model, Workspace& ws, const VecX& qdd,
                                    Vector3d& a_base, VecX& tau);

/// Generalized forces of a full recursive Newton-Euler pass for vel_dot
/// (dim nv): returns H vel_dot + c (dim nv). Also gives the wrench that joint
/// 1 transmits from the base into link 1 (world, about the world origin).
/// Independent of CRBA: used to cross-check H, c and the base reaction.
void rnea(const Model& model, Workspace& ws, const VecX& vel_dot, VecX& gen_force,
          Force& joint1_wrench_world);

/// The reaction the arm exerts on the base, from the base acceleration that
/// the integrated dynamics produced: T = I_b alpha_b [N m] about the base CoM,
/// F = m_b a_b [N] in world. vel_dot: dim nv.
Vector3d base_reaction(const Model& model, const VecX& vel_dot);

struct Momentum {
  double angular_world = 0.0;          ///< [kg m^2/s] about the world origin
  Vector2d linear = Vector2d::Zero();  ///< [kg m/s]
};

/// Total momentum. Requires forward_kinematics and compute_dynamics (for I_world).
Momentum momentum(const Workspace& ws);

/// Kinetic energy 1/2 vel^T H vel [J]. Requires compute_dynamics.
double kinetic_energy(const Workspace& ws, const VecX& vel);

}  // namespace capture
