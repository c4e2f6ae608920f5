#include "ros2/robot_frames.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include "core/planar/kinematics.h"

namespace capture::ros2 {

FramePose planar_pose(const Vector2d& p, double angle) {
  FramePose f;
  f.position = {p.x(), p.y(), 0.0};
  // Rotation by `angle` about +z; sign chosen so that w >= 0 (the same rotation).
  double w = std::cos(0.5 * angle), z = std::sin(0.5 * angle);
  if (w < 0) w = -w, z = -z;
  f.quat = {w, 0.0, 0.0, z};
  return f;
}

std::array<double, 4> quat_of(const spatial::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  const double sgn = q.w() < 0 ? -1.0 : 1.0;
  return {sgn * q.w(), sgn * q.x(), sgn * q.y(), sgn * q.z()};
}

namespace {

FramePose pose_of(const spatial::Matrix3d& R, const spatial::Vector3d& p) {
  FramePose f;
  f.position = {p.x(), p.y(), p.z()};
  f.quat = quat_of(R);
  return f;
}

}  // namespace

RobotFrames::RobotFrames(const Model& model, const std::string& prefix)
    : spatial_(false), n_(model.n()), planar_(model), ws_(make_workspace(model)) {
  vel_zero_ = VecX::Zero(model.nv());
  for (int i = 1; i <= n_; ++i) joint_names_.push_back("joint_" + std::to_string(i));
  frame_ids_.push_back(prefix + "base");
  for (int i = 1; i <= n_; ++i) frame_ids_.push_back(prefix + "link_" + std::to_string(i));
  frame_ids_.push_back(prefix + "end_effector");
  frame_ids_.push_back(prefix + "target");
  base_index_ = 0;
  ee_index_ = n_ + 1;
  base_com_id_ = prefix + "base_com";
}

RobotFrames::RobotFrames(const spatial::SpatialModel& model, const std::string& prefix)
    : spatial_(true), n_(model.n), model_(model), sws_(std::in_place, model) {
  for (int i = 1; i <= n_; ++i) joint_names_.push_back(model.joint_names[static_cast<std::size_t>(i)]);
  bool target_taken = false;
  for (std::size_t f = 0; f < model.frames.size(); ++f) {
    const auto& fr = model.frames[f];
    frame_ids_.push_back(prefix + fr.name);
    if (fr.name == model.body_names[0]) base_index_ = static_cast<int>(f);
    if (fr.name == "target") target_taken = true;
  }
  frame_ids_.push_back(prefix + (target_taken ? "capture_target" : "target"));
  ee_index_ = -1;
  base_com_id_ = prefix + "base_com";
}

void RobotFrames::planar_poses(const VecX& pos, const Vector2d& target_world, std::vector<FramePose>& out) {
  if (spatial_) throw std::logic_error("RobotFrames::planar_poses on a URDF robot");
  forward_kinematics(planar_, ws_, pos, vel_zero_);
  out.resize(frame_ids_.size());
  out[0] = planar_pose(ws_.com_world[0], ws_.angle[0]);
  for (int i = 1; i <= n_; ++i) out[static_cast<std::size_t>(i)] = planar_pose(ws_.joint_world[i], ws_.angle[i]);
  out[static_cast<std::size_t>(n_ + 1)] = planar_pose(ws_.r_ee_world, ws_.angle[n_]);
  out[static_cast<std::size_t>(n_ + 2)] = planar_pose(target_world, 0.0);
  base_com_ = planar_pose(ws_.com_world[0], 0.0);
}

void RobotFrames::spatial_poses(const spatial::VecQ& q, const spatial::Vector3d& target_position,
                                const Eigen::Vector4d& target_quat, std::vector<FramePose>& out) {
  if (!spatial_) throw std::logic_error("RobotFrames::spatial_poses on a planar robot");
  spatial::forward_kinematics(model_, q, *sws_);
  out.resize(frame_ids_.size());
  for (std::size_t f = 0; f < model_.frames.size(); ++f)
    out[f] = frame_point_pose(static_cast<int>(f), spatial::Vector3d::Zero(), spatial::Matrix3d::Identity());
  const auto& X0 = sws_->X_world[0];
  base_com_ = pose_of(spatial::Matrix3d::Identity(), X0.R * model_.inertia[0].com + X0.p);
  FramePose& t = out.back();
  t.position = {target_position.x(), target_position.y(), target_position.z()};
  const double norm = target_quat.norm();
  if (norm > 0) {
    const double sgn = target_quat[0] < 0 ? -1.0 : 1.0;
    t.quat = {sgn * target_quat[0] / norm, sgn * target_quat[1] / norm, sgn * target_quat[2] / norm,
              sgn * target_quat[3] / norm};
  } else {
    t.quat = {1.0, 0.0, 0.0, 0.0};
  }
}

FramePose RobotFrames::body_pose(int i) const {
  const auto& X = sws_->X_world[static_cast<std::size_t>(i)];
  return pose_of(X.R, X.p);
}

FramePose RobotFrames::frame_point_pose(int frame, const spatial::Vector3d& offset_frame,
                                        const spatial::Matrix3d& rotation_frame) const {
  const auto& fr = model_.frames[static_cast<std::size_t>(frame)];
  const auto& X = sws_->X_world[static_cast<std::size_t>(fr.body)];
  const spatial::Matrix3d R = X.R * fr.X_body.R;
  const spatial::Vector3d p = X.R * (fr.X_body.R * offset_frame + fr.X_body.p) + X.p;
  return pose_of(R * rotation_frame, p);
}

// ------------------------------------------------------------------ URDF

namespace {

/// Shortest text that reads back as the same double.
std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (const char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += static_cast<unsigned char>(c) < 0x20 ? '_' : c;  // XML 1.0 has no control characters
    }
  }
  return o;
}

std::string xyz(double x, double y, double z) { return num(x) + " " + num(y) + " " + num(z); }

void inertial(std::string& u, double mass, double com_x, double ixx, double iyy, double izz) {
  u += "    <inertial>\n      <origin xyz=\"" + xyz(com_x, 0, 0) + "\" rpy=\"0 0 0\"/>\n      <mass value=\"" + num(mass) +
       "\"/>\n      <inertia ixx=\"" + num(ixx) + "\" ixy=\"0\" ixz=\"0\" iyy=\"" + num(iyy) + "\" iyz=\"0\" izz=\"" + num(izz) +
       "\"/>\n    </inertial>\n";
}

void visual(std::string& u, const std::string& origin_xyz, const std::string& geometry, const char* material) {
  u += "    <visual>\n      <origin xyz=\"" + origin_xyz + "\" rpy=\"0 0 0\"/>\n      <geometry>" + geometry +
       "</geometry>\n      <material name=\"" + material + "\"/>\n    </visual>\n";
}

}  // namespace

std::string planar_urdf(const Model& model, const std::string& name) {
  const int n = model.n();
  std::string u = "<?xml version=\"1.0\"?>\n";
  u += "<!-- Generated by capture (ros2/robot_frames.cpp planar_urdf) from the planar model: masses, centres of\n"
       "     mass and Izz are the model's; the out-of-plane moments are a solid body's of that Izz (docs/ros2.md).\n"
       "     The robot moves in the x-y plane: revolute joints about z. -->\n";
  u += "<robot name=\"" + xml_escape(name) + "\">\n";
  u += "  <material name=\"capture_base\"><color rgba=\"0.55 0.6 0.7 1\"/></material>\n";
  u += "  <material name=\"capture_link\"><color rgba=\"0.9 0.55 0.2 1\"/></material>\n";
  u += "  <material name=\"capture_joint\"><color rgba=\"0.25 0.25 0.25 1\"/></material>\n";
  u += "  <material name=\"capture_tool\"><color rgba=\"0.8 0.1 0.1 1\"/></material>\n";

  // Base: the cube of its mass and Izz (Ixx = Iyy = Izz = m s^2 / 6).
  const double side = std::sqrt(6.0 * model.base_inertia / model.base_mass);
  double reach = 0.0;
  for (const auto& L : model.links) reach = std::max(reach, L.length);
  const double joint_r = 0.06 * std::max(reach, 1e-3), joint_h = 2.5 * joint_r;
  u += "  <link name=\"base\">\n";
  inertial(u, model.base_mass, 0.0, model.base_inertia, model.base_inertia, model.base_inertia);
  visual(u, "0 0 0", "<box size=\"" + xyz(side, side, side) + "\"/>", "capture_base");
  u += "  </link>\n";

  for (int i = 1; i <= n; ++i) {
    const LinkParams& L = model.links[static_cast<std::size_t>(i - 1)];
    const std::string parent = i == 1 ? "base" : "link_" + std::to_string(i - 1);
    const std::string child = "link_" + std::to_string(i);
    const double ox = i == 1 ? model.mount_base.x() : model.links[static_cast<std::size_t>(i - 2)].length;
    const double oy = i == 1 ? model.mount_base.y() : 0.0;
    const bool bounded = std::isfinite(L.limits.q_min) && std::isfinite(L.limits.q_max);
    u += "  <joint name=\"joint_" + std::to_string(i) + "\" type=\"" + (bounded ? "revolute" : "continuous") + "\">\n";
    u += "    <parent link=\"" + parent + "\"/>\n    <child link=\"" + child + "\"/>\n";
    u += "    <origin xyz=\"" + xyz(ox, oy, 0) + "\" rpy=\"0 0 0\"/>\n    <axis xyz=\"0 0 1\"/>\n";
    if (bounded) {
      // URDF requires effort and velocity; the planar model bounds neither torque nor (unless set) speed.
      const double vel = std::isfinite(L.limits.qd_max) ? L.limits.qd_max : 1e9;
      u += "    <!-- effort: no bound in the planar model; velocity: the model's qd_max, 1e9 when unbounded -->\n";
      u += "    <limit lower=\"" + num(L.limits.q_min) + "\" upper=\"" + num(L.limits.q_max) + "\" effort=\"1e9\" velocity=\"" +
           num(vel) + "\"/>\n";
    }
    u += "  </joint>\n";
    // A square bar of the link's length with the model's Izz: Izz = Iyy = m (L^2 + w^2) / 12, Ixx = m w^2 / 6.
    const double w2 = 12.0 * L.inertia / L.mass - L.length * L.length;
    const double ixx = w2 > 0 ? L.mass * w2 / 6.0 : L.inertia / 100.0;
    const double w_vis = std::clamp(w2 > 0 ? std::sqrt(w2) : 0.05 * L.length, 0.02 * L.length, 0.2 * L.length);
    u += "  <link name=\"" + child + "\">\n";
    inertial(u, L.mass, L.com, ixx, L.inertia, L.inertia);
    visual(u, xyz(0.5 * L.length, 0, 0), "<box size=\"" + xyz(L.length, w_vis, w_vis) + "\"/>", "capture_link");
    visual(u, "0 0 0", "<cylinder radius=\"" + num(joint_r) + "\" length=\"" + num(joint_h) + "\"/>", "capture_joint");
    u += "  </link>\n";
  }
  const double tip = n > 0 ? model.links.back().length : 0.0;
  u += "  <joint name=\"end_effector_mount\" type=\"fixed\">\n";
  u += "    <parent link=\"" + std::string(n > 0 ? "link_" + std::to_string(n) : "base") + "\"/>\n";
  u += "    <child link=\"end_effector\"/>\n";
  u += "    <origin xyz=\"" + xyz(tip, 0, 0) + "\" rpy=\"0 0 0\"/>\n  </joint>\n";
  u += "  <link name=\"end_effector\">\n    <!-- the end-effector point: a frame, no mass -->\n";
  visual(u, "0 0 0", "<sphere radius=\"" + num(0.7 * joint_r) + "\"/>", "capture_tool");
  u += "  </link>\n</robot>\n";
  return u;
}

}  // namespace capture::ros2
