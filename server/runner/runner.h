// The runner: executes one run on the calling worker. A planar run is run
// by core::Simulator, a URDF (spatial) one by spatial::SpatialSimulator,
// each with its sink (server/runner/sinks.h); its end is stored (under a
// lease in replica mode: fenced, so a stale attempt stores nothing) and
// announced to the fan-out. A run whose end cannot be stored is queued again.
#pragma once

#include <memory>
#include <mutex>
#include <optional>

#include "server/active_run.h"
#include "server/fanout/fan_out.h"
#include "server/manager_options.h"
#include "server/store.h"

namespace capture::server {

class Runner {
 public:
  /// `started`: called when a sample of a sweep starts executing.
  Runner(Store& store, FanOut& fan, const ManagerOptions& opt, SampleChanged started)
      : store_(store), fan_(fan), opt_(opt), started_(std::move(started)) {}

  /// Runs `a` to its end, a checkpoint (drain) or a lost lease. `claimed`:
  /// the record a lease's claim returned (replica mode), so no second read
  /// can fail while the lease is held; without it the run is read from the store.
  void execute(const std::shared_ptr<ActiveRun>& a, std::optional<RunRecord> claimed = std::nullopt);
  /// The runs that ended so far: their simulated time and their loops' CPU and wall time (logged at drain).
  void log_totals() const;

 private:
  Store& store_;
  FanOut& fan_;
  const ManagerOptions opt_;
  SampleChanged started_;
  mutable std::mutex mu_;
  struct LoopTotals {
    double sim_s = 0, cpu_s = 0, wall_s = 0;  ///< [s] simulated, loop thread CPU, loop wall
    long runs = 0;
  } totals_;  ///< (mu_)
};

}  // namespace capture::server
