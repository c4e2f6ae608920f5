// libFuzzer: the JSON capture-dashboard sends to pages. Arbitrary bytes in
// every string field (run id, scenario name, state, failure, kind, phase) and
// arbitrary doubles must give strict JSON (RFC 8259: grammar, escapes,
// well-formed UTF-8) with no '<', '>' or '&' anywhere, and every valid UTF-8
// string must come back unchanged when the JSON is decoded.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <utility>

#include "client/dashboard/view_json.h"

namespace {

using namespace capture::dashboard;

/// A strict JSON reader (values only as far as the dashboard writes them); `strings` gets each decoded string.
class Strict {
 public:
  Strict(const std::string& t, std::vector<std::string>* strings) : t_(t), strings_(strings) {}
  bool document() { return value(0) && i_ == t_.size(); }

 private:
  bool value(int depth) {
    if (depth > 64 || i_ >= t_.size()) return false;
    const char c = t_[i_];
    if (c == '{') return object(depth);
    if (c == '[') return array(depth);
    if (c == '"') {
      std::string s;
      if (!string(s)) return false;
      if (strings_) strings_->push_back(s);
      return true;
    }
    if (c == '-' || (c >= '0' && c <= '9')) return number();
    for (const char* w : {"true", "false", "null"})
      if (t_.compare(i_, std::strlen(w), w) == 0) return i_ += std::strlen(w), true;
    return false;
  }
  bool object(int depth) {
    ++i_;
    if (eat('}')) return true;
    do {
      std::string key;
      if (i_ >= t_.size() || t_[i_] != '"' || !string(key) || !eat(':') || !value(depth + 1)) return false;
    } while (eat(','));
    return eat('}');
  }
  bool array(int depth) {
    ++i_;
    if (eat(']')) return true;
    do {
      if (!value(depth + 1)) return false;
    } while (eat(','));
    return eat(']');
  }
  bool number() {
    const std::size_t start = i_;
    eat('-');
    if (eat('0')) {
    } else if (!digits()) {
      return false;
    }
    if (eat('.') && !digits()) return false;
    if (i_ < t_.size() && (t_[i_] == 'e' || t_[i_] == 'E')) {
      ++i_;
      if (!eat('+')) eat('-');
      if (!digits()) return false;
    }
    return i_ > start;
  }
  bool digits() {
    const std::size_t start = i_;
    while (i_ < t_.size() && t_[i_] >= '0' && t_[i_] <= '9') ++i_;
    return i_ > start;
  }
  static void put_utf8(std::string& o, unsigned cp) {
    if (cp < 0x80) o += static_cast<char>(cp);
    else if (cp < 0x800) o += static_cast<char>(0xc0 | cp >> 6), o += static_cast<char>(0x80 | (cp & 0x3f));
    else o += static_cast<char>(0xe0 | cp >> 12), o += static_cast<char>(0x80 | ((cp >> 6) & 0x3f)),
        o += static_cast<char>(0x80 | (cp & 0x3f));
  }
  bool string(std::string& out) {
    ++i_;
    while (i_ < t_.size()) {
      const unsigned char c = static_cast<unsigned char>(t_[i_]);
      if (c == '"') return ++i_, true;
      if (c < 0x20) return false;
      if (c == '\\') {
        if (++i_ >= t_.size()) return false;
        const char e = t_[i_++];
        const char* simple = "\"\\/bfnrt";
        const char* to = "\"\\/\b\f\n\r\t";
        if (const char* p = std::strchr(simple, e); p && e) {
          out += to[p - simple];
          continue;
        }
        if (e != 'u' || i_ + 4 > t_.size()) return false;
        unsigned cp = 0;
        for (int k = 0; k < 4; ++k) {
          const char h = t_[i_++];
          cp = cp * 16 + (h >= '0' && h <= '9' ? h - '0' : h >= 'a' && h <= 'f' ? h - 'a' + 10 : h >= 'A' && h <= 'F' ? h - 'A' + 10 : 99);
          if (cp > 0xffff) return false;
        }
        if (cp >= 0xd800 && cp <= 0xdfff) return false;  // the dashboard never writes surrogates
        put_utf8(out, cp);
        continue;
      }
      const std::size_t n = utf8_length(i_);
      if (n == 0) return false;
      out.append(t_, i_, n);
      i_ += n;
    }
    return false;
  }
  /// Well-formed UTF-8 (RFC 3629 table 3-7) at i, or 0.
  std::size_t utf8_length(std::size_t i) const {
    const auto b = [&](std::size_t k) { return i + k < t_.size() ? static_cast<unsigned char>(t_[i + k]) : 0u; };
    const unsigned c = b(0);
    const auto cont = [&](std::size_t k, unsigned lo, unsigned hi) { return b(k) >= lo && b(k) <= hi; };
    if (c < 0x80) return 1;
    if (c >= 0xc2 && c <= 0xdf) return cont(1, 0x80, 0xbf) ? 2 : 0;
    if (c == 0xe0) return cont(1, 0xa0, 0xbf) && cont(2, 0x80, 0xbf) ? 3 : 0;
    if ((c >= 0xe1 && c <= 0xec) || c == 0xee || c == 0xef) return cont(1, 0x80, 0xbf) && cont(2, 0x80, 0xbf) ? 3 : 0;
    if (c == 0xed) return cont(1, 0x80, 0x9f) && cont(2, 0x80, 0xbf) ? 3 : 0;
    if (c == 0xf0) return cont(1, 0x90, 0xbf) && cont(2, 0x80, 0xbf) && cont(3, 0x80, 0xbf) ? 4 : 0;
    if (c >= 0xf1 && c <= 0xf3) return cont(1, 0x80, 0xbf) && cont(2, 0x80, 0xbf) && cont(3, 0x80, 0xbf) ? 4 : 0;
    if (c == 0xf4) return cont(1, 0x80, 0x8f) && cont(2, 0x80, 0xbf) && cont(3, 0x80, 0xbf) ? 4 : 0;
    return 0;
  }
  bool eat(char c) {
    if (i_ < t_.size() && t_[i_] == c) return ++i_, true;
    return false;
  }
  const std::string& t_;
  std::vector<std::string>* strings_;
  std::size_t i_ = 0;
};

bool valid_utf8(const std::string& s) {
  const std::string quoted = "\"" + s + "\"";
  for (unsigned char c : s)
    if (c < 0x20 || c == '"' || c == '\\') return false;  // only plain text is compared
  return Strict(quoted, nullptr).document();
}

void check(const std::string& json) {
  if (json.find_first_of("<>&") != std::string::npos) __builtin_trap();  // could start markup in a page
  if (!Strict(json, nullptr).document()) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  RunSummary r;
  r.id = in.ConsumeRandomLengthString(256);
  r.scenario = in.ConsumeRandomLengthString(256);
  r.state = in.ConsumeRandomLengthString(64);
  r.failure = in.ConsumeRandomLengthString(256);
  const std::string kind = in.ConsumeRandomLengthString(64);
  r.captured = in.ConsumeBool();
  r.held = in.ConsumeBool();
  r.capture_lost_time_s = in.ConsumeFloatingPoint<double>();
  r.capture_time_s = in.ConsumeFloatingPoint<double>();
  r.max_abs_reaction_torque_Nm = in.ConsumeFloatingPoint<double>();
  r.base_attitude_drift_rad = in.ConsumeFloatingPoint<double>();
  r.seq = in.ConsumeIntegral<long>();
  Sample s;
  s.id = r.id;
  s.phase = in.ConsumeRandomLengthString(64);
  s.t_s = in.ConsumeFloatingPoint<double>();
  for (double& v : s.base) v = in.ConsumeFloatingPoint<double>();
  s.q_rad.resize(in.ConsumeIntegralInRange<int>(0, 16));
  for (double& v : s.q_rad) v = in.ConsumeFloatingPoint<double>();
  s.ee_m = {in.ConsumeFloatingPoint<double>(), in.ConsumeFloatingPoint<double>()};
  s.target_m = {in.ConsumeFloatingPoint<double>(), in.ConsumeFloatingPoint<double>()};
  s.reaction_torque_Nm = in.ConsumeFloatingPoint<double>();
  s.err_pos_m = in.ConsumeFloatingPoint<double>();
  s.err_vel_mps = in.ConsumeFloatingPoint<double>();
  s.reaction_torque_peak_Nm = in.ConsumeFloatingPoint<double>();
  s.spatial = in.ConsumeBool();
  for (double& v : s.reaction_moment_Nm) v = in.ConsumeFloatingPoint<double>();
  for (double& v : s.grasp_m) v = in.ConsumeFloatingPoint<double>();
  s.frames.resize(in.ConsumeIntegralInRange<int>(0, 21));
  for (double& v : s.frames) v = in.ConsumeFloatingPoint<double>();
  s.parent.resize(in.ConsumeIntegralInRange<int>(0, 3));
  for (int& v : s.parent) v = in.ConsumeIntegral<int>();
  std::vector<double> lengths(in.ConsumeIntegralInRange<int>(0, 16));
  for (double& v : lengths) v = in.ConsumeFloatingPoint<double>();
  std::deque<HistoryPoint> history(in.ConsumeIntegralInRange<int>(0, 8));
  for (auto& p : history)
    for (double& v : p) v = in.ConsumeFloatingPoint<double>();
  const std::string rest = in.ConsumeRemainingBytesAsString();

  // Every string survives the round trip when it is text (UTF-8, no controls).
  for (const std::string* text : {&std::as_const(r.id), &std::as_const(r.scenario), &std::as_const(r.failure), &rest}) {
    const std::string j = json_string(*text);
    check(j);
    std::vector<std::string> back;
    if (!Strict(j, &back).document() || back.size() != 1) __builtin_trap();
    if (valid_utf8(*text) && back[0] != *text) __builtin_trap();
  }
  const std::string u = update_json(r, kind);
  check(u);
  const std::string smp = sample_json(s);
  check(smp);
  const std::string g = geometry_json(s.t_s, s.err_pos_m, lengths);
  check(g);
  check(run_json(rest, g, u, smp, history));
  check(run_json(rest, "", "", "", history));
  // The remaining bytes as a trajectory.csv: strict JSON or a named error, never a crash.
  std::string error;
  const std::string traj = trajectory_json(r.id, rest, nullptr, error, 16);
  if (traj.empty() == error.empty()) __builtin_trap();
  if (!traj.empty()) check(traj);
  return 0;
}
