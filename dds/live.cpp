#include "dds/live.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace capture::dds {

std::string default_config() {
  return R"(<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>)";
}

std::string read_config(const std::string& path, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = "cannot read DDS config " + path;
    return "";
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::unique_ptr<Participant> Participant::create(int domain_id, const std::string& config_xml, std::string& error) {
  if (domain_id < 0 || domain_id > 230) {
    error = "DDS domain id must be within [0, 230], got " + std::to_string(domain_id);
    return nullptr;
  }
  std::unique_ptr<Participant> p(new Participant);
  const std::string cfg = config_xml.empty() ? default_config() : config_xml;
  p->domain_ = dds_create_domain(static_cast<dds_domainid_t>(domain_id), cfg.c_str());
  if (p->domain_ < 0) {
    error = std::string("dds_create_domain: ") + dds_strretcode(p->domain_);
    p->domain_ = 0;
    return nullptr;
  }
  p->participant_ = dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr);
  if (p->participant_ < 0) {
    error = std::string("dds_create_participant: ") + dds_strretcode(p->participant_);
    p->participant_ = 0;
    return nullptr;
  }
  p->state_topic_ = dds_create_topic(p->participant_, &capture_v1_RunState_desc, kStateTopic, nullptr, nullptr);
  p->event_topic_ = dds_create_topic(p->participant_, &capture_v1_RunEvent_desc, kEventTopic, nullptr, nullptr);
  p->frames_topic_ = dds_create_topic(p->participant_, &capture_v1_RunFrames_desc, kFramesTopic, nullptr, nullptr);
  if (p->state_topic_ < 0 || p->event_topic_ < 0 || p->frames_topic_ < 0) {
    error = "dds_create_topic failed";
    return nullptr;
  }
  return p;
}

Participant::~Participant() {
  if (domain_ > 0) dds_delete(domain_);
  else if (participant_ > 0) dds_delete(participant_);
}

namespace {
dds_qos_t* state_qos(const QosOptions& q, int depth) {
  dds_qos_t* qos = dds_create_qos();
  if (q.state_reliable) dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  else dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  return qos;
}
dds_qos_t* event_qos() {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  return qos;
}
dds_entity_t with_qos(dds_qos_t* qos, dds_entity_t (*make)(dds_entity_t, dds_entity_t, const dds_qos_t*, const dds_listener_t*),
                      dds_entity_t pp, dds_entity_t topic) {
  const dds_entity_t e = make(pp, topic, qos, nullptr);
  dds_delete_qos(qos);
  return e;
}

/// A writer's QoS: unregistering an instance (the server's retention bound,
/// or the writer's deletion) leaves it NOT_ALIVE_NO_WRITERS in readers
/// instead of disposing it (Cyclone's default autodisposes).
dds_qos_t* for_writer(dds_qos_t* qos) {
  dds_qset_writer_data_lifecycle(qos, false);
  return qos;
}
}  // namespace

dds_entity_t Participant::make_state_writer(const QosOptions& q) const {
  return with_qos(for_writer(state_qos(q, q.state_depth)), dds_create_writer, participant_, state_topic_);
}
dds_entity_t Participant::make_event_writer() const {
  return with_qos(for_writer(event_qos()), dds_create_writer, participant_, event_topic_);
}
dds_entity_t Participant::make_state_reader(const QosOptions& q, int depth) const {
  return with_qos(state_qos(q, depth), dds_create_reader, participant_, state_topic_);
}
dds_entity_t Participant::make_event_reader() const {
  // Readers keep every run's latest update (keep-last 1 per instance).
  return with_qos(event_qos(), dds_create_reader, participant_, event_topic_);
}

dds_entity_t Participant::make_frames_writer(const QosOptions& q) const {
  return with_qos(for_writer(state_qos(q, q.state_depth)), dds_create_writer, participant_, frames_topic_);
}
dds_entity_t Participant::make_frames_reader(const QosOptions& q, int depth) const {
  return with_qos(state_qos(q, depth), dds_create_reader, participant_, frames_topic_);
}

capture_v1_Phase to_dds(Phase p) {
  return p == Phase::kApproach ? capture_v1_APPROACH : p == Phase::kHold ? capture_v1_HOLD : capture_v1_CAPTURED;
}

void to_dds(const std::string& run_id, const Sample& s, capture_v1_RunState& o) {
  copy_bounded(o.run_id, run_id);
  o.t = s.t;
  for (int i = 0; i < 3; ++i) {
    o.base_pose[i] = s.base_pose[i];
    o.base_velocity[i] = s.base_velocity[i];
    o.base_acceleration[i] = s.base_acceleration[i];
    o.reaction[i] = s.reaction[i];
  }
  auto seq = [](dds_sequence_double& d, const VecX& v) {
    d._maximum = d._length = static_cast<uint32_t>(v.size());
    d._buffer = const_cast<double*>(v.data());
    d._release = false;
  };
  seq(o.q, s.q);
  seq(o.dq, s.dq);
  seq(o.ddq, s.ddq);
  seq(o.tau, s.tau);
  for (int i = 0; i < 2; ++i) {
    o.ee_position[i] = s.ee_position[i];
    o.ee_velocity[i] = s.ee_velocity[i];
    o.target_position[i] = s.target_position[i];
    o.target_velocity[i] = s.target_velocity[i];
  }
  o.s = s.s;
  o.ds = s.ds;
  o.dds = s.dds;
  o.err_pos = s.err_pos;
  o.err_vel = s.err_vel;
  o.phase = to_dds(s.phase);
  o.reaction_torque_peak = s.reaction_torque_peak;
}

double yaw_of(const Eigen::Vector4d& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

void to_dds(const std::string& run_id, const spatial::SpatialSample& s, Phase phase, double reaction_moment_peak,
            capture_v1_RunState& o) {
  copy_bounded(o.run_id, run_id);
  o.t = s.t;
  // v1.0 members: the projection onto the world xy plane (run_state.idl).
  o.base_pose[0] = s.base_position.x();
  o.base_pose[1] = s.base_position.y();
  o.base_pose[2] = yaw_of(s.base_quat);
  o.base_velocity[0] = s.base_velocity.x();
  o.base_velocity[1] = s.base_velocity.y();
  o.base_velocity[2] = s.base_omega.z();
  o.base_acceleration[0] = s.base_acceleration.x();
  o.base_acceleration[1] = s.base_acceleration.y();
  o.base_acceleration[2] = s.base_alpha.z();
  auto none = [](dds_sequence_double& d) {
    d._maximum = d._length = 0;
    d._buffer = nullptr;
    d._release = false;
  };
  none(o.q);
  none(o.dq);
  none(o.ddq);
  none(o.tau);
  for (int i = 0; i < 2; ++i) {
    o.ee_position[i] = s.ee_position[i];
    o.ee_velocity[i] = s.ee_velocity[i];
    o.target_position[i] = s.target_position[i];
    o.target_velocity[i] = s.target_velocity[i];
  }
  o.reaction[0] = s.reaction_moment.z();
  o.reaction[1] = s.reaction_force.x();
  o.reaction[2] = s.reaction_force.y();
  o.s = s.s;
  o.ds = s.ds;
  o.dds = s.dds;
  o.err_pos = s.err_pos;
  o.err_vel = s.err_vel;
  o.phase = to_dds(phase);
  o.reaction_torque_peak = reaction_moment_peak;
  // v1.1 members.
  o.spatial = true;
  for (int i = 0; i < 3; ++i) {
    o.base_position[i] = s.base_position[i];
    o.base_linear_velocity[i] = s.base_velocity[i];
    o.base_angular_velocity[i] = s.base_omega[i];
    o.ee_position_spatial[i] = s.ee_position[i];
    o.ee_velocity_spatial[i] = s.ee_velocity[i];
    o.grasp_position[i] = s.target_position[i];
    o.grasp_velocity[i] = s.target_velocity[i];
    o.reaction_force[i] = s.reaction_force[i];
    o.reaction_moment[i] = s.reaction_moment[i];
  }
  for (int i = 0; i < 4; ++i) o.base_quat[i] = s.base_quat[i];
  auto seq = [](dds_sequence_double& d, const spatial::VecV& v) {
    const auto n = static_cast<uint32_t>(v.size() < capture_v1_MAX_JOINTS ? v.size() : capture_v1_MAX_JOINTS);
    d._maximum = d._length = n;
    d._buffer = n > 0 ? const_cast<double*>(v.data()) : nullptr;
    d._release = false;
  };
  seq(o.q_spatial, s.q);
  seq(o.dq_spatial, s.dq);
  seq(o.ddq_spatial, s.ddq);
  seq(o.tau_spatial, s.tau);
  o.err_rot = s.err_rot;
  o.err_wrot = s.err_wrot;
}

}  // namespace capture::dds
