// The source of work of one server owning its store: a bounded in-memory
// queue in submission order. Every run queued or executing here has an
// entry; a run cancelled while queued leaves the queue at once, and a run
// whose result could not be stored waits to be run again.
#pragma once

#include <deque>

#include "server/fanout/fan_out.h"
#include "server/work/work_source.h"

namespace capture::server {

class LocalQueue final : public HeldRuns {
 public:
  /// `changed`: called when a sample of a sweep left the queue or ended here.
  LocalQueue(Store& store, FanOut& fan, SampleChanged changed)
      : store_(store), fan_(fan), changed_(std::move(changed)) {}

  /// Every QUEUED or RUNNING run in the store, back to QUEUED and queued from the start.
  int recover() override;
  /// The oldest queued run.
  std::optional<Work> next() override;
  /// A run whose result could not be stored is queued again (unless the workers stop).
  void ack(const std::shared_ptr<ActiveRun>& run) override;
  /// The bound counts the runs queued here and the submissions being stored.
  std::optional<grpc::Status> hold(int n, const Refusal& refuse) override;
  /// The stored runs join the queue, in their order.
  void release(int n, const std::vector<std::shared_ptr<ActiveRun>>& stored) override;
  /// A queued run leaves the queue at once; its cancellation is stored, or it is queued again where it was.
  grpc::Status cancel(const std::string& id, const std::string& name) override;
  /// Every sample held here at once, under the queue's lock.
  grpc::Status cancel_samples(const std::string& sweep_id, const std::string& name, std::vector<std::string>& cancelled,
                              int& running) override;

 private:
  /// A run cancelled in the store while queued: its final update goes out
  /// while it still has its entry (a WatchRun arriving meanwhile subscribes
  /// and gets it, instead of reading a store that still says QUEUED), then
  /// the entry goes.
  void cancelled_while_queued(const std::shared_ptr<ActiveRun>& a);

  Store& store_;
  FanOut& fan_;
  SampleChanged changed_;
  std::deque<std::string> queue_;  ///< run ids, oldest first (mu_); every run held is queued or running
  int inserting_ = 0;              ///< submissions being stored: they hold a queue place (mu_)
};

}  // namespace capture::server
