// Issue 22: replica mode. Several capture-server processes share one store
// (PostgreSQL) and serve the whole API for every run (docs/replicas.md).
//
// - Work: each worker claims the oldest QUEUED run (or a RUNNING one whose
//   lease expired: its replica died) from the store, under a lease, instead
//   of taking it from the in-memory queue; a submission to this replica
//   wakes a worker here, otherwise idle workers ask every poll_seconds.
// - Leases: one thread renews every lease this replica holds each third of
//   the ttl. A lease found lost (its epoch moved on: another replica took the
//   run over) stops the run within a step, and every write the run makes
//   carries the lease, so a stale attempt never stores anything
//   (Store::Result::kFenced): a run may start twice, one completion counts.
// - Watching: a run this replica executes is watched as on one server
//   (samples and updates from its loop); any other run's updates come from
//   the store, polled every watch_poll_seconds (Store version), so every
//   replica answers WatchRun for every run. Samples of a run executed
//   elsewhere are not streamed over gRPC: they are on DDS (each replica
//   publishes the runs it executes) and on the executing replica's WatchRun.
// - Sweeps: samples are ordinary runs; whichever replica ends the last one
//   computes the statistics, and the store ends the sweep once.
#include <unistd.h>

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>

#include <algorithm>
#include <set>

#include "scenario/scenario_io.h"
#include "server/log.h"
#include "server/run_manager.h"

namespace capture::server {

/// The WatchRun subscribers of one run this replica does not execute.
struct RunManager::RemoteWatch {
  std::vector<std::shared_ptr<Watcher>> watchers;
  std::int64_t version = -1;  ///< the stored version last handed out
};

namespace detail {
bool store_chunk(Store& store, RunManager::Active& a, int index, const std::string& csv) {
  if (!a.lease) return store.append_chunk(a.id, index, csv);
  if (a.lost) return false;
  const Store::Result r = store.append_chunk(*a.lease, index, csv);
  if (r == Store::Result::kFenced) {
    a.lost = true;  // another replica holds the run: stop, write nothing more
    a.wake();
  }
  return r == Store::Result::kOk;
}
}  // namespace detail

namespace {
std::chrono::milliseconds ms_of(double seconds) {
  return std::chrono::milliseconds(std::max<long>(1, std::lround(seconds * 1000.0)));
}
/// At most one line per `every` for a repeating condition (a database outage).
class Throttle {
 public:
  explicit Throttle(std::chrono::seconds every) : every_(every) {}
  bool due() {
    std::lock_guard lk(mu_);
    const auto now = std::chrono::steady_clock::now();
    if (now < next_) return false;
    next_ = now + every_;
    return true;
  }

 private:
  std::mutex mu_;
  std::chrono::seconds every_;
  std::chrono::steady_clock::time_point next_{};
};
Throttle claim_warn{std::chrono::seconds(5)}, renew_warn{std::chrono::seconds(5)};
}  // namespace

bool RunManager::store_ready(std::string& detail) { return store_.ping(detail); }

grpc::Status RunManager::store_failure(const std::string& name) {
  if (store_.last_code() == kStoreUnavailable) {
    // The detail (database host, user) goes to the log, never to a client.
    warn("", name + ": the run store is unavailable (" + store_.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable; retry"};
  }
  return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
}

void RunManager::start_replica() {
  // Nothing is re-queued here: runs of a replica that died are claimed again
  // once their leases expire. Sweeps not ended are tracked (their counts from the store).
  for (const SweepRecord& s : store_.unfinished_sweeps()) replica_sweep_check(s.id);
  // Transient-local data dies with its writer: republish the runs that have ended
  // (the replicas executing the others publish them).
  for (const RunRecord& r : store_.list(0, 0, 1000))
    if (is_terminal(r.state) || r.state == RunStateCode::kQueued) pub_.publish_update(detail::stored_update(r));
  std::lock_guard lk(mu_);
  for (int i = 0; i < std::max(1, opt_.workers); ++i) workers_.emplace_back([this] {
      pthread_setname_np(pthread_self(), "sim-worker");
      replica_worker_loop();
    });
  renewer_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "lease-renew");
    renew_loop();
  });
  remote_watcher_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "remote-watch");
    remote_watch_loop();
  });
  info("", "replica " + opt_.replica_id + " of a shared " + store_.backend() + " store: workers " +
               std::to_string(workers_.size()) + ", lease " + std::to_string(opt_.lease_seconds) + " s, max queue " +
               std::to_string(opt_.max_queue) + " (across replicas)");
}

void RunManager::replica_worker_loop() {
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), opt_.worker_nice);
  const auto ttl = ms_of(opt_.lease_seconds);
  auto backoff = ms_of(opt_.poll_seconds);
  for (;;) {
    {
      std::lock_guard lk(mu_);
      if (stop_) return;
    }
    std::optional<Claim> c;
    const Store::Result r = store_.claim(opt_.replica_id, ttl, c);
    if (r != Store::Result::kOk || !c) {
      if (r != Store::Result::kOk) {
        if (claim_warn.due()) warn("", "cannot claim work (" + store_.last_error() + "): retrying");
        backoff = std::min(std::chrono::milliseconds(1000), backoff * 2);
      } else {
        backoff = ms_of(opt_.poll_seconds);
      }
      std::unique_lock lk(mu_);
      // A submission here leaves a token (an empty id) in queue_: a worker wakes at once.
      cv_.wait_for(lk, backoff, [&] { return stop_ || !queue_.empty(); });
      if (!queue_.empty()) queue_.pop_front();
      continue;
    }
    backoff = ms_of(opt_.poll_seconds);
    const RunRecord& rec = c->run;
    auto a = active_of(rec);
    a->lease = c->lease;
    a->running = true;
    if (rec.cancel_requested) a->cancel = true;  // asked of the replica that had it before
    {
      // One locked section: drain either sees the run in active_ (and interrupts it) or this sees stop_.
      std::lock_guard lk(mu_);
      if (stop_) {  // draining: back to the queue for the other replicas
        store_.requeue(c->lease);
        return;
      }
      active_[a->id] = a;
    }
    if (c->lease.attempt > 1)
      info(a->id, "claimed by " + opt_.replica_id + ": attempt " + std::to_string(c->lease.attempt) + " (epoch " +
                      std::to_string(c->lease.epoch) + "), run again from the start");
    remote_cv_.notify_all();  // the renewer learns of the lease
    if (!a->sweep_id.empty()) replica_sweep_check(a->sweep_id);
    execute(a, std::move(c->run));
    {
      std::lock_guard lk(mu_);
      a->running = false;
      active_.erase(a->id);
    }
    if (!a->sweep_id.empty()) replica_sweep_check(a->sweep_id);
  }
}

void RunManager::renew_loop() {
  const auto ttl = ms_of(opt_.lease_seconds);
  const auto every = ms_of(opt_.lease_seconds / 3.0);
  std::map<std::string, Lease> mine;  // the renewer's own copies (renew updates their expiry)
  for (;;) {
    std::vector<std::shared_ptr<Active>> held;
    bool stopping = false;
    {
      std::lock_guard lk(mu_);
      stopping = stop_;
      for (auto& [id, a] : active_)
        if (a->running && a->lease) held.push_back(a);
    }
    if (stopping && held.empty() && workers_done_.load()) return;
    std::set<std::string> seen;
    for (auto& a : held) {
      seen.insert(a->id);
      auto it = mine.find(a->id);
      if (it == mine.end() || it->second.epoch != a->lease->epoch) {
        mine[a->id] = *a->lease;  // first seen: renewed from the next round (claimed just now)
        continue;
      }
      bool cancel = false;
      const Store::Result r = store_.renew(it->second, ttl, &cancel);
      if (r == Store::Result::kFenced) {
        // Lost, or ended a moment ago (its end released the lease): the run loop tells which.
        a->lost = true;
        a->wake();
      } else if (r == Store::Result::kOk && cancel && !a->cancel.exchange(true)) {
        info(a->id, "cancel requested through the store: stopping");
        a->wake();
      } else if (r != Store::Result::kOk && renew_warn.due()) {
        warn(a->id, "cannot renew the lease (" + store_.last_error() +
                        "): running on; if it expires another replica runs it again, and this attempt is fenced off");
      }
    }
    for (auto it = mine.begin(); it != mine.end();) it = seen.count(it->first) ? std::next(it) : mine.erase(it);
    std::unique_lock lk(remote_mu_);
    remote_cv_.wait_for(lk, every);
  }
}

void RunManager::watch_remote(const std::string& id, const std::shared_ptr<Watcher>& w, const RunRecord& r) {
  w->push_update(detail::stored_update(r));
  std::lock_guard lk(remote_mu_);
  auto& rw = remote_[id];
  if (!rw) {
    rw = std::make_shared<RemoteWatch>();
    rw->version = r.version;
  }
  rw->watchers.push_back(w);
}

void RunManager::unwatch_remote(const std::string& id, const std::shared_ptr<Watcher>& w) {
  std::lock_guard lk(remote_mu_);
  auto it = remote_.find(id);
  if (it == remote_.end()) return;
  auto& ws = it->second->watchers;
  ws.erase(std::remove(ws.begin(), ws.end(), w), ws.end());
  if (ws.empty()) remote_.erase(it);
}

void RunManager::remote_watch_loop() {
  const auto every = ms_of(opt_.watch_poll_seconds);
  int round = 0;
  while (!draining_.load()) {
    std::vector<std::string> ids;
    {
      std::unique_lock lk(remote_mu_);
      remote_cv_.wait_for(lk, every);
      for (auto& [id, rw] : remote_) ids.push_back(id);
    }
    for (const auto& id : ids) {
      const auto r = store_.get(id);
      if (!r) continue;  // the database is down: the next round asks again
      const v1::RunUpdate u = detail::stored_update(*r);
      std::lock_guard lk(remote_mu_);
      auto it = remote_.find(id);
      if (it == remote_.end() || it->second->version == r->version) continue;
      it->second->version = r->version;
      for (auto& w : it->second->watchers) w->push_update(u);
      if (is_terminal(r->state)) remote_.erase(it);  // the last update is out; unwatch finds nothing
    }
    // Sweeps tracked here whose samples other replicas run: their counts, and their end.
    if (++round % 3 == 0) {
      std::vector<std::string> sweeps;
      {
        std::lock_guard lk(sweeps_mu_);
        for (auto& [id, live] : sweeps_) sweeps.push_back(id);
      }
      for (const auto& id : sweeps) replica_sweep_check(id);
    }
  }
}

std::int64_t RunManager::queued_in_store(int extra) {
  // One caller at a time refreshes the count (every 250 ms at most); the
  // others answer from the last count at once, so a submission never waits
  // for another's query.
  bool refresh = false;
  {
    std::lock_guard lk(queued_mu_);
    const auto now = std::chrono::steady_clock::now();
    if (now >= queued_at_ && !queued_refreshing_) {
      refresh = queued_refreshing_ = true;
      queued_at_ = now + std::chrono::milliseconds(250);
    }
    if (!refresh) return queued_cached_ += extra;
  }
  const std::int64_t queued = store_.count_runs(RunStateCode::kQueued);  // a count: no rows read
  std::lock_guard lk(queued_mu_);
  queued_refreshing_ = false;
  if (queued >= 0) queued_cached_ = queued;
  return queued_cached_ += extra;
}

grpc::Status RunManager::submit_replica(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                                        const std::string& owner, double est_bytes, v1::Run* out,
                                        std::chrono::steady_clock::time_point t_enter) {
  (void)est_bytes;  // the disk budget is the database's (free_bytes: unknown)
  if (queued_in_store(0) >= opt_.max_queue)
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "the run queue is full (" + std::to_string(opt_.max_queue) + " queued across the replicas); retry later"};
  RunRecord r = new_record(sc, bytes, request_id, owner);
  std::string err;
  int code = 0;
  bool existed = false;
  // The database's unique index on (owner, request_id) decides, whichever replica got the other copy.
  const bool stored = request_id.empty() ? store_.insert(r, err, code) : store_.insert_or_get(r, existed, err, code);
  if (!stored) {
    // The store's detail (database host, user) goes to the log with the run id, never to a client.
    warn(r.id, "submission not stored (store code " + std::to_string(code) + "): " + err);
    if (code == kStoreUnavailable)
      return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable: the run was not stored; retry"};
    if (code == kStoreFull)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the run store is full: the run was not stored"};
    if (code == kStoreInvalidData)
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "the run store refuses a value of the submission (a NUL character in scenario.name?): not stored"};
    return {grpc::StatusCode::UNAVAILABLE, "the run store failed: the run was not stored; retry"};
  }
  if (existed) {
    if (r.scenario != bytes)
      return {grpc::StatusCode::ALREADY_EXISTS, "request_id \"" + request_id + "\" was already used with a different scenario (" +
                                                    "runs/" + r.id + ")"};
    *out = to_proto(r);
    return grpc::Status::OK;
  }
  queued_in_store(1);
  {
    std::lock_guard lk(mu_);
    if (static_cast<int>(queue_.size()) < std::max(1, opt_.workers)) queue_.emplace_back();  // a wake-up token
  }
  cv_.notify_one();
  *out = to_proto(r);
  info(r.id, "QUEUED (" + sc.name() + (request_id.empty() ? "" : ", request_id " + request_id) + ", replica " +
                 opt_.replica_id + ")");
  pub_.publish_update(detail::stored_update(r));
  submit_latency_.record(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_enter).count());
  return grpc::Status::OK;
}

grpc::Status RunManager::cancel_replica(const std::string& id, const std::string& name, v1::Run* out) {
  auto ended = [&] {
    const auto rr = store_.get(id);
    return rr && is_terminal(rr->state);
  };
  std::shared_ptr<Active> a;
  {
    std::lock_guard lk(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) a = it->second;
  }
  if (a) {  // running here: it stops within a step and stores CANCELLED
    a->cancel = true;
    a->wake();
    for (int i = 0; i < 500 && a->running; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return get(name, out);
  }
  if (store_.cancel_queued(id, now_ns())) {
    info(id, "CANCELLED while queued");
    if (auto rr = store_.get(id)) {
      pub_.publish_update(detail::stored_update(*rr));
      if (!rr->sweep_id.empty()) replica_sweep_check(rr->sweep_id);
    }
    return get(name, out);
  }
  if (store_.last_code() == kStoreUnavailable) return store_failure(name);
  // Running on another replica (or claimed a moment ago): its renewer sees the request.
  if (!store_.request_cancel(id)) {
    if (ended()) return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended"};
    warn(id, "the cancellation could not be stored (" + store_.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, name + ": the cancellation could not be stored; retry"};
  }
  info(id, "cancel requested of the replica running it");
  const auto until = std::chrono::steady_clock::now() + ms_of(opt_.lease_seconds / 3.0 + 2.0);
  while (!ended() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return get(name, out);
}

}  // namespace capture::server
