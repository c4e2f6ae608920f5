// A run this server holds in memory: queued here, or executing here. The
// source of work holds the entries; the runner executes one and reads its
// control flags at every step; its WatchRun subscribers hang on it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "capture/v1/service.pb.h"
#include "server/fanout/watcher.h"
#include "server/store.h"

namespace capture::server {

struct ActiveRun {
  std::string id;
  std::string sweep_id;            ///< the sweep it is a sample of ("": submitted alone)
  std::int64_t sweep_point = 0;    ///< its point and solver index there
  int sweep_solver = 0;
  double duration = 0.0;
  double dt = 1e-3;  ///< [s] between the samples its loop hands over (sample_period: spatial, the output period)
  std::atomic<bool> cancel{false};     ///< user cancel
  std::atomic<bool> interrupt{false};  ///< shutdown checkpoint
  std::atomic<bool> running{false};
  /// Replica mode: the lease it runs under (set before it starts, constant
  /// while it runs; the renewer keeps its own copy), and whether the lease
  /// was lost (fenced: the run stops and writes nothing more).
  std::optional<Lease> lease;
  std::atomic<bool> lost{false};
  double est_bytes = 0.0;  ///< io::estimated_run_bytes: what it may still store (the disk budget)
  bool retry = false;  ///< its result could not be stored: queued again
  std::atomic<double> sim_time{0.0};
  /// Pacing waits sleep on this: cancel and drain wake them at once.
  std::mutex wake_mu;
  std::condition_variable wake_cv;
  void wake() {
    std::lock_guard lk(wake_mu);
    wake_cv.notify_all();
  }
  RunWatchers watchers;  ///< its WatchRun subscribers and latest update
};

/// A sample of a sweep changed state here (taken, started, ended, queued
/// again, cancelled while queued): the hook through which the part that
/// changed it tells the sweeps, which bring their counts up to date.
using SampleChanged = std::function<void(const std::string& sweep_id, const std::string& run_id)>;

/// [s] the simulated time between the samples a run's loop hands its sink:
/// planar, every step (dt); spatial, every trajectory row (the output period,
/// core/spatial/simulator.cpp's stride).
double sample_period(const v1::Scenario& sc);

/// The in-memory entry of stored run `r` about to be queued or run: `sc` is
/// its scenario, `est_bytes` io::estimated_run_bytes of it.
std::shared_ptr<ActiveRun> make_active(const RunRecord& r, const v1::Scenario& sc, double est_bytes);
/// The same, its scenario read from the record.
std::shared_ptr<ActiveRun> make_active(const RunRecord& r);

}  // namespace capture::server
