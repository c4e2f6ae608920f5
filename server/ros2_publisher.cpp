// The ROS 2-typed mirror of the live stream (docs/ros2.md "Live topics").
#include "server/ros2_publisher.h"

#include <dds/dds.h>

#include <Eigen/Geometry>
#include <array>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include "dds/ros2_topics.h"
#include "ros2/robot_frames.h"
#include "scenario/scenario_io.h"
#include "server/log.h"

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

/// What a running run publishes, set up in run_started; touched by the run's
/// worker thread only (publish_* and run_finished come from it), so the
/// buffers need no lock. Names and frames: ros2/robot_frames.h (shared with
/// the MCAP recordings).
struct Run {
  std::string id;
  std::array<dds_entity_t, kTopics> topic{}, writer{};
  std::unique_ptr<ros2::RobotFrames> frames;
  std::vector<char*> joint_ptrs;                             ///< into frames->joint_names()
  std::vector<ros2::FramePose> poses;                        ///< one per frames->frame_ids()
  std::vector<geometry_msgs_msg_dds__TransformStamped_> tf;  ///< fixed buffer of the TF message
  VecX pos;                                                  ///< planar: [x_b, y_b, theta_b, q]
  spatial::VecQ q;                                           ///< URDF: [p_base; quat; joints]
  int ee_frame = -1;                                         ///< URDF: end-effector link (SpatialModel::frames)
  Vector3d ee_offset = Vector3d::Zero();                     ///< [m] URDF: end-effector point in that link
  Eigen::Matrix3d ee_rotation = Eigen::Matrix3d::Identity();  ///< URDF: end-effector axes in that link
  std::string urdf;
};

class Ros2Publisher : public LivePublisher {
 public:
  explicit Ros2Publisher(dds_entity_t pp) : pp_(pp) {
    tf_topic_ = dds_create_topic(pp_, &tf2_msgs_msg_dds__TFMessage__desc, r2::kTfTopic, nullptr, nullptr);
    dds_qos_t* qos = r2::writer_qos(false, 100);
    tf_writer_ = tf_topic_ > 0 ? dds_create_writer(pp_, tf_topic_, qos, nullptr) : tf_topic_;
    dds_delete_qos(qos);
    reaper_ = std::thread([this] { reap(); });
  }
  /// Lets the reaper delete every run still queued, then deletes the participant (and with it any run still open).
  ~Ros2Publisher() override {
    {
      std::lock_guard lk(reap_mu_);
      stop_ = true;
    }
    reap_cv_.notify_one();
    reaper_.join();
    dds_delete(pp_);
  }
  bool ok() const { return tf_writer_ > 0; }

  void run_started(const std::string& run_id, const v1::Scenario& sc, int attempt) override {
    (void)attempt;
    auto r = std::make_unique<Run>();
    r->id = run_id;
    std::string err;
    if (!describe(sc, *r, err)) {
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
        retire(std::move(r));
        return;
      }
    }
    std_msgs_msg_dds__String_ d{};
    d.data = chars(r->urdf);
    dds_write(r->writer[kRobotDescription], &d);
    std::unique_ptr<Run> stale;  // a re-run on this worker after a stale entry
    {
      std::lock_guard lk(mu_);
      auto& slot = runs_[run_id];
      stale = std::move(slot);
      slot = std::move(r);
    }
    if (stale) retire(std::move(stale));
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
    retire(std::move(r));
  }

  void publish_state(const std::string& run_id, const Sample& s) override {
    Run* r = find(run_id);
    if (!r || r->frames->spatial() || s.q.size() != r->frames->n()) return;
    const auto stamp = r2::to_stamp(s.t);
    write_joints(*r, stamp, s.q.data(), s.dq.data(), s.tau.data());
    r->pos.head<3>() = s.base_pose;
    r->pos.tail(s.q.size()) = s.q;
    r->frames->planar_poses(r->pos, s.target_position, r->poses);
    const ros2::FramePose& base = r->poses[static_cast<std::size_t>(r->frames->base_index())];
    write_pose(r->writer[kBasePose], stamp, Vector3d(s.base_pose[0], s.base_pose[1], 0.0), wxyz(base.quat.data()));
    const ros2::FramePose& ee = r->poses[static_cast<std::size_t>(r->frames->end_effector_index())];
    write_pose(r->writer[kEePose], stamp, Vector3d(s.ee_position[0], s.ee_position[1], 0.0), wxyz(ee.quat.data()));
    // The arm's reaction on the base, in base_com (the base CoM, world axes): the sample's as it is.
    write_wrench(*r, stamp, Vector3d(s.reaction[1], s.reaction[2], 0.0), Vector3d(0.0, 0.0, s.reaction[0]));
    write_tf(*r, stamp);
    write_clock(*r, stamp);
  }

  void publish_spatial_state(const std::string& run_id, const spatial::SpatialSample& s, Phase phase,
                             double reaction_torque_peak, const LinkFrames& frames) override {
    (void)phase, (void)reaction_torque_peak, (void)frames;  // the frames again from the same state (ros2/robot_frames.h)
    Run* r = find(run_id);
    if (!r || !r->frames->spatial() || s.q.size() != r->frames->n()) return;
    const auto stamp = r2::to_stamp(s.t);
    write_joints(*r, stamp, s.q.data(), s.dq.data(), s.tau.data());
    r->q.head<3>() = s.base_position;
    r->q.segment<4>(3) = s.base_quat;
    r->q.tail(s.q.size()) = s.q;
    r->frames->spatial_poses(r->q, s.target_position, s.target_quat, r->poses);
    const Quaterniond qb = wxyz(s.base_quat);
    write_pose(r->writer[kBasePose], stamp, s.base_position, qb);
    const Quaterniond qe = r->ee_frame >= 0
                               ? wxyz(r->frames->frame_point_pose(r->ee_frame, r->ee_offset, r->ee_rotation).quat.data())
                               : Quaterniond::Identity();
    write_pose(r->writer[kEePose], stamp, s.ee_position, qe);
    // The arm's reaction on the base, in base_com (the base CoM, world axes): the sample's as it is.
    write_wrench(*r, stamp, s.reaction_force, s.reaction_moment);
    write_tf(*r, stamp);
    write_clock(*r, stamp);
  }

  void publish_update(const v1::RunUpdate&) override {}

 private:
  /// The robot's joint names, TF frames and URDF from the scenario.
  static bool describe(const v1::Scenario& sc, Run& r, std::string& err) {
    const std::string prefix = r2::frame_prefix(r.id);
    if (sc.robot().kind_case() == v1::Robot::kUrdf) {
      // The model and the end-effector frame as the spatial engine has them (the scenario is validated).
      spatial::SpatialScenario sp;
      try {
        sp = io::to_spatial(sc);
      } catch (const std::invalid_argument& e) {
        err = e.what();
        return false;
      }
      r.urdf = sc.robot().urdf();
      r.ee_frame = sp.ee_frame;
      r.ee_offset = sp.ee_offset;
      r.ee_rotation = sp.ee_rotation;
      r.q = spatial::VecQ::Zero(7 + sp.model.n);
      r.frames = std::make_unique<ros2::RobotFrames>(sp.model, prefix);
    } else {
      const Scenario core = io::to_core(sc);
      r.urdf = ros2::planar_urdf(core.model, sc.name().empty() ? "capture_planar" : sc.name());
      r.pos = VecX::Zero(3 + core.model.n());
      r.frames = std::make_unique<ros2::RobotFrames>(core.model, prefix);
    }
    for (const std::string& name : r.frames->joint_names()) r.joint_ptrs.push_back(chars(name));
    // rt/tf: every frame of frame_ids(), then base_com (the frame of the reaction).
    const auto& ids = r.frames->frame_ids();
    r.poses.resize(ids.size());
    r.tf.resize(ids.size() + 1);
    for (std::size_t k = 0; k < r.tf.size(); ++k) {
      r.tf[k] = {};
      r.tf[k].header.frame_id = chars(r.frames->parent_frame());
      r.tf[k].child_frame_id = chars(k < ids.size() ? ids[k] : r.frames->base_com_frame());
    }
    return true;
  }

  Run* find(const std::string& run_id) {
    std::lock_guard lk(mu_);
    auto it = runs_.find(run_id);
    return it == runs_.end() ? nullptr : it->second.get();
  }

  /// Hands a run's writers and topics to the reaper thread: in Cyclone 0.10.2 dds_delete of a reliable writer
  /// waits up to WriterLingerDuration (1 s by default) for its readers' acknowledgements, which must hold up
  /// neither the run's worker nor (through mu_) the other runs' publish_*.
  void retire(std::unique_ptr<Run> r) {
    {
      std::lock_guard lk(reap_mu_);
      reap_queue_.push_back(std::move(r));
    }
    reap_cv_.notify_one();
  }

  /// The reaper thread: deletes retired runs in order until stopped and the queue is empty.
  void reap() {
    std::unique_lock lk(reap_mu_);
    for (;;) {
      reap_cv_.wait(lk, [this] { return stop_ || !reap_queue_.empty(); });
      if (reap_queue_.empty()) return;  // stopped, nothing left
      std::unique_ptr<Run> r = std::move(reap_queue_.front());
      reap_queue_.pop_front();
      lk.unlock();
      remove(*r);
      r.reset();
      lk.lock();
    }
  }

  static void remove(Run& r) {
    for (int k = 0; k < kTopics; ++k) {
      if (r.writer[k] > 0) dds_delete(r.writer[k]);
      if (r.topic[k] > 0) dds_delete(r.topic[k]);
      r.writer[k] = r.topic[k] = 0;
    }
  }

  static void write_joints(Run& r, const builtin_interfaces_msg_dds__Time_& stamp, const double* q, const double* dq,
                           const double* tau) {
    const int n = static_cast<int>(r.joint_ptrs.size());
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
    m.header.frame_id = const_cast<char*>(r2::kWorldFrame);
    put(m.pose.position, p);
    put(m.pose.orientation, q);
    dds_write(w, &m);
  }

  static void write_wrench(Run& r, const builtin_interfaces_msg_dds__Time_& stamp, const Vector3d& f, const Vector3d& m) {
    geometry_msgs_msg_dds__WrenchStamped_ w{};
    w.header.stamp = stamp;
    w.header.frame_id = chars(r.frames->base_com_frame());
    put(w.wrench.force, f);
    put(w.wrench.torque, m);
    dds_write(r.writer[kReaction], &w);
  }

  void write_tf(Run& r, const builtin_interfaces_msg_dds__Time_& stamp) {
    for (std::size_t k = 0; k < r.tf.size(); ++k) {
      auto& t = r.tf[k];
      const ros2::FramePose& f = k < r.poses.size() ? r.poses[k] : r.frames->base_com_pose();
      t.header.stamp = stamp;
      t.transform.translation.x = f.position[0];
      t.transform.translation.y = f.position[1];
      t.transform.translation.z = f.position[2];
      t.transform.rotation.x = f.quat[1];
      t.transform.rotation.y = f.quat[2];
      t.transform.rotation.z = f.quat[3];
      t.transform.rotation.w = f.quat[0];
    }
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
  std::mutex reap_mu_;  ///< guards reap_queue_ and stop_
  std::condition_variable reap_cv_;
  std::deque<std::unique_ptr<Run>> reap_queue_;
  bool stop_ = false;
  std::thread reaper_;  ///< last: started after every member above exists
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
