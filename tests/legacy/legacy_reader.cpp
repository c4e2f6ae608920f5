// A DDS peer built on the v1.0 live-stream IDL only (tests/legacy/run_state_v1_0.idl,
// the planar-only run_state.idl): what a reader or writer deployed
// before the spatial members were appended sees. It links the v1.0 types and
// Cyclone DDS, nothing of the project, so it cannot use the new type by mistake.
//
//   dds_legacy_reader read  DOMAIN CONFIG_FILE TIMEOUT_S RUN_ID...
//     best-effort reader of capture_v1_RunState; prints the first sample of
//     each RUN_ID as one line of key=value fields (%.17g), exits 0 once every
//     RUN_ID was seen, 2 on timeout.
//   dds_legacy_reader write DOMAIN CONFIG_FILE TIMEOUT_S RUN_ID
//     reliable writer of a fixed v1.0 sample (values below, t = 1.5 s), written
//     every 20 ms until 1 s after a reader matched; exits 0, 2 if none matched.
#include <dds/dds.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "run_state_v1_0.h"

namespace {

void print_arr(const char* name, const double* v, unsigned n) {
  std::printf(" %s=", name);
  for (unsigned i = 0; i < n; ++i) std::printf(i ? ",%.17g" : "%.17g", v[i]);
}

void print(const capture_v1_RunState& s) {
  std::printf("run_id=%s t=%.17g", s.run_id, s.t);
  print_arr("base_pose", s.base_pose, 3);
  print_arr("base_velocity", s.base_velocity, 3);
  print_arr("base_acceleration", s.base_acceleration, 3);
  print_arr("q", s.q._buffer, s.q._length);
  print_arr("dq", s.dq._buffer, s.dq._length);
  print_arr("ddq", s.ddq._buffer, s.ddq._length);
  print_arr("tau", s.tau._buffer, s.tau._length);
  print_arr("ee_position", s.ee_position, 2);
  print_arr("ee_velocity", s.ee_velocity, 2);
  print_arr("target_position", s.target_position, 2);
  print_arr("target_velocity", s.target_velocity, 2);
  print_arr("reaction", s.reaction, 3);
  print_arr("s", &s.s, 1);
  print_arr("ds", &s.ds, 1);
  print_arr("dds", &s.dds, 1);
  print_arr("err_pos", &s.err_pos, 1);
  print_arr("err_vel", &s.err_vel, 1);
  std::printf(" phase=%d", static_cast<int>(s.phase));
  print_arr("reaction_torque_peak", &s.reaction_torque_peak, 1);
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s read|write DOMAIN CONFIG_FILE TIMEOUT_S RUN_ID...\n", argv[0]);
    return 1;
  }
  const std::string mode = argv[1];
  const int domain = std::atoi(argv[2]);
  std::ifstream f(argv[3]);
  std::stringstream cfg;
  cfg << f.rdbuf();
  const double timeout_s = std::atof(argv[4]);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                            std::chrono::duration<double>(timeout_s));

  const dds_entity_t dom = dds_create_domain(static_cast<dds_domainid_t>(domain), cfg.str().c_str());
  if (dom < 0) {
    std::fprintf(stderr, "dds_create_domain: %s\n", dds_strretcode(dom));
    return 1;
  }
  const dds_entity_t pp = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  const dds_entity_t topic = dds_create_topic(pp, &capture_v1_RunState_desc, "capture_v1_RunState", nullptr, nullptr);
  if (pp < 0 || topic < 0) {
    std::fprintf(stderr, "cannot create the participant or the topic\n");
    return 1;
  }
  dds_qos_t* qos = dds_create_qos();
  int rc = 2;
  if (mode == "read") {
    std::set<std::string> want(argv + 5, argv + argc);
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 16);
    const dds_entity_t r = dds_create_reader(pp, topic, qos, nullptr);
    void* buf[16];
    dds_sample_info_t info[16];
    while (!want.empty() && std::chrono::steady_clock::now() < until) {
      for (auto& b : buf) b = nullptr;
      const int n = dds_take(r, buf, info, 16, 16);
      for (int i = 0; i < n; ++i) {
        const auto* s = static_cast<const capture_v1_RunState*>(buf[i]);
        if (info[i].valid_data && want.erase(s->run_id) > 0) print(*s);
      }
      if (n > 0) dds_return_loan(r, buf, n);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    rc = want.empty() ? 0 : 2;
  } else if (mode == "write") {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
    const dds_entity_t w = dds_create_writer(pp, topic, qos, nullptr);
    double q[2] = {0.25, -0.5}, dq[2] = {1.25, -1.5}, ddq[2] = {2.25, -2.5}, tau[2] = {3.25, -3.5};
    capture_v1_RunState m{};
    std::snprintf(m.run_id, sizeof m.run_id, "%s", argv[5]);
    m.t = 1.5;
    for (int i = 0; i < 3; ++i) {
      m.base_pose[i] = 0.1 + i;
      m.base_velocity[i] = 0.2 + i;
      m.base_acceleration[i] = 0.3 + i;
      m.reaction[i] = 0.4 + i;
    }
    auto seq = [](dds_sequence_double& d, double* v) {
      d._maximum = d._length = 2;
      d._buffer = v;
      d._release = false;
    };
    seq(m.q, q);
    seq(m.dq, dq);
    seq(m.ddq, ddq);
    seq(m.tau, tau);
    for (int i = 0; i < 2; ++i) {
      m.ee_position[i] = 0.5 + i;
      m.ee_velocity[i] = 0.6 + i;
      m.target_position[i] = 0.7 + i;
      m.target_velocity[i] = 0.8 + i;
    }
    m.s = 0.9;
    m.ds = 1.1;
    m.dds = 1.2;
    m.err_pos = 1.3;
    m.err_vel = 1.4;
    m.phase = capture_v1_HOLD;
    m.reaction_torque_peak = 1.6;
    bool matched = false;
    auto stop = until;
    while (std::chrono::steady_clock::now() < stop) {
      dds_publication_matched_status_t st;
      if (!matched && dds_get_publication_matched_status(w, &st) == DDS_RETCODE_OK && st.current_count > 0) {
        matched = true;
        stop = std::min(until, std::chrono::steady_clock::now() + std::chrono::seconds(1));
      }
      if (matched) dds_write(w, &m);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (matched) dds_wait_for_acks(w, DDS_SECS(2));
    rc = matched ? 0 : 2;
  }
  dds_delete_qos(qos);
  dds_delete(dom);
  return rc;
}
