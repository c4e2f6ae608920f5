// The run manager: the coordinator that the gRPC service calls. It wires
// the parts of the run path together and owns the worker threads:
//
//   admission (server/admission.h)          validation, budgets, idempotency, the store insert
//   the source of work (server/work/)       an in-memory queue (one server) or leased claims (replicas)
//   the runner (server/runner/)             one run: sinks, pacing, cancel, budget, chunks, fencing
//   the fan-out (server/fanout/)            WatchRun subscribers, DDS and ROS 2, remote watching
//   sweeps (server/sweeps/)                 campaigns, their samples being ordinary runs
//   conversions (server/convert.h)          store and engine types to capture.v1 messages
//
// Each worker takes the next run from the source of work, executes it with
// the runner, and gives it back (docs/server.md).
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture/v1/service.pb.h"
#include "server/admission.h"
#include "server/fanout/fan_out.h"
#include "server/fanout/remote_watch.h"
#include "server/fanout/watcher.h"
#include "server/latency.h"
#include "server/manager_options.h"
#include "server/publisher.h"
#include "server/runner/runner.h"
#include "server/store.h"
#include "server/sweeps/sweeps.h"
#include "server/sweeps/tracker.h"
#include "server/work/work_source.h"

namespace capture::server {

class RunManager {
 public:
  RunManager(Store& store, LivePublisher& pub, ManagerOptions opt);
  ~RunManager();

  /// Recovers unfinished runs (re-queued from the start), republishes every
  /// stored run's latest update (for late DDS joiners), starts the workers.
  /// In replica mode nothing is recovered (expired leases are claimed).
  void start();
  /// Stops taking calls that create work; lets runs in flight finish for up
  /// to drain_timeout, then checkpoints the rest (back to QUEUED, to be run
  /// again on restart). Joins the workers.
  void drain();
  bool draining() const { return draining_.load(); }

  grpc::Status submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner, v1::Run* out);
  grpc::Status validate(const v1::Scenario& sc, v1::ValidateScenarioResponse* out) {
    return admission_.validate(sc, out);
  }
  /// The token name that submitted a run (NOT_FOUND if none).
  grpc::Status owner(const std::string& name, std::string& owner);
  grpc::Status get(const std::string& name, v1::Run* out);
  grpc::Status list(const v1::ListRunsRequest& req, v1::ListRunsResponse* out);
  grpc::Status cancel(const std::string& name, v1::Run* out);
  /// Subscribes to a run. If it has ended, `final_update` is set and no
  /// watcher is returned.
  grpc::Status watch(const std::string& name, double max_rate, std::shared_ptr<Watcher>& w,
                     std::optional<v1::RunUpdate>& final_update);
  /// Removes a subscriber (its stream ended or its client left).
  void unwatch(const std::string& name, const std::shared_ptr<Watcher>& w);
  /// The stored run, for GetRunResult.
  grpc::Status finished_record(const std::string& name, RunRecord& rec);
  Store& store() { return store_; }
  /// The store answers (readiness in replica mode); `detail` says why not.
  bool store_ready(std::string& detail) { return store_.ping(detail); }
  const LatencyHistogram& submit_latency() const { return admission_.latency(); }

  // Sweeps: a sweep's samples are ordinary runs.
  grpc::Status submit_sweep(const v1::Sweep& sweep, const std::string& request_id, const std::string& owner,
                            v1::SweepRun* out) {
    return sweeps_.submit(sweep, request_id, owner, out);
  }
  grpc::Status sweep_owner(const std::string& name, std::string& owner) { return sweeps_.owner(name, owner); }
  /// with_sweep: include the stored Sweep (GetSweep).
  grpc::Status get_sweep(const std::string& name, v1::SweepRun* out, bool with_sweep = true) {
    return sweeps_.get(name, out, with_sweep);
  }
  grpc::Status list_sweeps(const v1::ListSweepsRequest& req, v1::ListSweepsResponse* out) {
    return sweeps_.list(req, out);
  }
  grpc::Status cancel_sweep(const std::string& name, v1::SweepRun* out) { return sweeps_.cancel(name, out); }
  /// Subscribes to a sweep: `live` if it has not ended, else `final_sweep` is set.
  grpc::Status watch_sweep(const std::string& name, std::shared_ptr<LiveSweep>& live,
                           std::optional<v1::SweepRun>& final_sweep) {
    return sweeps_.watch(name, live, final_sweep);
  }
  /// Waits up to `timeout` for a change past `seen` (-1: the current state at
  /// once); fills `out` with where the sweep stands. False on timeout.
  bool next_sweep_update(const std::shared_ptr<LiveSweep>& live, long& seen, v1::WatchSweepResponse& out,
                         std::chrono::milliseconds timeout) {
    return tracker_.next_update(live, seen, out, timeout);
  }

 private:
  /// One simulation thread: the next run from the source of work, executed, given back.
  void worker_loop();

  Store& store_;
  const ManagerOptions opt_;
  std::atomic<bool> draining_{false};
  FanOut fan_;
  SweepTracker tracker_;
  std::unique_ptr<WorkSource> source_;  ///< LocalQueue, or LeasedClaims in replica mode
  Admission admission_;
  Runner runner_;
  Sweeps sweeps_;
  RemoteWatches remote_;  ///< replica mode: runs other replicas execute
  std::vector<std::thread> workers_;
  std::thread remote_watcher_;
  std::mutex drain_mu_;  ///< one drain at a time (signal thread, destructor)
};

}  // namespace capture::server
