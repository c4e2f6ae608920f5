// Pacing that cannot jam a worker, and streams that
// cannot exhaust the server. The real capture-server on loopback; bounded in
// count and time (bounds on waiting are generous; assertions are on states,
// exit statuses, counters and caps).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <fstream>

#include "scenario/scenario_io.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

namespace capture {
namespace {

using test::deadline_ctx;

v1::Scenario paper(double realtime_factor) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", text, err));
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe)) << fe.to_string();
  sc.mutable_sim()->set_realtime_factor(realtime_factor);
  return sc;
}

/// The slowest pacing the rules allow, with the longest step: one step's
/// pacing wait is dt / factor = 0.05 / 0.01 = 5 s of wall time. Code that
/// checks cancel, drain or the budget only between steps answers after
/// that wait; the bounds below are shorter than one such step.
v1::Scenario slowest() {
  v1::Scenario sc = paper(io::Limits::kMinRealtimeFactor);
  sc.mutable_sim()->set_dt(io::Limits::kMaxDt);
  sc.mutable_sim()->set_output_rate(1.0 / io::Limits::kMaxDt);
  sc.mutable_sim()->set_duration(60);
  sc.mutable_capture()->set_hold(100);
  return sc;
}

grpc::Status submit(test::ServerProcess& srv, const v1::Scenario& sc, v1::Run& run, const char* token = nullptr) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  auto ctx = deadline_ctx();
  if (token) ctx->AddMetadata("authorization", std::string("Bearer ") + token);
  return srv.stub().SubmitScenario(ctx.get(), req, &run);
}

v1::Run get(test::ServerProcess& srv, const std::string& name, const char* token) {
  v1::GetRunRequest req;
  req.set_name(name);
  v1::Run run;
  auto ctx = deadline_ctx();
  if (token) ctx->AddMetadata("authorization", std::string("Bearer ") + token);
  EXPECT_TRUE(srv.stub().GetRun(ctx.get(), req, &run).ok());
  return run;
}

bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

/// Polls until `pred(run)` or `seconds` pass; the last run seen.
template <class Pred>
v1::Run wait_for(test::ServerProcess& srv, const std::string& name, double seconds, Pred pred, const char* token = nullptr) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  v1::Run r;
  do {
    r = get(srv, name, token);
    if (pred(r)) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  } while (std::chrono::steady_clock::now() < until);
  return r;
}

/// Inside its first pacing wait: past t = 0 (the first step is due at once).
v1::Run wait_pacing(test::ServerProcess& srv, const std::string& name) {
  return wait_for(srv, name, 30, [](const v1::Run& r) { return r.sim_time() > 0 || terminal(r.state()); });
}

int stored_state(const std::string& data_dir, const std::string& id) {
  sqlite3* db = nullptr;
  sqlite3_open_v2((data_dir + "/capture.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT state FROM runs WHERE id = ?", -1, &st, nullptr);
  sqlite3_bind_text(st, 1, id.c_str(), -1, SQLITE_TRANSIENT);
  const int state = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
  sqlite3_finalize(st);
  sqlite3_close(db);
  return state;
}

// ------------------------------------------------------------------ item 3

TEST(Pacing, RealtimeFactorIsBoundedByAValidationRule) {
  auto errors_for = [](double f) {
    v1::Scenario sc = paper(f);
    return io::validate(sc);
  };
  for (double ok : {0.0, io::Limits::kMinRealtimeFactor, 1.0, io::Limits::kMaxRealtimeFactor})
    EXPECT_TRUE(errors_for(ok).empty()) << ok;
  for (double bad : {1e-9, 0.005, -1.0, 1001.0}) {
    const auto errors = errors_for(bad);
    ASSERT_EQ(errors.size(), 1u) << bad;
    EXPECT_EQ(errors[0].field, "sim.realtime_factor");
    EXPECT_NE(errors[0].rule.find("[0.01, 1000]"), std::string::npos) << errors[0].rule;
  }

  // The server: the reproducer's factor is INVALID_ARGUMENT, naming the field.
  const std::string dir = test::temp_dir("pacing_rule");
  test::ServerProcess srv(dir + "/data", -1);
  ASSERT_TRUE(srv.start());
  v1::Run run;
  const grpc::Status st = submit(srv, paper(1e-9), run);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("sim.realtime_factor"), std::string::npos) << st.error_message();

  // capture-sim --realtime-factor obeys the same rule (exit 1, nothing run).
  // Bounded: a program that would run for ever (paced at 1e-9) is killed after 30 s.
  const test::Ran r = test::run_binary({CAPTURE_SIM_BIN, "run", std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json",
                                        "--out", dir + "/out", "--realtime-factor", "1e-9"},
                                       dir, 30);
  ASSERT_FALSE(r.killed) << "capture-sim still pacing after 30 s";
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("sim.realtime_factor"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out/trajectory.csv"));
}

TEST(Pacing, CancelEndsTheSlowestPacingWait) {
  test::ServerProcess srv(test::temp_dir("pacing_cancel"), -1, {"--workers", "1"});
  ASSERT_TRUE(srv.start());
  v1::Run a;
  ASSERT_TRUE(submit(srv, slowest(), a).ok());
  ASSERT_EQ(wait_pacing(srv, a.name()).state(), v1::Run::RUNNING);
  // CancelRun waits up to 1 s for the loop to stop, and answers with the
  // run as it then stands: CANCELLED, though the step's wait had 5 s to go.
  v1::CancelRunRequest creq;
  creq.set_name(a.name());
  v1::Run cancelled;
  auto ctx = deadline_ctx();
  ASSERT_TRUE(srv.stub().CancelRun(ctx.get(), creq, &cancelled).ok());
  EXPECT_EQ(cancelled.state(), v1::Run::CANCELLED);
}

TEST(Pacing, DrainEndsTheSlowestPacingWait) {
  const std::string dir = test::temp_dir("pacing_drain");
  test::ServerProcess srv(dir, -1, {"--workers", "1", "--drain-timeout", "0.2"});
  ASSERT_TRUE(srv.start());
  v1::Run b;
  ASSERT_TRUE(submit(srv, slowest(), b).ok());
  ASSERT_EQ(wait_pacing(srv, b.name()).state(), v1::Run::RUNNING);
  // SIGTERM with --drain-timeout 0.2, just as a 5 s pacing wait began: the
  // run is checkpointed back to QUEUED well before that wait would end
  // (bound: 4 s), and the process exits (after gRPC's shutdown grace of
  // drain timeout + 2 s for calls in flight; bound: 15 s).
  kill(srv.pid(), SIGTERM);
  int state = 0;
  for (int i = 0; i < 400 && state != 1; ++i) {
    state = stored_state(dir, b.name().substr(5));
    if (state != 1) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(state, 1) << "not checkpointed to QUEUED within 4 s of SIGTERM";
  int status = 0;
  ASSERT_TRUE(srv.wait_exit(15.0, status)) << "capture-server still alive 15 s after SIGTERM with --drain-timeout 0.2";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(stored_state(dir, b.name().substr(5)), 1) << "QUEUED";
}

TEST(Pacing, TheBudgetCountsPacingWaitsAndRunsBehindGoOn) {
  test::ServerProcess srv(test::temp_dir("pacing_budget"), -1, {"--workers", "1", "--max-run-seconds", "1"});
  ASSERT_TRUE(srv.start());
  v1::Run slow, behind;
  ASSERT_TRUE(submit(srv, slowest(), slow).ok());
  v1::Scenario quick = paper(0.0);
  quick.mutable_sim()->set_duration(0.5);
  ASSERT_TRUE(submit(srv, quick, behind).ok());
  // Checked between steps every 256 steps, the 1 s budget would end this run
  // after 256 steps of 5 s: it must end within one step.
  const v1::Run r = wait_for(srv, slow.name(), 20, [](const v1::Run& r) { return terminal(r.state()); });
  EXPECT_EQ(r.state(), v1::Run::FAILED);
  EXPECT_NE(r.failure_reason().find("--max-run-seconds"), std::string::npos) << r.failure_reason();
  // The run queued behind it (one worker) gets the worker.
  EXPECT_EQ(wait_for(srv, behind.name(), 20, [](const v1::Run& r) { return terminal(r.state()); }).state(), v1::Run::DONE);
}

// ------------------------------------------------------------------ item 4

const char* kVera = "vera-viewer-token-0123456789";
const char* kWalt = "walt-viewer-token-0123456789";
const char* kOtto = "otto-operator-token-0123456789";

std::string write_tokens(const std::string& dir) {
  const std::string path = dir + "/tokens";
  std::ofstream(path) << kVera << " viewer vera\n" << kWalt << " viewer walt\n" << kOtto << " operator otto\n";
  return path;
}

/// A WatchRun stream and its context; it reads nothing until asked.
struct Stream {
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::WatchRunResponse>> reader;
  Stream(v1::CaptureService::Stub& stub, const char* token, const std::string& name) {
    ctx.AddMetadata("authorization", std::string("Bearer ") + token);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    v1::WatchRunRequest req;
    req.set_name(name);
    req.set_max_rate(1000);  // every step
    reader = stub.WatchRun(&ctx, req);
    // Returns once the server has written its first message (the stream
    // holds a slot) or has refused the stream.
    reader->WaitForInitialMetadata();
  }
  /// Reads to the end: the last message and the status.
  grpc::Status drain(v1::WatchRunResponse& last) {
    v1::WatchRunResponse m;
    while (reader->Read(&m)) last = m;
    return reader->Finish();
  }
};

TEST(Streams, CapsPerTokenAndServerAndStalledReadersNeverSlowTheRun) {
  const std::string dir = test::temp_dir("streams");
  test::ServerProcess srv(dir + "/data", -1,
                          {"--tokens", write_tokens(dir), "--workers", "1", "--max-streams", "5", "--max-streams-per-token",
                           "3", "--watch-buffer-bytes", "16384"});
  ASSERT_TRUE(srv.start());
  v1::Scenario sc = paper(2.0);
  sc.mutable_sim()->set_duration(6);  // 3 s of wall time
  sc.mutable_capture()->set_hold(100);
  v1::Run run;
  ASSERT_TRUE(submit(srv, sc, run, kOtto).ok());
  // The readers that stall have a connection of their own with a small, fixed
  // flow-control window (no BDP probing): their transport stops taking data
  // soon, as a stalled client's would, instead of buffering megabytes for them.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 8192);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto stalling = v1::CaptureService::NewStub(grpc::CreateCustomChannel(srv.address(), grpc::InsecureChannelCredentials(), args));
  auto& normal = srv.stub();

  // Vera: three streams that never read, then a fourth past her cap.
  std::vector<std::unique_ptr<Stream>> stalled;
  for (int i = 0; i < 3; ++i) stalled.push_back(std::make_unique<Stream>(*stalling, kVera, run.name()));
  {
    Stream extra(normal, kVera, run.name());
    v1::WatchRunResponse m;
    const grpc::Status st = extra.drain(m);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_NE(st.error_message().find("--max-streams-per-token 3"), std::string::npos) << st.error_message();
  }
  // Walt, another token, still opens his own: a normal reader. Otto stalls
  // one more (5 open), and the sixth is past the server's cap.
  Stream reader(normal, kWalt, run.name());
  stalled.push_back(std::make_unique<Stream>(*stalling, kOtto, run.name()));
  {
    Stream extra(normal, kOtto, run.name());
    v1::WatchRunResponse m;
    const grpc::Status st = extra.drain(m);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_NE(st.error_message().find("--max-streams 5"), std::string::npos) << st.error_message();
  }

  // The paced run completes while four readers stall, and the reader gets the final update.
  v1::WatchRunResponse last;
  ASSERT_TRUE(reader.drain(last).ok());
  ASSERT_TRUE(last.has_update());
  EXPECT_EQ(last.update().state(), v1::Run::DONE);
  EXPECT_EQ(wait_for(srv, run.name(), 30, [](const v1::Run& r) { return terminal(r.state()); }, kWalt).state(), v1::Run::DONE);

  // The stalled streams shed samples (their queues are bounded) but kept the
  // final update. One leaves without reading; the others read at last.
  stalled[0]->ctx.TryCancel();
  stalled[0]->reader->Finish();
  for (std::size_t i = 1; i < stalled.size(); ++i) {
    v1::WatchRunResponse end;
    ASSERT_TRUE(stalled[i]->drain(end).ok()) << i;
    ASSERT_TRUE(end.has_update()) << i;
    EXPECT_EQ(end.update().state(), v1::Run::DONE) << i;
    std::printf("stalled stream %zu shed %ld samples\n", i, static_cast<long>(end.stats().dropped_samples()));
    EXPECT_GT(end.stats().dropped_samples(), 0) << i;
    EXPECT_EQ(end.stats().dropped_updates(), 0) << i;
  }
  stalled.clear();

  // Every slot is back: a watch of the ended run sees itself alone open, and
  // the two refusals counted.
  for (int i = 0; i < 100; ++i) {
    Stream again(normal, kVera, run.name());
    v1::WatchRunResponse end;
    ASSERT_TRUE(again.drain(end).ok());
    EXPECT_EQ(end.stats().streams_rejected(), 2);
    if (end.stats().streams_open() == 1 || i == 99) {
      EXPECT_EQ(end.stats().streams_open(), 1);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a cancelled handler still unwinding
  }
  // And Vera can hold her three again.
  std::vector<std::unique_ptr<Stream>> again;
  for (int i = 0; i < 3; ++i) again.push_back(std::make_unique<Stream>(*stalling, kVera, run.name()));
  for (auto& s : again) {
    v1::WatchRunResponse end;
    EXPECT_TRUE(s->drain(end).ok());
  }
}

/// However high a reader's max_rate, an unpaced run does not build a sample for it on every
/// step: the fan-out is capped in wall time (before, max_rate 1e6 made the loop build and
/// offer one on each of the run's 20,000 steps).
TEST(Streams, AReaderCannotMakeAnUnpacedRunBuildASampleEveryStep) {
  const std::string dir = test::temp_dir("fanout_cap");
  test::ServerProcess srv(dir + "/data", -1, {"--workers", "1"});
  ASSERT_TRUE(srv.start());
  // One worker, busy with a short paced run, so the unpaced run is still queued when watched.
  v1::Scenario blocker = paper(1.0);
  blocker.mutable_sim()->set_duration(0.5);
  v1::Run first, run;
  ASSERT_TRUE(submit(srv, blocker, first).ok());
  v1::Scenario fast = paper(0.0);
  fast.mutable_sim()->set_duration(20);  // 20,000 steps of 1 ms
  fast.mutable_capture()->set_hold(100);
  ASSERT_TRUE(submit(srv, fast, run).ok());
  const long steps = std::lround(fast.sim().duration() / fast.sim().dt());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::WatchRunRequest req;
  req.set_name(run.name());
  req.set_max_rate(1e6);
  const auto watch_start = std::chrono::steady_clock::now();
  auto reader = srv.stub().WatchRun(&ctx, req);
  v1::WatchRunResponse m;
  long samples = 0, dropped = -1;
  v1::Run::State last = v1::Run::STATE_UNSPECIFIED;
  while (reader->Read(&m)) {
    if (m.has_sample()) ++samples;
    if (m.has_update()) last = m.update().state();
    if (m.has_stats()) dropped = m.stats().dropped_samples();
  }
  ASSERT_TRUE(reader->Finish().ok());
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - watch_start).count();
  EXPECT_EQ(last, v1::Run::DONE);
  ASSERT_GE(dropped, 0) << "the final message carries the stream's counters";
  EXPECT_GT(samples, 0);
  // The samples built for the stream are capped per wall second (2000 Hz per run), however fast the run
  // steps: the bound scales with the time the run took here (slow under ASan), plus a 0.5 s slack for
  // the window edges. Without the cap every step builds one (20,000 in ~1-3 s).
  EXPECT_LE(samples + dropped, 2000.0 * (wall_s + 0.5))
      << samples << " delivered and " << dropped << " shed of " << steps << " steps in " << wall_s << " s";
}

}  // namespace
}  // namespace capture
