#include "client/dashboard/http_guard.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <list>

namespace capture::dashboard {

namespace {

using Clock = std::chrono::steady_clock;

/// Set on the accept thread while a connection is turned away (the pool was full).
thread_local bool t_reject = false;
/// The stream of the request this thread serves: its head overflowed (-> 431).
thread_local bool t_head_too_large = false;

int ms_until(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return ms < 0 ? 0 : static_cast<int>(ms);
}

void ip_and_port(const sockaddr_storage& a, std::string& ip, int& port) {
  char b[INET6_ADDRSTRLEN] = "";
  if (a.ss_family == AF_INET6) {
    const auto& s = reinterpret_cast<const sockaddr_in6&>(a);
    inet_ntop(AF_INET6, &s.sin6_addr, b, sizeof b);
    port = ntohs(s.sin6_port);
  } else {
    const auto& s = reinterpret_cast<const sockaddr_in&>(a);
    inet_ntop(AF_INET, &s.sin_addr, b, sizeof b);
    port = ntohs(s.sin_port);
  }
  ip = b;
}

/// A socket whose reads stop at a byte budget and a deadline (one request per connection).
class BoundedStream final : public httplib::Stream {
 public:
  BoundedStream(int sock, const HttpLimits& l, HttpCounters& c)
      : sock_(sock), budget_(l.head_bytes), deadline_(Clock::now() + l.head_timeout), write_timeout_(l.write_timeout), c_(c) {}

  bool is_readable() const override { return budget_ > 0 && wait(POLLIN, ms_until(deadline_)); }
  bool is_writable() const override { return wait(POLLOUT, static_cast<int>(write_timeout_.count())); }
  ssize_t read(char* ptr, std::size_t size) override {
    if (budget_ == 0) {
      if (!t_head_too_large) c_.head_too_large++;
      t_head_too_large = true;
      return -1;
    }
    if (!wait(POLLIN, ms_until(deadline_))) {
      c_.head_timed_out++;
      return -1;
    }
    const ssize_t n = ::recv(sock_, ptr, std::min(size, budget_), 0);
    if (n > 0) budget_ -= static_cast<std::size_t>(n);
    return n;
  }
  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    return ::send(sock_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t n = sizeof a;
    if (getpeername(sock_, reinterpret_cast<sockaddr*>(&a), &n) == 0) ip_and_port(a, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t n = sizeof a;
    if (getsockname(sock_, reinterpret_cast<sockaddr*>(&a), &n) == 0) ip_and_port(a, ip, port);
  }
  socket_t socket() const override { return sock_; }

 private:
  bool wait(short events, int timeout_ms) const {
    pollfd p{sock_, events, 0};
    int r;
    while ((r = ::poll(&p, 1, timeout_ms)) < 0 && errno == EINTR) {
    }
    return r > 0 && (p.revents & (events | POLLHUP | POLLERR));
  }
  int sock_;
  std::size_t budget_;
  Clock::time_point deadline_;
  std::chrono::milliseconds write_timeout_;
  HttpCounters& c_;
};

/// Close without a reset: stop sending, read what the peer still sends (bounded), then close.
void lingering_close(int sock, int timeout_ms) {
  ::shutdown(sock, SHUT_WR);
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  char buf[4096];
  for (int i = 0; i < 64; ++i) {
    pollfd p{sock, POLLIN, 0};
    if (::poll(&p, 1, ms_until(end)) <= 0 || ::recv(sock, buf, sizeof buf, 0) <= 0) break;
  }
  ::close(sock);
}

/// A fixed set of threads; a task that finds no idle thread is turned away, never queued.
class BoundedPool final : public httplib::TaskQueue {
 public:
  explicit BoundedPool(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) threads_.emplace_back([this] { work(); });
  }
  ~BoundedPool() override { shutdown(); }
  void enqueue(std::function<void()> fn) override {
    {
      std::lock_guard lk(mu_);
      if (!stop_ && busy_ < threads_.size()) {
        ++busy_;
        jobs_.push_back(std::move(fn));
        cv_.notify_one();
        return;
      }
    }
    t_reject = true;  // GuardedServer answers 503 and hands the socket to its rejecter
    fn();
    t_reject = false;
  }
  void shutdown() override {
    {
      std::lock_guard lk(mu_);
      if (stop_) return;
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> fn;
      {
        std::unique_lock lk(mu_);
        cv_.wait(lk, [&] { return stop_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        fn = std::move(jobs_.front());
        jobs_.pop_front();
      }
      fn();
      std::lock_guard lk(mu_);
      --busy_;
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::list<std::function<void()>> jobs_;
  std::size_t busy_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

constexpr std::size_t kMaxRejecting = 256;  ///< sockets being turned away at once; past it closed at once

}  // namespace

GuardedServer::GuardedServer(const HttpLimits& limits) : limits_(limits) {
  new_task_queue = [this] { return new BoundedPool(limits_.connections); };
  set_keep_alive_max_count(1);
  set_payload_max_length(limits_.head_bytes);
  set_read_timeout(std::chrono::duration_cast<std::chrono::seconds>(limits_.head_timeout).count() + 1);
  set_error_handler(HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
    if (!t_head_too_large) return HandlerResponse::Unhandled;
    res.status = 431;
    res.set_content("request head too large\n", "text/plain");
    return HandlerResponse::Handled;
  }));
  set_security_headers({});
  rejecter_ = std::thread([this] { reject_loop(); });
}

GuardedServer::~GuardedServer() {
  {
    std::lock_guard lk(reject_mu_);
    stopping_ = true;
  }
  reject_cv_.notify_all();
  rejecter_.join();
}

void GuardedServer::set_security_headers(httplib::Headers h) {
  std::string extra;
  for (const auto& [k, v] : h) extra += k + ": " + v + "\r\n";
  const std::string body = "busy: too many connections\n";
  busy_response_ = "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: " +
                   std::to_string(body.size()) + "\r\nRetry-After: 1\r\nConnection: close\r\n" + extra + "\r\n" + body;
  set_default_headers(std::move(h));
}

int GuardedServer::bind(const std::string& host, int port) {
  if (port == 0) port = bind_to_any_port(host);
  else if (!bind_to_port(host, port)) port = -1;
  if (port > 0 && ::listen(svr_sock_, SOMAXCONN) != 0) port = -1;
  return port;
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (t_reject) {
    counters_.rejected_busy++;
    ::send(sock, busy_response_.data(), busy_response_.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    ::shutdown(sock, SHUT_WR);
    std::lock_guard lk(reject_mu_);
    if (to_reject_.size() >= kMaxRejecting) {
      ::close(sock);
      return false;
    }
    to_reject_.push_back(sock);
    reject_cv_.notify_one();
    return false;
  }
  t_head_too_large = false;
  BoundedStream strm(sock, limits_, counters_);
  bool closed = false;
  const bool ok = process_request(strm, /*close_connection=*/true, closed, nullptr);
  t_head_too_large = false;
  lingering_close(sock, 200);
  return ok;
}

/// Sockets turned away: their 503 is sent; read until the peer closes (at most 1 s), then close.
void GuardedServer::reject_loop() {
  struct Pending {
    int sock;
    Clock::time_point until;
  };
  std::vector<Pending> pending;
  for (;;) {
    {
      std::unique_lock lk(reject_mu_);
      if (pending.empty()) reject_cv_.wait(lk, [&] { return stopping_ || !to_reject_.empty(); });
      for (int s : to_reject_) pending.push_back({s, Clock::now() + std::chrono::seconds(1)});
      to_reject_.clear();
      if (stopping_) {
        for (auto& p : pending) ::close(p.sock);
        return;
      }
    }
    std::vector<pollfd> fds;
    for (auto& p : pending) fds.push_back({p.sock, POLLIN, 0});
    ::poll(fds.data(), fds.size(), 50);
    char buf[4096];
    std::vector<Pending> keep;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      bool done = Clock::now() > pending[i].until;
      if (!done && (fds[i].revents & (POLLIN | POLLHUP | POLLERR)))
        done = ::recv(pending[i].sock, buf, sizeof buf, MSG_DONTWAIT) <= 0;
      if (done) ::close(pending[i].sock);
      else keep.push_back(pending[i]);
    }
    pending.swap(keep);
  }
}

}  // namespace capture::dashboard
