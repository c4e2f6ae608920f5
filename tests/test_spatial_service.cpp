// URDF scenarios over gRPC: ValidateScenario checks them like
// capture-sim (errors name the URDF element; up to 1 MiB of URDF fits, over
// 1 MiB names robot.urdf); a path (robot.urdf_file) is the client's to
// resolve. A message over 4 MiB stays RESOURCE_EXHAUSTED. Planar runs are
// untouched.
// The server runs them. A spatial run end to end: WatchRun's
// samples carry the 3-D state and the bodies' frames (checked against the
// stored rows and the URDF's rigid links), ListRuns says the robot, and
// capturectl fetch writes trajectory.csv, summary.json and scenario.json
// byte-identical to capture-sim run of the same scenario.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include "scenario/scenario_io.h"
#include "tests/csv_rows.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"
#include "urdf/urdf_loader.h"

namespace capture {
namespace {

using C = grpc::StatusCode;

v1::Scenario scenario_file(const std::string& name) {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(dir + name, sc, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(sc, dir, io::robots_dir(), fe)) << fe.to_string();
  return sc;
}

grpc::Status validate(test::ServerProcess& srv, const v1::Scenario& sc, v1::ValidateScenarioResponse& out) {
  v1::ValidateScenarioRequest req;
  *req.mutable_scenario() = sc;
  auto ctx = test::deadline_ctx();
  return srv.stub().ValidateScenario(ctx.get(), req, &out);
}

grpc::Status submit(test::ServerProcess& srv, const v1::Scenario& sc, v1::Run& out) {
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  auto ctx = test::deadline_ctx();
  return srv.stub().SubmitScenario(ctx.get(), req, &out);
}

bool names(const v1::ValidateScenarioResponse& r, const std::string& field, const std::string& part) {
  for (const auto& v : r.violations())
    if (v.field() == field && v.description().find(part) != std::string::npos) return true;
  return false;
}

TEST(SpatialService, ValidateAndSubmitUrdfScenarios) {
  test::ServerProcess srv(test::temp_dir("spatial_service"), -1);
  ASSERT_TRUE(srv.start());
  const v1::Scenario good = scenario_file("open_loop_servicer_7dof.json");
  // A planar run accepted first: none of the rejections below may lose it.
  v1::Scenario planar = scenario_file("paper_t1_45deg_parametric_lse.json");
  planar.mutable_sim()->set_duration(0.2);
  v1::Run accepted;
  ASSERT_TRUE(submit(srv, planar, accepted).ok());
  EXPECT_EQ(accepted.scenario_name(), planar.name());
  v1::ValidateScenarioResponse resp;
  ASSERT_TRUE(validate(srv, good, resp).ok());
  EXPECT_TRUE(resp.valid()) << resp.DebugString();

  // A zero axis on joint elbow_pitch: named.
  v1::Scenario bad = good;
  std::string urdf = bad.robot().urdf();
  const auto axis = urdf.find("<axis xyz=\"", urdf.find("<joint name=\"elbow_pitch\""));
  urdf.replace(axis + 11, urdf.find('"', axis + 11) - (axis + 11), "0 0 0");
  bad.mutable_robot()->set_urdf(urdf);
  resp.Clear();
  ASSERT_TRUE(validate(srv, bad, resp).ok());
  EXPECT_FALSE(resp.valid());
  EXPECT_TRUE(names(resp, "robot.urdf", "elbow_pitch")) << resp.DebugString();
  v1::Run run;
  grpc::Status st = submit(srv, bad, run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("elbow_pitch"), std::string::npos) << st.error_message();

  // 1.5 MiB of URDF: INVALID_ARGUMENT naming robot.urdf (under the 4 MiB message limit).
  v1::Scenario big = good;
  std::string text = big.robot().urdf();
  text.insert(text.find("<robot"), "<!--" + std::string(1536 * 1024, 'x') + "-->\n");
  big.mutable_robot()->set_urdf(text);
  resp.Clear();
  ASSERT_TRUE(validate(srv, big, resp).ok());
  EXPECT_TRUE(names(resp, "robot.urdf", "1 MiB")) << resp.violations_size();
  st = submit(srv, big, run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("scenario.robot.urdf"), std::string::npos) << st.error_message().substr(0, 300);

  // Over 4 MiB: the transport's limit.
  text.insert(text.find("<robot"), "<!--" + std::string(4 * 1024 * 1024, 'y') + "-->\n");
  big.mutable_robot()->set_urdf(text);
  st = submit(srv, big, run);
  EXPECT_EQ(st.error_code(), C::RESOURCE_EXHAUSTED) << st.error_message();

  // A path: the client's to resolve.
  v1::Scenario path = good;
  path.mutable_robot()->set_urdf_file("servicer_7dof.urdf");
  st = submit(srv, path, run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("robot.urdf_file: a path is resolved by the client"), std::string::npos)
      << st.error_message();

  // Exactly 1 MiB of URDF: valid (the rule is "at most"), and the request fits under 4 MiB.
  v1::Scenario mib = good;
  std::string one = mib.robot().urdf();
  const std::string pad = "<!--" + std::string(urdf_io::kMaxUrdfBytes - one.size() - 9, 'z') + "-->\n";
  one.insert(one.find("<robot"), pad);
  ASSERT_EQ(one.size(), urdf_io::kMaxUrdfBytes - 1);
  one.insert(one.find("<robot"), " ");
  ASSERT_EQ(one.size(), urdf_io::kMaxUrdfBytes);
  mib.mutable_robot()->set_urdf(one);
  mib.mutable_sim()->set_duration(0.05);
  resp.Clear();
  ASSERT_TRUE(validate(srv, mib, resp).ok());
  EXPECT_TRUE(resp.valid()) << (resp.violations_size() ? resp.violations(0).DebugString() : "");
  v1::Run mib_run;
  st = submit(srv, mib, mib_run);
  EXPECT_TRUE(st.ok()) << st.error_message().substr(0, 300);
  // One byte more: INVALID_ARGUMENT naming robot.urdf.
  one.insert(one.find("<robot"), " ");
  mib.mutable_robot()->set_urdf(one);
  st = submit(srv, mib, run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("scenario.robot.urdf"), std::string::npos) << st.error_message().substr(0, 300);

  // A valid URDF scenario is served.
  v1::Scenario good_short = good;
  good_short.mutable_sim()->set_duration(0.1);
  v1::Run spatial_run;
  st = submit(srv, good_short, spatial_run);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(spatial_run.robot_kind(), "urdf");
  EXPECT_EQ(spatial_run.joint_count(), 7);

  // A closed-loop URDF scenario validates (its new fields too).
  const v1::Scenario closed = scenario_file("spatial/servicer_7dof_free_shape_lse_position.json");
  resp.Clear();
  ASSERT_TRUE(validate(srv, closed, resp).ok());
  EXPECT_TRUE(resp.valid()) << resp.DebugString();
  v1::Scenario pose = closed;
  pose.mutable_capture()->set_task(v1::Capture::POSE);
  resp.Clear();
  ASSERT_TRUE(validate(srv, pose, resp).ok());
  EXPECT_TRUE(names(resp, "solver.kind", "k + r = 6 + 3 = 9 moving joints")) << resp.DebugString();
  st = submit(srv, pose, run);
  EXPECT_EQ(st.error_code(), C::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("solver.kind"), std::string::npos) << st.error_message();

  // The planar run, the 1 MiB one and the short spatial one are stored (newest first), each with its robot.
  v1::ListRunsRequest lr;
  v1::ListRunsResponse runs;
  auto ctx = test::deadline_ctx();
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), lr, &runs).ok());
  ASSERT_EQ(runs.runs_size(), 3);
  EXPECT_EQ(runs.runs(0).name(), spatial_run.name());
  EXPECT_EQ(runs.runs(1).name(), mib_run.name());
  EXPECT_EQ(runs.runs(2).name(), accepted.name());
  EXPECT_EQ(runs.runs(0).robot_kind(), "urdf");
  EXPECT_EQ(runs.runs(0).joint_count(), 7);
  EXPECT_EQ(runs.runs(2).robot_kind(), "planar");
  EXPECT_EQ(runs.runs(2).joint_count(), planar.robot().links_size());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  v1::Run done;
  do {
    v1::GetRunRequest gr;
    gr.set_name(accepted.name());
    auto c = test::deadline_ctx();
    ASSERT_TRUE(srv.stub().GetRun(c.get(), gr, &done).ok());
    if (done.state() == v1::Run::DONE || done.state() == v1::Run::FAILED || done.state() == v1::Run::CANCELLED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  EXPECT_EQ(done.state(), v1::Run::DONE) << done.DebugString();
  ASSERT_TRUE(submit(srv, planar, run).ok());
  EXPECT_EQ(run.scenario_name(), planar.name());
}


using test::column;     // tests/csv_rows.h (shared with test_dds_evolution)
using test::rows_by_t;

TEST(SpatialService, RunEndToEndWatchAndFetchByteIdenticalToCaptureSim) {
  namespace fs = std::filesystem;
  const fs::path work = test::temp_dir("spatial_e2e");
  // The shipped closed-loop case, robot.urdf_file resolved as capturectl submit and capture-sim run do,
  // paced (4x real time: ~0.85 s) so that WatchRun sees it live. Both sides run this one file.
  v1::Scenario sc = scenario_file("spatial/servicer_7dof_free_shape_lse_position.json");
  sc.mutable_sim()->set_realtime_factor(4.0);
  {
    std::ofstream f(work / "scenario.json", std::ios::binary);
    f << io::message_json(sc);
  }
  fs::create_directories(work / "sim");
  const test::Ran sim = test::run_binary({CAPTURE_SIM_BIN, "run", (work / "scenario.json").string(), "--out", "out"},
                                         work / "sim", 60);
  ASSERT_EQ(sim.rc, 0) << sim.err;

  test::ServerProcess srv((work / "data").string(), -1);
  ASSERT_TRUE(srv.start());
  v1::Run run;
  ASSERT_TRUE(submit(srv, sc, run).ok());
  EXPECT_EQ(run.robot_kind(), "urdf");
  EXPECT_EQ(run.joint_count(), 7);

  // WatchRun at 100 Hz (the rows are 100 Hz: every one is wanted) until the final update.
  v1::WatchRunRequest wr;
  wr.set_name(run.name());
  wr.set_max_rate(100.0);
  auto wctx = test::deadline_ctx(60);
  auto reader = srv.stub().WatchRun(wctx.get(), wr);
  std::vector<v1::StateSample> samples;
  v1::RunUpdate last;
  for (v1::WatchRunResponse msg; reader->Read(&msg);) {
    if (msg.has_sample()) samples.push_back(msg.sample());
    else last = msg.update();
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(last.state(), v1::Run::DONE);
  EXPECT_TRUE(last.captured());
  // The live final update carries the hold's outcome as the stored summary does (it said held = false).
  EXPECT_TRUE(last.held());
  EXPECT_GT(last.capture_time(), 0.0);
  ASSERT_GT(samples.size(), 20u);  // ~340 rows over ~0.85 s, shed only if the reader lags

  // capturectl fetch: the real client, into a folder of its own.
  const test::Ran fetched = test::run_binary(
      {CAPTURECTL_BIN, "--server", srv.address(), "fetch", run.name().substr(5), "--out", (work / "fetched").string()}, work, 60);
  ASSERT_EQ(fetched.rc, 0) << fetched.err;
  for (const char* file : {"trajectory.csv", "summary.json", "scenario.json"})
    EXPECT_EQ(test::slurp(work / "fetched" / file), test::slurp(work / "sim" / "out" / file))
        << file << " differs from capture-sim's";
  const std::string csv = test::slurp(work / "sim" / "out" / "trajectory.csv");
  ASSERT_FALSE(csv.empty());

  // Every sample is one of capture-sim's rows: its t, base pose, joints and reaction moment.
  std::vector<std::string> header;
  const auto rows = rows_by_t(csv, header);
  spatial::SpatialModel model;
  std::vector<urdf_io::UrdfError> uerr;
  ASSERT_TRUE(urdf_io::load_urdf(sc.robot().urdf(), model, uerr));
  ASSERT_EQ(model.n, 7);
  const int c_base = column(header, "base_x"), c_quat = column(header, "base_qw"), c_q = column(header, "q1"),
            c_t = column(header, "reaction_tx"), c_ee = column(header, "ee_x");
  double prev_t = -1.0;
  int matched = 0;
  for (const auto& smp : samples) {
    SCOPED_TRACE("t = " + std::to_string(smp.t()));
    ASSERT_TRUE(smp.has_spatial());
    const auto& x = smp.spatial();
    EXPECT_GT(smp.t(), prev_t);
    prev_t = smp.t();
    // The planar vectors stay empty; the 3-D ones have their sizes.
    EXPECT_EQ(smp.base_pose_size() + smp.reaction_size() + smp.ee_position_size(), 0);
    ASSERT_EQ(smp.q_size(), 7);
    ASSERT_EQ(x.base_position_size(), 3);
    ASSERT_EQ(x.base_quat_size(), 4);
    ASSERT_EQ(x.reaction_moment_size(), 3);
    ASSERT_EQ(x.reaction_force_size(), 3);
    ASSERT_EQ(x.ee_position_size(), 3);
    ASSERT_EQ(x.link_position_size(), 3 * 8);
    ASSERT_EQ(x.link_quat_size(), 4 * 8);
    ASSERT_EQ(x.link_parent_size(), 8);
    EXPECT_NE(smp.phase(), v1::StateSample::PHASE_UNSPECIFIED);
    // The row with this t (printed as the CSV prints it: shortest round trip).
    std::string key;
    io::append_double(key, smp.t());
    const auto it = rows.find(key);
    ASSERT_NE(it, rows.end()) << "no row at t = " << key;
    const auto& row = it->second;
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(x.base_position(k), row[c_base + k]);
      EXPECT_EQ(x.reaction_moment(k), row[c_t + k]);
      EXPECT_EQ(x.ee_position(k), row[c_ee + k]);
    }
    for (int k = 0; k < 4; ++k) EXPECT_EQ(x.base_quat(k), row[c_quat + k]);
    for (int k = 0; k < 7; ++k) EXPECT_EQ(smp.q(k), row[c_q + k]);
    ++matched;
    // The frames: body 0 is the base (its pose; quaternion up to sign), the parents are the URDF tree's,
    // and every joint frame sits at its fixed offset from its parent's (rigid links, revolute joints).
    double sgn = x.base_quat(0) < 0 ? -1.0 : 1.0;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(x.link_position(k), x.base_position(k), 1e-12);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(x.link_quat(k), sgn * x.base_quat(k), 1e-12);
    EXPECT_EQ(x.link_parent(0), -1);
    for (int i = 1; i <= 7; ++i) {
      const int p = x.link_parent(i);
      ASSERT_EQ(p, model.parent[static_cast<std::size_t>(i)]);
      double d2 = 0.0, qn = 0.0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(x.link_position(3 * i + k) - x.link_position(3 * p + k), 2);
      for (int k = 0; k < 4; ++k) qn += std::pow(x.link_quat(4 * i + k), 2);
      EXPECT_NEAR(std::sqrt(d2), model.X_tree[static_cast<std::size_t>(i)].p.norm(), 1e-9) << "body " << i;
      EXPECT_NEAR(qn, 1.0, 1e-12);
      EXPECT_GE(x.link_quat(4 * i), 0.0);
    }
  }
  EXPECT_EQ(matched, static_cast<int>(samples.size()));
  // Captured at t = 3.89 s (capture-sim's summary): the phase turns HOLD after it, never before.
  v1::RunSummary local;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work / "sim" / "out" / "summary.json"), local, err)) << err;
  ASSERT_TRUE(local.captured());
  for (const auto& smp : samples)
    if (smp.t() < local.capture_time()) {
      EXPECT_EQ(smp.phase(), v1::StateSample::APPROACH) << smp.t();
    }
  EXPECT_NE(samples.back().phase(), v1::StateSample::APPROACH);

  // GetRun and ListRuns keep the robot; GetRun's scenario is the one submitted (the URDF text inline).
  v1::GetRunRequest gr;
  gr.set_name(run.name());
  v1::Run got;
  auto gctx = test::deadline_ctx();
  ASSERT_TRUE(srv.stub().GetRun(gctx.get(), gr, &got).ok());
  EXPECT_EQ(got.state(), v1::Run::DONE);
  EXPECT_EQ(got.summary().trajectory_format(), "spatial/1");
  EXPECT_EQ(got.robot_kind(), "urdf");
  EXPECT_EQ(got.scenario().robot().urdf(), sc.robot().urdf());
}

// A RIGID grasp run (the grasp columns at the end of the row, the grasp summary fields) through the
// server: its sink writes the same trajectory.csv and summary.json as capture-sim (one header function).
TEST(SpatialService, RigidGraspRunByteIdenticalToCaptureSim) {
  namespace fs = std::filesystem;
  const fs::path work = test::temp_dir("spatial_grasp");
  v1::Scenario sc = scenario_file("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  sc.mutable_sim()->set_duration(7.0);  // past the weld at 5.341 s
  {
    std::ofstream f(work / "scenario.json", std::ios::binary);
    f << io::message_json(sc);
  }
  fs::create_directories(work / "sim");
  const test::Ran sim = test::run_binary({CAPTURE_SIM_BIN, "run", (work / "scenario.json").string(), "--out", "out"},
                                         work / "sim", 60);
  ASSERT_EQ(sim.rc, 0) << sim.err;
  test::ServerProcess srv((work / "data").string(), -1);
  ASSERT_TRUE(srv.start());
  v1::Run run;
  ASSERT_TRUE(submit(srv, sc, run).ok());
  v1::WatchRunRequest wr;
  wr.set_name(run.name());
  wr.set_max_rate(10.0);
  auto wctx = test::deadline_ctx(60);
  auto reader = srv.stub().WatchRun(wctx.get(), wr);
  v1::RunUpdate last;
  for (v1::WatchRunResponse msg; reader->Read(&msg);)
    if (!msg.has_sample()) last = msg.update();
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(last.state(), v1::Run::DONE);
  const test::Ran fetched = test::run_binary(
      {CAPTURECTL_BIN, "--server", srv.address(), "fetch", run.name().substr(5), "--out", (work / "fetched").string()}, work, 60);
  ASSERT_EQ(fetched.rc, 0) << fetched.err;
  for (const char* file : {"trajectory.csv", "summary.json"})
    EXPECT_EQ(test::slurp(work / "fetched" / file), test::slurp(work / "sim" / "out" / file))
        << file << " differs from capture-sim's";
  const std::string csv = test::slurp(work / "sim" / "out" / "trajectory.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), io::spatial_csv_header(7, false, true));
  EXPECT_NE(test::slurp(work / "sim" / "out" / "summary.json").find("\"grasp_model\": \"RIGID\""), std::string::npos);
}

}  // namespace
}  // namespace capture
