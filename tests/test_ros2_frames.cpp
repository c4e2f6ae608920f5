// ros2/robot_frames.h: the ROS 2 names and TF frames of a robot, and the
// generated URDF of a planar robot.
// - planar_urdf parses with urdfdom (Debian's liburdfdom, the parser rviz2's
//   robot_state_publisher uses), has the names of the convention, the model's
//   masses, CoMs and Izz, and for the reference robot the out-of-plane
//   moments of the hand-written robots/paper_planar.urdf;
// - its kinematics are the planar model's: the URDF loaded by the project's
//   spatial loader and moved by the spatial forward kinematics puts every link
//   where RobotFrames (the planar forward kinematics) puts its frame;
// - a URDF robot's frames equal an independent chain of urdfdom joint origins
//   and axis rotations, composed here.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <urdf_parser/urdf_parser.h>

#include "ros2/robot_frames.h"
#include "urdf/urdf_loader.h"

namespace capture {
namespace {

using ros2::FramePose;
using ros2::RobotFrames;

std::string read_robot(const std::string& name) {
  std::ifstream f(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + name);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

Eigen::Quaterniond quat(const FramePose& f) { return {f.quat[0], f.quat[1], f.quat[2], f.quat[3]}; }
Eigen::Vector3d position_of(const FramePose& f) { return {f.position[0], f.position[1], f.position[2]}; }

/// Rotation distance [rad] between two unit quaternions.
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

Model three_link_with_limits() {
  Model m = reference_robot();
  m.mount_base = Vector2d(0.3, -0.1);
  m.links[1].length = 0.7;
  m.links[1].com = 0.2;
  m.links[1].inertia = 0.3;
  m.links[2].limits.q_min = -1.5;
  m.links[2].limits.q_max = 2.0;
  m.links[2].limits.qd_max = 3.0;
  return m;
}

TEST(PlanarUrdf, ParsesWithUrdfdomWithTheConventionsNamesAndTheModelsInertials) {
  const Model m = three_link_with_limits();
  const std::string text = ros2::planar_urdf(m, "my <robot>");
  const auto urdf = urdf::parseURDF(text);
  ASSERT_TRUE(urdf) << text;
  EXPECT_EQ(urdf->getName(), "my <robot>");
  ASSERT_TRUE(urdf->getRoot());
  EXPECT_EQ(urdf->getRoot()->name, "base");
  for (const char* link : {"base", "link_1", "link_2", "link_3", "end_effector"}) EXPECT_TRUE(urdf->getLink(link)) << link;
  const auto base = urdf->getLink("base");
  EXPECT_DOUBLE_EQ(base->inertial->mass, m.base_mass);
  EXPECT_DOUBLE_EQ(base->inertial->izz, m.base_inertia);
  ASSERT_TRUE(base->visual);
  EXPECT_EQ(base->visual->geometry->type, urdf::Geometry::BOX);
  for (int i = 1; i <= 3; ++i) {
    const auto& L = m.links[static_cast<std::size_t>(i - 1)];
    const auto link = urdf->getLink("link_" + std::to_string(i));
    ASSERT_TRUE(link && link->inertial);
    EXPECT_DOUBLE_EQ(link->inertial->mass, L.mass);
    EXPECT_DOUBLE_EQ(link->inertial->izz, L.inertia);
    EXPECT_DOUBLE_EQ(link->inertial->origin.position.x, L.com);
    EXPECT_GE(link->inertial->ixx + link->inertial->iyy, link->inertial->izz);  // triangle inequality
    EXPECT_GE(link->visual_array.size(), 2u);  // the bar and the joint's cylinder
    const auto joint = urdf->getJoint("joint_" + std::to_string(i));
    ASSERT_TRUE(joint);
    EXPECT_EQ(joint->parent_link_name, i == 1 ? "base" : "link_" + std::to_string(i - 1));
    EXPECT_EQ(joint->axis.z, 1.0);
    EXPECT_EQ(joint->type, i == 3 ? urdf::Joint::REVOLUTE : urdf::Joint::CONTINUOUS);
  }
  const auto j3 = urdf->getJoint("joint_3");
  EXPECT_DOUBLE_EQ(j3->limits->lower, -1.5);
  EXPECT_DOUBLE_EQ(j3->limits->upper, 2.0);
  EXPECT_DOUBLE_EQ(j3->limits->velocity, 3.0);
  EXPECT_DOUBLE_EQ(urdf->getJoint("joint_1")->parent_to_joint_origin_transform.position.x, 0.3);
  EXPECT_DOUBLE_EQ(urdf->getJoint("joint_1")->parent_to_joint_origin_transform.position.y, -0.1);
  EXPECT_DOUBLE_EQ(urdf->getJoint("joint_3")->parent_to_joint_origin_transform.position.x, 0.7);
  EXPECT_EQ(urdf->getJoint("end_effector_mount")->type, urdf::Joint::FIXED);
}

TEST(PlanarUrdf, ReferenceRobotHasTheHandWrittenPaperPlanarInertials) {
  const auto generated = urdf::parseURDF(ros2::planar_urdf(reference_robot()));
  const auto shipped = urdf::parseURDF(read_robot("paper_planar.urdf"));
  ASSERT_TRUE(generated && shipped);
  for (const char* link : {"base", "link_1", "link_2", "link_3"}) {
    const auto& a = *generated->getLink(link)->inertial;
    const auto& b = *shipped->getLink(link)->inertial;
    EXPECT_DOUBLE_EQ(a.mass, b.mass) << link;
    EXPECT_NEAR(a.ixx, b.ixx, 1e-6) << link;  // paper_planar.urdf prints 0.0041333
    EXPECT_NEAR(a.iyy, b.iyy, 1e-12) << link;
    EXPECT_NEAR(a.izz, b.izz, 1e-12) << link;
    EXPECT_NEAR(a.origin.position.x, b.origin.position.x, 1e-15) << link;
  }
}

TEST(PlanarUrdf, ItsKinematicsAreThePlanarModels) {
  const Model m = three_link_with_limits();
  spatial::SpatialModel sm;
  std::vector<urdf_io::UrdfError> errors;
  ASSERT_TRUE(urdf_io::load_urdf(ros2::planar_urdf(m), sm, errors)) << (errors.empty() ? "" : errors[0].to_string());
  ASSERT_EQ(sm.n, 3);
  RobotFrames planar(m), spatial(sm);
  EXPECT_EQ(planar.joint_names(), (std::vector<std::string>{"joint_1", "joint_2", "joint_3"}));
  EXPECT_EQ(spatial.joint_names(), planar.joint_names());
  EXPECT_EQ(planar.frame_ids(),
            (std::vector<std::string>{"base", "link_1", "link_2", "link_3", "end_effector", "target"}));
  std::map<std::string, int> spatial_index;
  for (std::size_t i = 0; i < spatial.frame_ids().size(); ++i) spatial_index[spatial.frame_ids()[i]] = static_cast<int>(i);
  // Every planar frame but the target is a URDF link of the generated robot.
  for (std::size_t i = 0; i + 1 < planar.frame_ids().size(); ++i) EXPECT_TRUE(spatial_index.count(planar.frame_ids()[i]));

  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<FramePose> a, b;
  for (int trial = 0; trial < 20; ++trial) {
    VecX pos(m.nv());
    for (int k = 0; k < m.nv(); ++k) pos[k] = u(rng);
    const Vector2d target(u(rng), u(rng));
    planar.planar_poses(pos, target, a);
    spatial::VecQ q(sm.nq());
    q.head<3>() = Eigen::Vector3d(pos[0], pos[1], 0.0);
    const Eigen::Quaterniond qb(Eigen::AngleAxisd(pos[2], Eigen::Vector3d::UnitZ()));
    q.segment<4>(3) = Eigen::Vector4d(qb.w(), qb.x(), qb.y(), qb.z());
    q.tail(3) = pos.tail(3);
    spatial.spatial_poses(q, Eigen::Vector3d(target.x(), target.y(), 0.0), Eigen::Vector4d(1, 0, 0, 0), b);
    for (std::size_t i = 0; i < a.size(); ++i) {
      const FramePose& other = planar.frame_ids()[i] == "target" ? b.back() : b[static_cast<std::size_t>(spatial_index[planar.frame_ids()[i]])];
      EXPECT_LT((position_of(a[i]) - position_of(other)).norm(), 1e-12) << planar.frame_ids()[i];
      EXPECT_LT(angle_between(quat(a[i]), quat(other)), 1e-12) << planar.frame_ids()[i];
      EXPECT_GE(a[i].quat[0], 0.0);
    }
    // base_com: the base's centre of mass (the planar base frame's origin) with world axes.
    EXPECT_EQ(planar.base_com_frame(), "base_com");
    EXPECT_EQ(planar.base_com_pose().position, (std::array<double, 3>{pos[0], pos[1], 0.0}));
    EXPECT_EQ(planar.base_com_pose().quat, (std::array<double, 4>{1, 0, 0, 0}));
  }
}

/// World transform of every link of a urdfdom model at joint positions `q` (by joint name), root at `root`.
void chain(const urdf::LinkConstSharedPtr& link, const Eigen::Isometry3d& T, const std::map<std::string, double>& q,
           std::map<std::string, Eigen::Isometry3d>& out) {
  out[link->name] = T;
  for (const auto& j : link->child_joints) {
    const auto& o = j->parent_to_joint_origin_transform;
    Eigen::Isometry3d Tj = Eigen::Isometry3d::Identity();
    Tj.translate(Eigen::Vector3d(o.position.x, o.position.y, o.position.z));
    double x, y, z, w;
    o.rotation.getQuaternion(x, y, z, w);
    Tj.rotate(Eigen::Quaterniond(w, x, y, z));
    const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
    const auto it = q.find(j->name);
    if (it != q.end()) {
      if (j->type == urdf::Joint::PRISMATIC)
        Tj.translate(it->second * axis);
      else
        Tj.rotate(Eigen::AngleAxisd(it->second, axis.normalized()));
    }
    for (const auto& child : link->child_links)
      if (child->name == j->child_link_name) chain(child, T * Tj, q, out);
  }
}

TEST(RobotFrames, UrdfRobotFramesAreItsLinksPlacedByTheirJointChain) {
  const std::string text = read_robot("servicer_7dof.urdf");
  spatial::SpatialModel sm;
  std::vector<urdf_io::UrdfError> errors;
  ASSERT_TRUE(urdf_io::load_urdf(text, sm, errors));
  const auto urdf = urdf::parseURDF(text);
  ASSERT_TRUE(urdf);
  RobotFrames frames(sm, "run_7/");
  ASSERT_EQ(frames.n(), sm.n);
  EXPECT_EQ(frames.parent_frame(), "world");
  std::vector<urdf::LinkSharedPtr> links;
  urdf->getLinks(links);
  EXPECT_EQ(frames.frame_ids().size(), links.size() + 1);  // every URDF link and the target
  EXPECT_EQ(frames.frame_ids().back(), "run_7/target");
  EXPECT_EQ(frames.frame_ids()[static_cast<std::size_t>(frames.base_index())], "run_7/" + urdf->getRoot()->name);

  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  spatial::VecQ q(sm.nq());
  q.head<3>() = Eigen::Vector3d(0.4, -1.2, 2.0);
  const Eigen::Quaterniond qb = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized();
  q.segment<4>(3) = Eigen::Vector4d(qb.w(), qb.x(), qb.y(), qb.z());
  std::map<std::string, double> by_name;
  for (int i = 0; i < sm.n; ++i) {
    q[7 + i] = u(rng);
    by_name[frames.joint_names()[static_cast<std::size_t>(i)]] = q[7 + i];
  }
  std::vector<FramePose> poses;
  frames.spatial_poses(q, Eigen::Vector3d(1, 2, 3), Eigen::Vector4d(-2, 0, 0, 0), poses);
  ASSERT_EQ(poses.size(), frames.frame_ids().size());
  EXPECT_EQ(poses.back().quat, (std::array<double, 4>{1, 0, 0, 0}));  // normalized, w >= 0
  Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  T0.translate(Eigen::Vector3d(q.head<3>()));
  T0.rotate(qb);
  std::map<std::string, Eigen::Isometry3d> expected;
  chain(urdf->getRoot(), T0, by_name, expected);
  for (std::size_t i = 0; i + 1 < poses.size(); ++i) {
    const std::string name = frames.frame_ids()[i].substr(6);
    ASSERT_TRUE(expected.count(name)) << name;
    EXPECT_LT((position_of(poses[i]) - expected[name].translation()).norm(), 1e-12) << name;
    EXPECT_LT(angle_between(quat(poses[i]), Eigen::Quaterniond(expected[name].rotation())), 1e-12) << name;
  }
  // base_com: the merged base's centre of mass, world axes.
  EXPECT_EQ(frames.base_com_frame(), "run_7/base_com");
  const Eigen::Vector3d com = expected[urdf->getRoot()->name] * sm.inertia[0].com;
  EXPECT_LT((position_of(frames.base_com_pose()) - com).norm(), 1e-12);
  EXPECT_EQ(frames.base_com_pose().quat, (std::array<double, 4>{1, 0, 0, 0}));
  // Bodies: body 0 is the root link, body i the child link of moving joint i - 1 (server/publisher.h LinkFrames).
  for (int i = 0; i <= sm.n; ++i) {
    const std::string& name = sm.body_names[static_cast<std::size_t>(i)];
    EXPECT_LT((position_of(frames.body_pose(i)) - expected[name].translation()).norm(), 1e-12) << name;
  }
}

}  // namespace
}  // namespace capture
