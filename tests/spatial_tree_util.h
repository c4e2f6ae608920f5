// Test helpers for the spatial dynamics: random kinematic trees built
// directly as SpatialModel (no URDF), random states, an independent
// classical-vector kinematics (no Plücker algebra) and an RK4 step.
#pragma once

#include <random>

#include "core/spatial/dynamics.h"

namespace capture::spatial::test {

struct TreeOptions {
  int n = 7;                  ///< moving joints
  double chain_bias = 0.6;    ///< probability that joint i hangs on body i-1
  double prismatic = 0.25;    ///< probability of a prismatic joint
  double mass_min = 0.1;      ///< [kg] masses log-uniform in [mass_min, mass_max]
  double mass_max = 100.0;    ///< 1:1000
};

inline Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  return Quaterniond(N(rng), N(rng), N(rng), N(rng)).normalized().toRotationMatrix();
}

inline Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  return Vector3d(N(rng), N(rng), N(rng)).normalized();
}

/// A body of a box's inertia (valid: triangle inequality), mass m, at a random orientation.
inline BodyInertia random_inertia(double mass, std::mt19937& rng) {
  std::uniform_real_distribution<double> L(0.05, 1.0), C(-0.3, 0.3);
  const double a = L(rng), b = L(rng), c = L(rng);
  const Eigen::Vector3d d(b * b + c * c, a * a + c * c, a * a + b * b);
  const Matrix3d R = random_rotation(rng);
  BodyInertia B;
  B.mass = mass;
  B.com = Vector3d(C(rng), C(rng), C(rng));
  B.I_com = R * (mass / 12.0 * d).asDiagonal() * R.transpose();
  return B;
}

/// A random tree: parent[i] < i, random axes, placements, inertias, some
/// prismatic joints; one frame per body plus one offset frame per body.
inline SpatialModel random_tree(const TreeOptions& o, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0), P(-0.6, 0.6);
  auto mass = [&] { return o.mass_min * std::pow(o.mass_max / o.mass_min, U(rng)); };
  SpatialModel m;
  m.name = "random_tree";
  m.n = o.n;
  const int nb = o.n + 1;
  m.parent.assign(nb, -1);
  m.inertia.resize(nb);
  m.body_names.resize(nb);
  m.joint_names.resize(nb);
  m.joint_type.assign(nb, JointType::kRevolute);
  m.X_tree.resize(nb);
  m.axis.assign(nb, Vector3d::UnitZ());
  m.limits.resize(nb);
  m.inertia[0] = random_inertia(10.0 * mass(), rng);
  m.body_names[0] = "base";
  for (int i = 1; i < nb; ++i) {
    m.parent[i] = (U(rng) < o.chain_bias) ? i - 1 : static_cast<int>(U(rng) * i) % i;
    m.joint_type[i] = U(rng) < o.prismatic ? JointType::kPrismatic : JointType::kRevolute;
    m.X_tree[i].R = random_rotation(rng);
    m.X_tree[i].p = Vector3d(P(rng), P(rng), P(rng));
    m.axis[i] = random_unit(rng);
    m.inertia[i] = random_inertia(mass(), rng);
    m.body_names[i] = "link" + std::to_string(i);
    m.joint_names[i] = "joint" + std::to_string(i);
  }
  for (int i = 0; i < nb; ++i) {
    m.frames.push_back(Frame{m.body_names[i], i, Placement{}});
    Placement off;
    off.R = random_rotation(rng);
    off.p = Vector3d(P(rng), P(rng), P(rng));
    m.frames.push_back(Frame{m.body_names[i] + "_tip", i, off});
  }
  return m;
}

struct State {
  VecQ q;
  VecV v;
};

inline State random_state(const SpatialModel& m, std::mt19937& rng, double vscale = 1.0) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  State s;
  s.q.resize(m.nq());
  s.v.resize(m.nv());
  for (int k = 0; k < 3; ++k) s.q[k] = U(rng);
  const Quaterniond qb(random_rotation(rng));
  s.q[3] = qb.w(), s.q[4] = qb.x(), s.q[5] = qb.y(), s.q[6] = qb.z();
  for (int i = 1; i <= m.n; ++i) s.q[6 + i] = (m.joint_type[i] == JointType::kRevolute ? 3.0 : 0.4) * U(rng);
  for (int k = 0; k < m.nv(); ++k) s.v[k] = vscale * U(rng);
  return s;
}

/// Classical kinematics of one body, world: rotation, frame origin, angular
/// velocity, velocity of the frame origin, CoM position and velocity.
struct BodyKin {
  Matrix3d R = Matrix3d::Identity();
  Vector3d p = Vector3d::Zero(), omega = Vector3d::Zero(), v = Vector3d::Zero();
  Vector3d com = Vector3d::Zero(), v_com = Vector3d::Zero();
};

/// Independent of the library's spatial algebra: Eigen transforms for the
/// poses, omega_i = omega_p + a qd and v_i = v_p + omega_p x (p_i - p_p) (+ a qd)
/// for the velocities.
inline std::vector<BodyKin> classical_kinematics(const SpatialModel& m, const VecQ& q, const VecV& v) {
  std::vector<BodyKin> K(m.n + 1);
  K[0].R = Quaterniond(q[3], q[4], q[5], q[6]).normalized().toRotationMatrix();
  K[0].p = q.head<3>();
  K[0].v = v.head<3>();
  K[0].omega = v.segment<3>(3);
  for (int i = 1; i <= m.n; ++i) {
    const BodyKin& P = K[m.parent[i]];
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = P.R;
    T.translation() = P.p;
    Eigen::Isometry3d J = Eigen::Isometry3d::Identity();
    J.linear() = m.X_tree[i].R;
    J.translation() = m.X_tree[i].p;
    T = T * J;
    const double qi = q[6 + i], qd = v[5 + i];
    const bool rev = m.joint_type[i] == JointType::kRevolute;
    if (rev)
      T.rotate(Eigen::AngleAxisd(qi, m.axis[i]));
    else
      T.translate(qi * m.axis[i]);
    BodyKin& B = K[i];
    B.R = T.linear();
    B.p = T.translation();
    const Vector3d a = B.R * m.axis[i];
    B.omega = P.omega + (rev ? Vector3d(a * qd) : Vector3d::Zero());
    B.v = P.v + P.omega.cross(B.p - P.p) + (rev ? Vector3d::Zero() : Vector3d(a * qd));
  }
  for (int i = 0; i <= m.n; ++i) {
    BodyKin& B = K[i];
    B.com = B.R * m.inertia[i].com + B.p;
    B.v_com = B.v + B.omega.cross(B.com - B.p);
  }
  return K;
}

/// Per body [angular momentum about the world origin; linear momentum], world.
inline Vector6d body_momentum(const SpatialModel& m, const BodyKin& B, int i) {
  const BodyInertia& I = m.inertia[i];
  const Matrix3d I_W = B.R * I.I_com * B.R.transpose();
  Vector6d h;
  h.tail<3>() = I.mass * B.v_com;
  h.head<3>() = B.com.cross(h.tail<3>()) + I_W * B.omega;
  return h;
}

inline double body_energy(const SpatialModel& m, const BodyKin& B, int i) {
  const BodyInertia& I = m.inertia[i];
  const Matrix3d I_W = B.R * I.I_com * B.R.transpose();
  return 0.5 * I.mass * B.v_com.squaredNorm() + 0.5 * B.omega.dot(I_W * B.omega);
}

/// One RK4 step of (q, v) from time t under joint forces tau_of(t, tau)
/// (fills tau, n), quaternion renormalised.
template <class TauOf>
void rk4_step_t(const SpatialModel& m, SpatialWorkspace& ws, TauOf tau_of, double t0, double h, State& s) {
  VecQ kq[4];
  VecV kv[4];
  VecV tau(m.n);
  State t = s;
  const double c[4] = {0.0, 0.5, 0.5, 1.0};
  for (int k = 0; k < 4; ++k) {
    if (k > 0) {
      t.q = s.q + c[k] * h * kq[k - 1];
      t.v = s.v + c[k] * h * kv[k - 1];
    }
    tau_of(t0 + c[k] * h, tau);
    config_rate(m, t.q, t.v, kq[k]);
    forward_dynamics(m, t.q, t.v, tau, ws);
    kv[k] = ws.vdot;
  }
  s.q += h / 6.0 * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3]);
  s.v += h / 6.0 * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3]);
  s.q.segment<4>(3).normalize();
}

/// One RK4 step under constant joint forces tau (n).
inline void rk4_step(const SpatialModel& m, SpatialWorkspace& ws, const VecV& tau, double h, State& s) {
  rk4_step_t(m, ws, [&](double, VecV& out) { out = tau; }, 0.0, h, s);
}

}  // namespace capture::spatial::test
