// The sweeps not yet ended, in memory: each one's sample counts, kept in
// step with the store, and its WatchSweep readers' wake-up; when the last
// sample ends, the statistics (io::sweep_statistics, what capture-sim sweep
// writes to statistics.json) are computed from the stored summaries and
// stored with the sweep, once. Everything a sweep needs survives a restart:
// the store holds the sweep, its samples and its cancellation, and recover()
// rebuilds the counts.
//
// One server counts every change of a sample it makes (sample_changed);
// replicas count from the store (check), since any replica may run a sample,
// and whichever ends the last one stores the statistics.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "capture/v1/service.pb.h"
#include "server/store.h"

namespace capture::server {

/// A sweep that has not ended: its samples' states, and its watchers' wake-up.
struct LiveSweep {
  std::string id;
  std::mutex mu;
  std::condition_variable cv;
  v1::SweepRun head;  ///< name, request_id, sweep_name, create_time, points, samples (mu)
  std::unordered_map<std::string, RunStateCode> state_of;  ///< run id -> its state (mu)
  std::array<std::int64_t, 6> count{};                     ///< samples by RunStateCode (mu)
  long version = 0;        ///< bumped on every change (mu)
  std::string last_run;    ///< the sample of the latest change (mu)
  bool finishing = false;  ///< its end is being computed (mu)
  bool ended = false;      ///< `final` is set (mu)
  v1::SweepRun final;      ///< the stored sweep at its end, without its Sweep (mu)

  /// Where it stands (mu held).
  v1::SweepRun snapshot() const;
};

class SweepTracker {
 public:
  explicit SweepTracker(Store& store) : store_(store) {}

  /// The sweep `id` if it is tracked, else null.
  std::shared_ptr<LiveSweep> live(const std::string& id);
  /// The sweep as the API answers it: where it stands in memory, else in the store.
  v1::SweepRun proto(const SweepRecord& r, bool with_sweep);
  /// Tracks a sweep just stored with its samples `runs`, before any can start.
  void track(const SweepRecord& rec, const std::vector<RunRecord>& runs);
  /// Its cancellation is stored: its readers learn it.
  void cancel_requested(const std::string& id);

  /// One server: sample `run_id` of `sweep_id` changed state (started, ended,
  /// queued again, cancelled): the counts, the readers, and the sweep's end
  /// once every sample has ended.
  void sample_changed(const std::string& sweep_id, const std::string& run_id);
  /// One server, at start, before the runs are re-queued: samples of
  /// cancelled sweeps are cancelled, and every sweep not ended is tracked
  /// again (ended if complete).
  void recover();

  /// Replicas: the sweep's counts from the store; tracked from now on if it
  /// was not (submitted elsewhere, or before this start); its end once none
  /// is queued or running (the store ends it once, whichever replica asks first).
  void check(const std::string& sweep_id);
  /// Replicas: check() of every sweep tracked here (their samples run anywhere).
  void check_all();

  /// Waits up to `timeout` for a change past `seen` (-1: the current state at
  /// once); fills `out` with where the sweep stands. False on timeout.
  bool next_update(const std::shared_ptr<LiveSweep>& live, long& seen, v1::WatchSweepResponse& out,
                   std::chrono::milliseconds timeout);

 private:
  /// Computes and stores the statistics of a sweep whose samples have all ended.
  void finish(const std::shared_ptr<LiveSweep>& s);
  /// The sweep has ended in the store (`rec`; null: not readable back): its
  /// readers get the stored end, and the store answers for it from now on.
  void ended(const std::shared_ptr<LiveSweep>& live, const SweepRecord* rec);

  Store& store_;
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<LiveSweep>> sweeps_;  ///< (mu_)
};

}  // namespace capture::server
