// The grasp after contact against MuJoCo 2.2.2 (docs/capture.md "The grasp").
//
// RIGID: MuJoCo loads the robot's URDF text with one more link, the target, fixed to the end-effector
// link at the welded pose (its centre of mass and axes in the link's frame taken from the run's first
// row after the weld: the body_* columns against MuJoCo's own forward kinematics of the link), with the
// target's mass and inertia; free base, gravity, contacts and limits off (tests/mujoco_spatial_util.h).
// At every row after contact the logged state (base pose and twist, q, dq) and the logged joint torques
// go in (qfrc_applied), mj_forward, and qacc must be the row's logged accelerations (base_acceleration,
// base_alpha, ddq) to round-off.
//
// COMPLIANT: the robot alone in MuJoCo, the target a free body of its own (a second model: no contact,
// no gravity, so the two trees are independent); the logged spring-damper wrench (grasp_* columns: force
// on the target at the rest point g*, moment about g*) goes on the target (xfrc_applied) and its opposite
// on the end-effector link. The robot's qacc must be the row's accelerations; the target's the free
// body's Newton-Euler rate that the engine integrates (free_body_rate), to round-off.
//
// With reaction wheels (attitude_control, DISTRIBUTED after the COMPLIANT grasp): MuJoCo gets each wheel as a
// hinge body on the base with its full inertia (its mass, transverse and axial inertia taken out of the base
// link, so the totals stay the URDF's), the logged wheel speeds as the hinges' velocities and the logged motor
// torques on them; the robot's and the wheels' accelerations must be the logged ones (MuJoCo's tree has the
// rotors' gyroscopic terms itself; `armature` would not).
//
// Coordinates (as tests/test_spatial_mujoco.cpp): MuJoCo's free joint has qvel[0:3] the world velocity
// of the body's origin and qvel[3:6] the angular velocity in the BODY frame; ours are world, so
// v_mj = [v; R^T omega; qd] and vdot = [qacc[0:3]; R qacc[3:6]; qdd].
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/spatial/grasp.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/mujoco_spatial_util.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;
using spatial::SpatialSample;

constexpr double kTol = 1e-9;  // relative, in norm

struct Rows : spatial::SpatialSink {
  std::vector<SpatialSample> rows;
  void on_sample(const SpatialSample& s) override { rows.push_back(s); }
};

/// The robot's URDF text (load_scenario puts robot.urdf_file's text in robot.urdf).
std::string robot_text(const v1::Scenario& s) {
  if (!s.robot().urdf().empty()) return s.robot().urdf();
  return test::mjs_detail::read_file(std::filesystem::path(CAPTURE_SOURCE_DIR) / "robots" / s.robot().urdf_file());
}

Matrix3d as_R(const Eigen::Vector4d& wxyz) { return Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized().toRotationMatrix(); }

std::string f17(double x) { return test::mjs_detail::fmt17(x); }
std::string v17(const Vector3d& v) { return f17(v[0]) + " " + f17(v[1]) + " " + f17(v[2]); }

/// The robot in MuJoCo (a free base), with our joint -> MuJoCo qpos / dof addresses by name.
struct Robot {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  std::vector<int> qadr, dadr;  ///< per moving joint k (0-based, our order)
  Robot(const std::string& urdf, const spatial::SpatialModel& sm) {
    m = test::load_mujoco_free_base(urdf);
    d = mj_makeData(m);
    for (int i = 1; i <= sm.n; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, sm.joint_names[i].c_str());
      if (j < 0) throw std::runtime_error("MuJoCo has no joint " + sm.joint_names[i]);
      qadr.push_back(m->jnt_qposadr[j]);
      dadr.push_back(m->jnt_dofadr[j]);
    }
  }
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;
  ~Robot() {
    mj_deleteData(d);
    mj_deleteModel(m);
  }
  int body(const std::string& name) const { return mj_name2id(m, mjOBJ_BODY, name.c_str()); }
  /// The row's state and torques in; mj_kinematics (xpos, xmat, xipos at the row).
  void set_row(const SpatialSample& r) {
    mj_resetData(m, d);
    for (int k = 0; k < 3; ++k) d->qpos[k] = r.base_position[k];
    for (int k = 0; k < 4; ++k) d->qpos[3 + k] = r.base_quat[k];
    const Vector3d w_b = as_R(r.base_quat).transpose() * r.base_omega;
    for (int k = 0; k < 3; ++k) {
      d->qvel[k] = r.base_velocity[k];
      d->qvel[3 + k] = w_b[k];
    }
    for (std::size_t k = 0; k < qadr.size(); ++k) {
      d->qpos[qadr[k]] = r.q[static_cast<int>(k)];
      d->qvel[dadr[k]] = r.dq[static_cast<int>(k)];
      d->qfrc_applied[dadr[k]] = r.tau[static_cast<int>(k)];
    }
    mj_kinematics(m, d);
  }
  /// The spring's wrench on the target (f at the rest point p_rest, moment n about it) reversed on link L, given
  /// to MuJoCo at the link's xipos (after set_row), then mj_forward.
  void forward_with_spring(int L, const Vector3d& f, const Vector3d& n, const Vector3d& p_rest) {
    const Vector3d c_L = Eigen::Map<const Vector3d>(d->xipos + 3 * L);
    Eigen::Map<Vector3d>(d->xfrc_applied + 6 * L) = -f;
    Eigen::Map<Vector3d>(d->xfrc_applied + 6 * L + 3) = -n + (p_rest - c_L).cross(-f);
    mj_forward(m, d);
  }
  /// [base acceleration; base alpha (world); qdd] from qacc after mj_forward.
  VectorXd vdot(const SpatialSample& r) const {
    VectorXd a(6 + static_cast<int>(dadr.size()));
    const Eigen::Map<const VectorXd> qacc(d->qacc, m->nv);
    a.head<3>() = qacc.head<3>();
    a.segment<3>(3) = as_R(r.base_quat) * qacc.segment<3>(3);
    for (std::size_t k = 0; k < dadr.size(); ++k) a[6 + static_cast<int>(k)] = qacc[dadr[k]];
    return a;
  }
};

VectorXd logged_vdot(const SpatialSample& r) {
  VectorXd a(6 + r.ddq.size());
  a << r.base_acceleration, r.base_alpha, r.ddq;
  return a;
}

Vector3d xpos(const mjData* d, int b) { return Eigen::Map<const Vector3d>(d->xpos + 3 * b); }
Vector3d xipos(const mjData* d, int b) { return Eigen::Map<const Vector3d>(d->xipos + 3 * b); }
Matrix3d xmat(const mjData* d, int b) { return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->xmat + 9 * b); }

/// The URDF text with a link `capture_target` fixed to `parent` (inertial: the centre of mass at com_L and the
/// target's axes R_L, both in parent's frame; mass and the inertia about the centre of mass, target axes).
std::string with_welded_target(std::string urdf, const std::string& parent, const Vector3d& com_L, const Matrix3d& R_L,
                               double mass, const Matrix3d& I) {
  const Vector3d rpy = test::mjs_detail::R_to_rpy(R_L);
  const std::string add =
      "<link name=\"capture_target\"><inertial><origin xyz=\"" + v17(com_L) + "\" rpy=\"" + v17(rpy) +
      "\"/><mass value=\"" + f17(mass) + "\"/><inertia ixx=\"" + f17(I(0, 0)) + "\" iyy=\"" + f17(I(1, 1)) +
      "\" izz=\"" + f17(I(2, 2)) + "\" ixy=\"" + f17(I(0, 1)) + "\" ixz=\"" + f17(I(0, 2)) + "\" iyz=\"" +
      f17(I(1, 2)) + "\"/></inertial></link><joint name=\"capture_target_weld\" type=\"fixed\"><parent link=\"" +
      parent + "\"/><child link=\"capture_target\"/><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/></joint>";
  const auto end = urdf.rfind("</robot>");
  if (end == std::string::npos) throw std::runtime_error("no </robot>");
  urdf.insert(end, add);
  return urdf;
}

struct GraspRun {
  v1::Scenario msg;
  spatial::SpatialScenario sc;
  spatial::SpatialSummary s;
  Rows rows;
};

GraspRun run_case(const std::string& rel, double duration = 0.0) {
  GraspRun r;
  r.msg = test::load_scenario(rel);
  if (duration > 0.0) r.msg.mutable_sim()->set_duration(duration);
  r.msg.mutable_sim()->set_output_rate(1.0 / r.msg.sim().dt());  // a row at every step: the capture instant among them
  r.sc = io::to_spatial(r.msg);
  spatial::SpatialSimulator sim(r.sc);
  r.s = sim.run(r.rows);
  return r;
}

/// RIGID: the welded stack in MuJoCo (the target a link fixed to the end-effector link) against every row
/// after contact.
void rigid_agrees(const std::string& rel, double duration) {
  const GraspRun r = run_case(rel, duration);
  ASSERT_EQ(r.s.outcome, Outcome::kCompleted) << r.s.failure.data();
  ASSERT_TRUE(r.s.grasp.made);
  ASSERT_FALSE(r.s.grasp.lost);
  const std::string urdf = robot_text(r.msg), link = r.msg.robot().end_effector().link();
  // The welded pose: the first row after contact, the body columns in MuJoCo's frame of the link.
  const SpatialSample* first = nullptr;
  for (const auto& row : r.rows.rows)
    if (row.t > r.s.capture_time + 1e-9) {
      first = &row;
      break;
    }
  ASSERT_NE(first, nullptr);
  Vector3d com_L;
  Matrix3d R_L;
  {
    Robot bare(urdf, r.sc.model);
    const int L = bare.body(link);
    ASSERT_GE(L, 0) << link;
    bare.set_row(*first);
    const Matrix3d R = xmat(bare.d, L);
    com_L = R.transpose() * (first->body_position - xpos(bare.d, L));
    R_L = R.transpose() * as_R(first->body_quat);
  }
  const auto& ti = r.sc.target.inertial;
  Robot stack(with_welded_target(urdf, link, com_L, R_L, ti.mass, ti.I_com_body), r.sc.model);
  const int L = stack.body(link), T = stack.body("capture_target");
  ASSERT_GE(T, 0);
  ASSERT_NEAR(stack.m->body_mass[T], ti.mass, 1e-12 * ti.mass);
  double worst = 0.0, worst_pose = 0.0, scale = 0.0;
  int rows = 0;
  for (const auto& row : r.rows.rows) {
    if (row.t <= r.s.capture_time + 1e-9) continue;  // the capture row shows the state before the impulse
    stack.set_row(row);
    // The target stays where it was welded: MuJoCo's target body (its inertial frame) against the body columns.
    const Vector3d c_mj = xipos(stack.d, T);
    const Matrix3d R = xmat(stack.d, L);
    worst_pose = std::max(worst_pose, (c_mj - row.body_position).norm() +
                                          (R * R_L - as_R(row.body_quat)).norm());
    mj_forward(stack.m, stack.d);
    const VectorXd a = stack.vdot(row), a_log = logged_vdot(row);
    const double e = (a - a_log).norm() / std::max(a_log.norm(), 1e-12);
    if (e > worst) worst = e;
    scale = std::max(scale, a_log.norm());
    EXPECT_LE(e, kTol) << rel << " t = " << row.t << "\nmujoco " << a.transpose() << "\nlogged " << a_log.transpose();
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_LE(worst_pose, 1e-12);
  // A control: the robot without the target does not explain the rows (the comparison sees the weld).
  {
    Robot bare(urdf, r.sc.model);
    bare.set_row(*first);
    mj_forward(bare.m, bare.d);
    const VectorXd a_log = logged_vdot(*first);
    EXPECT_GT((bare.vdot(*first) - a_log).norm() / a_log.norm(), 1e-6);
  }
  std::printf("[ figures ] %s: %d rows after contact, max |vdot| %.3g, worst relative error of vdot %.3e, "
              "target pose on the link %.3g\n",
              rel.c_str(), rows, scale, worst, worst_pose);
}

TEST(GraspMujoco, RigidServicerStackAgreesAfterContact) {
  rigid_agrees("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json", 7.0);
}

TEST(GraspMujoco, RigidSensedPaperStackAgreesAfterContact) {
  rigid_agrees("spatial/paper_t1_45deg_free_shape_lse_sensed_rigid.json", 0.0);
}

/// A free target body in MuJoCo: its inertia rotated into principal axes here (Eigen, full precision).
struct FreeTarget {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  FreeTarget(double mass, const Matrix3d& I_body) {
    const Eigen::SelfAdjointEigenSolver<Matrix3d> es(I_body);
    Matrix3d Q = es.eigenvectors();
    if (Q.determinant() < 0) Q.col(2) = -Q.col(2);
    const Quaterniond q(Q);
    const Vector3d l = es.eigenvalues();
    const std::string xml =
        "<mujoco><compiler inertiafromgeom=\"false\"/><option gravity=\"0 0 0\"/><worldbody><body name=\"target\">"
        "<freejoint/><inertial pos=\"0 0 0\" quat=\"" +
        f17(q.w()) + " " + f17(q.x()) + " " + f17(q.y()) + " " + f17(q.z()) + "\" mass=\"" + f17(mass) +
        "\" diaginertia=\"" + v17(l) + "\"/></body></worldbody></mujoco>";
    const auto path = test::mjs_detail::temp_path(".xml");
    { std::ofstream(path, std::ios::binary) << xml; }
    char err[1000] = "";
    m = mj_loadXML(path.c_str(), nullptr, err, sizeof err);
    std::filesystem::remove(path);
    if (!m) throw std::runtime_error(std::string("mujoco (target): ") + err);
    m->opt.disableflags |= mjDSBL_CONTACT | mjDSBL_GRAVITY;
    d = mj_makeData(m);
  }
  FreeTarget(const FreeTarget&) = delete;
  FreeTarget& operator=(const FreeTarget&) = delete;
  ~FreeTarget() {
    mj_deleteData(d);
    mj_deleteModel(m);
  }
};

/// The URDF text with the base link's own inertial less three 1 kg rotors (wheel along x, y, z through its
/// centre of mass, axial J, transverse T) and the rotors as continuous-joint links there: the same totals.
std::string with_wheel_bodies(std::string urdf, const std::string& base, const Vector3d& base_com, double base_mass,
                              const Matrix3d& base_I, double J, double T) {
  const double mw = 1.0;
  const Matrix3d I_rest = base_I - (J + 2.0 * T) * Matrix3d::Identity();  // sum over the three axes
  const auto b = urdf.find("<link name=\"" + base + "\"");
  const auto e = urdf.find("</link>", b);
  if (b == std::string::npos || e == std::string::npos) throw std::runtime_error("no base link");
  const std::string link = "<link name=\"" + base + "\"><inertial><origin xyz=\"" + v17(base_com) +
                           "\" rpy=\"0 0 0\"/><mass value=\"" + f17(base_mass - 3.0 * mw) + "\"/><inertia ixx=\"" +
                           f17(I_rest(0, 0)) + "\" iyy=\"" + f17(I_rest(1, 1)) + "\" izz=\"" + f17(I_rest(2, 2)) +
                           "\" ixy=\"" + f17(I_rest(0, 1)) + "\" ixz=\"" + f17(I_rest(0, 2)) + "\" iyz=\"" +
                           f17(I_rest(1, 2)) + "\"/></inertial>";
  urdf.replace(b, e - b, link);
  std::string add;
  for (int i = 0; i < 3; ++i) {
    Vector3d d = Vector3d::Constant(T);
    d[i] = J;
    const Vector3d a = Vector3d::Unit(i);
    const std::string n = "wheel" + std::to_string(i + 1);
    add += "<link name=\"" + n + "_rotor\"><inertial><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><mass value=\"" + f17(mw) +
           "\"/><inertia ixx=\"" + f17(d[0]) + "\" iyy=\"" + f17(d[1]) + "\" izz=\"" + f17(d[2]) +
           "\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link><joint name=\"" + n +
           "\" type=\"continuous\"><parent link=\"" + base + "\"/><child link=\"" + n +
           "_rotor\"/><origin xyz=\"" + v17(base_com) + "\" rpy=\"0 0 0\"/><axis xyz=\"" + v17(a) + "\"/></joint>";
  }
  urdf.insert(urdf.rfind("</robot>"), add);
  return urdf;
}

TEST(GraspMujoco, WheelsAsHingeBodiesAgreeAfterContact) {
  const std::string rel = "spatial/dual_arm_servicer_compliant_grasp_distributed_lse_pose.json";
  const GraspRun r = run_case(rel, 6.0);
  ASSERT_EQ(r.s.outcome, Outcome::kCompleted) << r.s.failure.data();
  ASSERT_TRUE(r.s.grasp.made);
  ASSERT_EQ(r.sc.attitude.wheels.size(), 3u);
  const double J = r.sc.attitude.wheels[0].inertia, T = 0.6 * J;
  const std::string link = r.msg.robot().end_effector().link();
  // The URDF base link's own inertial (800 kg box at its origin, diagonal), the rotors at that point.
  const std::string urdf = with_wheel_bodies(robot_text(r.msg), "base", Vector3d::Zero(), 800.0,
                                             Vector3d(192.0, 266.667, 266.667).asDiagonal(), J, T);
  Robot robot(urdf, r.sc.model);
  std::vector<int> wdof;
  for (int i = 1; i <= 3; ++i) {
    const int j = mj_name2id(robot.m, mjOBJ_JOINT, ("wheel" + std::to_string(i)).c_str());
    ASSERT_GE(j, 0);
    wdof.push_back(robot.m->jnt_dofadr[j]);
  }
  const SpatialSample* eng = nullptr;
  for (const auto& row : r.rows.rows)
    if (std::abs(row.t - r.s.capture_time) < 1e-9) eng = &row;
  ASSERT_NE(eng, nullptr);
  const Vector3d r_body = as_R(eng->body_quat).transpose() * (eng->ee_position - eng->body_position);
  const int L = robot.body(link);
  double worst = 0.0, worst_w = 0.0, peak_speed = 0.0, w_scale = 0.0;  // wheels held at rest: accelerations 0
  for (const auto& row : r.rows.rows) w_scale = std::max(w_scale, row.wheel_accel.norm());
  int rows = 0;
  for (const auto& row : r.rows.rows) {
    if (row.t <= r.s.capture_time + 1e-9) continue;
    robot.set_row(row);
    for (int i = 0; i < 3; ++i) {
      robot.d->qvel[wdof[i]] = row.wheel_speed[i];
      robot.d->qfrc_applied[wdof[i]] = row.wheel_torque[i];
      peak_speed = std::max(peak_speed, std::abs(row.wheel_speed[i]));
    }
    robot.forward_with_spring(L, row.grasp_force, row.grasp_torque, row.body_position + as_R(row.body_quat) * r_body);
    const VectorXd a = robot.vdot(row), a_log = logged_vdot(row);
    const double e = (a - a_log).norm() / std::max(a_log.norm(), 1e-12);
    worst = std::max(worst, e);
    EXPECT_LE(e, kTol) << "t = " << row.t << "\nmujoco " << a.transpose() << "\nlogged " << a_log.transpose();
    Vector3d w_mj, w_log = row.wheel_accel;
    for (int i = 0; i < 3; ++i) w_mj[i] = robot.d->qacc[wdof[i]];
    const double ew = (w_mj - w_log).norm() / std::max(w_log.norm(), w_scale);
    worst_w = std::max(worst_w, ew);
    EXPECT_LE(ew, kTol) << "wheels, t = " << row.t << "\nmujoco " << w_mj.transpose() << "\nlogged " << w_log.transpose();
    ++rows;
  }
  EXPECT_GT(rows, 1000);
  EXPECT_GT(peak_speed, 1.0);  // the wheels spin: their terms have teeth
  {  // A control: the last row with the wheels' spin left out does not explain the rows.
    const SpatialSample& row = r.rows.rows.back();
    robot.set_row(row);
    for (int i = 0; i < 3; ++i) robot.d->qfrc_applied[wdof[i]] = row.wheel_torque[i];
    robot.forward_with_spring(L, row.grasp_force, row.grasp_torque, row.body_position + as_R(row.body_quat) * r_body);
    const VectorXd a_log = logged_vdot(row);
    EXPECT_GT((robot.vdot(row) - a_log).norm() / a_log.norm(), 1e-6);
  }
  std::printf("[ figures ] %s: %d rows after contact, wheels up to %.3g rad/s, worst relative error robot %.3e, "
              "wheels %.3e\n",
              rel.c_str(), rows, peak_speed, worst, worst_w);
}

TEST(GraspMujoco, CompliantSpringWrenchAgreesOnBothBodies) {
  const std::string rel = "spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json";
  const GraspRun r = run_case(rel, 4.0);
  ASSERT_EQ(r.s.outcome, Outcome::kCompleted) << r.s.failure.data();
  ASSERT_TRUE(r.s.grasp.made);
  ASSERT_FALSE(r.s.grasp.lost);
  const std::string urdf = robot_text(r.msg), link = r.msg.robot().end_effector().link();
  // The rest point g*, fixed in the target: at engagement (the capture row, no impulse) the end-effector point.
  const SpatialSample* eng = nullptr;
  for (const auto& row : r.rows.rows)
    if (std::abs(row.t - r.s.capture_time) < 1e-9) eng = &row;
  ASSERT_NE(eng, nullptr) << "the capture instant is not an output row";
  const Vector3d r_body = as_R(eng->body_quat).transpose() * (eng->ee_position - eng->body_position);
  const auto& ti = r.sc.target.inertial;
  Robot robot(urdf, r.sc.model);
  FreeTarget target(ti.mass, ti.I_com_body);
  const int L = robot.body(link);
  ASSERT_GE(L, 0) << link;
  double worst_r = 0.0, worst_t = 0.0, peak_f = 0.0;
  int rows = 0;
  for (const auto& row : r.rows.rows) {
    if (row.t <= r.s.capture_time + 1e-9) continue;
    const Matrix3d Rt = as_R(row.body_quat);
    const Vector3d p_rest = row.body_position + Rt * r_body;
    const Vector3d f = row.grasp_force, n = row.grasp_torque;  // on the target: f at g*, moment n about g*
    peak_f = std::max(peak_f, f.norm());
    // The robot: the opposite wrench on the end-effector link, given to MuJoCo at the link's xipos.
    robot.set_row(row);
    robot.forward_with_spring(L, f, n, p_rest);
    const VectorXd a = robot.vdot(row), a_log = logged_vdot(row);
    const double er = (a - a_log).norm() / std::max(a_log.norm(), 1e-12);
    worst_r = std::max(worst_r, er);
    EXPECT_LE(er, kTol) << "robot, t = " << row.t << "\nmujoco " << a.transpose() << "\nlogged " << a_log.transpose();
    // The target: f at g*, moment n about g* (MuJoCo: at the centre of mass, the body frame's origin here).
    mj_resetData(target.m, target.d);
    for (int k = 0; k < 3; ++k) target.d->qpos[k] = row.body_position[k];
    for (int k = 0; k < 4; ++k) target.d->qpos[3 + k] = row.body_quat[k];
    const Vector3d w_b = Rt.transpose() * row.body_omega;
    for (int k = 0; k < 3; ++k) {
      target.d->qvel[k] = row.body_velocity[k];
      target.d->qvel[3 + k] = w_b[k];
    }
    Eigen::Map<Vector3d>(target.d->xfrc_applied + 6) = f;  // body 1 (0 is the world)
    Eigen::Map<Vector3d>(target.d->xfrc_applied + 9) = n + (p_rest - row.body_position).cross(f);
    mj_forward(target.m, target.d);
    Eigen::Matrix<double, 6, 1> at_mj, at_ours;
    at_mj << Eigen::Map<const Vector3d>(target.d->qacc), Rt * Eigen::Map<const Vector3d>(target.d->qacc + 3);
    // The engine's free-body rate at the row's state under the same wrench (the moment as a couple about
    // the centre of mass: f at the centre of mass plus n + (g* - c) x f).
    spatial::FreeBodyState b, rate;
    b.com = row.body_position;
    b.velocity = row.body_velocity;
    b.quat_wxyz = row.body_quat;
    b.omega_body = w_b;
    spatial::free_body_rate(b, ti.mass, ti.I_com_body, r.sc.target.I_inv_body, f, p_rest, n, rate);
    at_ours << rate.velocity, Rt * rate.omega_body;
    const double et = (at_mj - at_ours).norm() / std::max(at_ours.norm(), 1e-12);
    worst_t = std::max(worst_t, et);
    EXPECT_LE(et, kTol) << "target, t = " << row.t << "\nmujoco " << at_mj.transpose() << "\nours   "
                        << at_ours.transpose();
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_GT(peak_f, 0.0);
  std::printf("[ figures ] %s: %d rows after contact, peak |f| %.3g N, worst relative error robot %.3e, target %.3e\n",
              rel.c_str(), rows, peak_f, worst_r, worst_t);
}

}  // namespace
}  // namespace capture
