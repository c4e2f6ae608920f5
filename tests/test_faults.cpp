// Faults: kill -9 at random moments with many runs in flight, and clients
// that vanish mid-stream. Bounded: short paced runs, fixed counts.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "scenario/scenario_io.h"
#include "tests/server_process.h"
#include "tests/heavy.h"

namespace capture {
namespace {

using test::deadline_ctx;

v1::Scenario short_paced() { return test::short_paced_scenario(0.6, 6.0); }  // 0.1 s of wall time each

std::string local_csv(const v1::Scenario& msg) { return test::local_result(msg).first; }

std::string integrity(const std::string& db_path) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr);
  std::string out;
  while (sqlite3_step(st) == SQLITE_ROW) out += reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

TEST(Faults, CrashCampaignLosesAndDuplicatesNothing) {
  CAPTURE_RELEASE_STAGE_ONLY();
  const v1::Scenario sc = short_paced();
  const std::string expected = local_csv(sc);
  std::mt19937 rng(20261213);
  constexpr int kRuns = 50, kCycles = 20;
  for (int cycle = 0; cycle < kCycles; ++cycle) {
    SCOPED_TRACE("cycle " + std::to_string(cycle));
    const std::string dir = test::temp_dir("crash" + std::to_string(cycle));
    std::map<std::string, std::string> acked;  // request_id -> run name
    {
      test::ServerProcess srv(dir, -1, {"--workers", "2", "--max-queue", "100"});
      ASSERT_TRUE(srv.start());
      // Kill at a random moment: during submission, mid-run or while results are written.
      const auto kill_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(std::uniform_int_distribution<>(5, 1500)(rng));
      std::thread killer([&] {
        std::this_thread::sleep_until(kill_at);
        kill(srv.pid(), SIGKILL);
      });
      for (int i = 0; i < kRuns; ++i) {
        v1::SubmitScenarioRequest req;
        *req.mutable_scenario() = sc;
        req.set_request_id("c" + std::to_string(cycle) + "-" + std::to_string(i));
        v1::Run run;
        auto ctx = deadline_ctx(2);
        if (srv.stub().SubmitScenario(ctx.get(), req, &run).ok()) acked[req.request_id()] = run.name();
      }
      killer.join();
      srv.stop(SIGKILL);
    }
    test::ServerProcess again(dir, -1, {"--workers", "2", "--max-queue", "100"});
    ASSERT_TRUE(again.start());
    // Submit again every run: acknowledged ones must come back the same (idempotent), none twice.
    for (int i = 0; i < kRuns; ++i) {
      v1::SubmitScenarioRequest req;
      *req.mutable_scenario() = sc;
      req.set_request_id("c" + std::to_string(cycle) + "-" + std::to_string(i));
      v1::Run run;
      auto ctx = deadline_ctx(5);
      ASSERT_TRUE(again.stub().SubmitScenario(ctx.get(), req, &run).ok());
      if (acked.count(req.request_id())) {
        ASSERT_EQ(run.name(), acked[req.request_id()]) << "acknowledged run lost";
      }
      acked[req.request_id()] = run.name();
    }
    std::set<std::string> names;
    for (const auto& [rid, name] : acked) {
      names.insert(name);
      v1::Run r;
      for (int w = 0; w < 1000; ++w) {
        v1::GetRunRequest g;
        g.set_name(name);
        auto ctx = deadline_ctx(5);
        ASSERT_TRUE(again.stub().GetRun(ctx.get(), g, &r).ok());
        if (terminal(r.state())) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      ASSERT_EQ(r.state(), v1::Run::DONE) << name;
    }
    EXPECT_EQ(names.size(), static_cast<std::size_t>(kRuns));  // no duplicates
    v1::ListRunsRequest lr;
    lr.set_page_size(1000);
    v1::ListRunsResponse lresp;
    auto lctx = deadline_ctx();
    ASSERT_TRUE(again.stub().ListRuns(lctx.get(), lr, &lresp).ok());
    EXPECT_EQ(lresp.runs_size(), kRuns);
    // Results identical to a clean run (three sampled, every cycle).
    for (int k : {0, kRuns / 2, kRuns - 1}) {
      v1::GetRunResultRequest rr;
      rr.set_name(acked["c" + std::to_string(cycle) + "-" + std::to_string(k)]);
      auto ctx = deadline_ctx(10);
      auto reader = again.stub().GetRunResult(ctx.get(), rr);
      v1::GetRunResultResponse msg;
      std::string csv;
      while (reader->Read(&msg))
        if (!msg.has_summary()) csv += msg.csv();
      ASSERT_TRUE(reader->Finish().ok());
      EXPECT_EQ(csv, expected);
    }
    again.stop(SIGTERM);
    EXPECT_EQ(integrity(dir + "/capture.db"), "ok");
    EXPECT_EQ(integrity(dir + "/trajectories.db"), "ok");
  }
}

/// Runs a shell command (mount), returning its exit status.
int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

grpc::Status submit_once(test::ServerProcess& srv, const v1::Scenario& sc, v1::Run* out) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  auto ctx = deadline_ctx(5);
  return srv.stub().SubmitScenario(ctx.get(), req, out);
}

/// A full disk: a small tmpfs as the data dir. Submissions fail with a clear
/// status, reads go on, and the server recovers when space returns.
TEST(Faults, FullDiskFailsSubmitsClearlyAndRecovers) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to mount a tmpfs";
  const std::string dir = test::temp_dir("full");
  ASSERT_EQ(sh("mount -t tmpfs -o size=3m tmpfs " + dir), 0);
  struct Unmount {
    std::string d;
    ~Unmount() { std::system(("umount -l " + d).c_str()); }
  } unmount{dir};
  // The disk budget would refuse every run here: off, so that SQLite meets the full disk.
  test::ServerProcess srv(dir + "/data", -1, {"--workers", "1", "--min-free-mib", "-1"});
  ASSERT_TRUE(srv.start());
  v1::Scenario sc = short_paced();
  sc.mutable_sim()->set_realtime_factor(0);
  sc.mutable_sim()->set_duration(20);
  sc.mutable_sim()->set_output_rate(1000);  // ~4 MB of trajectory per run: the disk fills
  v1::Run first;
  const grpc::Status st0 = submit_once(srv, sc, &first);
  ASSERT_TRUE(st0.ok()) << st0.error_code() << " " << st0.error_message();
  grpc::Status st;
  v1::Run r;
  int accepted = 1;
  for (int i = 0; i < 50 && (st = submit_once(srv, sc, &r)).ok(); ++i, ++accepted)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_FALSE(st.ok()) << "the disk never filled";
  EXPECT_TRUE(st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED || st.error_code() == grpc::StatusCode::UNAVAILABLE)
      << st.error_code() << " " << st.error_message();
  EXPECT_NE(st.error_message().find("not stored"), std::string::npos) << st.error_message();
  // Reads go on.
  v1::GetRunRequest g;
  g.set_name(first.name());
  auto c1 = deadline_ctx();
  ASSERT_TRUE(srv.stub().GetRun(c1.get(), g, &r).ok());
  // Space returns: submissions work again, and every accepted run completes.
  ASSERT_EQ(sh("mount -o remount,size=256m " + dir), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  sc.mutable_sim()->set_output_rate(10);
  v1::Run after;
  EXPECT_TRUE(submit_once(srv, sc, &after).ok());
  v1::ListRunsRequest lr;
  lr.set_page_size(1000);
  for (int w = 0; w < 600; ++w) {
    v1::ListRunsResponse resp;
    auto ctx = deadline_ctx();
    ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), lr, &resp).ok());
    int done = 0;
    for (const auto& run : resp.runs()) done += run.state() == v1::Run::DONE;
    if (done == resp.runs_size()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  v1::ListRunsResponse resp;
  auto ctx = deadline_ctx();
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), lr, &resp).ok());
  EXPECT_EQ(resp.runs_size(), accepted + 1);
  for (const auto& run : resp.runs()) EXPECT_EQ(run.state(), v1::Run::DONE) << run.name() << " " << run.failure_reason();
  srv.stop(SIGTERM);
}

/// A read-only data dir (a read-only bind mount): the same promises.
TEST(Faults, ReadOnlyDataDirFailsSubmitsClearlyAndRecovers) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root for a bind mount";
  const std::string dir = test::temp_dir("ro");
  std::filesystem::create_directories(dir + "/data");
  test::ServerProcess srv(dir + "/data", -1, {"--workers", "1"});
  ASSERT_TRUE(srv.start());
  v1::Scenario sc = short_paced();
  sc.mutable_sim()->set_realtime_factor(0);
  v1::Run first;
  ASSERT_TRUE(submit_once(srv, sc, &first).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(sh("mount --bind " + dir + "/data " + dir + "/data && mount -o remount,ro,bind " + dir + "/data"), 0);
  struct Unmount {
    std::string d;
    ~Unmount() { std::system(("umount -l " + d + " 2>/dev/null").c_str()); }
  } unmount{dir + "/data"};
  v1::Run r;
  const grpc::Status st = submit_once(srv, sc, &r);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE) << st.error_message();
  EXPECT_NE(st.error_message().find("not stored"), std::string::npos) << st.error_message();
  v1::GetRunRequest g;
  g.set_name(first.name());
  auto c1 = deadline_ctx();
  EXPECT_TRUE(srv.stub().GetRun(c1.get(), g, &r).ok());
  ASSERT_EQ(sh("umount " + dir + "/data"), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  v1::Run after;
  EXPECT_TRUE(submit_once(srv, sc, &after).ok());
  srv.stop(SIGTERM);
}

long rss_kb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

TEST(Faults, ClientsThatVanishMidStreamFreeTheirResources) {
  test::ServerProcess srv(test::temp_dir("vanish"), 90, {"--workers", "2"});
  ASSERT_TRUE(srv.start());
  v1::Scenario finished = short_paced();
  finished.mutable_sim()->set_realtime_factor(0);
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = finished;
  v1::Run done;
  auto c0 = deadline_ctx();
  ASSERT_TRUE(srv.stub().SubmitScenario(c0.get(), req, &done).ok());
  v1::Scenario slow = short_paced();
  slow.mutable_sim()->set_duration(3000);
  slow.mutable_capture()->set_hold(3000);  // captured at 2.5 s, then it keeps tracking: running throughout
  slow.mutable_sim()->set_realtime_factor(1);  // running throughout
  slow.mutable_sim()->set_output_rate(10);     // under the per-run trajectory cap (3000 s at 100 Hz is over it)
  *req.mutable_scenario() = slow;
  v1::Run running;
  auto c1 = deadline_ctx();
  ASSERT_TRUE(srv.stub().SubmitScenario(c1.get(), req, &running).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  auto vanish = [&](int n) {
    for (int i = 0; i < n; ++i) {
      grpc::ClientContext ctx;
      if (i % 2 == 0) {
        v1::WatchRunRequest w;
        w.set_name(running.name());
        auto reader = srv.stub().WatchRun(&ctx, w);
        v1::WatchRunResponse m;
        reader->Read(&m);
      } else {
        v1::GetRunResultRequest g;
        g.set_name(done.name());
        auto reader = srv.stub().GetRunResult(&ctx, g);
        v1::GetRunResultResponse m;
        reader->Read(&m);
      }
      ctx.TryCancel();  // the client leaves mid-stream
    }
  };
  vanish(200);  // warm-up: thread pools, allocator arenas
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const long before = rss_kb(srv.pid());
  vanish(1000);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const long after = rss_kb(srv.pid());
  RecordProperty("rss_before_kb", before);
  RecordProperty("rss_after_kb", after);
  std::printf("server RSS over 1000 disconnects: %ld kB -> %ld kB\n", before, after);
#if CAPTURE_UNDER_SANITIZERS
  // ASan keeps freed memory in quarantine (256 MB by default): RSS says nothing
  // here; LeakSanitizer checks the server's allocations at its exit instead.
  (void)before;
#else
  EXPECT_LT(after - before, 8 * 1024) << "memory grew by " << (after - before) << " kB over 1000 disconnects";
#endif
  // Still serving, and the watched run still going.
  v1::GetRunRequest g;
  g.set_name(running.name());
  v1::Run r;
  auto c2 = deadline_ctx();
  ASSERT_TRUE(srv.stub().GetRun(c2.get(), g, &r).ok());
  EXPECT_EQ(r.state(), v1::Run::RUNNING);
}

}  // namespace
}  // namespace capture
