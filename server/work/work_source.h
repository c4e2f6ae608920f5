// The source of work: where the workers take their next run from, what
// admission holds queue places in, and the runs held in memory meanwhile
// (queued here or executing here). Two implementations:
//
//  * LocalQueue (server/work/local_queue.h): one server owning its store
//    (SQLite): an in-memory queue in submission order.
//  * LeasedClaims (server/work/leased_claims.h): replicas sharing a store
//    (PostgreSQL): each worker claims a run from the store under a lease,
//    which one thread of the source renews.
#pragma once

#include <grpcpp/grpcpp.h>

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "server/active_run.h"
#include "server/convert.h"
#include "server/store.h"

namespace capture::server {

/// One run handed to a worker.
struct Work {
  std::shared_ptr<ActiveRun> run;
  std::optional<RunRecord> claimed;  ///< under a lease: the record its claim returned (RUNNING)
};

/// What the queue bound and the disk budget see of the source.
struct Backlog {
  bool stopping = false;      ///< the workers are stopping (drain): the source hands nothing out any more
  std::int64_t queued = 0;    ///< runs waiting for a worker, as the queue bound (--max-queue) counts them
  double reserved_bytes = 0;  ///< what the runs held here (queued and running) may still store
};

/// Admission's verdict on a backlog: a refusal, or none.
using Refusal = std::function<std::optional<grpc::Status>(const Backlog&)>;

class WorkSource {
 public:
  virtual ~WorkSource() = default;

  // ---- start and drain
  /// At start, before the workers: the runs the last process left unfinished,
  /// queued again from the start. Returns how many there were.
  virtual int recover() = 0;
  /// Starts the source's own thread beside the workers (the lease renewer).
  virtual void start() {}
  /// From now on nothing is handed out (next() returns nothing): returns the
  /// runs executing now, which the drain waits for or interrupts.
  virtual std::vector<std::shared_ptr<ActiveRun>> stop() = 0;
  /// After the workers have been joined: the source's own thread ends.
  virtual void join() {}

  // ---- the workers' side
  /// Blocks until a run is due for the calling worker (marked running);
  /// nothing once the source stopped.
  virtual std::optional<Work> next() = 0;
  /// The worker is done with `run`: it leaves the source, or, where the
  /// source can (run->retry), waits to be run again.
  virtual void ack(const std::shared_ptr<ActiveRun>& run) = 0;

  // ---- admission's side
  /// Takes `n` places of the queue bound for runs about to be stored, unless
  /// `refuse` refuses the backlog (it is asked under the source's lock, so
  /// the bound holds across concurrent submissions). n = 0: a check only.
  virtual std::optional<grpc::Status> hold(int n, const Refusal& refuse) = 0;
  /// Gives the `n` places back: `stored` are the runs now stored QUEUED that
  /// they were held for (none: the store refused them), for the workers.
  virtual void release(int n, const std::vector<std::shared_ptr<ActiveRun>>& stored) = 0;

  // ---- lookups and cancellation
  /// The entry of run `id` if the source holds it, else null.
  virtual std::shared_ptr<ActiveRun> find(const std::string& id) = 0;
  /// CancelRun of run `id` (`name`), stored as not ended: a queued run is
  /// cancelled in the store, a running one told to stop, and the answer
  /// waits briefly for its end. OK: the caller answers with the stored run.
  virtual grpc::Status cancel(const std::string& id, const std::string& name) = 0;
  /// CancelSweep's part of the samples of sweep `sweep_id` (`name`): those
  /// queued are cancelled in the store (`cancelled`), those running told to
  /// stop (`running`, counted).
  virtual grpc::Status cancel_samples(const std::string& sweep_id, const std::string& name,
                                      std::vector<std::string>& cancelled, int& running) = 0;
};

/// What both implementations keep: the runs they hold by id, under one lock
/// (which also guards each one's own state), the idle workers' wake-up, and
/// whether the source stopped.
class HeldRuns : public WorkSource {
 public:
  std::vector<std::shared_ptr<ActiveRun>> stop() override {
    std::vector<std::shared_ptr<ActiveRun>> running;
    {
      std::lock_guard lk(mu_);
      stop_ = true;
      for (auto& [id, a] : active_)
        if (a->running) running.push_back(a);
    }
    cv_.notify_all();
    return running;
  }
  std::shared_ptr<ActiveRun> find(const std::string& id) override {
    std::lock_guard lk(mu_);
    auto it = active_.find(id);
    return it == active_.end() ? nullptr : it->second;
  }

 protected:
  /// What the runs held may still store (mu_ held).
  double reserved_bytes() const {
    double reserved = 0.0;
    for (const auto& [id, a] : active_) reserved += a->est_bytes;
    return reserved;
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, std::shared_ptr<ActiveRun>> active_;  ///< (mu_)
  bool stop_ = false;                                         ///< (mu_)
};

/// A stored run as the API answers it, with the live figures of the entry
/// `source` holds for it: its duration, and how far a running one has come.
inline v1::Run run_reply(const RunRecord& r, WorkSource& source) {
  double duration = 0.0, sim_time = r.sim_time;
  if (const auto a = source.find(r.id)) {
    duration = a->duration;
    if (r.state == RunStateCode::kRunning) sim_time = a->sim_time.load();
  }
  return run_proto(r, duration, sim_time);
}

}  // namespace capture::server
