// The planar engine's side of the shared solvers (core/solvers.h): the
// IkProblem of a planar Workspace (k = 2 position rows, r = 1 torque row, two
// force rows) and the planar call signature the planar loop and tests use.
#pragma once

#include "core/planar/workspace.h"
#include "core/solvers.h"

namespace capture {

/// Least number of links a solver needs for the 2-D position task (min_joints(kind, 2, 1)).
int min_links(SolverKind k);

/// p from ws after generalized_jacobian(model, ws): J = J_star, b = b_star,
/// R_moment = R_map row 0, R_force = R_map rows 1-2. Allocates nothing.
void planar_ik_problem(const Workspace& ws, IkProblem& p);

/// The shared solve_ik on planar_ik_problem(ws): xdd_des [m/s^2] world,
/// T_des [N m] (0: reactionless). qdd_lo, qdd_hi, qdd: dim n.
SolveStatus solve_ik(const SolverOptions& opt, const Workspace& ws, const Vector2d& xdd_des, const VecX& qdd_lo,
                     const VecX& qdd_hi, VecX& qdd, SolverReport& report, double T_des = 0.0);

/// Acceleration bounds of every link for the next step of length h [s] (the
/// shared per-joint rule). q, qd: dim n.
void acceleration_bounds(const Model& model, const VecX& q, const VecX& qd, double h, VecX& lo, VecX& hi);

}  // namespace capture
