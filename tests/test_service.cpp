// capture-server as users meet it: the real binary on loopback, driven over
// gRPC and observed over DDS.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "dds/live.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "scenario/scenario_io.h"
#include "tests/server_process.h"

namespace capture {
namespace {

using test::deadline_ctx;

v1::Scenario paper(const std::string& name, double realtime_factor = 0.0, double duration = 0.0) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + name + ".json", text, err)) << err;
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe)) << fe.to_string();
  sc.mutable_sim()->set_realtime_factor(realtime_factor);
  if (duration > 0) sc.mutable_sim()->set_duration(duration);
  return sc;
}

using test::local_result;

v1::Run submit(test::ServerProcess& srv, const v1::Scenario& sc, const std::string& request_id = "",
               grpc::Status* status = nullptr) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  req.set_request_id(request_id);
  v1::Run run;
  auto ctx = deadline_ctx();
  const grpc::Status st = srv.stub().SubmitScenario(ctx.get(), req, &run);
  if (status) *status = st;
  else EXPECT_TRUE(st.ok()) << st.error_message();
  return run;
}

v1::Run get(test::ServerProcess& srv, const std::string& name) {
  v1::GetRunRequest req;
  req.set_name(name);
  v1::Run run;
  auto ctx = deadline_ctx();
  EXPECT_TRUE(srv.stub().GetRun(ctx.get(), req, &run).ok());
  return run;
}

grpc::Status cancel(test::ServerProcess& srv, const std::string& name) {
  v1::CancelRunRequest req;
  req.set_name(name);
  v1::Run out;
  auto ctx = deadline_ctx();
  return srv.stub().CancelRun(ctx.get(), req, &out);
}

bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

v1::Run wait_end(test::ServerProcess& srv, const std::string& name, double seconds = 60) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  v1::Run r;
  do {
    r = get(srv, name);
    if (terminal(r.state())) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  ADD_FAILURE() << name << " did not end within " << seconds << " s";
  return r;
}

// The run's state once it has left QUEUED (or `seconds` have passed): a
// worker picks a run up when it is free, which under load takes a while.
v1::Run::State wait_started(test::ServerProcess& srv, const std::string& name, double seconds = 30) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  v1::Run::State s = get(srv, name).state();
  while (s == v1::Run::QUEUED && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    s = get(srv, name).state();
  }
  return s;
}

std::pair<std::string, std::string> fetch(test::ServerProcess& srv, const std::string& name) {
  v1::GetRunResultRequest req;
  req.set_name(name);
  auto ctx = deadline_ctx(30);
  auto reader = srv.stub().GetRunResult(ctx.get(), req);
  v1::GetRunResultResponse msg;
  std::string csv, summary;
  while (reader->Read(&msg)) {
    if (msg.has_summary()) summary = io::summary_json(msg.summary());
    else csv += msg.csv();
  }
  EXPECT_TRUE(reader->Finish().ok());
  return {csv, summary};
}

TEST(Service, FullCycleSubmitWatchOverDdsWaitFetch) {
  test::ServerProcess srv(test::temp_dir("cycle"), 41);
  ASSERT_TRUE(srv.start());
  // The DDS reader exists before the run starts.
  std::string err;
  auto p = dds::Participant::create(srv.domain(), "", err);
  ASSERT_TRUE(p) << err;
  const dds_entity_t states = p->make_state_reader({}, 1024);
  const dds_entity_t events = p->make_event_reader();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // discovery

  const v1::Scenario sc = paper("paper_t2_0deg_free_shape_lse", 4.0);
  const v1::Run run = submit(srv, sc);
  ASSERT_EQ(run.state(), v1::Run::QUEUED);
  const std::string id = run.name().substr(5);

  std::vector<double> times;
  bool final_event = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  void* buf[64];
  dds_sample_info_t info[64];
  while (!final_event && std::chrono::steady_clock::now() < until) {
    for (auto& b : buf) b = nullptr;
    int n = dds_take(states, buf, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* s = static_cast<const capture_v1_RunState*>(buf[i]);
      if (info[i].valid_data && id == s->run_id) times.push_back(s->t);
    }
    if (n > 0) dds_return_loan(states, buf, n);
    for (auto& b : buf) b = nullptr;
    n = dds_take(events, buf, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* e = static_cast<const capture_v1_RunEvent*>(buf[i]);
      if (info[i].valid_data && id == e->run_id && e->state == capture_v1_DONE) {
        final_event = true;
        EXPECT_TRUE(e->captured);
        EXPECT_LT(e->max_abs_reaction_torque, 1e-6);
      }
    }
    if (n > 0) dds_return_loan(events, buf, n);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_TRUE(final_event);
  ASSERT_GT(times.size(), 50u);  // 3.49 s at 50 Hz: ~175 samples
  for (std::size_t i = 1; i < times.size(); ++i) ASSERT_LT(times[i - 1], times[i]) << "samples out of order at " << i;

  const v1::Run done = wait_end(srv, run.name());
  EXPECT_EQ(done.state(), v1::Run::DONE);
  EXPECT_TRUE(done.summary().captured());
  EXPECT_DOUBLE_EQ(done.progress(), 1.0);
  const auto [csv, summary] = fetch(srv, run.name());
  const auto [local_csv, local_summary] = local_result(sc);
  EXPECT_EQ(csv, local_csv);  // byte-identical to capture-sim
  EXPECT_EQ(summary, local_summary);
}

TEST(Service, SubmitIsIdempotentWithARequestId) {
  test::ServerProcess srv(test::temp_dir("idem"), 42);
  ASSERT_TRUE(srv.start());
  const v1::Scenario sc = paper("paper_t1_45deg_parametric_lse");
  const v1::Run a = submit(srv, sc, "retry-key-1");
  const v1::Run b = submit(srv, sc, "retry-key-1");
  EXPECT_EQ(a.name(), b.name());
  v1::ListRunsRequest lr;
  v1::ListRunsResponse resp;
  auto ctx = deadline_ctx();
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), lr, &resp).ok());
  EXPECT_EQ(resp.runs_size(), 1);
  grpc::Status st;
  v1::Scenario other = sc;
  other.mutable_target()->set_speed(0.2);
  submit(srv, other, "retry-key-1", &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_NE(st.error_message().find("different scenario"), std::string::npos);
}

TEST(Service, CancelRunningThenCancelFinishedIsAPreconditionFailure) {
  test::ServerProcess srv(test::temp_dir("cancel"), 43);
  ASSERT_TRUE(srv.start());
  const v1::Run run = submit(srv, paper("paper_t1_45deg_parametric_lse", 1.0));  // paced: ~7 s
  wait_started(srv, run.name());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(cancel(srv, run.name()).ok());
  const v1::Run ended = wait_end(srv, run.name(), 5);
  EXPECT_EQ(ended.state(), v1::Run::CANCELLED);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));  // prompt
  EXPECT_GT(ended.sim_time(), 0.0);
  EXPECT_LT(ended.sim_time(), 3.0);
  EXPECT_EQ(cancel(srv, run.name()).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
}

TEST(Service, FullQueueIsResourceExhausted) {
  test::ServerProcess srv(test::temp_dir("queue"), 44, {"--workers", "1", "--max-queue", "2"});
  ASSERT_TRUE(srv.start());
  const v1::Scenario slow = paper("paper_t1_45deg_parametric_lse", 1.0);
  const v1::Run first = submit(srv, slow);
  ASSERT_EQ(wait_started(srv, first.name()), v1::Run::RUNNING);
  submit(srv, slow);
  submit(srv, slow);
  grpc::Status st;
  submit(srv, slow, "", &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(st.error_message().find("queue is full"), std::string::npos);
}

TEST(Service, BadInputNamesTheFieldAndUnknownRunsAreNotFound) {
  test::ServerProcess srv(test::temp_dir("bad"), 45);
  ASSERT_TRUE(srv.start());
  v1::Scenario sc = paper("paper_t1_45deg_parametric_lse");
  sc.mutable_robot()->mutable_links(1)->set_mass(-2);
  sc.mutable_sim()->set_dt(0);
  grpc::Status st;
  submit(srv, sc, "", &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("robot.links[1].mass: must be > 0"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("sim.dt"), std::string::npos) << st.error_message();

  v1::ValidateScenarioRequest vr;
  *vr.mutable_scenario() = sc;
  v1::ValidateScenarioResponse vresp;
  auto c1 = deadline_ctx();
  ASSERT_TRUE(srv.stub().ValidateScenario(c1.get(), vr, &vresp).ok());
  EXPECT_FALSE(vresp.valid());
  EXPECT_EQ(vresp.violations_size(), 2);
  EXPECT_EQ(vresp.warnings_size(), 0);
  // A robot file from elsewhere: valid, with what loading it assumed.
  {
    v1::Scenario field;
    std::string err;
    const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/field/";
    ASSERT_TRUE(io::load_scenario_file(dir + "spart_sc3dof_free_shape_lse_xy_z.json", field, err)) << err;
    io::FieldError fe;
    ASSERT_TRUE(io::resolve_urdf_file(field, dir, std::string(CAPTURE_SOURCE_DIR) + "/robots", fe)) << fe.to_string();
    v1::ValidateScenarioRequest wr;
    *wr.mutable_scenario() = field;
    v1::ValidateScenarioResponse wresp;
    auto cw = deadline_ctx();
    ASSERT_TRUE(srv.stub().ValidateScenario(cw.get(), wr, &wresp).ok());
    EXPECT_TRUE(wresp.valid());
    ASSERT_EQ(wresp.warnings_size(), 3);
    EXPECT_EQ(wresp.warnings(0).field(), "robot.urdf");
    EXPECT_NE(wresp.warnings(0).description().find("no <limit>: loaded as unlimited"), std::string::npos)
        << wresp.warnings(0).description();
  }

  v1::GetRunRequest gr;
  gr.set_name("runs/doesnotexist");
  v1::Run r;
  auto c2 = deadline_ctx();
  EXPECT_EQ(srv.stub().GetRun(c2.get(), gr, &r).error_code(), grpc::StatusCode::NOT_FOUND);
  gr.set_name("nonsense");
  auto c3 = deadline_ctx();
  EXPECT_EQ(srv.stub().GetRun(c3.get(), gr, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // Over the message size limit.
  v1::SubmitScenarioRequest big;
  *big.mutable_scenario() = paper("paper_t1_45deg_parametric_lse");
  big.mutable_scenario()->set_name(std::string(5 << 20, 'x'));
  auto c4 = deadline_ctx();
  EXPECT_EQ(srv.stub().SubmitScenario(c4.get(), big, &r).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  // A NUL in request_id (PostgreSQL's text refuses it): a clear refusal on every backend, never UNAVAILABLE.
  v1::SubmitScenarioRequest nul;
  *nul.mutable_scenario() = paper("paper_t1_45deg_parametric_lse");
  nul.set_request_id(std::string("a\0b", 3));
  auto c5 = deadline_ctx();
  const grpc::Status sn = srv.stub().SubmitScenario(c5.get(), nul, &r);
  EXPECT_EQ(sn.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(sn.error_message().find("request_id"), std::string::npos) << sn.error_message();
}

TEST(Service, RunawayRunsStopAtTheWallClockBudget) {
  test::ServerProcess srv(test::temp_dir("budget"), 51, {"--max-run-seconds", "0.5"});
  ASSERT_TRUE(srv.start());
  const v1::Run run = submit(srv, paper("paper_t1_45deg_parametric_lse", 1.0));  // paced: 7 s of wall time
  const v1::Run r = wait_end(srv, run.name(), 10);
  EXPECT_EQ(r.state(), v1::Run::FAILED);
  EXPECT_NE(r.failure_reason().find("wall-clock budget"), std::string::npos) << r.failure_reason();
  EXPECT_LT(r.sim_time(), 2.0);
  // The server goes on serving (a short run, well within the budget even under ASan).
  const v1::Run next = submit(srv, paper("paper_t1_45deg_free_shape_lse", 0.0, 0.05));
  EXPECT_EQ(wait_end(srv, next.name()).state(), v1::Run::DONE);
}

TEST(Service, HealthAnswersServing) {
  test::ServerProcess srv(test::temp_dir("health"), 46);
  ASSERT_TRUE(srv.start());
  auto stub = grpc::health::v1::Health::NewStub(srv.channel());
  for (const char* service : {"", "capture.v1.CaptureService"}) {
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    auto ctx = deadline_ctx();
    ASSERT_TRUE(stub->Check(ctx.get(), req, &resp).ok());
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  }
}

/// A free loopback TCP port (bound then released).
int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

TEST(Service, ProbePortServesHealthOnly) {
  const std::string probe = "127.0.0.1:" + std::to_string(free_port());
  test::ServerProcess srv(test::temp_dir("probe"), 50, {"--health-listen", probe});
  ASSERT_TRUE(srv.start());
  auto ch = grpc::CreateChannel(probe, grpc::InsecureChannelCredentials());
  auto health = grpc::health::v1::Health::NewStub(ch);
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  auto c1 = deadline_ctx();
  ASSERT_TRUE(health->Check(c1.get(), req, &resp).ok());
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  auto api = v1::CaptureService::NewStub(ch);
  v1::ListRunsRequest lr;
  v1::ListRunsResponse lresp;
  auto c2 = deadline_ctx();
  EXPECT_EQ(api->ListRuns(c2.get(), lr, &lresp).error_code(), grpc::StatusCode::UNIMPLEMENTED);
}

TEST(Service, RestartAfterKill9CompletesEveryAcknowledgedRunWithTheSameResults) {
  const std::string dir = test::temp_dir("restart");
  std::vector<std::pair<std::string, v1::Scenario>> runs;
  {
    test::ServerProcess srv(dir, 47, {"--workers", "1"});
    ASSERT_TRUE(srv.start());
    // Paced so that one is running and the others are queued at the kill.
    for (const char* name : {"paper_t1_45deg_free_shape_lse", "paper_t2_0deg_parametric_lse", "paper_t2_0deg_free_shape_ls"}) {
      const v1::Scenario sc = paper(name, 8.0);
      runs.emplace_back(submit(srv, sc).name(), sc);
    }
    ASSERT_EQ(wait_started(srv, runs[0].first), v1::Run::RUNNING);
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    ASSERT_EQ(get(srv, runs[0].first).state(), v1::Run::RUNNING);
    srv.stop(SIGKILL);
  }
  test::ServerProcess again(dir, 47, {"--workers", "2"});
  ASSERT_TRUE(again.start());
  for (const auto& [name, sc] : runs) {
    const v1::Run r = wait_end(again, name);
    EXPECT_EQ(r.state(), v1::Run::DONE) << name;
    const auto [csv, summary] = fetch(again, name);
    const auto [local_csv, local_summary] = local_result(sc);
    EXPECT_EQ(csv, local_csv) << name;
    EXPECT_EQ(summary, local_summary) << name;
  }
  EXPECT_GE(get(again, runs[0].first).attempts(), 2);  // it was running at the kill
  v1::ListRunsRequest lr;
  v1::ListRunsResponse resp;
  auto ctx = deadline_ctx();
  ASSERT_TRUE(again.stub().ListRuns(ctx.get(), lr, &resp).ok());
  EXPECT_EQ(resp.runs_size(), 3);  // none duplicated
}

TEST(Service, LateJoiningDdsReaderSeesTheFinalEvent) {
  const std::string dir = test::temp_dir("late");
  test::ServerProcess srv(dir, 48);
  ASSERT_TRUE(srv.start());
  const v1::Run run = submit(srv, paper("paper_t1_45deg_free_shape_lse"));
  ASSERT_EQ(wait_end(srv, run.name()).state(), v1::Run::DONE);
  auto final_event_seen = [&](int domain) {
    std::string err;
    auto p = dds::Participant::create(domain, "", err);
    EXPECT_TRUE(p) << err;
    const dds_entity_t events = p->make_event_reader();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    void* buf[16];
    dds_sample_info_t info[16];
    while (std::chrono::steady_clock::now() < until) {
      for (auto& b : buf) b = nullptr;
      const int n = dds_take(events, buf, info, 16, 16);
      bool seen = false;
      for (int i = 0; i < n; ++i) {
        const auto* e = static_cast<const capture_v1_RunEvent*>(buf[i]);
        seen |= info[i].valid_data && run.name().substr(5) == e->run_id && e->state == capture_v1_DONE && e->captured;
      }
      if (n > 0) dds_return_loan(events, buf, n);
      if (seen) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  };
  EXPECT_TRUE(final_event_seen(48));
  // Transient-local data dies with its writer: a restarted server republishes.
  srv.stop(SIGTERM);
  ASSERT_TRUE(srv.start());
  EXPECT_TRUE(final_event_seen(48));
}

// What an event reader of the server's domain receives, per run id: the
// state of its last sample with data, and every instance state its samples
// came with (unregistered: NOT_ALIVE_NO_WRITERS, on the unread last sample or
// on one without data; disposed: NOT_ALIVE_DISPOSED).
struct EventLog {
  std::map<std::string, capture_v1_RunStateKind> last;
  std::map<std::string, std::set<dds_instance_state_t>> instance;
  bool has(const std::string& id, capture_v1_RunStateKind s) const {
    auto it = last.find(id);
    return it != last.end() && it->second == s;
  }
  bool in(const std::string& id, dds_instance_state_t s) const {
    auto it = instance.find(id);
    return it != instance.end() && it->second.count(s) > 0;
  }
  /// For a failure message: "<id>: last state S, instance states a b".
  std::string describe(const std::string& id) const {
    std::string d = id + ": last state " + (last.count(id) ? std::to_string(last.at(id)) : std::string("none")) +
                    ", instance states";
    if (instance.count(id))
      for (dds_instance_state_t s : instance.at(id)) d += " " + std::to_string(s);
    return d;
  }
};

/// Takes from `events` until `done(log)` holds or 10 s have passed.
template <class Done>
EventLog take_events(dds_entity_t events, EventLog log, Done done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  void* buf[16];
  dds_sample_info_t info[16];
  while (!done(log) && std::chrono::steady_clock::now() < until) {
    for (auto& b : buf) b = nullptr;
    const int n = dds_take(events, buf, info, 16, 16);
    for (int i = 0; i < n; ++i) {
      const auto* e = static_cast<const capture_v1_RunEvent*>(buf[i]);
      if (info[i].valid_data) log.last[e->run_id] = e->state;
      log.instance[e->run_id].insert(info[i].instance_state);
    }
    if (n > 0) dds_return_loan(events, buf, n);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return log;
}

// The retention bound (--dds-retained-runs 2). One run keeps running (paced)
// while four short ones end one after the other. A reader present all along
// sees the two oldest ended runs unregistered when the third and fourth end,
// never disposed, and nothing else dropped. A late-joining reader
// (transient-local) receives the running run and the last two ended ones, not
// the older two. Cancelled, the running run is the last to end; a restarted
// server republishes the two that ended last. Each reader's absences are
// final, not timed: the reader is reliable and receives one writer's samples
// in the order written, and those of the older runs were written before the
// ones it waits for.
TEST(Service, DdsKeepsTheLastEndedRunsForLateJoinersAndUnregistersTheOlderOnes) {
  constexpr int kDomain = 199;
  test::ServerProcess srv(test::temp_dir("retained"), kDomain, {"--workers", "2", "--dds-retained-runs", "2"});
  ASSERT_TRUE(srv.start());
  std::string err;
  auto early = dds::Participant::create(kDomain, "", err);
  ASSERT_TRUE(early) << err;
  const dds_entity_t all_along = early->make_event_reader();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // discovery

  const v1::Run running = submit(srv, paper("paper_t1_45deg_parametric_lse", 0.25));  // paced: ~28 s, cancelled
  ASSERT_EQ(wait_started(srv, running.name()), v1::Run::RUNNING);
  const std::string a = running.name().substr(5);
  std::vector<std::string> ended;
  for (int k = 0; k < 4; ++k) {
    const v1::Run r = submit(srv, paper("paper_t1_45deg_free_shape_lse", 0.0, 0.5));
    ASSERT_EQ(wait_end(srv, r.name()).state(), v1::Run::DONE);
    ended.push_back(r.name().substr(5));
  }

  // The running run's last event is RUNNING: the submission publishes QUEUED before a worker can
  // start the run (once it came after, and a running run read QUEUED until its next event).
  auto waiting = [&](const EventLog& l) { return l.has(a, capture_v1_RUNNING); };
  const EventLog seen = take_events(all_along, {}, [&](const EventLog& l) {
    return waiting(l) && l.has(ended[2], capture_v1_DONE) && l.has(ended[3], capture_v1_DONE) &&
           l.in(ended[0], DDS_IST_NOT_ALIVE_NO_WRITERS) && l.in(ended[1], DDS_IST_NOT_ALIVE_NO_WRITERS);
  });
  EXPECT_TRUE(waiting(seen)) << seen.describe(a);
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(seen.has(ended[k], capture_v1_DONE)) << seen.describe(ended[k]);
  EXPECT_TRUE(seen.in(ended[0], DDS_IST_NOT_ALIVE_NO_WRITERS)) << seen.describe(ended[0]);
  EXPECT_TRUE(seen.in(ended[1], DDS_IST_NOT_ALIVE_NO_WRITERS)) << seen.describe(ended[1]);
  for (const auto& [id, states] : seen.instance) {
    if (id != ended[0] && id != ended[1]) EXPECT_EQ(states, std::set<dds_instance_state_t>{DDS_IST_ALIVE}) << id;
    EXPECT_EQ(states.count(DDS_IST_NOT_ALIVE_DISPOSED), 0u) << id << " disposed";
  }
  early.reset();  // its domain with it: the next participant is a late joiner

  auto late_joiner = [&](auto done) {
    auto p = dds::Participant::create(kDomain, "", err);
    EXPECT_TRUE(p) << err;
    return p ? take_events(p->make_event_reader(), {}, done) : EventLog{};
  };
  EventLog late = late_joiner([&](const EventLog& l) {
    return waiting(l) && l.has(ended[2], capture_v1_DONE) && l.has(ended[3], capture_v1_DONE);
  });
  EXPECT_TRUE(waiting(late)) << late.describe(a);
  EXPECT_TRUE(late.has(ended[2], capture_v1_DONE)) << late.describe(ended[2]);
  EXPECT_TRUE(late.has(ended[3], capture_v1_DONE)) << late.describe(ended[3]);
  EXPECT_EQ(late.last.count(ended[0]) + late.last.count(ended[1]), 0u) << "an unregistered run reached a late joiner";

  ASSERT_TRUE(cancel(srv, running.name()).ok());
  ASSERT_EQ(wait_end(srv, running.name(), 5).state(), v1::Run::CANCELLED);
  srv.stop(SIGTERM);
  ASSERT_TRUE(srv.start());
  late = late_joiner([&](const EventLog& l) { return l.has(ended[3], capture_v1_DONE) && l.has(a, capture_v1_CANCELLED); });
  EXPECT_TRUE(late.has(ended[3], capture_v1_DONE)) << late.describe(ended[3]);
  EXPECT_TRUE(late.has(a, capture_v1_CANCELLED)) << late.describe(a);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(late.last.count(ended[k]), 0u) << "ended run " << k << " republished";
}

TEST(Service, DdsReadersThatComeAndGoNeverSlowOrStopTheRun) {
  test::ServerProcess srv(test::temp_dir("readers"), 53, {"--dds-reliable"});
  ASSERT_TRUE(srv.start());
  const v1::Run run = submit(srv, paper("paper_t1_45deg_parametric_lse", 2.0));  // 6.985 s simulated, ~3.5 s wall
  std::atomic<bool> stop{false};
  std::thread churn([&] {
    // Participants with readers appear and vanish; some read, some never do.
    for (int i = 0; !stop; ++i) {
      std::string err;
      auto p = dds::Participant::create(srv.domain(), "", err);
      if (!p) continue;
      dds::QosOptions q;
      q.state_reliable = i % 2 == 0;
      const dds_entity_t r = p->make_state_reader(q, 4);
      p->make_event_reader();
      std::this_thread::sleep_for(std::chrono::milliseconds(50 + 37 * (i % 5)));
      if (i % 3 == 0) {
        void* buf[4] = {};
        dds_sample_info_t info[4];
        const int n = dds_take(r, buf, info, 4, 4);
        if (n > 0) dds_return_loan(r, buf, n);
      }
    }
  });
  const v1::Run done = wait_end(srv, run.name(), 30);
  stop = true;
  churn.join();
  ASSERT_EQ(done.state(), v1::Run::DONE);
  const double wall = (done.end_time().seconds() - done.start_time().seconds()) +
                      (done.end_time().nanos() - done.start_time().nanos()) * 1e-9;
  EXPECT_LT(wall, 6.985 / 2.0 * 1.25) << "the run took " << wall << " s of wall time at realtime factor 2";
  EXPECT_GT(wall, 6.985 / 2.0 * 0.95);
}

TEST(Service, WatchRunStreamsSamplesAndEndsWithTheFinalUpdate) {
  test::ServerProcess srv(test::temp_dir("watch"), 49);
  ASSERT_TRUE(srv.start());
  const v1::Run run = submit(srv, paper("paper_t1_45deg_free_shape_lse", 8.0));
  v1::WatchRunRequest req;
  req.set_name(run.name());
  req.set_max_rate(20);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto reader = srv.stub().WatchRun(&ctx, req);
  v1::WatchRunResponse msg;
  int samples = 0;
  double last_t = -1;
  v1::Run::State last_state = v1::Run::STATE_UNSPECIFIED;
  while (reader->Read(&msg)) {
    if (msg.has_sample()) {
      ++samples;
      EXPECT_GT(msg.sample().t(), last_t);
      last_t = msg.sample().t();
      EXPECT_EQ(msg.sample().q_size(), 3);
    } else {
      last_state = msg.update().state();
    }
  }
  EXPECT_TRUE(reader->Finish().ok());
  EXPECT_EQ(last_state, v1::Run::DONE);
  EXPECT_GT(samples, 40);   // 3.49 s at 20 Hz ~ 70
  EXPECT_LT(samples, 100);  // decimated, not every step
}

TEST(Service, WatchingAQueuedRunWhileItIsCancelledEndsWithTheCancellation) {
  // One worker, held by a long paced run: every other submission stays
  // queued. Each round submits one, then races a WatchRun against a
  // CancelRun (and a second CancelRun); every watch must end with the
  // final CANCELLED update, never with a stale QUEUED one.
  test::ServerProcess srv(test::temp_dir("watchcancel"), 54, {"--workers", "1"});
  ASSERT_TRUE(srv.start());
  const v1::Run blocker = submit(srv, paper("paper_t1_45deg_parametric_lse", 1.0));
  ASSERT_EQ(wait_started(srv, blocker.name()), v1::Run::RUNNING);
  constexpr int kRounds = 30;
  for (int round = 0; round < kRounds; ++round) {
    const v1::Run run = submit(srv, paper("paper_t2_0deg_free_shape_lse"));
    v1::Run::State last = v1::Run::STATE_UNSPECIFIED;
    grpc::Status watch_status;
    std::thread watcher([&] {
      if (round % 3 == 1) std::this_thread::sleep_for(std::chrono::microseconds(200 * (round % 7)));
      v1::WatchRunRequest req;
      req.set_name(run.name());
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      auto reader = srv.stub().WatchRun(&ctx, req);
      v1::WatchRunResponse msg;
      while (reader->Read(&msg))
        if (msg.has_update()) last = msg.update().state();
      watch_status = reader->Finish();
    });
    if (round % 3 == 2) std::this_thread::sleep_for(std::chrono::microseconds(150 * (round % 5)));
    grpc::Status second;
    std::thread again([&] { second = cancel(srv, run.name()); });
    const grpc::Status first = cancel(srv, run.name());
    again.join();
    watcher.join();
    EXPECT_TRUE(first.ok() || first.error_code() == grpc::StatusCode::FAILED_PRECONDITION) << first.error_message();
    EXPECT_TRUE(second.ok() || second.error_code() == grpc::StatusCode::FAILED_PRECONDITION) << second.error_message();
    EXPECT_TRUE(first.ok() || second.ok()) << "round " << round;
    EXPECT_TRUE(watch_status.ok()) << round << ": " << watch_status.error_message();
    EXPECT_EQ(last, v1::Run::CANCELLED) << "round " << round;
    EXPECT_EQ(get(srv, run.name()).state(), v1::Run::CANCELLED) << "round " << round;
  }
  EXPECT_EQ(get(srv, blocker.name()).state(), v1::Run::RUNNING);  // the worker was busy throughout
}

}  // namespace
TEST(Service, ARunCancelledWhileQueuedHasAResultOfTheSameShape) {
  // One worker, held by a paced run: the second run is cancelled before it
  // starts. Its result is the header its engine writes and a CANCELLED
  // summary, as a run cancelled mid-way has, never a stream without a summary.
  test::ServerProcess srv(test::temp_dir("queuedresult"), 55, {"--workers", "1"});
  ASSERT_TRUE(srv.start());
  const v1::Run blocker = submit(srv, paper("paper_t1_45deg_parametric_lse", 1.0));
  // The one worker holds the paced run before the second is submitted, so
  // the second surely waits in the queue (under sanitizers the worker may
  // take longer to pick the first up than the client takes to submit).
  ASSERT_EQ(wait_started(srv, blocker.name()), v1::Run::RUNNING);
  const v1::Run run = submit(srv, paper("paper_t2_0deg_free_shape_lse"));
  ASSERT_TRUE(cancel(srv, run.name()).ok());
  ASSERT_EQ(wait_end(srv, run.name(), 10).state(), v1::Run::CANCELLED);
  EXPECT_EQ(get(srv, blocker.name()).state(), v1::Run::RUNNING) << "the cancelled run never had a worker";
  const auto [csv, summary] = fetch(srv, run.name());
  EXPECT_EQ(csv, io::csv_header(3) + "\n") << "the header, no rows";
  EXPECT_NE(summary.find("\"outcome\": \"CANCELLED\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("planar/1"), std::string::npos) << summary;
}

}  // namespace capture
