// The fan-out: where a run's live output goes. Updates go to the publishers
// (DDS, and the ROS 2 mirror behind the same LivePublisher) and to the run's
// WatchRun subscribers; samples go to the publishers decimated to the
// publish rate (the run's sink decides which) and to the subscribers
// through SampleFanOut, which the run loop never waits on.
#pragma once

#include <chrono>
#include <memory>
#include <vector>

#include "capture/v1/service.pb.h"
#include "server/fanout/watcher.h"
#include "server/publisher.h"

namespace capture::server {

class FanOut {
 public:
  explicit FanOut(LivePublisher& pub) : pub_(pub) {}
  LivePublisher& publisher() { return pub_; }
  /// An update of a run held here: published, and handed to its subscribers.
  void update(RunWatchers& watchers, const v1::RunUpdate& u) {
    pub_.publish_update(u);
    watchers.broadcast(u);
  }
  /// An update of a run that has no subscribers here: published only.
  void publish(const v1::RunUpdate& u) { pub_.publish_update(u); }

 private:
  LivePublisher& pub_;
};

/// The run loop's side of the WatchRun fan-out of one run: which samples
/// the subscribers want, and one copy of each shared by every queue.
class SampleFanOut {
 public:
  explicit SampleFanOut(RunWatchers& watchers) : watchers_(watchers) {}
  /// Whether a subscriber wants sample number `step` and one is due now,
  /// never waiting on any (the loop keeps its own copy of the list).
  bool due(long step);
  /// Sample number `step` to every subscriber that wants it (each queue is only tried).
  void push(const std::shared_ptr<v1::StateSample>& p, long step);

 private:
  RunWatchers& watchers_;
  std::vector<std::shared_ptr<Watcher>> copy_;  ///< the loop's copy of the subscribers
  long seen_ = -1;                              ///< the version it was copied at
  std::chrono::steady_clock::time_point next_{};
  static constexpr double kMaxWallRate = 2000.0;  ///< [Hz] WatchRun samples built per wall second, per run
};

}  // namespace capture::server
