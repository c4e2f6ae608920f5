// capture-sim plot (the real binary) on result folders whose every plotted or
// labelled field is hostile: summary.method, summary.solver, the scenario's
// name, the folder names and the --out path hold backquoted commands, quotes,
// '<', '|', '@', backslashes. No command may run (no PWNED file anywhere), and
// plotting either succeeds with the text shown literally or, for control
// characters, fails with an error naming the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "run_binary.h"
#include "scenario/scenario_io.h"

namespace fs = std::filesystem;
using namespace capture;

namespace {

// Each would create a file named PWNED... if gnuplot ran it as a command.
const std::string kMethod = "m`touch PWNED_m1` $(touch PWNED_m2) it's \"q\" @a \\ {x}_^&~ ;! touch PWNED_m3";
const std::string kSolver = "s'; system(\"touch PWNED_s1\"); '` touch PWNED_s2`";
const std::string kName = "scenario `touch PWNED_n` '\"";
const std::string kFolderA = "<touch PWNED_fa";
const std::string kFolderB = "|touch PWNED_fb '`touch PWNED_fc`\"";
const std::string kOut = "out '`touch PWNED_o`\" <x |y";

using test::pwned;
using test::slurp;

/// capture-sim with `args`, in `cwd`: the exit status, stderr in `err`.
int run(std::vector<std::string> args, const fs::path& cwd, std::string& err) {
  args.insert(args.begin(), CAPTURE_SIM_BIN);
  const test::Ran r = test::run_binary(args, cwd);
  err = r.err;
  return r.rc;
}

class PlotHostile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    work_ = new fs::path(fs::temp_directory_path() / ("capture_test_plot_hostile_" + std::to_string(getpid())));
    fs::remove_all(*work_);
    fs::create_directories(*work_);
    std::string err;
    ASSERT_EQ(run({"run", CAPTURE_SOURCE_DIR "/scenarios/paper_t2_0deg_parametric_lse.json", "--out", "base"},
                  *work_, err),
              0)
        << err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*work_);
    delete work_;
  }

  /// A copy of the base result folder, its summary and scenario edited.
  static fs::path folder(const std::string& name, const std::string& method, const std::string& solver,
                         const std::string& scenario_name) {
    const fs::path dir = *work_ / name;
    fs::remove_all(dir);
    fs::copy(*work_ / "base", dir, fs::copy_options::recursive);
    v1::RunSummary s;
    std::string err;
    EXPECT_TRUE(io::parse_summary_json(slurp(dir / "summary.json"), s, err)) << err;
    s.set_method(method);
    s.set_solver(solver);
    std::ofstream(dir / "summary.json") << io::summary_json(s);
    v1::Scenario sc;
    io::FieldError fe;
    EXPECT_TRUE(io::parse_scenario_json(slurp(dir / "scenario.json"), sc, fe)) << fe.to_string();
    sc.set_name(scenario_name);
    std::ofstream(dir / "scenario.json") << io::message_json(sc);
    return dir;
  }

  static fs::path* work_;
};
fs::path* PlotHostile::work_ = nullptr;

TEST_F(PlotHostile, EveryLabelShowsLiterallyAndRunsNothing) {
  folder(kFolderA, kMethod, kSolver, kName);
  folder(kFolderB, kSolver, kMethod, kName);
  std::string err;
  const int rc = run({"plot", kFolderA, kFolderB, "--out", kOut}, *work_, err);
  EXPECT_TRUE(pwned(*work_).empty()) << pwned(*work_)[0];
  ASSERT_EQ(rc, 0) << err;
  // One subfolder per run, named after its folder, and the comparison.
  for (const std::string& f : {kOut + "/" + kFolderA + "/strobe.png", kOut + "/" + kFolderB + "/capture_error.svg",
                               kOut + "/compare.png", kOut + "/compare.svg"})
    EXPECT_GT(fs::file_size(*work_ / f), 1000u) << f;
  // The titles show the text as written (SVG escapes only its own specials).
  const std::string strobe = slurp(*work_ / kOut / kFolderA / "strobe.svg");
  EXPECT_NE(strobe.find("m`touch PWNED_m1` $(touch PWNED_m2) it"), std::string::npos);
  EXPECT_NE(strobe.find("@a \\ {x}_^&amp;~ ;! touch PWNED_m3"), std::string::npos);
  EXPECT_NE(strobe.find("` touch PWNED_s2`"), std::string::npos);
  EXPECT_NE(strobe.find("&lt;touch PWNED_fa"), std::string::npos);
  const std::string compare = slurp(*work_ / kOut / "compare.svg");
  EXPECT_NE(compare.find("|touch PWNED_fb"), std::string::npos);
  // No path reaches the scripts: gnuplot ran in the figure folder on fixed names.
  const std::string gp = slurp(*work_ / kOut / "compare.gp");
  EXPECT_EQ(gp.find(work_->string()), std::string::npos);
  EXPECT_NE(gp.find("'data_0.csv'"), std::string::npos);
}

TEST_F(PlotHostile, ControlCharactersAreRefusedNamingTheField) {
  struct Case { std::string folder, method, solver, field; };
  for (const Case& c : {Case{"ctl_method", "x\nset output '|touch PWNED_c1'", "lse", "summary.method"},
                        Case{"ctl_solver", "free_shape", "lse\r!touch PWNED_c2", "summary.solver"},
                        Case{"ctl_folder\nsystem('touch PWNED_c3')", "free_shape", "lse", "result folder name"}}) {
    folder(c.folder, c.method, c.solver, kName);
    std::string err;
    const int rc = run({"plot", c.folder, "--out", "fig_" + c.field}, *work_, err);
    EXPECT_EQ(rc, 1) << c.field;
    EXPECT_NE(err.find(c.field), std::string::npos) << err;
    EXPECT_NE(err.find("control character"), std::string::npos) << err;
    EXPECT_TRUE(pwned(*work_).empty()) << pwned(*work_)[0];
  }
}

/// A result folder copied from elsewhere may hold links where the plotter writes: they are
/// replaced, never written through (before, each file's target was truncated and overwritten).
TEST_F(PlotHostile, LinksWhereThePlotterWritesAreReplacedNotFollowed) {
  folder("linked", "free_shape", "lse", "linked");
  const fs::path out = *work_ / "linked_out";
  fs::remove_all(out);
  fs::create_directories(out);
  std::vector<fs::path> victims;
  for (const char* name : {"data.csv", "arm.dat", "strobe.gp", "strobe.png", "capture_error.svg"}) {
    const fs::path victim = *work_ / (std::string("victim_") + name);
    std::ofstream(victim) << "precious";
    fs::create_symlink(victim, out / name);
    victims.push_back(victim);
  }
  std::string err;
  ASSERT_EQ(run({"plot", "linked", "--out", out.string()}, *work_, err), 0) << err;
  for (const fs::path& v : victims) EXPECT_EQ(slurp(v), "precious") << v;
  for (const char* name : {"data.csv", "arm.dat", "strobe.gp", "strobe.png", "capture_error.svg"}) {
    EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(out / name))) << name;
    EXPECT_GT(fs::file_size(out / name), 100u) << name;
  }
}

}  // namespace
