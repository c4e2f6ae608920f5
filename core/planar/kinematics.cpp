#include "core/planar/kinematics.h"

#include <cmath>

namespace capture {

void forward_kinematics(const Model& model, Workspace& ws, const VecX& pos, const VecX& vel) {
  const int n = ws.n;
  const Vector2d c0(pos[0], pos[1]);
  const double th = pos[2];
  ws.angle[0] = th;
  ws.com_world[0] = c0;
  const double ct = std::cos(th), st = std::sin(th);
  ws.joint_world[1] = c0 + Vector2d(ct * model.mount_base.x() - st * model.mount_base.y(),
                                    st * model.mount_base.x() + ct * model.mount_base.y());
  for (int i = 1; i <= n; ++i) {
    const LinkParams& L = model.links[i - 1];
    ws.angle[i] = ws.angle[i - 1] + pos[kBaseDof + i - 1];
    const Vector2d dir(std::cos(ws.angle[i]), std::sin(ws.angle[i]));
    ws.com_world[i] = ws.joint_world[i] + L.com * dir;
    ws.joint_world[i + 1] = ws.joint_world[i] + L.length * dir;
  }
  ws.r_ee_world = ws.joint_world[n + 1];

  // Spatial velocities (world Plücker, about the world origin).
  const double w0 = vel[2];
  ws.V[0] = Motion(w0, vel[0] + w0 * c0.y(), vel[1] - w0 * c0.x());
  for (int i = 1; i <= n; ++i) {
    const Vector2d& p = ws.joint_world[i];
    ws.V[i] = ws.V[i - 1] + vel[kBaseDof + i - 1] * Motion(1.0, p.y(), -p.x());
  }
  const Motion& Vn = ws.V[n];
  ws.v_ee_world = Vector2d(Vn[1], Vn[2]) + Vn[0] * perp(ws.r_ee_world);

  // End-effector Jacobian w.r.t. vel = [vx, vy, omega, qd].
  ws.J_ee.col(0) = Vector2d(1.0, 0.0);
  ws.J_ee.col(1) = Vector2d(0.0, 1.0);
  ws.J_ee.col(2) = perp(ws.r_ee_world - c0);
  for (int i = 1; i <= n; ++i) ws.J_ee.col(kBaseDof + i - 1) = perp(ws.r_ee_world - ws.joint_world[i]);

  // Bias acceleration (vel_dot = 0): planar chain of centripetal terms.
  Vector2d a = -w0 * w0 * (ws.joint_world[1] - c0);
  for (int i = 1; i <= n; ++i) {
    const double wi = ws.V[i][0];
    a -= wi * wi * (ws.joint_world[i + 1] - ws.joint_world[i]);
  }
  ws.Jdot_v = a;
}

void generalized_jacobian(const Model& model, Workspace& ws) {
  const int n = ws.n;
  const auto H_bm = ws.H.topRightCorner(kBaseDof, n);
  ws.X_base.noalias() = ws.H_bb_inv * H_bm;
  ws.y_base.noalias() = ws.H_bb_inv * ws.c.head<3>();
  const auto J_b = ws.J_ee.leftCols<3>();
  ws.J_star = ws.J_ee.rightCols(n);
  ws.J_star.noalias() -= J_b * ws.X_base;
  ws.b_star.noalias() = ws.Jdot_v - J_b * ws.y_base;
  ws.R_map.row(0) = -model.base_inertia * ws.X_base.row(2);
  ws.R_map.row(1) = -model.base_mass * ws.X_base.row(0);
  ws.R_map.row(2) = -model.base_mass * ws.X_base.row(1);
  ws.r_bias = Vector3d(-model.base_inertia * ws.y_base[2], -model.base_mass * ws.y_base[0],
                       -model.base_mass * ws.y_base[1]);
}

Vector2d system_com(const Model& model, const Workspace& ws) {
  Vector2d s = model.base_mass * ws.com_world[0];
  for (int i = 1; i <= ws.n; ++i) s += model.links[i - 1].mass * ws.com_world[i];
  return s / model.total_mass();
}

}  // namespace capture
