// The ROS 2-typed live topics: DDS topic names with ROS 2's "rt/"
// prefix, header stamps, and the writers' QoS. The types are in
// dds/ros2/ros2_msgs.idl (rosidl's DDS mapping: "sensor_msgs::msg::dds_::JointState_").
// docs/ros2.md "Live topics" documents the topics, frames and QoS.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string>

#include "ros2_msgs.h"

namespace capture::dds::ros2 {

/// The per-run topic names under rt/capture/run_<run_id>/ (a ROS 2 name token
/// cannot start with a digit, and run ids are 16 hex digits).
inline constexpr const char* kJointStates = "joint_states";          ///< sensor_msgs/msg/JointState
inline constexpr const char* kBasePose = "base_pose";                ///< geometry_msgs/msg/PoseStamped
inline constexpr const char* kEePose = "ee_pose";                    ///< geometry_msgs/msg/PoseStamped
inline constexpr const char* kReaction = "reaction";                 ///< geometry_msgs/msg/WrenchStamped
inline constexpr const char* kRobotDescription = "robot_description";  ///< std_msgs/msg/String (transient-local)
inline constexpr const char* kClock = "clock";                       ///< rosgraph_msgs/msg/Clock
/// The TF topic, shared by every run (frame ids carry the run).
inline constexpr const char* kTfTopic = "rt/tf";
/// The fixed frame every run's frames hang from.
inline constexpr const char* kWorldFrame = "world";

/// "capture/run_<run_id>": the ROS 2 namespace of a run (no leading slash).
/// Characters outside [A-Za-z0-9_] become '_' (ROS 2 name tokens).
std::string run_namespace(const std::string& run_id);
/// "run_<run_id>/": the prefix of a run's frame ids on rt/tf (rviz2's RobotModel "TF Prefix" is "run_<run_id>").
std::string frame_prefix(const std::string& run_id);
/// The DDS topic of a ROS 2 topic name: "rt/" + name (name without a leading slash).
std::string dds_topic_name(const std::string& ros_name);

/// builtin_interfaces/Time of t [s] >= 0 (simulated time since the run's start):
/// sec = floor(t), nanosec = round((t - sec) 1e9) carried into sec at 1e9.
builtin_interfaces_msg_dds__Time_ to_stamp(double t);
/// t [s] of a stamp.
inline double from_stamp(const builtin_interfaces_msg_dds__Time_& s) { return s.sec + 1e-9 * s.nanosec; }

/// QoS of every ROS 2-typed writer: reliable (ROS 2 subscriptions default to
/// reliable, which a best-effort writer cannot match) with max_blocking_time 0
/// (a full writer cache drops the sample rather than wait: the run never
/// blocks), keep-last `depth`, XCDR1 data representation (ROS 2's wire format
/// for its @final types); transient_local for robot_description (latched, as
/// robot_state_publisher's). The caller deletes it (dds_delete_qos).
dds_qos_t* writer_qos(bool transient_local, int depth);

}  // namespace capture::dds::ros2
