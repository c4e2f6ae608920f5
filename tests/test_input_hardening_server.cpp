// Input hardening on the server: binary
// requests, idempotency keys per owner, log lines, the disk budget.
#include <gtest/gtest.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <spdlog/sinks/ostream_sink.h>

#include <sstream>

#include "server/log.h"
#include <sqlite3.h>

#include "server/convert.h"
#include "server/store.h"
#include "capture/v1/sweep.pb.h"
#include "text/utf8.h"
#include "tests/server_process.h"

namespace capture {
namespace {

/// A message's unknown fields, to add some as a binary client would send them.
google::protobuf::UnknownFieldSet* unknown(google::protobuf::Message& m) { return m.GetReflection()->MutableUnknownFields(&m); }


using C = grpc::StatusCode;
const char* kOtto = "otto-token-0123456789abc";
const char* kOlga = "olga-token-0123456789abc";

v1::Scenario paper() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_parametric_lse.json", text, err));
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe));
  sc.mutable_sim()->set_duration(0.5);
  return sc;
}

std::unique_ptr<grpc::ClientContext> as(const char* token) {
  auto c = test::deadline_ctx();
  if (token) c->AddMetadata("authorization", std::string("Bearer ") + token);
  return c;
}

grpc::Status submit(test::ServerProcess& s, const char* token, const v1::SubmitScenarioRequest& req, v1::Run* run) {
  auto ctx = as(token);
  return s.stub().SubmitScenario(ctx.get(), req, run);
}

v1::SubmitScenarioRequest request(const v1::Scenario& sc, const std::string& request_id = "") {
  v1::SubmitScenarioRequest r;
  *r.mutable_scenario() = sc;
  r.set_request_id(request_id);
  return r;
}

// ---------------------------------------------------------------- items 8, 9 over gRPC

TEST(InputHardeningServer, BinaryRequestsWithUnknownFieldsOrEnumValuesAreRejected) {
  const std::string dir = test::temp_dir("hard_wire");
  test::ServerProcess srv(dir + "/data", -1);
  ASSERT_TRUE(srv.start());
  const v1::Scenario ok = paper();
  // Unknown field on the request itself, padded as the attack did.
  {
    auto req = request(ok);
    unknown(req)->AddLengthDelimited(999, std::string(1 << 20, 'x'));
    v1::Run run;
    const auto st = submit(srv, nullptr, req, &run);
    EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("999: unknown field (number 999) of capture.v1.SubmitScenarioRequest"),
              std::string::npos)
        << st.error_message();
  }
  // Unknown field inside the scenario: Submit rejects, Validate reports it.
  {
    v1::Scenario sc = ok;
    unknown(*sc.mutable_robot()->mutable_base())->AddVarint(31, 7);
    v1::Run run;
    const auto st = submit(srv, nullptr, request(sc), &run);
    EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("scenario.robot.base.31: unknown field"), std::string::npos) << st.error_message();
    v1::ValidateScenarioRequest vr;
    *vr.mutable_scenario() = sc;
    v1::ValidateScenarioResponse resp;
    auto ctx = test::deadline_ctx();
    ASSERT_TRUE(srv.stub().ValidateScenario(ctx.get(), vr, &resp).ok());
    EXPECT_FALSE(resp.valid());
    ASSERT_GE(resp.violations_size(), 1);
    EXPECT_EQ(resp.violations(0).field(), "robot.base.31");
  }
  // Unknown enum numbers: FREE_SHAPE and LS ran today.
  for (int which = 0; which < 2; ++which) {
    v1::Scenario sc = ok;
    if (which == 0) sc.mutable_capture()->set_method(static_cast<v1::Capture::Method>(99));
    else sc.mutable_solver()->set_kind(static_cast<v1::Solver::Kind>(-5));
    v1::Run run;
    const auto st = submit(srv, nullptr, request(sc), &run);
    EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT) << which;
    EXPECT_NE(st.error_message().find(which == 0 ? "scenario.capture.method: unknown value 99"
                                                 : "scenario.solver.kind: unknown value -5"),
              std::string::npos)
        << st.error_message();
  }
  // The other requests too.
  {
    v1::GetRunRequest g;
    g.set_name("runs/0123456789abcdef");
    unknown(g)->AddFixed32(5, 1);
    v1::Run run;
    auto ctx = test::deadline_ctx();
    const auto st = srv.stub().GetRun(ctx.get(), g, &run);
    EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT) << st.error_message();
    EXPECT_NE(st.error_message().find("5: unknown field"), std::string::npos) << st.error_message();
    v1::ListRunsRequest l;
    l.set_state(static_cast<v1::Run::State>(42));
    v1::ListRunsResponse lr;
    auto ctx2 = test::deadline_ctx();
    const auto ls = srv.stub().ListRuns(ctx2.get(), l, &lr);
    EXPECT_EQ(ls.error_code(), C::INVALID_ARGUMENT);
    EXPECT_NE(ls.error_message().find("state: unknown value 42"), std::string::npos) << ls.error_message();
  }
  // Nothing of the above was stored.
  v1::ListRunsResponse lr;
  auto ctx = test::deadline_ctx();
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), v1::ListRunsRequest{}, &lr).ok());
  EXPECT_EQ(lr.runs_size(), 0);
}

TEST(InputHardeningServer, AnOversizeRunStoredByAnOldServerStaysReadable) {
  const std::string dir = test::temp_dir("hard_oversize");
  const v1::Scenario ok = paper();
  {
    // What an old server stored from a request padded with field 999.
    std::string err;
    auto store = server::Store::open(dir + "/data", server::Store::Sync::kNormal, err);
    ASSERT_TRUE(store) << err;
    v1::Scenario padded = ok;
    // (Just under 4 MiB on the way in; the Run around it went over on the way out.)
    unknown(padded)->AddLengthDelimited(999, std::string((4 << 20) - 16, 'x'));
    server::RunRecord r;
    r.id = "00000000000000aa";
    r.scenario = padded.SerializeAsString();
    r.scenario_name = ok.name();
    r.create_time_ns = 1;
    r.owner = "local";
    int code = 0;
    ASSERT_TRUE(store->insert(r, err, code)) << err;
    ASSERT_TRUE(store->cancel_queued(r.id, 2));
    // And runs whose summaries are at their largest (256 events): 120 of them
    // make more than 4 MiB, a ListRuns page of 1000 that could never be read.
    v1::RunSummary sum;
    for (int e = 0; e < 256; ++e) {
      auto* ev = sum.add_events();
      ev->set_kind("reaction_singularity_enter");
      ev->set_detail(std::string(120, 'd'));
    }
    const std::string summary = sum.SerializeAsString();
    for (int i = 0; i < 120; ++i) {
      server::RunRecord d;
      d.id = "1000000000000" + std::to_string(100 + i);
      d.scenario = ok.SerializeAsString();
      d.create_time_ns = 3 + i;
      d.owner = "local";
      ASSERT_TRUE(store->insert(d, err, code)) << err;
      ASSERT_TRUE(store->finish(d.id, server::RunStateCode::kDone, 4 + i, summary, "", 0.5, 0, "t\n"));
    }
  }
  test::ServerProcess srv(dir + "/data", -1);
  ASSERT_TRUE(srv.start());
  v1::GetRunRequest g;
  g.set_name("runs/00000000000000aa");
  v1::Run run;
  auto ctx = test::deadline_ctx();
  const auto st = srv.stub().GetRun(ctx.get(), g, &run);
  EXPECT_TRUE(st.ok()) << st.error_code() << " " << st.error_message();
  EXPECT_EQ(run.state(), v1::Run::CANCELLED);
  EXPECT_TRUE(run.scenario().SerializeAsString() == ok.SerializeAsString())  // as this server reads it
      << run.scenario().ByteSizeLong() << " bytes, not " << ok.ByteSizeLong();
  // Every run listed, in pages under the limit.
  v1::ListRunsRequest lr;
  lr.set_page_size(1000);
  std::size_t listed = 0;
  for (int page = 0; page < 10; ++page) {
    v1::ListRunsResponse resp;
    auto c = test::deadline_ctx();
    const auto ls = srv.stub().ListRuns(c.get(), lr, &resp);
    ASSERT_TRUE(ls.ok()) << ls.error_code() << " " << ls.error_message();
    listed += resp.runs_size();
    if (resp.next_page_token().empty()) break;
    lr.set_page_token(resp.next_page_token());
  }
  EXPECT_EQ(listed, 121u);
}

// A summary stored before names had a length bound (three 1.7 MB joint names: 5 MB) broke
// ListRuns, GetRun, WatchRun and GetRunResult for every client and hid every older run. Each
// reply now carries at most kMaxSummaryReplyBytes of it, saying what it left out.
TEST(InputHardeningServer, RunsStoredWithSummariesOverTheMessageLimitStillAnswerEveryCall) {
  const std::string dir = test::temp_dir("hard_bigsummary");
  const v1::Scenario ok = paper();
  const std::string huge_id = "00000000000000cc", older_id = "00000000000000cb";
  std::string stored_summary;
  {
    std::string err;
    auto store = server::Store::open(dir + "/data", server::Store::Sync::kNormal, err);
    ASSERT_TRUE(store) << err;
    v1::RunSummary sum;
    sum.set_outcome("COMPLETED");
    sum.set_captured(true);
    sum.set_max_abs_reaction_torque(0.25);
    for (int j = 0; j < 3; ++j) sum.add_joint_names(std::string(1700000, static_cast<char>('a' + j)));
    for (int e = 0; e < 256; ++e) sum.add_events()->set_detail(std::string(120, 'd'));
    sum.add_warnings("kept if it fits");
    stored_summary = sum.SerializeAsString();
    ASSERT_GT(stored_summary.size(), 5000000u);
    int code = 0;
    for (const std::string& id : {older_id, huge_id}) {
      server::RunRecord r;
      r.id = id;
      r.scenario = ok.SerializeAsString();
      r.scenario_name = ok.name();
      r.create_time_ns = id == older_id ? 1 : 2;
      r.owner = "local";
      ASSERT_TRUE(store->insert(r, err, code)) << err;
      v1::RunSummary small;
      small.set_outcome("COMPLETED");
      ASSERT_TRUE(store->finish(id, server::RunStateCode::kDone, id == older_id ? 3 : 4,
                                id == older_id ? small.SerializeAsString() : stored_summary, "", 0.5, 0, "t\n"));
    }
  }
  const auto check_cut = [&](const v1::RunSummary& s, const char* call) {
    EXPECT_LE(s.ByteSizeLong(), server::kMaxSummaryReplyBytes) << call;
    EXPECT_TRUE(s.captured()) << call;  // the figures stay
    EXPECT_EQ(s.max_abs_reaction_torque(), 0.25) << call;
    ASSERT_GT(s.warnings_size(), 0) << call;
    EXPECT_NE(s.warnings(s.warnings_size() - 1).find("summary cut"), std::string::npos) << call;
    EXPECT_NE(s.warnings(s.warnings_size() - 1).find("joint names"), std::string::npos) << s.warnings(s.warnings_size() - 1);
  };
  {
    test::ServerProcess srv(dir + "/data", -1);
    ASSERT_TRUE(srv.start());
    // Every run listed, page by page too: the older one is not hidden behind the big one.
    for (int page_size : {0, 1}) {
      v1::ListRunsRequest lr;
      lr.set_page_size(page_size);
      std::vector<std::string> names;
      for (int page = 0; page < 4; ++page) {
        v1::ListRunsResponse resp;
        auto c = test::deadline_ctx();
        const auto ls = srv.stub().ListRuns(c.get(), lr, &resp);
        ASSERT_TRUE(ls.ok()) << ls.error_code() << " " << ls.error_message();
        for (const auto& r : resp.runs()) {
          names.push_back(r.name());
          if (r.name() == "runs/" + huge_id) check_cut(r.summary(), "ListRuns");
        }
        if (resp.next_page_token().empty()) break;
        lr.set_page_token(resp.next_page_token());
      }
      EXPECT_EQ(names, (std::vector<std::string>{"runs/" + huge_id, "runs/" + older_id})) << "page size " << page_size;
    }
    v1::GetRunRequest g;
    g.set_name("runs/" + huge_id);
    v1::Run got;
    auto c2 = test::deadline_ctx();
    const auto gs = srv.stub().GetRun(c2.get(), g, &got);
    ASSERT_TRUE(gs.ok()) << gs.error_code() << " " << gs.error_message();
    check_cut(got.summary(), "GetRun");
    EXPECT_TRUE(got.scenario().SerializeAsString() == ok.SerializeAsString());  // the scenario is not what gives way
    // The result stream ends with the cut summary; the watch of an ended run with its final update.
    v1::GetRunResultRequest rr;
    rr.set_name("runs/" + huge_id);
    auto c3 = test::deadline_ctx();
    auto reader = srv.stub().GetRunResult(c3.get(), rr);
    v1::GetRunResultResponse msg;
    bool have_summary = false;
    while (reader->Read(&msg))
      if (msg.has_summary()) {
        have_summary = true;
        check_cut(msg.summary(), "GetRunResult");
      }
    const auto fs = reader->Finish();
    ASSERT_TRUE(fs.ok()) << fs.error_code() << " " << fs.error_message();
    EXPECT_TRUE(have_summary);
    v1::WatchRunRequest w;
    w.set_name("runs/" + huge_id);
    auto c4 = test::deadline_ctx();
    auto watch = srv.stub().WatchRun(c4.get(), w);
    v1::WatchRunResponse wm;
    bool ended = false;
    while (watch->Read(&wm)) ended |= wm.has_update() && wm.update().state() == v1::Run::DONE;
    const auto ws = watch->Finish();
    ASSERT_TRUE(ws.ok()) << ws.error_code() << " " << ws.error_message();
    EXPECT_TRUE(ended);
  }
  // The stored bytes are kept as they were.
  std::string err;
  auto store = server::Store::open(dir + "/data", server::Store::Sync::kNormal, err);
  ASSERT_TRUE(store) << err;
  const auto rec = store->get(huge_id);
  ASSERT_TRUE(rec);
  EXPECT_TRUE(rec->summary == stored_summary);
}

// ---------------------------------------------------------------- item 10: request_id per owner

TEST(InputHardeningServer, RequestIdsAreScopedByOwner) {
  const std::string dir = test::temp_dir("hard_reqid");
  const std::string tokens = dir + "/tokens";
  std::filesystem::create_directories(dir);
  std::ofstream(tokens) << kOtto << " operator otto\n" << kOlga << " operator olga\n";
  test::ServerProcess srv(dir + "/data", -1, {"--tokens", tokens});
  ASSERT_TRUE(srv.start());
  const v1::Scenario a = paper();
  v1::Scenario b = a;
  b.set_name("olga's own");

  v1::Run otto_run, again, olga_run, olga_claimed;
  ASSERT_TRUE(submit(srv, kOtto, request(a, "shared-id"), &otto_run).ok());
  ASSERT_TRUE(submit(srv, kOtto, request(a, "shared-id"), &again).ok());  // a retry: the same run
  EXPECT_EQ(again.name(), otto_run.name());
  // Olga resubmits Otto's scenario with Otto's id: her own new run, not his.
  const auto st = submit(srv, kOlga, request(a, "shared-id"), &olga_run);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_NE(olga_run.name(), otto_run.name());
  // Otto claims an id first: Olga's next submission with it is hers, not ALREADY_EXISTS.
  ASSERT_TRUE(submit(srv, kOtto, request(a, "claimed-id"), &again).ok());
  const auto st2 = submit(srv, kOlga, request(b, "claimed-id"), &olga_claimed);
  ASSERT_TRUE(st2.ok()) << st2.error_code() << " " << st2.error_message();
  EXPECT_EQ(olga_claimed.scenario_name(), "olga's own");
  // Within one owner the key still guards: another scenario is ALREADY_EXISTS.
  v1::Run r;
  EXPECT_EQ(submit(srv, kOtto, request(b, "shared-id"), &r).error_code(), C::ALREADY_EXISTS);
}

TEST(InputHardeningServer, StoresWithTheOldGlobalRequestIdIndexAreMigrated) {
  const std::string dir = test::temp_dir("hard_migrate");
  {
    // The schema before: one key space for every owner.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir + "/capture.db").c_str(), &db), SQLITE_OK);
    const char* old_schema = R"(
      CREATE TABLE runs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, request_id TEXT,
        state INTEGER NOT NULL, scenario BLOB NOT NULL, scenario_name TEXT NOT NULL DEFAULT '',
        create_time_ns INTEGER NOT NULL, start_time_ns INTEGER NOT NULL DEFAULT 0,
        end_time_ns INTEGER NOT NULL DEFAULT 0, failure TEXT NOT NULL DEFAULT '',
        summary BLOB NOT NULL DEFAULT x'', attempts INTEGER NOT NULL DEFAULT 0, sim_time REAL NOT NULL DEFAULT 0,
        owner TEXT NOT NULL DEFAULT '');
      CREATE UNIQUE INDEX runs_request_id ON runs(request_id) WHERE request_id IS NOT NULL AND request_id != '';
      INSERT INTO runs (id, request_id, state, scenario, create_time_ns, owner) VALUES ('old1', 'r1', 5, x'', 1, 'otto');)";
    char* msg = nullptr;
    ASSERT_EQ(sqlite3_exec(db, old_schema, nullptr, nullptr, &msg), SQLITE_OK) << (msg ? msg : "");
    sqlite3_close(db);
  }
  for (int open = 0; open < 2; ++open) {  // the migration is safe to repeat
    std::string err;
    auto s = server::Store::open(dir, server::Store::Sync::kNormal, err);
    ASSERT_TRUE(s) << err;
    ASSERT_TRUE(s->find_by_request_id("otto", "r1"));
    EXPECT_EQ(s->find_by_request_id("otto", "r1")->id, "old1");
    if (open > 0) {  // reopened: both owners' runs, each under its own key
      ASSERT_TRUE(s->find_by_request_id("olga", "r1"));
      EXPECT_EQ(s->find_by_request_id("olga", "r1")->id, "new1");
      continue;
    }
    EXPECT_FALSE(s->find_by_request_id("olga", "r1"));
    server::RunRecord r;
    r.id = "new1";
    r.request_id = "r1";
    r.scenario = "x";
    r.create_time_ns = 2;
    r.owner = "olga";
    int code = 0;
    ASSERT_TRUE(s->insert(r, err, code)) << err;  // failed with a constraint error on the old index
    r.id = "new2";
    r.owner = "otto";
    EXPECT_FALSE(s->insert(r, err, code));
    EXPECT_EQ(code, SQLITE_CONSTRAINT);
  }
}

// ---------------------------------------------------------------- item 13: disk budget

TEST(InputHardeningServer, TheDiskBudgetAndThePerRunCapRefuseSubmissions) {
  const std::string dir = test::temp_dir("hard_disk");
  // No file system has an exabyte free: every submission is over the budget.
  test::ServerProcess srv(dir + "/data", -1, {"--max-run-mib", "1", "--min-free-mib", "1e12"});
  ASSERT_TRUE(srv.start());
  v1::Scenario big = paper();
  big.mutable_sim()->set_duration(20);
  big.mutable_sim()->set_output_rate(1000);  // ~20,000 rows x 39 columns: over 1 MiB
  v1::Run run;
  const auto st = submit(srv, nullptr, request(big), &run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("--max-run-mib"), std::string::npos) << st.error_message();
  const auto st2 = submit(srv, nullptr, request(paper()), &run);
  EXPECT_EQ(st2.error_code(), C::RESOURCE_EXHAUSTED);
  EXPECT_NE(st2.error_message().find("MiB free"), std::string::npos) << st2.error_message();
}

// ---------------------------------------------------------------- item 12: log lines

/// One line logged through server::log in `format`, as the server's logger writes it.
std::string logged(server::LogFormat format, std::string_view run_id, std::string_view msg) {
  std::string err;
  spdlog::drop("capture");
  EXPECT_TRUE(server::setup_logging("info", format, err)) << err;
  std::ostringstream out;
  auto& sinks = spdlog::default_logger()->sinks();
  sinks.clear();
  sinks.push_back(std::make_shared<spdlog::sinks::ostream_sink_mt>(out));
  // setup_logging's patterns (a new sink needs them again).
  spdlog::set_pattern(format == server::LogFormat::kJson ? R"({"time":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l",%v})"
                                                         : "%Y-%m-%dT%H:%M:%S.%e %l %v");
  server::info(run_id, msg);
  spdlog::default_logger()->flush();
  return out.str();
}

TEST(InputHardeningServer, LogLinesCannotBeForged) {
  const std::string forged =
      "QUEUED (x, request_id a\n2026-01-01T00:00:00.000 info run=ffff DONE\r\x1b[2J\x1b]0;title\x07\t\x7f\xc2\x9b"
      "\xff\xfe end\\n";
  for (auto format : {server::LogFormat::kText, server::LogFormat::kJson}) {
    const std::string line = logged(format, "run\nid", forged);
    // One line, ending in its newline; no control byte, no C1 control, no invalid UTF-8.
    ASSERT_FALSE(line.empty());
    EXPECT_EQ(line.find('\n'), line.size() - 1) << line;
    for (std::size_t i = 0; i + 1 < line.size(); ++i) {
      const unsigned char c = static_cast<unsigned char>(line[i]);
      EXPECT_TRUE(c >= 0x20 && c != 0x7f && c != 0xff && c != 0xfe) << "byte " << int(c) << " at " << i << ": " << line;
      if (c == 0xc2) {
        EXPECT_FALSE(static_cast<unsigned char>(line[i + 1]) == 0x9b) << line;
      }
    }
    if (format == server::LogFormat::kJson) {
      google::protobuf::Struct parsed;  // valid JSON, and it says what was logged
      ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(line, &parsed).ok()) << line;
      EXPECT_EQ(parsed.fields().at("run_id").string_value(), "run\nid");
      EXPECT_NE(parsed.fields().at("msg").string_value().find("request_id a\n2026"), std::string::npos);
    } else {
      EXPECT_NE(line.find("run=run\\nid"), std::string::npos) << line;
      EXPECT_NE(line.find("request_id a\\n2026"), std::string::npos) << line;
      EXPECT_NE(line.find("\\x1b[2J"), std::string::npos) << line;
      EXPECT_NE(line.find("end\\\\n"), std::string::npos) << line;  // a literal backslash-n stays apart
    }
  }
}

// ---------------------------------------------------------------- text a client receives is UTF-8

TEST(InputHardeningServer, RunsStoredWithBytesThatAreNotUtf8StillListAndKeepTheirBytes) {
  const std::string dir = test::temp_dir("hard_utf8");
  const v1::Scenario ok = paper();
  const std::string bad_joint = "j\xFFx", bad_failure = "LSEI: joint 'a\xED\xA0\x80' cross";
  {
    // What an older server stored from a URDF joint named j&#xFF;x.
    std::string err;
    auto store = server::Store::open(dir + "/data", server::Store::Sync::kNormal, err);
    ASSERT_TRUE(store) << err;
    server::RunRecord r;
    r.id = "00000000000000bb";
    r.scenario = ok.SerializeAsString();
    r.scenario_name = ok.name();
    r.create_time_ns = 1;
    r.owner = "local";
    int code = 0;
    ASSERT_TRUE(store->insert(r, err, code)) << err;
    v1::RunSummary sum;
    sum.set_outcome("FAILED");
    sum.add_joint_names("");
    sum.add_joint_names(bad_joint);
    sum.set_failure(bad_failure);
    sum.add_events()->set_detail(bad_failure);
    ASSERT_TRUE(store->finish(r.id, server::RunStateCode::kFailed, 2, sum.SerializeAsString(), bad_failure, 0.5, 0, "t\n"));
  }
  {
    test::ServerProcess srv(dir + "/data", -1);
    ASSERT_TRUE(srv.start());
    v1::ListRunsRequest lr;
    v1::ListRunsResponse resp;
    auto c = test::deadline_ctx();
    const auto ls = srv.stub().ListRuns(c.get(), lr, &resp);  // the C++ client refuses a response that is not UTF-8
    ASSERT_TRUE(ls.ok()) << ls.error_code() << " " << ls.error_message();
    ASSERT_EQ(resp.runs_size(), 1);
    const v1::Run& run = resp.runs(0);
    ASSERT_EQ(run.summary().joint_names_size(), 2);
    EXPECT_EQ(run.summary().joint_names(1), "j\xEF\xBF\xBDx");
    EXPECT_EQ(text::invalid_utf8_at(run.failure_reason()), std::string::npos);
    EXPECT_NE(run.failure_reason().find("LSEI: joint 'a"), std::string::npos) << run.failure_reason();
    EXPECT_EQ(text::invalid_utf8_at(run.summary().events(0).detail()), std::string::npos);
    v1::GetRunRequest g;
    g.set_name("runs/00000000000000bb");
    v1::Run got;
    auto c2 = test::deadline_ctx();
    const auto gs = srv.stub().GetRun(c2.get(), g, &got);
    ASSERT_TRUE(gs.ok()) << gs.error_code() << " " << gs.error_message();
    EXPECT_EQ(got.summary().joint_names(1), "j\xEF\xBF\xBDx");
  }
  // The stored bytes are kept as they were.
  std::string err;
  auto store = server::Store::open(dir + "/data", server::Store::Sync::kNormal, err);
  ASSERT_TRUE(store) << err;
  const auto rec = store->get("00000000000000bb");
  ASSERT_TRUE(rec);
  EXPECT_NE(rec->summary.find(bad_joint), std::string::npos);
  EXPECT_EQ(rec->failure, bad_failure);
}

// ---------------------------------------------------------------- sweeps: no crash, no UNKNOWN, bounded messages

TEST(InputHardeningServer, HostileSweepFieldsAreRefusedAndTheServerStaysUp) {
  const std::string dir = test::temp_dir("hard_sweepfield");
  test::ServerProcess srv(dir + "/data", -1);
  ASSERT_TRUE(srv.start());
  const auto submit_sweep = [&](const std::vector<std::string>& fields) {
    v1::SubmitSweepRequest req;
    auto* sw = req.mutable_sweep();
    *sw->mutable_base() = paper();
    sw->set_design(v1::Sweep::GRID);
    for (const auto& f : fields) {
      auto* p = sw->add_parameters();
      p->set_field(f);
      p->add_values(1.0);
    }
    v1::SweepRun out;
    auto ctx = test::deadline_ctx();
    return srv.stub().SubmitSweep(ctx.get(), req, &out);
  };
  // 30,000 characters overflowed the server's stack (SIGSEGV): refused now.
  const auto st = submit_sweep({"capture.kp" + std::string(30000, 'x')});
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("parameters[0].field"), std::string::npos) << st.error_message();
  // std::stoi threw out of the handler (UNKNOWN).
  for (const std::string idx : {"99999999999999999999", "2147483648"}) {
    const auto si = submit_sweep({"initial_state.q[" + idx + "]"});
    EXPECT_EQ(si.error_code(), C::INVALID_ARGUMENT) << idx << ": " << si.error_message();
  }
  // Many long errors: one message of at most 2 KiB, cut on a character boundary, saying so.
  std::vector<std::string> fields;
  for (int i = 0; i < 10; ++i) fields.push_back("capture." + std::string(200, 'k') + "\xC5\x81");
  const auto sm = submit_sweep(fields);
  EXPECT_EQ(sm.error_code(), C::INVALID_ARGUMENT);
  EXPECT_LE(sm.error_message().size(), 2048u);
  EXPECT_EQ(text::invalid_utf8_at(sm.error_message()), std::string::npos);
  EXPECT_NE(sm.error_message().find("message cut at 2 KiB"), std::string::npos) << sm.error_message().substr(0, 200);
  // The server is still serving.
  v1::ListRunsRequest lr;
  v1::ListRunsResponse resp;
  auto c = test::deadline_ctx();
  EXPECT_TRUE(srv.stub().ListRuns(c.get(), lr, &resp).ok());
}

}  // namespace
}  // namespace capture
