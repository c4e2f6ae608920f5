// Several capture-server replicas (real processes) on one real
// PostgreSQL (a throw-away cluster on loopback, tests/pg_cluster.h): a replica
// killed (-9) mid-run loses nothing and completes nothing twice; a database
// restart fails submissions UNAVAILABLE and completes what was acknowledged;
// every replica answers for every run (WatchRun, GetRunResult, idempotency,
// sweeps). Results are compared with capture-sim's own files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <array>
#include <atomic>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"

#include "scenario/scenario_io.h"
#include "server/store.h"
#include "tests/pg_cluster.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

namespace capture {
namespace {

using test::deadline_ctx;
namespace fs = std::filesystem;

v1::Scenario short_paced(double rtf) { return test::short_paced_scenario(0.6, rtf); }  // 0.6 / rtf s of wall time

/// trajectory.csv as `capture-sim run` writes it for the same scenario (unpaced: the same bits).
std::string sim_csv(const v1::Scenario& sc, const std::string& work) {
  fs::create_directories(work);
  std::ofstream(work + "/scenario.json") << io::message_json(sc);
  const auto r = test::run_binary({CAPTURE_SIM_BIN, "run", "scenario.json", "--out", "out", "--realtime-factor", "0"}, work, 60);
  EXPECT_EQ(r.rc, 0) << r.err;
  return test::slurp(work + "/out/trajectory.csv");
}

bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

/// A replica of the service: capture-server on the cluster's database.
std::unique_ptr<test::ServerProcess> replica(const std::string& dir, const std::string& uri, const std::string& id,
                                             std::vector<std::string> extra = {},
                                             const std::string& lease_seconds = "1.5") {
  std::vector<std::string> args = {"--store", uri, "--replica-id", id, "--workers", "2", "--lease-seconds", lease_seconds,
                                   "--max-queue", "200"};
  args.insert(args.end(), extra.begin(), extra.end());
  return std::make_unique<test::ServerProcess>(dir + "/" + id, -1, args);
}

v1::Run get_run(test::ServerProcess& s, const std::string& name, grpc::Status* st_out = nullptr) {
  v1::GetRunRequest g;
  g.set_name(name);
  v1::Run r;
  auto ctx = deadline_ctx(5);
  const grpc::Status st = s.stub().GetRun(ctx.get(), g, &r);
  if (st_out) *st_out = st;
  return r;
}

/// Waits (bounded) until `name` has ended, asking `s`.
v1::Run wait_end(test::ServerProcess& s, const std::string& name, double seconds = 30) {
  v1::Run r;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    grpc::Status st;
    r = get_run(s, name, &st);
    if (st.ok() && terminal(r.state())) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return r;
}

std::string result_csv(test::ServerProcess& s, const std::string& name) {
  v1::GetRunResultRequest rr;
  rr.set_name(name);
  auto ctx = deadline_ctx(20);
  auto reader = s.stub().GetRunResult(ctx.get(), rr);
  v1::GetRunResultResponse msg;
  std::string csv;
  while (reader->Read(&msg))
    if (!msg.has_summary()) csv += msg.csv();
  const grpc::Status st = reader->Finish();
  EXPECT_TRUE(st.ok()) << name << ": " << st.error_message();
  return csv;
}

grpc::Status submit(test::ServerProcess& s, const v1::Scenario& sc, const std::string& request_id, v1::Run* out,
                    double deadline = 5) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  req.set_request_id(request_id);
  auto ctx = deadline_ctx(deadline);
  return s.stub().SubmitScenario(ctx.get(), req, out);
}

/// The store as the replicas share it, read directly (an independent view of the rows).
std::unique_ptr<server::Store> open_direct(const std::string& uri) {
  server::StoreOptions o;
  o.uri = uri;
  std::string err;
  auto st = server::open_store(o, err);
  EXPECT_TRUE(st) << err;
  return st;
}

/// Each case on a throw-away PostgreSQL cluster of its own (skipped where PostgreSQL is absent).
class Replicas : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing::PgCluster::available(pg_err)) GTEST_SKIP() << pg_err;
    ASSERT_TRUE(pg.start(pg_err)) << pg_err;
    uri = pg.create_database("replicas", pg_err);
    ASSERT_FALSE(uri.empty()) << pg_err;
  }
  testing::PgCluster pg;
  std::string pg_err, uri;
};

/// One WatchRun to its end: the stream's status, its last update and how long it took.
struct WatchEnd {
  grpc::Status st;
  v1::RunUpdate last;
  double seconds = 0;
};
WatchEnd watch_to_end(test::ServerProcess& s, const std::string& name, double deadline) {
  WatchEnd e;
  const auto t0 = std::chrono::steady_clock::now();
  v1::WatchRunRequest w;
  w.set_name(name);
  auto ctx = deadline_ctx(deadline);
  auto reader = s.stub().WatchRun(ctx.get(), w);
  v1::WatchRunResponse m;
  while (reader->Read(&m))
    if (m.has_update()) e.last = m.update();
  e.st = reader->Finish();
  e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return e;
}

/// Replica `reps[h]` paused (SIGSTOP) past its lease while it runs a run
/// watched on it (from its loop) and on `reps[1 - h]` (from the store): the
/// other runs it again; once resumed, the paused one finds its lease lost, and
/// its WatchRun stream follows the second attempt to DONE.
void pause_one_past_its_lease(std::array<test::ServerProcess*, 2> reps, const std::array<std::string, 2>& ids,
                              server::Store& direct, const std::string& dir) {
  const v1::Scenario sc = short_paced(0.25);  // 2.4 s of wall time
  const std::string expected = sim_csv(sc, dir + "/sim_paused");
  v1::Run run;
  ASSERT_TRUE(submit(*reps[0], sc, "paused", &run).ok());
  const std::string id = run.name().substr(5);
  std::optional<server::RunRecord> held;
  for (int w = 0; w < 200 && !(held && !held->lease_owner.empty()); ++w) {
    held = direct.get(id);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(held && !held->lease_owner.empty()) << "nobody claimed the run";
  const std::string holder = held->lease_owner;
  WatchEnd watched[2];
  std::thread watchers[2];
  for (int k = 0; k < 2; ++k) watchers[k] = std::thread([&, k] { watched[k] = watch_to_end(*reps[k], run.name(), 30); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // both subscribed
  const int h = holder == ids[0] ? 0 : 1;
  kill(reps[h]->pid(), SIGSTOP);
  bool taken = false;  // paused until the other has claimed it again (the lease of 1.5 s expired)
  for (int w = 0; w < 150 && !taken; ++w) {
    const auto r = direct.get(id);
    taken = r && r->attempts >= 2;
    if (!taken) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  kill(reps[h]->pid(), SIGCONT);
  EXPECT_TRUE(taken) << "the other replica never ran it again";
  for (auto& t : watchers) t.join();
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(watched[k].st.ok()) << "watcher " << k << (k == h ? " (on the paused one)" : "") << ": "
                                    << watched[k].st.error_code() << " " << watched[k].st.error_message() << " after "
                                    << watched[k].seconds << " s";
    EXPECT_EQ(watched[k].last.state(), v1::Run::DONE) << "watcher " << k;
    EXPECT_EQ(watched[k].last.attempt(), 2) << "watcher " << k;
  }
  const v1::Run end = wait_end(*reps[1 - h], run.name());
  EXPECT_EQ(end.state(), v1::Run::DONE);
  EXPECT_EQ(end.attempts(), 2);
  EXPECT_EQ(result_csv(*reps[h], run.name()), expected);
  int status = 0;
  EXPECT_FALSE(reps[h]->wait_exit(0.1, status)) << "the paused replica exited";
  std::printf("replica %s paused past its lease with a run: run again by the other (attempt 2); the watch stream on "
              "the paused one ended %s after %.2f s, on the other %s after %.2f s; the result identical to capture-sim\n",
              holder.c_str(), watched[h].st.ok() ? "DONE" : "not OK", watched[h].seconds,
              watched[1 - h].st.ok() ? "DONE" : "not OK", watched[1 - h].seconds);
}

/// Three replicas, 60 runs round-robin, kill -9 of one while it executes runs; then one
/// of the survivors paused past its lease while it runs a watched run.
TEST_F(Replicas, KillOneReplicaMidRunLosesAndDuplicatesNothing) {
  const std::string dir = test::temp_dir("replicas_kill");
  const v1::Scenario sc = short_paced(2.0);  // 0.3 s of wall time each
  const std::string expected = sim_csv(sc, dir + "/sim");
  ASSERT_FALSE(expected.empty());
  std::vector<std::unique_ptr<test::ServerProcess>> reps;
  for (int i = 0; i < 3; ++i) {
    reps.push_back(replica(dir, uri, "r" + std::to_string(i)));
    ASSERT_TRUE(reps.back()->start()) << "replica " << i;
  }
  auto direct = open_direct(uri);
  ASSERT_TRUE(direct);
  constexpr int kRuns = 60;
  std::map<std::string, std::string> acked;  // request_id -> run name
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kRuns; ++i) {
    v1::Run run;
    const std::string rid = "k-" + std::to_string(i);
    if (submit(*reps[i % 3], sc, rid, &run).ok()) acked[rid] = run.name();
  }
  ASSERT_EQ(acked.size(), static_cast<std::size_t>(kRuns));
  // kill -9 of r0 once it holds leases of running runs.
  int held = 0;
  for (int w = 0; w < 400 && held < 2; ++w) {
    held = 0;
    for (const auto& r : direct->list(static_cast<int>(server::RunStateCode::kRunning), 0, 100)) held += r.lease_owner == "r0";
    if (held < 2) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GE(held, 2) << "r0 never ran two runs at once";
  reps[0]->stop(SIGKILL);
  const double killed_at = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The runs it was executing when it died: still RUNNING under its lease once what it had sent has
  // landed (a commit already in the database's socket completes after the kill), well before the
  // lease expires (1.5 s).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::set<std::string> orphans;
  for (const auto& r : direct->list(static_cast<int>(server::RunStateCode::kRunning), 0, 100))
    if (r.lease_owner == "r0") orphans.insert("runs/" + r.id);
  EXPECT_GE(orphans.size(), 1u);
  // Every acknowledged run ends DONE, asked of the survivors alternately.
  int reruns = 0;
  std::set<std::string> names;
  for (const auto& [rid, name] : acked) {
    names.insert(name);
    const v1::Run r = wait_end(*reps[1 + names.size() % 2], name, 60);
    ASSERT_EQ(r.state(), v1::Run::DONE) << name << " " << r.failure_reason();
    EXPECT_GE(r.attempts(), orphans.count(name) ? 2 : 1) << name;
    reruns += r.attempts() > 1;
  }
  const double all_done_at = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(names.size(), static_cast<std::size_t>(kRuns));
  EXPECT_GE(reruns, static_cast<int>(orphans.size())) << "the killed replica's runs were run again (attempt > 1)";
  // Nothing left RUNNING or QUEUED, no run twice: the store's own rows.
  EXPECT_TRUE(direct->unfinished().empty());
  const auto rows = direct->list(0, 0, 1000);
  EXPECT_EQ(rows.size(), static_cast<std::size_t>(kRuns));
  for (const auto& r : rows) EXPECT_EQ(r.state, server::RunStateCode::kDone) << r.id;
  // Results byte-identical to capture-sim's, every run, from a survivor.
  int identical = 0;
  for (const auto& [rid, name] : acked) identical += result_csv(*reps[1], name) == expected;
  EXPECT_EQ(identical, kRuns);
  std::printf("kill -9 of 1 of 3 replicas at %.2f s with %zu runs in flight there: %d runs re-run (attempt 2), all %d "
              "DONE once at %.2f s, %d of %d results identical to capture-sim\n",
              killed_at, orphans.size(), reruns, kRuns, all_done_at, identical, kRuns);
  RecordProperty("reruns", reruns);
  RecordProperty("all_done_seconds", std::to_string(all_done_at));
  pause_one_past_its_lease({reps[1].get(), reps[2].get()}, {"r1", "r2"}, *direct, dir);
  for (int i = 1; i < 3; ++i) reps[i]->stop(SIGTERM);
}

/// Waits (bounded: 40 checks 100 ms apart) until `s`'s health service says `status`.
bool health_becomes(test::ServerProcess& s, grpc::health::v1::HealthCheckResponse::ServingStatus status) {
  auto stub = grpc::health::v1::Health::NewStub(s.channel());
  for (int w = 0; w < 40; ++w) {
    grpc::health::v1::HealthCheckRequest hr;
    grpc::health::v1::HealthCheckResponse hresp;
    auto ctx = deadline_ctx(2);
    if (stub->Check(ctx.get(), hr, &hresp).ok() && hresp.status() == status) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

/// PostgreSQL stopped and started again under load: runs in flight, each
/// watched on both replicas, two submitters that retry each request_id until
/// it is acknowledged, and probes of the outage itself.
TEST_F(Replicas, DatabaseRestartFailsSubmitsUnavailableAndCompletesTheAcknowledged) {
  const std::string dir = test::temp_dir("replicas_dbrestart");
  const v1::Scenario sc = short_paced(1.0);  // 0.6 s each
  const std::string expected = sim_csv(sc, dir + "/sim");
  std::vector<std::unique_ptr<test::ServerProcess>> reps;
  for (int i = 0; i < 2; ++i) {
    reps.push_back(replica(dir, uri, "d" + std::to_string(i)));
    ASSERT_TRUE(reps.back()->start());
  }
  // A result of 3 stored chunks (3,000 rows), fetched across the outage by a reader that takes one
  // piece and pauses: HTTP/2 flow control (no window growth) holds its server inside the first chunk.
  v1::Scenario big = test::short_paced_scenario(3.0, 0);
  big.mutable_sim()->set_output_rate(1000);
  const std::string big_expected = sim_csv(big, dir + "/sim_big");
  v1::Run big_run;
  ASSERT_TRUE(submit(*reps[0], big, "big", &big_run).ok());
  ASSERT_EQ(wait_end(*reps[0], big_run.name()).state(), v1::Run::DONE);
  grpc::ChannelArguments paused_args;
  paused_args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  paused_args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 64 << 10);
  auto paused = v1::CaptureService::NewStub(
      grpc::CreateCustomChannel(reps[1]->address(), grpc::InsecureChannelCredentials(), paused_args));
  v1::GetRunResultRequest big_req;
  big_req.set_name(big_run.name());
  auto big_ctx = deadline_ctx(60);
  auto big_reader = paused->GetRunResult(big_ctx.get(), big_req);
  v1::GetRunResultResponse piece;
  ASSERT_TRUE(big_reader->Read(&piece));
  std::string big_csv = piece.csv();
  std::vector<std::string> acked;
  for (int i = 0; i < 12; ++i) {
    v1::Run run;
    ASSERT_TRUE(submit(*reps[i % 2], sc, "d-" + std::to_string(i), &run).ok());
    acked.push_back(run.name());
  }
  // Each run watched on both replicas: the one executing it streams it from
  // its loop, the other from the store. A stream ends with the run's end
  // (whichever attempt stores it) or a clear status, never at its deadline.
  constexpr double kWatchDeadline = 45;
  std::vector<WatchEnd> watched(2 * acked.size());
  std::vector<std::thread> watchers;
  for (std::size_t i = 0; i < watched.size(); ++i)
    watchers.emplace_back([&, i] { watched[i] = watch_to_end(*reps[i % 2], acked[i / 2], kWatchDeadline); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // some are running
  auto direct = open_direct(uri);
  const std::size_t in_flight = direct ? direct->list(static_cast<int>(server::RunStateCode::kRunning), 0, 100).size() : 0;
  direct.reset();
  // Two submitters throughout the outage: each request_id sent again after
  // 100 ms until it is acknowledged (alternating replicas), then the next.
  constexpr double kSubmitDeadline = 5;
  struct Sent {
    grpc::Status st;
    double seconds;
  };
  std::atomic<bool> stop_load{false};
  std::vector<Sent> sent[2];
  std::map<std::string, std::set<std::string>> answers[2];  // request_id -> the run names its acknowledgements gave
  std::vector<std::thread> submitters;
  for (int t = 0; t < 2; ++t)
    submitters.emplace_back([&, t] {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
      for (int k = 0; !stop_load; ++k) {
        const std::string rid = "load-" + std::to_string(t) + "-" + std::to_string(k);
        for (int attempt = 0; std::chrono::steady_clock::now() < give_up; ++attempt) {
          v1::Run run;
          const auto t0 = std::chrono::steady_clock::now();
          const grpc::Status st = submit(*reps[(t + k + attempt) % 2], sc, rid, &run, kSubmitDeadline);
          sent[t].push_back({st, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
          if (st.ok()) {
            answers[t][rid].insert(run.name());
            break;
          }
          answers[t][rid];  // sent, not (yet) acknowledged
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(150));
      }
    });
  const auto down_at = std::chrono::steady_clock::now();
  pg.stop();
  // During the outage: UNAVAILABLE, never a crash; health says NOT_SERVING.
  int unavailable = 0, other = 0;
  for (int i = 0; i < 6; ++i) {
    v1::Run run;
    const grpc::Status st = submit(*reps[i % 2], sc, "outage-" + std::to_string(i), &run, 15);
    (st.error_code() == grpc::StatusCode::UNAVAILABLE ? unavailable : other) += st.ok() ? 0 : 1;
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE) << st.error_message();
  }
  EXPECT_EQ(unavailable, 6);
  // Reads say UNAVAILABLE too, never NOT_FOUND or an empty list.
  grpc::Status read_st;
  get_run(*reps[1], acked[0], &read_st);
  EXPECT_EQ(read_st.error_code(), grpc::StatusCode::UNAVAILABLE) << read_st.error_message();
  {
    v1::ListRunsRequest lr;
    v1::ListRunsResponse resp;
    auto ctx = deadline_ctx(15);
    EXPECT_EQ(reps[0]->stub().ListRuns(ctx.get(), lr, &resp).error_code(), grpc::StatusCode::UNAVAILABLE);
  }
  // The paused result read on: never a result cut short under OK; UNAVAILABLE (fetch it again).
  while (big_reader->Read(&piece))
    if (!piece.has_summary()) big_csv += piece.csv();
  const grpc::Status big_st = big_reader->Finish();
  EXPECT_LT(big_csv.size(), big_expected.size()) << "the paused fetch did not meet the outage";
  if (big_st.ok()) {
    EXPECT_EQ(big_csv.size(), big_expected.size()) << "a result cut short, answered OK";
  } else {
    EXPECT_EQ(big_st.error_code(), grpc::StatusCode::UNAVAILABLE) << big_st.error_message();
    EXPECT_NE(big_st.error_message().find("again"), std::string::npos) << big_st.error_message();
  }
  // A watch begun during the outage: the run's end, or UNAVAILABLE at once (watched again below).
  WatchEnd outage_watch[2];
  std::thread outage_watchers[2];
  for (int k = 0; k < 2; ++k)
    outage_watchers[k] = std::thread([&, k] { outage_watch[k] = watch_to_end(*reps[k], acked[11 - k], kWatchDeadline); });
  const bool not_serving = health_becomes(*reps[0], grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  EXPECT_TRUE(not_serving) << "health did not follow the store";
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  // The same data, the same port (EXPECT: the threads above end by themselves, bounded).
  EXPECT_TRUE(pg.start(pg_err)) << pg_err;
  const auto up_at = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // the submitters go on past the restart
  stop_load = true;
  for (auto& t : submitters) t.join();
  // Both replicas SERVING again by themselves (no restart of theirs).
  for (auto& r : reps) EXPECT_TRUE(health_becomes(*r, grpc::health::v1::HealthCheckResponse::SERVING));
  // Both replicas alive (no crash), everything acknowledged completes.
  int status = 0;
  for (auto& r : reps) EXPECT_FALSE(r->wait_exit(0.1, status)) << "a replica exited during the outage";
  std::set<std::string> load_names;
  int load_unavailable = 0, load_ok = 0;
  double slowest = 0;
  for (int t = 0; t < 2; ++t) {
    for (const auto& s : sent[t]) {
      // Every answer is the acknowledgement or UNAVAILABLE naming the store, well within its deadline.
      EXPECT_TRUE(s.st.ok() || s.st.error_code() == grpc::StatusCode::UNAVAILABLE)
          << s.st.error_code() << " " << s.st.error_message();
      if (!s.st.ok()) {
        EXPECT_NE(s.st.error_message().find("run store"), std::string::npos) << s.st.error_message();
      }
      EXPECT_LT(s.seconds, kSubmitDeadline - 1) << s.st.error_message();
      slowest = std::max(slowest, s.seconds);
      (s.st.ok() ? load_ok : load_unavailable) += 1;
    }
    for (const auto& [rid, names] : answers[t]) {
      // Each request_id acknowledged, every acknowledgement naming one run.
      EXPECT_EQ(names.size(), 1u) << rid;
      if (names.size() == 1) load_names.insert(*names.begin());
    }
  }
  EXPECT_GT(load_unavailable, 0) << "no submission of the load met the outage";
  std::vector<std::string> all = acked;
  all.insert(all.end(), load_names.begin(), load_names.end());
  for (std::size_t i = 0; i < all.size(); ++i) {
    const v1::Run r = wait_end(*reps[i % 2], all[i], 60);
    EXPECT_EQ(r.state(), v1::Run::DONE) << all[i] << " " << r.failure_reason();
  }
  const double done_after = std::chrono::duration<double>(std::chrono::steady_clock::now() - up_at).count();
  // The watch streams: each ended by itself with the run's DONE, or UNAVAILABLE and then (watched
  // again, as a client resumes) DONE.
  for (auto& t : watchers) t.join();
  for (auto& t : outage_watchers) t.join();
  int watch_done = 0, watch_resumed = 0;
  auto check_watch = [&](const WatchEnd& e, test::ServerProcess& s, const std::string& name) {
    EXPECT_TRUE(e.st.ok() || e.st.error_code() == grpc::StatusCode::UNAVAILABLE)
        << name << ": " << e.st.error_code() << " " << e.st.error_message() << " after " << e.seconds << " s";
    if (e.st.ok()) {
      EXPECT_EQ(e.last.state(), v1::Run::DONE) << name;
      watch_done += e.last.state() == v1::Run::DONE;
      return;
    }
    const WatchEnd again = watch_to_end(s, name, 10);
    EXPECT_TRUE(again.st.ok()) << name << ": " << again.st.error_message();
    EXPECT_EQ(again.last.state(), v1::Run::DONE) << name;
    watch_resumed += again.last.state() == v1::Run::DONE;
  };
  for (std::size_t i = 0; i < watched.size(); ++i) check_watch(watched[i], *reps[i % 2], acked[i / 2]);
  for (int k = 0; k < 2; ++k) check_watch(outage_watch[k], *reps[k], acked[11 - k]);
  int attempts2 = 0;
  for (const auto& name : all) attempts2 += get_run(*reps[0], name).attempts() > 1;
  int identical = 0;
  for (const auto& name : all) identical += result_csv(*reps[1], name) == expected;
  EXPECT_EQ(identical, static_cast<int>(all.size()));
  const bool big_whole = result_csv(*reps[1], big_run.name()) == big_expected;  // fetched again
  EXPECT_TRUE(big_whole);
  // The store's own rows: one per acknowledged request_id (the outage's
  // refused ones stored nothing), each DONE.
  direct = open_direct(uri);
  ASSERT_TRUE(direct);
  const auto rows = direct->list(0, 0, 1000);
  EXPECT_EQ(rows.size(), all.size() + 1);  // and the big one
  for (const auto& r : rows) EXPECT_EQ(r.state, server::RunStateCode::kDone) << r.id << " " << r.request_id;
  EXPECT_TRUE(direct->unfinished().empty());
  std::printf("database down %.2f s with %zu of 12 runs in flight: %d of 6 probes UNAVAILABLE, health NOT_SERVING; load: "
              "%d submissions acknowledged, %d UNAVAILABLE (slowest answer %.2f s), %zu request_ids one run each; all %zu "
              "DONE %.2f s after the restart (%d run again), results identical to capture-sim; %d of %zu watch streams "
              "ended DONE by themselves, %d resumed after UNAVAILABLE; a result fetched across the outage: %zu of %zu bytes, "
              "then %s, whole when fetched again: %s\n",
              std::chrono::duration<double>(up_at - down_at).count(), in_flight, unavailable, load_ok, load_unavailable,
              slowest, load_names.size(), all.size(), done_after, attempts2, watch_done, watched.size() + 2, watch_resumed,
              big_csv.size(), big_expected.size(), big_st.ok() ? "OK" : big_st.error_message().c_str(),
              big_whole ? "yes" : "no");
  v1::Run after;
  EXPECT_TRUE(submit(*reps[0], sc, "after", &after).ok());
  EXPECT_EQ(wait_end(*reps[1], after.name()).state(), v1::Run::DONE);
  for (auto& r : reps) r->stop(SIGTERM);
}

/// Every replica answers for every run: WatchRun and GetRunResult of a run
/// another replica executes, the same request_id on two replicas, a sweep.
TEST_F(Replicas, AnyReplicaAnswersForEveryRun) {
  const std::string dir = test::temp_dir("replicas_cross");
  const v1::Scenario sc = short_paced(1.0);
  const std::string expected = sim_csv(sc, dir + "/sim");
  // No fault here: leases of 5 s, so a loaded machine's late renewal never re-runs a run (attempt 1 below).
  auto a = replica(dir, uri, "a", {}, "5");
  auto b = replica(dir, uri, "b", {}, "5");
  ASSERT_TRUE(a->start());
  ASSERT_TRUE(b->start());
  // The same request_id to both, at once: one run.
  v1::Run ra, rb;
  grpc::Status sa, sb;
  std::thread ta([&] { sa = submit(*a, sc, "same", &ra); });
  std::thread tb([&] { sb = submit(*b, sc, "same", &rb); });
  ta.join();
  tb.join();
  ASSERT_TRUE(sa.ok()) << sa.error_message();
  ASSERT_TRUE(sb.ok()) << sb.error_message();
  EXPECT_EQ(ra.name(), rb.name());
  v1::Scenario other = sc;
  other.mutable_sim()->set_duration(0.5);
  v1::Run rc;
  EXPECT_EQ(submit(*b, other, "same", &rc).error_code(), grpc::StatusCode::ALREADY_EXISTS);
  // WatchRun on each replica: both see it through to DONE, whichever runs it.
  std::vector<std::string> kinds[2];
  v1::RunUpdate last[2];
  std::vector<std::thread> watchers;
  for (int k = 0; k < 2; ++k)
    watchers.emplace_back([&, k] {
      test::ServerProcess& s = k == 0 ? *a : *b;
      v1::WatchRunRequest w;
      w.set_name(ra.name());
      auto ctx = deadline_ctx(30);
      auto reader = s.stub().WatchRun(ctx.get(), w);
      v1::WatchRunResponse m;
      while (reader->Read(&m))
        if (m.has_update()) {
          kinds[k].push_back(m.update().event().kind());
          last[k] = m.update();
        }
      EXPECT_TRUE(reader->Finish().ok());
    });
  for (auto& t : watchers) t.join();
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(last[k].state(), v1::Run::DONE) << "watcher " << k;
    EXPECT_EQ(last[k].attempt(), 1) << "watcher " << k;
  }
  // The final update from the store (the watcher on the other replica) says what the loop's final update says.
  EXPECT_EQ(last[0].captured(), last[1].captured());
  EXPECT_EQ(last[0].max_abs_reaction_torque(), last[1].max_abs_reaction_torque());
  EXPECT_EQ(last[0].event().t(), last[1].event().t());
  EXPECT_EQ(result_csv(*a, ra.name()), expected);
  EXPECT_EQ(result_csv(*b, ra.name()), expected);
  // ListRuns on either lists it once.
  for (auto* s : {a.get(), b.get()}) {
    v1::ListRunsRequest lr;
    v1::ListRunsResponse resp;
    auto ctx = deadline_ctx();
    ASSERT_TRUE(s->stub().ListRuns(ctx.get(), lr, &resp).ok());
    EXPECT_EQ(resp.runs_size(), 1);
  }
  // A cancellation asked of the replica that does not execute the run (its renewer sees it).
  v1::Scenario slow = sc;
  slow.mutable_sim()->set_realtime_factor(0.2);  // 3 s
  v1::Run rs;
  ASSERT_TRUE(submit(*a, slow, "slow", &rs).ok());
  for (int w = 0; w < 200 && get_run(*b, rs.name()).state() != v1::Run::RUNNING; ++w)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  auto direct = open_direct(uri);
  ASSERT_TRUE(direct);
  const auto held = direct->get(rs.name().substr(5));
  ASSERT_TRUE(held && !held->lease_owner.empty());
  test::ServerProcess& not_running_it = held->lease_owner == "a" ? *b : *a;
  v1::CancelRunRequest cr;
  cr.set_name(rs.name());
  v1::Run cancelled;
  {
    auto ctx = deadline_ctx(10);
    const grpc::Status st = not_running_it.stub().CancelRun(ctx.get(), cr, &cancelled);
    EXPECT_TRUE(st.ok()) << st.error_message();
  }
  EXPECT_EQ(wait_end(*a, rs.name()).state(), v1::Run::CANCELLED);
  // A sweep submitted to one replica, watched on the other: its end and statistics, once.
  v1::Sweep sw;
  *sw.mutable_base() = sc;
  sw.mutable_base()->mutable_sim()->set_realtime_factor(0);
  sw.set_design(v1::Sweep::GRID);
  auto* p = sw.add_parameters();
  p->set_field("target.heading");
  for (double v : {0.1, 0.2, 0.3, 0.4}) p->add_values(v);
  v1::SubmitSweepRequest sreq;
  *sreq.mutable_sweep() = sw;
  sreq.set_request_id("sweep-1");
  v1::SweepRun srun;
  {
    auto ctx = deadline_ctx(10);
    const grpc::Status st = a->stub().SubmitSweep(ctx.get(), sreq, &srun);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  v1::WatchSweepRequest wsr;
  wsr.set_name(srun.name());
  auto wctx = deadline_ctx(30);
  auto wreader = b->stub().WatchSweep(wctx.get(), wsr);
  v1::WatchSweepResponse wm;
  v1::SweepRun final;
  while (wreader->Read(&wm)) final = wm.sweep();
  EXPECT_TRUE(wreader->Finish().ok());
  EXPECT_EQ(final.state(), v1::Run::DONE);
  EXPECT_EQ(final.done(), 4);
  EXPECT_GT(final.statistics().solvers_size(), 0);
  a->stop(SIGTERM);
  b->stop(SIGTERM);
}

/// A context with a deadline of `seconds` that presents `token`.
std::unique_ptr<grpc::ClientContext> as(const std::string& token, double seconds = 10) {
  auto ctx = deadline_ctx(seconds);
  ctx->AddMetadata("authorization", "Bearer " + token);
  return ctx;
}

/// The same request_id from two owners, and from one owner, at the same
/// moment on two replicas (40 rounds): the store's unique index on (owner,
/// request_id) decides across replicas.
TEST_F(Replicas, RequestIdRacesAcrossOwnersAndReplicas) {
  const std::string dir = test::temp_dir("replicas_reqid");
  const std::string tokens = dir + "/tokens";
  const std::string otto = "otto-token-0123456789abc", olga = "olga-token-0123456789abc";
  std::ofstream(tokens) << otto << " operator otto\n" << olga << " operator olga\n";
  auto a = replica(dir, uri, "a", {"--tokens", tokens}, "5");
  auto b = replica(dir, uri, "b", {"--tokens", tokens}, "5");
  ASSERT_TRUE(a->start());
  ASSERT_TRUE(b->start());
  v1::Scenario sc = short_paced(0);  // unpaced: the runs end at once, the rounds race the submissions only
  v1::Scenario otto_sc = sc, olga_sc = sc, otto_other = sc;
  otto_sc.set_name("otto's");
  olga_sc.set_name("olga's");
  otto_other.set_name("otto's other");
  struct Call {
    test::ServerProcess* to;
    const std::string* token;
    const v1::Scenario* sc;
    grpc::Status st;
    v1::Run run;
  };
  // Every call of a round leaves at one instant (a spin on one flag), each on its own thread.
  auto race = [](std::vector<Call>& calls, const std::string& rid) {
    std::atomic<int> ready{0};
    std::atomic<bool> go{false};
    std::vector<std::thread> ts;
    for (auto& c : calls)
      ts.emplace_back([&, rid] {
        v1::SubmitScenarioRequest req;
        *req.mutable_scenario() = *c.sc;
        req.set_request_id(rid);
        auto ctx = as(*c.token, 15);
        ++ready;
        while (!go) std::this_thread::yield();
        c.st = c.to->stub().SubmitScenario(ctx.get(), req, &c.run);
      });
    while (ready < static_cast<int>(calls.size())) std::this_thread::yield();
    go = true;
    for (auto& t : ts) t.join();
  };
  constexpr int kRounds = 40;
  auto direct = open_direct(uri);
  ASSERT_TRUE(direct);
  int mismatches = 0, collapsed = 0, separate = 0;
  std::set<std::string> names;
  for (int i = 0; i < kRounds; ++i) {
    const std::string rid = "race-" + std::to_string(i);
    // Two owners, the same request_id, each on both replicas (which replica
    // takes which alternates): one run per owner, both answers name it.
    std::vector<Call> calls = {{i % 2 ? a.get() : b.get(), &otto, &otto_sc, {}, {}},
                               {i % 2 ? b.get() : a.get(), &otto, &otto_sc, {}, {}},
                               {i % 2 ? a.get() : b.get(), &olga, &olga_sc, {}, {}},
                               {i % 2 ? b.get() : a.get(), &olga, &olga_sc, {}, {}}};
    race(calls, rid);
    for (const auto& c : calls) ASSERT_TRUE(c.st.ok()) << rid << ": " << c.st.error_code() << " " << c.st.error_message();
    EXPECT_EQ(calls[0].run.name(), calls[1].run.name()) << rid << ": otto's two submissions, two runs";
    EXPECT_EQ(calls[2].run.name(), calls[3].run.name()) << rid << ": olga's two submissions, two runs";
    EXPECT_NE(calls[0].run.name(), calls[2].run.name()) << rid << ": otto and olga share a run";
    collapsed += calls[0].run.name() == calls[1].run.name() && calls[2].run.name() == calls[3].run.name();
    separate += calls[0].run.name() != calls[2].run.name();
    EXPECT_EQ(calls[0].run.scenario_name(), "otto's") << rid;
    EXPECT_EQ(calls[2].run.scenario_name(), "olga's") << rid;
    for (const auto& c : calls) names.insert(c.run.name());
    // The stored rows say whose each is (the store's own view).
    const auto ro = direct->get(calls[0].run.name().substr(5)), rl = direct->get(calls[2].run.name().substr(5));
    ASSERT_TRUE(ro && rl) << rid;
    EXPECT_EQ(ro->owner, "otto");
    EXPECT_EQ(rl->owner, "olga");
    EXPECT_EQ(ro->request_id, rid);
    EXPECT_EQ(rl->request_id, rid);
    // One owner, one request_id, two scenarios on the two replicas at once:
    // one is stored, the other refused ALREADY_EXISTS naming the stored run.
    if (i % 4 == 0) {
      const std::string mid = "mismatch-" + std::to_string(i);
      std::vector<Call> m = {{a.get(), &otto, &otto_sc, {}, {}}, {b.get(), &otto, &otto_other, {}, {}}};
      race(m, mid);
      const int ok = m[0].st.ok() + m[1].st.ok();
      ASSERT_EQ(ok, 1) << mid << ": " << m[0].st.error_message() << " / " << m[1].st.error_message();
      const Call& won = m[0].st.ok() ? m[0] : m[1];
      const Call& lost = m[0].st.ok() ? m[1] : m[0];
      EXPECT_EQ(lost.st.error_code(), grpc::StatusCode::ALREADY_EXISTS) << lost.st.error_message();
      EXPECT_NE(lost.st.error_message().find("already used with a different scenario"), std::string::npos)
          << lost.st.error_message();
      EXPECT_NE(lost.st.error_message().find(won.run.name()), std::string::npos) << lost.st.error_message();
      ++mismatches;
      names.insert(won.run.name());
    }
  }
  // The store holds one run per (owner, request_id): 2 per round, 1 per mismatch.
  const auto rows = direct->list(0, 0, 1000);
  EXPECT_EQ(rows.size(), static_cast<std::size_t>(2 * kRounds + mismatches));
  EXPECT_EQ(names.size(), rows.size());
  std::set<std::pair<std::string, std::string>> keys;
  for (const auto& r : rows) keys.insert({r.owner, r.request_id});
  EXPECT_EQ(keys.size(), rows.size());
  // How often both replicas read "not stored yet" and the unique index refused the second insert
  // (PostgreSQL logs each refusal): the race the rounds aim at, not only the read that finds the run.
  const std::string log = pg.log_tail(std::size_t{1} << 26);
  int refused = 0;
  for (std::size_t p = 0; (p = log.find("runs_owner_request_id", p)) != std::string::npos; ++p) ++refused;
  std::printf("%d rounds of 4 simultaneous submissions (2 owners x 2 replicas, one request_id): %d collapsed to one run "
              "per owner, %d kept the owners apart; %d scenario mismatches refused ALREADY_EXISTS; %zu rows stored; "
              "the unique index refused %d concurrent inserts\n",
              kRounds, collapsed, separate, mismatches, rows.size(), refused);
  RecordProperty("index_refusals", refused);
  a->stop(SIGTERM);
  b->stop(SIGTERM);
}

}  // namespace
}  // namespace capture
