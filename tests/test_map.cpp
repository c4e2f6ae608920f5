// capture-sim map's library (client/map.h, docs/maps.md), without processes: the option parsers
// refuse every malformed range naming the option; make_map builds the GRID sweep (axes exact,
// solvers, the plane) and refuses what a planar robot cannot take; the reactionless region's edges
// separate exactly the cells in it from the others; the threshold only grows the region; a
// scenario name reaches the gnuplot scripts as a literal only. cli.map (tests/cli_map.cmake) runs
// the command itself against single runs.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

#include "client/map.h"
#include "scenario/sweep.h"
#include "shipped_scenario.h"

namespace capture::map {
namespace {

TEST(MapOptions, AxesParseAndEveryMalformedRangeIsRefusedNamingTheOption) {
  Axis a;
  std::string err;
  ASSERT_TRUE(parse_axis("--x", "0.2:1.4:40", a, err)) << err;
  EXPECT_EQ(a.min, 0.2);
  EXPECT_EQ(a.max, 1.4);
  EXPECT_EQ(a.count, 40);
  ASSERT_TRUE(parse_axis("--y", "-2:-1e-3:2", a, err)) << err;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", "expected MIN:MAX:N"},
      {"1:2", "expected MIN:MAX:N"},
      {"1:2:3:4", "expected MIN:MAX:N"},
      {"a:1:3", "MIN and MAX must be finite"},
      {"nan:1:3", "MIN and MAX must be finite"},
      {"inf:1:3", "MIN and MAX must be finite"},
      {"0:1e400:3", "MIN and MAX must be finite"},
      {"0x1:2:3", "MIN and MAX must be finite"},
      {" 0:1:3", "MIN and MAX must be finite"},
      {"0:1:", "N must be a whole number"},
      {"0:1:3.0", "N must be a whole number"},
      {"0:1:-3", "N must be a whole number"},
      {"0:1:99999999999999999999", "N must be a whole number"},
      {"0:1:1", "N must be >= 2"},
      {"0:1:0", "N must be >= 2"},
      {"1:1:3", "MIN must be < MAX"},
      {"2:1:3", "MIN must be < MAX"},
      {"1e7:2e7:2", "within [-1e6, 1e6] m"},
      {"0:1e-9:3", "at least 1e-6 m"},
  };
  for (const auto& [text, rule] : bad) {
    err.clear();
    EXPECT_FALSE(parse_axis("--x", text, a, err)) << text;
    EXPECT_EQ(err.rfind("--x '", 0), 0u) << text << ": " << err;
    EXPECT_NE(err.find(rule), std::string::npos) << text << ": " << err;
  }
}

TEST(MapOptions, SolversAreKnownNamesEachOnce) {
  std::vector<std::string> s;
  std::string err;
  ASSERT_TRUE(parse_solvers("LSE,LS", s, err)) << err;
  EXPECT_EQ(s, (std::vector<std::string>{"LSE", "LS"}));
  ASSERT_TRUE(parse_solvers("WEIGHTED,LSEI,LS,LSE", s, err)) << err;
  for (const char* text : {"", ",", "LSE,", "LSE,,LS", "LSE,FOO", "lse", "LSE,LSE", "LSE LS"}) {
    err.clear();
    EXPECT_FALSE(parse_solvers(text, s, err)) << text;
    EXPECT_EQ(err.rfind("--solvers", 0), 0u) << text << ": " << err;
  }
}

TEST(MapSolvers, AnotherKindDropsTheFieldsItDoesNotTake) {
  v1::Solver lse;
  lse.set_kind(v1::Solver::LSE);
  lse.set_reaction_axes(v1::Solver::XYZ);
  lse.set_reaction_damping(0.03);
  lse.set_task_damping(0.01);
  const v1::Solver ls = solver_for(lse, "LS");
  EXPECT_EQ(ls.kind(), v1::Solver::LS);
  EXPECT_EQ(ls.reaction_axes(), v1::Solver::REACTION_AXES_UNSPECIFIED);
  EXPECT_FALSE(ls.has_reaction_damping());
  EXPECT_EQ(ls.task_damping(), 0.01);  // the task's settings stay
  EXPECT_EQ(solver_for(lse, "LSE").SerializeAsString(), lse.SerializeAsString());
  const v1::Solver w = solver_for(lse, "WEIGHTED");
  EXPECT_EQ(w.kind(), v1::Solver::WEIGHTED);
  EXPECT_EQ(w.reaction_damping(), 0.03);
}

Request request(long nx, long ny) {
  Request r;
  r.x = {0.4, 1.2, nx};
  r.y = {0.0, 0.6, ny};
  return r;
}

TEST(MapBuild, APlanarMapIsAGridSweepOverTheTargetsStartPosition) {
  const v1::Scenario sc = test::load_scenario("paper_t2_0deg_free_shape_lse.json");
  Map m;
  std::vector<std::string> errors;
  ASSERT_TRUE(make_map(sc, request(5, 4), m, errors)) << (errors.empty() ? "" : errors[0]);
  EXPECT_EQ(m.plane, "xy");
  EXPECT_FALSE(m.spatial);
  ASSERT_EQ(m.xs.size(), 5u);
  ASSERT_EQ(m.ys.size(), 4u);
  EXPECT_EQ(m.xs.front(), 0.4);
  EXPECT_EQ(m.xs.back(), 1.2);
  EXPECT_EQ(m.ys.back(), 0.6);
  ASSERT_EQ(m.sweep.parameters_size(), 2);
  EXPECT_EQ(m.sweep.parameters(0).field(), "target.position.x");
  EXPECT_EQ(m.sweep.parameters(1).field(), "target.position.y");
  ASSERT_EQ(m.sweep.solvers_size(), 2);
  EXPECT_EQ(m.sweep.solvers(0).kind(), v1::Solver::LSE);
  EXPECT_EQ(m.sweep.solvers(1).kind(), v1::Solver::LS);
  EXPECT_EQ(io::sweep_size(m.sweep), 20);
  // Cell k = ix * ny + iy: the point's scenario differs from the base in the target's position only.
  v1::Scenario p;
  std::string err;
  ASSERT_TRUE(io::point_scenario(m.sweep, 2 * 4 + 3, 0, p, err)) << err;
  EXPECT_EQ(p.target().position().x(), m.xs[2]);
  EXPECT_EQ(p.target().position().y(), m.ys[3]);
  p.mutable_target()->mutable_position()->set_x(sc.target().position().x());
  p.mutable_target()->mutable_position()->set_y(sc.target().position().y());
  p.set_name(sc.name());
  EXPECT_EQ(p.SerializeAsString(), sc.SerializeAsString());
  EXPECT_EQ(m.base[0], sc.initial_state().base().x());
  EXPECT_EQ(m.target_velocity[0], 0.1);  // heading 0, speed 0.1
}

TEST(MapBuild, RefusalsNameTheOption) {
  const v1::Scenario planar = test::load_scenario("paper_t2_0deg_free_shape_lse.json");
  const auto refused = [&](const v1::Scenario& sc, Request r, const std::string& expect) {
    Map m;
    std::vector<std::string> errors;
    EXPECT_FALSE(make_map(sc, r, m, errors)) << expect;
    std::string all;
    for (const auto& e : errors) all += e + "\n";
    EXPECT_NE(all.find(expect), std::string::npos) << all;
  };
  Request r = request(3, 3);
  r.plane = "xz";
  refused(planar, r, "--plane: a planar robot is mapped in its own plane");
  r = request(3, 3);
  r.has_at = true;
  refused(planar, r, "--at: a planar robot is mapped in its own plane");
  refused(planar, request(400, 400), "400 x 400 cells x 2 solvers = 320000 runs; the limit is 100000");
  r = request(100000, 2);
  r.solvers = {"LSE"};
  refused(planar, r, "= 200000 runs");
  r = request(3, 3);
  r.threshold = -1;
  refused(planar, r, "--threshold");
  r = request(3, 3);
  r.threshold = std::nan("");
  refused(planar, r, "--threshold");
  // Exactly the limit is allowed: 50,000 cells x 2 solvers.
  Map m;
  std::vector<std::string> errors;
  EXPECT_TRUE(make_map(planar, request(250, 200), m, errors)) << (errors.empty() ? "" : errors[0]);
}

TEST(MapBuild, ASpatialMapTakesItsPlaneAndTheThirdCoordinate) {
  const v1::Scenario sc = test::load_scenario("spatial/servicer_7dof_free_shape_lse_position.json");
  Request r = request(2, 3);
  r.y = {2.3, 2.6, 3};
  r.plane = "xz";
  r.has_at = true;
  r.at = 0.12;
  Map m;
  std::vector<std::string> errors;
  ASSERT_TRUE(make_map(sc, r, m, errors)) << (errors.empty() ? "" : errors[0]);
  EXPECT_TRUE(m.spatial);
  EXPECT_EQ(m.axis[1], 'z');
  EXPECT_EQ(m.fixed_axis, 'y');
  EXPECT_EQ(m.fixed, 0.12);
  EXPECT_EQ(m.sweep.base().target().position().y(), 0.12);
  EXPECT_EQ(m.sweep.parameters(1).field(), "target.position.z");
  EXPECT_EQ(m.sweep.solvers(1).kind(), v1::Solver::LS);
  EXPECT_EQ(m.sweep.solvers(1).reaction_axes(), v1::Solver::REACTION_AXES_UNSPECIFIED);  // LS takes none
  const std::string json = map_json(m, 0);
  EXPECT_NE(json.find("\"plane\": \"xz\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"fixed\": {\"axis\": \"y\", \"value\": 0.12}"), std::string::npos) << json;
  r.at = std::nan("");
  EXPECT_FALSE(make_map(sc, r, m, errors));
}

/// A map of nx x ny cells and one LSE solver whose cells are reactionless where `in` says.
std::vector<Cell> synthetic(Map& m, long nx, long ny, const std::vector<double>& torque) {
  m = Map{};
  m.solvers = {"LSE"};
  m.threshold = 1e-9;
  for (long i = 0; i < nx; ++i) m.xs.push_back(0.1 * static_cast<double>(i));
  for (long i = 0; i < ny; ++i) m.ys.push_back(-0.2 + 0.2 * static_cast<double>(i));
  v1::Scenario base;
  std::vector<Cell> cells;
  for (long k = 0; k < nx * ny; ++k) {
    v1::RunSummary s;
    s.set_outcome("COMPLETED");
    s.set_captured(true);
    s.set_held(true);
    s.set_capture_time(1.0);
    s.set_max_abs_reaction_torque(torque[static_cast<std::size_t>(k)]);
    cells.push_back(cell(m, base, k, 0, &s));
  }
  return cells;
}

TEST(MapRegion, ItsEdgesSeparateExactlyTheCellsInsideFromTheOthers) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const long nx = 2 + static_cast<long>(rng() % 6), ny = 2 + static_cast<long>(rng() % 6);
    std::vector<double> torque;
    for (long k = 0; k < nx * ny; ++k) torque.push_back(rng() % 2 ? 1e-15 : 5.0);
    Map m;
    const std::vector<Cell> cells = synthetic(m, nx, ny, torque);
    const auto in = [&](long ix, long iy) {
      return ix >= 0 && ix < nx && iy >= 0 && iy < ny && cells[static_cast<std::size_t>(ix * ny + iy)].reactionless;
    };
    // Every pair of neighbours (the outside of the grid included) differing: one edge, at their common side.
    std::set<std::tuple<long, long, long, long>> expected;  // doubled cell coordinates of the edge's midpoint
    for (long ix = -1; ix <= nx; ++ix)
      for (long iy = -1; iy <= ny; ++iy) {
        if (ix + 1 <= nx && (iy >= 0 && iy < ny) && in(ix, iy) != in(ix + 1, iy)) expected.insert({2 * ix + 1, 2 * iy, 0, 1});
        if (iy + 1 <= ny && (ix >= 0 && ix < nx) && in(ix, iy) != in(ix, iy + 1)) expected.insert({2 * ix, 2 * iy + 1, 1, 0});
      }
    std::istringstream text(map_region_text(m, cells));
    std::set<std::tuple<long, long, long, long>> got;
    const double hx = 0.05, hy = 0.1;
    for (std::string line; std::getline(text, line);) {
      if (line.empty() || line[0] == '#') continue;
      double x0, y0, dx, dy;
      char c;
      std::istringstream l(line);
      ASSERT_TRUE(l >> x0 >> c >> y0 >> c >> dx >> c >> dy) << line;
      // The midpoint in half cells from cell (0, 0)'s centre.
      const double mx = (x0 + dx / 2 - m.xs[0]) / hx, my = (y0 + dy / 2 - m.ys[0]) / hy;
      ASSERT_NEAR(mx, std::round(mx), 1e-9) << line;
      ASSERT_NEAR(my, std::round(my), 1e-9) << line;
      EXPECT_TRUE(dx == 0 ? std::abs(dy - 2 * hy) < 1e-12 : std::abs(dx - 2 * hx) < 1e-12 && dy == 0) << line;
      EXPECT_TRUE(got.insert({std::lround(mx), std::lround(my), dx != 0, dy != 0}).second) << "edge twice: " << line;
    }
    EXPECT_EQ(got, expected) << "trial " << trial << ": " << nx << " x " << ny;
  }
}

TEST(MapRegion, RaisingTheThresholdNeverRemovesACell) {
  std::mt19937_64 rng(11);
  std::vector<double> torque;
  for (int k = 0; k < 36; ++k) torque.push_back(std::pow(10.0, -16.0 + 20.0 * static_cast<double>(rng() % 1000) / 1000.0));
  std::vector<bool> previous(36, false);
  for (double thr : {1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 1.0, 1e3, 1e6}) {
    Map m;
    std::vector<Cell> cells = synthetic(m, 6, 6, torque);  // at 1e-9
    m.threshold = thr;
    v1::Scenario base;
    for (long k = 0; k < 36; ++k) {
      v1::RunSummary s;
      s.set_outcome("COMPLETED");
      s.set_captured(true);
      s.set_max_abs_reaction_torque(torque[static_cast<std::size_t>(k)]);
      const Cell c = cell(m, base, k, 0, &s);
      EXPECT_EQ(c.reactionless, torque[static_cast<std::size_t>(k)] <= thr);
      EXPECT_TRUE(!previous[static_cast<std::size_t>(k)] || c.reactionless) << "cell " << k << " left at " << thr;
      previous[static_cast<std::size_t>(k)] = c.reactionless;
    }
  }
  // Not captured, or FAILED, is never reactionless, however high the threshold.
  Map m;
  synthetic(m, 2, 2, {0, 0, 0, 0});
  m.threshold = 1e300;
  v1::RunSummary s;
  s.set_outcome("COMPLETED");
  EXPECT_FALSE(cell(m, v1::Scenario{}, 0, 0, &s).reactionless);
  s.set_captured(true);
  s.set_outcome("FAILED");
  EXPECT_FALSE(cell(m, v1::Scenario{}, 0, 0, &s).reactionless);
  EXPECT_EQ(cell(m, v1::Scenario{}, 0, 0, nullptr).outcome, "MISSING");
}

TEST(MapFigures, TheScenarioNameIsAGnuplotLiteralOnly) {
  Map m;
  const std::vector<Cell> cells = synthetic(m, 3, 3, {1e-15, 1, 1e-15, 1, 1e-15, 1, 1e-15, 1, 1e-15});
  m.scenario_name = "neutral";
  std::vector<plot::Script> neutral, hostile;
  std::string err;
  ASSERT_TRUE(map_scripts(m, cells, neutral, err)) << err;
  m.scenario_name = "x'; system('touch /tmp/pwned'); print '`id`";
  ASSERT_TRUE(map_scripts(m, cells, hostile, err)) << err;
  ASSERT_EQ(neutral.size(), 5u);
  ASSERT_EQ(hostile.size(), neutral.size());
  for (std::size_t i = 0; i < neutral.size(); ++i) {
    EXPECT_EQ(hostile[i].name, neutral[i].name);
    std::string lit;
    ASSERT_TRUE(plot::gp_literal("n", m.scenario_name, lit, err));
    // The hostile script is the neutral one with the name's literal in place of the neutral literal's body.
    std::string expect = neutral[i].text;
    for (std::size_t at; (at = expect.find("'neutral")) != std::string::npos;)
      expect.replace(at, 8, lit.substr(0, lit.size() - 1));
    EXPECT_EQ(hostile[i].text, expect) << hostile[i].name;
  }
  m.scenario_name = "two\nlines";
  EXPECT_FALSE(map_scripts(m, cells, hostile, err));
  EXPECT_NE(err.find("scenario name: control character 0x0a"), std::string::npos) << err;
}

}  // namespace
}  // namespace capture::map

namespace capture::map {
namespace {

TEST(MapOverlays, ThePlanarArmIsTheLinkChainAndItsEndEffectorLiesInTheReach) {
  v1::Scenario sc = test::load_scenario("paper_t2_0deg_free_shape_lse.json");
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.1, 3.1), offset(-1.0, 1.0);
  const int n = sc.robot().links_size();
  const double mount = std::hypot(sc.robot().base().mount().x(), sc.robot().base().mount().y());
  for (int trial = 0; trial < 25; ++trial) {
    auto* is = sc.mutable_initial_state();
    is->clear_q();
    for (int i = 0; i < n; ++i) is->add_q(angle(rng));
    is->mutable_base()->set_x(offset(rng));
    is->mutable_base()->set_y(offset(rng));
    is->mutable_base()->set_theta(angle(rng));
    Map m;
    std::vector<std::string> errors;
    ASSERT_TRUE(make_map(sc, request(2, 2), m, errors)) << (errors.empty() ? "" : errors[0]);
    ASSERT_EQ(m.arm.size(), static_cast<std::size_t>(n + 2));  // base CoM, joints 1..n, end-effector
    EXPECT_EQ(m.arm[0][0], is->base().x());
    EXPECT_EQ(m.arm[0][1], is->base().y());
    const auto dist = [](const std::array<double, 2>& a, const std::array<double, 2>& b) { return std::hypot(a[0] - b[0], a[1] - b[1]); };
    EXPECT_NEAR(dist(m.arm[0], m.arm[1]), mount, 1e-12);
    for (int i = 0; i < n; ++i) EXPECT_NEAR(dist(m.arm[i + 1], m.arm[i + 2]), sc.robot().links(i).length(), 1e-12) << i;
    // Whatever the posture, the end-effector is in the free-floating annulus about C + R_b w0_base.
    ASSERT_EQ(m.reach, Map::Reach::kAnnulus);
    const double d = dist(m.arm.back(), {m.reach_centre[0], m.reach_centre[1]});
    EXPECT_LE(d, m.reach_r_max + 1e-12) << trial;
    EXPECT_GE(d, m.reach_r_min - 1e-12) << trial;
    const auto lines = reach_section(m);
    ASSERT_FALSE(lines.empty());
    for (const auto& p : lines[0]) EXPECT_NEAR(dist(p, {m.reach_centre[0], m.reach_centre[1]}), m.reach_r_max, 1e-12);
  }
}

TEST(MapOverlays, TheSpatialShellIsCutByTheMapPlane) {
  const v1::Scenario sc = test::load_scenario("spatial/servicer_7dof_free_shape_lse_position.json");
  for (const char* plane : {"xy", "xz", "yz"}) {
    Request r = request(2, 2);
    r.plane = plane;
    Map m;
    std::vector<std::string> errors;
    ASSERT_TRUE(make_map(sc, r, m, errors)) << (errors.empty() ? "" : errors[0]);
    ASSERT_EQ(m.reach, Map::Reach::kShell) << plane;
    ASSERT_GE(m.arm.size(), 3u);
    const auto idx = [](char a) { return a == 'x' ? 0 : a == 'y' ? 1 : 2; };
    const auto lines = reach_section(m);
    ASSERT_FALSE(lines.empty()) << plane;
    for (const auto& p : lines[0]) {  // every point of the outer circle on the sphere of radius r_max
      const double dx = p[0] - m.reach_centre[idx(m.axis[0])], dy = p[1] - m.reach_centre[idx(m.axis[1])];
      const double dz = m.fixed - m.reach_centre[idx(m.fixed_axis)];
      EXPECT_NEAR(std::sqrt(dx * dx + dy * dy + dz * dz), m.reach_r_max, 1e-9) << plane;
    }
    // A plane beyond the shell cuts nothing.
    r.has_at = true;
    r.at = m.reach_centre[idx(m.fixed_axis)] + m.reach_r_max + 0.5;
    ASSERT_TRUE(make_map(sc, r, m, errors)) << (errors.empty() ? "" : errors[0]);
    EXPECT_TRUE(reach_section(m).empty()) << plane;
    EXPECT_EQ(map_reach_text(m).find('\n') + 1, map_reach_text(m).size());  // the comment line only
  }
}

}  // namespace
}  // namespace capture::map
