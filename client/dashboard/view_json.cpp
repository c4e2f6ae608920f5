#include "client/dashboard/view_json.h"

#include <cmath>
#include <cstdio>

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
  return "{\"id\":" + json_string(s.id) + ",\"t\":" + json_number(s.t_s) + ",\"phase\":" + json_string(s.phase) +
         ",\"base\":" + json_array(s.base) + ",\"q\":" + json_array(s.q_rad) + ",\"ee\":" + json_array(s.ee_m) +
         ",\"target\":" + json_array(s.target_m) + ",\"reaction_torque\":" + json_number(s.reaction_torque_Nm) +
         ",\"err_pos\":" + json_number(s.err_pos_m) + ",\"err_vel\":" + json_number(s.err_vel_mps) +
         ",\"reaction_torque_peak\":" + json_number(s.reaction_torque_peak_Nm) + "}";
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

}  // namespace capture::dashboard
