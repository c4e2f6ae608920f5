// An independent check of dds/ros2/ros2_msgs.idl. The Fast DDS reader's types are generated from the
// same IDL as the server's, so a wrong member order or type would still round-trip between them. Here Fast CDR
// (fastddsgen's TopicDataType::serialize) encodes a JointState, PoseStamped, WrenchStamped and TFMessage, and
// the bytes must equal those of ros2/messages.h's own CDR encoder for the same values: that encoder is written
// from the ROS 2 .msg definitions and checked against @foxglove/rosmsg2-serialization by the MCAP tests.
// Only this file sees the generated headers (their ros2_msgs.h would shadow Cyclone's).
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "ros2/messages.h"
#include "ros2_msgsPubSubTypes.h"

namespace capture {
namespace {

namespace fg = geometry_msgs::msg::dds_;

/// The serialized payload (encapsulation header and data) of `m`, and the size Fast CDR announces.
template <class PubSub, class T>
std::vector<std::uint8_t> fast_cdr(T& m, std::uint32_t& announced) {
  PubSub type;
  announced = type.getSerializedSizeProvider(&m)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(announced);
  EXPECT_TRUE(type.serialize(&m, &payload));
  return std::vector<std::uint8_t>(payload.data, payload.data + payload.length);
}

template <class R>
std::vector<std::uint8_t> ours(const R& m) {
  std::vector<std::uint8_t> out;
  ros2::encode(m, out);
  return out;
}

void stamp(std_msgs::msg::dds_::Header_& h, ros2::Header& r, int32_t sec, uint32_t ns, const std::string& frame) {
  h.stamp().sec(sec);
  h.stamp().nanosec(ns);
  h.frame_id(frame);
  r.stamp = {sec, ns};
  r.frame_id = frame;
}

TEST(Ros2Idl, FastCdrBytesEqualTheIndependentEncoder) {
  std::uint32_t announced = 0;
  {  // JointState: odd-length strings before the doubles (alignment), 3 joints
    sensor_msgs::msg::dds_::JointState_ f;
    ros2::JointState r;
    stamp(f.header(), r.header, 3, 140000000u, "");
    r.name = {"joint_1", "j2", "shoulder_pitch"};
    r.position = {0.3, -0.2, 0.1};
    r.velocity = {0.01, 0.02, -0.03};
    r.effort = {1.5, -2.5, 0.25};
    f.name(r.name);
    f.position(r.position);
    f.velocity(r.velocity);
    f.effort(r.effort);
    const auto bytes = fast_cdr<sensor_msgs::msg::dds_::JointState_PubSubType>(f, announced);
    EXPECT_EQ(bytes, ours(r)) << "JointState";
    EXPECT_EQ(announced, bytes.size()) << "JointState: Fast CDR's serialized size";
  }
  {  // PoseStamped
    fg::PoseStamped_ f;
    ros2::PoseStamped r;
    stamp(f.header(), r.header, 0, 20000000u, "world");
    r.pose.position = {1.25, -0.5, 0.75};
    r.pose.orientation = {0.1, 0.2, 0.3, 0.9};
    f.pose().position().x(1.25), f.pose().position().y(-0.5), f.pose().position().z(0.75);
    f.pose().orientation().x(0.1), f.pose().orientation().y(0.2), f.pose().orientation().z(0.3);
    f.pose().orientation().w(0.9);
    const auto bytes = fast_cdr<fg::PoseStamped_PubSubType>(f, announced);
    EXPECT_EQ(bytes, ours(r)) << "PoseStamped";
    EXPECT_EQ(announced, bytes.size()) << "PoseStamped: Fast CDR's serialized size";
  }
  {  // WrenchStamped
    fg::WrenchStamped_ f;
    ros2::WrenchStamped r;
    stamp(f.header(), r.header, 7, 999999999u, "run_0123456789abcdef/base_com");
    r.wrench.force = {1, 2, 3};
    r.wrench.torque = {-4, -5, -6.5};
    f.wrench().force().x(1), f.wrench().force().y(2), f.wrench().force().z(3);
    f.wrench().torque().x(-4), f.wrench().torque().y(-5), f.wrench().torque().z(-6.5);
    const auto bytes = fast_cdr<fg::WrenchStamped_PubSubType>(f, announced);
    EXPECT_EQ(bytes, ours(r)) << "WrenchStamped";
    EXPECT_EQ(announced, bytes.size()) << "WrenchStamped: Fast CDR's serialized size";
  }
  {  // TFMessage: two transforms, frame names of different lengths
    tf2_msgs::msg::dds_::TFMessage_ f;
    ros2::TFMessage r;
    const char* child[2] = {"run_x/base", "run_x/link_1"};
    for (int k = 0; k < 2; ++k) {
      fg::TransformStamped_ ft;
      ros2::TransformStamped rt;
      stamp(ft.header(), rt.header, 1, 500000000u + k, "world");
      ft.child_frame_id(child[k]);
      rt.child_frame_id = child[k];
      rt.transform.translation = {0.5 * k, -1.0, 2.0 + k};
      rt.transform.rotation = {0.0, 0.0, 0.6, 0.8};
      ft.transform().translation().x(0.5 * k), ft.transform().translation().y(-1.0);
      ft.transform().translation().z(2.0 + k);
      ft.transform().rotation().x(0.0), ft.transform().rotation().y(0.0), ft.transform().rotation().z(0.6);
      ft.transform().rotation().w(0.8);
      f.transforms().push_back(ft);
      r.transforms.push_back(rt);
    }
    const auto bytes = fast_cdr<tf2_msgs::msg::dds_::TFMessage_PubSubType>(f, announced);
    EXPECT_EQ(bytes, ours(r)) << "TFMessage";
    EXPECT_GE(announced, bytes.size()) << "TFMessage: Fast CDR's serialized size";
  }
}

}  // namespace
}  // namespace capture
