// Caps on the server-streaming calls (WatchRun, GetRunResult): each open
// stream holds a gRPC thread and a bounded buffer for as long as its client
// keeps it open, read or not. Past a cap: RESOURCE_EXHAUSTED, naming it.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <map>
#include <mutex>
#include <string>

namespace capture::server {

struct StreamLimits {
  int max_streams = 64;            ///< open at once on the server (--max-streams)
  int max_streams_per_token = 16;  ///< open at once per token identity (--max-streams-per-token)
};

class StreamLimiter {
 public:
  explicit StreamLimiter(StreamLimits l) : l_(l) {}

  /// One open stream; released when it goes out of scope.
  class Slot {
   public:
    Slot() = default;
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    ~Slot() {
      if (owner_) owner_->release(who_);
    }

   private:
    friend class StreamLimiter;
    StreamLimiter* owner_ = nullptr;
    std::string who_;
  };

  /// Takes a slot for `who` (a token's identity name), or RESOURCE_EXHAUSTED.
  grpc::Status acquire(const std::string& who, Slot& slot) {
    std::lock_guard lk(mu_);
    int& mine = per_[who];
    std::string why;
    if (open_ >= l_.max_streams)
      why = std::to_string(open_) + " WatchRun/GetRunResult streams are open, the server's limit (--max-streams " +
            std::to_string(l_.max_streams) + ")";
    else if (mine >= l_.max_streams_per_token)
      why = "token \"" + who + "\" has " + std::to_string(mine) +
            " WatchRun/GetRunResult streams open, the limit per token (--max-streams-per-token " +
            std::to_string(l_.max_streams_per_token) + ")";
    if (!why.empty()) {
      if (mine == 0) per_.erase(who);
      rejected_.fetch_add(1);
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, why + "; close a stream or retry later"};
    }
    ++mine;
    open_.fetch_add(1);
    slot.owner_ = this;
    slot.who_ = who;
    return grpc::Status::OK;
  }
  int open() const { return open_.load(); }
  long rejected() const { return rejected_.load(); }

 private:
  void release(const std::string& who) {
    std::lock_guard lk(mu_);
    auto it = per_.find(who);
    if (it != per_.end() && --it->second <= 0) per_.erase(it);
    open_.fetch_sub(1);
  }
  StreamLimits l_;
  std::mutex mu_;
  std::map<std::string, int> per_;  ///< open streams per identity (mu_)
  std::atomic<int> open_{0};
  std::atomic<long> rejected_{0};
};

}  // namespace capture::server
