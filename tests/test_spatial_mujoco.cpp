// The spatial free-floating dynamics (core/spatial/dynamics.h) agree with
// MuJoCo 2.2.2 loading the same URDF text (tests/mujoco_spatial_util.h):
// body masses and inertias, H(q), c(q, v), the forward-dynamics
// accelerations, the wrench the arm puts on the base, total mass, centre of
// mass and momentum; on the shipped robots (robots/*.urdf), on random
// trees (tests/spatial_random.h), and on third-party files (SPART's
// spacecraft arm as published; its KUKA arms mounted on a base, with their
// joint damping, MuJoCo's dof_damping), to 1e-9 relative.
//
// Coordinates. MuJoCo's free joint: qvel[0:3] = world velocity of the root
// body's origin (ours too), qvel[3:6] = angular velocity in the BODY frame
// (ours: world, omega_w = R omega_b); joints matched by name. So
// v_mj = T v with T = blockdiag(I3, R^T, P) (P: our joint order -> MuJoCo
// dofs), and from the power tau_mj . v_mj = tau . v:
//   H = T^T H_mj T,  c = T^T c_mj   (the T-dot v term is -R^T [omega_w]x omega_w = 0),
//   vdot = T^-1 qacc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/spatial/dynamics.h"
#include "tests/mujoco_spatial_util.h"
#include "urdf/urdf_loader.h"

#include "tests/spatial_random.h"

namespace capture {
namespace {

using spatial::SpatialModel;
using spatial::SpatialWorkspace;
using spatial::VecQ;
using spatial::VecV;
using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

constexpr double kTol = 1e-9;  // relative, in norm

/// ||a - b|| / max(||b||, floor).
template <class A, class B>
double rel(const A& a, const B& b, double floor) {
  return (a - b).norm() / std::max(b.norm(), floor);
}

/// Worst relative error seen per quantity, over the whole run (printed at exit).
std::map<std::string, double>& worst() {
  static std::map<std::string, double> w;
  return w;
}
/// The same, in the running test (record_worst prints, records and clears it).
std::map<std::string, double>& worst_in_test() {
  static std::map<std::string, double> w;
  return w;
}
void note(const std::string& what, double e) {
  for (auto* map : {&worst(), &worst_in_test()}) {
    double& w = (*map)[what];
    w = std::max(w, e);
  }
}
/// The worst errors of the running test, as its properties (in the XML
/// report) and log lines.
void record_worst() {
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (const auto& [k, v] : worst_in_test()) {
    std::printf("[%s] worst relative error %-28s %.3e\n", test.c_str(), k.c_str(), v);
    std::string key = "worst_rel_" + k;
    for (char& ch : key)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    char val[32];
    std::snprintf(val, sizeof val, "%.3e", v);
    ::testing::Test::RecordProperty(key, val);
  }
  worst_in_test().clear();
}
struct PrintWorst : ::testing::Environment {
  void TearDown() override {
    for (const auto& [k, v] : worst()) std::printf("[worst relative error] %-28s %.3e\n", k.c_str(), v);
  }
};
const auto* const kPrintWorst = ::testing::AddGlobalTestEnvironment(new PrintWorst);

std::string read_text(const std::filesystem::path& p) { return test::mjs_detail::read_file(p); }

std::vector<std::filesystem::path> shipped_robots() {
  std::vector<std::filesystem::path> out;
  const std::filesystem::path dir = std::filesystem::path(CAPTURE_SOURCE_DIR) / "robots";
  if (std::filesystem::is_directory(dir))
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".urdf") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

/// Our model and MuJoCo's, loaded from the same URDF text, with the index map.
struct Peer {
  SpatialModel sm;
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int root = -1;                 ///< MuJoCo body of our base
  std::vector<int> qadr, dadr;   ///< per our joint i (index i, 1..n): MuJoCo qpos / dof address
  std::vector<int> base_group;   ///< MuJoCo bodies rigidly fixed to the base (root + jointless descendants)

  explicit Peer(const std::string& urdf, bool principal_axes = true) {
    std::vector<urdf_io::UrdfError> errors;
    if (!urdf_io::load_urdf(urdf, sm, errors)) {
      std::string all;
      for (const auto& e : errors) all += e.to_string() + "; ";
      throw std::runtime_error("load_urdf: " + all);
    }
    m = test::load_mujoco_free_base(urdf, principal_axes);
    d = mj_makeData(m);
    root = mj_name2id(m, mjOBJ_BODY, sm.body_names[0].c_str());
    qadr.assign(sm.n + 1, -1);
    dadr.assign(sm.n + 1, -1);
    for (int i = 1; i <= sm.n; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, sm.joint_names[i].c_str());
      if (j < 0) throw std::runtime_error("MuJoCo has no joint " + sm.joint_names[i]);
      const int want = sm.joint_type[i] == spatial::JointType::kRevolute ? mjJNT_HINGE : mjJNT_SLIDE;
      if (m->jnt_type[j] != want) throw std::runtime_error("joint type differs: " + sm.joint_names[i]);
      qadr[i] = m->jnt_qposadr[j];
      dadr[i] = m->jnt_dofadr[j];
    }
    for (int b = 1; b < m->nbody; ++b)
      if (b == root || (m->body_jntnum[b] == 0 && std::find(base_group.begin(), base_group.end(),
                                                            m->body_parentid[b]) != base_group.end()))
        base_group.push_back(b);
  }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
  ~Peer() {
    mj_deleteData(d);
    mj_deleteModel(m);
  }

  Matrix3d R_base(const VecQ& q) const { return Eigen::Quaterniond(q[3], q[4], q[5], q[6]).toRotationMatrix(); }

  /// T with v_mj = T v.
  MatrixXd T(const VecQ& q) const {
    MatrixXd t = MatrixXd::Zero(m->nv, sm.nv());
    t.block<3, 3>(0, 0).setIdentity();
    t.block<3, 3>(3, 3) = R_base(q).transpose();
    for (int i = 1; i <= sm.n; ++i) t(dadr[i], 5 + i) = 1.0;
    return t;
  }

  void set_state(const VecQ& q, const VecV& v, const VecV& tau) {
    mj_resetData(m, d);
    for (int k = 0; k < 7; ++k) d->qpos[k] = q[k];
    const VectorXd vmj = T(q) * VectorXd(v);
    for (int k = 0; k < m->nv; ++k) d->qvel[k] = vmj[k];
    for (int i = 1; i <= sm.n; ++i) {
      d->qpos[qadr[i]] = q[6 + i];
      d->qfrc_applied[dadr[i]] = tau[i - 1];
    }
    mj_forward(m, d);
  }
};

struct State {
  VecQ q;
  VecV v, tau;
};

State random_state(const SpatialModel& sm, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  State s;
  s.q.resize(sm.nq());
  s.v.resize(sm.nv());
  s.tau.resize(sm.n);
  for (int k = 0; k < 3; ++k) s.q[k] = 2.0 * U(rng);
  Eigen::Vector4d quat(N(rng), N(rng), N(rng), N(rng));
  quat.normalize();
  s.q.segment<4>(3) = quat;
  for (int i = 1; i <= sm.n; ++i) {
    const auto& L = sm.limits[i];
    const double lo = std::isfinite(L.lower) ? L.lower : -M_PI, hi = std::isfinite(L.upper) ? L.upper : M_PI;
    s.q[6 + i] = lo + (hi - lo) * 0.5 * (U(rng) + 1.0);
  }
  for (int k = 0; k < 6; ++k) s.v[k] = U(rng);
  for (int i = 1; i <= sm.n; ++i) {
    s.v[5 + i] = 2.0 * U(rng);
    s.tau[i - 1] = 5.0 * U(rng);
  }
  return s;
}

/// Mass, centre of mass (frame of body `b0`) and inertia about it of the
/// MuJoCo bodies `group` (b0 first, each one's parent earlier in the list).
spatial::BodyInertia mujoco_composite(const mjModel* m, const std::vector<int>& group) {
  std::map<int, std::pair<Matrix3d, Vector3d>> X;  // body -> (R, p) in b0's frame
  auto quat = [](const mjtNum* w) { return Eigen::Quaterniond(w[0], w[1], w[2], w[3]).toRotationMatrix(); };
  auto vec = [](const mjtNum* w) { return Vector3d(w[0], w[1], w[2]); };
  double mass = 0;
  Vector3d mc = Vector3d::Zero();
  Matrix3d I_origin = Matrix3d::Zero();
  for (int b : group) {
    if (b == group.front()) {
      X[b] = {Matrix3d::Identity(), Vector3d::Zero()};
    } else {
      const auto& [Rp, pp] = X.at(m->body_parentid[b]);
      X[b] = {Rp * quat(m->body_quat + 4 * b), pp + Rp * vec(m->body_pos + 3 * b)};
    }
    const auto& [R, p] = X[b];
    const double mb = m->body_mass[b];
    const Vector3d c = p + R * vec(m->body_ipos + 3 * b);
    const Matrix3d Ri = R * quat(m->body_iquat + 4 * b);
    const Matrix3d Ic = Ri * vec(m->body_inertia + 3 * b).asDiagonal() * Ri.transpose();
    mass += mb;
    mc += mb * c;
    I_origin += Ic + mb * (c.squaredNorm() * Matrix3d::Identity() - c * c.transpose());
  }
  spatial::BodyInertia out;
  out.mass = mass;
  out.com = mass > 0 ? Vector3d(mc / mass) : Vector3d::Zero();
  out.I_com = I_origin - mass * (out.com.squaredNorm() * Matrix3d::Identity() - out.com * out.com.transpose());
  return out;
}

/// [m] world centre of mass of the base group, from MuJoCo's xipos.
Vector3d mujoco_base_com(const Peer& p) {
  double mb = 0;
  Vector3d mbc = Vector3d::Zero();
  for (int b : p.base_group) {
    mb += p.m->body_mass[b];
    mbc += p.m->body_mass[b] * Eigen::Map<const Vector3d>(p.d->xipos + 3 * b);
  }
  return mbc / mb;
}

using Wrench6 = Eigen::Matrix<double, 6, 1>;  ///< [force (N); moment about the base COM (N m)], world

/// MuJoCo's wrench of the arm on the base after mj_forward: minus the sum of
/// cfrc_int ([torque; force], world, moment about the root's subtree_com p)
/// over the jointed children of the base group, the moment moved to the
/// base's centre of mass c: tau_c = tau_p + (p - c) x f.
Wrench6 mujoco_base_reaction(const Peer& p) {
  mj_rnePostConstraint(p.m, p.d);
  auto in_group = [&](int b) { return std::find(p.base_group.begin(), p.base_group.end(), b) != p.base_group.end(); };
  Vector3d tau_p = Vector3d::Zero(), f = Vector3d::Zero();
  for (int b = 1; b < p.m->nbody; ++b)
    if (!in_group(b) && in_group(p.m->body_parentid[b])) {
      tau_p -= Eigen::Map<const Vector3d>(p.d->cfrc_int + 6 * b);
      f -= Eigen::Map<const Vector3d>(p.d->cfrc_int + 6 * b + 3);
    }
  const Vector3d pt = Eigen::Map<const Vector3d>(p.d->subtree_com + 3 * p.m->body_rootid[p.root]);
  Wrench6 W;
  W << f, tau_p + (pt - mujoco_base_com(p)).cross(f);
  return W;
}

/// H, c, forward dynamics and the base reaction at one state (gtest failures if off).
void compare_at(Peer& p, const State& s, const std::string& where, double tol = kTol, const std::string& tag = "") {
  const SpatialModel& sm = p.sm;
  const int nv = sm.nv();
  SpatialWorkspace ws(sm);
  p.set_state(s.q, s.v, s.tau);
  const MatrixXd T = p.T(s.q);

  // H
  std::vector<mjtNum> dense(static_cast<std::size_t>(p.m->nv) * p.m->nv);
  mj_fullM(p.m, dense.data(), p.d->qM);
  const MatrixXd Hmj = Eigen::Map<const Eigen::Matrix<double, -1, -1, Eigen::RowMajor>>(dense.data(), p.m->nv, p.m->nv);
  const MatrixXd H_peer = T.transpose() * Hmj * T;
  spatial::mass_matrix(sm, s.q, ws);
  const MatrixXd H = ws.H;
  const double eH = rel(H, H_peer, 0.0);
  note("H" + tag, eH);
  EXPECT_LE(eH, tol) << where << "\nours\n" << H << "\nmujoco\n" << H_peer;

  // c
  const VectorXd c_peer = T.transpose() * Eigen::Map<const VectorXd>(p.d->qfrc_bias, p.m->nv);
  spatial::bias_forces(sm, s.q, s.v, ws);
  const VectorXd c = ws.c;
  // floor: the size of a bias force at this speed, ||H|| ||v||^2
  const double c_floor = 1e-6 * H_peer.norm() * s.v.squaredNorm();
  const double ec = rel(c, c_peer, c_floor);
  note("c" + tag, ec);
  EXPECT_LE(ec, tol) << where << "\nours   " << c.transpose() << "\nmujoco " << c_peer.transpose();

  // forward dynamics
  VectorXd vdot_peer(nv);
  const Eigen::Map<const VectorXd> qacc(p.d->qacc, p.m->nv);
  vdot_peer.head<3>() = qacc.head<3>();
  vdot_peer.segment<3>(3) = p.R_base(s.q) * qacc.segment<3>(3);
  for (int i = 1; i <= sm.n; ++i) vdot_peer[5 + i] = qacc[p.dadr[i]];
  spatial::forward_dynamics(sm, s.q, s.v, s.tau, ws);
  const VectorXd vdot = ws.vdot;
  const double ea = rel(vdot, vdot_peer, 1e-12);
  note("vdot (forward dynamics)" + tag, ea);
  EXPECT_LE(ea, tol) << where << "\nours   " << vdot.transpose() << "\nmujoco " << vdot_peer.transpose();

  // the arm's wrench on the base, from our own forward-dynamics accelerations
  const Wrench6 W_peer = mujoco_base_reaction(p);
  const spatial::Wrench w = spatial::base_reaction(sm, s.q, s.v, ws.vdot);
  Wrench6 W;
  W << w.force, w.moment;
  const double eW = rel(W, W_peer, 1e-12 * p.sm.inertia[0].mass);
  note("base reaction wrench" + tag, eW);
  EXPECT_LE(eW, tol) << where << "\nours   " << W.transpose() << "\nmujoco " << W_peer.transpose();

}

/// Total mass, centre of mass, momentum and kinetic energy of the whole system at one state.
void compare_totals(Peer& p, const State& s, const std::string& where) {
  const SpatialModel& sm = p.sm;
  SpatialWorkspace ws(sm);
  p.set_state(s.q, s.v, s.tau);
  mj_subtreeVel(p.m, p.d);
  const int r = p.m->body_rootid[p.root];
  const double M_peer = p.m->body_subtreemass[r];
  const double eM = std::abs(sm.total_mass() - M_peer) / M_peer;
  note("total mass", eM);
  EXPECT_LE(eM, 1e-12) << where;
  const Vector3d com_peer = Eigen::Map<const Vector3d>(p.d->subtree_com + 3 * r);
  const Vector3d com = spatial::system_com(sm, s.q, ws);
  const double ecom = rel(com, com_peer, 1.0);  // [m] floor: 1 m
  note("system COM", ecom);
  EXPECT_LE(ecom, kTol) << where << "\nours " << com.transpose() << "\nmujoco " << com_peer.transpose();
  const Vector3d P_peer = M_peer * Eigen::Map<const Vector3d>(p.d->subtree_linvel + 3 * r);
  const Vector3d L_peer = Eigen::Map<const Vector3d>(p.d->subtree_angmom + 3 * r) + com_peer.cross(P_peer);
  const spatial::Momentum mom = spatial::momentum(sm, s.q, s.v, ws);
  Eigen::Matrix<double, 6, 1> h, h_peer;
  h << mom.linear, mom.angular;
  h_peer << P_peer, L_peer;
  const double eh = rel(h, h_peer, 1e-12);
  note("momentum", eh);
  EXPECT_LE(eh, kTol) << where << "\nours   " << h.transpose() << "\nmujoco " << h_peer.transpose();
  std::vector<mjtNum> Mv(static_cast<std::size_t>(p.m->nv));
  mj_mulM(p.m, p.d, Mv.data(), p.d->qvel);
  const double T_peer = 0.5 * mju_dot(p.d->qvel, Mv.data(), p.m->nv);  // [J] 1/2 qvel' M qvel
  const double eT = std::abs(spatial::kinetic_energy(sm, s.q, s.v, ws) - T_peer) / std::max(T_peer, 1e-12);
  note("kinetic energy", eT);
  EXPECT_LE(eT, kTol) << where;
}

/// MuJoCo's masses and inertias (each of our bodies = a MuJoCo body with its
/// jointless descendants) equal ours.
void compare_inertias(const Peer& p, const std::string& where, double tol) {
  for (int k = 0; k <= p.sm.n; ++k) {
    const int b0 = mj_name2id(p.m, mjOBJ_BODY, p.sm.body_names[k].c_str());
    ASSERT_GE(b0, 1) << where << ": MuJoCo has no body " << p.sm.body_names[k];
    std::vector<int> group{b0};
    for (int b = b0 + 1; b < p.m->nbody; ++b)
      if (p.m->body_jntnum[b] == 0 && std::find(group.begin(), group.end(), p.m->body_parentid[b]) != group.end())
        group.push_back(b);
    const spatial::BodyInertia mj = mujoco_composite(p.m, group);
    const spatial::BodyInertia& ours = p.sm.inertia[k];
    const double em = std::abs(ours.mass - mj.mass) / mj.mass;
    const double ec = rel(ours.com, mj.com, 1.0);  // [m] floor 1 m
    const double eI = rel(ours.I_com, mj.I_com, 0.0);
    note(tol > kTol ? "body inertia (raw import)" : "body mass / com / inertia", std::max({em, ec, eI}));
    EXPECT_LE(em, tol) << where << " body " << p.sm.body_names[k];
    EXPECT_LE(ec, tol) << where << " body " << p.sm.body_names[k];
    EXPECT_LE(eI, tol) << where << " body " << p.sm.body_names[k] << "\nours\n"
                       << ours.I_com << "\nmujoco\n"
                       << mj.I_com;
  }
}

TEST(SpatialMujoco, ShippedRobotsAreFound) {
  EXPECT_EQ(shipped_robots().size(), 5u) << "robots/*.urdf";
}

TEST(SpatialMujoco, ShippedRobotsMassesAndInertias) {
  for (const auto& path : shipped_robots()) {
    Peer p(read_text(path));
    EXPECT_EQ(p.m->nv, p.sm.nv()) << path;
    compare_inertias(p, path.filename().string(), 1e-12);
  }
  record_worst();
}

/// `check` at 8 random states of each shipped robot.
void at_shipped_states(std::uint32_t seed, void (*check)(Peer&, const State&, const std::string&)) {
  for (const auto& path : shipped_robots()) {
    Peer p(read_text(path));
    std::mt19937 rng(seed);
    for (int trial = 0; trial < 8; ++trial)
      check(p, random_state(p.sm, rng), path.filename().string() + " state " + std::to_string(trial));
  }
  record_worst();
}

TEST(SpatialMujoco, ShippedRobotsDynamicsAtRandomStates) {
  at_shipped_states(14, [](Peer& p, const State& s, const std::string& where) { compare_at(p, s, where); });
}

TEST(SpatialMujoco, ShippedRobotsMassComAndMomentum) { at_shipped_states(41, compare_totals); }

/// A robot written here, so the MuJoCo side is exercised even without the
/// shipped files: fixed links with and without mass, a massless frame link
/// with a collision geom, full inertias with rpy, revolute, continuous and
/// prismatic joints, two branches.
const char* const kInlineRobot = R"(<?xml version="1.0"?>
<robot name="inline_two_arms">
  <link name="hub">
    <inertial><origin xyz="0.01 -0.02 0.03" rpy="0.1 -0.2 0.3"/><mass value="120.5"/>
      <inertia ixx="20.1" iyy="25.3" izz="18.7" ixy="0.4" ixz="-0.3" iyz="0.2"/></inertial>
    <collision><geometry><box size="1 1 1"/></geometry></collision>
  </link>
  <link name="deck"><inertial><origin xyz="0.1 0 0"/><mass value="5.25"/>
      <inertia ixx="0.3" iyy="0.2" izz="0.25" ixy="0.01" ixz="0" iyz="0.02"/></inertial></link>
  <link name="camera_frame"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <link name="a1"><inertial><origin xyz="0 0 0.2" rpy="0.3 0.2 0.1"/><mass value="3.1"/>
      <inertia ixx="0.05" iyy="0.06" izz="0.02" ixy="0.001" ixz="0.002" iyz="-0.003"/></inertial></link>
  <link name="a2"><inertial><origin xyz="0.25 0 0"/><mass value="2.2"/>
      <inertia ixx="0.01" iyy="0.04" izz="0.04" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a2_tool"><inertial><origin xyz="0 0 0.05"/><mass value="0.4"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.0005" ixy="0.0001" ixz="0" iyz="0"/></inertial></link>
  <link name="b1"><inertial><origin xyz="0 0.1 0"/><mass value="1.7"/>
      <inertia ixx="0.02" iyy="0.01" izz="0.02" ixy="0.002" ixz="0" iyz="0"/></inertial></link>
  <link name="b2"><inertial><origin xyz="0 0 0.1" rpy="1.2 0.4 -0.7"/><mass value="0.9"/>
      <inertia ixx="0.004" iyy="0.005" izz="0.003" ixy="0" ixz="0.0002" iyz="0"/></inertial></link>
  <joint name="deck_fix" type="fixed"><parent link="hub"/><child link="deck"/>
    <origin xyz="0.5 0 0.2" rpy="0 0 0.4"/></joint>
  <joint name="camera_fix" type="fixed"><parent link="hub"/><child link="camera_frame"/>
    <origin xyz="-0.5 0 0.5" rpy="0 0.3 0"/></joint>
  <joint name="shoulder" type="revolute"><parent link="deck"/><child link="a1"/>
    <origin xyz="0.2 0.1 0.3" rpy="0.2 0.1 -0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/></joint>
  <joint name="elbow" type="continuous"><parent link="a1"/><child link="a2"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 1"/></joint>
  <joint name="tool_fix" type="fixed"><parent link="a2"/><child link="a2_tool"/>
    <origin xyz="0.5 0 0" rpy="0.1 0.2 0.3"/></joint>
  <joint name="slide" type="prismatic"><parent link="hub"/><child link="b1"/>
    <origin xyz="0 -0.6 0" rpy="-0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="0.3" effort="100" velocity="0.5"/></joint>
  <joint name="wrist" type="revolute"><parent link="b1"/><child link="b2"/>
    <origin xyz="0 0.2 0" rpy="0 0 0.5"/><axis xyz="1 0.2 -0.3"/>
    <limit lower="-1" upper="1.5" effort="10" velocity="2"/></joint>
</robot>
)";

TEST(SpatialMujoco, InlineRobotAgrees) {
  Peer p(kInlineRobot);
  EXPECT_EQ(p.sm.n, 4);
  EXPECT_EQ(p.m->nv, 10);
  compare_inertias(p, "inline", 1e-12);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const State s = random_state(p.sm, rng);
    compare_at(p, s, "inline state " + std::to_string(trial));
    compare_totals(p, s, "inline state " + std::to_string(trial));
  }
  record_worst();
}

/// The finding behind the principal-axes rewrite: fed the URDF inertias as
/// written (off-diagonal terms), MuJoCo's mju_eig3 keeps them only to ~1e-6
/// relative, and H with them. Bounded loosely and recorded ("(raw import)"
/// in the worst-error lines); the inline robot has full inertias.
TEST(SpatialMujoco, RawImportPrecisionOfMujocoInertias) {
  std::vector<std::pair<std::string, std::string>> robots{{"inline", kInlineRobot}};
  for (const auto& path : shipped_robots()) robots.emplace_back(path.filename().string(), read_text(path));
  for (std::uint32_t seed = 1; seed <= 10; ++seed)
    robots.emplace_back("random tree seed " + std::to_string(seed), test::random_tree_urdf(seed, 2 * seed, 1000.0));
  for (const auto& [name, text] : robots) {
    Peer p(text, /*principal_axes=*/false);
    compare_inertias(p, name + " (raw)", 1e-5);
    std::mt19937 rng(9);
    for (int trial = 0; trial < 4; ++trial) compare_at(p, random_state(p.sm, rng), name + " (raw)", 1e-5, " (raw import)");
  }
  record_worst();
}

/// The harness itself: MuJoCo's reaction from cfrc_int equals the base's own
/// Newton-Euler equation with MuJoCo's accelerations (qacc), F = m_b a_com,
/// T = I_W alpha + omega x I_W omega. MuJoCo only; checks the cfrc_int
/// reading (frames, moment point, sign) used against base_reaction.
TEST(SpatialMujoco, MujocoReactionIsTheBaseNewtonEuler) {
  Peer p(kInlineRobot);
  std::mt19937 rng(5);
  const spatial::BodyInertia base = mujoco_composite(p.m, p.base_group);
  for (int trial = 0; trial < 10; ++trial) {
    const State s = random_state(p.sm, rng);
    p.set_state(s.q, s.v, s.tau);
    const Matrix3d R = p.R_base(s.q);
    const Vector3d r = R * base.com;  // [m] base origin -> base COM, world
    const Vector3d omega = R * Eigen::Map<const Vector3d>(p.d->qvel + 3);
    const Vector3d alpha = R * Eigen::Map<const Vector3d>(p.d->qacc + 3);
    const Vector3d a_com = Eigen::Map<const Vector3d>(p.d->qacc) + alpha.cross(r) + omega.cross(omega.cross(r));
    const Matrix3d I_W = R * base.I_com * R.transpose();
    Wrench6 W_ne;
    W_ne << base.mass * a_com, I_W * alpha + omega.cross(I_W * omega);
    EXPECT_LE((mujoco_base_com(p) - (s.q.head<3>() + r)).norm(), 1e-13);
    const Wrench6 W = mujoco_base_reaction(p);
    const double e = rel(W, W_ne, 1e-12);
    note("mujoco reaction vs base NE", e);
    EXPECT_LE(e, 1e-11) << "cfrc_int " << W.transpose() << "\nNewton-Euler " << W_ne.transpose();
  }
  record_worst();
}

/// The T-dot v term of the coordinate map vanishes: along the motion
/// (MuJoCo's own mj_integratePos), T(q(t)) v changes by O(h^2) only.
TEST(SpatialMujoco, CoordinateMapHasNoTdotTerm) {
  Peer p(kInlineRobot);
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    State s = random_state(p.sm, rng);
    s.v.segment<3>(3) *= 3.0;  // a fast spin
    p.set_state(s.q, s.v, s.tau);
    const VectorXd vmj = p.T(s.q) * VectorXd(s.v);
    // T(q(t)) w, q(t) moved by MuJoCo along v for a time t
    auto T_along = [&](double t, const VectorXd& w) {
      std::vector<mjtNum> qpos(p.d->qpos, p.d->qpos + p.m->nq);
      mj_integratePos(p.m, qpos.data(), vmj.data(), t);
      VecQ qt = s.q;
      for (int k = 3; k < 7; ++k) qt[k] = qpos[k];
      return VectorXd(p.T(qt) * w);
    };
    const double h = 1e-4;
    const VectorXd v = s.v;
    const VectorXd Tdot_v = (T_along(h, v) - T_along(-h, v)) / (2 * h);
    const double scale = s.v.segment<3>(3).squaredNorm();  // [rad^2/s^2] size of omega x omega terms
    EXPECT_LE(Tdot_v.norm(), 1e-8 * scale) << Tdot_v.transpose();
    // while T itself does change: d/dt T = O(||omega||) on other vectors
    const VectorXd w = VectorXd::Ones(p.sm.nv());
    EXPECT_GT(((T_along(h, w) - T_along(-h, w)) / (2 * h)).norm(), 1e-3);
  }
}

/// `seeds` random trees with n moving joints each (n = n_of(seed)), each
/// compared at 8 random states.
// ---------------------------------------------------------------------------
// Joint losses and the field's files. MuJoCo reads <dynamics damping> into
// dof_damping and applies -damping qvel as a passive force (passive forces
// on, the default): its qacc then holds the damping, as our forward dynamics.

/// `urdf` with <dynamics damping="d_k"/> on the k-th moving joint (d cycling through `damping`).
std::string with_damping(std::string urdf, const std::vector<double>& damping) {
  std::size_t at = 0;
  int k = 0;
  while ((at = urdf.find("<joint ", at)) != std::string::npos) {
    const std::size_t head_end = urdf.find('>', at);
    const std::string head = urdf.substr(at, head_end - at);
    const std::size_t close = urdf.find("</joint>", head_end);
    if (head.find("type=\"fixed\"") == std::string::npos && close != std::string::npos) {
      const std::string dyn = "<dynamics damping=\"" + test::mjs_detail::fmt17(damping[k++ % damping.size()]) + "\"/>";
      urdf.insert(close, dyn);
    }
    at = head_end;
  }
  return urdf;
}


TEST(SpatialMujoco, DampingAgreesWithMujoco) {
  Peer p(with_damping(kInlineRobot, {0.3, 1.1, 2.0, 0.7}));
  ASSERT_TRUE(p.sm.has_losses());
  for (int i = 1; i <= p.sm.n; ++i) EXPECT_EQ(p.m->dof_damping[p.dadr[i]], p.sm.damping[i]) << p.sm.joint_names[i];
  std::mt19937 rng(17);
  for (int trial = 0; trial < 10; ++trial) {
    const State s = random_state(p.sm, rng);
    compare_at(p, s, "damped inline state " + std::to_string(trial), kTol, " (damped)");
    // the damping matters at these rates: the lossless accelerations differ
    SpatialModel lossless = p.sm;
    lossless.damping.clear();
    lossless.friction.clear();
    SpatialWorkspace a(p.sm), b(lossless);
    spatial::forward_dynamics(p.sm, s.q, s.v, s.tau, a);
    spatial::forward_dynamics(lossless, s.q, s.v, s.tau, b);
    EXPECT_GT((a.vdot - b.vdot).norm(), 1e-3 * b.vdot.norm());
  }
  record_worst();
}

std::string read_robot(const std::string& rel) {
  return read_text(std::filesystem::path(CAPTURE_SOURCE_DIR) / "robots" / rel);
}

/// SPART's spacecraft with a 3-DOF arm, as published (no <limit>): our model agrees with MuJoCo's.
TEST(SpatialMujoco, SpartSpacecraftArmAgrees) {
  Peer p(test::without_geometry(read_robot("third_party/spart/SC_3DoF.urdf")));
  ASSERT_EQ(p.sm.n, 3);
  compare_inertias(p, "SC_3DoF", 1e-12);
  std::mt19937 rng(23);
  for (int trial = 0; trial < 8; ++trial) {
    const State s = random_state(p.sm, rng);
    compare_at(p, s, "SC_3DoF state " + std::to_string(trial), kTol, " (SPART)");
    compare_totals(p, s, "SC_3DoF state " + std::to_string(trial));
  }
  record_worst();
}

/// The KUKA arms (fixed-base files, damped joints) mounted on a base: our
/// mount equals the same base written into the URDF as a root link with a
/// fixed joint, and that robot, damping included, agrees with MuJoCo.
TEST(SpatialMujoco, MountedKukaArmsWithDampingAgree) {
  for (const auto& [file, root] : {std::pair{"third_party/spart/kuka_iiwa.urdf", "lbr_iiwa_link_0"},
                                   {"third_party/spart/kuka_lwr.urdf", "calib_kuka_arm_base_link"}}) {
    SCOPED_TRACE(file);
    const std::string arm = test::without_geometry(read_robot(file));
    // The mount as the scenario gives it ...
    urdf_io::BaseMount mount;
    mount.name = "bus";
    mount.mass = 200.0;
    mount.com = Vector3d(0.01, -0.02, 0.0);
    mount.I_com = Vector3d(20.0, 22.0, 18.0).asDiagonal();
    mount.X_base_root.p = Vector3d(0.1, 0.0, 0.5);
    mount.X_base_root.R = Eigen::AngleAxisd(0.25, Vector3d::UnitY()).toRotationMatrix();
    urdf_io::LoadOptions options;
    options.mount = &mount;
    SpatialModel mounted;
    std::vector<urdf_io::UrdfError> errors;
    ASSERT_TRUE(urdf_io::load_urdf(arm, mounted, errors, nullptr, options));
    // ... and written into the URDF.
    std::string text = arm;
    const std::size_t robot = text.find('>', text.find("<robot "));
    const Vector3d rpy = test::mjs_detail::R_to_rpy(mount.X_base_root.R);
    text.insert(robot + 1, std::string("\n<link name=\"bus\"><inertial><origin xyz=\"0.01 -0.02 0\"/><mass value=\"200\"/>") +
                               "<inertia ixx=\"20\" iyy=\"22\" izz=\"18\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n" +
                               "<joint name=\"bus_mount\" type=\"fixed\"><parent link=\"bus\"/><child link=\"" + root +
                               "\"/><origin xyz=\"0.1 0 0.5\" rpy=\"" + test::mjs_detail::fmt17(rpy.x()) + " " +
                               test::mjs_detail::fmt17(rpy.y()) + " " + test::mjs_detail::fmt17(rpy.z()) + "\"/></joint>\n");
    Peer p(text);
    ASSERT_EQ(p.sm.n, 7);
    ASSERT_EQ(mounted.n, 7);
    EXPECT_EQ(mounted.body_names[0], p.sm.body_names[0]);
    EXPECT_NEAR(mounted.inertia[0].mass, p.sm.inertia[0].mass, 1e-12);
    EXPECT_LE((mounted.inertia[0].com - p.sm.inertia[0].com).norm(), 1e-14);
    EXPECT_LE((mounted.inertia[0].I_com - p.sm.inertia[0].I_com).norm(), 1e-13);
    for (int i = 1; i <= 7; ++i) {
      EXPECT_LE((mounted.X_tree[i].p - p.sm.X_tree[i].p).norm(), 1e-14);
      EXPECT_LE((mounted.X_tree[i].R - p.sm.X_tree[i].R).norm(), 1e-14);
      EXPECT_EQ(mounted.damping[i], p.sm.damping[i]);
      EXPECT_GT(p.m->dof_damping[p.dadr[i]], 0.0);
    }
    std::mt19937 rng(29);
    for (int trial = 0; trial < 8; ++trial) {
      const State s = random_state(p.sm, rng);
      compare_at(p, s, std::string(file) + " state " + std::to_string(trial), kTol, " (mounted KUKA, damped)");
    }
  }
  record_worst();
}

void random_trees_agree(int first_seed, int last_seed, int (*n_of)(int)) {
  for (int seed = first_seed; seed <= last_seed; ++seed) {
    const int n = n_of(seed);
    const std::string urdf = test::random_tree_urdf(static_cast<std::uint32_t>(seed), n, 1000.0);
    Peer p(urdf);
    ASSERT_EQ(p.sm.n, n) << "seed " << seed;
    const std::string name = "random tree seed " + std::to_string(seed) + " n " + std::to_string(n);
    compare_inertias(p, name, 1e-12);
    std::mt19937 rng(100 + seed);
    for (int trial = 0; trial < 8; ++trial) {
      const State s = random_state(p.sm, rng);
      compare_at(p, s, name + " state " + std::to_string(trial));
      compare_totals(p, s, name + " state " + std::to_string(trial));
    }
  }
  record_worst();
}

/// 30 trees, 1..20 moving joints, masses 1..1000 kg.
TEST(SpatialMujoco, RandomTreesAgree) {
  random_trees_agree(1, 30, [](int seed) { return 1 + (seed - 1) % 20; });
}

/// The largest trees the model allows (kMaxJoints moving joints) and one between.
TEST(SpatialMujoco, LargestRandomTreesAgree) {
  random_trees_agree(31, 34, [](int seed) { return seed % 2 ? 40 : spatial::kMaxJoints; });
}

}  // namespace
}  // namespace capture
