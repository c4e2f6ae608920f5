#include "ros2/messages.h"

#include <cmath>
#include <cstring>
#include <map>

namespace capture::ros2 {

Time time_from_ns(std::int64_t ns) {
  constexpr std::int64_t kNs = 1'000'000'000;
  std::int64_t sec = ns / kNs, rem = ns % kNs;
  if (rem < 0) rem += kNs, --sec;
  return {static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(rem)};
}

std::int64_t ns_from_seconds(double t) { return std::llround(t * 1e9); }

// ------------------------------------------------------------------ CDR

CdrWriter::CdrWriter(std::vector<std::uint8_t>& out) : out_(out) {
  out_.clear();
  for (const std::uint8_t b : {0x00, 0x01, 0x00, 0x00}) out_.push_back(b);  // CDR_LE, options 0
}

void CdrWriter::align(std::size_t n) {
  while ((out_.size() - 4) % n != 0) out_.push_back(0);
}

void CdrWriter::raw(const void* p, std::size_t n) {
  const auto* b = static_cast<const std::uint8_t*>(p);
  out_.insert(out_.end(), b, b + n);  // x86-64 and aarch64 are little-endian, as the encapsulation says
}

void CdrWriter::u32(std::uint32_t v) {
  align(4);
  raw(&v, 4);
}

void CdrWriter::i32(std::int32_t v) {
  align(4);
  raw(&v, 4);
}

void CdrWriter::f64(double v) {
  align(8);
  raw(&v, 8);
}

void CdrWriter::str(std::string_view s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  raw(s.data(), s.size());
  out_.push_back(0);
}

void CdrWriter::f64_seq(const std::vector<double>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  for (const double x : v) f64(x);
}

void CdrWriter::str_seq(const std::vector<std::string>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  for (const auto& s : v) str(s);
}

namespace {

void put(CdrWriter& w, const Header& h) {
  w.i32(h.stamp.sec);
  w.u32(h.stamp.nanosec);
  w.str(h.frame_id);
}
void put(CdrWriter& w, const Vector3& v) {
  w.f64(v.x);
  w.f64(v.y);
  w.f64(v.z);
}
void put(CdrWriter& w, const Point& v) {
  w.f64(v.x);
  w.f64(v.y);
  w.f64(v.z);
}
void put(CdrWriter& w, const Quaternion& q) {
  w.f64(q.x);
  w.f64(q.y);
  w.f64(q.z);
  w.f64(q.w);
}
void put(CdrWriter& w, const TransformStamped& t) {
  put(w, t.header);
  w.str(t.child_frame_id);
  put(w, t.transform.translation);
  put(w, t.transform.rotation);
}

}  // namespace

void encode(const String& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  w.str(m.data);
}

void encode(const JointState& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  put(w, m.header);
  w.str_seq(m.name);
  w.f64_seq(m.position);
  w.f64_seq(m.velocity);
  w.f64_seq(m.effort);
}

void encode(const PoseStamped& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  put(w, m.header);
  put(w, m.pose.position);
  put(w, m.pose.orientation);
}

void encode(const WrenchStamped& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  put(w, m.header);
  put(w, m.wrench.force);
  put(w, m.wrench.torque);
}

void encode(const TransformStamped& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  put(w, m);
}

void encode(const TFMessage& m, std::vector<std::uint8_t>& out) {
  CdrWriter w(out);
  w.u32(static_cast<std::uint32_t>(m.transforms.size()));
  for (const auto& t : m.transforms) put(w, t);
}

// ------------------------------------------------------------------ schemas

namespace {

/// The fields of each .msg (ROS 2 definitions, comments left out), and the
/// types each refers to, in the order of its fields.
struct MsgDef {
  const char* fields;
  std::vector<const char*> deps;  ///< "pkg/Type"
};

const std::map<std::string, MsgDef>& msg_defs() {
  static const std::map<std::string, MsgDef> defs = {
      {"builtin_interfaces/Time", {"int32 sec\nuint32 nanosec\n", {}}},
      {"std_msgs/Header", {"builtin_interfaces/Time stamp\nstring frame_id\n", {"builtin_interfaces/Time"}}},
      {"std_msgs/String", {"string data\n", {}}},
      {"geometry_msgs/Point", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/Vector3", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/Quaternion", {"float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", {}}},
      {"geometry_msgs/Pose",
       {"Point position\nQuaternion orientation\n", {"geometry_msgs/Point", "geometry_msgs/Quaternion"}}},
      {"geometry_msgs/PoseStamped", {"std_msgs/Header header\nPose pose\n", {"std_msgs/Header", "geometry_msgs/Pose"}}},
      {"geometry_msgs/Wrench", {"Vector3 force\nVector3 torque\n", {"geometry_msgs/Vector3"}}},
      {"geometry_msgs/WrenchStamped",
       {"std_msgs/Header header\nWrench wrench\n", {"std_msgs/Header", "geometry_msgs/Wrench"}}},
      {"geometry_msgs/Transform",
       {"Vector3 translation\nQuaternion rotation\n", {"geometry_msgs/Vector3", "geometry_msgs/Quaternion"}}},
      {"geometry_msgs/TransformStamped",
       {"std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        {"std_msgs/Header", "geometry_msgs/Transform"}}},
      {"tf2_msgs/TFMessage", {"geometry_msgs/TransformStamped[] transforms\n", {"geometry_msgs/TransformStamped"}}},
      {"sensor_msgs/JointState",
       {"std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        {"std_msgs/Header"}}},
  };
  return defs;
}

void append_deps(const std::string& type, std::vector<std::string>& seen, std::string& out) {
  for (const char* dep : msg_defs().at(type).deps) {
    bool done = false;
    for (const auto& s : seen) done = done || s == dep;
    if (done) continue;
    seen.push_back(dep);
    out += std::string(80, '=') + "\nMSG: " + dep + "\n" + msg_defs().at(dep).fields;
    append_deps(dep, seen, out);
  }
}

MessageType make_type(std::string_view name, std::string_view dds_name, const std::string& pkg_type) {
  MessageType t{name, dds_name, msg_defs().at(pkg_type).fields};
  std::vector<std::string> seen{pkg_type};
  append_deps(pkg_type, seen, t.schema);
  return t;
}

}  // namespace

template <>
const MessageType& message_type<String>() {
  static const MessageType t = make_type("std_msgs/msg/String", "std_msgs::msg::dds_::String_", "std_msgs/String");
  return t;
}
template <>
const MessageType& message_type<JointState>() {
  static const MessageType t =
      make_type("sensor_msgs/msg/JointState", "sensor_msgs::msg::dds_::JointState_", "sensor_msgs/JointState");
  return t;
}
template <>
const MessageType& message_type<PoseStamped>() {
  static const MessageType t =
      make_type("geometry_msgs/msg/PoseStamped", "geometry_msgs::msg::dds_::PoseStamped_", "geometry_msgs/PoseStamped");
  return t;
}
template <>
const MessageType& message_type<WrenchStamped>() {
  static const MessageType t = make_type("geometry_msgs/msg/WrenchStamped", "geometry_msgs::msg::dds_::WrenchStamped_",
                                         "geometry_msgs/WrenchStamped");
  return t;
}
template <>
const MessageType& message_type<TransformStamped>() {
  static const MessageType t = make_type("geometry_msgs/msg/TransformStamped",
                                         "geometry_msgs::msg::dds_::TransformStamped_", "geometry_msgs/TransformStamped");
  return t;
}
template <>
const MessageType& message_type<TFMessage>() {
  static const MessageType t = make_type("tf2_msgs/msg/TFMessage", "tf2_msgs::msg::dds_::TFMessage_", "tf2_msgs/TFMessage");
  return t;
}

}  // namespace capture::ros2
