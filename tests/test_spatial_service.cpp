// URDF scenarios over gRPC (issue 14): ValidateScenario checks them like
// capture-sim (errors name the URDF element; over 1 MiB of URDF names
// robot.urdf); SubmitScenario refuses them with FAILED_PRECONDITION until
// issue 17 serves spatial runs, and a path (robot.urdf_file) is the client's
// to resolve. A message over 4 MiB stays RESOURCE_EXHAUSTED. Planar runs are
// untouched.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "scenario/scenario_io.h"
#include "tests/server_process.h"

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

  // A valid URDF scenario: not served yet, and nothing stored.
  st = submit(srv, good, run);
  EXPECT_EQ(st.error_code(), C::FAILED_PRECONDITION);
  EXPECT_NE(st.error_message().find("issue 17"), std::string::npos) << st.error_message();

  // Issue 15: a closed-loop URDF scenario validates (its new fields too), and is not served yet either.
  const v1::Scenario closed = scenario_file("spatial/servicer_7dof_free_shape_lse_position.json");
  resp.Clear();
  ASSERT_TRUE(validate(srv, closed, resp).ok());
  EXPECT_TRUE(resp.valid()) << resp.DebugString();
  v1::Scenario pose = closed;
  pose.mutable_capture()->set_task(v1::Capture::POSE);
  resp.Clear();
  ASSERT_TRUE(validate(srv, pose, resp).ok());
  EXPECT_TRUE(names(resp, "solver.kind", "k + r = 6 + 3 = 9 moving joints")) << resp.DebugString();
  st = submit(srv, closed, run);
  EXPECT_EQ(st.error_code(), C::FAILED_PRECONDITION);

  // Only the planar run is stored, and it still completes; planar runs as before.
  v1::ListRunsRequest lr;
  v1::ListRunsResponse runs;
  auto ctx = test::deadline_ctx();
  ASSERT_TRUE(srv.stub().ListRuns(ctx.get(), lr, &runs).ok());
  ASSERT_EQ(runs.runs_size(), 1);
  EXPECT_EQ(runs.runs(0).name(), accepted.name());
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

}  // namespace
}  // namespace capture
