// Conversions to and from capture.v1 messages, and the API's resource names (server/convert.h).
#include "server/convert.h"

#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "server/log.h"
#include "server/stored_text.h"
#include "text/utf8.h"

namespace capture::server {

using google::protobuf::util::TimeUtil;

namespace {

/// "{prefix}{id}" -> id: at most 64 characters in all, the id letters, digits and '-'.
bool parse_name(const std::string& prefix, const std::string& name, std::string& id) {
  if (name.compare(0, prefix.size(), prefix) != 0 || name.size() == prefix.size() || name.size() > 64) return false;
  id = name.substr(prefix.size());
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
  return true;
}

/// A vector (Eigen) into a repeated double field.
template <class Field, class Vec>
void put(Field* field, const Vec& v) {
  field->Clear();
  for (int i = 0; i < v.size(); ++i) field->Add(v[i]);
}

/// The fields a planar Sample and a SpatialSample share (joints, path, errors).
template <class S>
void put_common(const std::string& run_id, const S& s, v1::StateSample& o) {
  o.set_run_id(run_id);
  o.set_t(s.t);
  put(o.mutable_q(), s.q);
  put(o.mutable_dq(), s.dq);
  put(o.mutable_ddq(), s.ddq);
  put(o.mutable_tau(), s.tau);
  o.set_s(s.s);
  o.set_ds(s.ds);
  o.set_dds(s.dds);
  o.set_err_pos(s.err_pos);
  o.set_err_vel(s.err_vel);
}

}  // namespace

v1::Run::State state_proto(RunStateCode s) { return static_cast<v1::Run::State>(static_cast<int>(s)); }

bool is_terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

bool parse_run_name(const std::string& name, std::string& id) { return parse_name("runs/", name, id); }

bool parse_sweep_name(const std::string& name, std::string& id) { return parse_name("sweeps/", name, id); }

grpc::Status bad_run_name(const std::string& name) {
  return {grpc::StatusCode::INVALID_ARGUMENT, "name: must be \"runs/{id}\", got \"" + std::string(text::utf8_prefix(name, 80)) + "\""};
}

grpc::Status bad_sweep_name(const std::string& name) {
  return {grpc::StatusCode::INVALID_ARGUMENT, "name: must be \"sweeps/{id}\", got \"" + std::string(text::utf8_prefix(name, 80)) + "\""};
}

grpc::Status store_failure(Store& store, const std::string& name) {
  if (store.last_code() == kStoreUnavailable) {
    // The detail (database host, user) goes to the log, never to a client.
    warn("", name + ": the run store is unavailable (" + store.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable; retry"};
  }
  return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
}

grpc::Status parse_page(int page_size, const std::string& page_token, const char* call, int& size, std::int64_t& before) {
  if (page_size < 0) return {grpc::StatusCode::INVALID_ARGUMENT, "page_size: must be >= 0"};
  if (page_size > 1000) return {grpc::StatusCode::INVALID_ARGUMENT, "page_size: must be at most 1000"};
  size = page_size == 0 ? 50 : page_size;
  before = 0;
  if (!page_token.empty()) {
    char* end = nullptr;
    before = std::strtoll(page_token.c_str(), &end, 10);
    if (!end || *end != '\0' || before <= 0)
      return {grpc::StatusCode::INVALID_ARGUMENT, std::string("page_token: not a token from ") + call};
  }
  return grpc::Status::OK;
}

void to_proto(const std::string& run_id, const Sample& s, v1::StateSample& o) {
  put_common(run_id, s, o);
  put(o.mutable_base_pose(), s.base_pose);
  put(o.mutable_base_velocity(), s.base_velocity);
  put(o.mutable_base_acceleration(), s.base_acceleration);
  put(o.mutable_ee_position(), s.ee_position);
  put(o.mutable_ee_velocity(), s.ee_velocity);
  put(o.mutable_target_position(), s.target_position);
  put(o.mutable_target_velocity(), s.target_velocity);
  put(o.mutable_reaction(), s.reaction);
  o.set_phase(static_cast<v1::StateSample::Phase>(static_cast<int>(s.phase) + 1));
  o.set_reaction_torque_peak(s.reaction_torque_peak);
}

void to_proto(const std::string& run_id, const spatial::SpatialSample& s, Phase phase, const LinkFrames& frames,
              v1::StateSample& o) {
  put_common(run_id, s, o);
  o.set_phase(static_cast<v1::StateSample::Phase>(static_cast<int>(phase) + 1));
  o.set_reaction_torque_peak(s.reaction_moment.norm());
  auto* x = o.mutable_spatial();
  put(x->mutable_base_position(), s.base_position);
  put(x->mutable_base_quat(), s.base_quat);
  put(x->mutable_base_velocity(), s.base_velocity);
  put(x->mutable_base_omega(), s.base_omega);
  put(x->mutable_base_acceleration(), s.base_acceleration);
  put(x->mutable_base_alpha(), s.base_alpha);
  put(x->mutable_ee_position(), s.ee_position);
  put(x->mutable_ee_velocity(), s.ee_velocity);
  put(x->mutable_target_position(), s.target_position);
  put(x->mutable_target_velocity(), s.target_velocity);
  put(x->mutable_reaction_force(), s.reaction_force);
  put(x->mutable_reaction_moment(), s.reaction_moment);
  put(x->mutable_ee_quat(), s.ee_quat);
  put(x->mutable_ee_omega(), s.ee_omega);
  put(x->mutable_target_quat(), s.target_quat);
  put(x->mutable_target_omega(), s.target_omega);
  x->set_err_rot(s.err_rot);
  x->set_err_wrot(s.err_wrot);
  for (int i = 0; i < frames.count; ++i) {
    for (double v : frames.position[i]) x->add_link_position(v);
    for (double v : frames.quat[i]) x->add_link_quat(v);
    x->add_link_parent(frames.parent[i]);
  }
}

bool read_summary(const std::string& bytes, v1::RunSummary& out) {
  if (bytes.empty() || !parse_stored(bytes, out)) return false;
  if (out.trajectory_format().empty()) out.set_trajectory_format("planar/1");  // a server that knew only planar robots
  const std::size_t stored = out.ByteSizeLong();
  if (stored <= kMaxSummaryReplyBytes) return true;
  std::string left_out;
  const auto drop = [&](const char* what, auto clear) {
    if (out.ByteSizeLong() + 512 <= kMaxSummaryReplyBytes) return;  // room for the warning
    clear();
    left_out += left_out.empty() ? what : std::string(", ") + what;
  };
  drop("events", [&] { out.clear_events(); });
  drop("warnings", [&] { out.clear_warnings(); });
  drop("joint limit table", [&] { out.clear_joint_limits(); });
  drop("joint names", [&] { out.clear_joint_names(); });
  out.add_warnings("summary cut: the stored summary has " + std::to_string(stored) + " bytes, over the " +
                   std::to_string(kMaxSummaryReplyBytes) + " a reply carries; left out: " + left_out +
                   " (the stored summary is kept)");
  return true;
}

v1::RunUpdate stored_update(const RunRecord& r) {
  v1::RunUpdate u;
  u.set_run_id(r.id);
  u.set_state(state_proto(r.state));
  u.set_failure(text::repair_utf8(r.failure));  // the row may predate the UTF-8 rules
  u.set_attempt(r.attempts);
  v1::RunSummary s;
  if (read_summary(r.summary, s)) {
    u.set_captured(s.captured());
    u.set_capture_time(s.capture_time());
    u.set_max_abs_reaction_torque(s.max_abs_reaction_torque());
    u.set_base_attitude_drift(s.base_attitude_drift());
    u.set_held(s.held());
    u.set_capture_lost_time(s.capture_lost_time());
    u.mutable_event()->set_t(s.final_time());
  }
  std::string kind = to_string(r.state);
  for (char& c : kind) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  u.mutable_event()->set_kind(kind);
  return u;
}

v1::Run run_proto(const RunRecord& r, double duration, double sim_time) {
  v1::Run o;
  o.set_name("runs/" + r.id);
  o.set_state(state_proto(r.state));
  o.set_request_id(r.request_id);
  o.set_scenario_name(r.scenario_name);
  if (r.create_time_ns) *o.mutable_create_time() = TimeUtil::NanosecondsToTimestamp(r.create_time_ns);
  if (r.start_time_ns) *o.mutable_start_time() = TimeUtil::NanosecondsToTimestamp(r.start_time_ns);
  if (r.end_time_ns) *o.mutable_end_time() = TimeUtil::NanosecondsToTimestamp(r.end_time_ns);
  o.set_failure_reason(text::repair_utf8(r.failure));  // the row may predate the UTF-8 rules
  o.set_attempts(r.attempts);
  o.set_robot_kind(r.robot_kind.empty() ? "planar" : r.robot_kind);
  o.set_joint_count(r.joint_count);
  if (!r.sweep_id.empty()) {  // a sample of a sweep
    o.set_sweep("sweeps/" + r.sweep_id);
    o.set_sweep_point(r.sweep_point);
    o.set_sweep_solver(r.sweep_solver);
  }
  if (duration <= 0) {
    v1::Scenario sc;
    if (sc.ParseFromString(r.scenario)) duration = sc.sim().duration();
  }
  o.set_sim_time(sim_time);
  o.set_progress(r.state == RunStateCode::kDone ? 1.0 : duration > 0 ? std::min(1.0, sim_time / duration) : 0.0);
  if (!read_summary(r.summary, *o.mutable_summary())) o.clear_summary();
  return o;
}

void put_sweep_counts(const std::array<std::int64_t, 6>& n, std::int64_t samples, v1::SweepRun& o) {
  const std::int64_t ended = n[3] + n[4] + n[5];
  o.set_state(n[2] + ended > 0 ? v1::Run::RUNNING : v1::Run::QUEUED);
  o.set_queued(n[1]);
  o.set_running(n[2]);
  o.set_done(n[3]);
  o.set_failed(n[4]);
  o.set_cancelled(n[5]);
  o.set_progress(samples > 0 ? static_cast<double>(ended) / static_cast<double>(samples) : 1.0);
}

v1::SweepRun stored_sweep(const SweepRecord& r, const std::array<std::int64_t, 6>& counts) {
  v1::SweepRun o;
  o.set_name("sweeps/" + r.id);
  o.set_request_id(r.request_id);
  o.set_sweep_name(r.name);
  o.set_points(r.points);
  o.set_samples(r.samples);
  if (r.create_time_ns) *o.mutable_create_time() = TimeUtil::NanosecondsToTimestamp(r.create_time_ns);
  put_sweep_counts(counts, r.samples, o);
  return o;
}

void put_sweep_record(const SweepRecord& r, bool with_sweep, v1::SweepRun& o) {
  o.set_cancel_requested(r.cancel_requested);
  if (is_terminal(r.state)) {
    o.set_state(state_proto(r.state));
    if (r.end_time_ns) *o.mutable_end_time() = TimeUtil::NanosecondsToTimestamp(r.end_time_ns);
    parse_stored(r.statistics, *o.mutable_statistics());
  }
  if (with_sweep) parse_stored(r.sweep, *o.mutable_sweep());
}

}  // namespace capture::server
