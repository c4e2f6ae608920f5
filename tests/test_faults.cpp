// Faults: kill -9 at random moments with many runs in flight, and clients
// that vanish mid-stream. Bounded: short paced runs, fixed counts.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>
#include <random>
#include <set>

#include "scenario/scenario_io.h"
#include "tests/server_process.h"

namespace capture {
namespace {

using test::deadline_ctx;

v1::Scenario short_paced() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", text, err));
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe));
  sc.mutable_sim()->set_duration(0.6);
  sc.mutable_sim()->set_realtime_factor(6.0);  // 0.1 s of wall time each
  return sc;
}

std::string local_csv(const v1::Scenario& msg) {
  const Scenario sc = io::to_core(msg);
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  Simulator sim(sc);
  io::CsvSink sink(f, sc.model.n());
  sim.run(sink);
  std::fclose(f);
  std::string s(buf, len);
  std::free(buf);
  return s;
}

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
      if (acked.count(req.request_id())) ASSERT_EQ(run.name(), acked[req.request_id()]) << "acknowledged run lost";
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
  }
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
  slow.mutable_sim()->set_duration(60);
  slow.mutable_sim()->set_realtime_factor(1);  // running throughout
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
  EXPECT_LT(after - before, 8 * 1024) << "memory grew by " << (after - before) << " kB over 1000 disconnects";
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
