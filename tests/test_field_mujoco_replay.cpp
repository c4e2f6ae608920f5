// SPART's files (robots/third_party/spart/) run open loop by SpatialSimulator
// (scenarios/field/spart_*_open_loop.json: sinusoidal joint torques, a base
// spin), every logged row replayed in MuJoCo 2.2.2: the row's state and
// torques set in MuJoCo's model of the same file (the KUKA arms with the
// scenario's robot.mount written into the URDF as a root link and a fixed
// joint), mj_forward, and MuJoCo's qacc against the logged accelerations
// (base linear and angular, joints), to 1e-9 relative.
//
// Losses. Each moving joint carries damping and Coulomb friction here (the
// files' own damping, SC_3DoF's none, plus friction written into the same
// text both engines read): MuJoCo applies the damping itself (dof_damping,
// passive forces on), its frictionloss is set to 0 (MuJoCo's dry friction is
// a constraint, not our smooth law), and the smooth Coulomb torque
// -f tanh(qd / v_s) of the logged qd is added to the logged torque in
// qfrc_applied. MuJoCo's coordinates: tests/test_spatial_mujoco.cpp.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/mujoco_spatial_util.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::VectorXd;

constexpr double kTol = 1e-9;           // relative, in norm, per row
constexpr double kFriction = 0.05;      // [N m] Coulomb friction added to every moving joint
constexpr double kSmoothing = 0.5;      // [rad/s] robot.joint_losses.friction_smoothing_velocity
constexpr double kSc3dofDamping = 0.2;  // [N m s/rad] SC_3DoF has no <dynamics>: this damping


/// urdf with friction `f` [N m] on every moving joint: an existing <dynamics damping="d"/> becomes
/// <dynamics damping="d" friction="f"/>; a moving joint without <dynamics> gets damping `d0` too.
std::string with_friction(std::string urdf, double f, double d0) {
  const std::string fr = " friction=\"" + test::mjs_detail::fmt17(f) + "\"";
  std::size_t at = 0;
  while ((at = urdf.find("<joint ", at)) != std::string::npos) {
    const std::size_t head_end = urdf.find('>', at);
    const std::string head = urdf.substr(at, head_end - at);
    const std::size_t close = urdf.find("</joint>", head_end);
    // fixed joints stay as they are; so does a <transmission>'s <joint name="..."/> reference (no type)
    if (head.find("type=\"fixed\"") != std::string::npos || head.find("type=") == std::string::npos ||
        head.back() == '/' || close == std::string::npos) {
      at = head_end;
      continue;
    }
    const std::size_t dyn = urdf.find("<dynamics", head_end);
    if (dyn != std::string::npos && dyn < close) {
      urdf.insert(dyn + 9, fr);
    } else {
      urdf.insert(close, "<dynamics damping=\"" + test::mjs_detail::fmt17(d0) + "\"" + fr + "/>");
    }
    at = head_end;
  }
  return urdf;
}

/// The scenario's robot.mount written into the URDF: a root link `mount.name` with the mount's inertial and
/// a fixed joint to `root` at mount.root_pose (what the loader's mount does, tests/test_spatial_mujoco.cpp).
std::string with_mount_link(const std::string& urdf, const v1::BaseMount& mt, const std::string& root) {
  using test::mjs_detail::fmt17;
  const auto& p = mt.root_pose().position();
  const auto& o = mt.root_pose().orientation();
  const bool has_q = mt.root_pose().has_orientation();
  const Matrix3d R = has_q ? Eigen::Quaterniond(o.w(), o.x(), o.y(), o.z()).normalized().toRotationMatrix()
                           : Matrix3d::Identity();
  const Vector3d rpy = test::mjs_detail::R_to_rpy(R);
  const auto& I = mt.inertia();
  std::string text = urdf;
  const std::size_t robot = text.find('>', text.find("<robot "));
  text.insert(robot + 1, "\n<link name=\"" + mt.name() + "\"><inertial><origin xyz=\"" + fmt17(mt.com().x()) + " " +
                             fmt17(mt.com().y()) + " " + fmt17(mt.com().z()) + "\"/><mass value=\"" +
                             fmt17(mt.mass()) + "\"/><inertia ixx=\"" + fmt17(I.ixx()) + "\" iyy=\"" + fmt17(I.iyy()) +
                             "\" izz=\"" + fmt17(I.izz()) + "\" ixy=\"" + fmt17(I.ixy()) + "\" ixz=\"" +
                             fmt17(I.ixz()) + "\" iyz=\"" + fmt17(I.iyz()) + "\"/></inertial></link>\n" +
                             "<joint name=\"" + mt.name() + "_mount\" type=\"fixed\"><parent link=\"" + mt.name() +
                             "\"/><child link=\"" + root + "\"/><origin xyz=\"" + fmt17(p.x()) + " " + fmt17(p.y()) +
                             " " + fmt17(p.z()) + "\" rpy=\"" + fmt17(rpy.x()) + " " + fmt17(rpy.y()) + " " +
                             fmt17(rpy.z()) + "\"/></joint>\n");
  return text;
}

struct Log : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
};

struct Case {
  const char* scenario;  // scenarios/field/
  const char* root;      // the URDF's root link ("" : not mounted)
};

TEST(FieldMujocoReplay, SpartFilesRunOpenLoopAndReplayInMujoco) {
  for (const Case& c : {Case{"field/spart_sc3dof_open_loop.json", ""},
                        Case{"field/spart_kuka_iiwa_mounted_open_loop.json", "lbr_iiwa_link_0"},
                        Case{"field/spart_kuka_lwr_mounted_open_loop.json", "calib_kuka_arm_base_link"}}) {
    SCOPED_TRACE(c.scenario);
    v1::Scenario sc = test::load_scenario(c.scenario);
    const std::string urdf = with_friction(test::without_geometry(sc.robot().urdf()), kFriction, kSc3dofDamping);
    sc.mutable_robot()->set_urdf(urdf);
    sc.mutable_robot()->mutable_joint_losses()->set_friction_smoothing_velocity(kSmoothing);
    const std::vector<io::FieldError> errors = io::validate(sc);
    for (const auto& e : errors) ADD_FAILURE() << e.to_string();
    if (!errors.empty()) continue;
    const spatial::SpatialScenario ss = io::to_spatial(sc);
    const spatial::SpatialModel& sm = ss.model;
    ASSERT_TRUE(sm.has_losses());
    spatial::SpatialSimulator sim(ss);
    Log log;
    const spatial::SpatialSummary& sum = sim.run(log);
    ASSERT_EQ(sum.outcome, Outcome::kCompleted) << sum.failure.data();
    ASSERT_GE(log.rows.size(), 100u);

    // MuJoCo's model of the same text (mounted: the mount as a root link).
    const std::string mj_text = sc.robot().has_mount() ? with_mount_link(urdf, sc.robot().mount(), c.root) : urdf;
    mjModel* m = test::load_mujoco_free_base(mj_text);
    mjData* d = mj_makeData(m);
    ASSERT_EQ(m->nv, 6 + sm.n);
    std::vector<int> qadr(sm.n + 1), dadr(sm.n + 1);
    for (int i = 1; i <= sm.n; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, sm.joint_names[i].c_str());
      ASSERT_GE(j, 0) << sm.joint_names[i];
      qadr[i] = m->jnt_qposadr[j];
      dadr[i] = m->jnt_dofadr[j];
      EXPECT_EQ(m->dof_damping[dadr[i]], sm.damping[i]) << sm.joint_names[i];  // read from the same text
      EXPECT_GT(sm.damping[i], 0.0);
      EXPECT_EQ(sm.friction[i], kFriction);
      m->dof_frictionloss[dadr[i]] = 0.0;  // Coulomb friction goes in as an applied torque
    }
    EXPECT_EQ(sm.friction_smoothing_velocity, kSmoothing);
    EXPECT_EQ(m->opt.disableflags & mjDSBL_PASSIVE, 0);  // MuJoCo applies dof_damping

    double worst = 0.0, worst_no_friction = 1e300, max_qd = 0.0, max_friction = 0.0;
    for (const spatial::SpatialSample& r : log.rows) {
      mj_resetData(m, d);
      const Matrix3d Rb = Eigen::Quaterniond(r.base_quat[0], r.base_quat[1], r.base_quat[2], r.base_quat[3])
                              .normalized()
                              .toRotationMatrix();
      for (int k = 0; k < 3; ++k) d->qpos[k] = r.base_position[k];
      for (int k = 0; k < 4; ++k) d->qpos[3 + k] = r.base_quat[k];
      const Vector3d w_body = Rb.transpose() * r.base_omega;  // MuJoCo: the free joint's angular rate, body frame
      for (int k = 0; k < 3; ++k) d->qvel[k] = r.base_velocity[k], d->qvel[3 + k] = w_body[k];
      VectorXd friction(sm.n);
      for (int i = 1; i <= sm.n; ++i) {
        const double qd = r.dq[i - 1];
        friction[i - 1] = -sm.friction[i] * std::tanh(qd / sm.friction_smoothing_velocity);  // [N m]
        d->qpos[qadr[i]] = r.q[i - 1];
        d->qvel[dadr[i]] = qd;
        d->qfrc_applied[dadr[i]] = r.tau[i - 1] + friction[i - 1];
        max_qd = std::max(max_qd, std::abs(qd));
        max_friction = std::max(max_friction, std::abs(friction[i - 1]));
      }
      mj_forward(m, d);
      auto peer_vdot = [&] {
        VectorXd v(6 + sm.n);
        const Vector3d alpha = Rb * Vector3d(d->qacc[3], d->qacc[4], d->qacc[5]);
        for (int k = 0; k < 3; ++k) v[k] = d->qacc[k], v[3 + k] = alpha[k];
        for (int i = 1; i <= sm.n; ++i) v[5 + i] = d->qacc[dadr[i]];
        return v;
      };
      const VectorXd peer = peer_vdot();
      VectorXd logged(6 + sm.n);
      logged << r.base_acceleration, r.base_alpha, r.ddq;
      const double e = (logged - peer).norm() / std::max(peer.norm(), 1e-12);
      worst = std::max(worst, e);
      EXPECT_LE(e, kTol) << "t = " << r.t << "\nlogged " << logged.transpose() << "\nmujoco " << peer.transpose();
      // the friction matters at these rates: without it MuJoCo's accelerations differ from the log
      for (int i = 1; i <= sm.n; ++i) d->qfrc_applied[dadr[i]] = r.tau[i - 1];
      mj_forward(m, d);
      if (friction.norm() > 0.1 * kFriction)
        worst_no_friction = std::min(worst_no_friction, (logged - peer_vdot()).norm() / peer.norm());
    }
    std::printf("[ replay ] %s: %zu rows, worst relative error of the accelerations %.3e; without the friction "
                "torque at least %.3e; peak |qd| %.3g rad/s, peak |friction| %.3g N m\n",
                c.scenario, log.rows.size(), worst, worst_no_friction, max_qd, max_friction);
    EXPECT_GT(max_qd, 0.1);                // the arm does move
    EXPECT_GT(worst_no_friction, 1e-6);    // the friction torque is what closes the gap
    EXPECT_GT(log.rows.back().base_omega.norm(), 1e-3);  // the base spins
    mj_deleteData(d);
    mj_deleteModel(m);
  }
}

}  // namespace
}  // namespace capture
