// Campaigns through the real capture-server on loopback. A sweep's
// samples are ordinary runs; its statistics are those of io::sweep_statistics
// over the samples' summaries computed here, in process, with the engine
// (byte-identical JSON), and with capture-sim sweep's statistics.json.
#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "scenario/statistics.h"
#include "scenario/sweep.h"
#include "tests/heavy.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

namespace capture {
namespace {

using test::deadline_ctx;

const char* kOperator = "operator-token-0123456789";
const char* kOperator2 = "operator2-token-0123456789";
const char* kViewer = "viewer-token-0123456789";
const char* kAdmin = "admin-token-0123456789";

v1::Scenario paper(const std::string& name) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + name + ".json", text, err)) << err;
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, sc, fe)) << fe.to_string();
  return sc;
}

v1::SweepParameter* param(v1::Sweep& sw, const std::string& field, v1::SweepParameter::Distribution d) {
  auto* p = sw.add_parameters();
  p->set_field(field);
  p->set_distribution(d);
  return p;
}

/// A small planar Monte Carlo campaign: the paper's 0-degree free-shape case,
/// 6 s (capture near 3.5 s, then the 1 s hold), gains and target speed drawn.
/// Some samples capture and hold, others do not within the 6 s.
v1::Sweep campaign(int samples, double realtime_factor = 0.0, double duration = 6.0) {
  v1::Sweep sw;
  *sw.mutable_base() = paper("paper_t2_0deg_free_shape_lse");
  sw.mutable_base()->mutable_sim()->set_duration(duration);
  sw.mutable_base()->mutable_sim()->set_realtime_factor(realtime_factor);
  sw.set_design(v1::Sweep::MONTE_CARLO);
  sw.set_seed(20261217);
  sw.set_samples(samples);
  auto* kp = param(sw, "capture.kp", v1::SweepParameter::NORMAL);
  kp->set_mean(7.7);
  kp->set_sigma(2.0);
  kp->set_truncation(3.0);
  auto* kd = param(sw, "capture.kd", v1::SweepParameter::UNIFORM);
  kd->set_min(1.0);
  kd->set_max(8.0);
  auto* speed = param(sw, "target.speed", v1::SweepParameter::CHOICE);
  for (double v : {0.05, 0.1, 0.2}) speed->add_values(v);
  return sw;
}

/// The statistics capture-sim sweep computes for the same sweep, in process:
/// every (point, solver) run with the engine, then io::sweep_statistics.
v1::SweepStatistics local_statistics(v1::Sweep sw, std::vector<v1::RunSummary>* summaries = nullptr) {
  EXPECT_TRUE(io::prepare_sweep(sw, "", "").empty());
  std::vector<io::PointResult> results;
  for (long k = 0; k < io::sweep_size(sw); ++k)
    for (int j = 0; j < io::sweep_solver_count(sw); ++j) {
      v1::Scenario sc;
      std::string err;
      EXPECT_TRUE(io::point_scenario(sw, k, j, sc, err)) << err;
      const Scenario core = io::to_core(sc);
      Simulator sim(core);
      SimulationSink none;
      results.push_back({k, j, io::to_proto(sim.run(none), core)});
      if (summaries) summaries->push_back(results.back().summary);
    }
  return io::sweep_statistics(sw, results);
}

grpc::Status submit(test::ServerProcess& srv, const v1::Sweep& sw, v1::SweepRun* out, const std::string& request_id = "",
                    const char* token = nullptr) {
  v1::SubmitSweepRequest req;
  *req.mutable_sweep() = sw;
  req.set_request_id(request_id);
  auto ctx = deadline_ctx(30);
  if (token) ctx->AddMetadata("authorization", std::string("Bearer ") + token);
  return srv.stub().SubmitSweep(ctx.get(), req, out);
}

v1::SweepRun get_sweep(test::ServerProcess& srv, const std::string& name) {
  v1::GetSweepRequest req;
  req.set_name(name);
  v1::SweepRun s;
  auto ctx = deadline_ctx();
  const grpc::Status st = srv.stub().GetSweep(ctx.get(), req, &s);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return s;
}

/// WatchSweep to the end: every message, in order. The deadline only bounds a hang: the 50-sample
/// campaign takes ~30 s of it under ASan on 2 idle cores and timed out at 60 s on a loaded machine.
std::vector<v1::WatchSweepResponse> watch(test::ServerProcess& srv, const std::string& name, double seconds = 300) {
  v1::WatchSweepRequest req;
  req.set_name(name);
  auto ctx = deadline_ctx(seconds);
  auto reader = srv.stub().WatchSweep(ctx.get(), req);
  std::vector<v1::WatchSweepResponse> out;
  v1::WatchSweepResponse msg;
  while (reader->Read(&msg)) out.push_back(msg);
  const grpc::Status st = reader->Finish();
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out;
}

std::vector<v1::Run> sweep_runs(test::ServerProcess& srv, const std::string& sweep) {
  std::vector<v1::Run> runs;
  v1::ListRunsRequest req;
  req.set_sweep(sweep);
  req.set_page_size(20);  // more than one page
  do {
    v1::ListRunsResponse resp;
    auto ctx = deadline_ctx();
    const grpc::Status st = srv.stub().ListRuns(ctx.get(), req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    if (!st.ok()) break;
    runs.insert(runs.end(), resp.runs().begin(), resp.runs().end());
    req.set_page_token(resp.next_page_token());
  } while (!req.page_token().empty());
  return runs;
}

long count_runs(test::ServerProcess& srv) {
  v1::ListRunsRequest req;
  req.set_page_size(1000);
  v1::ListRunsResponse resp;
  auto ctx = deadline_ctx();
  EXPECT_TRUE(srv.stub().ListRuns(ctx.get(), req, &resp).ok());
  return resp.runs_size();
}

TEST(SweepService, FiftySeededSamplesGiveTheStatisticsOfTheLocalRunsByteForByte) {
  const v1::Sweep sw = campaign(50);
  std::vector<v1::RunSummary> local_summaries;
  const v1::SweepStatistics local = local_statistics(sw, &local_summaries);
  ASSERT_EQ(local.solvers_size(), 1);
  // The campaign is not degenerate: some samples capture, some do not.
  EXPECT_GT(local.solvers(0).capture().successes(), 0);
  EXPECT_LT(local.solvers(0).capture().successes(), 50);

  test::ServerProcess srv(test::temp_dir("sweep_stats"), -1, {"--workers", "2"});
  ASSERT_TRUE(srv.start());
  v1::SweepRun submitted;
  const grpc::Status st = submit(srv, sw, &submitted, "campaign-1");
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(submitted.points(), 50);
  EXPECT_EQ(submitted.samples(), 50);
  EXPECT_EQ(submitted.queued() + submitted.running() + submitted.done() + submitted.failed() + submitted.cancelled(), 50);

  // Watched like a run: progress that only grows, to the end, with the statistics last.
  const auto updates = watch(srv, submitted.name());
  ASSERT_FALSE(updates.empty());
  double progress = -1.0;
  for (const auto& u : updates) {
    EXPECT_GE(u.sweep().progress(), progress);
    progress = u.sweep().progress();
    EXPECT_EQ(u.sweep().queued() + u.sweep().running() + u.sweep().done() + u.sweep().failed() + u.sweep().cancelled(), 50);
  }
  EXPECT_GT(updates.size(), 5u) << "progress was seen along the way, not only at the end";
  const v1::SweepRun& last = updates.back().sweep();
  EXPECT_EQ(last.state(), v1::Run::DONE);
  EXPECT_DOUBLE_EQ(last.progress(), 1.0);
  EXPECT_EQ(last.done() + last.failed(), 50);
  EXPECT_EQ(io::statistics_json(last.statistics()), io::statistics_json(local));

  // capture-sim sweep of the same sweep file writes the same statistics.json,
  // and capturectl sweep get --out writes its three files byte for byte.
  const std::filesystem::path work = test::temp_dir("sweep_stats_cli");
  std::ofstream(work / "campaign.json") << io::message_json(sw);
  const auto sim = test::run_binary({CAPTURE_SIM_BIN, "sweep", "campaign.json", "--out", "local", "--jobs", "2"}, work, 120);
  ASSERT_EQ(sim.rc, 0) << sim.err;
  const std::string cli_stats = test::slurp(work / "local" / "statistics.json");
  EXPECT_EQ(io::statistics_json(last.statistics()), cli_stats);
  const auto ctl = test::run_binary(
      {CAPTURECTL_BIN, "--server", srv.address(), "sweep", "get", submitted.name(), "--out", "fetched"}, work, 30);
  ASSERT_EQ(ctl.rc, 0) << ctl.err;
  EXPECT_NE(ctl.out.find("DONE"), std::string::npos) << ctl.out;
  for (const char* f : {"statistics.json", "sweep.csv", "sweep.json"})
    EXPECT_EQ(test::slurp(work / "fetched" / f), test::slurp(work / "local" / f)) << f;

  // Stored: GetSweep says the same, with the sweep as prepared.
  const v1::SweepRun got = get_sweep(srv, submitted.name());
  EXPECT_EQ(got.state(), v1::Run::DONE);
  EXPECT_EQ(io::statistics_json(got.statistics()), io::statistics_json(local));
  EXPECT_EQ(got.sweep().samples(), 50);
  // A retry with the same request_id is the same sweep; with another sweep it is ALREADY_EXISTS.
  v1::SweepRun again;
  ASSERT_TRUE(submit(srv, sw, &again, "campaign-1").ok());
  EXPECT_EQ(again.name(), submitted.name());
  v1::Sweep other = sw;
  other.set_seed(1);
  EXPECT_EQ(submit(srv, other, &again, "campaign-1").error_code(), grpc::StatusCode::ALREADY_EXISTS);

  // Each sample is an ordinary run, tagged with its sweep and point, whose
  // summary is the local one.
  const auto runs = sweep_runs(srv, submitted.name());
  ASSERT_EQ(runs.size(), 50u);
  std::set<long> points;
  for (const v1::Run& r : runs) {
    EXPECT_EQ(r.sweep(), submitted.name());
    EXPECT_EQ(r.sweep_solver(), 0);
    ASSERT_GE(r.sweep_point(), 0);
    ASSERT_LT(r.sweep_point(), 50);
    points.insert(static_cast<long>(r.sweep_point()));
    EXPECT_EQ(io::summary_json(r.summary()), io::summary_json(local_summaries[static_cast<std::size_t>(r.sweep_point())]))
        << r.name() << " (point " << r.sweep_point() << ")";
  }
  EXPECT_EQ(points.size(), 50u);
  v1::ListSweepsRequest lreq;
  v1::ListSweepsResponse lresp;
  auto lctx = deadline_ctx();
  ASSERT_TRUE(srv.stub().ListSweeps(lctx.get(), lreq, &lresp).ok());
  ASSERT_EQ(lresp.sweeps_size(), 1);
  EXPECT_EQ(lresp.sweeps(0).name(), submitted.name());
  EXPECT_FALSE(lresp.sweeps(0).has_sweep());
}

/// A 2 x 2 map campaign of the paper's planar robot (3 s runs), LSE and LS: sweep.map only.
v1::Sweep map_campaign() {
  v1::Sweep sw;
  *sw.mutable_base() = paper("paper_t2_0deg_free_shape_lse");
  sw.mutable_base()->mutable_sim()->set_duration(3.0);
  auto* m = sw.mutable_map();
  m->mutable_x()->set_min(0.4);
  m->mutable_x()->set_max(1.2);
  m->mutable_x()->set_count(2);
  m->mutable_y()->set_min(0.0);
  m->mutable_y()->set_max(0.6);
  m->mutable_y()->set_count(2);
  m->add_solvers("LSE");
  m->add_solvers("LS");
  return sw;
}

TEST(SweepService, AMapCampaignGivesTheCellsOfCaptureSimMapAndOfSingleRunsBitForBit) {
  const v1::Sweep sw = map_campaign();
  test::ServerProcess srv(test::temp_dir("sweep_map"), -1, {"--workers", "2"});
  ASSERT_TRUE(srv.start());
  v1::SweepRun submitted;
  const grpc::Status st = submit(srv, sw, &submitted);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(submitted.points(), 4);
  EXPECT_EQ(submitted.samples(), 8);
  const auto updates = watch(srv, submitted.name());
  ASSERT_FALSE(updates.empty());
  EXPECT_EQ(updates.back().sweep().state(), v1::Run::DONE);
  // Stored: the GRID over target.position the map expands into, the map kept.
  const v1::SweepRun got = get_sweep(srv, submitted.name());
  EXPECT_EQ(got.sweep().design(), v1::Sweep::GRID);
  ASSERT_EQ(got.sweep().parameters_size(), 2);
  EXPECT_EQ(got.sweep().parameters(0).field(), "target.position.x");
  EXPECT_EQ(got.sweep().parameters(1).field(), "target.position.y");
  EXPECT_TRUE(got.sweep().has_map());

  // capture-sim map of the same scenario and options: the same sweep.json (the map field aside),
  // the same summary for every cell x solver.
  const std::filesystem::path work = test::temp_dir("sweep_map_cli");
  std::ofstream(work / "planar.json") << io::message_json(sw.base());
  const auto sim = test::run_binary({CAPTURE_SIM_BIN, "map", "planar.json", "--x", "0.4:1.2:2", "--y", "0:0.6:2",
                                     "--solvers", "LSE,LS", "--jobs", "2", "--out", "cli"},
                                    work, 120);
  ASSERT_EQ(sim.rc, 0) << sim.out << sim.err;
  v1::Sweep stored = got.sweep();
  stored.clear_map();
  EXPECT_EQ(io::message_json(stored), test::slurp(work / "cli" / "sweep.json"));
  const auto runs = sweep_runs(srv, submitted.name());
  ASSERT_EQ(runs.size(), 8u);
  std::set<std::pair<long, int>> seen;
  for (const v1::Run& r : runs) {
    const long k = static_cast<long>(r.sweep_point());
    const int j = r.sweep_solver();
    ASSERT_GE(k, 0);
    ASSERT_LT(k, 4);
    ASSERT_GE(j, 0);
    ASSERT_LT(j, 2);
    seen.insert({k, j});
    char dir[16];
    std::snprintf(dir, sizeof dir, "%06ld", k);
    const std::string label = j == 0 ? "LSE" : "LS";
    v1::RunSummary cli;
    std::string err;
    ASSERT_TRUE(io::parse_summary_json(test::slurp(work / "cli" / "points" / dir / label / "summary.json"), cli, err)) << err;
    EXPECT_EQ(io::summary_json(r.summary()), io::summary_json(cli)) << "cell " << k << " " << label;
    // And a single run of the scenario built here, independently of the map code: the base with the
    // cell's target position (cell k = ix * 2 + iy) and the solver's kind.
    v1::Scenario one = sw.base();
    one.mutable_target()->mutable_position()->set_x(k / 2 == 0 ? 0.4 : 1.2);
    one.mutable_target()->mutable_position()->set_y(k % 2 == 0 ? 0.0 : 0.6);
    if (j == 1) {  // LS: the reaction settings are LSE's only
      one.clear_solver();
      one.mutable_solver()->set_kind(v1::Solver::LS);
    }
    ASSERT_TRUE(io::validate(one).empty());
    const Scenario core = io::to_core(one);
    Simulator engine(core);
    SimulationSink none;
    const v1::RunSummary single = io::to_proto(engine.run(none), core);
    EXPECT_EQ(r.summary().outcome(), single.outcome()) << "cell " << k << " " << label;
    EXPECT_EQ(r.summary().captured(), single.captured()) << "cell " << k << " " << label;
    EXPECT_EQ(r.summary().capture_time(), single.capture_time()) << "cell " << k << " " << label;
    EXPECT_EQ(r.summary().max_abs_reaction_torque(), single.max_abs_reaction_torque()) << "cell " << k << " " << label;
    EXPECT_EQ(r.summary().min_reaction_sigma(), single.min_reaction_sigma()) << "cell " << k << " " << label;
  }
  EXPECT_EQ(seen.size(), 8u);

  // capturectl sweep submit of a map file (base_file inlined by the client) stores the same sweep.
  std::ofstream(work / "map.json") << "{\"base_file\": \"planar.json\", \"map\": {\"x\": {\"min\": 0.4, \"max\": 1.2, "
                                      "\"count\": 2}, \"y\": {\"min\": 0, \"max\": 0.6, \"count\": 2}, "
                                      "\"solvers\": [\"LSE\", \"LS\"]}}";
  const auto ctl = test::run_binary({CAPTURECTL_BIN, "--server", srv.address(), "sweep", "submit", "map.json"}, work, 30);
  ASSERT_EQ(ctl.rc, 0) << ctl.out << ctl.err;
  const std::size_t at = ctl.out.find("sweeps/");
  ASSERT_NE(at, std::string::npos) << ctl.out;
  const std::string name = ctl.out.substr(at, ctl.out.find_first_of(" \n", at) - at);
  EXPECT_EQ(io::message_json(get_sweep(srv, name).sweep()), io::message_json(got.sweep()));
  // capture-sim sweep does not expand a map: it says so, naming the field.
  const auto local = test::run_binary({CAPTURE_SIM_BIN, "sweep", "map.json", "--out", "as_sweep"}, work, 30);
  EXPECT_NE(local.rc, 0);
  EXPECT_NE(local.err.find("map: a map campaign is expanded by the server"), std::string::npos) << local.err;
}

TEST(SweepService, AMapCampaignsFieldsAreValidatedNamingTheFieldAndTheRule) {
  test::ServerProcess srv(test::temp_dir("sweep_map_bad"), -1);
  ASSERT_TRUE(srv.start());
  v1::SweepRun out;
  const auto refused = [&](const v1::Sweep& sw, const std::string& expect) {
    const grpc::Status st = submit(srv, sw, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << expect;
    EXPECT_NE(st.error_message().find(expect), std::string::npos) << expect << ": " << st.error_message();
  };
  v1::Sweep sw = map_campaign();
  sw.mutable_map()->mutable_x()->set_count(1);
  refused(sw, "sweep.map.x.count: must be >= 2");
  sw = map_campaign();
  sw.mutable_map()->clear_y();
  refused(sw, "sweep.map.y: required");
  sw = map_campaign();
  sw.mutable_map()->mutable_y()->set_max(-1.0);
  refused(sw, "sweep.map.y: min must be < max");
  sw = map_campaign();
  sw.mutable_map()->mutable_x()->set_max(std::numeric_limits<double>::infinity());
  refused(sw, "sweep.map.x: min and max must be finite");
  sw = map_campaign();
  sw.mutable_map()->mutable_x()->set_max(2e6);
  refused(sw, "sweep.map.x: min and max must be within [-1e6, 1e6] m");
  sw = map_campaign();
  sw.mutable_map()->mutable_x()->set_max(0.4 + 1e-9);
  refused(sw, "sweep.map.x: (max - min) / (count - 1) must be at least 1e-6 m");
  sw = map_campaign();
  sw.mutable_map()->add_solvers("FOO");
  refused(sw, "sweep.map.solvers[2]: unknown solver 'FOO'");
  sw = map_campaign();
  sw.mutable_map()->add_solvers("LS");
  refused(sw, "sweep.map.solvers[2]: LS is listed twice");
  sw = map_campaign();
  sw.mutable_map()->set_plane("xz");
  refused(sw, "sweep.map.plane: a planar robot is mapped in its own plane");
  sw = map_campaign();
  sw.mutable_map()->set_at(0.1);
  refused(sw, "sweep.map.at: a planar robot");
  sw = map_campaign();
  sw.mutable_map()->set_threshold(-1.0);
  refused(sw, "sweep.map.threshold: must be a finite reaction torque > 0");
  sw = map_campaign();
  sw.set_design(v1::Sweep::GRID);
  refused(sw, "sweep.design: must be unset with sweep.map");
  sw = map_campaign();
  param(sw, "capture.kp", v1::SweepParameter::DISTRIBUTION_UNSPECIFIED)->add_values(5.0);
  refused(sw, "sweep.parameters: must be empty with sweep.map");
  sw = map_campaign();
  *sw.add_solvers() = sw.base().solver();
  refused(sw, "sweep.solvers: must be empty with sweep.map");
  sw = map_campaign();
  sw.set_seed(3);
  refused(sw, "sweep.seed: must be unset");
  sw = map_campaign();
  sw.mutable_base()->mutable_capture()->set_method(v1::Capture::OPEN_LOOP);
  refused(sw, "sweep.base.capture.method: OPEN_LOOP");
  sw = map_campaign();
  sw.mutable_base()->mutable_capture()->set_kp(-1.0);
  refused(sw, "sweep.base.capture.kp");
  EXPECT_EQ(count_runs(srv), 0);
}

TEST(SweepService, AnInvalidSweepIsRefusedWholeNamingThePointAndTheField) {
  test::ServerProcess srv(test::temp_dir("sweep_bad"), -1);
  ASSERT_TRUE(srv.start());
  v1::SweepRun out;
  // A field of the sweep itself.
  v1::Sweep sw = campaign(10);
  sw.mutable_parameters(1)->set_field("capture.no_such_gain");
  grpc::Status st = submit(srv, sw, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("sweep.parameters[1].field"), std::string::npos) << st.error_message();
  // A point whose scenario does not validate: a link mass drawn below zero.
  sw = campaign(10);
  auto* mass = param(sw, "robot.links[1].mass", v1::SweepParameter::UNIFORM);
  mass->set_min(-10.0);
  mass->set_max(10.0);
  st = submit(srv, sw, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("point "), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("scenario.robot.links[1].mass"), std::string::npos) << st.error_message();
  // Paths are the client's: the server reads no files.
  sw = campaign(10);
  sw.clear_base();
  sw.set_base_file("paper_t2_0deg_free_shape_lse.json");
  st = submit(srv, sw, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("sweep.base_file"), std::string::npos) << st.error_message();
  // Nothing was stored.
  EXPECT_EQ(count_runs(srv), 0);
  v1::ListSweepsResponse lresp;
  auto ctx = deadline_ctx();
  ASSERT_TRUE(srv.stub().ListSweeps(ctx.get(), v1::ListSweepsRequest(), &lresp).ok());
  EXPECT_EQ(lresp.sweeps_size(), 0);
  // Unknown sweeps.
  v1::GetSweepRequest g;
  g.set_name("sweeps/0123456789abcdef");
  v1::SweepRun s;
  auto gctx = deadline_ctx();
  EXPECT_EQ(srv.stub().GetSweep(gctx.get(), g, &s).error_code(), grpc::StatusCode::NOT_FOUND);
  g.set_name("runs/x");
  auto gctx2 = deadline_ctx();
  EXPECT_EQ(srv.stub().GetSweep(gctx2.get(), g, &s).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST(SweepService, ASweepOverTheQueueLimitIsRefusedWholeNamingTheLimit) {
  test::ServerProcess srv(test::temp_dir("sweep_queue"), -1, {"--workers", "1", "--max-queue", "8"});
  ASSERT_TRUE(srv.start());
  v1::SweepRun out;
  v1::Sweep sw = campaign(5);
  sw.add_solvers()->set_kind(v1::Solver::LSE);
  sw.add_solvers()->set_kind(v1::Solver::LS);  // 5 points x 2 solvers = 10 samples > 8
  const grpc::Status st = submit(srv, sw, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(st.error_message().find("--max-queue"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("10 samples"), std::string::npos) << st.error_message();
  EXPECT_EQ(count_runs(srv), 0) << "never half-queued";
  // 4 points x 2 solvers fit.
  sw.set_samples(4);
  ASSERT_TRUE(submit(srv, sw, &out).ok());
  EXPECT_EQ(out.samples(), 8);
  EXPECT_EQ(count_runs(srv), 8);
  const auto updates = watch(srv, out.name());
  ASSERT_FALSE(updates.empty());
  EXPECT_EQ(updates.back().sweep().state(), v1::Run::DONE);
  // Two solvers on the same points: statistics side by side, as computed locally.
  EXPECT_EQ(io::statistics_json(updates.back().sweep().statistics()), io::statistics_json(local_statistics(sw)));
  ASSERT_EQ(updates.back().sweep().statistics().solvers_size(), 2);
}

TEST(SweepService, CancelStopsEverySampleAndTheRolesAreThoseOfTheRuns) {
  const std::string dir = test::temp_dir("sweep_cancel");
  const std::string tokens = dir + "/tokens";
  std::ofstream(tokens) << kViewer << " viewer vera\n"
                        << kOperator << " operator otto\n"
                        << kOperator2 << " operator olga\n"
                        << kAdmin << " admin ada\n";
  test::ServerProcess srv(dir + "/data", -1, {"--workers", "1", "--tokens", tokens});
  ASSERT_TRUE(srv.start());
  const v1::Sweep sw = campaign(12, /*realtime_factor=*/1.0);  // paced: one runs, the rest wait
  v1::SweepRun out;
  EXPECT_EQ(submit(srv, sw, &out, "", kViewer).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(submit(srv, sw, &out, "", nullptr).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  ASSERT_TRUE(submit(srv, sw, &out, "", kOperator).ok());

  auto cancel_as = [&](const char* token, v1::SweepRun* s) {
    v1::CancelSweepRequest req;
    req.set_name(out.name());
    auto ctx = deadline_ctx();
    ctx->AddMetadata("authorization", std::string("Bearer ") + token);
    return srv.stub().CancelSweep(ctx.get(), req, s);
  };
  // A watcher (viewer) sees it end CANCELLED.
  std::vector<v1::WatchSweepResponse> seen;
  std::thread watcher([&] {
    v1::WatchSweepRequest req;
    req.set_name(out.name());
    auto ctx = deadline_ctx(30);
    ctx->AddMetadata("authorization", std::string("Bearer ") + kViewer);
    auto reader = srv.stub().WatchSweep(ctx.get(), req);
    v1::WatchSweepResponse msg;
    while (reader->Read(&msg)) seen.push_back(msg);
    EXPECT_TRUE(reader->Finish().ok());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the first sample is running
  v1::SweepRun s;
  EXPECT_EQ(cancel_as(kOperator2, &s).error_code(), grpc::StatusCode::PERMISSION_DENIED);  // another operator's
  const grpc::Status st = cancel_as(kOperator, &s);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(s.state(), v1::Run::CANCELLED);
  EXPECT_TRUE(s.cancel_requested());
  EXPECT_EQ(s.cancelled(), 12) << "the running sample stopped, the queued ones never started";
  EXPECT_EQ(s.statistics().solvers(0).missing(), 12);
  watcher.join();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().sweep().state(), v1::Run::CANCELLED);
  EXPECT_EQ(cancel_as(kAdmin, &s).error_code(), grpc::StatusCode::FAILED_PRECONDITION);  // it has ended
  // Every sample run says CANCELLED.
  v1::ListRunsRequest req;
  req.set_sweep(out.name());
  v1::ListRunsResponse resp;
  auto ctx = deadline_ctx();
  ctx->AddMetadata("authorization", std::string("Bearer ") + kViewer);
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), req, &resp).ok());
  ASSERT_EQ(resp.runs_size(), 12);
  for (const auto& r : resp.runs()) EXPECT_EQ(r.state(), v1::Run::CANCELLED) << r.name();
}

TEST(SweepService, ASweepSurvivesAServerCrashAndEndsWithTheSameStatistics) {
  CAPTURE_RELEASE_STAGE_ONLY();
  const v1::Sweep sw = campaign(16);
  const v1::SweepStatistics local = local_statistics(sw);
  const std::string dir = test::temp_dir("sweep_crash");
  std::string name;
  {
    // Paced at 16x: the server is killed with samples done, running and queued.
    v1::Sweep paced = sw;
    test::ServerProcess srv(dir, -1, {"--workers", "1"});
    ASSERT_TRUE(srv.start());
    v1::SweepRun out;
    // The same sweep must give the same statistics whatever the pacing: pacing is not part of a sample's result.
    paced.mutable_base()->mutable_sim()->set_realtime_factor(16.0);
    ASSERT_TRUE(submit(srv, paced, &out).ok());
    name = out.name();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    v1::SweepRun now;
    do {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      now = get_sweep(srv, name);
    } while (now.done() + now.failed() < 2 && std::chrono::steady_clock::now() < until);
    ASSERT_GE(now.done() + now.failed(), 2);
    ASSERT_GT(now.queued(), 0);
    srv.stop(SIGKILL);
  }
  test::ServerProcess srv(dir, -1, {"--workers", "2"});
  ASSERT_TRUE(srv.start());
  const auto updates = watch(srv, name, 60);
  ASSERT_FALSE(updates.empty());
  const v1::SweepRun& last = updates.back().sweep();
  EXPECT_EQ(last.state(), v1::Run::DONE);
  EXPECT_EQ(last.done() + last.failed(), 16);
  EXPECT_EQ(io::statistics_json(last.statistics()), io::statistics_json(local));
}

}  // namespace
}  // namespace capture
