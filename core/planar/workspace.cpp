#include "core/planar/workspace.h"

namespace capture {

Workspace make_workspace(const Model& model) {
  Workspace ws;
  ws.n = model.n();
  ws.nv = model.nv();
  const int n = ws.n, nv = ws.nv;
  ws.J_ee.setZero(2, nv);
  ws.H.setZero(nv, nv);
  ws.c.setZero(nv);
  ws.H_chol.setZero(nv, nv);
  ws.H_chol_inv_diag.setZero(nv);
  ws.X_base.setZero(3, n);
  ws.J_star.setZero(2, n);
  ws.R_map.setZero(3, n);
  ws.tau_full.setZero(nv);
  ws.vel_dot.setZero(nv);
  ws.scratch.setZero(nv);
  return ws;
}

}  // namespace capture
