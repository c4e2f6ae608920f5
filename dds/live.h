// The live stream of runs over Cyclone DDS (C API): domain set-up bound to
// loopback by default, the two topics and their QoS, and conversions from
// the core's Sample and SpatialSample. Shared by capture-server (writers) and capturectl /
// tests (readers). The core never includes this.
#pragma once

#include <dds/dds.h>

#include <memory>
#include <string>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "run_state.h"
#include "text/utf8.h"

namespace capture::dds {

inline constexpr const char* kStateTopic = "capture_v1_RunState";
inline constexpr const char* kEventTopic = "capture_v1_RunEvent";
/// Spatial runs' body frames for drawing (proto/capture/v1/run_state.idl says why a topic of its own).
inline constexpr const char* kFramesTopic = "capture_v1_RunFrames";

static_assert(capture_v1_MAX_JOINTS == spatial::kMaxJoints, "RunState's joint bound is core's URDF cap");
static_assert(capture_v1_MAX_BODIES == spatial::kMaxBodies, "RunFrames' body bound is core's URDF cap");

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
  dds_entity_t frames_topic() const { return frames_topic_; }

  dds_entity_t make_state_writer(const QosOptions& q) const;
  dds_entity_t make_event_writer() const;
  dds_entity_t make_state_reader(const QosOptions& q, int depth = 64) const;
  dds_entity_t make_event_reader() const;
  /// RunFrames: the QoS of RunState (q), as its frames go with its samples.
  dds_entity_t make_frames_writer(const QosOptions& q) const;
  dds_entity_t make_frames_reader(const QosOptions& q, int depth = 16) const;

 private:
  Participant() = default;
  dds_entity_t domain_ = 0, participant_ = 0, state_topic_ = 0, event_topic_ = 0, frames_topic_ = 0;
};

/// Fills a RunState from a core Sample. Sequences point into `s`: keep it
/// alive until the write returns.
void to_dds(const std::string& run_id, const Sample& s, capture_v1_RunState& out);

/// Fills a RunState from a spatial sample (the IDL's rules: the v1.1 members
/// in 3-D, the v1.0 members the xy projection, q/dq/ddq/tau empty).
/// phase: the run's (SpatialSample has none: approach until the captured
/// event, hold after, captured for the final sample of a held capture).
/// reaction_moment_peak [N m]: max |reaction moment| (3-D norm) since the
/// previous published sample, as the caller measured it (reaction_torque_peak;
/// server/publisher.h: over the trajectory rows). Sequences point into `s`: keep it
/// alive until the write returns. Allocates nothing.
void to_dds(const std::string& run_id, const spatial::SpatialSample& s, Phase phase, double reaction_moment_peak,
            capture_v1_RunState& out);

/// The DDS enum of a core phase.
capture_v1_Phase to_dds(Phase p);

/// ZYX yaw [rad] in (-pi, pi] of a unit quaternion (w, x, y, z).
double yaw_of(const Eigen::Vector4d& quat);

/// Copies a bounded string into a fixed char array (NUL-terminated; a string
/// that does not fit is cut on a UTF-8 character boundary).
template <std::size_t N>
void copy_bounded(char (&dst)[N], const std::string& src) {
  const std::size_t n = text::utf8_prefix(src, N - 1).size();
  src.copy(dst, n);
  dst[n] = '\0';
}

}  // namespace capture::dds
