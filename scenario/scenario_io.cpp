#include "scenario/scenario_io.h"

#include <google/protobuf/util/json_util.h>

#include <charconv>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace capture::io {

bool parse_scenario_json(const std::string& json, v1::Scenario& out, FieldError& error) {
  google::protobuf::util::JsonParseOptions opt;
  opt.ignore_unknown_fields = false;
  opt.case_insensitive_enum_parsing = false;
  out.Clear();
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

  const auto& cap = s.capture();
  c.capture.method = cap.method() == v1::Capture::PARAMETRIC ? CaptureMethod::kParametric : CaptureMethod::kFreeShape;
  if (cap.has_kp()) c.capture.kp = cap.kp();
  if (cap.has_kd()) c.capture.kd = cap.kd();
  if (cap.has_position_tolerance()) c.capture.position_tolerance = cap.position_tolerance();
  if (cap.has_velocity_tolerance()) c.capture.velocity_tolerance = cap.velocity_tolerance();
  if (cap.has_hold()) c.capture.hold = cap.hold();
  if (cap.has_path_kp()) c.capture.path_kp = cap.path_kp();
  if (cap.has_path_kd()) c.capture.path_kd = cap.path_kd();

  const auto& sol = s.solver();
  c.solver.kind = static_cast<SolverKind>(std::max(0, sol.kind() - 1));
  if (sol.has_torque_weight()) c.solver.torque_weight = sol.torque_weight();
  if (sol.has_force_weight()) c.solver.force_weight = sol.force_weight();
  if (sol.has_task_sigma_threshold()) c.solver.task_sigma_threshold = sol.task_sigma_threshold();
  if (sol.has_task_damping()) c.solver.task_damping = sol.task_damping();
  if (sol.has_reaction_sigma_threshold()) c.solver.reaction_sigma_threshold = sol.reaction_sigma_threshold();
  if (sol.has_reaction_damping()) c.solver.reaction_damping = sol.reaction_damping();

  const auto& sim = s.sim();
  if (sim.has_dt()) c.sim.dt = sim.dt();
  c.sim.duration = sim.duration();
  if (sim.has_control_rate()) c.sim.control_rate = sim.control_rate();
  if (sim.has_output_rate()) {
    c.sim.output_rate = sim.output_rate();
  } else {
    // Default 100 Hz, or every step when 10 ms is not a whole number of steps.
    const double k = 0.01 / c.sim.dt;
    c.sim.output_rate = std::abs(k - std::round(k)) <= 1e-6 * k && k >= 1 ? 100.0 : 1.0 / c.sim.dt;
  }
  if (sim.has_realtime_factor()) c.sim.realtime_factor = sim.realtime_factor();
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

bool read_file(const std::string& path, std::string& out, std::string& error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    error = path + ": " + std::strerror(errno);
    return false;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  out = ss.str();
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
  p.set_solver(to_string(sc.solver.kind));
  p.set_method(sc.capture.method == CaptureMethod::kParametric ? "PARAMETRIC" : "FREE_SHAPE");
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
