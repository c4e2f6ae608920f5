// The source of work of one server: the in-memory queue (server/work/local_queue.h).
#include "server/work/local_queue.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <thread>

#include "server/log.h"

namespace capture::server {

int LocalQueue::recover() {
  const auto unfinished = store_.unfinished();
  for (const RunRecord& r : unfinished) {
    if (!store_.requeue(r.id)) {
      error(r.id, "cannot re-queue after restart: " + store_.last_error());
      continue;
    }
    auto a = make_active(r);
    std::lock_guard lk(mu_);
    active_[r.id] = a;
    queue_.push_back(r.id);
    info(r.id, std::string("recovered after restart: was ") + to_string(r.state) + ", queued again from the start");
  }
  return static_cast<int>(unfinished.size());
}

std::optional<Work> LocalQueue::next() {
  std::unique_lock lk(mu_);
  for (;;) {
    cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
    if (stop_) return std::nullopt;
    const std::string id = queue_.front();
    queue_.pop_front();
    auto it = active_.find(id);
    if (it == active_.end()) continue;  // cancelled while queued
    it->second->running = true;
    return Work{it->second, std::nullopt};
  }
}

void LocalQueue::ack(const std::shared_ptr<ActiveRun>& a) {
  {
    std::lock_guard lk(mu_);
    a->running = false;
    if (a->retry && !stop_) {
      a->retry = false;
      queue_.push_back(a->id);
      cv_.notify_one();
    } else {
      active_.erase(a->id);
    }
  }
  if (!a->sweep_id.empty()) changed_(a->sweep_id, a->id);  // ended (or queued again)
}

std::optional<grpc::Status> LocalQueue::hold(int n, const Refusal& refuse) {
  std::lock_guard lk(mu_);
  Backlog b;
  b.stopping = stop_;
  b.queued = static_cast<std::int64_t>(queue_.size()) + inserting_;
  b.reserved_bytes = reserved_bytes();
  if (auto refused = refuse(b)) return refused;
  // Stores in flight hold a queue place, so the bound holds without holding
  // the lock across the commit.
  inserting_ += n;
  return std::nullopt;
}

void LocalQueue::release(int n, const std::vector<std::shared_ptr<ActiveRun>>& stored) {
  std::lock_guard lk(mu_);
  inserting_ -= n;
  // Queued even if a drain began meanwhile: they are stored QUEUED, so the
  // next start runs them if these workers do not.
  for (const auto& a : stored) {
    active_[a->id] = a;
    queue_.push_back(a->id);
  }
  if (stored.empty()) return;
  if (stored.front()->sweep_id.empty()) cv_.notify_one();  // one run submitted alone
  else cv_.notify_all();                                   // a sweep's samples
}

void LocalQueue::cancelled_while_queued(const std::shared_ptr<ActiveRun>& a) {
  v1::RunUpdate u;
  if (auto rr = store_.get(a->id)) {
    u = stored_update(*rr);
  } else {  // stored, but not readable back: the update says what was stored
    u.set_run_id(a->id);
    u.set_state(v1::Run::CANCELLED);
    u.mutable_event()->set_kind("cancelled");
  }
  fan_.update(a->watchers, u);
  {
    std::lock_guard lk(mu_);
    active_.erase(a->id);
  }
  if (!a->sweep_id.empty()) changed_(a->sweep_id, a->id);
}

grpc::Status LocalQueue::cancel(const std::string& id, const std::string& name) {
  auto ended = [&] {
    const auto rr = store_.get(id);
    return !rr || is_terminal(rr->state);
  };
  std::shared_ptr<ActiveRun> a;
  bool was_queued = false, already = false;
  // A run is stored QUEUED a moment before it is queued in memory (admission);
  // one that is in neither place has just ended.
  for (int i = 0; i < 100; ++i) {
    {
      std::lock_guard lk(mu_);
      auto it = active_.find(id);
      if (it != active_.end()) {
        a = it->second;
        already = a->cancel.exchange(true);
        a->wake();  // a running loop stops within its current step, pacing wait included
        if (!a->running && !already) {
          // Out of the queue at once, but still held until its final update is out.
          was_queued = true;
          queue_.erase(std::remove(queue_.begin(), queue_.end(), id), queue_.end());
        }
        break;
      }
    }
    if (ended()) return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended"};
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (!a) return {grpc::StatusCode::UNAVAILABLE, name + ": the run is not in the queue yet; retry"};
  if (was_queued && !store_.cancel_queued(id, now_ns())) {
    // Not stored as cancelled: keep the run where it was, and say so.
    const std::string why = store_.last_error();
    std::lock_guard lk(mu_);
    a->cancel = false;
    queue_.push_front(id);
    cv_.notify_one();
    return {grpc::StatusCode::UNAVAILABLE, name + ": the cancellation could not be stored (" + why + ")"};
  }
  if (was_queued) {
    info(id, "CANCELLED while queued");
    cancelled_while_queued(a);
    return grpc::Status::OK;
  }
  // Running, or being cancelled by another call: the loop stops within one
  // step, the other call stores it; wait briefly so the answer is final.
  for (int i = 0; i < 500 && (a->running || (already && !ended())); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  if (already && !a->running && !ended())
    return {grpc::StatusCode::UNAVAILABLE, name + ": a concurrent cancellation did not complete; retry"};
  info(id, already ? "cancel requested again" : "cancel requested while running");
  return grpc::Status::OK;
}

grpc::Status LocalQueue::cancel_samples(const std::string& sweep_id, const std::string& name,
                                        std::vector<std::string>& cancelled, int& running) {
  // Every sample at once, under the queue's lock: the queued ones leave the
  // queue (no worker starts them), the running ones stop within one step.
  std::vector<std::string> queued;
  std::vector<std::shared_ptr<ActiveRun>> queued_active;
  {
    std::lock_guard lk(mu_);
    for (auto& [rid, a] : active_) {
      if (a->sweep_id != sweep_id) continue;
      const bool already = a->cancel.exchange(true);
      a->wake();
      if (a->running) ++running;
      else if (!already) {
        queued.push_back(rid);
        queued_active.push_back(a);
      }
    }
    const std::set<std::string> gone(queued.begin(), queued.end());
    queue_.erase(std::remove_if(queue_.begin(), queue_.end(), [&](const std::string& q) { return gone.count(q) > 0; }),
                 queue_.end());
  }
  if (!queued.empty() && !store_.cancel_queued_many(queued, now_ns(), cancelled)) {
    const std::string why = store_.last_error();
    std::lock_guard lk(mu_);
    for (auto& a : queued_active) {
      a->cancel = false;
      queue_.push_back(a->id);
    }
    cv_.notify_all();
    return {grpc::StatusCode::UNAVAILABLE,
            name + ": the cancellation of its queued samples could not be stored (" + why + "); retry"};
  }
  const std::set<std::string> done(cancelled.begin(), cancelled.end());
  for (auto& a : queued_active) {
    if (!done.count(a->id)) {
      // Not QUEUED in the store (a retry in flight): a worker runs it, and it stops at its first step.
      std::lock_guard lk(mu_);
      queue_.push_back(a->id);
      cv_.notify_one();
      continue;
    }
    cancelled_while_queued(a);
  }
  return grpc::Status::OK;
}

}  // namespace capture::server
