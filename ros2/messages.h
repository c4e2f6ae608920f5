// The ROS 2 messages capture publishes, as plain structs, with
// their CDR encoding and their ros2msg schema texts. No ROS 2, no DDS: the
// MCAP recordings (ros2/run_mcap.h) use them; the DDS mirror (server/ros2_publisher.cpp) writes idlc's C types of
// dds/ros2/ros2_msgs.idl instead, and tests/fastdds checks that Fast CDR's bytes of that IDL equal these encoders'.
//
// The fields follow the ROS 2 (not ROS 1) definitions of ros2/common_interfaces
// and rcl_interfaces: std_msgs/Header has no seq, its stamp is
// builtin_interfaces/Time (int32 sec, uint32 nanosec).
//
// Encoding: plain CDR (XCDR1, the "CDR_LE" encapsulation ROS 2 uses for its
// @final types), little-endian: the 4-byte encapsulation header 00 01 00 00,
// then the fields in order; every primitive is aligned to its size (float64:
// 8) relative to the first byte after the header; strings are a uint32 length
// counting the terminating NUL, the bytes and the NUL; sequences are a uint32
// element count and the elements (an empty sequence adds no padding).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace capture::ros2 {

// ------------------------------------------------------------------ types

/// builtin_interfaces/msg/Time
struct Time {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;  ///< [ns] 0 .. 999,999,999
};
/// [ns] since the epoch of the stamps (here: the run's start, simulated time) -> Time.
Time time_from_ns(std::int64_t ns);
/// [s] simulated time -> [ns], rounded to the nearest nanosecond (t >= 0).
std::int64_t ns_from_seconds(double t);

/// std_msgs/msg/Header
struct Header {
  Time stamp;
  std::string frame_id;
};
/// std_msgs/msg/String
struct String {
  std::string data;
};
/// geometry_msgs/msg/Point
struct Point {
  double x = 0, y = 0, z = 0;
};
/// geometry_msgs/msg/Vector3
struct Vector3 {
  double x = 0, y = 0, z = 0;
};
/// geometry_msgs/msg/Quaternion (defaults: the identity)
struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};
/// geometry_msgs/msg/Pose
struct Pose {
  Point position;
  Quaternion orientation;
};
/// geometry_msgs/msg/PoseStamped
struct PoseStamped {
  Header header;
  Pose pose;
};
/// geometry_msgs/msg/Wrench
struct Wrench {
  Vector3 force;   ///< [N]
  Vector3 torque;  ///< [N m]
};
/// geometry_msgs/msg/WrenchStamped
struct WrenchStamped {
  Header header;
  Wrench wrench;
};
/// geometry_msgs/msg/Transform
struct Transform {
  Vector3 translation;
  Quaternion rotation;
};
/// geometry_msgs/msg/TransformStamped
struct TransformStamped {
  Header header;
  std::string child_frame_id;
  Transform transform;
};
/// tf2_msgs/msg/TFMessage
struct TFMessage {
  std::vector<TransformStamped> transforms;
};
/// sensor_msgs/msg/JointState
struct JointState {
  Header header;
  std::vector<std::string> name;
  std::vector<double> position;  ///< [rad] or [m]
  std::vector<double> velocity;  ///< [rad/s] or [m/s]
  std::vector<double> effort;    ///< [N m] or [N]
};

// ------------------------------------------------------------------ CDR

/// Appends plain CDR (XCDR1, little-endian) to a byte buffer. The constructor
/// clears `out` and writes the encapsulation header; alignment counts from
/// the byte after it.
class CdrWriter {
 public:
  explicit CdrWriter(std::vector<std::uint8_t>& out);
  void u32(std::uint32_t v);
  void i32(std::int32_t v);
  void f64(double v);
  void str(std::string_view s);
  void f64_seq(const std::vector<double>& v);
  void str_seq(const std::vector<std::string>& v);

 private:
  void align(std::size_t n);
  void raw(const void* p, std::size_t n);
  std::vector<std::uint8_t>& out_;
};

/// Encodes a message into `out` (cleared first): the encapsulation header and
/// the CDR fields. The same bytes a ROS 2 node publishes (rmw with CDR_LE).
void encode(const String& m, std::vector<std::uint8_t>& out);
void encode(const JointState& m, std::vector<std::uint8_t>& out);
void encode(const PoseStamped& m, std::vector<std::uint8_t>& out);
void encode(const WrenchStamped& m, std::vector<std::uint8_t>& out);
void encode(const TransformStamped& m, std::vector<std::uint8_t>& out);
void encode(const TFMessage& m, std::vector<std::uint8_t>& out);

// ------------------------------------------------------------------ schemas

/// What an MCAP Schema record (ros2msg) or a DDS type needs of a message type.
struct MessageType {
  std::string_view name;      ///< ROS 2 resource name, "sensor_msgs/msg/JointState"
  std::string_view dds_name;  ///< its DDS type name, "sensor_msgs::msg::dds_::JointState_"
  /// The ros2msg schema: the type's .msg fields, then every type it depends on,
  /// each once, after a line of 80 '=' and "MSG: pkg/Type" (the MCAP ros2msg
  /// format, as `ros2 bag record` stores it).
  std::string schema;
};

/// The message types by struct (template argument: a struct of this header
/// but Time, Point, Vector3, Quaternion, Pose, Wrench, Transform, Header,
/// which are only fields here).
template <class T>
const MessageType& message_type();
template <> const MessageType& message_type<String>();
template <> const MessageType& message_type<JointState>();
template <> const MessageType& message_type<PoseStamped>();
template <> const MessageType& message_type<WrenchStamped>();
template <> const MessageType& message_type<TransformStamped>();
template <> const MessageType& message_type<TFMessage>();

}  // namespace capture::ros2
