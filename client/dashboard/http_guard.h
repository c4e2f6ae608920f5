// cpp-httplib (Debian's 0.11) with bounds it lacks: a fixed pool of
// connection threads that never queues (past it, 503 at once, answered off
// the pool), one request per connection, and per connection a byte budget
// and a deadline for the request head (past them 431 / closed), so neither
// idle nor slow nor huge requests can hold the dashboard.
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace capture::dashboard {

struct HttpLimits {
  std::size_t connections = 64;                     ///< served at once; past it 503 (never queued)
  std::size_t head_bytes = 16 * 1024;               ///< request line + headers; past it 431
  std::chrono::milliseconds head_timeout{5000};     ///< whole request head, from accept; past it closed
  std::chrono::milliseconds write_timeout{5000};    ///< one write to a page that does not read; past it closed
};

/// Counters, for tests and logs.
struct HttpCounters {
  std::atomic<long> rejected_busy{0};      ///< 503: all connection threads busy
  std::atomic<long> head_too_large{0};     ///< 431
  std::atomic<long> head_timed_out{0};     ///< closed: head not complete in time
};

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const HttpLimits& limits);
  ~GuardedServer() override;
  const HttpCounters& counters() const { return counters_; }
  /// Headers on every answer, including the 503s given off the pool.
  void set_security_headers(httplib::Headers h);
  /// Binds (port 0: any) with a listen backlog of SOMAXCONN (httplib's is 5: a burst of
  /// connections past it waits a SYN retransmission, ~1 s). The bound port, or -1.
  int bind(const std::string& host, int port);

 private:
  bool process_and_close_socket(socket_t sock) override;
  void reject_loop();

  HttpLimits limits_;
  HttpCounters counters_;
  std::string busy_response_;
  std::mutex reject_mu_;
  std::condition_variable reject_cv_;
  std::deque<int> to_reject_;
  bool stopping_ = false;
  std::thread rejecter_;
};

}  // namespace capture::dashboard
