// Runs: a bounded queue feeding a worker pool, each run's live fan-out
// (DDS publisher, WatchRun subscribers), the durable store, and crash
// recovery. A planar run is run by core::Simulator, a URDF (spatial) one by
// spatial::SpatialSimulator (issue 17), behind the same queue, limits and store.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/v1/service.pb.h"
#include "server/latency.h"
#include "server/publisher.h"
#include "server/store.h"

namespace capture::server {

struct ManagerOptions {
  int workers = 1;               ///< simulation threads
  int max_queue = 64;            ///< queued (not yet running) runs
  double publish_rate = 50.0;    ///< [Hz] DDS state samples per run; 0: every step
  double drain_timeout = 10.0;   ///< [s] on shutdown, wait this long for runs in flight
  int chunk_rows = 1000;         ///< trajectory rows per stored chunk
  double max_run_seconds = 3600; ///< [s] wall-clock budget of one run; past it the run ends FAILED
  int worker_nice = 10;          ///< nice value of the simulation threads (API threads stay at 0)
  /// [bytes] stored trajectory of one run, as io::estimated_run_bytes bounds it;
  /// at most the validation cap (io::Limits::kMaxRunBytes).
  double max_run_bytes = 256.0 * 1024 * 1024;
  /// [bytes] disk budget: a submission is refused (RESOURCE_EXHAUSTED) unless the
  /// data dir's free space covers its estimate, those of the runs queued and
  /// running, and this margin (SQLite's WAL and the runs table). < 0: no check.
  double min_free_bytes = 64.0 * 1024 * 1024;
  std::size_t watch_buffer_bytes = 256 << 10;  ///< [B] queued per WatchRun stream; past it samples are shed
};

/// One WatchRun subscriber: a queue bounded in bytes that the run loop hands
/// samples to and never waits on. A sample is shed (and counted) when the
/// queue is at its bound or its reader is taking a message that instant
/// (try_lock); updates are always queued, shedding the oldest samples (then
/// the oldest updates, never the last one) to stay within the bound. The
/// reader's side holds the lock only to move one entry out: never across a
/// gRPC Write.
class Watcher {
 public:
  Watcher(int stride, std::size_t max_bytes) : stride_(stride), max_bytes_(max_bytes) {}
  /// Waits up to `timeout` for a message. False on timeout.
  bool pop(v1::WatchRunResponse& out, std::chrono::milliseconds timeout);
  /// `bytes`: the sample's encoded size. Never blocks.
  void push_sample(const std::shared_ptr<const v1::StateSample>& s, std::size_t bytes, long step);
  void push_update(const v1::RunUpdate& u);
  bool wants(long step) const { return step % stride_ == 0; }
  long dropped_samples() const { return dropped_samples_.load(); }
  long dropped_updates() const { return dropped_updates_.load(); }
  static constexpr std::size_t kMaxQueued = 4096;  ///< entries, whatever their size

 private:
  struct Entry {
    std::shared_ptr<const v1::StateSample> sample;  ///< shared by every watcher of the run
    std::shared_ptr<const v1::RunUpdate> update;
    std::size_t bytes = 0;
  };
  void shed_for_update();  ///< mu_ held
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Entry> q_;
  std::size_t bytes_ = 0;  ///< queued (mu_)
  int stride_;
  std::size_t max_bytes_;
  std::atomic<long> dropped_samples_{0}, dropped_updates_{0};
};

class RunManager {
 public:
  RunManager(Store& store, LivePublisher& pub, ManagerOptions opt);
  ~RunManager();

  /// Recovers unfinished runs (re-queued from the start), republishes every
  /// stored run's latest update (for late DDS joiners), starts the workers.
  void start();
  /// Stops taking calls that create work; lets runs in flight finish for up
  /// to drain_timeout, then checkpoints the rest (back to QUEUED, to be run
  /// again on restart). Joins the workers.
  void drain();
  bool draining() const { return draining_.load(); }

  grpc::Status submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner, v1::Run* out);
  /// The token name that submitted a run (NOT_FOUND if none).
  grpc::Status owner(const std::string& name, std::string& owner);
  grpc::Status validate(const v1::Scenario& sc, v1::ValidateScenarioResponse* out);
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
  const LatencyHistogram& submit_latency() const { return submit_latency_; }

  struct Active;  // a queued or running run, in memory

 private:
  void worker_loop();
  void execute(const std::shared_ptr<Active>& a);
  v1::Run to_proto(const RunRecord& r) const;
  std::string new_id();

  Store& store_;
  LivePublisher& pub_;
  ManagerOptions opt_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::string> queue_;
  int inserting_ = 0;  ///< submissions being stored (they hold a queue place)
  std::map<std::string, std::shared_ptr<Active>> active_;
  std::vector<std::thread> workers_;
  bool stop_ = false;
  std::atomic<bool> draining_{false};
  std::mutex drain_mu_;  ///< one drain at a time (signal thread, destructor)
  std::mutex id_mu_;
  std::uint64_t id_state_;
  LatencyHistogram submit_latency_;  ///< accepted submissions, entry to reply; logged at drain
  struct LoopTotals {
    double sim_s = 0, cpu_s = 0, wall_s = 0;  ///< [s] simulated, loop thread CPU, loop wall
    long runs = 0;
  } loop_totals_;  ///< runs that ended (mu_); logged at drain
};

/// "runs/{id}" -> id; false if malformed.
bool parse_run_name(const std::string& name, std::string& id);
std::int64_t now_ns();

}  // namespace capture::server
