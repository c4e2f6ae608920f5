// Joint losses (core/spatial/model.h, docs/robots.md): viscous damping and
// the smooth Coulomb law tau = -d qd - f tanh(qd / v_s) as internal torques.
// Coulomb friction against its closed form on a single joint whose bodies'
// centres of mass lie on its axis; momentum conserved and energy dissipated
// with losses on a random tree; the inverse dynamics compensates them. (The
// damping against MuJoCo: test_spatial_mujoco, DampingAgreesWithMujoco.)
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/spatial/dynamics.h"
#include "tests/spatial_random.h"
#include "urdf/urdf_loader.h"

namespace capture {
namespace {

using spatial::SpatialModel;
using spatial::SpatialWorkspace;
using spatial::VecQ;
using spatial::VecV;
using Eigen::Matrix3d;
using Eigen::Vector3d;

/// A base and one body on a revolute joint about z through both centres of
/// mass, principal axes along z: the motion stays a spin about z and
/// I_red qdd = tau with 1/I_red = 1/Iz_base + 1/Iz_body.
SpatialModel coaxial_pair(double Iz_base, double Iz_body, double friction, double v_s) {
  SpatialModel m;
  m.name = "coaxial";
  m.n = 1;
  m.parent = {-1, 0};
  m.body_names = {"base", "rotor"};
  m.joint_names = {"", "spin"};
  m.joint_type = {spatial::JointType::kRevolute, spatial::JointType::kRevolute};
  m.X_tree.resize(2);
  m.X_tree[1].p = Vector3d(0, 0, 0.4);
  m.axis = {Vector3d::Zero(), Vector3d::UnitZ()};
  m.limits.resize(2);
  m.inertia.resize(2);
  m.inertia[0].mass = 50.0;
  m.inertia[0].com = Vector3d(0, 0, -0.1);
  m.inertia[0].I_com = Vector3d(4.0, 5.0, Iz_base).asDiagonal();
  m.inertia[1].mass = 3.0;
  m.inertia[1].com = Vector3d(0, 0, 0.3);
  m.inertia[1].I_com = Vector3d(0.2, 0.3, Iz_body).asDiagonal();
  m.frames = {{"base", 0, {}}, {"rotor", 1, {}}};
  m.damping = {0.0, 0.0};
  m.friction = {0.0, friction};
  m.friction_smoothing_velocity = v_s;
  return m;
}

/// One RK4 step of (q, v) under constant joint torques tau (configuration
/// stages by the exponential map of the stage velocities, as the simulator).
void rk4(const SpatialModel& m, SpatialWorkspace& ws, VecQ& q, VecV& v, const VecV& tau, double h) {
  VecQ qs = q;
  VecV vs = v, a[4], vel[4];
  const double c[4] = {0.0, 0.5, 0.5, 1.0};
  for (int k = 0; k < 4; ++k) {
    if (k > 0) {
      spatial::integrate_config(m, q, vel[k - 1], c[k] * h, qs);
      vs = v + c[k] * h * a[k - 1];
    }
    vel[k] = vs;
    spatial::forward_dynamics(m, qs, vs, tau, ws);
    a[k] = ws.vdot;
  }
  const VecV vbar = (vel[0] + 2 * vel[1] + 2 * vel[2] + vel[3]) / 6.0;
  const VecV abar = (a[0] + 2 * a[1] + 2 * a[2] + a[3]) / 6.0;
  VecQ qn;
  spatial::integrate_config(m, q, vbar, h, qn);
  q = qn;
  v += h * abar;
}

TEST(JointLosses, CoulombAccelerationIsItsClosedForm) {
  const double Izb = 6.0, Iz1 = 0.5, f = 2.0, v_s = 0.02;
  const SpatialModel m = coaxial_pair(Izb, Iz1, f, v_s);
  const double I_red = 1.0 / (1.0 / Izb + 1.0 / Iz1);
  SpatialWorkspace ws(m);
  for (const double qd : {-3.0, -0.05, -0.01, 0.0, 0.003, 0.02, 1.5}) {
    VecQ q = VecQ::Zero(m.nq());
    q[3] = 1.0;
    q[7] = 0.7;
    VecV v = VecV::Zero(m.nv());
    v[5] = -0.2 * qd;  // the base's spin about z (world z = joint axis at identity attitude)
    v[6] = qd;
    VecV tau = VecV::Zero(1);
    spatial::forward_dynamics(m, q, v, tau, ws);
    const double qdd = -f * std::tanh(qd / v_s) / I_red;
    EXPECT_NEAR(ws.vdot[6], qdd, 1e-12 * (1.0 + std::abs(qdd))) << "qd " << qd;
    EXPECT_NEAR(ws.vdot[5], f * std::tanh(qd / v_s) / Izb, 1e-12) << "the base takes the reaction, qd " << qd;
    EXPECT_LE(ws.vdot.head<5>().norm(), 1e-12) << "no other motion, qd " << qd;
  }
}

TEST(JointLosses, CoulombSpinDownFollowsItsClosedForm) {
  // I_red qdd = -f tanh(qd / v_s)  =>  qd(t) = v_s asinh(sinh(qd0 / v_s) exp(-f t / (I_red v_s))):
  // nearly the sign law's straight line qd0 - f t / I_red, rounded off near rest.
  const double Izb = 6.0, Iz1 = 0.5, f = 0.2, v_s = 0.05;
  const SpatialModel m = coaxial_pair(Izb, Iz1, f, v_s);
  const double I_red = 1.0 / (1.0 / Izb + 1.0 / Iz1);
  SpatialWorkspace ws(m);
  VecQ q = VecQ::Zero(m.nq());
  q[3] = 1.0;
  VecV v = VecV::Zero(m.nv());
  const double qd0 = 1.0;
  v[6] = qd0;
  v[5] = -qd0 * Iz1 / (Izb + Iz1);  // zero total angular momentum
  const VecV tau = VecV::Zero(1);
  const double h = 1e-3;
  double worst = 0.0;
  for (int k = 1; k <= 3000; ++k) {
    rk4(m, ws, q, v, tau, h);
    const double t = k * h;
    const double exact = v_s * std::asinh(std::sinh(qd0 / v_s) * std::exp(-f * t / (I_red * v_s)));
    worst = std::max(worst, std::abs(v[6] - exact));
  }
  // By t = 3 s the joint has (nearly) stopped: the sign law stops at I_red qd0 / f = 2.3 s, the
  // smooth law then decays at f / (I_red v_s) = 8.7 1/s.
  EXPECT_LT(std::abs(v[6]), 1e-4 * qd0);
  EXPECT_LT(worst, 1e-9) << "RK4 against the closed form";
  std::printf("[ figure ] Coulomb spin-down, RK4 dt 1 ms vs closed form: max |qd error| %.2e rad/s\n", worst);
}

TEST(JointLosses, MomentumConservedAndEnergyDissipatedWithLosses) {
  SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  ASSERT_TRUE(urdf_io::load_urdf(test::random_tree_urdf(5, 8, 50.0), m, errors));
  m.damping.assign(m.n + 1, 0.0);
  m.friction.assign(m.n + 1, 0.0);
  for (int i = 1; i <= m.n; ++i) {
    m.damping[i] = 0.05 * i;
    m.friction[i] = 0.1 + 0.02 * i;
  }
  m.friction_smoothing_velocity = 0.5;
  SpatialWorkspace ws(m);
  VecQ q = VecQ::Zero(m.nq());
  q[3] = 1.0;
  VecV v = VecV::Zero(m.nv());
  for (int k = 0; k < m.nv(); ++k) v[k] = 0.3 * std::sin(1.0 + k);
  const VecV tau = VecV::Zero(m.n);
  // Exactly: the forward dynamics' accelerations leave no wrench on the base
  // from outside (the base rows of H vdot + c vanish), so dP/dt = 0.
  {
    spatial::forward_dynamics(m, q, v, tau, ws);
    const VecV vdot = ws.vdot;
    VecV gen(m.nv());
    spatial::rnea(m, q, v, vdot, ws, gen);
    EXPECT_LE(gen.head<6>().norm(), 1e-12 * (1.0 + gen.tail(m.n).norm())) << gen.transpose();
    EXPECT_GT(gen.tail(m.n).norm(), 0.01) << "the joints carry the losses";
  }
  const spatial::Momentum p0 = spatial::momentum_about_com(m, q, v, ws);
  const double scale = p0.linear.norm() + p0.angular.norm();
  double energy = spatial::kinetic_energy(m, q, v, ws);
  const double energy0 = energy;
  double drift = 0.0;
  bool monotone = true;
  for (int k = 0; k < 2000; ++k) {
    rk4(m, ws, q, v, tau, 1e-3);
    const spatial::Momentum p = spatial::momentum_about_com(m, q, v, ws);
    drift = std::max(drift, ((p.linear - p0.linear).norm() + (p.angular - p0.angular).norm()) / scale);
    const double e = spatial::kinetic_energy(m, q, v, ws);
    monotone = monotone && e <= energy * (1.0 + 1e-12);
    energy = e;
  }
  EXPECT_LT(drift, 5e-9) << "momentum is conserved (to RK4's truncation): the losses are internal torques";
  EXPECT_TRUE(monotone) << "the losses never add energy";
  EXPECT_LT(energy, 0.99 * energy0) << "and they take some out";
  std::printf("[ figure ] losses on a random 8-joint tree, 2 s: momentum drift %.2e (relative), energy %.4g -> %.4g J\n",
              drift, energy0, energy);
}

TEST(JointLosses, InverseDynamicsCompensatesTheLosses) {
  SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  ASSERT_TRUE(urdf_io::load_urdf(test::random_tree_urdf(9, 6, 20.0), m, errors));
  m.damping.assign(m.n + 1, 0.4);
  m.friction.assign(m.n + 1, 0.3);
  m.damping[0] = m.friction[0] = 0.0;
  SpatialWorkspace ws(m);
  VecQ q = VecQ::Zero(m.nq());
  q[3] = 1.0;
  for (int i = 0; i < m.n; ++i) q[7 + i] = 0.2 * i;
  VecV v = VecV::Zero(m.nv());
  for (int k = 0; k < m.nv(); ++k) v[k] = 0.5 * std::cos(2.0 + k);
  VecV qdd(m.n);
  for (int i = 0; i < m.n; ++i) qdd[i] = 0.3 - 0.1 * i;
  spatial::inverse_dynamics_free_floating(m, q, v, qdd, ws);
  const VecV tau = ws.tau;
  spatial::forward_dynamics(m, q, v, tau, ws);
  EXPECT_LE((ws.vdot.tail(m.n) - qdd).norm(), 1e-10 * qdd.norm());
  // Lossless, the same accelerations need other torques: the difference is the losses.
  SpatialModel lossless = m;
  lossless.damping.clear();
  lossless.friction.clear();
  SpatialWorkspace w2(lossless);
  spatial::inverse_dynamics_free_floating(lossless, q, v, qdd, w2);
  for (int i = 1; i <= m.n; ++i) {
    const double w = v[5 + i];
    EXPECT_NEAR(tau[i - 1] - w2.tau[i - 1], 0.4 * w + 0.3 * std::tanh(w / m.friction_smoothing_velocity), 1e-10);
  }
}

}  // namespace
}  // namespace capture
