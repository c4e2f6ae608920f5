// capturectl fetch ID --mcap FILE: the run fetched from a real
// capture-server gives the same MCAP bytes as capture-sim run --mcap of the
// same scenario (one code path, ros2/run_mcap.h, on the same files); an
// unwritable --mcap is refused before anything is fetched, naming the flag.
// The npm reader judges capture-sim's file (tests/mcap/check_run.cmake).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "scenario/scenario_io.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"

namespace capture {
namespace {

namespace fs = std::filesystem;

TEST(McapFetch, FetchedRunGivesCaptureSimsMcapBytes) {
  const fs::path work = test::temp_dir("mcap_fetch");
  v1::Scenario sc;
  std::string err;
  ASSERT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t2_0deg_free_shape_lse.json", sc, err))
      << err;
  {
    std::ofstream f(work / "scenario.json", std::ios::binary);
    f << io::message_json(sc);
  }
  fs::create_directories(work / "sim");
  const test::Ran sim = test::run_binary(
      {CAPTURE_SIM_BIN, "run", (work / "scenario.json").string(), "--out", "out", "--mcap", "run.mcap"}, work / "sim", 60);
  ASSERT_EQ(sim.rc, 0) << sim.err;

  test::ServerProcess srv((work / "data").string(), -1);
  ASSERT_TRUE(srv.start());
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  v1::Run run;
  {
    auto ctx = test::deadline_ctx();
    ASSERT_TRUE(srv.stub().SubmitScenario(ctx.get(), req, &run).ok());
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  v1::Run done;
  do {
    v1::GetRunRequest gr;
    gr.set_name(run.name());
    auto c = test::deadline_ctx();
    ASSERT_TRUE(srv.stub().GetRun(c.get(), gr, &done).ok());
    if (done.state() == v1::Run::DONE || done.state() == v1::Run::FAILED || done.state() == v1::Run::CANCELLED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  ASSERT_EQ(done.state(), v1::Run::DONE) << done.DebugString();
  const std::string id = run.name().substr(5);  // "runs/<id>"

  // An unwritable --mcap: refused first, nothing fetched.
  const test::Ran bad = test::run_binary({CAPTURECTL_BIN, "--server", srv.address(), "fetch", id, "--out",
                                          (work / "refused").string(), "--mcap", (work / "no" / "run.mcap").string()},
                                         work, 60);
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("--mcap " + (work / "no" / "run.mcap").string() + ": the folder"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(work / "refused"));

  const test::Ran fetched = test::run_binary({CAPTURECTL_BIN, "--server", srv.address(), "fetch", id, "--out",
                                              (work / "fetched").string(), "--mcap", (work / "fetched.mcap").string()},
                                             work, 60);
  ASSERT_EQ(fetched.rc, 0) << fetched.err;
  EXPECT_NE(fetched.out.find("MCAP"), std::string::npos) << fetched.out;
  const std::string a = test::slurp(work / "fetched.mcap"), b = test::slurp(work / "sim" / "run.mcap");
  ASSERT_GT(b.size(), 100000u);
  EXPECT_TRUE(a == b) << "capturectl fetch --mcap (" << a.size() << " bytes) differs from capture-sim run --mcap ("
                      << b.size() << " bytes)";
  srv.stop();
  fs::remove_all(work);
}

}  // namespace
}  // namespace capture
