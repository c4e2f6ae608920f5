// Access control: bearer tokens with roles, TLS and mTLS, and the refusal to
// serve plaintext beyond loopback.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "scenario/scenario_io.h"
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

}  // namespace
}  // namespace capture
