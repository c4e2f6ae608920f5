// Where the run loop's live output goes besides WatchRun. The run manager is
// given a LivePublisher, which its fan-out (server/fanout/fan_out.h) feeds;
// the DDS implementation is one, a null one serves tests and --dds-domain -1.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "capture/v1/service.pb.h"
#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"

namespace capture::server {

/// The world pose of every body of a spatial robot at one sample,
/// for drawing. Body 0 is the base (the URDF root link), body i >= 1 the
/// child link of moving joint i - 1 in model order (spatial::SpatialModel:
/// body_names, parent). The runner's spatial sink computes them
/// (forward_kinematics on the sample's state [base_position; base_quat; q],
/// its own SpatialWorkspace) only for the samples it publishes. Fixed capacity:
/// nothing is allocated per sample.
struct LinkFrames {
  static constexpr int kMax = spatial::kMaxBodies;  ///< 65: the base and up to 64 moving joints
  int count = 0;                                     ///< bodies filled: 1 + n
  std::array<std::array<double, 3>, kMax> position{};  ///< [m] body frame origin, world
  std::array<std::array<double, 4>, kMax> quat{};      ///< (w, x, y, z) unit, body frame -> world
  std::array<std::int16_t, kMax> parent{};             ///< parent body index; -1 for the base
};

class LivePublisher {
 public:
  virtual ~LivePublisher() = default;
  /// A state sample (called already decimated to the publish rate).
  virtual void publish_state(const std::string& run_id, const Sample& s) = 0;
  /// A spatial run's state sample: one of its trajectory rows (the
  /// spatial engine hands over rows, at sim.output_rate, not every step),
  /// decimated to the publish rate as publish_state; the final row always.
  /// `s`: the row (core/spatial/simulator.h, world frame, SI units); `phase`:
  /// as the planar Sample's (CAPTURED on the final row after a hold);
  /// `reaction_torque_peak` [N m]: the largest |T| (|reaction_moment|, about
  /// the base CoM) over the rows since the previous published one, this row
  /// included (>= |s.reaction_moment|); `frames`: the bodies' world poses.
  /// Called on the run's worker thread; must not block.
  virtual void publish_spatial_state(const std::string& run_id, const spatial::SpatialSample& s, Phase phase,
                                     double reaction_torque_peak, const LinkFrames& frames) = 0;
  /// A lifecycle update (reliable, latest kept per run for late joiners).
  virtual void publish_update(const v1::RunUpdate& u) = 0;
  /// A run starts executing (after it is marked RUNNING, before
  /// its first sample), with its validated scenario and its attempt number
  /// (1 on the first start, +1 on every re-run after a crash, a checkpoint or
  /// a lost lease). A publisher that describes the robot (the ROS 2 mirror:
  /// joint names, robot_description) or stamps the attempt sets up here.
  /// Called on the run's worker thread; may allocate; must not block.
  virtual void run_started(const std::string& run_id, const v1::Scenario& scenario, int attempt) {
    (void)run_id, (void)scenario, (void)attempt;
  }
  /// The run's loop has ended on this worker (any end: done, failed,
  /// cancelled, checkpointed, fenced off), after its last sample and update.
  virtual void run_finished(const std::string& run_id) { (void)run_id; }
};

class NullPublisher : public LivePublisher {
 public:
  void publish_state(const std::string&, const Sample&) override {}
  void publish_spatial_state(const std::string&, const spatial::SpatialSample&, Phase, double, const LinkFrames&) override {}
  void publish_update(const v1::RunUpdate&) override {}
};

struct DdsOptions {
  int domain = 0;
  std::string config_xml;      ///< empty: the loopback default
  bool state_reliable = false;
  /// The retention bound (>= 1): the writers keep the instances of the last
  /// `retained_runs` runs that ended; a run's instances are unregistered (not
  /// disposed) once this many runs have ended after it (capture-server
  /// --dds-retained-runs).
  int retained_runs = 256;
};

/// Cyclone DDS writers for capture_v1_RunState, capture_v1_RunFrames and
/// capture_v1_RunEvent. The instance of a run (its key, run_id) lives in each
/// writer until it is unregistered: the runs still queued or running keep
/// theirs; of the runs that ended (an update in a terminal state) the last
/// DdsOptions::retained_runs keep theirs, so that a late-joining reader sees
/// how they ended (RunEvent is transient-local), and each older one is
/// unregistered on its three writers when a newer run ends (on that run's
/// thread, after its loop). Unregistered, not disposed: a reader that holds
/// the run sees its instance NOT_ALIVE_NO_WRITERS, as when the server
/// stops, never disposed; a late joiner no longer receives it.
std::unique_ptr<LivePublisher> make_dds_publisher(const DdsOptions& opt, std::string& error);

}  // namespace capture::server
