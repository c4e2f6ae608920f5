// capture-dashboard's map view (/api/sweeps, /api/sweeps/<id>/map, docs/dashboard.md): a finished
// 2 x 2 map campaign on a loopback capture-server, served by a dashboard process, gives per solver
// and cell the figures of capture-sim map's map.csv for the same scenario and options.
#include <gtest/gtest.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "scenario/scenario_io.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

extern char** environ;

namespace capture {
namespace {

v1::Sweep map_campaign() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t2_0deg_free_shape_lse.json", text, err)) << err;
  v1::Sweep sw;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, *sw.mutable_base(), fe)) << fe.to_string();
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

/// A map.csv field as the JSON gives it: NaN is null.
void expect_same(const google::protobuf::Value& v, const std::string& csv, const std::string& what) {
  if (csv == "NaN") {
    EXPECT_EQ(v.kind_case(), google::protobuf::Value::kNullValue) << what << ": map.csv NaN";
  } else {
    ASSERT_EQ(v.kind_case(), google::protobuf::Value::kNumberValue) << what << ": map.csv " << csv;
    EXPECT_EQ(v.number_value(), std::strtod(csv.c_str(), nullptr)) << what;
  }
}

TEST(DashboardMap, AFinishedMapCampaignIsServedWithTheCellsOfCaptureSimMap) {
  const v1::Sweep sw = map_campaign();
  test::ServerProcess srv(test::temp_dir("dash_map"), -1, {"--workers", "2"});
  ASSERT_TRUE(srv.start());
  v1::SubmitSweepRequest req;
  *req.mutable_sweep() = sw;
  v1::SweepRun submitted;
  {
    auto ctx = test::deadline_ctx(30);
    const grpc::Status st = srv.stub().SubmitSweep(ctx.get(), req, &submitted);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  {
    v1::WatchSweepRequest w;
    w.set_name(submitted.name());
    auto ctx = test::deadline_ctx(120);
    auto reader = srv.stub().WatchSweep(ctx.get(), w);
    v1::WatchSweepResponse msg;
    while (reader->Read(&msg)) {
    }
    ASSERT_TRUE(reader->Finish().ok());
  }
  // The CLI map of the same scenario and options.
  const std::filesystem::path work = test::temp_dir("dash_map_cli");
  std::ofstream(work / "planar.json") << io::message_json(sw.base());
  const auto sim = test::run_binary({CAPTURE_SIM_BIN, "map", "planar.json", "--x", "0.4:1.2:2", "--y", "0:0.6:2", "--out", "cli"},
                                    work, 120);
  ASSERT_EQ(sim.rc, 0) << sim.err;
  std::istringstream csv(test::slurp(work / "cli" / "map.csv"));
  std::string line;
  std::getline(csv, line);  // header

  // The dashboard, on loopback, reading the server.
  const std::string dir = test::temp_dir("dash_map_http");
  std::vector<std::string> args = {CAPTURE_DASHBOARD_BIN, "--listen", "127.0.0.1:0", "--port-file", dir + "/port",
                                   "--dds-domain", "98", "--server", srv.address()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  std::string addr;
  for (int i = 0; i < 500 && addr.empty(); ++i) {
    std::ifstream(dir + "/port") >> addr;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_FALSE(addr.empty());
  // GET through curl (loopback): status code on stdout, the body in a file.
  struct Got {
    std::string status, body;
  };
  int n = 0;
  const auto get = [&](const std::string& path) {
    const std::string file = dir + "/body" + std::to_string(n++);
    const auto r = test::run_binary({"/usr/bin/curl", "-s", "-m", "60", "-o", file, "-w", "%{http_code}", "http://" + addr + path},
                                    work, 90);
    return Got{r.out, test::slurp(file)};
  };
  const std::string id = submitted.name().substr(7);  // "sweeps/ID"
  const Got list = get("/api/sweeps");
  EXPECT_EQ(list.status, "200");
  EXPECT_NE(list.body.find("\"id\":\"" + id + "\""), std::string::npos) << list.body;
  EXPECT_EQ(get("/api/sweeps/0123456789abcdef/map").status, "404");
  const Got res = get("/api/sweeps/" + id + "/map");
  const Got page = get("/");
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_EQ(res.status, "200") << res.body;
  EXPECT_NE(page.body.find("id=\"map-figure\""), std::string::npos);

  google::protobuf::Struct j;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(res.body, &j).ok()) << res.body.substr(0, 400);
  const auto& f = j.fields();
  EXPECT_EQ(f.at("state").string_value(), "DONE");
  ASSERT_EQ(f.at("solvers").list_value().values_size(), 2);
  EXPECT_GE(f.at("arm").list_value().values_size(), 3);
  const auto& cells = f.at("cells").list_value();
  ASSERT_EQ(cells.values_size(), 2);
  int rows = 0;
  while (std::getline(csv, line)) {  // ix,iy,x,y,solver,captured,held,capture_time,torque,sigma,rate,reactionless,outcome
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string v; std::getline(ss, v, ',');) c.push_back(v);
    ASSERT_EQ(c.size(), 13u) << line;
    const int k = std::atoi(c[0].c_str()) * 2 + std::atoi(c[1].c_str());
    const int s = c[4] == "LSE" ? 0 : 1;
    const auto& cell = cells.values(s).struct_value().fields();
    const std::string what = "cell " + std::to_string(k) + " " + c[4];
    const int category = c[12] != "COMPLETED" ? 3 : c[5] != "true" ? 0 : c[6] == "true" ? 2 : 1;
    EXPECT_EQ(cell.at("captured").list_value().values(k).number_value(), category) << what;
    const bool completed = c[12] == "COMPLETED";
    expect_same(cell.at("capture_time").list_value().values(k), completed ? c[7] : "NaN", what + " capture_time");
    expect_same(cell.at("reaction_torque").list_value().values(k), completed ? c[8] : "NaN", what + " reaction_torque");
    expect_same(cell.at("reaction_sigma").list_value().values(k), completed ? c[9] : "NaN", what + " reaction_sigma");
    EXPECT_EQ(cell.at("reactionless").list_value().values(k).bool_value(), c[11] == "true") << what;
    ++rows;
  }
  EXPECT_EQ(rows, 8);
}

}  // namespace
}  // namespace capture
