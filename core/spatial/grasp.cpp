// The rigid grasp's impulse and the composite link (core/spatial/grasp.h).
#include "core/spatial/grasp.h"

#include <limits>

namespace capture::spatial {

const char* to_string(GraspModel g) {
  switch (g) {
    case GraspModel::kNone: return "NONE";
    case GraspModel::kRigid: return "RIGID";
    case GraspModel::kCompliant: return "COMPLIANT";
  }
  return "?";
}

Momentum body_momentum(const RigidBodyState& b) {
  Momentum p;
  p.linear = b.mass * b.velocity;
  p.angular = b.I_world * b.omega + b.com.cross(p.linear);
  return p;
}

double body_kinetic_energy(const RigidBodyState& b) {
  return 0.5 * b.mass * b.velocity.squaredNorm() + 0.5 * b.omega.dot(b.I_world * b.omega);
}

Vector6d body_twist_at(const RigidBodyState& b, const Vector3d& p) {
  Vector6d V;
  V.head<3>() = b.omega;
  V.tail<3>() = b.velocity + b.omega.cross(p - b.com);
  return V;
}

Matrix6d body_inverse_inertia_at(const RigidBodyState& b, const Vector3d& p) {
  // Impulse [n; f] at p: at the centre of mass f and n_c = n + r x f, r = p - com; then
  //   d omega = I^-1 (n + [r] f),  d v_p = f / m + d omega x r = f / m - [r] d omega.
  const Matrix3d Iinv = b.I_world.inverse();
  const Matrix3d Rx = skew(p - b.com);
  Matrix6d G;
  G.topLeftCorner<3, 3>() = Iinv;
  G.topRightCorner<3, 3>() = Iinv * Rx;
  G.bottomLeftCorner<3, 3>() = -Rx * Iinv;
  G.bottomRightCorner<3, 3>() = Matrix3d::Identity() / b.mass - Rx * Iinv * Rx;
  return G;
}

void apply_body_impulse(RigidBodyState& b, const Vector3d& p, const Vector6d& impulse) {
  const Vector3d f = impulse.tail<3>();
  const Vector3d n_c = impulse.head<3>() + (p - b.com).cross(f);
  b.velocity += f / b.mass;
  b.omega += b.I_world.ldlt().solve(n_c);
}

bool weld_impulse(const Matrix6d& G_robot, const Matrix6d& G_target, const Vector6d& dV, Vector6d& Lambda) {
  Matrix6d G = G_robot + G_target;
  G = 0.5 * (G + G.transpose());  // symmetric to round-off
  const Eigen::LLT<Matrix6d> llt(G);
  if (llt.info() != Eigen::Success) {
    Lambda.setConstant(std::numeric_limits<double>::quiet_NaN());
    return false;
  }
  Lambda = llt.solve(-dV);
  return true;
}

Matrix6d robot_inverse_inertia_at(const SpatialModel& m, const VecQ& q, int frame, const Vector3d& offset,
                                  SpatialWorkspace& ws) {
  forward_kinematics(m, q, ws);
  mass_matrix(m, q, ws);
  frame_jacobian(m, ws, frame, offset, ws.jac_frame);
  ws.llt.compute(ws.H);
  // H^-1 J^T column by column (6 solves on fixed-capacity storage).
  Mat6V HinvJt_t(6, m.nv());
  for (int i = 0; i < 6; ++i) {
    ws.rhs = ws.jac_frame.row(i).transpose();
    ws.llt.solveInPlace(ws.rhs);
    HinvJt_t.row(i) = ws.rhs.transpose();
  }
  Matrix6d G = ws.jac_frame * HinvJt_t.transpose();
  return 0.5 * (G + G.transpose());
}

WeldResult weld(const SpatialModel& m, const VecQ& q, VecV& v, int frame, const Vector3d& offset,
                RigidBodyState& target, SpatialWorkspace& ws) {
  WeldResult w;
  forward_kinematics(m, q, v, ws);
  const PointState ee = frame_point(m, ws, frame, offset);
  w.point = ee.position;
  Vector6d V_ee;
  V_ee.head<3>() = ws.v_body[m.frames[frame].body].head<3>();
  V_ee.tail<3>() = ee.velocity;
  w.relative_twist = V_ee - body_twist_at(target, w.point);
  w.energy_before = kinetic_energy(m, q, v, ws) + body_kinetic_energy(target);
  const Matrix6d G_r = robot_inverse_inertia_at(m, q, frame, offset, ws);  // leaves ws.llt = LLT(H), ws.jac_frame
  if (ws.llt.info() != Eigen::Success) return w;
  w.ok = weld_impulse(G_r, body_inverse_inertia_at(target, w.point), w.relative_twist, w.impulse);
  if (!w.ok) return w;
  // The joints passive: H dv = J^T Lambda.
  ws.rhs.noalias() = ws.jac_frame.transpose() * w.impulse;
  ws.llt.solveInPlace(ws.rhs);
  v += ws.rhs;
  apply_body_impulse(target, w.point, -w.impulse);
  w.energy_after = kinetic_energy(m, q, v, ws) + body_kinetic_energy(target);
  return w;
}

void attach_to_link(BodyInertia& link, double mass, const Vector3d& com_b, const Matrix3d& I_b) {
  const double M = link.mass + mass;
  const Vector3d c = (link.mass * link.com + mass * com_b) / M;
  auto shift = [](double m, const Vector3d& d) {  // parallel axis: m (|d|^2 1 - d d^T)
    return Matrix3d(m * (d.squaredNorm() * Matrix3d::Identity() - d * d.transpose()));
  };
  link.I_com = link.I_com + shift(link.mass, link.com - c) + I_b + shift(mass, com_b - c);
  link.I_com = 0.5 * (link.I_com + link.I_com.transpose());
  link.com = c;
  link.mass = M;
}

}  // namespace capture::spatial
