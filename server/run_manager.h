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
#include <optional>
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
  // Issue 22: replica mode (a store shared by several servers, PostgreSQL; server/replica.cpp).
  /// Workers claim runs from the store under a lease instead of the in-memory
  /// queue; nothing is recovered at start (expired leases are claimed instead).
  bool shared_store = false;
  std::string replica_id;       ///< who holds the leases (--replica-id; default host:pid)
  double lease_seconds = 10.0;  ///< [s] lease ttl; renewed every third of it
  double poll_seconds = 0.05;   ///< [s] an idle worker asks the store for work this often (submissions here wake it)
  double watch_poll_seconds = 0.1;  ///< [s] WatchRun/WatchSweep of work on other replicas: store polled this often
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
  struct Active;       ///< a queued or running run, in memory
  struct SweepActive;  ///< issue 19: a sweep not yet ended, in memory (server/sweeps.cpp)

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
  /// Issue 22: the store answers (readiness in replica mode); `detail` says why not.
  bool store_ready(std::string& detail);
  const LatencyHistogram& submit_latency() const { return submit_latency_; }

  // Issue 19: sweeps (server/sweeps.cpp). A sweep's samples are ordinary runs.
  /// Validates the whole sweep (every point's scenario), then stores it and
  /// all its samples in one transaction and queues them, or refuses it whole.
  grpc::Status submit_sweep(const v1::Sweep& sweep, const std::string& request_id, const std::string& owner,
                            v1::SweepRun* out);
  grpc::Status sweep_owner(const std::string& name, std::string& owner);
  /// with_sweep: include the stored Sweep (GetSweep).
  grpc::Status get_sweep(const std::string& name, v1::SweepRun* out, bool with_sweep = true);
  grpc::Status list_sweeps(const v1::ListSweepsRequest& req, v1::ListSweepsResponse* out);
  grpc::Status cancel_sweep(const std::string& name, v1::SweepRun* out);
  /// Subscribes to a sweep: `live` if it has not ended, else `final_sweep` is set.
  grpc::Status watch_sweep(const std::string& name, std::shared_ptr<SweepActive>& live,
                           std::optional<v1::SweepRun>& final_sweep);
  /// Waits up to `timeout` for a change past `seen` (-1: the current state at
  /// once); fills `out` with where the sweep stands. False on timeout.
  bool next_sweep_update(const std::shared_ptr<SweepActive>& live, long& seen, v1::WatchSweepResponse& out,
                         std::chrono::milliseconds timeout);


 private:
  void worker_loop();
  /// `claimed`: the record a lease's claim returned (replica mode), so no second read can fail
  /// while the lease is held; without it the run is read from the store.
  void execute(const std::shared_ptr<Active>& a, std::optional<RunRecord> claimed = std::nullopt);
  // Issue 22: replica mode (server/replica.cpp).
  struct RemoteWatch;
  void replica_worker_loop();
  /// Renews the leases of the runs this replica executes; a lost one stops its run.
  void renew_loop();
  /// WatchRun/WatchSweep of runs and sweeps other replicas execute: their updates from the store.
  void remote_watch_loop();
  void start_replica();
  grpc::Status submit_replica(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                              const std::string& owner, double est_bytes, v1::Run* out,
                              std::chrono::steady_clock::time_point t_enter);
  grpc::Status cancel_replica(const std::string& id, const std::string& name, v1::Run* out);
  /// Subscribes `w` to a run this replica does not execute (its updates come from the store).
  void watch_remote(const std::string& id, const std::shared_ptr<Watcher>& w, const RunRecord& r);
  void unwatch_remote(const std::string& id, const std::shared_ptr<Watcher>& w);
  /// The queue bound across replicas: QUEUED runs in the store (refreshed at most every 250 ms).
  std::int64_t queued_in_store(int extra);
  /// The end of a sample in replica mode: the sweep ends (once, in the store) when none is left.
  void replica_sweep_check(const std::string& sweep_id);
  grpc::Status cancel_sweep_replica(const std::string& id, const std::string& name, v1::SweepRun* out);
  /// A store failure as the status a caller gets (UNAVAILABLE while the database is down).
  grpc::Status store_failure(const std::string& name);
  v1::Run to_proto(const RunRecord& r) const;
  std::string new_id();
  /// The in-memory entry of a stored run about to be queued or run.
  std::shared_ptr<Active> active_of(const RunRecord& r);
  /// A new QUEUED run of `sc` (serialized: `bytes`), not yet stored.
  RunRecord new_record(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                       const std::string& owner);
  // Issue 19 (server/sweeps.cpp).
  /// After a sample of `sweep_id` changed state (started, ended, queued
  /// again): the sweep's counts, its watchers, and its end once every sample has ended.
  void sweep_sample_changed(const std::string& sweep_id, const std::string& run_id);
  /// Computes and stores the statistics of a sweep whose samples have all ended.
  void finish_sweep(const std::shared_ptr<SweepActive>& s);
  /// At start, before the runs are re-queued: samples of cancelled sweeps are
  /// cancelled, and every sweep not ended is tracked again (ended if complete).
  void recover_sweeps();
  std::shared_ptr<SweepActive> live_sweep(const std::string& id);
  v1::SweepRun sweep_proto(const SweepRecord& r, bool with_sweep);

  std::mutex sweeps_mu_;  ///< after mu_ when both are taken
  std::map<std::string, std::shared_ptr<SweepActive>> sweeps_;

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
  // Issue 22: replica mode.
  std::thread renewer_, remote_watcher_;
  std::atomic<bool> workers_done_{false};  ///< drain joined the workers: the renewer may end
  std::mutex remote_mu_;  ///< remote_ (never with mu_)
  std::condition_variable remote_cv_;
  std::map<std::string, std::shared_ptr<RemoteWatch>> remote_;  ///< run id -> its remote watchers
  std::mutex queued_mu_;
  std::int64_t queued_cached_ = 0;
  bool queued_refreshing_ = false;  ///< a caller is counting (queued_mu_)
  std::chrono::steady_clock::time_point queued_at_{};
  struct LoopTotals {
    double sim_s = 0, cpu_s = 0, wall_s = 0;  ///< [s] simulated, loop thread CPU, loop wall
    long runs = 0;
  } loop_totals_;  ///< runs that ended (mu_); logged at drain
};

/// A queued or running run, in memory.
struct RunManager::Active {
  std::string id;
  std::string sweep_id;            ///< issue 19: the sweep it is a sample of ("": submitted alone)
  std::int64_t sweep_point = 0;    ///< its point and solver index there
  int sweep_solver = 0;
  double duration = 0.0;
  double dt = 1e-3;  ///< [s] between the samples its loop hands over (sample_period: spatial, the output period)
  std::atomic<bool> cancel{false};     ///< user cancel
  std::atomic<bool> interrupt{false};  ///< shutdown checkpoint
  std::atomic<bool> running{false};
  /// Issue 22 (replica mode): the lease it runs under (set before it starts,
  /// constant while it runs; the renewer keeps its own copy), and whether the
  /// lease was lost (fenced: the run stops and writes nothing more).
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
  std::mutex mu;
  std::vector<std::pair<std::shared_ptr<Watcher>, double>> watchers;  ///< with their max rate
  std::atomic<long> watchers_version{0};  ///< bumped (under mu) whenever `watchers` changes
  v1::RunUpdate last;

  void broadcast(const v1::RunUpdate& u) {
    std::lock_guard lk(mu);
    last = u;
    for (auto& [w, rate] : watchers) w->push_update(u);
  }
};

/// "runs/{id}" -> id; false if malformed.
bool parse_run_name(const std::string& name, std::string& id);
/// "sweeps/{id}" -> id; false if malformed.
bool parse_sweep_name(const std::string& name, std::string& id);
std::int64_t now_ns();

namespace detail {  // defined in run_manager.cpp, used by server/sweeps.cpp too
std::string mib_text(double bytes);                          ///< "12.3" [MiB]
v1::RunUpdate stored_update(const RunRecord& r);             ///< the update that describes a stored run
double sample_period_of(const v1::Scenario& sc);             ///< [s] between the samples its loop hands over
std::pair<std::string, int> robot_kind_of(const v1::Scenario& sc);  ///< ("planar"|"urdf", joints)
/// page_size (0: 50, at most 1000) and page_token (a seq, from `call`) of a List call.
grpc::Status parse_page(int page_size, const std::string& page_token, const char* call, int& size, std::int64_t& before);
/// Issue 22: a trajectory chunk of `a`, fenced by its lease when it has one
/// (replica mode); a lost lease sets a.lost. False: not stored.
bool store_chunk(Store& store, RunManager::Active& a, int index, const std::string& csv);
inline constexpr std::size_t kMaxReplyBytes = (4u << 20) - (64u << 10);  ///< under the 4 MiB message limit
}  // namespace detail

}  // namespace capture::server
