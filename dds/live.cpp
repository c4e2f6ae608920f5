#include "dds/live.h"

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
  if (p->state_topic_ < 0 || p->event_topic_ < 0) {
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
}  // namespace

dds_entity_t Participant::make_state_writer(const QosOptions& q) const {
  return with_qos(state_qos(q, q.state_depth), dds_create_writer, participant_, state_topic_);
}
dds_entity_t Participant::make_event_writer() const { return with_qos(event_qos(), dds_create_writer, participant_, event_topic_); }
dds_entity_t Participant::make_state_reader(const QosOptions& q, int depth) const {
  return with_qos(state_qos(q, depth), dds_create_reader, participant_, state_topic_);
}
dds_entity_t Participant::make_event_reader() const {
  // Readers keep every run's latest update (keep-last 1 per instance).
  return with_qos(event_qos(), dds_create_reader, participant_, event_topic_);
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
  o.phase = s.phase == Phase::kApproach ? capture_v1_APPROACH : s.phase == Phase::kHold ? capture_v1_HOLD : capture_v1_CAPTURED;
  o.reaction_torque_peak = s.reaction_torque_peak;
}

}  // namespace capture::dds
