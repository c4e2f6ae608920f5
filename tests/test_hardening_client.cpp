// The real capture-server on loopback, driven by the real capturectl:
//  - fetch writes all of a finished run's files or none, through temporary
//    files renamed at the end: a failed fetch (unknown or unfinished run)
//    leaves an existing trajectory.csv untouched and creates nothing, and no
//    symbolic link is followed (neither a file's nor the folder's own);
//  - capturectl plot with a hostile --out folder runs no command;
//  - reflection needs a token where tokens are on, and the --health-listen
//    port serves grpc.health.v1 only.
#include <gtest/gtest.h>
#include <grpcpp/generic/generic_stub.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "run_binary.h"
#include "server_process.h"

namespace fs = std::filesystem;
using namespace capture;

namespace {

const std::string kScenario = CAPTURE_SOURCE_DIR "/scenarios/paper_t2_0deg_parametric_lse.json";

class ClientFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir("hardening_client");
    srv_ = std::make_unique<test::ServerProcess>(dir_ + "/data", -1);
    ASSERT_TRUE(srv_->start());
    work_ = fs::path(dir_) / "work";
    fs::create_directories(work_);
  }
  void TearDown() override {
    srv_.reset();
    fs::remove_all(dir_);
  }

  test::Ran ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {CAPTURECTL_BIN, "--server", srv_->address()});
    return test::run_binary(args, work_);
  }
  /// Submits the scenario (paced at `realtime_factor` if > 0); the run's name.
  std::string submit(double realtime_factor = -1) {
    std::vector<std::string> args = {"submit", kScenario};
    if (realtime_factor > 0) args.insert(args.end(), {"--realtime-factor", std::to_string(realtime_factor)});
    const test::Ran r = ctl(args);
    EXPECT_EQ(r.rc, 0) << r.err;
    return r.out.substr(0, r.out.find('\n'));
  }
  std::string finished_run() {
    const std::string name = submit();
    const test::Ran r = ctl({"wait", name, "--max-wait", "60"});
    EXPECT_EQ(r.rc, 0) << r.err;
    return name;
  }
  /// The names in `d`, sorted.
  static std::vector<std::string> names(const fs::path& d) {
    std::vector<std::string> n;
    for (const auto& e : fs::directory_iterator(d)) n.push_back(e.path().filename().string());
    std::sort(n.begin(), n.end());
    return n;
  }

  std::string dir_;
  fs::path work_;
  std::unique_ptr<test::ServerProcess> srv_;
};

TEST_F(ClientFiles, FailedFetchLeavesTheFolderAsItWas) {
  const fs::path out = work_ / "result";
  fs::create_directories(out);
  std::ofstream(out / "trajectory.csv") << "precious\n";
  std::ofstream(out / "summary.json") << "{\"precious\": true}\n";
  const std::string paced = submit(1.0);  // 7 s of simulated time at wall-clock pace: unfinished for a while

  for (const std::string& id : {std::string("runs/0123456789abcdef"), paced}) {
    const test::Ran r = ctl({"fetch", id, "--out", "result"});
    EXPECT_NE(r.rc, 0) << id;
    EXPECT_EQ(test::slurp(out / "trajectory.csv"), "precious\n") << id << ": " << r.err;
    EXPECT_EQ(test::slurp(out / "summary.json"), "{\"precious\": true}\n") << id;
    EXPECT_EQ(names(out), (std::vector<std::string>{"summary.json", "trajectory.csv"})) << id;
  }
  // Nothing is created for a run that cannot be fetched.
  EXPECT_NE(ctl({"fetch", "runs/0123456789abcdef", "--out", "fresh/sub"}).rc, 0);
  EXPECT_FALSE(fs::exists(work_ / "fresh"));
  ctl({"cancel", paced});
}

TEST_F(ClientFiles, FetchNeverFollowsALink) {
  const std::string done = finished_run();
  const fs::path out = work_ / "result", outside = work_ / "outside.csv";
  fs::create_directories(out);
  std::ofstream(outside) << "not yours\n";
  fs::create_symlink(outside, out / "trajectory.csv");
  fs::create_symlink(outside, out / "summary.json");

  // A failed fetch: the links and their target as they were.
  EXPECT_NE(ctl({"fetch", "runs/0123456789abcdef", "--out", "result"}).rc, 0);
  EXPECT_TRUE(fs::is_symlink(out / "trajectory.csv"));
  EXPECT_EQ(test::slurp(outside), "not yours\n");

  // A good one replaces the links by files; the target is never written.
  const test::Ran r = ctl({"fetch", done, "--out", "result"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(test::slurp(outside), "not yours\n");
  for (const char* f : {"trajectory.csv", "summary.json", "scenario.json"}) {
    EXPECT_FALSE(fs::is_symlink(out / f)) << f;
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  }
  EXPECT_EQ(test::slurp(out / "trajectory.csv").rfind("t,", 0), 0u);
  EXPECT_EQ(names(out), (std::vector<std::string>{"scenario.json", "summary.json", "trajectory.csv"}));  // no temporary left

  // The folder itself a link: refused, nothing written through it.
  const fs::path elsewhere = work_ / "elsewhere";
  fs::create_directories(elsewhere);
  fs::create_directory_symlink(elsewhere, work_ / "linked");
  const test::Ran l = ctl({"fetch", done, "--out", "linked"});
  EXPECT_EQ(l.rc, 1);
  EXPECT_NE(l.err.find("symbolic link"), std::string::npos) << l.err;
  EXPECT_TRUE(fs::is_empty(elsewhere));
}

TEST_F(ClientFiles, PlotWithAHostileFolderRunsNothing) {
  const std::string done = finished_run();
  const std::string out = "fig '`touch PWNED_ctl`\" <x |y";
  const test::Ran r = ctl({"plot", done, "--out", out});
  EXPECT_TRUE(test::pwned(work_).empty()) << test::pwned(work_)[0];
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_GT(fs::file_size(work_ / out / "figures" / "strobe.png"), 1000u);
  EXPECT_NE(test::slurp(work_ / out / "figures" / "strobe.svg").find("`touch PWNED_ctl`"), std::string::npos);
}

// --- reflection -----------------------------------------------------------

const char* kViewerToken = "viewer-token-0123456789abcdef";

int free_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  const bool ok = bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  close(s);
  return ok ? ntohs(a.sin_port) : 0;
}

struct Reflected {
  grpc::StatusCode code = grpc::StatusCode::UNKNOWN;
  std::string bytes;  ///< every response, concatenated
};

/// ServerReflectionInfo with one request, list_services "*", over a generic stub.
Reflected list_services(const std::string& address, const char* token) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (token) ctx.AddMetadata("authorization", std::string("Bearer ") + token);
  auto call = stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  auto done = [&] {
    void* tag;
    bool ok = false;
    cq.Next(&tag, &ok);
    return ok;
  };
  Reflected r;
  call->StartCall(nullptr);
  if (done()) {
    const char list_all[] = {0x3a, 0x01, '*'};  // field 7 (list_services), "*"
    grpc::Slice slice(list_all, sizeof list_all);
    grpc::ByteBuffer request(&slice, 1);
    call->Write(request, nullptr);
    if (done()) {
      call->WritesDone(nullptr);
      done();
    }
    for (;;) {
      grpc::ByteBuffer response;
      call->Read(&response, nullptr);
      if (!done()) break;
      std::vector<grpc::Slice> slices;
      (void)response.Dump(&slices);
      for (const auto& s : slices) r.bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
    }
  }
  grpc::Status st;
  call->Finish(&st, nullptr);
  done();
  r.code = st.error_code();
  cq.Shutdown();
  void* tag;
  bool ok;
  while (cq.Next(&tag, &ok)) {
  }
  return r;
}

TEST(Reflection, NeedsATokenAndIsNotOnTheProbePort) {
  const std::string dir = test::temp_dir("hardening_reflection");
  std::ofstream(dir + "/tokens") << kViewerToken << " viewer vera\n";
  const int probe_port = free_port();
  ASSERT_GT(probe_port, 0);
  const std::string probe = "127.0.0.1:" + std::to_string(probe_port);
  test::ServerProcess srv(dir + "/data", -1, {"--tokens", dir + "/tokens", "--health-listen", probe});
  ASSERT_TRUE(srv.start());

  // The API port: a viewer token lists the services; none, or a wrong one, lists nothing.
  const Reflected with = list_services(srv.address(), kViewerToken);
  EXPECT_EQ(with.code, grpc::StatusCode::OK);
  EXPECT_NE(with.bytes.find("capture.v1.CaptureService"), std::string::npos);
  for (const char* token : {static_cast<const char*>(nullptr), "wrong-token-0123456789abcdef"}) {
    const Reflected without = list_services(srv.address(), token);
    EXPECT_EQ(without.code, grpc::StatusCode::UNAUTHENTICATED) << (token ? token : "no token");
    EXPECT_EQ(without.bytes.find("capture.v1"), std::string::npos);
    EXPECT_EQ(without.bytes.find("grpc.health"), std::string::npos);
  }

  // The probe port: health only, token or not.
  for (const char* token : {static_cast<const char*>(nullptr), kViewerToken}) {
    const Reflected p = list_services(probe, token);
    EXPECT_EQ(p.code, grpc::StatusCode::UNIMPLEMENTED);
    EXPECT_EQ(p.bytes.find("capture.v1"), std::string::npos);
  }
  {
    auto health = grpc::health::v1::Health::NewStub(grpc::CreateChannel(probe, grpc::InsecureChannelCredentials()));
    grpc::health::v1::HealthCheckRequest req;
    grpc::health::v1::HealthCheckResponse resp;
    auto ctx = test::deadline_ctx();
    ASSERT_TRUE(health->Check(ctx.get(), req, &resp).ok());
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  }
  srv.stop(SIGKILL);  // nothing to drain
  fs::remove_all(dir);
}

}  // namespace
