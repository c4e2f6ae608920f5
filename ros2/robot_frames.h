// ROS 2 names and frames of a capture robot: what the MCAP
// recordings (ros2/run_mcap.h) and the live ROS 2 mirror
// publish as sensor_msgs/JointState names and tf2 frames, so that rviz2 and
// Foxglove draw the robot from its robot_description.
//
// Naming convention (docs/ros2.md):
// - Joints: planar robots "joint_1" .. "joint_n"; URDF robots the URDF joint
//   names of the moving joints, in model order (spatial::SpatialModel).
// - TF frames, every one a child of the parent frame "world" (never prefixed):
//   planar: "base" (the base's centre of mass, x along the base angle),
//     "link_1" .. "link_n" (link i's frame: origin at joint i, x along the
//     link), "end_effector" (the tip of link n, link n's axes), "target" (the
//     target point, world axes). base, link_i and end_effector are the link
//     names of planar_urdf(), so rviz2 / Foxglove place its visuals on them.
//   URDF robots: every URDF link (moving bodies and the links merged into
//     them by fixed joints, spatial::SpatialModel::frames order), then
//     "target" (the grasp frame of the target: position, and orientation for
//     POSE runs; world axes otherwise), "capture_target" if the URDF already
//     has a link named "target".
//   Both: "base_com" (base_com_frame(), not in frame_ids()): the base's centre
//     of mass with world axes, the frame of the reaction wrench on the base.
// - An optional per-run prefix (e.g. "run_<id>/") goes before every frame id
//   but "world": several runs then share one /tf tree without clashing.
// - Planar robots live in the world x-y plane (z = 0), angles about +z.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/planar/model.h"
#include "core/planar/workspace.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/model.h"

namespace capture::ros2 {

/// A frame's pose in the parent frame ("world").
struct FramePose {
  std::array<double, 3> position{};         ///< [m] frame origin, world
  std::array<double, 4> quat{1.0, 0, 0, 0};  ///< (w, x, y, z) unit, frame -> world, w >= 0
};

/// The robot's names and a workspace to compute its frames' world poses.
/// Built once per run; poses() allocates nothing after construction.
class RobotFrames {
 public:
  /// A planar robot (core/planar/model.h).
  explicit RobotFrames(const Model& model, const std::string& prefix = "");
  /// A URDF robot (core/spatial/model.h).
  explicit RobotFrames(const spatial::SpatialModel& model, const std::string& prefix = "");

  bool spatial() const { return spatial_; }
  int n() const { return n_; }  ///< moving joints
  /// n names, in the order of q (JointState.name).
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  /// Every TF child frame id, prefix included, in the order poses() fills.
  const std::vector<std::string>& frame_ids() const { return frame_ids_; }
  /// "world": the parent of every frame (header.frame_id of /tf, /base_pose, /ee_pose).
  const std::string& parent_frame() const { return parent_; }
  /// Index in frame_ids() of the base frame (planar "base", URDF: the root link).
  int base_index() const { return base_index_; }
  /// Index in frame_ids() of "target" (the last frame).
  int target_index() const { return static_cast<int>(frame_ids_.size()) - 1; }
  /// Planar robots: index of "end_effector"; URDF robots: -1 (the end-effector
  /// link is one of the URDF links; the /ee_pose topic carries the point).
  int end_effector_index() const { return ee_index_; }
  /// "base_com" (prefixed): the base's centre of mass with world axes, the
  /// frame in which the reaction wrench on the base is expressed (force and
  /// moment about the CoM, world axes; WrenchStamped.header.frame_id). Not in
  /// frame_ids(): publishers of /tf add it (base_com_pose()) where they
  /// publish the reaction.
  const std::string& base_com_frame() const { return base_com_id_; }
  /// After planar_poses / spatial_poses: the pose of base_com_frame().
  const FramePose& base_com_pose() const { return base_com_; }

  /// Planar: the world pose of every frame at pos = [x_b, y_b, theta_b, q_1..q_n]
  /// (dim 3 + n: base CoM [m] world, base angle [rad], joints [rad]; the
  /// workspace convention of core/planar/workspace.h), the target point at
  /// target_world [m]. Uses the core's forward_kinematics. out: frame_ids().size().
  void planar_poses(const VecX& pos, const Vector2d& target_world, std::vector<FramePose>& out);
  /// URDF robots: q = [p_base (3); quat (w, x, y, z); joints (n)] (nq = 7 + n,
  /// core/spatial/model.h), the target's grasp point [m] and orientation
  /// (w, x, y, z). Uses the core's spatial forward_kinematics. out: frame_ids().size().
  void spatial_poses(const spatial::VecQ& q, const spatial::Vector3d& target_position,
                     const Eigen::Vector4d& target_quat, std::vector<FramePose>& out);
  /// URDF robots, after spatial_poses: the world pose of body i (0: the base,
  /// i >= 1: the child link of moving joint i - 1, 0-based), as the server's
  /// LinkFrames (server/publisher.h). i in [0, n].
  FramePose body_pose(int i) const;
  /// URDF robots, after spatial_poses: the pose of a point rigidly attached to
  /// frame `frame` (spatial::SpatialModel::frames index) at `offset_frame` [m],
  /// with axes R_frame * rotation_frame (the end-effector of a scenario).
  FramePose frame_point_pose(int frame, const spatial::Vector3d& offset_frame,
                             const spatial::Matrix3d& rotation_frame) const;

 private:
  bool spatial_ = false;
  int n_ = 0;
  std::string parent_ = "world";
  std::vector<std::string> joint_names_, frame_ids_;
  int base_index_ = 0, ee_index_ = -1;
  std::string base_com_id_;
  FramePose base_com_;
  // planar
  Model planar_;
  Workspace ws_;
  VecX vel_zero_;
  // spatial
  spatial::SpatialModel model_;
  std::optional<spatial::SpatialWorkspace> sws_;
};

/// A planar robot's world pose of a frame at (x, y) [m], angle [rad] about +z.
FramePose planar_pose(const Vector2d& p, double angle);
/// (w, x, y, z), w >= 0, of a rotation matrix.
std::array<double, 4> quat_of(const spatial::Matrix3d& R);

/// A URDF document of a planar robot, for robot_description: links "base",
/// "link_1".."link_n", "end_effector" (fixed to link n at its length), joints
/// "joint_1".."joint_n" revolute about z (continuous when the model has no
/// position limits; revolute with lower/upper otherwise), joint 1 at the
/// mount, joint i+1 at link i's length. Inertials: the model's masses, CoMs
/// and Izz; the out-of-plane moments, which the planar model does not have,
/// are those of a solid body of that Izz (docs/ros2.md): the base a cube
/// (Ixx = Iyy = Izz, side sqrt(6 Izz / m)), a link a square bar of its length
/// (Iyy = Izz, Ixx = m w^2 / 6 with w^2 = 12 Izz / m - L^2, or Izz / 100 when
/// that is not positive). Visuals: the base's cube, a box per link along its x
/// axis, a cylinder per joint, a sphere at the end-effector. `name`: the robot
/// name (XML-escaped).
std::string planar_urdf(const Model& model, const std::string& name = "capture_planar");

}  // namespace capture::ros2
