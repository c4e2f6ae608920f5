// /api/sweeps/<id>/map: see map_view.h.
#include "client/dashboard/map_view.h"

#include <cmath>

#include "client/dashboard/view_json.h"

namespace capture::dashboard {
namespace {

std::string point(const std::array<double, 2>& p) { return "[" + json_number(p[0]) + "," + json_number(p[1]) + "]"; }

std::string numbers(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + json_number(v[i]);
  return s + "]";
}

}  // namespace

std::string map_view_json(const std::string& name, const std::string& state, const map::Map& m,
                          const std::vector<map::Cell>& cells, long missing) {
  const std::size_t nx = m.xs.size(), ny = m.ys.size(), ns = m.solvers.size();
  std::string j = "{\"name\":" + json_string(name) + ",\"state\":" + json_string(state) +
                  ",\"scenario\":" + json_string(m.scenario_name) + ",\"plane\":" + json_string(m.plane) +
                  ",\"axes\":[" + json_string(std::string(1, m.axis[0])) + "," + json_string(std::string(1, m.axis[1])) +
                  "],\"fixed\":{\"axis\":" + json_string(std::string(1, m.fixed_axis)) + ",\"value\":" + json_number(m.fixed) +
                  "},\"xs\":" + numbers(m.xs) + ",\"ys\":" + numbers(m.ys) + ",\"solvers\":[";
  for (std::size_t s = 0; s < ns; ++s) j += (s ? "," : "") + json_string(m.solvers[s]);
  const int rs = map::region_solver(m);
  j += "],\"threshold\":" + json_number(m.threshold) +
       ",\"region_solver\":" + (rs < 0 ? std::string("null") : json_string(m.solvers[static_cast<std::size_t>(rs)])) +
       ",\"base\":" + point({m.base[0], m.base[1]}) + ",\"target\":" + point({m.target[0], m.target[1]}) + ",\"arm\":[";
  for (std::size_t k = 0; k < m.arm.size(); ++k) j += (k ? "," : "") + point(m.arm[k]);
  j += "],\"reach\":[";
  const auto lines = map::reach_section(m);
  for (std::size_t l = 0; l < lines.size(); ++l) {
    j += l ? ",[" : "[";
    for (std::size_t k = 0; k < lines[l].size(); ++k) j += (k ? "," : "") + point(lines[l][k]);
    j += "]";
  }
  j += "],\"missing\":" + std::to_string(missing) + ",\"cells\":[";
  const double nan = std::nan("");
  for (std::size_t s = 0; s < ns; ++s) {
    std::vector<double> fig[5];
    std::vector<bool> in(nx * ny, false);
    for (auto& f : fig) f.assign(nx * ny, nan);
    for (const map::Cell& c : cells) {
      if (c.solver != static_cast<int>(s)) continue;
      const std::size_t k = static_cast<std::size_t>(c.ix) * ny + static_cast<std::size_t>(c.iy);
      if (k >= nx * ny) continue;
      fig[0][k] = map::category(c);
      if (c.outcome == "COMPLETED") {  // as the figures: a FAILED run's peaks are those of its divergence
        fig[1][k] = c.capture_time;
        fig[2][k] = c.max_abs_reaction_torque;
        fig[3][k] = c.min_reaction_sigma;
        fig[4][k] = c.joint_rate_fraction;
      }
      in[k] = c.reactionless;
    }
    j += s ? ",{" : "{";
    for (int f = 0; f < 5; ++f) j += std::string(f ? "," : "") + "\"" + kMapViewFigures[f] + "\":" + numbers(fig[f]);
    j += ",\"reactionless\":[";
    for (std::size_t k = 0; k < in.size(); ++k) j += std::string(k ? "," : "") + (in[k] ? "true" : "false");
    j += "]}";
  }
  return j + "]}";
}

}  // namespace capture::dashboard
