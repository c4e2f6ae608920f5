#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"
#include "text/utf8.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <string_view>

#include <charconv>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace capture::io {

namespace {

std::string join(const std::string& path, const std::string& name) { return path.empty() ? name : path + "." + name; }

/// A structural pass over JSON text before protobuf's parser, which flattens
/// nested arrays ("q": [[1], [[2]]] reads as [1, 2]) and keeps the last of
/// duplicated keys. It finds the first duplicated key or nested array, with
/// its field path; malformed JSON passes, for protobuf's parser to name.
class JsonShape {
 public:
  explicit JsonShape(std::string_view s) : s_(s) {}
  bool check(FieldError& e) {
    value("", 0, false);
    if (!bad_) return true;
    e = error_;
    return false;
  }

 private:
  static constexpr int kMaxDepth = 64;
  void fail(const std::string& field, const std::string& rule) {
    if (!stop_) error_ = {field.empty() ? "(json)" : field, rule};
    bad_ = stop_ = true;
  }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool eat(char c) {
    ws();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  /// A string at i_ (the opening quote), unescaped (\uXXXX as UTF-8 code units; enough to compare keys).
  bool string(std::string& out) {
    if (i_ >= s_.size() || s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      const char c = s_[i_];
      if (c == '"') {
        ++i_;
        return true;
      }
      if (c != '\\') {
        out += c;
        continue;
      }
      if (++i_ >= s_.size()) return false;
      const char e = s_[i_];
      if (e == 'u') {
        if (i_ + 4 >= s_.size()) return false;
        unsigned v = 0;
        for (int k = 1; k <= 4; ++k) {
          const char h = s_[i_ + k];
          v = v * 16 + (std::isdigit(static_cast<unsigned char>(h)) ? h - '0' : (std::tolower(static_cast<unsigned char>(h)) - 'a' + 10));
        }
        i_ += 4;
        if (v < 0x80) {
          out += static_cast<char>(v);
        } else if (v < 0x800) {
          out += static_cast<char>(0xc0 | (v >> 6));
          out += static_cast<char>(0x80 | (v & 0x3f));
        } else {
          out += static_cast<char>(0xe0 | (v >> 12));
          out += static_cast<char>(0x80 | ((v >> 6) & 0x3f));
          out += static_cast<char>(0x80 | (v & 0x3f));
        }
      } else {
        const char* from = "\"\\/bfnrt";
        const char* to = "\"\\/\b\f\n\r\t";
        const char* at = std::strchr(from, e);
        out += at && e ? to[at - from] : e;
      }
    }
    return false;
  }
  /// protobuf accepts a field's JSON name (outputRate) and its proto name (output_rate): one key.
  static std::string field_key(const std::string& k) {
    std::string o;
    for (char c : k) {
      if (std::isupper(static_cast<unsigned char>(c))) {
        o += '_';
        o += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      } else {
        o += c;
      }
    }
    return o;
  }
  void value(const std::string& path, int depth, bool in_array) {
    if (stop_) return;
    if (depth > kMaxDepth) return fail(path, "nested deeper than " + std::to_string(kMaxDepth) + " levels");
    ws();
    if (i_ >= s_.size()) return malformed();
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      std::vector<std::string> keys;
      if (eat('}')) return;
      do {
        ws();
        std::string key;
        if (!string(key) || !eat(':')) return malformed();
        const std::string norm = field_key(key);
        const std::string p = join(path, key);
        if (std::find(keys.begin(), keys.end(), norm) != keys.end())
          return fail(p, "duplicated key (a field may be given once per object)");
        keys.push_back(norm);
        value(p, depth + 1, false);
        if (stop_) return;
      } while (eat(','));
      if (!eat('}')) return malformed();
    } else if (c == '[') {
      if (in_array) return fail(path, "nested arrays are not allowed (a list holds numbers or objects, not lists)");
      ++i_;
      if (eat(']')) return;
      int k = 0;
      do {
        value(path + "[" + std::to_string(k++) + "]", depth + 1, true);
        if (stop_) return;
      } while (eat(','));
      if (!eat(']')) return malformed();
    } else if (c == '"') {
      std::string ignored;
      if (!string(ignored)) return malformed();
    } else {
      const std::size_t from = i_;
      while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || std::strchr("+-.", s_[i_]))) ++i_;
      if (i_ == from) return malformed();
    }
  }
  void malformed() { stop_ = true; }  // protobuf's parser says what and where

  std::string_view s_;
  std::size_t i_ = 0;
  bool bad_ = false, stop_ = false;
  FieldError error_;
};

}  // namespace

std::size_t invalid_utf8_at(std::string_view s) { return text::invalid_utf8_at(s); }

std::string escape_control(std::string_view s, bool json) { return text::escape_control(s, json); }

bool parse_json_strict(const std::string& json, google::protobuf::Message& out, FieldError& error) {
  out.Clear();
  if (!JsonShape(json).check(error)) return false;
  google::protobuf::util::JsonParseOptions opt;
  opt.ignore_unknown_fields = false;
  opt.case_insensitive_enum_parsing = false;
  const auto st = google::protobuf::util::JsonStringToMessage(json, &out, opt);
  if (st.ok()) return true;
  // protobuf names the offending field in its message ("capture.method: invalid value ...").
  std::string msg(st.message());
  const auto colon = msg.find(": ");
  error.field = "(json)";
  error.rule = msg;
  if (colon != std::string::npos && msg.find(' ') > colon && colon > 0) {
    error.field = msg.substr(0, colon);
    error.rule = msg.substr(colon + 2);
  }
  return false;
}

bool parse_scenario_json(const std::string& json, v1::Scenario& out, FieldError& error) {
  return parse_json_strict(json, out, error);
}

void check_wire(const google::protobuf::Message& m, std::vector<FieldError>& out, const std::string& prefix,
                const google::protobuf::FieldDescriptor* skip) {
  using google::protobuf::FieldDescriptor;
  if (out.size() >= Limits::kMaxErrors) return;
  const auto* refl = m.GetReflection();
  const auto& unknown = refl->GetUnknownFields(m);
  std::vector<int> seen;  // each unknown number once (a padded message repeats one)
  for (int i = 0; i < unknown.field_count() && out.size() < Limits::kMaxErrors; ++i) {
    const int number = unknown.field(i).number();
    if (std::find(seen.begin(), seen.end(), number) != seen.end()) continue;
    seen.push_back(number);
    out.push_back({join(prefix, std::to_string(number)),
                   "unknown field (number " + std::to_string(number) + ") of " + m.GetDescriptor()->full_name()});
  }
  std::vector<const FieldDescriptor*> fields;
  refl->ListFields(m, &fields);
  for (const FieldDescriptor* f : fields) {
    if (f == skip) continue;
    const std::string p = join(prefix, f->name());
    const int n = f->is_repeated() ? refl->FieldSize(m, f) : 1;
    for (int i = 0; i < n && out.size() < Limits::kMaxErrors; ++i) {
      const std::string pi = f->is_repeated() ? p + "[" + std::to_string(i) + "]" : p;
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM) {
        const int v = f->is_repeated() ? refl->GetRepeatedEnumValue(m, f, i) : refl->GetEnumValue(m, f);
        if (!f->enum_type()->FindValueByNumber(v))
          out.push_back({pi, "unknown value " + std::to_string(v) + " (not a value of " + f->enum_type()->full_name() + ")"});
      } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        check_wire(f->is_repeated() ? refl->GetRepeatedMessage(m, f, i) : refl->GetMessage(m, f), out, pi);
      }
    }
  }
}

double default_output_rate(double dt) {
  const double k = 0.01 / dt;
  return std::abs(k - std::round(k)) <= 1e-6 * k && k >= 1 ? 100.0 : 1.0 / dt;
}

double estimated_run_bytes(const v1::Scenario& s) {
  const auto& sim = s.sim();
  const double dt = sim.has_dt() ? sim.dt() : SimOptions{}.dt;
  const double rate = sim.has_output_rate() ? sim.output_rate() : default_output_rate(dt);
  const double stride = std::max(1.0, std::round(1.0 / (rate * dt)));  // core/planar/simulator.cpp: one row per stride steps
  const double rows = std::floor(std::ceil(sim.duration() / dt) / stride) + 2;  // the first and the last
  if (is_spatial(s)) {  // validated: q holds one entry per moving joint
    const int n = s.initial_state().q_size();
    const bool pose = spatial_pose_columns(s), grasp = spatial_grasp_columns(s);
    const int wheels = spatial_wheel_columns(s);
    return static_cast<double>(spatial_csv_header(n, pose, grasp, wheels).size() + 1) +
           rows * spatial_columns(n, pose, grasp, wheels) * Limits::kCsvValueBytes;
  }
  const int n = s.robot().links_size();
  const double columns = 27.0 + 4.0 * n;  // csv_header(n)
  return static_cast<double>(csv_header(n).size() + 1) + rows * columns * Limits::kCsvValueBytes;
}

CaptureOptions to_capture_options(const v1::Capture& cap) {
  CaptureOptions o;
  o.method = cap.method() == v1::Capture::PARAMETRIC ? CaptureMethod::kParametric : CaptureMethod::kFreeShape;
  if (cap.has_kp()) o.kp = cap.kp();
  if (cap.has_kd()) o.kd = cap.kd();
  if (cap.has_position_tolerance()) o.position_tolerance = cap.position_tolerance();
  if (cap.has_velocity_tolerance()) o.velocity_tolerance = cap.velocity_tolerance();
  if (cap.has_hold()) o.hold = cap.hold();
  if (cap.has_hold_position_band()) o.hold_position_band = cap.hold_position_band();  // else 0: 2 x tolerance
  if (cap.has_hold_velocity_band()) o.hold_velocity_band = cap.hold_velocity_band();
  if (cap.has_path_kp()) o.path_kp = cap.path_kp();
  if (cap.has_path_kd()) o.path_kd = cap.path_kd();
  if (cap.has_start_blend()) o.start_blend = cap.start_blend();
  if (cap.has_max_ee_acceleration()) o.max_ee_acceleration = cap.max_ee_acceleration();
  // POSE of a URDF robot (validated absent otherwise; the planar engine never reads them).
  if (cap.has_kp_rot()) o.kp_rot = cap.kp_rot();
  if (cap.has_kd_rot()) o.kd_rot = cap.kd_rot();
  if (cap.has_orientation_tolerance()) o.orientation_tolerance = cap.orientation_tolerance();
  if (cap.has_angular_velocity_tolerance()) o.angular_velocity_tolerance = cap.angular_velocity_tolerance();
  if (cap.has_hold_orientation_band()) o.hold_orientation_band = cap.hold_orientation_band();  // else 0: 2 x tolerance
  if (cap.has_hold_angular_velocity_band()) o.hold_angular_velocity_band = cap.hold_angular_velocity_band();
  return o;
}

SolverOptions to_solver_options(const v1::Solver& sol) {
  SolverOptions o;
  o.kind = static_cast<SolverKind>(std::max(0, sol.kind() - 1));
  if (sol.has_torque_weight()) o.torque_weight = sol.torque_weight();
  if (sol.has_force_weight()) o.force_weight = sol.force_weight();
  if (sol.has_task_sigma_threshold()) o.task_sigma_threshold = sol.task_sigma_threshold();
  if (sol.has_task_damping()) o.task_damping = sol.task_damping();
  if (sol.has_reaction_sigma_threshold()) o.reaction_sigma_threshold = sol.reaction_sigma_threshold();
  if (sol.has_reaction_damping()) o.reaction_damping = sol.reaction_damping();
  if (sol.has_reaction_acceleration_ratio()) o.reaction_acceleration_ratio = sol.reaction_acceleration_ratio();
  if (sol.has_length_scale()) o.length_scale = sol.length_scale();  // URDF robots (validated absent for planar ones)
  if (sol.has_attitude_recovery()) {  // both engines (URDF robots too)
    const auto& rec = sol.attitude_recovery();
    o.recovery.enabled = true;
    if (rec.has_k_omega()) o.recovery.k_omega = rec.k_omega();
    if (rec.has_k_theta()) o.recovery.k_theta = rec.k_theta();
    if (rec.has_max_torque()) o.recovery.max_torque = rec.max_torque();
  }
  return o;
}

Scenario to_core(const v1::Scenario& s) {
  Scenario c;
  c.name = s.name();
  const auto& b = s.robot().base();
  c.model.base_mass = b.mass();
  c.model.base_inertia = b.inertia();
  c.model.mount_base = {b.mount().x(), b.mount().y()};
  c.model.links.clear();
  for (const auto& L : s.robot().links()) {
    LinkParams p{L.length(), L.mass(), L.com(), L.inertia(), {}};
    const auto& lim = L.limits();
    if (lim.has_q_min()) p.limits.q_min = lim.q_min();
    if (lim.has_q_max()) p.limits.q_max = lim.q_max();
    if (lim.has_qd_max()) p.limits.qd_max = lim.qd_max();
    if (lim.has_qdd_min()) p.limits.qdd_min = lim.qdd_min();
    if (lim.has_qdd_max()) p.limits.qdd_max = lim.qdd_max();
    c.model.links.push_back(p);
  }
  const int n = c.model.n();
  const auto& in = s.initial_state();
  c.initial.base_pose = {in.base().x(), in.base().y(), in.base().theta()};
  c.initial.base_velocity = {in.base_velocity().vx(), in.base_velocity().vy(), in.base_velocity().omega()};
  c.initial.q = VecX::Zero(n);
  c.initial.qd = VecX::Zero(n);
  for (int i = 0; i < n && i < in.q_size(); ++i) c.initial.q[i] = in.q(i);
  for (int i = 0; i < n && i < in.qd_size(); ++i) c.initial.qd[i] = in.qd(i);
  c.target.position0_world = {s.target().position().x(), s.target().position().y()};
  c.target.heading = s.target().heading();
  c.target.speed = s.target().speed();

  c.capture = to_capture_options(s.capture());
  const auto& sol = s.solver();
  c.solver = to_solver_options(sol);

  const auto& sim = s.sim();
  if (sim.has_dt()) c.sim.dt = sim.dt();
  c.sim.duration = sim.duration();
  if (sim.has_control_rate()) c.sim.control_rate = sim.control_rate();
  c.sim.output_rate = sim.has_output_rate() ? sim.output_rate() : default_output_rate(c.sim.dt);
  if (sim.has_realtime_factor()) c.sim.realtime_factor = sim.realtime_factor();
  // Plant, sensing, actuators (scenario/uncertainty_io.h).
  c.plant_differs = to_plant(s, c.model, c.plant);
  c.sensing = to_sensing(s);
  c.actuators = to_actuators(s, nullptr, c.model.n());
  return c;
}

bool load_scenario_file(const std::string& path, v1::Scenario& out, std::string& error) {
  std::string text;
  if (!read_file(path, text, error)) return false;
  FieldError fe;
  if (parse_scenario_json(text, out, fe)) return true;
  error = path + ": invalid scenario JSON: " + fe.to_string();
  return false;
}

bool read_file(const std::string& path, std::string& out, std::string& error, std::size_t max_bytes) {
  out.clear();
  const std::string shown = escape_control(path);
  // open() follows links: the checks below are of the file itself.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    error = shown + ": " + std::strerror(errno);
    return false;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    error = shown + ": " + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    error = shown + ": not a regular file (a device, pipe, socket or folder is not read)";
    return false;
  }
  const auto too_big = [&] {
    error = shown + ": larger than the limit of " + std::to_string(max_bytes) + " bytes for this file";
    return false;
  };
  if (static_cast<unsigned long long>(st.st_size) > max_bytes) return too_big();
  out.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  for (;;) {
    if (got == out.size()) {
      if (out.size() >= max_bytes + 1) break;  // one byte past the limit proves it is over
      out.resize(std::min<std::size_t>(max_bytes + 1, std::max<std::size_t>(out.size() * 2, 4096)));
    }
    const ssize_t r = ::read(fd, out.data() + got, out.size() - got);
    if (r < 0) {
      if (errno == EINTR) continue;
      error = shown + ": " + std::strerror(errno);
      out.clear();
      return false;
    }
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  out.resize(got);
  if (got > max_bytes) {  // the file grew while it was read
    out.clear();
    return too_big();
  }
  return true;
}

void append_double(std::string& out, double v) {
  char buf[32];
  if (v == 0.0) v = 0.0;  // no "-0"
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string csv_header(int n) {
  std::string h = "t,base_x,base_y,base_theta,base_vx,base_vy,base_omega,base_ax,base_ay,base_alpha";
  for (const char* p : {"q", "dq", "ddq", "tau"})
    for (int i = 1; i <= n; ++i) h += "," + std::string(p) + std::to_string(i);
  h += ",ee_x,ee_y,ee_vx,ee_vy,target_x,target_y,target_vx,target_vy,reaction_torque,reaction_fx,reaction_fy,s,ds,dds,err_pos,err_vel";
  h += ",reaction_torque_peak";  // new columns at the end (readers select by name)
  return h;
}

void append_csv_row(std::string& line, const Sample& s) {
  auto put = [&](double v) {
    if (!line.empty()) line.push_back(',');
    append_double(line, v);
  };
  auto put_vec = [&](const auto& v) {
    for (int i = 0; i < v.size(); ++i) put(v[i]);
  };
  put(s.t);
  put_vec(s.base_pose);
  put_vec(s.base_velocity);
  put_vec(s.base_acceleration);
  put_vec(s.q);
  put_vec(s.dq);
  put_vec(s.ddq);
  put_vec(s.tau);
  put_vec(s.ee_position);
  put_vec(s.ee_velocity);
  put_vec(s.target_position);
  put_vec(s.target_velocity);
  put_vec(s.reaction);
  put(s.s);
  put(s.ds);
  put(s.dds);
  put(s.err_pos);
  put(s.err_vel);
  put(s.reaction_torque_peak);
}

CsvSink::CsvSink(std::FILE* f, int n) : f_(f) {
  const std::string h = csv_header(n) + "\n";
  std::fwrite(h.data(), 1, h.size(), f_);
  line_.reserve(4096);
}

void CsvSink::on_sample(const Sample& s) {
  line_.clear();
  append_csv_row(line_, s);
  line_.push_back('\n');
  std::fwrite(line_.data(), 1, line_.size(), f_);
}

void CsvSink::on_event(const Event& e) { events_.push_back(e); }

void CsvSink::set_realtime_factor(double factor) { pacer_ = Pacer(factor); }

bool CsvSink::on_step(double t) {
  pacer_.wait_until(t);
  return true;
}

std::chrono::steady_clock::time_point Pacer::due(double t) {
  using clock = std::chrono::steady_clock;
  if (factor_ <= 0.0) return clock::time_point::min();
  const double now = std::chrono::duration<double>(clock::now().time_since_epoch()).count();
  if (wall_start_ < 0) wall_start_ = now - t / factor_;
  return clock::time_point(std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(wall_start_ + t / factor_)));
}

void Pacer::wait_until(double t) {
  if (factor_ <= 0.0) return;
  std::this_thread::sleep_until(due(t));
}

void fill_uncertainty(const UncertaintyFigures& u, v1::RunSummary& p) {
  p.set_plant_differs(u.plant_differs);
  p.set_predicted_max_abs_reaction_torque(u.predicted_max_abs_reaction_torque);
  p.set_measurements(u.measurements);
  p.set_estimation_position_error_at_capture(u.estimation_position_error_at_capture);
  p.set_estimation_velocity_error_at_capture(u.estimation_velocity_error_at_capture);
  p.set_estimation_orientation_error_at_capture(u.estimation_orientation_error_at_capture);
  p.set_max_estimation_position_error(u.max_estimation_position_error);
  p.set_max_estimation_velocity_error(u.max_estimation_velocity_error);
  p.set_max_estimation_orientation_error(u.max_estimation_orientation_error);
  p.set_time_saturated(u.time_saturated);
  p.set_saturation_events(u.saturation_events);
}

v1::RunSummary to_proto(const Summary& s, const Scenario& sc) {
  v1::RunSummary p;
  p.set_outcome(to_string(s.outcome));
  p.set_failure(s.failure.data());
  p.set_captured(s.captured);
  p.set_capture_time(s.capture_time);
  p.set_capture_position_error(s.capture_position_error);
  p.set_capture_velocity_error(s.capture_velocity_error);
  p.set_max_abs_reaction_torque(s.max_abs_reaction_torque);
  p.set_rms_reaction_torque(s.rms_reaction_torque);
  p.set_max_abs_reaction_force(s.max_abs_reaction_force);
  p.set_base_attitude_drift(s.base_attitude_drift);
  for (int i = 0; i < s.max_abs_dq.size(); ++i) p.add_max_abs_dq(s.max_abs_dq[i]);
  for (int i = 0; i < s.max_abs_ddq.size(); ++i) p.add_max_abs_ddq(s.max_abs_ddq[i]);
  p.set_ee_path_length(s.ee_path_length);
  p.set_linear_momentum_drift(s.linear_momentum_drift);
  p.set_angular_momentum_drift(s.angular_momentum_drift);
  p.set_min_task_sigma(std::isfinite(s.min_task_sigma) ? s.min_task_sigma : 0.0);
  p.set_min_reaction_sigma(std::isfinite(s.min_reaction_sigma) ? s.min_reaction_sigma : 0.0);
  p.set_steps(s.steps);
  p.set_final_time(s.final_time);
  for (const Event& e : s.events) {
    auto* pe = p.add_events();
    pe->set_t(e.t);
    pe->set_kind(to_string(e.kind));
    pe->set_value(e.value);
    pe->set_detail(e.detail.data());
  }
  p.set_events_dropped(s.events_dropped);
  p.set_final_base_rate(s.final_base_rate);
  p.set_final_attitude_error(s.final_attitude_error);
  p.set_joint_travel(s.joint_travel);
  p.set_max_recovery_torque(s.max_recovery_torque);
  p.set_solver(to_string(sc.solver.kind));
  p.set_method(sc.capture.method == CaptureMethod::kParametric ? "PARAMETRIC" : "FREE_SHAPE");
  p.set_held(s.held);
  p.set_capture_lost_time(s.capture_lost_time);
  p.set_capture_lost_position_error(s.capture_lost_position_error);
  p.set_capture_lost_velocity_error(s.capture_lost_velocity_error);
  p.set_hold_max_position_error(s.hold_max_position_error);
  p.set_hold_max_velocity_error(s.hold_max_velocity_error);
  p.set_trajectory_format("planar/1");
  fill_uncertainty(s.uncertainty, p);
  return p;
}

std::string summary_json(const v1::RunSummary& s) {
  google::protobuf::util::JsonPrintOptions opt;
  opt.add_whitespace = true;
  opt.always_print_primitive_fields = true;
  opt.preserve_proto_field_names = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(s, &out, opt);
  return out;
}

std::string message_json(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = true;
  o.preserve_proto_field_names = true;
  std::string s;
  (void)google::protobuf::util::MessageToJsonString(m, &s, o);
  return s;
}

bool parse_summary_json(const std::string& json, v1::RunSummary& out, std::string& error) {
  google::protobuf::util::JsonParseOptions opt;
  opt.ignore_unknown_fields = true;
  const auto st = google::protobuf::util::JsonStringToMessage(json, &out, opt);
  if (!st.ok()) error = std::string(st.message());
  return st.ok();
}

}  // namespace capture::io
