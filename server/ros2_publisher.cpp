// The ROS 2-typed mirror of the live stream (issue 21; docs/ros2.md "Live topics").
#include "server/ros2_publisher.h"

#include <dds/dds.h>

#include <Eigen/Geometry>
#include <array>
#include <mutex>
#include <unordered_map>

#include "dds/ros2_topics.h"
#include "server/log.h"
#include "urdf/urdf_loader.h"

namespace capture::server {
namespace {

namespace r2 = dds::ros2;
using Eigen::Quaterniond;
using Eigen::Vector3d;

enum Topic { kJointStates, kBasePose, kEePose, kReaction, kRobotDescription, kClock, kTopics };
constexpr const char* kTopicName[kTopics] = {r2::kJointStates, r2::kBasePose, r2::kEePose,
                                             r2::kReaction,    r2::kRobotDescription, r2::kClock};
const dds_topic_descriptor_t* const kTopicType[kTopics] = {
    &sensor_msgs_msg_dds__JointState__desc,   &geometry_msgs_msg_dds__PoseStamped__desc,
    &geometry_msgs_msg_dds__PoseStamped__desc, &geometry_msgs_msg_dds__WrenchStamped__desc,
    &std_msgs_msg_dds__String__desc,          &rosgraph_msgs_msg_dds__Clock__desc};

char* chars(const std::string& s) { return const_cast<char*>(s.c_str()); }
char kWorld[] = "world";
char kEmpty[] = "";

void put(geometry_msgs_msg_dds__Quaternion_& o, const Quaterniond& q) {
  o.x = q.x();
  o.y = q.y();
  o.z = q.z();
  o.w = q.w();
}
void put(geometry_msgs_msg_dds__Point_& o, const Vector3d& p) {
  o.x = p.x();
  o.y = p.y();
  o.z = p.z();
}
void put(geometry_msgs_msg_dds__Vector3_& o, const Vector3d& p) {
  o.x = p.x();
  o.y = p.y();
  o.z = p.z();
}
Quaterniond wxyz(const double* q) { return Quaterniond(q[0], q[1], q[2], q[3]); }
Quaterniond wxyz(const Eigen::Vector4d& q) { return Quaterniond(q[0], q[1], q[2], q[3]); }

/// One link frame of the robot on rt/tf: rigidly attached to a body.
struct LinkFrame {
  int body = 0;                             ///< body index (0: the base)
  Vector3d p = Vector3d::Zero();            ///< [m] frame origin in the body frame
  Quaterniond q = Quaterniond::Identity();  ///< frame -> body
};

/// What a running run publishes, set up in run_started; touched by the run's
/// worker thread only (publish_* and run_finished come from it), so the
/// buffers need no lock.
struct Run {
  std::string id, prefix;  ///< prefix: "run_<id>/"
  std::array<dds_entity_t, kTopics> topic{}, writer{};
  bool spatial = false;
  std::vector<std::string> joint_names;
  std::vector<char*> joint_ptrs;
  std::string base_frame;              ///< prefix + the base link
  std::vector<std::string> child;      ///< prefix + link name, one per TF frame
  std::vector<LinkFrame> links;        ///< the same order
  std::vector<geometry_msgs_msg_dds__TransformStamped_> tf;  ///< fixed buffer of the TF message
  // Spatial robots.
  Vector3d base_com = Vector3d::Zero();        ///< [m] base CoM, base frame
  int ee_body = 0;                             ///< body of the end-effector link
  Quaterniond ee_q = Quaterniond::Identity();  ///< end-effector link frame -> its body
  bool pose_task = false;                      ///< POSE: the sample's ee_quat is the end-effector frame
  // Planar robots.
  Vector3d mount = Vector3d::Zero();  ///< [m] joint 1 in the base frame
  std::vector<double> length;         ///< [m] link lengths
};

class Ros2Publisher : public LivePublisher {
 public:
  explicit Ros2Publisher(dds_entity_t pp) : pp_(pp) {
    tf_topic_ = dds_create_topic(pp_, &tf2_msgs_msg_dds__TFMessage__desc, r2::kTfTopic, nullptr, nullptr);
    dds_qos_t* qos = r2::writer_qos(false, 100);
    tf_writer_ = tf_topic_ > 0 ? dds_create_writer(pp_, tf_topic_, qos, nullptr) : tf_topic_;
    dds_delete_qos(qos);
  }
  ~Ros2Publisher() override { dds_delete(pp_); }
  bool ok() const { return tf_writer_ > 0; }

  void run_started(const std::string& run_id, const v1::Scenario& sc, int attempt) override {
    (void)attempt;
    auto r = std::make_unique<Run>();
    r->id = run_id;
    r->prefix = r2::frame_prefix(run_id);
    std::string urdf, err;
    if (!describe(sc, *r, urdf, err)) {
      warn(run_id, "ROS 2 topics: not published (" + err + ")");
      return;
    }
    const std::string ns = r2::run_namespace(run_id);
    for (int k = 0; k < kTopics; ++k) {
      const std::string name = r2::dds_topic_name(ns + "/" + kTopicName[k]);
      r->topic[k] = dds_create_topic(pp_, kTopicType[k], name.c_str(), nullptr, nullptr);
      dds_qos_t* qos = r2::writer_qos(k == kRobotDescription, 1);
      r->writer[k] = r->topic[k] > 0 ? dds_create_writer(pp_, r->topic[k], qos, nullptr) : r->topic[k];
      dds_delete_qos(qos);
      if (r->writer[k] <= 0) {
        warn(run_id, "ROS 2 topics: cannot create " + name + ": " + dds_strretcode(r->writer[k]));
        remove(*r);
        return;
      }
    }
    std_msgs_msg_dds__String_ d{};
    d.data = chars(urdf);
    dds_write(r->writer[kRobotDescription], &d);
    std::lock_guard lk(mu_);
    auto& slot = runs_[run_id];
    if (slot) remove(*slot);  // a re-run on this worker after a stale entry
    slot = std::move(r);
  }

  void run_finished(const std::string& run_id) override {
    std::unique_ptr<Run> r;
    {
      std::lock_guard lk(mu_);
      auto it = runs_.find(run_id);
      if (it == runs_.end()) return;
      r = std::move(it->second);
      runs_.erase(it);
    }
    remove(*r);
  }

  void publish_state(const std::string& run_id, const Sample& s) override {
    Run* r = find(run_id);
    if (!r || r->spatial) return;
    const auto stamp = r2::to_stamp(s.t);
    write_joints(*r, stamp, s.q.data(), s.dq.data(), s.tau.data(), static_cast<int>(s.q.size()));
    const double theta = s.base_pose[2];
    const Quaterniond qb(Eigen::AngleAxisd(theta, Vector3d::UnitZ()));
    const Vector3d pb(s.base_pose[0], s.base_pose[1], 0.0);
    write_pose(r->writer[kBasePose], stamp, pb, qb);
    const double ee_yaw = theta + (s.q.size() > 0 ? s.q.sum() : 0.0);
    write_pose(r->writer[kEePose], stamp, Vector3d(s.ee_position[0], s.ee_position[1], 0.0),
               Quaterniond(Eigen::AngleAxisd(ee_yaw, Vector3d::UnitZ())));
    // The arm's reaction on the base: torque about the base CoM (the base frame's origin), force in the world;
    // published in the base frame.
    const Vector3d f_world(s.reaction[1], s.reaction[2], 0.0), m(0.0, 0.0, s.reaction[0]);
    write_wrench(*r, stamp, qb.conjugate() * f_world, m);
    // TF: the base, then link i's frame at joint i, rotated by theta + q_1 + ... + q_i.
    const int n = static_cast<int>(r->length.size());
    Vector3d joint = pb + qb * r->mount;
    double yaw = theta;
    set_tf(*r, 0, stamp, pb, qb);
    for (int i = 0; i < n && i < static_cast<int>(s.q.size()); ++i) {
      yaw += s.q[i];
      set_tf(*r, 1 + i, stamp, joint, Quaterniond(Eigen::AngleAxisd(yaw, Vector3d::UnitZ())));
      joint += r->length[static_cast<std::size_t>(i)] * Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
    }
    write_tf(*r);
    write_clock(*r, stamp);
  }

  void publish_spatial_state(const std::string& run_id, const spatial::SpatialSample& s, Phase phase,
                             double reaction_torque_peak, const LinkFrames& frames) override {
    (void)phase, (void)reaction_torque_peak;
    Run* r = find(run_id);
    if (!r || !r->spatial) return;
    const auto stamp = r2::to_stamp(s.t);
    write_joints(*r, stamp, s.q.data(), s.dq.data(), s.tau.data(), static_cast<int>(s.q.size()));
    const Quaterniond qb = wxyz(s.base_quat);
    write_pose(r->writer[kBasePose], stamp, s.base_position, qb);
    Quaterniond qe = r->pose_task ? wxyz(s.ee_quat) : Quaterniond::Identity();
    if (!r->pose_task && r->ee_body < frames.count) qe = wxyz(frames.quat[static_cast<std::size_t>(r->ee_body)].data()) * r->ee_q;
    write_pose(r->writer[kEePose], stamp, s.ee_position, qe);
    // Reaction: the moment about the base CoM moved to the base frame's origin, both in base axes.
    const Vector3d m_origin = s.reaction_moment + (qb * r->base_com).cross(s.reaction_force);
    write_wrench(*r, stamp, qb.conjugate() * s.reaction_force, qb.conjugate() * m_origin);
    for (std::size_t k = 0; k < r->links.size(); ++k) {
      const LinkFrame& L = r->links[k];
      if (L.body >= frames.count) continue;
      const auto b = static_cast<std::size_t>(L.body);
      const Quaterniond q_body = wxyz(frames.quat[b].data());
      const Vector3d p_body(frames.position[b][0], frames.position[b][1], frames.position[b][2]);
      set_tf(*r, static_cast<int>(k), stamp, p_body + q_body * L.p, q_body * L.q);
    }
    write_tf(*r);
    write_clock(*r, stamp);
  }

  void publish_update(const v1::RunUpdate&) override {}

 private:
  /// The robot's joint names, TF frames and URDF from the scenario.
  bool describe(const v1::Scenario& sc, Run& r, std::string& urdf, std::string& err) {
    if (sc.robot().kind_case() == v1::Robot::kUrdf) {
      spatial::SpatialModel model;
      std::vector<urdf_io::UrdfError> errors;
      if (!urdf_io::load_urdf(sc.robot().urdf(), model, errors)) {
        err = "robot.urdf: " + (errors.empty() ? std::string("does not load") : errors.front().to_string());
        return false;
      }
      r.spatial = true;
      urdf = sc.robot().urdf();
      r.joint_names = model.joint_names;
      r.base_frame = r.prefix + model.body_names.at(0);
      for (const spatial::Frame& f : model.frames) {
        r.child.push_back(r.prefix + f.name);
        LinkFrame L;
        L.body = f.body;
        L.p = f.X_body.p;
        L.q = Quaterniond(f.X_body.R).normalized();
        r.links.push_back(L);
      }
      r.base_com = model.inertia.at(0).com;
      const int ee = model.find_frame(sc.robot().end_effector().link());
      if (ee >= 0) {
        r.ee_body = model.frames[static_cast<std::size_t>(ee)].body;
        r.ee_q = Quaterniond(model.frames[static_cast<std::size_t>(ee)].X_body.R).normalized();
      }
      r.pose_task = sc.capture().task() == v1::Capture::POSE;
    } else {
      const int n = sc.robot().links_size();
      for (int i = 0; i < n; ++i) {
        r.joint_names.push_back("joint_" + std::to_string(i + 1));
        r.length.push_back(sc.robot().links(i).length());
      }
      r.mount = Vector3d(sc.robot().base().mount().x(), sc.robot().base().mount().y(), 0.0);
      r.base_frame = r.prefix + "base";
      r.child.push_back(r.base_frame);
      for (int i = 0; i < n; ++i) r.child.push_back(r.prefix + "link_" + std::to_string(i + 1));
      r.links.resize(r.child.size());
      urdf = "";  // TODO(h21-mcap): ros2/robot_frames.h generates the planar URDF
    }
    for (std::string& name : r.joint_names) r.joint_ptrs.push_back(chars(name));
    r.tf.resize(r.child.size());
    for (std::size_t k = 0; k < r.tf.size(); ++k) {
      r.tf[k] = {};
      r.tf[k].header.frame_id = kWorld;
      r.tf[k].child_frame_id = chars(r.child[k]);
    }
    return true;
  }

  Run* find(const std::string& run_id) {
    std::lock_guard lk(mu_);
    auto it = runs_.find(run_id);
    return it == runs_.end() ? nullptr : it->second.get();
  }

  static void remove(Run& r) {
    for (int k = 0; k < kTopics; ++k) {
      if (r.writer[k] > 0) dds_delete(r.writer[k]);
      if (r.topic[k] > 0) dds_delete(r.topic[k]);
      r.writer[k] = r.topic[k] = 0;
    }
  }

  static void write_joints(Run& r, const builtin_interfaces_msg_dds__Time_& stamp, const double* q, const double* dq,
                           const double* tau, int n) {
    if (n != static_cast<int>(r.joint_ptrs.size())) return;  // never a JointState whose names do not match
    sensor_msgs_msg_dds__JointState_ m{};
    m.header.stamp = stamp;
    m.header.frame_id = kEmpty;
    const auto un = static_cast<uint32_t>(n);
    m.name._maximum = m.name._length = un;
    m.name._buffer = n > 0 ? r.joint_ptrs.data() : nullptr;
    auto seq = [un](dds_sequence_double& d, const double* v) {
      d._maximum = d._length = un;
      d._buffer = un > 0 ? const_cast<double*>(v) : nullptr;
      d._release = false;
    };
    seq(m.position, q);
    seq(m.velocity, dq);
    seq(m.effort, tau);
    dds_write(r.writer[kJointStates], &m);
  }

  static void write_pose(dds_entity_t w, const builtin_interfaces_msg_dds__Time_& stamp, const Vector3d& p,
                         const Quaterniond& q) {
    geometry_msgs_msg_dds__PoseStamped_ m{};
    m.header.stamp = stamp;
    m.header.frame_id = kWorld;
    put(m.pose.position, p);
    put(m.pose.orientation, q);
    dds_write(w, &m);
  }

  static void write_wrench(Run& r, const builtin_interfaces_msg_dds__Time_& stamp, const Vector3d& f, const Vector3d& m) {
    geometry_msgs_msg_dds__WrenchStamped_ w{};
    w.header.stamp = stamp;
    w.header.frame_id = chars(r.base_frame);
    put(w.wrench.force, f);
    put(w.wrench.torque, m);
    dds_write(r.writer[kReaction], &w);
  }

  static void set_tf(Run& r, int k, const builtin_interfaces_msg_dds__Time_& stamp, const Vector3d& p,
                     const Quaterniond& q) {
    if (k < 0 || k >= static_cast<int>(r.tf.size())) return;
    auto& t = r.tf[static_cast<std::size_t>(k)];
    t.header.stamp = stamp;
    put(t.transform.translation, p);
    put(t.transform.rotation, q);
  }

  void write_tf(Run& r) {
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms._maximum = m.transforms._length = static_cast<uint32_t>(r.tf.size());
    m.transforms._buffer = r.tf.empty() ? nullptr : r.tf.data();
    m.transforms._release = false;
    dds_write(tf_writer_, &m);
  }

  static void write_clock(Run& r, const builtin_interfaces_msg_dds__Time_& stamp) {
    rosgraph_msgs_msg_dds__Clock_ c{};
    c.clock = stamp;
    dds_write(r.writer[kClock], &c);
  }

  dds_entity_t pp_ = 0, tf_topic_ = 0, tf_writer_ = 0;
  std::mutex mu_;
  std::unordered_map<std::string, std::unique_ptr<Run>> runs_;
};

}  // namespace

std::unique_ptr<LivePublisher> make_ros2_publisher(const Ros2Options& opt, std::string& error) {
  const dds_entity_t pp = dds_create_participant(static_cast<dds_domainid_t>(opt.domain), nullptr, nullptr);
  if (pp < 0) {
    error = std::string("ROS 2 topics: dds_create_participant: ") + dds_strretcode(pp);
    return nullptr;
  }
  auto pub = std::make_unique<Ros2Publisher>(pp);
  if (!pub->ok()) {
    error = "ROS 2 topics: cannot create the rt/tf writer";
    return nullptr;
  }
  return pub;
}

}  // namespace capture::server
