// The source of work of a replica: several capture-server processes share
// one store (PostgreSQL) and serve the whole API for every run
// (docs/replicas.md).
//
// - Work: each worker claims the oldest QUEUED run (or a RUNNING one whose
//   lease expired: its replica died) from the store, under a lease; a
//   submission to this replica wakes a worker here, otherwise idle workers
//   ask every poll_seconds.
// - Leases: one thread renews every lease this replica holds each third of
//   the ttl. A lease found lost (its epoch moved on: another replica took the
//   run over) stops the run within a step, and every write the run makes
//   carries the lease, so a stale attempt never stores anything
//   (Store::Result::kFenced): a run may start twice, one completion counts.
// - The queue bound is on the runs QUEUED in the store, across replicas.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "server/fanout/fan_out.h"
#include "server/manager_options.h"
#include "server/work/work_source.h"

namespace capture::server {

class LeasedClaims final : public HeldRuns {
 public:
  /// `changed`: called when a sample of a sweep was claimed, ended or cancelled here.
  LeasedClaims(Store& store, FanOut& fan, SampleChanged changed, const ManagerOptions& opt)
      : store_(store), fan_(fan), changed_(std::move(changed)), opt_(opt) {}

  /// Nothing is queued again: runs of a replica that died are claimed once their leases expire.
  int recover() override { return 0; }
  /// The lease renewer.
  void start() override;
  void join() override;
  /// A claim from the store (the oldest QUEUED run, or a RUNNING one whose
  /// lease expired); idle, the worker asks again every poll_seconds, or when
  /// a submission here wakes it.
  std::optional<Work> next() override;
  /// The run leaves: a replica holds only the runs it executes.
  void ack(const std::shared_ptr<ActiveRun>& run) override;
  /// Nothing is held: the bound counts the runs QUEUED in the store, whichever replica stores them.
  std::optional<grpc::Status> hold(int n, const Refusal& refuse) override;
  /// Idle workers are woken: the workers of every replica claim the runs from the store.
  void release(int n, const std::vector<std::shared_ptr<ActiveRun>>& stored) override;
  /// A run running here stops by its flag; a queued one is cancelled in the
  /// store; one running on another replica is asked through the store.
  grpc::Status cancel(const std::string& id, const std::string& name) override;
  /// The samples wherever they run, as cancel() does for one run.
  grpc::Status cancel_samples(const std::string& sweep_id, const std::string& name, std::vector<std::string>& cancelled,
                              int& running) override;

 private:
  /// Renews the leases of the runs this replica executes; a lost one stops its run.
  void renew_loop();
  /// The runs QUEUED in the store (refreshed at most every 250 ms), `extra` added to the count kept.
  std::int64_t queued_in_store(int extra);

  Store& store_;
  FanOut& fan_;
  SampleChanged changed_;
  const ManagerOptions opt_;
  /// Wake-ups that submissions here left for the idle workers (mu_). The
  /// runs held (active_) are the ones claimed here.
  int tokens_ = 0;
  std::thread renewer_;
  std::mutex renew_mu_;
  std::condition_variable renew_cv_;  ///< the renewer waits here between rounds
  std::atomic<bool> workers_done_{false};  ///< the workers have been joined: the renewer may end
  std::mutex queued_mu_;
  std::int64_t queued_cached_ = 0;
  bool queued_refreshing_ = false;  ///< a caller is counting (queued_mu_)
  std::chrono::steady_clock::time_point queued_at_{};
};

}  // namespace capture::server
