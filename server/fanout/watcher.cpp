// WatchRun subscribers: one subscriber's queue, and one run's subscribers (server/fanout/watcher.h).
#include "server/fanout/watcher.h"

#include "server/convert.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace capture::server {

int stride_for(double rate, double dt) {
  if (rate <= 0) return 1;
  return std::max(1, static_cast<int>(std::lround(1.0 / (rate * dt))));
}

// ---------------------------------------------------------------- Watcher

bool Watcher::pop(v1::WatchRunResponse& out, std::chrono::milliseconds timeout) {
  Entry e;
  {
    std::unique_lock lk(mu_);
    if (!cv_.wait_for(lk, timeout, [&] { return !q_.empty(); })) return false;
    e = std::move(q_.front());
    q_.pop_front();
    bytes_ -= e.bytes;
  }
  // The copy into the message is made outside the lock: the run loop never waits for it.
  if (e.sample) *out.mutable_sample() = *e.sample;
  else *out.mutable_update() = *e.update;
  return true;
}

void Watcher::push_sample(const std::shared_ptr<const v1::StateSample>& s, std::size_t bytes, long step) {
  if (!wants(step)) return;
  std::unique_lock lk(mu_, std::try_to_lock);
  if (!lk.owns_lock() || q_.size() >= kMaxQueued || bytes_ + bytes > max_bytes_) {
    dropped_samples_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  q_.push_back({s, nullptr, bytes});
  bytes_ += bytes;
  lk.unlock();
  cv_.notify_one();
}

void Watcher::shed_for_update() {
  // The oldest samples first, then the oldest updates; the newest entry stays.
  for (bool samples : {true, false}) {
    for (auto it = q_.begin(); (q_.size() > kMaxQueued || bytes_ > max_bytes_) && it != q_.end() && std::next(it) != q_.end();) {
      if ((it->sample != nullptr) != samples) {
        ++it;
        continue;
      }
      bytes_ -= it->bytes;
      (samples ? dropped_samples_ : dropped_updates_).fetch_add(1, std::memory_order_relaxed);
      it = q_.erase(it);
    }
  }
}

void Watcher::push_update(const v1::RunUpdate& u) {
  auto p = std::make_shared<const v1::RunUpdate>(u);
  const std::size_t bytes = p->ByteSizeLong() + sizeof(Entry);
  {
    std::lock_guard lk(mu_);
    q_.push_back({nullptr, std::move(p), bytes});
    bytes_ += bytes;
    shed_for_update();
  }
  cv_.notify_one();
}

// ---------------------------------------------------------------- RunWatchers

bool RunWatchers::add(const std::shared_ptr<Watcher>& w, double rate, const std::string& run_id, bool running) {
  std::lock_guard lk(mu_);
  if (closed_) return false;
  list_.emplace_back(w, rate);
  ++version_;
  if (last_.run_id().empty()) {
    v1::RunUpdate u;
    u.set_run_id(run_id);
    u.set_state(running ? v1::Run::RUNNING : v1::Run::QUEUED);
    u.mutable_event()->set_kind(running ? "running" : "queued");
    w->push_update(u);
  } else {
    w->push_update(last_);
  }
  return true;
}

void RunWatchers::remove(const std::shared_ptr<Watcher>& w) {
  std::lock_guard lk(mu_);
  list_.erase(std::remove_if(list_.begin(), list_.end(), [&](const auto& p) { return p.first == w; }), list_.end());
  ++version_;
}

void RunWatchers::broadcast(const v1::RunUpdate& u) {
  std::lock_guard lk(mu_);
  last_ = u;
  for (auto& [w, rate] : list_) w->push_update(u);
}

std::vector<std::shared_ptr<Watcher>> RunWatchers::close() {
  std::lock_guard lk(mu_);
  closed_ = true;
  std::vector<std::shared_ptr<Watcher>> left;
  if (is_terminal(last_.state())) return left;
  for (auto& [w, rate] : list_) left.push_back(w);
  list_.clear();
  ++version_;
  return left;
}

void RunWatchers::refresh(std::vector<std::shared_ptr<Watcher>>& copy, long& seen) {
  if (version_.load() == seen) return;
  std::unique_lock lk(mu_, std::try_to_lock);
  if (!lk.owns_lock()) return;
  copy.clear();
  for (auto& [w, rate] : list_) copy.push_back(w);
  seen = version_.load();
}

}  // namespace capture::server
