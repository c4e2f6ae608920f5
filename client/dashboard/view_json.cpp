#include "client/dashboard/view_json.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "core/spatial/dynamics.h"
#include "scenario/scenario_io.h"

namespace capture::dashboard {

namespace {

void append_u(std::string& o, unsigned cp) {
  char b[8];
  std::snprintf(b, sizeof b, "\\u%04x", cp);
  o += b;
}

/// Length of the well-formed UTF-8 sequence at s[i] (RFC 3629: no overlongs,
/// no surrogates, <= U+10FFFF), or 0. `cp` gets its code point.
std::size_t utf8_at(std::string_view s, std::size_t i, unsigned& cp) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned c = b(0);
  std::size_t n;
  unsigned lo = 0x80, hi = 0xbf;
  if (c >= 0xc2 && c <= 0xdf) n = 2, cp = c & 0x1f;
  else if (c >= 0xe0 && c <= 0xef) n = 3, cp = c & 0x0f, lo = c == 0xe0 ? 0xa0 : 0x80, hi = c == 0xed ? 0x9f : 0xbf;
  else if (c >= 0xf0 && c <= 0xf4) n = 4, cp = c & 0x07, lo = c == 0xf0 ? 0x90 : 0x80, hi = c == 0xf4 ? 0x8f : 0xbf;
  else return 0;
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const unsigned x = b(k);
    if (x < (k == 1 ? lo : 0x80u) || x > (k == 1 ? hi : 0xbfu)) return 0;
    cp = (cp << 6) | (x & 0x3f);
  }
  return n;
}

}  // namespace

std::string json_string(std::string_view s) {
  std::string o = "\"";
  o.reserve(s.size() + 2);
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if (c == '"' || c == '\\') o += '\\', o += static_cast<char>(c);
      else if (c < 0x20 || c == 0x7f || c == '<' || c == '>' || c == '&') append_u(o, c);
      else o += static_cast<char>(c);
      ++i;
      continue;
    }
    unsigned cp = 0;
    const std::size_t n = utf8_at(s, i, cp);
    if (n == 0) {
      append_u(o, 0xfffd);  // not UTF-8: the replacement character, never the raw byte
      ++i;
    } else if (cp == 0x2028 || cp == 0x2029) {  // line separators end a JS string literal
      append_u(o, cp);
      i += n;
    } else {
      o.append(s.substr(i, n));
      i += n;
    }
  }
  return o + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::string s;
  io::append_double(s, v);
  return s;
}

std::string update_json(const RunSummary& r, std::string_view kind) {
  return "{\"id\":" + json_string(r.id) + ",\"seq\":" + std::to_string(r.seq) + ",\"scenario\":" + json_string(r.scenario) +
         ",\"state\":" + json_string(r.state) + ",\"kind\":" + json_string(kind) +
         ",\"captured\":" + (r.captured ? "true" : "false") + ",\"capture_time\":" + json_number(r.capture_time_s) +
         ",\"max_abs_reaction_torque\":" + json_number(r.max_abs_reaction_torque_Nm) +
         ",\"base_attitude_drift\":" + json_number(r.base_attitude_drift_rad) + ",\"failure\":" + json_string(r.failure) +
         ",\"held\":" + (r.held ? "true" : "false") + ",\"capture_lost_time\":" + json_number(r.capture_lost_time_s) + "}";
}

namespace {
template <class V>
std::string json_array(const V& v) {
  std::string o = "[";
  for (std::size_t i = 0; i < v.size(); ++i) o += (i ? "," : "") + json_number(v[i]);
  return o + "]";
}
}  // namespace

std::string sample_json(const Sample& s) {
  std::string o = "{\"id\":" + json_string(s.id) + ",\"t\":" + json_number(s.t_s) + ",\"phase\":" + json_string(s.phase) +
                  ",\"base\":" + json_array(s.base) + ",\"q\":" + json_array(s.q_rad) + ",\"ee\":" +
                  (s.spatial ? json_array(s.ee3_m) : json_array(s.ee_m)) +
                  ",\"target\":" + (s.spatial ? json_array(s.grasp_m) : json_array(s.target_m)) +
                  ",\"reaction_torque\":" + json_number(s.reaction_torque_Nm) + ",\"err_pos\":" + json_number(s.err_pos_m) +
                  ",\"err_vel\":" + json_number(s.err_vel_mps) +
                  ",\"reaction_torque_peak\":" + json_number(s.reaction_torque_peak_Nm);
  if (s.spatial) {
    o += ",\"spatial\":true,\"reaction_moment\":" + json_array(s.reaction_moment_Nm) +
         ",\"reaction_force\":" + json_array(s.reaction_force_N) + ",\"base_position\":" + json_array(s.base_position_m) +
         ",\"base_quat\":" + json_array(s.base_quat) + ",\"err_rot\":" + json_number(s.err_rot_rad);
    if (!s.frames.empty()) {
      o += ",\"frames\":" + json_array(s.frames) + ",\"frames_t\":" + json_number(s.frames_t_s) + ",\"parent\":[";
      for (std::size_t i = 0; i < s.parent.size(); ++i) o += (i ? "," : "") + std::to_string(s.parent[i]);
      o += "]";
    }
  }
  return o + "}";
}

std::string geometry_json(double mount_x_m, double mount_y_m, const std::vector<double>& lengths_m) {
  return "{\"mount\":[" + json_number(mount_x_m) + "," + json_number(mount_y_m) + "],\"lengths\":" + json_array(lengths_m) +
         "}";
}

std::string run_json(std::string_view id, const std::string& geometry, const std::string& update, const std::string& last,
                     const std::deque<HistoryPoint>& history) {
  std::string h = "[";
  for (std::size_t i = 0; i < history.size(); ++i) h += (i ? "," : "") + json_array(history[i]);
  h += "]";
  const auto or_null = [](const std::string& j) { return j.empty() ? std::string("null") : j; };
  return "{\"id\":" + json_string(id) + ",\"geometry\":" + or_null(geometry) + ",\"update\":" + or_null(update) +
         ",\"last\":" + or_null(last) + ",\"history\":" + h + "}";
}

std::string spatial_geometry_json(const spatial::SpatialModel& m) {
  std::string o = "{\"spatial\":true,\"robot\":" + json_string(m.name) + ",\"parent\":[";
  for (std::size_t i = 0; i < m.parent.size(); ++i) o += (i ? "," : "") + std::to_string(m.parent[i]);
  o += "],\"names\":[";
  for (std::size_t i = 0; i < m.body_names.size(); ++i) o += (i ? "," : "") + json_string(m.body_names[i]);
  o += "]";
  if (!m.inertia.empty()) {
    const spatial::BodyInertia& b = m.inertia[0];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(b.I_com);
    Eigen::Matrix3d R = es.eigenvectors();
    if (R.determinant() < 0) R.col(2) = -R.col(2);
    const Eigen::Vector3d I = es.eigenvalues().cwiseMax(0.0);
    const double mass = b.mass > 0 ? b.mass : 1.0;
    // Uniform box: I_1 = m (l_2^2 + l_3^2) / 12, so l_1^2 = 6 (I_2 + I_3 - I_1) / m.
    std::array<double, 3> size{};
    for (int k = 0; k < 3; ++k)
      size[k] = std::sqrt(std::max(6.0 * (I[(k + 1) % 3] + I[(k + 2) % 3] - I[k]) / mass, 1e-6));
    const Eigen::Quaterniond q(R);
    o += ",\"base_box\":{\"size\":" + json_array(size) + ",\"center\":" +
         json_array(std::array<double, 3>{b.com.x(), b.com.y(), b.com.z()}) + ",\"quat\":" +
         json_array(std::array<double, 4>{q.w(), q.x(), q.y(), q.z()}) + "}";
  }
  return o + "}";
}

namespace {

/// The columns a page draws; velocities, accelerations and joint forces stay on the server.
bool drawn_column(std::string_view c) {
  const auto indexed = [&](std::string_view p) {
    if (c.size() <= p.size() || c.substr(0, p.size()) != p) return false;
    for (char ch : c.substr(p.size()))
      if (ch < '0' || ch > '9') return false;
    return true;
  };
  if (indexed("dq") || indexed("ddq") || indexed("tau")) return false;
  for (std::string_view drop : {"_vx", "_vy", "_vz", "_ax", "_ay", "_az", "_alpha", "_omega", "_wx", "_wy", "_wz"})
    if (c.size() >= drop.size() && c.find(drop) != std::string_view::npos) return false;
  return c != "ds" && c != "dds" && c != "err_vel" && c != "err_wrot";
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t b = 0;
  while (true) {
    const std::size_t e = line.find(',', b);
    out.push_back(line.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b));
    if (e == std::string_view::npos) return out;
    b = e + 1;
  }
}

bool parse_number(std::string_view f, double& v) {
  if (f.empty() || f.size() > 64) return false;
  char buf[72];
  f.copy(buf, f.size());
  buf[f.size()] = 0;
  char* end = nullptr;
  v = std::strtod(buf, &end);
  return end == buf + f.size();
}

}  // namespace

std::string trajectory_json(std::string_view id, std::string_view csv, const spatial::SpatialModel* model,
                            std::string& error, std::size_t max_rows) {
  std::vector<std::string_view> lines;
  for (std::size_t b = 0; b < csv.size();) {
    std::size_t e = csv.find('\n', b);
    if (e == std::string_view::npos) e = csv.size();
    std::string_view l = csv.substr(b, e - b);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (!l.empty()) lines.push_back(l);
    b = e + 1;
  }
  if (lines.empty()) {
    error = "trajectory: empty (no header line)";
    return "";
  }
  const std::vector<std::string_view> header = split(lines[0]);
  int col_base_z = -1, col_q1 = -1;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i].empty()) {
      error = "trajectory: header column " + std::to_string(i + 1) + " has no name";
      return "";
    }
    if (header[i] == "base_z") col_base_z = static_cast<int>(i);
    if (header[i] == "q1") col_q1 = static_cast<int>(i);
    if (drawn_column(header[i])) keep.push_back(i);
  }
  if (header[0] != "t") {
    error = "trajectory: the first column must be 't'";
    return "";
  }
  const bool spatial = col_base_z >= 0;
  const bool frames = spatial && model && col_q1 >= 0 && col_base_z == 3 &&
                      static_cast<std::size_t>(col_q1 + model->n) <= header.size() && header.size() > 7 &&
                      header[7] == "base_qz";  // [t, base_x..z, base_qw..qz, ..., q1..qn]: FK's q
  const std::size_t rows = lines.size() - 1;
  // Rows kept: round(k (rows - 1) / (max_rows - 1)), k = 0 .. max_rows - 1 (all if there are fewer).
  const bool thin = max_rows >= 2 && rows > max_rows;
  std::size_t k = 0;
  const auto kept = [&](std::size_t r0) {  // r0: 0-based data row, called in increasing order
    if (!thin) return true;
    const auto at = [&](std::size_t kk) {
      return static_cast<std::size_t>(std::llround(static_cast<double>(kk) * (rows - 1) / (max_rows - 1)));
    };
    if (k < max_rows && at(k) == r0) {
      ++k;
      return true;
    }
    return false;
  };
  std::string o = "{\"id\":" + json_string(id) + ",\"kind\":\"" + (spatial ? "spatial" : "planar") +
                  "\",\"rows_total\":" + std::to_string(rows) + ",\"columns\":[";
  for (std::size_t k = 0; k < keep.size(); ++k) o += (k ? "," : "") + json_string(header[keep[k]]);
  o += "],\"rows\":[";
  std::string fr = "[";
  std::unique_ptr<spatial::SpatialWorkspace> ws;
  spatial::VecQ q;
  if (frames) {
    ws = std::make_unique<spatial::SpatialWorkspace>(*model);
    q.resize(model->nq());
  }
  std::vector<double> vals(header.size());
  bool first = true;
  for (std::size_t r = 1; r <= rows; ++r) {
    if (!kept(r - 1)) continue;
    const std::vector<std::string_view> f = split(lines[r]);
    if (f.size() != header.size()) {
      error = "trajectory: row " + std::to_string(r) + " has " + std::to_string(f.size()) + " fields, the header " +
              std::to_string(header.size());
      return "";
    }
    for (std::size_t i = 0; i < f.size(); ++i)
      if (!parse_number(f[i], vals[i])) {
        error = "trajectory: row " + std::to_string(r) + ", column '" + std::string(header[i]) + "' is not a number";
        return "";
      }
    o += first ? "[" : ",[";
    for (std::size_t k = 0; k < keep.size(); ++k) o += (k ? "," : "") + json_number(vals[keep[k]]);
    o += "]";
    if (frames) {
      for (int i = 0; i < 7; ++i) q[i] = vals[1 + i];
      for (int j = 0; j < model->n; ++j) q[7 + j] = vals[col_q1 + j];
      const double qn = q.segment<4>(3).norm();
      if (qn > 0) q.segment<4>(3) /= qn;
      spatial::forward_kinematics(*model, q, *ws);
      fr += first ? "[" : ",[";
      for (std::size_t b = 0; b < ws->X_world.size(); ++b) {
        const auto& X = ws->X_world[b];
        const Eigen::Quaterniond qb(X.R);
        fr += (b ? "," : "") + json_number(X.p.x()) + "," + json_number(X.p.y()) + "," + json_number(X.p.z()) + "," +
              json_number(qb.w()) + "," + json_number(qb.x()) + "," + json_number(qb.y()) + "," + json_number(qb.z());
      }
      fr += "]";
    }
    first = false;
  }
  o += "]";
  if (frames) o += ",\"frames\":" + fr + "]";
  return o + "}";
}

}  // namespace capture::dashboard
