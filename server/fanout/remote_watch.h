// Replica mode: WatchRun of runs this replica does not execute. Their
// updates come from the shared store, polled every watch_poll_seconds: a
// change of a run's row moves its version (Store), so no change is missed.
// Their samples are not streamed over gRPC: they are on DDS (each replica
// publishes the runs it executes) and on the executing replica's WatchRun.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/fanout/watcher.h"
#include "server/store.h"

namespace capture::server {

class RemoteWatches {
 public:
  RemoteWatches(Store& store, std::chrono::milliseconds every) : store_(store), every_(every) {}
  /// Subscribes `w` to run `id` (stored as `r`): it gets `r`'s update at once, then every change.
  void watch(const std::string& id, const std::shared_ptr<Watcher>& w, const RunRecord& r);
  /// Subscribes `ws` to run `id` as it is stored, from the next poll on (the
  /// stored row is handed out then, whatever its version): the subscribers of
  /// an attempt that stopped on this replica without the run's end follow the
  /// next attempt, here or on another replica.
  void follow(const std::string& id, const std::vector<std::shared_ptr<Watcher>>& ws);
  void unwatch(const std::string& id, const std::shared_ptr<Watcher>& w);
  /// One round of the poller: false once stopped; else waits for the poll
  /// period, then hands the watched runs' changes out (a run that has ended
  /// goes with its last update).
  bool poll();
  /// The poller's next round is its last (it is woken).
  void stop();

 private:
  /// The WatchRun subscribers of one run another replica executes.
  struct Remote {
    std::vector<std::shared_ptr<Watcher>> watchers;
    std::int64_t version = -1;  ///< the stored version last handed out
  };
  Store& store_;
  const std::chrono::milliseconds every_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopped_ = false;                              ///< (mu_)
  std::map<std::string, std::shared_ptr<Remote>> remote_;  ///< run id -> its subscribers (mu_)
};

}  // namespace capture::server
