#include "dds/ros2_topics.h"

#include <cmath>

namespace capture::dds::ros2 {

namespace {
std::string token(const std::string& s) {
  std::string out = s;
  for (char& c : out)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) c = '_';
  return out;
}
}  // namespace

std::string run_namespace(const std::string& run_id) { return "capture/run_" + token(run_id); }
std::string frame_prefix(const std::string& run_id) { return "run_" + token(run_id) + "/"; }
std::string dds_topic_name(const std::string& ros_name) {
  return "rt/" + (ros_name.empty() || ros_name[0] != '/' ? ros_name : ros_name.substr(1));
}

builtin_interfaces_msg_dds__Time_ to_stamp(double t) {
  builtin_interfaces_msg_dds__Time_ s{};
  if (!(t > 0.0)) return s;  // t = 0 (and a NaN, which a run never publishes)
  double sec = std::floor(t);
  double ns = std::round((t - sec) * 1e9);
  if (ns >= 1e9) {
    sec += 1.0;
    ns -= 1e9;
  }
  s.sec = static_cast<int32_t>(sec);
  s.nanosec = static_cast<uint32_t>(ns);
  return s;
}

dds_qos_t* writer_qos(bool transient_local, int depth) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_durability(qos, transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  const dds_data_representation_id_t xcdr1[1] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(qos, 1, xcdr1);
  return qos;
}

}  // namespace capture::dds::ros2
