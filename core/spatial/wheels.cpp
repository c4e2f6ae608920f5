// Reaction wheels and the attitude controller: see wheels.h.
#include "core/spatial/wheels.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace capture::spatial {

const char* to_string(PostCaptureMethod m) {
  switch (m) {
    case PostCaptureMethod::kReactionless: return "REACTIONLESS";
    case PostCaptureMethod::kDistributed: return "DISTRIBUTED";
    default: return "HOLD";
  }
}

double reaction_scale(const Vector3d& T0, const Vector3d& T1, double cap) {
  if (!(T1.norm() > cap)) return 1.0;
  const Vector3d d = T1 - T0;
  if (!(T0.norm() < cap))  // over the bound already at qdd = 0: the s in [0, 1] that lowers |T| the most
    return d.squaredNorm() > 0.0 ? std::clamp(-T0.dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  // |T0 + s d|^2 = cap^2 with |T0| < cap < |T0 + d|: the one root in (0, 1).
  const double a = d.squaredNorm(), b = T0.dot(d), c = T0.squaredNorm() - cap * cap;
  return std::clamp((-b + std::sqrt(b * b - a * c)) / a, 0.0, 1.0);
}

std::vector<ReactionWheel> default_wheels() {
  std::vector<ReactionWheel> w(3);
  for (int i = 0; i < 3; ++i) w[i].axis = Vector3d::Unit(i);
  return w;
}

void WheelAssembly::init(const std::vector<ReactionWheel>& w) {
  nw = static_cast<int>(w.size());
  A.setZero(3, nw);
  J.setZero(nw);
  max_torque.setZero(nw);
  max_speed.setZero(nw);
  for (int i = 0; i < nw; ++i) {
    A.col(i) = w[i].axis;
    J[i] = w[i].inertia;
    max_torque[i] = w[i].max_torque;
    max_speed[i] = w[i].max_speed;
  }
  const Matrix3d AAt = A * A.transpose();  // invertible: the scenario layer refuses axes that do not span 3D
  A_pinv = A.transpose() * AAt.inverse();
}

Vector3d WheelAssembly::momentum(const Matrix3d& R, const VecW& Omega) const {
  return R * (A * J.cwiseProduct(Omega));
}

double WheelAssembly::energy(const Matrix3d& R, const Vector3d& omega, const VecW& Omega) const {
  return omega.dot(momentum(R, Omega)) + 0.5 * J.dot(Omega.cwiseAbs2());
}

void WheelWorkspace::init(int nv) {
  Hp.setZero(nv, nv);
  rhs.setZero(nv);
  llt.compute(MatV::Identity(nv, nv));
}

bool wheel_dynamics(const WheelAssembly& w, const Matrix3d& R, const Vector3d& omega, const VecW& Omega, bool driven,
                    const MatV& H, VecV& vdot, VecW& tau, VecW& Omegadot, WheelWorkspace& ws) {
  const Mat3W A_W = R * w.A;
  // The generalized force the wheels add to the base's angular rows: -(omega x h_r) - A_W tau when driven.
  Vector3d g = -omega.cross(A_W * w.J.cwiseProduct(Omega));
  ws.Hp = H;
  if (driven) {
    g.noalias() -= A_W * tau;
    ws.Hp.block<3, 3>(3, 3).noalias() -= A_W * w.J.asDiagonal() * A_W.transpose();
  }
  ws.rhs.noalias() = H * vdot;  // f: the locked-wheel equations' forces
  ws.rhs.segment<3>(3) += g;
  ws.llt.compute(ws.Hp);
  if (ws.llt.info() != Eigen::Success) {
    vdot.setConstant(std::numeric_limits<double>::quiet_NaN());
    return false;
  }
  vdot = ws.llt.solve(ws.rhs);
  const VecW axial = A_W.transpose() * vdot.segment<3>(3);  // a_i^W . omegadot
  if (driven) {
    Omegadot = tau.cwiseQuotient(w.J) - axial;
  } else {
    Omegadot.setZero(w.nw);
    tau = w.J.cwiseProduct(axial);
  }
  return true;
}

Vector3d attitude_error_body(const Quaterniond& q, const Quaterniond& q_ref) {
  const Quaterniond d = q_ref.conjugate() * q;
  return (d.w() < 0.0 ? -2.0 : 2.0) * d.vec();
}

void wheel_command(const WheelAssembly& w, const AttitudeControlOptions& o, const Matrix3d& I_b,
                   const Vector3d& e_body, const Vector3d& omega_body, const VecW& Omega, WheelCommand& out) {
  out.T_asked = -I_b * (o.kp * e_body + o.kd * omega_body);
  out.tau_asked = -w.A_pinv * out.T_asked;
  out.tau = out.tau_asked;
  out.speed_wheel = -1;
  for (int i = 0; i < w.nw; ++i)
    if (std::abs(Omega[i]) >= w.max_speed[i] && out.tau[i] * Omega[i] > 0.0) {
      out.tau[i] = 0.0;
      if (out.speed_wheel < 0) out.speed_wheel = i;
    }
  out.torque_scale = 1.0;
  out.torque_wheel = -1;
  for (int i = 0; i < w.nw; ++i) {
    const double need = std::abs(out.tau[i]);
    if (need > w.max_torque[i] && w.max_torque[i] / need < out.torque_scale) {
      out.torque_scale = w.max_torque[i] / need;
      out.torque_wheel = i;
    }
  }
  if (out.torque_wheel >= 0) out.tau *= out.torque_scale;
}

}  // namespace capture::spatial
