// A perturbed plant, checked against MuJoCo 2.2.2 given the plant's
// parameters independently. The engine runs LSE on the nominal model and
// integrates the plant; MuJoCo loads the NOMINAL robot (tests/mujoco_util.h
// for the planar robot, tests/mujoco_spatial_util.h for the URDF one) and the
// test applies the deviations in MuJoCo's own representation (body_mass,
// body_ipos, body_inertia + body_iquat principal axes). At sampled trajectory
// rows, MuJoCo's forward dynamics of the row's state and applied torques must
// give the row's accelerations and the reaction on the base (the base's
// Newton-Euler from MuJoCo's inertial data and accelerations), and MuJoCo's
// momentum of the rows (from its bodies' velocities) must be conserved. The unmodified
// nominal MuJoCo model disagrees with the same rows: the check discriminates.
#include <gtest/gtest.h>

#include <mujoco/mujoco.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <string>
#include <vector>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/mujoco_spatial_util.h"
#include "tests/mujoco_util.h"
#include "tests/test_plant_util.h"

namespace capture {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

using test::PlanarRows;
using test::SpatialRows;
v1::Scenario load(const std::string& rel) { return test::load_source_scenario(rel); }

/// One body's deviation, as the test writes it into the scenario and into MuJoCo.
struct Dev {
  std::string body;
  double mass_rel = 0, mass_off = 0, inertia_rel = 0;
  Vector3d com = Vector3d::Zero();
  Matrix3d I_off = Matrix3d::Zero();  ///< symmetric
};

void write(v1::Scenario& s, const std::vector<Dev>& devs) {
  for (const Dev& d : devs) {
    auto* b = s.mutable_plant()->add_bodies();
    b->set_body(d.body);
    if (d.mass_rel != 0) b->set_mass_relative(d.mass_rel);
    if (d.mass_off != 0) b->set_mass_offset(d.mass_off);
    if (d.inertia_rel != 0) b->set_inertia_relative(d.inertia_rel);
    if (!d.com.isZero()) {
      b->mutable_com_offset()->set_x(d.com.x());
      b->mutable_com_offset()->set_y(d.com.y());
      b->mutable_com_offset()->set_z(d.com.z());
    }
    if (!d.I_off.isZero()) {
      auto* o = b->mutable_inertia_offset();
      o->set_ixx(d.I_off(0, 0));
      o->set_iyy(d.I_off(1, 1));
      o->set_izz(d.I_off(2, 2));
      o->set_ixy(d.I_off(0, 1));
      o->set_ixz(d.I_off(0, 2));
      o->set_iyz(d.I_off(1, 2));
    }
  }
  EXPECT_EQ(test::errors_of(s), "");
}

/// MuJoCo body b becomes the plant's body: mass, CoM in the body frame, and
/// the inertia about the CoM re-diagonalised into body_inertia / body_iquat.
void apply_in_mujoco(mjModel* m, int b, const Dev& d) {
  m->body_mass[b] = m->body_mass[b] * (1.0 + d.mass_rel) + d.mass_off;
  for (int k = 0; k < 3; ++k) m->body_ipos[3 * b + k] += d.com[k];
  const mjtNum* q = m->body_iquat + 4 * b;
  const Matrix3d R = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
  const Matrix3d I = R * Vector3d(m->body_inertia + 3 * b).asDiagonal() * R.transpose() * (1.0 + d.inertia_rel) + d.I_off;
  const Eigen::SelfAdjointEigenSolver<Matrix3d> es(I);
  Matrix3d V = es.eigenvectors();
  if (V.determinant() < 0) V.col(2) *= -1.0;
  const Eigen::Quaterniond qn(V);
  for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] = es.eigenvalues()[k];
  m->body_iquat[4 * b] = qn.w();
  m->body_iquat[4 * b + 1] = qn.x();
  m->body_iquat[4 * b + 2] = qn.y();
  m->body_iquat[4 * b + 3] = qn.z();
}

double rel_err(const VectorXd& a, const VectorXd& b, double floor) { return (a - b).norm() / std::max(b.norm(), floor); }

/// MuJoCo's momentum of its current state (after mj_forward), from every body's mass, CoM velocity
/// (mj_objectVelocity at the inertial frame) and rotational inertia: linear [kg m/s] and angular about
/// the world origin [kg m^2/s], world axes, stacked.
Eigen::Matrix<double, 6, 1> mujoco_momentum(const mjModel* m, const mjData* d) {
  Vector3d p = Vector3d::Zero(), L = Vector3d::Zero();
  for (int b = 1; b < m->nbody; ++b) {
    mjtNum v6[6];
    mj_objectVelocity(m, d, mjOBJ_BODY, b, v6, 0);  // [omega; v] of the body's inertial frame, world
    const Vector3d w(v6[0], v6[1], v6[2]), v(v6[3], v6[4], v6[5]), c(d->xipos + 3 * b);
    const Matrix3d Ri = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->ximat + 9 * b);
    const Matrix3d I_W = Ri * Vector3d(m->body_inertia + 3 * b).asDiagonal() * Ri.transpose();
    p += m->body_mass[b] * v;
    L += m->body_mass[b] * c.cross(v) + I_W * w;
  }
  Eigen::Matrix<double, 6, 1> h;
  h << p, L;
  return h;
}

// ---- planar ------------------------------------------------------------------

/// MuJoCo's [qacc; reaction (T, Fx, Fy)] at a planar row.
VectorXd planar_peer(mjModel* m, mjData* d, const Sample& r, int n) {
  mj_resetData(m, d);
  for (int k = 0; k < 3; ++k) d->qpos[k] = r.base_pose[k], d->qvel[k] = r.base_velocity[k];
  for (int i = 0; i < n; ++i) {
    d->qpos[3 + i] = r.q[i];
    d->qvel[3 + i] = r.dq[i];
    d->qfrc_applied[3 + i] = r.tau[i];
  }
  mj_forward(m, d);
  VectorXd out(3 + n + 3);
  for (int k = 0; k < 3 + n; ++k) out[k] = d->qacc[k];
  // The base (body 1, CoM at its origin): T = I_zz omega_dot, F = m a.
  out[3 + n] = m->body_inertia[3 * 1 + 2] * d->qacc[2];
  out[4 + n] = m->body_mass[1] * d->qacc[0];
  out[5 + n] = m->body_mass[1] * d->qacc[1];
  return out;
}

TEST(PlantMujoco, PlanarPlantAgreesWithMujocoGivenThePlant) {
  v1::Scenario s = load("scenarios/paper_t1_45deg_free_shape_lse.json");
  const std::vector<Dev> devs = {
      {"base", 0.03, 0.0, -0.04},
      {"link_1", 0.0, 0.0, 0.0, Vector3d(0.02, 0, 0)},
      {"link_2", 0.05, -0.1, 0.0},
      {"link_3", -0.02, 0.0, 0.04, Vector3d(-0.01, 0, 0), Matrix3d(Vector3d(0, 0, 0.01).asDiagonal())},
  };
  write(s, devs);
  const Scenario core = io::to_core(s);
  ASSERT_TRUE(core.plant_differs);
  Simulator sim(core);
  PlanarRows rows;
  const Summary& sum = sim.run(rows);
  ASSERT_TRUE(sum.captured);
  const int n = core.model.n();
  mjModel* plant = test::load_mujoco(core.model);  // the nominal robot ...
  for (int i = 0; i < static_cast<int>(devs.size()); ++i) apply_in_mujoco(plant, i + 1, devs[i]);  // ... made the plant
  mjModel* nominal = test::load_mujoco(core.model);
  mjData* d = mj_makeData(plant);
  double worst = 0, nominal_best = 1e300, peak_T = 0;
  Eigen::Matrix<double, 6, 1> h0;
  double drift = 0;
  for (std::size_t k = 0; k < rows.rows.size(); k += 20) {
    const Sample& r = rows.rows[k];
    VectorXd ours(3 + n + 3);
    ours << r.base_acceleration, r.ddq, r.reaction;
    const VectorXd peer = planar_peer(plant, d, r, n);
    const Eigen::Matrix<double, 6, 1> h = mujoco_momentum(plant, d);  // at the row's state (planar_peer's mj_forward)
    if (k == 0) h0 = h;
    drift = std::max(drift, (h - h0).norm());
    worst = std::max(worst, rel_err(ours, peer, 1e-9));
    nominal_best = std::min(nominal_best, (ours - planar_peer(nominal, d, r, n)).norm());
    peak_T = std::max(peak_T, std::abs(peer[3 + n]));
  }
  std::printf("planar: worst relative error %.3e, nominal model off by >= %.3e, peak |T| %.4g N m, drift %.3e\n", worst,
              nominal_best, peak_T, drift);
  EXPECT_LT(worst, 1e-12) << "engine vs MuJoCo given the plant";
  EXPECT_GT(peak_T, 1e-3) << "LSE on a model 2-5 % off: a reaction, by MuJoCo's count";
  EXPECT_GT(nominal_best, 1e-6) << "MuJoCo with the nominal model should disagree with the plant's rows";
  EXPECT_LT(drift, 1e-9) << "the plant's momentum (MuJoCo's) is conserved";
  mj_deleteData(d);
  mj_deleteModel(plant);
  mj_deleteModel(nominal);
}

// ---- spatial (URDF) ------------------------------------------------------------

/// The URDF robot in MuJoCo, our joints mapped to its dofs.
struct UrdfPeer {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int root = -1;
  std::vector<int> qadr, dadr;  ///< per our joint i (1..n)
  UrdfPeer(const std::string& urdf, const spatial::SpatialModel& sm) {
    m = test::load_mujoco_free_base(urdf);
    d = mj_makeData(m);
    root = mj_name2id(m, mjOBJ_BODY, sm.body_names[0].c_str());
    qadr.assign(sm.n + 1, -1);
    dadr.assign(sm.n + 1, -1);
    for (int i = 1; i <= sm.n; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, sm.joint_names[i].c_str());
      qadr[i] = m->jnt_qposadr[j];
      dadr[i] = m->jnt_dofadr[j];
    }
  }
  ~UrdfPeer() {
    mj_deleteData(d);
    mj_deleteModel(m);
  }
  UrdfPeer(const UrdfPeer&) = delete;
  UrdfPeer& operator=(const UrdfPeer&) = delete;

  /// [vdot (6 + n): base origin acceleration, world alpha, qdd; reaction force; moment about the base CoM].
  VectorXd at(const spatial::SpatialSample& r, int n) {
    mj_resetData(m, d);
    const Eigen::Quaterniond qb(r.base_quat[0], r.base_quat[1], r.base_quat[2], r.base_quat[3]);
    const Matrix3d R = qb.toRotationMatrix();
    for (int k = 0; k < 3; ++k) d->qpos[k] = r.base_position[k];
    for (int k = 0; k < 4; ++k) d->qpos[3 + k] = r.base_quat[k];
    const Vector3d w_body = R.transpose() * r.base_omega;
    for (int k = 0; k < 3; ++k) d->qvel[k] = r.base_velocity[k], d->qvel[3 + k] = w_body[k];
    for (int i = 1; i <= n; ++i) {
      d->qpos[qadr[i]] = r.q[i - 1];
      d->qvel[dadr[i]] = r.dq[i - 1];
      d->qfrc_applied[dadr[i]] = r.tau[i - 1];
    }
    mj_forward(m, d);
    VectorXd out(6 + n + 6);
    const Vector3d a_o(d->qacc[0], d->qacc[1], d->qacc[2]);
    const Vector3d alpha = R * Vector3d(d->qacc[3], d->qacc[4], d->qacc[5]);
    out.head<3>() = a_o;
    out.segment<3>(3) = alpha;
    for (int i = 1; i <= n; ++i) out[5 + i] = d->qacc[dadr[i]];
    // The base's Newton-Euler from MuJoCo's own inertial data: F = m a_c, M = I_W alpha + w x I_W w.
    const int b = root;
    const Vector3d rc = Vector3d(d->xipos + 3 * b) - Vector3d(d->xpos + 3 * b);
    const Vector3d w = r.base_omega;
    const Vector3d a_c = a_o + alpha.cross(rc) + w.cross(w.cross(rc));
    const Matrix3d Ri = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->ximat + 9 * b);
    const Matrix3d I_W = Ri * Vector3d(m->body_inertia + 3 * b).asDiagonal() * Ri.transpose();
    out.segment<3>(6 + n) = m->body_mass[b] * a_c;
    out.segment<3>(9 + n) = I_W * alpha + w.cross(I_W * w);
    return out;
  }
};

TEST(PlantMujoco, UrdfPlantAgreesWithMujocoGivenThePlant) {
  v1::Scenario s = load("scenarios/spatial/servicer_7dof_free_shape_lse_position.json");
  s.mutable_sim()->set_duration(3.0);
  Matrix3d I_fa = Matrix3d::Zero();
  I_fa(0, 2) = I_fa(2, 0) = 0.02;  // the forearm's principal axes turn
  I_fa(2, 2) = 0.004;
  const std::vector<Dev> devs = {
      {"base", 0.02, 0.0, 0.05, Vector3d(0.01, -0.02, 0.005)},
      {"upper_arm", 0.04, 0.0, 0.0, Vector3d(0.0, 0.0, 0.02)},
      {"forearm", 0.0, 0.5, -0.03, Vector3d::Zero(), I_fa},
      {"wrist_2", -0.05, 0.0, 0.05},
  };
  write(s, devs);
  const spatial::SpatialScenario core = io::to_spatial(s);
  ASSERT_TRUE(core.plant_differs);
  spatial::SpatialSimulator sim(core);
  SpatialRows rows;
  const spatial::SpatialSummary& sum = sim.run(rows);
  ASSERT_GT(rows.rows.size(), 100u);
  const int n = core.model.n;
  UrdfPeer plant(s.robot().urdf(), core.model), nominal(s.robot().urdf(), core.model);
  for (const Dev& dv : devs) apply_in_mujoco(plant.m, mj_name2id(plant.m, mjOBJ_BODY, dv.body.c_str()), dv);
  double worst = 0, nominal_best = 1e300, peak_T = 0, drift = 0;
  Eigen::Matrix<double, 6, 1> h0;
  for (std::size_t k = 0; k < rows.rows.size(); k += 15) {
    const spatial::SpatialSample& r = rows.rows[k];
    VectorXd ours(6 + n + 6);
    ours << r.base_acceleration, r.base_alpha, r.ddq, r.reaction_force, r.reaction_moment;
    const VectorXd peer = plant.at(r, n);
    const Eigen::Matrix<double, 6, 1> h = mujoco_momentum(plant.m, plant.d);
    if (k == 0) h0 = h;
    drift = std::max(drift, (h - h0).norm());
    worst = std::max(worst, rel_err(ours, peer, 1e-9));
    nominal_best = std::min(nominal_best, (ours - nominal.at(r, n)).norm());
    peak_T = std::max(peak_T, peer.tail<3>().norm());
  }
  std::printf("urdf: worst relative error %.3e, nominal model off by >= %.3e, peak |T| %.4g N m, drift %.3e\n", worst,
              nominal_best, peak_T, drift);
  EXPECT_LT(worst, 1e-10) << "engine vs MuJoCo given the plant";
  EXPECT_GT(peak_T, 1e-3) << "LSE on a model 2-5 % off: a reaction moment, by MuJoCo's count";
  EXPECT_GT(sum.max_abs_reaction_torque, 1e-3);
  EXPECT_GT(nominal_best, 1e-6) << "MuJoCo with the nominal model should disagree with the plant's rows";
  EXPECT_LT(drift, 1e-8) << "the plant's momentum (MuJoCo's) is conserved";
}

}  // namespace
}  // namespace capture
