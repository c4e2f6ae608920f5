// The live stream of runs over Cyclone DDS (C API): domain set-up bound to
// loopback by default, the two topics and their QoS, and conversions from
// the core's Sample. Shared by capture-server (writers) and capturectl /
// tests (readers). The core never includes this.
#pragma once

#include <dds/dds.h>

#include <memory>
#include <string>

#include "core/planar/simulator.h"
#include "run_state.h"

namespace capture::dds {

inline constexpr const char* kStateTopic = "capture_v1_RunState";
inline constexpr const char* kEventTopic = "capture_v1_RunEvent";

/// Loopback only, multicast off, unicast discovery on 127.0.0.1 (the same
/// document as deploy/cyclonedds-loopback.xml).
std::string default_config();

/// Reads a Cyclone XML config file into a string ("" on error, with `error`).
std::string read_config(const std::string& path, std::string& error);

struct QosOptions {
  bool state_reliable = false;  ///< RunState: best-effort (default) or reliable
  int state_depth = 1;          ///< RunState keep-last depth per run
};

/// A participant on one domain with both topics. Owns the domain handle.
class Participant {
 public:
  /// domain_id: 0..230. config_xml: a Cyclone config document; empty means default_config().
  static std::unique_ptr<Participant> create(int domain_id, const std::string& config_xml, std::string& error);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  dds_entity_t participant() const { return participant_; }
  dds_entity_t state_topic() const { return state_topic_; }
  dds_entity_t event_topic() const { return event_topic_; }

  dds_entity_t make_state_writer(const QosOptions& q) const;
  dds_entity_t make_event_writer() const;
  dds_entity_t make_state_reader(const QosOptions& q, int depth = 64) const;
  dds_entity_t make_event_reader() const;

 private:
  Participant() = default;
  dds_entity_t domain_ = 0, participant_ = 0, state_topic_ = 0, event_topic_ = 0;
};

/// Fills a RunState from a core Sample. Sequences point into `s`: keep it
/// alive until the write returns.
void to_dds(const std::string& run_id, const Sample& s, capture_v1_RunState& out);

/// Copies a bounded string into a fixed char array (truncating, NUL-terminated).
template <std::size_t N>
void copy_bounded(char (&dst)[N], const std::string& src) {
  const std::size_t n = src.size() < N - 1 ? src.size() : N - 1;
  src.copy(dst, n);
  dst[n] = '\0';
}

}  // namespace capture::dds
