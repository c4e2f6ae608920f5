// The gnuplot scripts and data files of a map's figures (map.h). As plot_script.cpp: no byte
// of data reaches gnuplot as program text. Rows go through files with fixed names (map_<j>.csv,
// map_region.csv, map_marks.csv) in gnuplot's working folder; the scenario name and the
// solver labels become single-quoted literals (plot::gp_literal) shown noenhanced; the only
// other text is numbers (io::append_double of finite values) and the fixed strings below.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "map.h"
#include "scenario/scenario_io.h"

namespace capture::map {
namespace {

std::string num(double v) {
  std::string s;
  if (!std::isfinite(v)) return "0";  // never reached with a valid map: every number here is finite
  io::append_double(s, v);
  return s;
}

void put(std::string& out, double v) {
  if (std::isnan(v)) out += "NaN";
  else io::append_double(out, v);
}

/// Figure columns of map_<j>.csv (1-based): x, y, category, capture time, peak |T| (clamped to the
/// log axis' floor), min reaction sigma, joint rate fraction. The figures are drawn for COMPLETED
/// runs only (a FAILED run's peaks are those of its divergence: they would set every colour scale);
/// map_captured shows why a cell is blank.
constexpr int kColCategory = 3, kColTime = 4, kColTorque = 5, kColSigma = 6, kColRate = 7;

/// The log colour axis' floor of the peak |T|: the smallest positive value met (at least 1e-18).
double torque_floor(const std::vector<Cell>& cells) {
  double lo = std::numeric_limits<double>::infinity();
  for (const Cell& c : cells)
    if (c.outcome == "COMPLETED" && c.max_abs_reaction_torque > 0) lo = std::min(lo, c.max_abs_reaction_torque);
  return std::isfinite(lo) ? std::max(lo, 1e-18) : 1e-18;
}

/// [lo, hi] of the finite values of `f` over the cells of the solvers `use` (false: none).
template <class F>
bool range_of(const std::vector<Cell>& cells, const std::vector<bool>& use, F f, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  for (const Cell& c : cells) {
    if (!use[static_cast<std::size_t>(c.solver)] || c.outcome != "COMPLETED") continue;
    const double v = f(c);
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return lo <= hi;
}

bool any_finite(const std::vector<Cell>& cells, int solver, int col) {
  for (const Cell& c : cells) {
    if (c.solver != solver || c.outcome != "COMPLETED") continue;
    const double v = col == kColTime ? c.capture_time : col == kColTorque ? c.max_abs_reaction_torque
                   : col == kColSigma ? c.min_reaction_sigma : col == kColRate ? c.joint_rate_fraction : 0.0;
    if (std::isfinite(v)) return true;
  }
  return false;
}

/// [px] one panel: the plot, then its colour box and the box's labels to the right.
constexpr int kPanelWidth = 640;

/// Panel p of n: the plot between fixed screen margins (the colour box and its labels fit in the right one).
std::string panel_margins(int p, int n) {
  const double w = 1.0 / n, px = 1.0 / (kPanelWidth * n);
  return "set lmargin at screen " + num(p * w + 80 * px) + "\nset rmargin at screen " + num((p + 1) * w - 190 * px) +
         "\nset tmargin at screen 0.86\nset bmargin at screen 0.24\n";
}

std::string axis_label(char a) { return std::string("'target ") + a + " at t = 0 [m]'"; }

struct Frame {
  double xlo, xhi, ylo, yhi;
  double hx, hy;  // half a cell
};

Frame frame(const Map& m) {
  Frame f{};
  f.hx = (m.xs.back() - m.xs.front()) / static_cast<double>(m.xs.size() - 1) / 2;
  f.hy = (m.ys.back() - m.ys.front()) / static_cast<double>(m.ys.size() - 1) / 2;
  f.xlo = std::min({m.xs.front() - f.hx, m.base[0], m.target[0]});
  f.xhi = std::max({m.xs.back() + f.hx, m.base[0], m.target[0]});
  f.ylo = std::min({m.ys.front() - f.hy, m.base[1], m.target[1]});
  f.yhi = std::max({m.ys.back() + f.hy, m.base[1], m.target[1]});
  for (const auto& p : m.arm) {  // the arm in the frame too (the reach may leave it: gnuplot clips)
    f.xlo = std::min(f.xlo, p[0]);
    f.xhi = std::max(f.xhi, p[0]);
    f.ylo = std::min(f.ylo, p[1]);
    f.yhi = std::max(f.yhi, p[1]);
  }
  const double pad = 0.04 * std::max(f.xhi - f.xlo, f.yhi - f.ylo);
  f.xlo -= pad;
  f.xhi += pad;
  f.ylo -= pad;
  f.yhi += pad;
  return f;
}

/// Both terminals (as plot_script.cpp's figures): NAME.png and NAME.svg from one body.
plot::Script terminals(const std::string& name, int panels, const std::string& body) {
  std::ostringstream f;
  const std::string size = std::to_string(kPanelWidth * std::max(panels, 1)) + ",620";
  for (const bool png : {true, false}) {
    f << "set terminal " << (png ? "pngcairo" : "svg") << " size " << size << " enhanced font 'DejaVu Sans,10'"
      << (png ? "" : " background '#ffffff'") << "\nset output '" << name << (png ? ".png" : ".svg") << "'\n"
      << "set datafile separator ','\n" << body << "\nunset multiplot\nset output\nreset\n";
  }
  return {name, f.str()};
}

}  // namespace

std::string map_data(std::size_t j) { return "map_" + std::to_string(j) + ".csv"; }

std::string map_data_text(const Map& m, const std::vector<Cell>& cells, int solver) {
  const double floor = torque_floor(cells);
  std::string out = "# x,y,category,capture_time,max_abs_reaction_torque (>= " + num(floor) +
                    "),min_reaction_sigma,joint_rate_fraction\n";
  long last_ix = -1;
  for (const Cell& c : cells) {
    if (c.solver != solver) continue;
    if (last_ix >= 0 && c.ix != last_ix) out += "\n";
    last_ix = c.ix;
    put(out, c.x);
    out += ',';
    put(out, c.y);
    out += ',';
    out += std::to_string(category(c));
    out += ',';
    const bool drawn = c.outcome == "COMPLETED";
    const double nan = std::numeric_limits<double>::quiet_NaN();
    put(out, drawn ? c.capture_time : nan);
    out += ',';
    put(out, drawn && !std::isnan(c.max_abs_reaction_torque) ? std::max(c.max_abs_reaction_torque, floor) : nan);
    out += ',';
    put(out, drawn ? c.min_reaction_sigma : nan);
    out += ',';
    put(out, drawn ? c.joint_rate_fraction : nan);
    out += "\n";
  }
  (void)m;
  return out;
}

std::string map_region_text(const Map& m, const std::vector<Cell>& cells) {
  const int rs = region_solver(m);
  std::string out = "# edges of the reactionless region: x0,y0,dx,dy [m]\n";
  if (rs < 0) return out;
  const long nx = static_cast<long>(m.xs.size()), ny = static_cast<long>(m.ys.size());
  std::vector<char> in(static_cast<std::size_t>(nx * ny), 0);
  for (const Cell& c : cells)
    if (c.solver == rs) in[static_cast<std::size_t>(c.ix * ny + c.iy)] = c.reactionless;
  const Frame f = frame(m);
  const auto at = [&](long ix, long iy) { return ix >= 0 && ix < nx && iy >= 0 && iy < ny && in[static_cast<std::size_t>(ix * ny + iy)]; };
  const auto seg = [&](double x0, double y0, double dx, double dy) {
    put(out, x0);
    out += ',';
    put(out, y0);
    out += ',';
    put(out, dx);
    out += ',';
    put(out, dy);
    out += "\n";
  };
  for (long ix = -1; ix < nx; ++ix)  // vertical edges between columns ix and ix + 1
    for (long iy = 0; iy < ny; ++iy)
      if (at(ix, iy) != at(ix + 1, iy)) {
        const double x = ix < 0 ? m.xs.front() - f.hx : m.xs[static_cast<std::size_t>(ix)] + f.hx;
        seg(x, m.ys[static_cast<std::size_t>(iy)] - f.hy, 0, 2 * f.hy);
      }
  for (long iy = -1; iy < ny; ++iy)  // horizontal edges between rows iy and iy + 1
    for (long ix = 0; ix < nx; ++ix)
      if (at(ix, iy) != at(ix, iy + 1)) {
        const double y = iy < 0 ? m.ys.front() - f.hy : m.ys[static_cast<std::size_t>(iy)] + f.hy;
        seg(m.xs[static_cast<std::size_t>(ix)] - f.hx, y, 2 * f.hx, 0);
      }
  return out;
}

std::string map_marks_text(const Map& m) {
  const Frame f = frame(m);
  std::string out = "# base position at t = 0\n";
  out += num(m.base[0]) + "," + num(m.base[1]) + "\n\n\n# the scenario's target at t = 0\n";
  out += num(m.target[0]) + "," + num(m.target[1]) + "\n\n\n# target velocity (direction; 15% of the frame)\n";
  const double v = std::hypot(m.target_velocity[0], m.target_velocity[1]);
  const double len = v > 0 ? 0.15 * std::max(f.xhi - f.xlo, f.yhi - f.ylo) / v : 0.0;
  out += num(m.target[0]) + "," + num(m.target[1]) + "," + num(m.target_velocity[0] * len) + "," +
         num(m.target_velocity[1] * len) + "\n";
  return out;
}

std::string map_arm_text(const Map& m) {
  std::string out = "# the arm at t = 0 in the plane: base, joints, end-effector [m]\n";
  for (const auto& p : m.arm) out += num(p[0]) + "," + num(p[1]) + "\n";
  out += "\n\n# the end-effector at t = 0\n";
  if (!m.arm.empty()) out += num(m.arm.back()[0]) + "," + num(m.arm.back()[1]) + "\n";
  return out;
}

std::vector<std::vector<std::array<double, 2>>> reach_section(const Map& m) {
  std::vector<std::vector<std::array<double, 2>>> out;
  if (m.reach == Map::Reach::kNone) return out;
  const auto idx = [](char a) { return a == 'x' ? 0 : a == 'y' ? 1 : 2; };
  const double cx = m.reach_centre[idx(m.axis[0])], cy = m.reach_centre[idx(m.axis[1])];
  const Frame f = frame(m);
  for (const double r : {m.reach_r_max, m.reach_r_min}) {
    if (!(r > 0) || !std::isfinite(r)) continue;
    double radius = r;
    if (m.reach == Map::Reach::kShell) {  // the sphere of radius r cut by the plane at the fixed coordinate
      const double d = m.fixed - m.reach_centre[idx(m.fixed_axis)];
      if (std::fabs(d) >= r) continue;
      radius = std::sqrt(r * r - d * d);
    } else if (m.plane != "xy") {  // the annulus' cylinder about z cut by a vertical plane: two lines along z
      const double d = m.fixed - m.reach_centre[idx(m.fixed_axis)];
      if (std::fabs(d) >= r) continue;
      const double h = std::sqrt(r * r - d * d);
      for (const double x : {cx - h, cx + h}) out.push_back({{x, f.ylo}, {x, f.yhi}});
      continue;
    }
    std::vector<std::array<double, 2>> circle;
    constexpr int kPoints = 241;
    for (int k = 0; k < kPoints; ++k) {
      const double a = 2.0 * M_PI * k / (kPoints - 1);
      circle.push_back({cx + radius * std::cos(a), cy + radius * std::sin(a)});
    }
    out.push_back(std::move(circle));
  }
  return out;
}

std::string map_reach_text(const Map& m) {
  std::string out = "# the free-floating reach at t = 0 on the map plane: polylines [m]\n";
  bool first = true;
  for (const auto& line : reach_section(m)) {
    if (!first) out += "\n";
    first = false;
    for (const auto& p : line) out += num(p[0]) + "," + num(p[1]) + "\n";
  }
  return out;
}

bool map_scripts(const Map& m, const std::vector<Cell>& cells, std::vector<plot::Script>& out, std::string& error) {
  out.clear();
  const std::size_t ns = m.solvers.size();
  std::vector<std::string> titles(ns);
  std::string name;
  if (!plot::gp_literal("scenario name", m.scenario_name, name, error)) return false;
  const int rs = region_solver(m);
  std::string region_key;
  bool region_edges = false;
  for (const Cell& c : cells) region_edges |= c.solver == rs && c.reactionless;
  // Edges exist also when the region is empty? No: an empty region has no edges.
  if (rs >= 0 && !plot::gp_literal("solver label", m.solvers[static_cast<std::size_t>(rs)] + " peak |T| <= " + num(m.threshold) + " N m",
                                   region_key, error))
    return false;
  const Frame f = frame(m);
  const bool moving = m.target_velocity[0] != 0 || m.target_velocity[1] != 0;
  std::string where = m.spatial ? std::string(", plane ") + m.plane + " at " + m.fixed_axis + " = " + num(m.fixed) + " m" : "";

  // Per-figure header: ranges, labels, key; the overlays appended to every panel's plot.
  std::ostringstream head;
  head << "set size ratio -1\nset xrange [" << num(f.xlo) << ":" << num(f.xhi) << "]\nset yrange [" << num(f.ylo) << ":"
       << num(f.yhi) << "]\nset xlabel " << axis_label(m.axis[0]) << "\nset ylabel " << axis_label(m.axis[1])
       << "\nset key below horizontal font ',8' samplen 2\nset tics out\n";
  std::ostringstream over;
  if (rs >= 0 && region_edges)
    over << ", '" << kMapRegionData << "' using 1:2:3:4 with vectors nohead lw 2.5 lc rgb '#ff00ff' title " << region_key
         << " noenhanced";
  if (m.arm.size() >= 2)  // the arm at its start posture: a dark chain on a white halo, the joints as dots
    over << ", '" << kMapArmData << "' index 0 using 1:2 with lines lw 5 lc rgb 'white' notitle"
         << ", '" << kMapArmData << "' index 0 using 1:2 with linespoints pt 7 ps 0.6 lw 2 lc rgb '#303030' title 'arm at t = 0'";
  if (!reach_section(m).empty())
    over << ", '" << kMapReachData << "' using 1:2 with lines lw 4 lc rgb 'white' notitle"
         << ", '" << kMapReachData << "' using 1:2 with lines dt 2 lw 2 lc rgb '#0072b2' title "
         << (m.reach == Map::Reach::kShell ? "'free-floating reach shell at t = 0 (section)'" : "'free-floating reach at t = 0'");
  // Each mark twice: a white halo under the black mark, visible on dark and light cells alike.
  over << ", '" << kMapMarksData << "' index 0 using 1:2 with points pt 3 ps 2.2 lw 5 lc rgb 'white' notitle"
       << ", '" << kMapMarksData << "' index 0 using 1:2 with points pt 3 ps 2 lw 2 lc rgb 'black' title 'base'"
       << ", '" << kMapMarksData << "' index 1 using 1:2 with points pt 6 ps 1.6 lw 5 lc rgb 'white' notitle"
       << ", '" << kMapMarksData << "' index 1 using 1:2 with points pt 6 ps 1.5 lw 2 lc rgb 'black' title 'scenario target'";
  if (moving)
    over << ", '" << kMapMarksData << "' index 2 using 1:2:3:4 with vectors head filled lw 4 lc rgb 'white' notitle"
         << ", '" << kMapMarksData << "' index 2 using 1:2:3:4 with vectors head filled lw 1.5 lc rgb 'black' title 'target velocity'";
  const std::string viridis =
      "set palette defined (0 '#440154', 0.25 '#3b528b', 0.5 '#21918c', 0.75 '#5ec962', 1 '#fde725')\n";

  // One figure: a panel per solver in `use`, column `col` of map_<j>.csv.
  const auto figure = [&](const std::string& fig, const std::string& what, const std::vector<bool>& use, int col,
                          const std::string& setup, const std::string& empty_note, const auto& panel_note) -> bool {
    int panels = 0;
    for (bool u : use) panels += u;
    std::string title;
    if (!plot::gp_literal("scenario name", m.scenario_name + ": " + what + where, title, error)) return false;
    std::ostringstream b;
    b << "set multiplot layout 1," << std::max(panels, 1) << " title " << title << " noenhanced\n" << head.str() << setup;
    if (panels == 0)
      b << "set title '" << empty_note << "'\nplot '" << kMapMarksData << "' index 0 using 1:2 with points pt 3 ps 2 lw 2 lc rgb 'black' title 'base'\n";
    int p = 0;
    for (std::size_t j = 0; j < ns; ++j) {
      if (!use[j]) continue;
      b << panel_margins(p++, panels);
      std::string t;
      if (!plot::gp_literal("solver label", m.solvers[j] + panel_note(static_cast<int>(j)), t, error)) return false;
      b << "set title " << t << " noenhanced\n";
      const bool data = col == kColCategory || any_finite(cells, static_cast<int>(j), col);
      b << "plot ";
      if (data) b << "'" << map_data(j) << "' using 1:2:" << col << " with image notitle" << over.str() << "\n";
      else b << over.str().substr(2) << "\n";
    }
    out.push_back(terminals(fig, panels, b.str()));
    return true;
  };
  const std::vector<bool> all(ns, true);
  std::vector<bool> rl(ns);
  for (std::size_t j = 0; j < ns; ++j) rl[j] = reactionless(m.solvers[j]);
  const auto count = [&](int j, auto pred) {
    long n = 0;
    for (const Cell& c : cells) n += c.solver == j && pred(c);
    return n;
  };
  const std::string cells_n = std::to_string(m.xs.size() * m.ys.size());

  if (!figure("map_captured", "captured and held", all, kColCategory,
              "set palette maxcolors 4\nset palette defined (0 '#bdbdbd', 1 '#fdae61', 2 '#1a9641', 3 '#d7191c')\n"
              "set cbrange [-0.5:3.5]\nset cbtics ('not captured' 0, 'captured, not held' 1, 'captured and held' 2, "
              "'failed / invalid / not run' 3) font ',8'\n",
              "", [&](int j) { return ": " + std::to_string(count(j, [](const Cell& c) { return category(c) == 2; })) + " of " + cells_n + " cells captured and held"; }))
    return false;

  double lo, hi;
  std::string setup = viridis + "set cblabel 'capture time [s]'\n";
  if (range_of(cells, all, [](const Cell& c) { return c.capture_time; }, lo, hi))
    setup += "set cbrange [" + num(lo) + ":" + num(hi > lo ? hi : lo + 1) + "]\n";
  if (!figure("map_capture_time", "capture time", all, kColTime, setup, "",
              [&](int j) { return ": " + std::to_string(count(j, [](const Cell& c) { return c.captured; })) + " of " + cells_n + " captured"; }))
    return false;

  const double floor = torque_floor(cells);
  setup = "set palette rgbformulae 7,5,15\nset logscale cb\nset format cb '10^{%L}'\nset cblabel 'peak |T| [N m] (log scale)'\n";
  if (range_of(cells, all, [](const Cell& c) { return c.max_abs_reaction_torque; }, lo, hi))
    setup += "set cbrange [" + num(floor) + ":" + num(hi > floor * 10 ? hi : floor * 10) + "]\n";
  if (!figure("map_reaction_torque", "peak reaction torque |T| (one colour scale)", all, kColTorque, setup, "",
              [&](int j) { return ": " + std::to_string(count(j, [&](const Cell& c) { return c.max_abs_reaction_torque <= m.threshold; })) + " of " + cells_n + " cells with peak |T| <= " + num(m.threshold) + " N m"; }))
    return false;

  setup = viridis + "set cblabel 'smallest sigma(R P) / |R| met'\n";
  if (range_of(cells, rl, [](const Cell& c) { return c.min_reaction_sigma; }, lo, hi))
    setup += "set cbrange [" + num(std::min(lo, 0.0)) + ":" + num(hi > 0 ? hi : 1) + "]\n";
  if (!figure("map_reaction_sigma", "reaction-singularity margin (reactionless solvers)", rl, kColSigma, setup,
              "no reactionless solver in the map", [](int) { return std::string(); }))
    return false;

  // Diverging about the limit (1): green within, red past it; 2 and above all take the top colour.
  setup = "set palette defined (0 '#1a9641', 0.5 '#ffffbf', 1 '#d7191c')\nset cbrange [0:2]\n"
          "set cbtics ('0' 0, '0.5' 0.5, 'limit' 1, '1.5' 1.5, '>= 2' 2)\n"
          "set cblabel 'peak |qd| / velocity limit (worst joint)'\n";
  const bool limits = range_of(cells, all, [](const Cell& c) { return c.joint_rate_fraction; }, lo, hi);
  if (!limits) setup += "set label 1 'no joint velocity limit declared' at graph 0.5,0.95 center front\n";
  return figure("map_joint_rate", "peak joint rate against its limit", all, kColRate, setup, "",
                [&](int j) {
                  if (!limits) return std::string(": no velocity limit");
                  return ": " + std::to_string(count(j, [](const Cell& c) { return c.outcome == "COMPLETED" && c.joint_rate_fraction > 1; })) +
                         " of " + cells_n + " cells past the limit";
                });
}

}  // namespace capture::map
