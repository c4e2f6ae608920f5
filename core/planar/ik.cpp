#include "core/planar/ik.h"

namespace capture {

int min_links(SolverKind k) { return min_joints(k, 2, 1); }

namespace {
/// planar_ik_problem, the force rows only when force_rows (WEIGHTED reads them).
void fill_problem(const Workspace& ws, IkProblem& p, bool force_rows) {
  p.n = ws.n;
  p.J = ws.J_star;
  p.b = ws.b_star;
  p.R_moment = ws.R_map.topRows<1>();
  p.r_moment = ws.r_bias.head<1>();
  if (force_rows) {
    p.R_force = ws.R_map.bottomRows<2>();
    p.r_force = ws.r_bias.tail<2>();
  } else {
    p.R_force.resize(0, ws.n);
    p.r_force.resize(0);
  }
  p.task_row_scale.resize(0);  // position rows: unscaled
}
}  // namespace

void planar_ik_problem(const Workspace& ws, IkProblem& p) { fill_problem(ws, p, true); }

SolveStatus solve_ik(const SolverOptions& opt, const Workspace& ws, const Vector2d& xdd_des, const VecX& qdd_lo,
                     const VecX& qdd_hi, VecX& qdd, SolverReport& report, double T_des) {
  IkProblem& p = ws.ik;  // the workspace's scratch: nothing big on the stack
  fill_problem(ws, p, opt.kind == SolverKind::kWeighted);
  const IkRowVec xdd = xdd_des;
  IkRowVec T(1);
  T[0] = T_des;  // r - 0.0 == r bit for bit: T_des = 0 is the reactionless solve
  IkVec lo, hi, x;
  if (opt.kind == SolverKind::kLSEI) {
    lo = qdd_lo;
    hi = qdd_hi;
  }
  const SolveStatus st = solve_ik(opt, p, xdd, lo, hi, x, report, &T);
  qdd = x;
  return st;
}

void acceleration_bounds(const Model& model, const VecX& q, const VecX& qd, double h, VecX& lo, VecX& hi) {
  const int n = model.n();
  lo.resize(n);
  hi.resize(n);
  for (int i = 0; i < n; ++i) acceleration_bounds(model.links[i].limits, q[i], qd[i], h, lo[i], hi[i]);
}

}  // namespace capture
