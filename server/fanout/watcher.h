// WatchRun subscribers: one subscriber's bounded queue (Watcher), and the
// subscribers of one run held here with its latest update (RunWatchers).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "capture/v1/service.pb.h"

namespace capture::server {

/// Every how many samples, `dt` [s] apart, one goes out at `rate` [Hz] (<= 0: every one).
int stride_for(double rate, double dt);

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

/// The WatchRun subscribers of one run this server holds (queued or
/// executing here), and the run's latest update: a subscriber gets it first.
class RunWatchers {
 public:
  /// Subscribes `w` (`rate`: its max rate [Hz]) and hands it the latest
  /// update; before the run's first one, an update that says whether it is
  /// `running` or still queued. False once closed (`w` is not subscribed).
  bool add(const std::shared_ptr<Watcher>& w, double rate, const std::string& run_id, bool running);
  void remove(const std::shared_ptr<Watcher>& w);
  /// To every subscriber, and kept as the latest update.
  void broadcast(const v1::RunUpdate& u);
  /// No subscriber is added from now on. The subscribers that have not been
  /// handed the run's end (the attempt held here stopped without storing
  /// one: its lease lost, its result not stored) are returned, and no longer
  /// held here; none if the end went out.
  std::vector<std::shared_ptr<Watcher>> close();
  /// The run loop's own copy of the subscribers: refreshed in `copy` when
  /// they changed since version `seen` and nobody holds the list this
  /// instant (try_lock), so the loop never waits on a subscriber.
  void refresh(std::vector<std::shared_ptr<Watcher>>& copy, long& seen);

 private:
  std::mutex mu_;
  std::vector<std::pair<std::shared_ptr<Watcher>, double>> list_;  ///< with their max rate (mu_)
  std::atomic<long> version_{0};  ///< bumped (under mu_) whenever `list_` changes
  v1::RunUpdate last_;            ///< (mu_)
  bool closed_ = false;           ///< (mu_)
};

}  // namespace capture::server
