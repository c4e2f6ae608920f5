// Several capture-server replicas (real processes) on one real
// PostgreSQL (a throw-away cluster on loopback, tests/pg_cluster.h): a replica
// killed (-9) mid-run loses nothing and completes nothing twice; a database
// restart fails submissions UNAVAILABLE and completes what was acknowledged;
// every replica answers for every run (WatchRun, GetRunResult, idempotency,
// sweeps). Results are compared with capture-sim's own files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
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

/// Three replicas, 60 runs round-robin, kill -9 of one while it executes runs.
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
  for (int i = 1; i < 3; ++i) reps[i]->stop(SIGTERM);
}

/// PostgreSQL stopped and started again while runs are in flight.
TEST_F(Replicas, DatabaseRestartFailsSubmitsUnavailableAndCompletesTheAcknowledged) {
  const std::string dir = test::temp_dir("replicas_dbrestart");
  const v1::Scenario sc = short_paced(1.0);  // 0.6 s each
  const std::string expected = sim_csv(sc, dir + "/sim");
  std::vector<std::unique_ptr<test::ServerProcess>> reps;
  for (int i = 0; i < 2; ++i) {
    reps.push_back(replica(dir, uri, "d" + std::to_string(i)));
    ASSERT_TRUE(reps.back()->start());
  }
  std::vector<std::string> acked;
  for (int i = 0; i < 12; ++i) {
    v1::Run run;
    ASSERT_TRUE(submit(*reps[i % 2], sc, "d-" + std::to_string(i), &run).ok());
    acked.push_back(run.name());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // some are running
  auto direct = open_direct(uri);
  ASSERT_TRUE(direct);
  const std::size_t in_flight = direct->list(static_cast<int>(server::RunStateCode::kRunning), 0, 100).size();
  direct.reset();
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
  bool not_serving = false;
  for (int w = 0; w < 40 && !not_serving; ++w) {
    grpc::health::v1::HealthCheckRequest hr;
    grpc::health::v1::HealthCheckResponse hresp;
    auto stub = grpc::health::v1::Health::NewStub(reps[0]->channel());
    auto ctx = deadline_ctx(2);
    if (stub->Check(ctx.get(), hr, &hresp).ok())
      not_serving = hresp.status() == grpc::health::v1::HealthCheckResponse::NOT_SERVING;
    if (!not_serving) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(not_serving) << "health did not follow the store";
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ASSERT_TRUE(pg.start(pg_err)) << pg_err;  // the same data, the same port
  const auto up_at = std::chrono::steady_clock::now();
  // Both replicas alive (no crash), everything acknowledged before completes.
  int status = 0;
  for (auto& r : reps) EXPECT_FALSE(r->wait_exit(0.1, status)) << "a replica exited during the outage";
  for (std::size_t i = 0; i < acked.size(); ++i) {
    const v1::Run r = wait_end(*reps[i % 2], acked[i], 60);
    EXPECT_EQ(r.state(), v1::Run::DONE) << acked[i] << " " << r.failure_reason();
  }
  const double done_after = std::chrono::duration<double>(std::chrono::steady_clock::now() - up_at).count();
  int attempts2 = 0;
  for (const auto& name : acked) attempts2 += get_run(*reps[0], name).attempts() > 1;
  for (const auto& name : acked) EXPECT_EQ(result_csv(*reps[1], name), expected) << name;
  std::printf("database down %.2f s with %zu of 12 runs in flight: %d of 6 submissions UNAVAILABLE, health NOT_SERVING; "
              "all 12 DONE %.2f s after the restart (%d run again), results identical to capture-sim\n",
              std::chrono::duration<double>(up_at - down_at).count(), in_flight, unavailable, done_after, attempts2);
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

}  // namespace
}  // namespace capture
