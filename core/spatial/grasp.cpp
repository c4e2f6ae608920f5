// The rigid grasp's impulse and the composite link (core/spatial/grasp.h).
#include "core/spatial/grasp.h"

#include <Eigen/Eigenvalues>
#include <cmath>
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

Matrix3d left_jacobian_inverse(const Vector3d& phi) {
  const double th = phi.norm();
  const Matrix3d P = skew(phi);
  // I - 1/2 [phi] + (1/th^2 - (1 + cos th) / (2 th sin th)) [phi]^2; the coefficient's series near 0.
  const double c = th < 1e-4 ? 1.0 / 12.0 + th * th / 720.0
                             : 1.0 / (th * th) - (1.0 + std::cos(th)) / (2.0 * th * std::sin(th));
  return Matrix3d::Identity() - 0.5 * P + c * P * P;
}

SpringWrench spring_wrench(const GraspOptions& g, const SpringRest& rest, const RigidBodyState& body,
                           const Vector3d& p_e, const Matrix3d& R_ee, const Vector3d& v_e, const Vector3d& w_e) {
  SpringWrench w;
  const Matrix3d R_t = body.orientation.toRotationMatrix();
  const Matrix3d Rg = R_t * rest.R_body;                 // rest frame axes, world
  const Vector3d p_rest = body.com + R_t * rest.r_body;  // [m] rest frame origin, world
  const Vector3d e = Rg.transpose() * (p_e - p_rest);
  const Quaterniond q_rel(Rg.transpose() * R_ee * rest.R_rel0.transpose());  // R_g*^T R_ee against its rest
  Eigen::AngleAxisd aa(q_rel);
  Vector3d phi = aa.angle() * aa.axis();
  if (aa.angle() > M_PI) phi = (aa.angle() - 2.0 * M_PI) * aa.axis();
  const Vector3d v_rel = v_e - (body.velocity + body.omega.cross(p_e - body.com));
  const Vector3d w_rel = w_e - body.omega;
  const Vector3d Ke = g.stiffness.cwiseProduct(e), Kphi = g.angular_stiffness.cwiseProduct(phi);
  const Vector3d Fd = Rg * g.damping.cwiseProduct(Rg.transpose() * v_rel);
  const Vector3d Nd = Rg * g.angular_damping.cwiseProduct(Rg.transpose() * w_rel);
  w.force = Rg * Ke + Fd;
  w.moment = Rg * (left_jacobian_inverse(phi).transpose() * Kphi) + Nd;
  w.potential = 0.5 * e.dot(Ke) + 0.5 * phi.dot(Kphi);
  w.damper_power = Fd.dot(v_rel) + Nd.dot(w_rel);
  return w;
}

RigidBodyState rigid_body(const FreeBodyState& s, double mass, const Matrix3d& I_body) {
  RigidBodyState b;
  b.mass = mass;
  b.orientation = Quaterniond(s.quat_wxyz[0], s.quat_wxyz[1], s.quat_wxyz[2], s.quat_wxyz[3]).normalized();
  const Matrix3d R = b.orientation.toRotationMatrix();
  b.I_world = R * I_body * R.transpose();
  b.com = s.com;
  b.velocity = s.velocity;
  b.omega = R * s.omega_body;
  return b;
}

void free_body_rate(const FreeBodyState& s, double mass, const Matrix3d& I_body, const Matrix3d& I_body_inv,
                    const Vector3d& F, const Vector3d& p, const Vector3d& N, FreeBodyState& rate) {
  const Eigen::Vector4d& q = s.quat_wxyz;
  const Vector3d& w = s.omega_body;
  // The world moment about the centre of mass into the body frame by the stage's (unnormalised) quaternion.
  const Matrix3d R = Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  const Vector3d N_body = R.transpose() * (N + (p - s.com).cross(F));
  rate.com = s.velocity;
  rate.velocity = F / mass;
  rate.quat_wxyz << 0.5 * (-q[1] * w.x() - q[2] * w.y() - q[3] * w.z()),
      0.5 * (q[0] * w.x() + q[2] * w.z() - q[3] * w.y()),
      0.5 * (q[0] * w.y() + q[3] * w.x() - q[1] * w.z()),
      0.5 * (q[0] * w.z() + q[1] * w.y() - q[2] * w.x());
  rate.omega_body = I_body_inv * (N_body - w.cross(I_body * w));
  rate.actuator_work = 0.0;
  rate.damper_loss = 0.0;
}

FreeBodyState axpy(const FreeBodyState& y, double h, const FreeBodyState& r) {
  FreeBodyState o;
  o.com = y.com + h * r.com;
  o.velocity = y.velocity + h * r.velocity;
  o.quat_wxyz = y.quat_wxyz + h * r.quat_wxyz;
  o.omega_body = y.omega_body + h * r.omega_body;
  o.actuator_work = y.actuator_work + h * r.actuator_work;
  o.damper_loss = y.damper_loss + h * r.damper_loss;
  return o;
}

void spring_rates(const GraspOptions& g, const Matrix3d& R_grasp, const Matrix6d& G, int which, double& omega_max,
                  double& damping_rate) {
  Matrix6d K = Matrix6d::Zero(), D = Matrix6d::Zero();
  const bool lin = which != 2, ang = which != 1;
  if (ang) {
    K.topLeftCorner<3, 3>() = R_grasp * g.angular_stiffness.asDiagonal() * R_grasp.transpose();
    D.topLeftCorner<3, 3>() = R_grasp * g.angular_damping.asDiagonal() * R_grasp.transpose();
  }
  if (lin) {
    K.bottomRightCorner<3, 3>() = R_grasp * g.stiffness.asDiagonal() * R_grasp.transpose();
    D.bottomRightCorner<3, 3>() = R_grasp * g.damping.asDiagonal() * R_grasp.transpose();
  }
  const Eigen::LLT<Matrix6d> llt(0.5 * (G + G.transpose()));
  const Matrix6d L = llt.matrixL();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> ek(L.transpose() * K * L, Eigen::EigenvaluesOnly);
  const Eigen::SelfAdjointEigenSolver<Matrix6d> ed(L.transpose() * D * L, Eigen::EigenvaluesOnly);
  omega_max = std::sqrt(std::max(0.0, ek.eigenvalues().maxCoeff()));
  damping_rate = std::max(0.0, ed.eigenvalues().maxCoeff());
}

}  // namespace capture::spatial
