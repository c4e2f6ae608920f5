#include "core/planar/ik.h"

namespace capture {

int min_links(SolverKind k) { return min_joints(k, 2, 1); }

void planar_ik_problem(const Workspace& ws, IkProblem& p) {
  p.n = ws.n;
  p.J = ws.J_star;
  p.b = ws.b_star;
  p.R_moment = ws.R_map.topRows<1>();
  p.r_moment = ws.r_bias.head<1>();
  p.R_force = ws.R_map.bottomRows<2>();
  p.r_force = ws.r_bias.tail<2>();
  p.task_row_scale.resize(0);  // position rows: unscaled
}

SolveStatus solve_ik(const SolverOptions& opt, const Workspace& ws, const Vector2d& xdd_des, const VecX& qdd_lo,
                     const VecX& qdd_hi, VecX& qdd, SolverReport& report, double T_des) {
  IkProblem& p = ws.ik;  // the workspace's scratch: nothing big on the stack
  planar_ik_problem(ws, p);
  const IkRowVec xdd = xdd_des;
  IkRowVec T(1);
  T[0] = T_des;  // r - 0.0 == r bit for bit: T_des = 0 is the reactionless solve
  const bool bounded = opt.kind == SolverKind::kLSEI;
  const IkVec lo = bounded ? IkVec(qdd_lo) : IkVec(), hi = bounded ? IkVec(qdd_hi) : IkVec();
  IkVec x;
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
