// The source of work of a replica: claims under leases, and their renewer (server/work/leased_claims.h).
#include "server/work/leased_claims.h"

#include <pthread.h>

#include <algorithm>
#include <set>

#include "server/log.h"

namespace capture::server {

namespace {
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

void LeasedClaims::start() {
  renewer_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "lease-renew");
    renew_loop();
  });
}

void LeasedClaims::join() {
  workers_done_ = true;
  renew_cv_.notify_all();  // the renewer sees stop_
  if (renewer_.joinable()) renewer_.join();
}

std::optional<Work> LeasedClaims::next() {
  const auto ttl = ms_of(opt_.lease_seconds);
  auto backoff = ms_of(opt_.poll_seconds);
  for (;;) {
    {
      std::lock_guard lk(mu_);
      if (stop_) return std::nullopt;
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
      // A submission here leaves a wake-up token: a worker wakes at once.
      cv_.wait_for(lk, backoff, [&] { return stop_ || tokens_ > 0; });
      if (tokens_ > 0) --tokens_;
      continue;
    }
    const RunRecord& rec = c->run;
    auto a = make_active(rec);
    a->lease = c->lease;
    a->running = true;
    if (rec.cancel_requested) a->cancel = true;  // asked of the replica that had it before
    {
      // One locked section: the drain either sees the run (and interrupts it) or this sees stop_.
      std::lock_guard lk(mu_);
      if (stop_) {  // draining: back to the queue for the other replicas
        store_.requeue(c->lease);
        return std::nullopt;
      }
      active_[a->id] = a;
    }
    if (c->lease.attempt > 1)
      info(a->id, "claimed by " + opt_.replica_id + ": attempt " + std::to_string(c->lease.attempt) + " (epoch " +
                      std::to_string(c->lease.epoch) + "), run again from the start");
    renew_cv_.notify_all();  // the renewer learns of the lease
    if (!a->sweep_id.empty()) changed_(a->sweep_id, a->id);
    return Work{a, std::move(c->run)};
  }
}

void LeasedClaims::ack(const std::shared_ptr<ActiveRun>& a) {
  {
    std::lock_guard lk(mu_);
    a->running = false;
    active_.erase(a->id);
  }
  if (!a->sweep_id.empty()) changed_(a->sweep_id, a->id);
}

void LeasedClaims::renew_loop() {
  const auto ttl = ms_of(opt_.lease_seconds);
  const auto every = ms_of(opt_.lease_seconds / 3.0);
  std::map<std::string, Lease> mine;  // the renewer's own copies (renew updates their expiry)
  for (;;) {
    std::vector<std::shared_ptr<ActiveRun>> held;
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
    std::unique_lock lk(renew_mu_);
    renew_cv_.wait_for(lk, every);
  }
}

std::int64_t LeasedClaims::queued_in_store(int extra) {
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

std::optional<grpc::Status> LeasedClaims::hold(int, const Refusal& refuse) {
  Backlog b;
  b.queued = queued_in_store(0);
  std::lock_guard lk(mu_);
  b.stopping = stop_;
  b.reserved_bytes = reserved_bytes();
  return refuse(b);
}

void LeasedClaims::release(int, const std::vector<std::shared_ptr<ActiveRun>>& stored) {
  if (stored.empty()) return;
  // A run submitted alone is counted at once (the next submissions see it
  // before the count is refreshed) and wakes one idle worker; a sweep's
  // samples wake every idle worker (the next refresh counts them). The
  // workers of every replica claim them from the store.
  const bool alone = stored.front()->sweep_id.empty();
  if (alone) queued_in_store(1);
  {
    std::lock_guard lk(mu_);
    const int workers = std::max(1, opt_.workers);
    if (alone && tokens_ < workers) ++tokens_;
    if (!alone) tokens_ = std::max(tokens_, workers);
  }
  if (alone) cv_.notify_one();
  else cv_.notify_all();
}

grpc::Status LeasedClaims::cancel(const std::string& id, const std::string& name) {
  auto ended = [&] {
    const auto rr = store_.get(id);
    return rr && is_terminal(rr->state);
  };
  if (auto a = find(id)) {  // running here: it stops within a step and stores CANCELLED
    a->cancel = true;
    a->wake();
    for (int i = 0; i < 500 && a->running; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return grpc::Status::OK;
  }
  if (store_.cancel_queued(id, now_ns())) {
    info(id, "CANCELLED while queued");
    if (auto rr = store_.get(id)) {
      fan_.publish(stored_update(*rr));
      if (!rr->sweep_id.empty()) changed_(rr->sweep_id, id);
    }
    return grpc::Status::OK;
  }
  if (store_.last_code() == kStoreUnavailable) return store_failure(store_, name);
  // Running on another replica (or claimed a moment ago): its renewer sees the request.
  if (!store_.request_cancel(id)) {
    if (ended()) return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended"};
    warn(id, "the cancellation could not be stored (" + store_.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, name + ": the cancellation could not be stored; retry"};
  }
  info(id, "cancel requested of the replica running it");
  const auto until = std::chrono::steady_clock::now() + ms_of(opt_.lease_seconds / 3.0 + 2.0);
  while (!ended() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return grpc::Status::OK;
}

grpc::Status LeasedClaims::cancel_samples(const std::string& sweep_id, const std::string& name,
                                          std::vector<std::string>& cancelled, int& running) {
  // The samples wherever they are: queued ones in the store, running ones
  // here by their flag, elsewhere through the store (their replica stops
  // them at its next renewal).
  std::vector<std::string> queued;
  for (const SweepSampleRecord& s : store_.sweep_samples(sweep_id)) {
    if (s.state == RunStateCode::kQueued) queued.push_back(s.run_id);
    if (s.state != RunStateCode::kRunning) continue;
    ++running;
    if (auto a = find(s.run_id)) {
      a->cancel = true;
      a->wake();
    } else {
      store_.request_cancel(s.run_id);
    }
  }
  // A sample claimed in this instant escapes the cancellation and runs to its end (docs/replicas.md).
  if (!queued.empty() && !store_.cancel_queued_many(queued, now_ns(), cancelled))
    return {grpc::StatusCode::UNAVAILABLE,
            name + ": the cancellation of its queued samples could not be stored (" + store_.last_error() + "); retry"};
  for (const auto& rid : cancelled)
    if (auto rr = store_.get(rid)) fan_.publish(stored_update(*rr));
  return grpc::Status::OK;
}

}  // namespace capture::server
