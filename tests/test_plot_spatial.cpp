// capture-sim plot of spatial runs (the real binaries): the servicer_7dof
// free-shape capture with LSE and with LS, run by capture-sim run, then plotted
// together. Checks the files and what they hold against independent sources:
// the strobe's end-effector points (forward kinematics of the URDF in
// scenario.json, done by the plotter) against the trajectory's ee columns (the
// simulator's), the grasp points against the target columns, the attitude
// error column against summary.json, and the SVGs' panels, labels and series.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "run_binary.h"
#include "scenario/scenario_io.h"

namespace fs = std::filesystem;
using namespace capture;

namespace {

const char* kLse = "servicer_7dof_free_shape_lse_position";
const char* kLs = "servicer_7dof_free_shape_ls_position";
constexpr int kFrames = 12;  // strobe instants (plot_script.h kStrobeFrames)
constexpr int kJoints = 7;

struct Csv {
  std::vector<std::string> cols;
  std::vector<std::vector<double>> rows;
  int col(const std::string& n) const {
    const auto it = std::find(cols.begin(), cols.end(), n);
    return it == cols.end() ? -1 : static_cast<int>(it - cols.begin());
  }
};

Csv read_csv(const fs::path& p) {
  Csv c;
  std::istringstream in(test::slurp(p));
  std::string line;
  std::getline(in, line);
  std::stringstream hs(line);
  for (std::string s; std::getline(hs, s, ',');) c.cols.push_back(s);
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::stringstream ls(line);
    for (std::string s; std::getline(ls, s, ',');) r.push_back(std::stod(s));
    c.rows.push_back(r);
  }
  return c;
}

/// arm.dat as gnuplot reads it: indexes (separated by two blank lines) of segment rows
/// x0,y0,z0,x1,y1,z1; '#' lines are comments.
using Segment = std::array<double, 6>;
std::vector<std::vector<Segment>> read_indexes(const fs::path& p) {
  std::vector<std::vector<Segment>> idx(1);
  std::istringstream in(test::slurp(p));
  int blanks = 0;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] == '#') continue;
    if (line.empty()) {
      ++blanks;
      continue;
    }
    if (blanks >= 2) idx.emplace_back();
    blanks = 0;
    Segment v{};
    std::stringstream ls(line);
    std::string s;
    for (double& x : v) {
      std::getline(ls, s, ',');
      x = std::stod(s);
    }
    idx.back().push_back(v);
  }
  return idx;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

fs::path g_work;
fs::path work() { return g_work; }

void EveryFigureIsAPngAndAnSvg() {
  std::vector<fs::path> figs = {work() / "fig" / "compare"};
  for (const char* c : {kLse, kLs})
    for (const char* f : {"strobe", "abscissa", "joints", "capture_error"}) figs.push_back(work() / "fig" / c / f);
  for (const auto& f : figs) {
    const std::string png = test::slurp(f.string() + ".png");
    ASSERT_GT(png.size(), 20000u) << f;
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << f;
    const std::string svg = test::slurp(f.string() + ".svg");
    EXPECT_NE(svg.find("<svg"), std::string::npos) << f;
    EXPECT_NE(svg.find("</svg>"), std::string::npos) << f;
  }
}

void StrobeHasFourViewsTheMomentAndTheAttitudeWithUnits() {
  const std::string svg = test::slurp(work() / "fig" / kLse / "strobe.svg");
  for (const char* want : {"Stroboscopic view and reaction moment", "oblique view", "xy projection", "xz projection", "yz projection",
                           "x [m]", "y [m]", "z [m]", "T [N m]", "|T|", "attitude error [rad]", "t [s]", "end-effector path",
                           "grasp point path", "arm (12 instants)", "base"})
    EXPECT_NE(svg.find(want), std::string::npos) << "strobe.svg lacks '" << want << "'";
  // Each of the 4 views draws 6 series per strobe instant (the arm's segments and joints, the
  // base box, the end-effector point, the target's lever and grasp point) and 2 paths (the
  // end-effector's, the grasp point's); the oblique view 3 legend keys; beneath, Tx, Ty, Tz,
  // |T| and the attitude error. gnuplot's SVG has one group per series.
  const std::size_t views = 4 * (6 * kFrames + 2) + 3, lower = 4 + 1;
  EXPECT_EQ(count(svg, "<g id=\"gnuplot_plot_"), views + lower);
}

void StrobeEndEffectorPointsAreTheTrajectorysEeColumns() {
  // The plotter's forward kinematics of the URDF (scenario.json) at each strobe row's q against
  // the simulator's end-effector columns, and its grasp points against the target columns.
  for (const char* c : {kLse, kLs}) {
    const Csv tr = read_csv(work() / c / "trajectory.csv");
    const auto idx = read_indexes(work() / "fig" / c / "arm.dat");
    ASSERT_EQ(idx.size(), static_cast<std::size_t>(4 * kFrames)) << c;
    const int ee = tr.col("ee_x"), tg = tr.col("target_x");
    ASSERT_GE(ee, 0);
    ASSERT_GE(tg, 0);
    double worst_ee = 0, worst_grasp = 0, reach = 0;
    for (int k = 0; k < kFrames; ++k) {
      const auto& row = tr.rows[(tr.rows.size() - 1) * k / (kFrames - 1)];
      const auto& arm = idx[4 * k];
      ASSERT_EQ(arm.size(), static_cast<std::size_t>(kJoints + 1)) << "one segment per body and one to the end-effector";
      for (std::size_t i = 1; i < arm.size(); ++i)  // a serial arm: each segment starts where the previous ends
        for (int a = 0; a < 3; ++a) EXPECT_EQ(arm[i][a], arm[i - 1][3 + a]);
      ASSERT_EQ(idx[4 * k + 1].size(), 12u) << "a box has 12 edges";
      ASSERT_EQ(idx[4 * k + 2].size(), 1u);
      ASSERT_EQ(idx[4 * k + 3].size(), 1u);
      const Segment& point = idx[4 * k + 2][0];
      for (int a = 0; a < 3; ++a) {
        worst_ee = std::max(worst_ee, std::abs(point[a] - row[ee + a]));
        worst_ee = std::max(worst_ee, std::abs(arm.back()[3 + a] - row[ee + a]));  // the arm ends at the point
        worst_grasp = std::max(worst_grasp, std::abs(idx[4 * k + 3][0][3 + a] - row[tg + a]));
      }
      reach = std::max(reach, std::hypot(arm.back()[3] - arm.front()[0], arm.back()[4] - arm.front()[1], arm.back()[5] - arm.front()[2]));
    }
    EXPECT_LT(worst_ee, 1e-9) << c << " [m]";
    EXPECT_LT(worst_grasp, 1e-9) << c << " [m]";
    EXPECT_GT(reach, 0.5) << c << ": the arm is drawn, not a point";
  }
}

void AttitudeErrorColumnMatchesTheSummary() {
  for (const char* c : {kLse, kLs}) {
    const Csv d = read_csv(work() / "fig" / c / "data.csv");
    v1::RunSummary s;
    std::string text = test::slurp(work() / c / "summary.json"), err;
    ASSERT_TRUE(io::parse_summary_json(text, s, err)) << err;
    const int a = d.col("base_attitude_error"), tn = d.col("reaction_t_norm"), tx = d.col("reaction_tx");
    ASSERT_GE(a, 0);
    ASSERT_GE(tn, 0);
    EXPECT_NEAR(d.rows.back()[a], s.final_attitude_error(), 1e-12) << c;
    double peak_att = 0, peak_t = 0;
    for (const auto& r : d.rows) {
      peak_att = std::max(peak_att, r[a]);
      peak_t = std::max(peak_t, r[tn]);
      EXPECT_NEAR(r[tn], std::sqrt(r[tx] * r[tx] + r[tx + 1] * r[tx + 1] + r[tx + 2] * r[tx + 2]), 1e-12);
    }
    EXPECT_LE(peak_att, s.base_attitude_drift() * (1 + 1e-12) + 1e-15) << c << ": rows are a subset of the stages";
    EXPECT_LE(peak_t, s.max_abs_reaction_torque() * (1 + 1e-12) + 1e-15) << c;
  }
}

void JointsAndErrorsAreLabelled() {
  const std::string joints = test::slurp(work() / "fig" / kLse / "joints.svg");
  v1::RunSummary s;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work() / kLse / "summary.json"), s, err)) << err;
  ASSERT_EQ(s.joint_names_size(), kJoints);
  for (const std::string want : {"q [rad]", "dq/dt [rad/s]", "t [s]", "Joints: "})
    EXPECT_NE(joints.find(want), std::string::npos) << want;
  for (int i = 0; i < kJoints; ++i) {
    const std::string key = "q" + std::to_string(i + 1) + " " + s.joint_names(i);
    EXPECT_NE(joints.find(key), std::string::npos) << key;
  }
  const std::string e = test::slurp(work() / "fig" / kLse / "capture_error.svg");
  for (const char* want : {"Capture error", "|e| [m]", "[m/s]", "position error", "velocity error"})
    EXPECT_NE(e.find(want), std::string::npos) << want;
  if (s.captured()) EXPECT_NE(e.find("capture<"), std::string::npos);
  const std::string a = test::slurp(work() / "fig" / kLse / "abscissa.svg");
  for (const char* want : {"s [m]", "ds/dt [m/s]"}) EXPECT_NE(a.find(want), std::string::npos) << want;
}

void CompareOverlaysLseAndLs() {
  const std::string svg = test::slurp(work() / "fig" / "compare.svg");
  for (const char* want : {"Comparison (spatial runs)", "reaction moment |T| [N m]", "base attitude error [rad]", "|e| [m]", "s [m]"})
    EXPECT_NE(svg.find(want), std::string::npos) << want;
  EXPECT_EQ(count(svg, std::string("<text>") + kLse + "</text>"), 4u) << "one keyed series per panel";
  EXPECT_EQ(count(svg, std::string("<text>") + kLs + "</text>"), 4u);
  // What the figure is for: LSE keeps the reaction moment and the base attitude at round-off,
  // LS does not (the data it draws).
  const Csv lse = read_csv(work() / "fig" / "data_0.csv"), ls = read_csv(work() / "fig" / "data_1.csv");
  auto peak = [](const Csv& c, const char* n) {
    double m = 0;
    for (const auto& r : c.rows) m = std::max(m, r[c.col(n)]);
    return m;
  };
  EXPECT_LT(peak(lse, "reaction_t_norm"), 1e-6 * peak(ls, "reaction_t_norm"));
  EXPECT_LT(peak(lse, "base_attitude_error"), 1e-6 * peak(ls, "base_attitude_error"));
}

void PlanarAndSpatialTogetherIsAClearError() {
  const fs::path planar = work() / "planar";
  auto r = test::run_binary({CAPTURE_SIM_BIN, "run", std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t2_0deg_free_shape_lse.json",
                             "--out", planar.string()},
                            work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_binary({CAPTURE_SIM_BIN, "plot", planar.string(), (work() / kLse).string(), "--out", (work() / "mixed").string()},
                       work(), 120);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("not both planar or both spatial"), std::string::npos) << r.err;
}

void TreeRobotWithPoseTask() {
  // The dual-arm servicer (a tree of 14 joints), tumbling target, POSE: one segment per body
  // (each from its parent's joint frame) and one to the end-effector; the POSE error panels.
  const char* c = "dual_arm_servicer_tumbling_free_shape_lse_pose";
  auto r = test::run_binary({CAPTURE_SIM_BIN, "run", std::string(CAPTURE_SOURCE_DIR) + "/scenarios/spatial/" + c + ".json", "--out",
                             (work() / c).string()},
                            work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_binary({CAPTURE_SIM_BIN, "plot", (work() / c).string(), "--out", (work() / "pose").string()}, work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  const Csv tr = read_csv(work() / c / "trajectory.csv");
  const auto idx = read_indexes(work() / "pose" / "arm.dat");
  ASSERT_EQ(idx.size(), static_cast<std::size_t>(4 * kFrames));
  const int ee = tr.col("ee_x");
  double worst = 0;
  for (int k = 0; k < kFrames; ++k) {
    ASSERT_EQ(idx[4 * k].size(), 15u);
    const auto& row = tr.rows[(tr.rows.size() - 1) * k / (kFrames - 1)];
    for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(idx[4 * k + 2][0][a] - row[ee + a]));
  }
  EXPECT_LT(worst, 1e-9) << "[m]";
  const std::string e = test::slurp(work() / "pose" / "capture_error.svg");
  for (const char* want : {"orientation error", "angular velocity error", "[rad/s]", "|e"}) EXPECT_NE(e.find(want), std::string::npos) << want;
}

void GraspRunHasTheWrenchPanel() {
  // The shipped COMPLIANT run: its grasp_* columns give the grasp wrench panel beneath the reaction panel,
  // |f| and |moment| from the CSV's components, their largest row values within the summary's peaks
  // (the rows are a subset of the steps the peaks are taken over).
  const char* c = "dual_arm_servicer_compliant_grasp_free_shape_lse_pose";
  auto r = test::run_binary({CAPTURE_SIM_BIN, "run", std::string(CAPTURE_SOURCE_DIR) + "/scenarios/spatial/" + c + ".json", "--out",
                             (work() / c).string()},
                            work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_binary({CAPTURE_SIM_BIN, "plot", (work() / c).string(), "--out", (work() / "grasp").string()}, work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string svg = test::slurp(work() / "grasp" / "strobe.svg");
  for (const char* want : {"grasp wrench on the target", "grasp |f| [N]", "grasp |moment| [N m]", "T [N m]", "attitude error [rad]"})
    EXPECT_NE(svg.find(want), std::string::npos) << "strobe.svg lacks '" << want << "'";
  EXPECT_LT(svg.find("T [N m]"), svg.find("grasp |f| [N]")) << "the grasp panel comes after (beneath) the reaction panel";
  const std::size_t views = 4 * (6 * kFrames + 2) + 3, lower = 4 + 2 + 1;
  EXPECT_EQ(count(svg, "<g id=\"gnuplot_plot_"), views + lower);
  const Csv d = read_csv(work() / "grasp" / "data.csv");
  v1::RunSummary s;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work() / c / "summary.json"), s, err)) << err;
  const int fn = d.col("grasp_f_norm"), tn = d.col("grasp_t_norm"), fx = d.col("grasp_fx"), tx = d.col("grasp_tx");
  ASSERT_GE(fn, 0);
  ASSERT_GE(tn, 0);
  ASSERT_GE(fx, 0);
  ASSERT_GE(tx, 0);
  double peak_f = 0, peak_t = 0;
  for (const auto& row : d.rows) {
    EXPECT_NEAR(row[fn], std::hypot(row[fx], row[fx + 1], row[fx + 2]), 1e-12 * (1 + row[fn]));
    EXPECT_NEAR(row[tn], std::hypot(row[tx], row[tx + 1], row[tx + 2]), 1e-12 * (1 + row[tn]));
    peak_f = std::max(peak_f, row[fn]);
    peak_t = std::max(peak_t, row[tn]);
  }
  ASSERT_TRUE(s.has_grasp_peak_force());
  EXPECT_GT(peak_f, 0.5 * s.grasp_peak_force());
  EXPECT_LE(peak_f, s.grasp_peak_force() * (1 + 1e-12));
  EXPECT_GT(peak_t, 0.5 * s.grasp_peak_torque());
  EXPECT_LE(peak_t, s.grasp_peak_torque() * (1 + 1e-12));
  // A run without a grasp has no such panel (the servicer's LSE run plotted above).
  EXPECT_EQ(test::slurp(work() / "fig" / kLse / "strobe.svg").find("grasp wrench"), std::string::npos);
}

void GraspCampaignFiguresAreScattered() {
  // The shipped RIGID grasp campaign cut to 2 seeds x 1 noise: plot-sweep --y takes the grasp figures; the
  // scatter figure of each exists with its axis label, and campaign_<j>.csv holds each run's summary values.
  std::string text = test::slurp(fs::path(CAPTURE_SOURCE_DIR) / "scenarios" / "campaigns" / "paper_45deg_sensed_rigid_grasp.json");
  const std::string rel = "\"../spatial/", abs = "\"" + std::string(CAPTURE_SOURCE_DIR) + "/scenarios/spatial/";
  ASSERT_NE(text.find(rel), std::string::npos);
  text.replace(text.find(rel), rel.size(), abs);
  // parameters[0] (sensing.position_noise) and parameters[1] (sensing.seed): their value lists replaced.
  std::size_t at = 0;
  for (const char* values : {"[0.001]", "[1, 2]"}) {
    at = text.find("\"values\": [", at);
    ASSERT_NE(at, std::string::npos) << values;
    const std::size_t open = text.find('[', at), close = text.find(']', open);
    text.replace(open, close - open + 1, values);
    at = open + 1;
  }
  const fs::path json = work() / "grasp_campaign.json";
  {
    std::ofstream f(json);
    f << text;
  }
  auto r = test::run_binary({CAPTURE_SIM_BIN, "sweep", json.string(), "--out", (work() / "sweep").string()}, work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  r = test::run_binary({CAPTURE_SIM_BIN, "plot-sweep", (work() / "sweep").string(), "--out", (work() / "sweep_fig").string(), "--y",
                        "grasp_peak_force", "--y", "grasp_peak_torque", "--y", "grasp_linear_impulse", "--y", "contact_energy_lost"},
                       work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::pair<const char*, const char*> figs[] = {{"grasp_peak_force", "peak grasp |f| [N]"},
                                                      {"grasp_peak_torque", "peak grasp |moment| [N m]"},
                                                      {"grasp_linear_impulse", "grasp |linear impulse| [N s]"},
                                                      {"contact_energy_lost", "contact energy lost [J]"}};
  const std::string hist = test::slurp(work() / "sweep_fig" / "campaign_histograms.svg");
  for (const auto& [name, label] : figs) {
    const std::string svg = test::slurp(work() / "sweep_fig" / (std::string("campaign_scatter_") + name + ".svg"));
    EXPECT_NE(svg.find(label), std::string::npos) << name;
    EXPECT_NE(hist.find(label), std::string::npos) << "histogram panel " << name;
  }
  int checked = 0;
  for (int j = 0; j < 2; ++j) {  // LSE, LS
    const Csv cc = read_csv(work() / "sweep_fig" / ("campaign_" + std::to_string(j) + ".csv"));
    ASSERT_EQ(cc.rows.size(), 2u) << j;
    for (const auto& row : cc.rows) {
      char idx[16];
      std::snprintf(idx, sizeof idx, "%06d", static_cast<int>(row[0]));
      v1::RunSummary s;
      std::string err;
      ASSERT_TRUE(io::parse_summary_json(test::slurp(work() / "sweep" / "points" / idx / (j ? "LS" : "LSE") / "summary.json"), s, err))
          << err;
      ASSERT_TRUE(s.has_contact_energy_lost()) << idx << ": the grasp was made";
      const auto& L = s.grasp_linear_impulse();
      EXPECT_EQ(row[cc.col("grasp_peak_force")], s.grasp_peak_force());
      EXPECT_EQ(row[cc.col("grasp_peak_torque")], s.grasp_peak_torque());
      EXPECT_NEAR(row[cc.col("grasp_linear_impulse")], std::sqrt(L.x() * L.x() + L.y() * L.y() + L.z() * L.z()), 1e-15);
      EXPECT_EQ(row[cc.col("contact_energy_lost")], s.contact_energy_lost());
      EXPECT_GT(row[cc.col("grasp_peak_force")], 0.0);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4);
  r = test::run_binary({CAPTURE_SIM_BIN, "plot-sweep", (work() / "sweep").string(), "--out", (work() / "sweep_bad").string(), "--y",
                        "grasp_force"},
                       work(), 120);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("contact_energy_lost"), std::string::npos) << "the error lists the figures: " << r.err;
}

}  // namespace

// One test (ctest runs each gtest test in its own process): the two runs and the plot once,
// then every check, each under its own name.
TEST(PlotSpatial, ServicerLseAndLsRunPlottedAndChecked) {
  g_work = fs::temp_directory_path() / ("capture_plot_spatial_" + std::to_string(::getpid()));
  fs::remove_all(g_work);
  fs::create_directories(g_work);
  for (const char* c : {kLse, kLs}) {
    const auto r = test::run_binary({CAPTURE_SIM_BIN, "run", std::string(CAPTURE_SOURCE_DIR) + "/scenarios/spatial/" + c + ".json",
                                     "--out", (work() / c).string()},
                                    work(), 120);
    ASSERT_EQ(r.rc, 0) << c << ": " << r.err;
  }
  const auto r = test::run_binary({CAPTURE_SIM_BIN, "plot", (work() / kLse).string(), (work() / kLs).string(), "--out",
                                   (work() / "fig").string()},
                                  work(), 120);
  ASSERT_EQ(r.rc, 0) << r.err;
  {
    SCOPED_TRACE("EveryFigureIsAPngAndAnSvg");
    EveryFigureIsAPngAndAnSvg();
  }
  {
    SCOPED_TRACE("StrobeHasFourViewsTheMomentAndTheAttitudeWithUnits");
    StrobeHasFourViewsTheMomentAndTheAttitudeWithUnits();
  }
  {
    SCOPED_TRACE("StrobeEndEffectorPointsAreTheTrajectorysEeColumns");
    StrobeEndEffectorPointsAreTheTrajectorysEeColumns();
  }
  {
    SCOPED_TRACE("AttitudeErrorColumnMatchesTheSummary");
    AttitudeErrorColumnMatchesTheSummary();
  }
  {
    SCOPED_TRACE("JointsAndErrorsAreLabelled");
    JointsAndErrorsAreLabelled();
  }
  {
    SCOPED_TRACE("CompareOverlaysLseAndLs");
    CompareOverlaysLseAndLs();
  }
  {
    SCOPED_TRACE("PlanarAndSpatialTogetherIsAClearError");
    PlanarAndSpatialTogetherIsAClearError();
  }
  {
    SCOPED_TRACE("TreeRobotWithPoseTask");
    TreeRobotWithPoseTask();
  }
  {
    SCOPED_TRACE("GraspRunHasTheWrenchPanel");
    GraspRunHasTheWrenchPanel();
  }
  {
    SCOPED_TRACE("GraspCampaignFiguresAreScattered");
    GraspCampaignFiguresAreScattered();
  }
  if (!HasFailure()) fs::remove_all(g_work);
}
