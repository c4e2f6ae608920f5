#include "map.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "core/planar/kinematics.h"
#include "core/planners.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/reach.h"
#include "scenario/scenario_io.h"
#include "scenario/sweep.h"

namespace capture::map {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A whole decimal number of `text` (strtod accepts "inf", "nan", hex: refused by the caller's finiteness check).
bool parse_number(const std::string& text, double& out) {
  if (text.empty() || text.size() > 64) return false;
  for (char c : text)
    if (!((c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E')) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno == 0 && std::isfinite(out);
}

bool parse_count(const std::string& text, long& out) {
  if (text.empty() || text.size() > 18) return false;
  for (char c : text)
    if (c < '0' || c > '9') return false;
  out = std::strtol(text.c_str(), nullptr, 10);
  return true;
}

/// "target.position.x" for 'x'.
std::string position_field(char axis) { return std::string("target.position.") + axis; }

double component(const v1::Vec3& v, char axis) { return axis == 'x' ? v.x() : axis == 'y' ? v.y() : v.z(); }

void set_component(v1::Vec3& v, char axis, double value) {
  if (axis == 'x') v.set_x(value);
  else if (axis == 'y') v.set_y(value);
  else v.set_z(value);
}

void append(std::string& out, double v) {
  if (std::isnan(v)) out += "NaN";
  else io::append_double(out, v);
}

void append_json(std::string& out, double v) {
  if (std::isfinite(v)) io::append_double(out, v);
  else out += "null";
}

double component(const Eigen::Vector3d& v, char axis) { return axis == 'x' ? v.x() : axis == 'y' ? v.y() : v.z(); }

/// The arm at t = 0 and the free-floating reach of `sc` (valid, URDF resolved) into `m`, from the
/// core's own forward kinematics and workspace functions (the ones the runs use).
void start_geometry(const v1::Scenario& sc, Map& m) {
  const auto put = [&](const Eigen::Vector3d& p) { m.arm.push_back({component(p, m.axis[0]), component(p, m.axis[1])}); };
  if (!m.spatial) {
    const capture::Scenario c = io::to_core(sc);
    const int n = c.model.n();
    Workspace ws = make_workspace(c.model);
    VecX pos(kBaseDof + n), vel = VecX::Zero(kBaseDof + n);
    pos << c.initial.base_pose, c.initial.q;
    forward_kinematics(c.model, ws, pos, vel);
    put(Eigen::Vector3d(pos[0], pos[1], 0.0));
    for (int i = 1; i <= n + 1; ++i) put(Eigen::Vector3d(ws.joint_world[i].x(), ws.joint_world[i].y(), 0.0));
    const VirtualWorkspace vw = virtual_workspace(c.model);
    const Vector2d com = system_com(c.model, ws);
    const double ct = std::cos(pos[2]), st = std::sin(pos[2]);
    m.reach = Map::Reach::kAnnulus;
    m.reach_centre[0] = com.x() + ct * vw.w0_base.x() - st * vw.w0_base.y();
    m.reach_centre[1] = com.y() + st * vw.w0_base.x() + ct * vw.w0_base.y();
    m.reach_r_min = vw.r_min;
    m.reach_r_max = vw.r_max;
    return;
  }
  const spatial::SpatialScenario c = io::to_spatial(sc);
  const spatial::SpatialModel& model = c.model;
  spatial::SpatialWorkspace ws(model);
  spatial::forward_kinematics(model, c.q0, c.v0, ws);
  std::vector<int> chain;  // the bodies from the end-effector's back to the first moving one
  for (int b = model.frames[static_cast<std::size_t>(c.ee_frame)].body; b > 0; b = model.parent[static_cast<std::size_t>(b)])
    chain.push_back(b);
  put(ws.X_world[0].p);
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) put(ws.X_world[static_cast<std::size_t>(*it)].p);
  put(spatial::frame_point(model, ws, c.ee_frame, c.ee_offset).position);
  spatial::EndEffectorFrame eef;
  eef.frame = c.ee_frame;
  eef.offset = c.ee_offset;
  eef.rotation = c.ee_rotation;
  const Eigen::Vector3d com = spatial::system_com(model, c.q0, ws);
  const Eigen::Matrix3d& R_base = ws.X_world[0].R;
  std::array<char, 200> why{};
  Eigen::Vector3d centre;
  if (c.task == spatial::TaskKind::kPositionXY) {  // the reach rule's xy annulus (core/spatial/simulator.cpp)
    VirtualWorkspace vw;
    if (!spatial::planar_virtual_workspace(model, eef, vw, why)) return;
    centre = com + R_base * Eigen::Vector3d(vw.w0_base.x(), vw.w0_base.y(), 0.0);
    m.reach = Map::Reach::kAnnulus;
    m.reach_r_min = vw.r_min;
    m.reach_r_max = vw.r_max;
  } else {
    spatial::ReachShell shell;
    if (!spatial::free_floating_shell(model, eef, shell, why)) return;
    centre = com + R_base * shell.w0_base;
    m.reach = Map::Reach::kShell;
    m.reach_r_min = shell.r_min;
    m.reach_r_max = shell.r_max;
  }
  for (int i = 0; i < 3; ++i) m.reach_centre[i] = centre[i];
}

}  // namespace

bool parse_axis(const std::string& option, const std::string& text, Axis& out, std::string& error) {
  const auto a = text.find(':');
  const auto b = a == std::string::npos ? std::string::npos : text.find(':', a + 1);
  const std::string shown = io::escape_control(text.substr(0, 80));
  if (b == std::string::npos || text.find(':', b + 1) != std::string::npos) {
    error = option + " '" + shown + "': expected MIN:MAX:N (e.g. 0.2:1.4:40), three fields separated by ':'";
    return false;
  }
  double lo = 0, hi = 0;
  long n = 0;
  if (!parse_number(text.substr(0, a), lo) || !parse_number(text.substr(a + 1, b - a - 1), hi)) {
    error = option + " '" + shown + "': MIN and MAX must be finite decimal numbers [m]";
    return false;
  }
  if (!parse_count(text.substr(b + 1), n)) {
    error = option + " '" + shown + "': N must be a whole number of grid points (N >= 2)";
    return false;
  }
  if (n < 2) {
    error = option + " '" + shown + "': N must be >= 2 (a map axis needs at least two grid points), got " + std::to_string(n);
    return false;
  }
  if (!(lo < hi)) {
    error = option + " '" + shown + "': MIN must be < MAX";
    return false;
  }
  if (std::fabs(lo) > kMaxCoordinate || std::fabs(hi) > kMaxCoordinate) {
    error = option + " '" + shown + "': MIN and MAX must be within [-1e6, 1e6] m";
    return false;
  }
  if ((hi - lo) / static_cast<double>(n - 1) < kMinCell) {
    error = option + " '" + shown + "': (MAX - MIN) / (N - 1) must be at least 1e-6 m (a cell of a micrometre)";
    return false;
  }
  out = {lo, hi, n};
  return true;
}

bool check_axis(const std::string& option, const Axis& a, std::string& error) {
  if (!std::isfinite(a.min) || !std::isfinite(a.max)) {
    error = option + ": min and max must be finite [m]";
    return false;
  }
  if (a.count < 2) {
    error = option + ".count: must be >= 2 (a map axis needs at least two grid points), got " + std::to_string(a.count);
    return false;
  }
  if (!(a.min < a.max)) {
    error = option + ": min must be < max";
    return false;
  }
  if (std::fabs(a.min) > kMaxCoordinate || std::fabs(a.max) > kMaxCoordinate) {
    error = option + ": min and max must be within [-1e6, 1e6] m";
    return false;
  }
  if ((a.max - a.min) / static_cast<double>(a.count - 1) < kMinCell) {
    error = option + ": (max - min) / (count - 1) must be at least 1e-6 m (a cell of a micrometre)";
    return false;
  }
  return true;
}

bool map_sweep(const v1::Sweep& in, v1::Sweep& out, std::vector<std::string>& errors, Map* map_out) {
  const v1::MapDesign& d = in.map();
  if (in.design() != v1::Sweep::DESIGN_UNSPECIFIED)
    errors.push_back("sweep.design: must be unset with sweep.map (a map is the GRID over target.position it expands into)");
  if (in.seed() != 0) errors.push_back("sweep.seed: must be unset with sweep.map (a map draws nothing)");
  if (in.samples() != 0) errors.push_back("sweep.samples: must be unset with sweep.map (its points are sweep.map.x and .y)");
  if (in.parameters_size() != 0)
    errors.push_back("sweep.parameters: must be empty with sweep.map (the map sets target.position itself)");
  if (in.solvers_size() != 0) errors.push_back("sweep.solvers: must be empty with sweep.map (use sweep.map.solvers: LSE, LS, ...)");
  Request rq;
  rq.names = Names::server();
  std::string err;
  for (int i = 0; i < 2; ++i) {
    const char* name = i == 0 ? "sweep.map.x" : "sweep.map.y";
    const bool has = i == 0 ? d.has_x() : d.has_y();
    const v1::MapAxis& a = i == 0 ? d.x() : d.y();
    Axis& ax = i == 0 ? rq.x : rq.y;
    ax = {a.min(), a.max(), a.count()};
    if (!has) errors.push_back(std::string(name) + ": required (min, max [m] and count >= 2)");
    else if (!check_axis(name, ax, err)) errors.push_back(err);
  }
  if (d.solvers_size() > 0) {
    rq.solvers.clear();
    for (int i = 0; i < d.solvers_size(); ++i) {
      const std::string& name = d.solvers(i);
      const std::string at = "sweep.map.solvers[" + std::to_string(i) + "]";
      if (std::none_of(std::begin(kMapSolvers), std::end(kMapSolvers), [&](const char* k) { return name == k; }))
        errors.push_back(at + ": unknown solver '" + io::escape_control(name.substr(0, 40)) + "' (LSE, LS, LSEI, WEIGHTED)");
      else if (std::find(rq.solvers.begin(), rq.solvers.end(), name) != rq.solvers.end())
        errors.push_back(at + ": " + name + " is listed twice (each solver once)");
      else
        rq.solvers.push_back(name);
    }
  }
  rq.plane = d.plane();
  rq.has_at = d.has_at();
  rq.at = d.at();
  if (d.has_threshold()) rq.threshold = d.threshold();
  if (!errors.empty()) return false;
  Map m;
  if (!make_map(in.base(), rq, m, errors)) return false;
  out = m.sweep;
  *out.mutable_map() = d;
  if (map_out) *map_out = std::move(m);
  return true;
}

bool parse_solvers(const std::string& text, std::vector<std::string>& out, std::string& error) {
  out.clear();
  std::size_t pos = 0;
  while (true) {
    const std::size_t comma = text.find(',', pos);
    const std::string name = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (name.empty()) {
      error = "--solvers '" + io::escape_control(text.substr(0, 80)) + "': an empty solver name (a comma-separated list, e.g. LSE,LS)";
      return false;
    }
    if (std::none_of(std::begin(kMapSolvers), std::end(kMapSolvers), [&](const char* k) { return name == k; })) {
      error = "--solvers: unknown solver '" + io::escape_control(name.substr(0, 40)) + "' (LSE, LS, LSEI, WEIGHTED)";
      return false;
    }
    if (std::find(out.begin(), out.end(), name) != out.end()) {
      error = "--solvers: " + name + " is listed twice (each solver once)";
      return false;
    }
    out.push_back(name);
    if (out.size() > 8) {
      error = "--solvers: at most 8 solvers";
      return false;
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return true;
}

v1::Solver solver_for(const v1::Solver& base, const std::string& kind) {
  v1::Solver s = base;
  v1::Solver::Kind k = v1::Solver::KIND_UNSPECIFIED;
  v1::Solver::Kind_Parse(kind, &k);
  if (base.kind() == k) return s;
  s.set_kind(k);
  if (k != v1::Solver::WEIGHTED) {
    s.clear_torque_weight();
    s.clear_force_weight();
  }
  if (k != v1::Solver::LSEI) s.clear_joint_bounds();
  if (k == v1::Solver::LS) {
    s.clear_reaction_sigma_threshold();
    s.clear_reaction_damping();
    s.clear_attitude_recovery();
    s.clear_reaction_axes();
    s.clear_reaction_acceleration_ratio();
  }
  return s;
}

bool make_map(const v1::Scenario& sc, const Request& rq, Map& m, std::vector<std::string>& errors) {
  const Names& nm = rq.names;
  m = Map{};
  m.spatial = io::is_spatial(sc);
  m.scenario_name = sc.name();
  m.threshold = rq.threshold;
  m.solvers = rq.solvers;
  if (!(std::isfinite(rq.threshold) && rq.threshold > 0))
    errors.push_back(nm.threshold + ": must be a finite reaction torque > 0 [N m]");
  if (!m.spatial) {
    if (!rq.plane.empty())
      errors.push_back(nm.plane + ": a planar robot is mapped in its own plane (x, y): " + nm.plane + " is for URDF robots only");
    if (rq.has_at)
      errors.push_back(nm.at + ": a planar robot is mapped in its own plane (x, y, z = 0): " + nm.at + " is for URDF robots only");
  } else {
    m.plane = rq.plane.empty() ? "xy" : rq.plane;
    if (m.plane == "xy") m.axis[0] = 'x', m.axis[1] = 'y', m.fixed_axis = 'z';
    else if (m.plane == "xz") m.axis[0] = 'x', m.axis[1] = 'z', m.fixed_axis = 'y';
    else if (m.plane == "yz") m.axis[0] = 'y', m.axis[1] = 'z', m.fixed_axis = 'x';
    else errors.push_back(nm.plane + ": must be xy, xz or yz");
    if (rq.has_at && !std::isfinite(rq.at)) errors.push_back(nm.at + ": must be a finite coordinate [m]");
  }
  const double runs = static_cast<double>(rq.x.count) * static_cast<double>(rq.y.count) * static_cast<double>(rq.solvers.size());
  if (runs > io::kMaxSweepPoints) {
    std::ostringstream e;
    e << nm.x << ", " << nm.y << ", " << nm.solvers << ": " << rq.x.count << " x " << rq.y.count << " cells x " << rq.solvers.size() << " solvers = "
      << static_cast<long long>(runs) << " runs; the limit is " << io::kMaxSweepPoints << " runs (points x solvers)";
    errors.push_back(e.str());
  }
  if (rq.solvers.empty()) errors.push_back(nm.solvers + ": at least one solver");
  if (sc.capture().method() == v1::Capture::OPEN_LOOP)
    errors.push_back(nm.scenario + "capture.method: OPEN_LOOP has no target to capture: a map needs FREE_SHAPE or PARAMETRIC");
  if (!errors.empty()) return false;

  v1::Sweep& sw = m.sweep;
  v1::Scenario& base = *sw.mutable_base();
  base = sc;
  m.fixed = rq.has_at ? rq.at : component(sc.target().position(), m.fixed_axis);
  if (rq.has_at) set_component(*base.mutable_target()->mutable_position(), m.fixed_axis, rq.at);
  sw.set_design(v1::Sweep::GRID);
  for (int i = 0; i < 2; ++i) {
    const Axis& a = i == 0 ? rq.x : rq.y;
    auto* p = sw.add_parameters();
    p->set_field(position_field(m.axis[i]));
    p->set_min(a.min);
    p->set_max(a.max);
    p->set_count(static_cast<int>(a.count));
  }
  // Every cell sees the scenario's own measurement noise (a sweep would give each point its own seed).
  if (base.has_sensing()) {
    const std::uint64_t seed = base.sensing().seed();
    if (seed > (std::uint64_t{1} << 53)) {
      errors.push_back(nm.scenario + "sensing.seed: above 2^53, a map cannot keep it for every cell (choose a smaller seed)");
      return false;
    }
    auto* p = sw.add_parameters();
    p->set_field("sensing.seed");
    p->add_values(static_cast<double>(seed));
  }
  for (const auto& name : rq.solvers) *sw.add_solvers() = solver_for(sc.solver(), name);
  const auto problems = io::prepare_sweep(sw, "", io::robots_dir());
  for (const auto& e : problems) {
    if (e.field.rfind("solvers[", 0) == 0) {
      const std::size_t close = e.field.find(']');
      const int j = std::atoi(e.field.c_str() + 8);
      const std::string name = j >= 0 && j < static_cast<int>(rq.solvers.size()) ? rq.solvers[static_cast<std::size_t>(j)] : "?";
      errors.push_back(nm.solvers + " " + name + ": solver" + (close == std::string::npos ? "" : e.field.substr(close + 1)) + ": " + e.rule);
    } else if (e.field.rfind("base.", 0) == 0) {
      errors.push_back(nm.scenario + e.field.substr(5) + ": " + e.rule);
    } else {
      errors.push_back(nm.other + e.to_string());
    }
  }
  if (!errors.empty()) return false;
  const long nx = rq.x.count, ny = rq.y.count;
  for (long ix = 0; ix < nx; ++ix) m.xs.push_back(io::sweep_point(sw, ix * ny)[0]);
  for (long iy = 0; iy < ny; ++iy) m.ys.push_back(io::sweep_point(sw, iy)[1]);
  // The marks: the base and the scenario's target at t = 0, and the target's velocity, in the plane.
  v1::Vec3 bp, tv;
  if (m.spatial) {
    bp = sc.initial_state().base_position();
    tv = sc.target().velocity();
  } else {
    bp.set_x(sc.initial_state().base().x());
    bp.set_y(sc.initial_state().base().y());
    tv.set_x(sc.target().speed() * std::cos(sc.target().heading()));
    tv.set_y(sc.target().speed() * std::sin(sc.target().heading()));
  }
  for (int i = 0; i < 2; ++i) {
    m.base[i] = component(bp, m.axis[i]);
    m.target[i] = component(sc.target().position(), m.axis[i]);
    m.target_velocity[i] = component(tv, m.axis[i]);
  }
  try {
    start_geometry(sw.base(), m);
  } catch (const std::exception&) {  // a scenario prepare_sweep accepted converts; should it not, no overlay
    m.arm.clear();
    m.reach = Map::Reach::kNone;
  }
  return true;
}

Cell cell(const Map& m, const v1::Scenario& base, long k, int solver, const v1::RunSummary* s) {
  Cell c;
  const long ny = static_cast<long>(m.ys.size());
  c.ix = k / ny;
  c.iy = k % ny;
  c.x = m.xs[static_cast<std::size_t>(c.ix)];
  c.y = m.ys[static_cast<std::size_t>(c.iy)];
  c.solver = solver;
  c.capture_time = c.max_abs_reaction_torque = c.min_reaction_sigma = c.joint_rate_fraction = kNaN;
  if (s == nullptr) return c;
  c.outcome = s->outcome();
  const bool ran = c.outcome == "COMPLETED" || c.outcome == "FAILED";
  c.captured = s->captured();
  c.held = s->held();
  if (c.captured) c.capture_time = s->capture_time();
  if (!ran) return c;
  c.max_abs_reaction_torque = s->max_abs_reaction_torque();
  if (reactionless(m.solvers[static_cast<std::size_t>(solver)])) c.min_reaction_sigma = s->min_reaction_sigma();
  double frac = kNaN;
  const auto take = [&](double v) { frac = std::isnan(frac) ? v : std::max(frac, v); };
  if (m.spatial) {
    for (const auto& jl : s->joint_limits())
      if (jl.has_velocity() && jl.velocity() > 0) take(jl.max_abs_qd() / jl.velocity());
  } else {
    for (int i = 0; i < base.robot().links_size() && i < s->max_abs_dq_size(); ++i) {
      const auto& l = base.robot().links(i).limits();
      if (l.has_qd_max() && l.qd_max() > 0) take(s->max_abs_dq(i) / l.qd_max());
    }
  }
  c.joint_rate_fraction = frac;
  c.reactionless = c.outcome == "COMPLETED" && c.captured && c.max_abs_reaction_torque <= m.threshold;
  return c;
}

int category(const Cell& c) {
  if (c.outcome != "COMPLETED") return 3;
  if (!c.captured) return 0;
  return c.held ? 2 : 1;
}

std::string map_csv(const Map& m, const std::vector<Cell>& cells) {
  std::string out =
      "ix,iy,x,y,solver,captured,held,capture_time,max_abs_reaction_torque,min_reaction_sigma,joint_rate_fraction,"
      "reactionless,outcome\n";
  for (const Cell& c : cells) {
    out += std::to_string(c.ix) + "," + std::to_string(c.iy) + ",";
    append(out, c.x);
    out += ',';
    append(out, c.y);
    out += "," + m.solvers[static_cast<std::size_t>(c.solver)] + (c.captured ? ",true" : ",false") + (c.held ? ",true," : ",false,");
    append(out, c.capture_time);
    out += ',';
    append(out, c.max_abs_reaction_torque);
    out += ',';
    append(out, c.min_reaction_sigma);
    out += ',';
    append(out, c.joint_rate_fraction);
    out += (c.reactionless ? ",true," : ",false,") + c.outcome + "\n";
  }
  return out;
}

std::string map_json(const Map& m, long missing) {
  std::string j = "{\n  \"format\": \"capture-map/1\",\n  \"scenario\": \"" + io::escape_control(m.scenario_name, true) + "\",\n";
  j += std::string("  \"robot\": \"") + (m.spatial ? "urdf" : "planar") + "\",\n";
  j += "  \"plane\": \"" + m.plane + "\",\n";
  j += std::string("  \"axes\": [\"") + m.axis[0] + "\", \"" + m.axis[1] + "\"],\n";
  j += std::string("  \"fixed\": {\"axis\": \"") + m.fixed_axis + "\", \"value\": ";
  append_json(j, m.fixed);
  j += "},\n";
  for (int i = 0; i < 2; ++i) {
    const auto& v = i == 0 ? m.xs : m.ys;
    j += std::string("  \"") + (i == 0 ? "x" : "y") + "\": {\"field\": \"" + position_field(m.axis[i]) + "\", \"min\": ";
    append_json(j, v.front());
    j += ", \"max\": ";
    append_json(j, v.back());
    j += ", \"count\": " + std::to_string(v.size()) + ", \"values\": [";
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (k) j += ", ";
      append_json(j, v[k]);
    }
    j += "]},\n";
  }
  j += "  \"solvers\": [";
  for (std::size_t s = 0; s < m.solvers.size(); ++s) j += (s ? ", \"" : "\"") + m.solvers[s] + "\"";
  j += "],\n  \"threshold\": ";
  append_json(j, m.threshold);
  const int rs = region_solver(m);
  j += ",\n  \"region_solver\": " + (rs < 0 ? std::string("null") : "\"" + m.solvers[static_cast<std::size_t>(rs)] + "\"");
  const auto pair = [&](const char* name, const double* p) {
    j += std::string(",\n  \"") + name + "\": [";
    append_json(j, p[0]);
    j += ", ";
    append_json(j, p[1]);
    j += "]";
  };
  pair("base_position", m.base);
  pair("target_position", m.target);
  pair("target_velocity", m.target_velocity);
  j += ",\n  \"arm\": [";
  for (std::size_t k = 0; k < m.arm.size(); ++k) {
    j += k ? ", [" : "[";
    append_json(j, m.arm[k][0]);
    j += ", ";
    append_json(j, m.arm[k][1]);
    j += "]";
  }
  j += "],\n  \"reach\": ";
  if (m.reach == Map::Reach::kNone) {
    j += "null";
  } else {
    j += std::string("{\"kind\": \"") + (m.reach == Map::Reach::kShell ? "shell" : "annulus") + "\", \"centre\": [";
    for (int i = 0; i < 3; ++i) {
      if (i) j += ", ";
      append_json(j, m.reach_centre[i]);
    }
    j += "], \"r_min\": ";
    append_json(j, m.reach_r_min);
    j += ", \"r_max\": ";
    append_json(j, m.reach_r_max);
    j += "}";
  }
  j += ",\n  \"cells\": " + std::to_string(m.xs.size() * m.ys.size()) +
       ",\n  \"runs\": " + std::to_string(m.xs.size() * m.ys.size() * m.solvers.size()) +
       ",\n  \"missing\": " + std::to_string(missing) + "\n}\n";
  return j;
}

int region_solver(const Map& m) {
  for (std::size_t s = 0; s < m.solvers.size(); ++s)
    if (m.solvers[s] == "LSE") return static_cast<int>(s);
  for (std::size_t s = 0; s < m.solvers.size(); ++s)
    if (reactionless(m.solvers[s])) return static_cast<int>(s);
  return -1;
}

}  // namespace capture::map
