// Access control: bearer tokens with roles, TLS and mTLS, and the refusal to
// serve plaintext beyond loopback.
#include <gtest/gtest.h>
#include <poll.h>

#include <netdb.h>
#include <sys/socket.h>

#include <fstream>
#include <random>
#include <sstream>

#include "scenario/scenario_io.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

// Last: httplib pulls in <resolv.h>, whose macros collide with Eigen names.
#include <httplib.h>

namespace capture {
namespace {

const char* kViewer = "viewer-token-0123456789";
const char* kOperator = "operator-token-0123456789";
const char* kOperator2 = "operator2-token-0123456789";
const char* kAdmin = "admin-token-0123456789";

std::string write_tokens(const std::string& dir) {
  const std::string path = dir + "/tokens";
  std::ofstream(path) << "# token role name\n"
                      << kViewer << " viewer vera\n"
                      << kOperator << " operator otto\n"
                      << kOperator2 << " operator olga\n"
                      << kAdmin << " admin ada\n";
  return path;
}

v1::Scenario paced() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_parametric_lse.json", text, err));
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe));
  sc.mutable_sim()->set_realtime_factor(0.5);  // still running when cancelled
  return sc;
}

std::unique_ptr<grpc::ClientContext> as(const char* token) {
  auto c = test::deadline_ctx();
  if (token) c->AddMetadata("authorization", std::string("Bearer ") + token);
  return c;
}

grpc::StatusCode submit_as(test::ServerProcess& s, const char* token, v1::Run* run) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = paced();
  auto ctx = as(token);
  return s.stub().SubmitScenario(ctx.get(), req, run).error_code();
}

grpc::StatusCode cancel_as(test::ServerProcess& s, const char* token, const std::string& name) {
  v1::CancelRunRequest req;
  req.set_name(name);
  v1::Run r;
  auto ctx = as(token);
  return s.stub().CancelRun(ctx.get(), req, &r).error_code();
}

grpc::StatusCode list_as(test::ServerProcess& s, const char* token) {
  v1::ListRunsRequest req;
  v1::ListRunsResponse resp;
  auto ctx = as(token);
  return s.stub().ListRuns(ctx.get(), req, &resp).error_code();
}

TEST(Security, EachRoleMayDoWhatItShouldAndNoMore) {
  const std::string dir = test::temp_dir("roles");
  test::ServerProcess srv(dir + "/data", -1, {"--tokens", write_tokens(dir)});
  ASSERT_TRUE(srv.start());
  using C = grpc::StatusCode;
  // Missing or wrong credentials.
  EXPECT_EQ(list_as(srv, nullptr), C::UNAUTHENTICATED);
  EXPECT_EQ(list_as(srv, "not-a-token-at-all-xx"), C::UNAUTHENTICATED);
  v1::Run r;
  EXPECT_EQ(submit_as(srv, nullptr, &r), C::UNAUTHENTICATED);
  // viewer: reads only.
  EXPECT_EQ(list_as(srv, kViewer), C::OK);
  EXPECT_EQ(submit_as(srv, kViewer, &r), C::PERMISSION_DENIED);
  // operator: submits and cancels its own runs, not another's.
  v1::Run otto, olga;
  ASSERT_EQ(submit_as(srv, kOperator, &otto), C::OK);
  ASSERT_EQ(submit_as(srv, kOperator2, &olga), C::OK);
  v1::GetRunRequest g;
  g.set_name(otto.name());
  auto gc = as(kViewer);
  EXPECT_EQ(srv.stub().GetRun(gc.get(), g, &r).error_code(), C::OK);
  EXPECT_EQ(cancel_as(srv, kViewer, otto.name()), C::PERMISSION_DENIED);
  EXPECT_EQ(cancel_as(srv, kOperator, olga.name()), C::PERMISSION_DENIED);
  EXPECT_EQ(cancel_as(srv, kOperator, otto.name()), C::OK);
  // admin: anyone's.
  EXPECT_EQ(cancel_as(srv, kAdmin, olga.name()), C::OK);
  // Streams check too.
  v1::WatchRunRequest w;
  w.set_name(otto.name());
  auto wc = as(nullptr);
  auto reader = srv.stub().WatchRun(wc.get(), w);
  v1::WatchRunResponse m;
  while (reader->Read(&m)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), C::UNAUTHENTICATED);
  v1::GetRunResultRequest rr;
  rr.set_name(otto.name());
  auto rc = as(kViewer);
  auto rreader = srv.stub().GetRunResult(rc.get(), rr);
  v1::GetRunResultResponse rm;
  while (rreader->Read(&rm)) {
  }
  EXPECT_EQ(rreader->Finish().error_code(), C::OK);
}

std::string pem(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string make_pki(const std::string& dir) {
  const std::string pki = dir + "/pki";
  EXPECT_EQ(std::system((std::string(CAPTURE_SOURCE_DIR) + "/scripts/make-test-pki.sh " + pki + " >/dev/null").c_str()), 0);
  return pki;
}

/// A server on TLS (port 0 -> port file); a client needs the CA, and with
/// --tls-client-ca also its own certificate.
TEST(Security, TlsAndMutualTls) {
  const std::string dir = test::temp_dir("tls");
  const std::string pki = make_pki(dir);
  for (bool mtls : {false, true}) {
    SCOPED_TRACE(mtls ? "mTLS" : "TLS");
    std::vector<std::string> flags = {"--tls-cert", pki + "/server.pem", "--tls-key", pki + "/server.key"};
    if (mtls) flags.insert(flags.end(), {"--tls-client-ca", pki + "/ca.pem"});
    test::ServerProcess srv(dir + (mtls ? "/m" : "/t"), -1, flags);
    ASSERT_TRUE(srv.start(/*plaintext=*/false));
    const std::string addr = "localhost:" + srv.address().substr(srv.address().rfind(':') + 1);
    auto call = [&](std::shared_ptr<grpc::ChannelCredentials> creds) {
      auto ch = grpc::CreateChannel(addr, creds);
      auto stub = v1::CaptureService::NewStub(ch);
      v1::ListRunsRequest req;
      v1::ListRunsResponse resp;
      auto ctx = test::deadline_ctx(3);
      return stub->ListRuns(ctx.get(), req, &resp).error_code();
    };
    grpc::SslCredentialsOptions ca_only;
    ca_only.pem_root_certs = pem(pki + "/ca.pem");
    grpc::SslCredentialsOptions with_cert = ca_only;
    with_cert.pem_cert_chain = pem(pki + "/client.pem");
    with_cert.pem_private_key = pem(pki + "/client.key");
    EXPECT_NE(call(grpc::InsecureChannelCredentials()), grpc::StatusCode::OK);  // plaintext refused
    EXPECT_EQ(call(grpc::SslCredentials(with_cert)), grpc::StatusCode::OK);
    EXPECT_EQ(call(grpc::SslCredentials(ca_only)) == grpc::StatusCode::OK, !mtls);  // mTLS needs a client cert
  }
}

TEST(Security, RefusesPlaintextBeyondLoopbackUnlessInsecure) {
  std::vector<std::string> args = {CAPTURE_SERVER_BIN, "--listen", "0.0.0.0:0", "--data-dir", test::temp_dir("open"),
                                   "--dds-domain", "-1"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string err_file = test::temp_dir("open_err") + "/stderr";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(pem(err_file).find("refusing plaintext gRPC on non-loopback address"), std::string::npos) << pem(err_file);
}

TEST(Security, DashboardNeedsAViewerTokenWhenTokensAreGiven) {
  const std::string dir = test::temp_dir("dash");
  const std::string tokens = write_tokens(dir);
  std::vector<std::string> args = {CAPTURE_DASHBOARD_BIN, "--listen", "127.0.0.1:0", "--port-file", dir + "/port",
                                   "--dds-domain", "99", "--server", "", "--tokens", tokens};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  std::string addr;
  for (int i = 0; i < 500 && addr.empty(); ++i) {
    std::ifstream(dir + "/port") >> addr;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_FALSE(addr.empty());
  httplib::Client http("http://" + addr);
  auto no = http.Get("/api/runs");
  ASSERT_TRUE(no);
  EXPECT_EQ(no->status, 401);
  auto bad = http.Get("/api/runs?token=not-a-token-at-all");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 401);
  auto ok = http.Get(std::string("/api/runs?token=") + kViewer);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  httplib::Headers h = {{"Authorization", std::string("Bearer ") + kViewer}};
  auto page = http.Get("/", h);
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  // Beyond loopback without tokens: refused.
  std::vector<std::string> open_args = {CAPTURE_DASHBOARD_BIN, "--listen", "0.0.0.0:0", "--dds-domain", "99", "--server", ""};
  std::vector<char*> oargv;
  for (auto& a : open_args) oargv.push_back(a.data());
  oargv.push_back(nullptr);
  ASSERT_EQ(posix_spawn(&pid, oargv[0], nullptr, nullptr, oargv.data(), environ), 0);
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2);
}

/// A capture-dashboard process on loopback (DDS domain 99, nothing published there).
class DashboardProcess {
 public:
  explicit DashboardProcess(const std::string& dir, std::vector<std::string> extra, std::string listen = "127.0.0.1:0")
      : dir_(dir) {
    std::vector<std::string> args = {CAPTURE_DASHBOARD_BIN, "--listen", listen, "--port-file", dir + "/port",
                                     "--dds-domain", "99"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::filesystem::remove(dir + "/port");
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, (dir + "/stderr").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    for (int i = 0; i < 500 && pid_ > 0 && addr_.empty(); ++i) {
      std::ifstream(dir + "/port") >> addr_;
      if (addr_.empty() && waitpid(pid_, &status_, WNOHANG) == pid_) pid_ = -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ~DashboardProcess() { stop(); }
  /// Waits for the exit; its status.
  int stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, &status_, 0);
      pid_ = -1;
    }
    return status_;
  }
  /// The exit code of a dashboard that refused to start (-1 if it is running).
  int exit_code() {
    if (pid_ > 0) return -1;
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
  }
  const std::string& address() const { return addr_; }
  std::string host() const { return addr_.substr(0, addr_.rfind(':')); }
  int port() const { return std::atoi(addr_.c_str() + addr_.rfind(':') + 1); }
  std::string stderr_text() const { return pem(dir_ + "/stderr"); }

 private:
  std::string dir_, addr_;
  pid_t pid_ = -1;
  int status_ = 0;
};

/// A raw TCP connection to the dashboard (reads time out after 10 s: the test stays bounded).
int raw_connect(const DashboardProcess& d) {
  std::string host = d.host();
  if (host.front() == '[') host = host.substr(1, host.size() - 2);
  addrinfo* ai = nullptr;
  if (getaddrinfo(host.c_str(), std::to_string(d.port()).c_str(), nullptr, &ai) != 0) return -1;
  const int s = socket(ai->ai_family, SOCK_STREAM, 0);
  const bool ok = connect(s, ai->ai_addr, ai->ai_addrlen) == 0;
  freeaddrinfo(ai);
  if (!ok) {
    close(s);
    return -1;
  }
  timeval tv{10, 0};
  setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return s;
}

void send_all(int s, const std::string& text) {
  for (std::size_t off = 0; off < text.size();) {
    const ssize_t n = send(s, text.data() + off, text.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;  // the dashboard may close early: the answer tells
    off += static_cast<std::size_t>(n);
  }
}

/// Reads until the response head is complete (`head_only`) or the peer closes; "" + "TIMEOUT" if neither in 10 s.
std::string read_response(int s, bool head_only, bool* closed = nullptr) {
  std::string got;
  char buf[4096];
  if (closed) *closed = false;
  for (;;) {
    if (head_only && got.find("\r\n\r\n") != std::string::npos) return got;
    const ssize_t n = recv(s, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno == ECONNRESET)) {
      if (closed) *closed = true;
      return got;
    }
    if (n < 0) return got + "TIMEOUT";
    got.append(buf, static_cast<std::size_t>(n));
  }
}

int status_of(const std::string& response) {
  return response.rfind("HTTP/1.1 ", 0) == 0 ? std::atoi(response.c_str() + 9) : -1;
}

/// One GET on a fresh connection: the response head (or all of it, `whole`).
std::string get_response(const DashboardProcess& d, const std::string& path, const std::string& extra_headers = "",
                         bool whole = false, const std::string& host = "") {
  const int s = raw_connect(d);
  send_all(s, "GET " + path + " HTTP/1.1\r\nHost: " + (host.empty() ? d.address() : host) + "\r\n" + extra_headers + "\r\n");
  const std::string r = read_response(s, !whole);
  close(s);
  return r;
}

/// Its status (-1: no answer).
int get_status(const DashboardProcess& d, const std::string& path, const std::string& extra_headers = "",
               const std::string& host = "") {
  return status_of(get_response(d, path, extra_headers, false, host));
}

/// The value of header `name` in a response head ("" if absent).
std::string header_value(const std::string& head, const std::string& name) {
  const auto at = head.find("\r\n" + name + ": ");
  if (at == std::string::npos) return "";
  const auto from = at + 4 + name.size();
  return head.substr(from, head.find("\r\n", from) - from);
}

/// Idle, slow and huge requests and too many live pages cannot take the dashboard:
/// eight idle /events or eight slow-header clients made /healthz time out, and 164 MB
/// of header lines were accepted.
TEST(Security, DashboardBoundsConnectionsHeadsAndLivePages) {
  const std::string dir = test::temp_dir("dash_bounds");
  DashboardProcess d(dir, {"--server", "", "--max-connections", "16", "--max-streams", "8", "--head-timeout", "2"});
  ASSERT_FALSE(d.address().empty()) << d.stderr_text();
  const std::string get_events = "GET /events HTTP/1.1\r\nHost: " + d.address() + "\r\n\r\n";
  std::vector<int> pages;
  for (int i = 0; i < 8; ++i) {
    pages.push_back(raw_connect(d));
    send_all(pages.back(), get_events);
    EXPECT_EQ(status_of(read_response(pages.back(), true)), 200) << "page " << i;
  }
  EXPECT_EQ(get_status(d, "/events"), 503);  // past --max-streams
  std::vector<int> slow;
  for (int i = 0; i < 4; ++i) {
    slow.push_back(raw_connect(d));
    send_all(slow.back(), "GET /healthz HTTP/1.1\r\nHost: " + d.address() + "\r\nX-Slow: a");
  }
  EXPECT_EQ(get_status(d, "/healthz"), 200);  // live pages and slow clients leave threads for the rest
  // A huge head: 431 and closed, after at most 16 KiB read.
  {
    const int s = raw_connect(d);
    std::string head = "GET /api/runs HTTP/1.1\r\nHost: " + d.address() + "\r\n";
    for (int i = 0; i < 600; ++i) head += "X-Pad-" + std::to_string(i) + ": " + std::string(100, 'p') + "\r\n";
    send_all(s, head + "\r\n");
    bool closed = false;
    const std::string r = read_response(s, false, &closed);
    EXPECT_EQ(status_of(r), 431) << r.substr(0, 200);
    EXPECT_TRUE(closed);
    close(s);
  }
  // Slow heads are cut at --head-timeout (400, closed), however slowly they trickle.
  for (int s : slow) {
    bool closed = false;
    const std::string r = read_response(s, false, &closed);
    EXPECT_EQ(status_of(r), 400) << r.substr(0, 200);
    EXPECT_TRUE(closed) << r.substr(0, 200);
    close(s);
  }
  // Every connection thread busy (8 live pages + 8 idle connections): the next one gets 503 at once,
  // never a queue; once the idle ones are cut, /healthz answers again.
  std::vector<int> idle;
  // The slow clients' threads are freed once each has seen its peer close, which can come after the
  // idle connections below arrive: a connection refused then (503 at once, closed) holds no thread and
  // would leave one free for the probe (seen under load). So each idle connection is kept only once it
  // has not been answered within 50 ms (all 8 stay well inside the 2 s head timeout).
  for (int i = 0; i < 8; ++i)
    for (int attempt = 0; attempt < 50; ++attempt) {
      const int s = raw_connect(d);
      pollfd p{s, POLLIN, 0};
      if (poll(&p, 1, 50) == 0) {
        idle.push_back(s);
        break;
      }
      close(s);  // refused: a slow client's thread is not free yet
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  ASSERT_EQ(idle.size(), 8u);
  EXPECT_EQ(get_status(d, "/healthz"), 503);
  for (int s : idle) {
    bool closed = false;
    read_response(s, false, &closed);
    EXPECT_TRUE(closed);
    close(s);
  }
  int healthz = 0;  // their threads are free once each has seen its peer close
  for (int i = 0; i < 200 && healthz != 200; ++i) {
    healthz = get_status(d, "/healthz");
    if (healthz != 200) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(healthz, 200);
  for (int s : pages) close(s);
}

/// The Host header must name the dashboard (DNS rebinding); `?token=` sets an HttpOnly,
/// SameSite=Strict cookie that the page's own requests carry (app.js answered 401 before);
/// every answer carries the Content-Security-Policy; only runs the server knows enter the table.
TEST(Security, DashboardHostCookieCspAndRunTable) {
  const std::string dir = test::temp_dir("dash_host");
  test::ServerProcess srv(dir + "/data", -1);
  ASSERT_TRUE(srv.start());
  DashboardProcess d(dir, {"--server", srv.address(), "--tokens", write_tokens(dir)});
  ASSERT_FALSE(d.address().empty()) << d.stderr_text();
  const std::string bearer = std::string("Authorization: Bearer ") + kViewer + "\r\n";
  // Host.
  {
    const int s = raw_connect(d);
    send_all(s, "GET /api/runs HTTP/1.1\r\nHost: rebound.example:" + std::to_string(d.port()) + "\r\n" + bearer + "\r\n");
    EXPECT_EQ(status_of(read_response(s, true)), 421);
    close(s);
  }
  EXPECT_EQ(get_status(d, "/api/runs", bearer, "localhost:" + std::to_string(d.port())), 200);
  // Cookie.
  const std::string page = get_response(d, std::string("/?token=") + kViewer);
  EXPECT_EQ(status_of(page), 200);
  const std::string cookie = header_value(page, "Set-Cookie");
  // The cookie names a session of this dashboard, never the bearer token (cookies are not
  // separated by port: another local service would receive it, and the token works on the server).
  EXPECT_EQ(cookie.rfind("capture_session=", 0), 0u) << cookie;
  EXPECT_EQ(cookie.find(kViewer), std::string::npos) << cookie;
  EXPECT_EQ(cookie.find(';'), std::string("capture_session=").size() + 64) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("Path=/"), std::string::npos) << cookie;
  EXPECT_NE(header_value(page, "Content-Security-Policy").find("script-src 'self'"), std::string::npos) << page;
  EXPECT_EQ(header_value(page, "X-Content-Type-Options"), "nosniff");
  const std::string js = get_response(d, "/app.js");
  EXPECT_EQ(status_of(js), 401);
  EXPECT_NE(header_value(js, "Content-Security-Policy").find("object-src 'none'"), std::string::npos) << js;
  const std::string with_cookie = "Cookie: other=1; " + cookie.substr(0, cookie.find(';')) + "\r\n";
  EXPECT_EQ(get_status(d, "/app.js", with_cookie), 200);
  EXPECT_EQ(get_status(d, "/events?x=1", "Cookie: capture_session=not-a-session-at-all\r\n"), 401);
  EXPECT_EQ(get_status(d, "/events?x=1", std::string("Cookie: capture_session=") + kViewer + "\r\n"), 401);  // a token is no session
  // The run table: a run the server knows enters it; made-up ids never do (20,000 used to make 20,002 entries).
  v1::Run run;
  ASSERT_EQ(submit_as(srv, nullptr, &run), grpc::StatusCode::OK);
  const std::string id = run.name().substr(5);
  EXPECT_EQ(get_status(d, "/api/runs/" + id, bearer), 200);
  std::mt19937 rng(12);
  int found = 0;
  for (int i = 0; i < 40; ++i) {
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(rng()) << 32 | rng());
    const int st = get_status(d, std::string("/api/runs/") + hex, bearer);
    found += st == 200;
    EXPECT_TRUE(st == 404 || st == 429) << st;
  }
  EXPECT_EQ(found, 0);
  const std::string list = get_response(d, "/api/runs", bearer, /*whole=*/true);
  const std::string body = list.substr(list.find("\r\n\r\n"));
  EXPECT_EQ(std::count(body.begin(), body.end(), '{'), 1) << body;
  EXPECT_NE(body.find(id), std::string::npos) << body;
}

/// One address parser for every listen flag: `--listen 127.0.0.1` bound port 443 on the
/// server and 127 on the dashboard; the dashboard refused `[::1]:0` as not loopback.
TEST(Security, ListenAddressesNeedAPortAndIpv6LoopbackIsLoopback) {
  const std::string dir = test::temp_dir("listen");
  for (const char* flag : {"--listen", "--health-listen"}) {
    // Before, it started (on port 443): bounded wait, then killed.
    const test::Ran r =
        test::run_binary({CAPTURE_SERVER_BIN, "--data-dir", dir + "/data", "--dds-domain", "-1", flag, "127.0.0.1"}, dir, 5);
    EXPECT_FALSE(r.killed) << flag;
    EXPECT_EQ(r.rc, 2) << flag;
    EXPECT_NE(r.err.find(std::string(flag) + " '127.0.0.1': expected host:port"), std::string::npos) << r.err;
  }
  DashboardProcess no_port(dir, {"--server", ""}, "127.0.0.1");
  EXPECT_EQ(no_port.exit_code(), 2);
  EXPECT_NE(no_port.stderr_text().find("--listen '127.0.0.1': expected host:port"), std::string::npos)
      << no_port.stderr_text();
  DashboardProcess v6(dir, {"--server", ""}, "[::1]:0");
  ASSERT_FALSE(v6.address().empty()) << v6.stderr_text();
  EXPECT_EQ(v6.address().rfind("[::1]:", 0), 0u) << v6.address();
  EXPECT_EQ(get_status(v6, "/api/runs"), 200);
}

/// The dashboard's GetRun channel is plaintext: it refuses to send its bearer token beyond
/// loopback (it exits before opening any connection).
TEST(Security, DashboardSendsItsServerTokenOnlyToLoopback) {
  const std::string dir = test::temp_dir("server_token");
  DashboardProcess remote(dir, {"--server", "192.0.2.1:50051", "--server-token", kViewer}, "127.0.0.1:0");
  EXPECT_EQ(remote.exit_code(), 2);
  EXPECT_NE(remote.stderr_text().find("--server-token (or CAPTURE_TOKEN) needs a loopback --server"), std::string::npos)
      << remote.stderr_text();
  DashboardProcess local(dir, {"--server", "127.0.0.1:1", "--server-token", kViewer}, "127.0.0.1:0");
  EXPECT_FALSE(local.address().empty()) << local.stderr_text();
}

}  // namespace
}  // namespace capture
