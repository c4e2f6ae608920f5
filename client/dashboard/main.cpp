// capture-dashboard: subscribes to the RunState and RunEvent DDS topics and
// serves a live web page on loopback (cpp-httplib, Server-Sent Events).
//
//   capture-dashboard [--listen 127.0.0.1:8080] [--dds-domain 0] [--dds-config F] [--server 127.0.0.1:50051]
//                     [--tokens F] [--max-connections 64] [--max-streams 32] [--head-timeout 5]
//
// Late joiners (a new page, a restarted dashboard, a restarted server) see
// where each run stands: RunEvent is transient-local, keep-last 1 per run.
//
// Hardening: every string from a run is text (view_json.h escapes it, app.js
// never uses innerHTML, a Content-Security-Policy forbids inline script);
// connections, request heads and live pages are bounded (http_guard.h); the
// Host header must name the listen address; the run table is bounded and holds
// only runs that came over DDS or that capture-server knows.
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <random>
#include <csignal>
#include <deque>
#include <map>
#include <mutex>
#include <fstream>
#include <optional>
#include <set>
#include <thread>

#include "auth/tokens.h"
#include "capture/v1/service.grpc.pb.h"
#include "client/dashboard/map_view.h"
#include "client/dashboard/view_json.h"
#include "dashboard_assets.h"
#include "dds/live.h"
#include "net/address.h"
#include "scenario/scenario_io.h"
#include "urdf/urdf_loader.h"

// Last: httplib pulls in <resolv.h>, whose macros collide with Eigen names.
#include "client/dashboard/http_guard.h"

using namespace capture;
using namespace capture::dashboard;

namespace {

using Clock = std::chrono::steady_clock;

const char* state_name(capture_v1_RunStateKind k) {
  switch (k) {
    case capture_v1_QUEUED: return "QUEUED";
    case capture_v1_RUNNING: return "RUNNING";
    case capture_v1_DONE: return "DONE";
    case capture_v1_FAILED: return "FAILED";
    case capture_v1_CANCELLED: return "CANCELLED";
    default: return "UNKNOWN";
  }
}

const char* phase_name(capture_v1_Phase p) {
  return p == capture_v1_APPROACH ? "APPROACH" : p == capture_v1_HOLD ? "HOLD" : p == capture_v1_CAPTURED ? "CAPTURED" : "-";
}

/// What the dashboard keeps of a run, bounded (kMaxRuns runs, kHistory points each).
constexpr std::size_t kMaxRuns = 256;
constexpr std::size_t kHistory = 3000;
/// Lookups of runs the dashboard has not seen (GET /api/runs/<id>): a GetRun
/// each, at most kLookupBurst at once and kLookupsPerSecond on average; a
/// NOT_FOUND is remembered for kNegativeTtl (kNegativeMax ids) and never stored.
constexpr double kLookupsPerSecond = 10;
constexpr double kLookupBurst = 20;
constexpr std::size_t kNegativeMax = 1024;
constexpr auto kNegativeTtl = std::chrono::seconds(30);
/// A known run without geometry (GetRun failed) is retried at most this often.
constexpr auto kGeometryRetry = std::chrono::seconds(2);

/// Trajectories kept for pages (/api/runs/<id>/trajectory), most recent first.
constexpr std::size_t kTrajectoryCache = 4;
/// The biggest trajectory.csv fetched from capture-server for a page.
constexpr std::size_t kMaxTrajectoryBytes = 256u << 20;

struct RunView {
  RunSummary sum;
  std::string geometry, update_json, last_json;
  std::string urdf;  ///< spatial runs: the robot, for the link frames of a trajectory
  std::vector<double> frames;  ///< the latest RunFrames: per body [x, y, z, qw, qx, qy, qz], world
  std::vector<int> parent;
  double frames_t = 0;
  bool ended = false;
  std::deque<HistoryPoint> history;
  double last_push_t = -1e9;
  Clock::time_point geometry_tried{};
  Clock::time_point name_tried{};  ///< fill_names' last GetRun
};

/// Server-Sent Events fan-out with a bounded queue per page and a bounded number of pages.
class Hub {
 public:
  static constexpr std::size_t kMaxQueued = 2000;  ///< messages waiting for one page
  struct Client {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<std::string> q;
  };
  explicit Hub(std::size_t max_clients) : max_(max_clients) {}
  /// nullptr when max_clients pages are already subscribed.
  std::shared_ptr<Client> join() {
    std::lock_guard lk(mu_);
    if (clients_.size() >= max_) return nullptr;
    auto c = std::make_shared<Client>();
    clients_.push_back(c);
    return c;
  }
  void leave(const std::shared_ptr<Client>& c) {
    std::lock_guard lk(mu_);
    clients_.erase(std::remove(clients_.begin(), clients_.end(), c), clients_.end());
  }
  void send(const std::string& event, const std::string& data) {
    const std::string msg = "event: " + event + "\ndata: " + data + "\n\n";
    std::lock_guard lk(mu_);
    for (auto& c : clients_) {
      std::lock_guard clk(c->mu);
      // A stalled page loses samples, never blocks DDS, and never loses a run
      // update: past the bound an update takes the place of the oldest sample.
      if (c->q.size() >= kMaxQueued && event == "run") {
        const auto sample = std::find_if(c->q.begin(), c->q.end(), [](const std::string& m) { return m.rfind("event: state\n", 0) == 0; });
        if (sample != c->q.end()) c->q.erase(sample);
      }
      if (c->q.size() < kMaxQueued) c->q.push_back(msg);
      c->cv.notify_one();
    }
  }

 private:
  std::size_t max_;
  std::mutex mu_;
  std::vector<std::shared_ptr<Client>> clients_;
};

/// An HTTP answer: status and JSON body.
struct Answer {
  int status = 200;
  std::string body;
};

class Dashboard {
 public:
  Dashboard(std::string server, std::string token, std::size_t max_streams)
      : hub(max_streams), server_(std::move(server)), token_(std::move(token)) {
    if (!server_.empty())
      stub_ = v1::CaptureService::NewStub(grpc::CreateChannel(server_, grpc::InsecureChannelCredentials()));
  }
  Hub hub;

  void on_state(const capture_v1_RunState& s) {
    std::string json;
    {
      std::lock_guard lk(mu_);
      RunView& r = view(s.run_id);
      if (s.spatial) {
        const double* m = s.reaction_moment;
        r.history.push_back({s.t, std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]), s.err_pos,
                             s.ee_position_spatial[0], s.ee_position_spatial[1], s.ee_position_spatial[2], m[0], m[1], m[2],
                             s.grasp_position[0], s.grasp_position[1], s.grasp_position[2]});
      } else {
        r.history.push_back({s.t, s.reaction[0], s.err_pos, s.ee_position[0], s.ee_position[1], 0, 0, 0, 0,
                             s.target_position[0], s.target_position[1], 0});
      }
      if (r.history.size() > kHistory) r.history.pop_front();
      dashboard::Sample m;
      m.id = s.run_id;
      m.phase = phase_name(s.phase);
      m.t_s = s.t;
      m.base = {s.base_pose[0], s.base_pose[1], s.base_pose[2]};
      m.q_rad.assign(s.q._buffer, s.q._buffer + s.q._length);
      m.ee_m = {s.ee_position[0], s.ee_position[1]};
      m.target_m = {s.target_position[0], s.target_position[1]};
      m.reaction_torque_Nm = s.reaction[0];
      m.err_pos_m = s.err_pos;
      m.err_vel_mps = s.err_vel;
      m.reaction_torque_peak_Nm = s.reaction_torque_peak;
      if (s.spatial) {
        m.spatial = true;
        m.q_rad.assign(s.q_spatial._buffer, s.q_spatial._buffer + s.q_spatial._length);
        const auto from = [](auto& dst, const double* src) { std::copy(src, src + dst.size(), dst.begin()); };
        from(m.ee3_m, s.ee_position_spatial);
        from(m.grasp_m, s.grasp_position);
        from(m.reaction_moment_Nm, s.reaction_moment);
        from(m.reaction_force_N, s.reaction_force);
        from(m.base_position_m, s.base_position);
        from(m.base_quat, s.base_quat);
        m.err_rot_rad = s.err_rot;
        m.frames = r.frames;
        m.parent = r.parent;
        m.frames_t_s = r.frames_t;
      }
      r.last_json = sample_json(m);
      json = r.last_json;
      if (s.t - r.last_push_t < 0.04 && s.phase != capture_v1_CAPTURED) return;  // pages get <= 25 Hz per run
      r.last_push_t = s.t;
    }
    hub.send("state", json);
  }

  /// RunFrames: kept per run and sent with the run's next sample (they come at the same rate).
  void on_frames(const capture_v1_RunFrames& f) {
    std::lock_guard lk(mu_);
    RunView& r = view(f.run_id);
    r.frames.resize(7 * static_cast<std::size_t>(f.bodies._length));
    for (std::uint32_t b = 0; b < f.bodies._length; ++b) {
      const auto& p = f.bodies._buffer[b];
      for (int k = 0; k < 3; ++k) r.frames[7 * b + k] = p.position[k];
      for (int k = 0; k < 4; ++k) r.frames[7 * b + 3 + k] = p.quat[k];
    }
    r.parent.assign(f.parent._buffer, f.parent._buffer + f.parent._length);
    r.frames_t = f.t;
  }

  void on_event(const capture_v1_RunEvent& e) {
    std::string json;
    {
      std::lock_guard lk(mu_);
      RunView& r = view(e.run_id);
      r.sum.state = state_name(e.state);
      r.ended = e.state == capture_v1_DONE || e.state == capture_v1_FAILED || e.state == capture_v1_CANCELLED;
      r.sum.captured = e.captured;
      r.sum.capture_time_s = e.capture_time;
      r.sum.max_abs_reaction_torque_Nm = e.max_abs_reaction_torque;
      r.sum.base_attitude_drift_rad = e.base_attitude_drift;
      r.sum.failure = e.failure;
      r.sum.held = e.held;
      r.sum.capture_lost_time_s = e.capture_lost_time;
      r.update_json = update_json(r.sum, e.kind);
      json = r.update_json;
    }
    hub.send("run", json);
  }

  std::string runs_json() {
    std::lock_guard lk(mu_);
    std::string o = "[";
    bool first = true;
    for (auto& [id, r] : runs_) {
      o += (first ? "" : ",") + (r.update_json.empty() ? update_json(r.sum, "") : r.update_json);
      first = false;
    }
    return o + "]";
  }

  /// Runs heard over DDS carry no scenario name: fill it from GetRun (at most
  /// kNamesPerRound per call, each run retried no more than every kGeometryRetry),
  /// and tell the pages. Called from its own thread, never from the DDS one.
  void fill_names() {
    constexpr std::size_t kNamesPerRound = 8;
    if (!stub_) return;
    std::vector<std::string> ids;
    {
      std::lock_guard lk(mu_);
      for (auto& [id, r] : runs_)
        if (r.sum.scenario.empty() && Clock::now() - r.name_tried > kGeometryRetry && ids.size() < kNamesPerRound) {
          r.name_tried = Clock::now();  // its own clock: a page's lookup (run_json) is never held back by it
          ids.push_back(id);
        }
    }
    for (const auto& id : ids) {
      std::string geometry, scenario;
      if (fetch_geometry(id, geometry, scenario) != grpc::StatusCode::OK) continue;
      std::string json;
      {
        std::lock_guard lk(mu_);
        auto it = runs_.find(id);
        if (it == runs_.end()) continue;
        RunView& r = it->second;
        if (!geometry.empty()) r.geometry = geometry;
        r.sum.scenario = scenario;
        r.update_json = update_json(r.sum, "");
        json = r.update_json;
      }
      hub.send("run", json);
    }
  }

  /// A finished run whole: its trajectory.csv from GetRunResult, thinned and with
  /// the link frames of a spatial run (forward kinematics of its URDF), cached.
  /// /api/sweeps: capture-server's sweeps (ListSweeps, newest first, at most 100), for the map list.
  Answer sweeps_json() {
    if (!stub_) return {404, "{\"error\":\"no capture-server (--server) to list sweeps from\"}"};
    {
      std::lock_guard lk(mu_);
      if (!take_lookup()) return {429, "{\"error\":\"too many lookups; retry later\"}"};
    }
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
    v1::ListSweepsRequest req;
    req.set_page_size(100);
    v1::ListSweepsResponse resp;
    const grpc::Status st = stub_->ListSweeps(&ctx, req, &resp);
    if (!st.ok()) return {502, "{\"error\":" + json_string("ListSweeps: " + st.error_message()) + "}"};
    std::string j = "[";
    for (int i = 0; i < resp.sweeps_size(); ++i) {
      const v1::SweepRun& r = resp.sweeps(i);
      const std::string id = r.name().rfind("sweeps/", 0) == 0 ? r.name().substr(7) : r.name();
      j += std::string(i ? "," : "") + "{\"id\":" + json_string(id) + ",\"scenario\":" + json_string(r.sweep_name()) +
           ",\"state\":" + json_string(v1::Run::State_Name(r.state())) + ",\"points\":" + std::to_string(r.points()) +
           ",\"samples\":" + std::to_string(r.samples()) + ",\"progress\":" + json_number(r.progress()) + "}";
    }
    return {200, j + "]"};
  }

  /// /api/sweeps/<id>/map: a finished map campaign's cells (GetSweep, then ListRuns of its samples).
  Answer map_json(const std::string& id) {
    if (!stub_) return {404, "{\"error\":\"no capture-server (--server) to fetch the map from\"}"};
    {
      std::lock_guard lk(mu_);
      for (const auto& [cid, json] : map_cache_)
        if (cid == id) return {200, json};
      if (!take_lookup()) return {429, "{\"error\":\"too many lookups; retry later\"}"};
    }
    const auto ctx_for = [&](grpc::ClientContext& ctx) {
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
      if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
    };
    const std::string name = "sweeps/" + id;
    v1::SweepRun sr;
    {
      grpc::ClientContext ctx;
      ctx_for(ctx);
      v1::GetSweepRequest req;
      req.set_name(name);
      const grpc::Status st = stub_->GetSweep(&ctx, req, &sr);
      if (st.error_code() == grpc::StatusCode::NOT_FOUND) return {404, "{\"error\":\"unknown sweep\"}"};
      if (!st.ok()) return {502, "{\"error\":" + json_string("GetSweep: " + st.error_message()) + "}"};
    }
    if (!sr.sweep().has_map()) return {404, "{\"error\":\"not a map campaign (the sweep has no map)\"}"};
    if (sr.state() != v1::Run::DONE && sr.state() != v1::Run::CANCELLED)
      return {409, "{\"error\":\"the map campaign has not finished\",\"progress\":" + json_number(sr.progress()) + "}"};
    // The map again from the stored sweep's base and map, as SubmitSweep expanded it.
    v1::Sweep design;
    *design.mutable_base() = sr.sweep().base();
    *design.mutable_map() = sr.sweep().map();
    v1::Sweep expanded;
    map::Map m;
    std::vector<std::string> errors;
    if (!map::map_sweep(design, expanded, errors, &m))
      return {502, "{\"error\":" + json_string("the stored map does not expand: " + (errors.empty() ? "" : errors[0])) + "}"};
    const long n = static_cast<long>(m.xs.size() * m.ys.size());
    const int ns = static_cast<int>(m.solvers.size());
    std::vector<v1::RunSummary> summaries(static_cast<std::size_t>(n * ns));
    std::vector<bool> have(summaries.size(), false);
    v1::ListRunsRequest req;
    req.set_sweep(name);
    req.set_page_size(1000);
    do {
      grpc::ClientContext ctx;
      ctx_for(ctx);
      v1::ListRunsResponse resp;
      const grpc::Status st = stub_->ListRuns(&ctx, req, &resp);
      if (!st.ok()) return {502, "{\"error\":" + json_string("ListRuns: " + st.error_message()) + "}"};
      for (const v1::Run& r : resp.runs()) {
        const long k = r.sweep_point();
        const int j = r.sweep_solver();
        if (k < 0 || k >= n || j < 0 || j >= ns || !r.has_summary() || r.summary().outcome().empty()) continue;
        summaries[static_cast<std::size_t>(k * ns + j)] = r.summary();
        have[static_cast<std::size_t>(k * ns + j)] = true;
      }
      req.set_page_token(resp.next_page_token());
    } while (!req.page_token().empty());
    std::vector<map::Cell> cells;
    long missing = 0;
    for (long k = 0; k < n; ++k)
      for (int j = 0; j < ns; ++j) {
        const std::size_t i = static_cast<std::size_t>(k * ns + j);
        missing += !have[i];
        cells.push_back(map::cell(m, expanded.base(), k, j, have[i] ? &summaries[i] : nullptr));
      }
    std::string json = map_view_json(name, v1::Run::State_Name(sr.state()), m, cells, missing);
    std::lock_guard lk(mu_);
    map_cache_.emplace_front(id, json);
    if (map_cache_.size() > kTrajectoryCache) map_cache_.pop_back();
    return {200, json};
  }

  Answer trajectory(const std::string& id) {
    std::string urdf;
    {
      std::lock_guard lk(mu_);
      auto it = runs_.find(id);
      if (it == runs_.end()) return {404, "{\"error\":\"unknown run\"}"};
      for (const auto& [cid, json] : traj_cache_)
        if (cid == id) return {200, json};
      if (!it->second.ended) return {409, "{\"error\":\"the run has not ended\"}"};
      if (!stub_) return {404, "{\"error\":\"no capture-server (--server) to fetch the trajectory from\"}"};
      if (!take_lookup()) return {429, "{\"error\":\"too many lookups; retry later\"}"};
      urdf = it->second.urdf;
    }
    if (urdf.empty()) {  // a spatial run's robot (a planar run has none)
      std::string geometry, scenario;
      fetch_geometry(id, geometry, scenario, &urdf);
    }
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
    v1::GetRunResultRequest req;
    req.set_name("runs/" + id);
    auto reader = stub_->GetRunResult(&ctx, req);
    std::string csv;
    v1::GetRunResultResponse msg;
    bool too_big = false;
    while (reader->Read(&msg)) {
      if (msg.has_csv()) {
        if (csv.size() + msg.csv().size() > kMaxTrajectoryBytes) {
          too_big = true;
          ctx.TryCancel();
          break;
        }
        csv += msg.csv();
      }
    }
    const grpc::Status st = reader->Finish();
    if (too_big) return {502, "{\"error\":\"the trajectory is over 256 MiB\"}"};
    if (st.error_code() == grpc::StatusCode::NOT_FOUND) return {404, "{\"error\":\"capture-server has no result for the run\"}"};
    if (!st.ok()) return {502, "{\"error\":" + json_string("GetRunResult: " + st.error_message()) + "}"};
    return {200, store_trajectory(id, csv, urdf)};
  }

  /// --replay: a finished run from capture-sim's output folder, served as if capture-server had it.
  bool add_replay(const std::string& dir, std::string& error) {
    v1::Scenario sc;
    std::string csv, sum_text;
    v1::RunSummary summary;
    if (!io::load_scenario_file(dir + "/scenario.json", sc, error)) return false;
    if (!io::read_file(dir + "/trajectory.csv", csv, error, io::kMaxResultFileBytes)) return false;
    if (!io::read_file(dir + "/summary.json", sum_text, error) || !io::parse_summary_json(sum_text, summary, error))
      return false;
    std::string id = "0";
    {  // a stable id from the folder name: hex of its bytes (the API takes [0-9a-f]{1,64})
      static const char* hex = "0123456789abcdef";
      std::string name = dir.substr(dir.find_last_of('/') + 1);
      id.clear();
      for (unsigned char c : name.substr(0, 32)) id += hex[c >> 4], id += hex[c & 15];
      if (id.empty()) id = "0";
    }
    std::string geometry, urdf;
    if (io::is_spatial(sc)) {
      urdf = sc.robot().urdf();
      spatial::SpatialModel m;
      std::vector<io::FieldError> errs;
      if (!io::load_robot(sc.robot(), m, errs)) {
        error = dir + "/scenario.json: " + (errs.empty() ? "robot.urdf: not loadable" : errs[0].to_string());
        return false;
      }
      geometry = spatial_geometry_json(m);
    } else {
      geometry = planar_geometry(sc);
    }
    std::string json;
    {
      std::lock_guard lk(mu_);
      RunView& r = view(id);
      r.sum.scenario = sc.name();
      r.sum.state = "DONE";
      r.ended = true;
      r.sum.captured = summary.captured();
      r.sum.capture_time_s = summary.capture_time();
      r.sum.max_abs_reaction_torque_Nm = summary.max_abs_reaction_torque();
      r.sum.base_attitude_drift_rad = summary.base_attitude_drift();
      r.sum.failure = summary.failure();
      r.sum.held = summary.held();
      r.sum.capture_lost_time_s = summary.capture_lost_time();
      r.geometry = geometry;
      r.urdf = urdf;
      r.update_json = update_json(r.sum, "replay");
    }
    json = store_trajectory(id, csv, urdf);
    if (json.rfind("{\"error\"", 0) == 0) {
      error = dir + "/trajectory.csv: " + json;
      return false;
    }
    replay_ids_.insert(id);
    return true;
  }

  std::size_t table_size() {
    std::lock_guard lk(mu_);
    return runs_.size();
  }

  /// One run: its latest update, its last sample, the history and the arm geometry.
  /// A run this dashboard has not seen enters the table only if the server knows it.
  Answer run_json(const std::string& id) {
    bool known, fetch = false;
    {
      std::lock_guard lk(mu_);
      auto it = runs_.find(id);
      known = it != runs_.end();
      if (known) {
        RunView& r = it->second;
        fetch = r.geometry.empty() && stub_ && Clock::now() - r.geometry_tried > kGeometryRetry && take_lookup();
        if (fetch) r.geometry_tried = Clock::now();
      } else {
        if (!stub_) return {404, "{\"error\":\"unknown run\"}"};
        if (negative(id)) return {404, "{\"error\":\"unknown run\"}"};
        if (!take_lookup()) return {429, "{\"error\":\"too many lookups of unknown runs; retry later\"}"};
        fetch = true;
      }
    }
    std::string geometry, scenario;
    grpc::StatusCode code = grpc::StatusCode::OK;
    if (fetch) code = fetch_geometry(id, geometry, scenario);
    std::lock_guard lk(mu_);
    if (runs_.find(id) == runs_.end()) {
      if (code == grpc::StatusCode::NOT_FOUND) {
        remember_negative(id);
        return {404, "{\"error\":\"unknown run\"}"};
      }
      if (code != grpc::StatusCode::OK) return {502, "{\"error\":\"capture-server did not answer\"}"};
    }
    RunView& r = view(id);
    if (!geometry.empty()) r.geometry = geometry;
    if (!scenario.empty() && r.sum.scenario != scenario) {
      r.sum.scenario = scenario;
      if (!r.update_json.empty()) r.update_json = update_json(r.sum, "");
    }
    return {200, dashboard::run_json(id, r.geometry, r.update_json, r.last_json, r.history)};
  }

 private:
  /// The run's entry, created if new; past kMaxRuns the oldest ended run goes (else the oldest).
  RunView& view(const std::string& id) {
    auto [it, inserted] = runs_.try_emplace(id);
    if (inserted) {
      it->second.sum.id = id;
      it->second.sum.seq = ++seq_;
      if (runs_.size() > kMaxRuns) evict_one(id);
    }
    return it->second;
  }
  void evict_one(const std::string& keep) {
    auto victim = runs_.end();
    for (auto i = runs_.begin(); i != runs_.end(); ++i) {
      if (i->first == keep) continue;
      const bool better = victim == runs_.end() || (i->second.ended && !victim->second.ended) ||
                          (i->second.ended == victim->second.ended && i->second.sum.seq < victim->second.sum.seq);
      if (better) victim = i;
    }
    if (victim != runs_.end()) runs_.erase(victim);
  }
  /// Token bucket for GetRun calls made on behalf of pages.
  bool take_lookup() {
    const auto now = Clock::now();
    bucket_ = std::min(kLookupBurst, bucket_ + kLookupsPerSecond * std::chrono::duration<double>(now - bucket_at_).count());
    bucket_at_ = now;
    if (bucket_ < 1) return false;
    bucket_ -= 1;
    return true;
  }
  bool negative(const std::string& id) {
    auto it = negative_.find(id);
    return it != negative_.end() && Clock::now() - it->second < kNegativeTtl;
  }
  void remember_negative(const std::string& id) {
    if (negative_.insert_or_assign(id, Clock::now()).second) negative_order_.push_back(id);
    while (negative_order_.size() > kNegativeMax) {
      negative_.erase(negative_order_.front());
      negative_order_.pop_front();
    }
  }
  static std::string planar_geometry(const v1::Scenario& sc) {
    const auto& rb = sc.robot();
    std::vector<double> lengths;
    for (int i = 0; i < rb.links_size(); ++i) lengths.push_back(rb.links(i).length());
    return geometry_json(rb.base().mount().x(), rb.base().mount().y(), lengths);
  }

  /// The trajectory JSON (or an error JSON), kept in the cache unless it is an error.
  std::string store_trajectory(const std::string& id, const std::string& csv, const std::string& urdf) {
    std::unique_ptr<spatial::SpatialModel> model;
    if (!urdf.empty()) {
      model = std::make_unique<spatial::SpatialModel>();
      std::vector<urdf_io::UrdfError> errs;
      if (!urdf_io::load_urdf(urdf, *model, errs)) model.reset();  // drawn without link frames
    }
    std::string error;
    std::string json = trajectory_json(id, csv, model.get(), error);
    if (json.empty()) return "{\"error\":" + json_string(error) + "}";
    std::lock_guard lk(mu_);
    for (auto it = traj_cache_.begin(); it != traj_cache_.end(); ++it)
      if (it->first == id) {
        traj_cache_.erase(it);
        break;
      }
    traj_cache_.emplace_front(id, json);
    // Replayed runs stay; past kTrajectoryCache the oldest fetched one goes.
    std::size_t fetched = 0;
    for (auto it = traj_cache_.begin(); it != traj_cache_.end();) {
      if (!replay_ids_.count(it->first) && ++fetched > kTrajectoryCache) it = traj_cache_.erase(it);
      else ++it;
    }
    return json;
  }

  grpc::StatusCode fetch_geometry(const std::string& id, std::string& geometry, std::string& scenario,
                                  std::string* urdf = nullptr) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
    v1::GetRunRequest req;
    req.set_name("runs/" + id);
    v1::Run run;
    const grpc::Status st = stub_->GetRun(&ctx, req, &run);
    if (!st.ok()) return st.error_code();
    scenario = run.scenario_name();
    if (io::is_spatial(run.scenario())) {
      spatial::SpatialModel m;
      std::vector<io::FieldError> errs;
      if (!io::load_robot(run.scenario().robot(), m, errs)) return grpc::StatusCode::OK;  // name only
      geometry = spatial_geometry_json(m);
      if (urdf) *urdf = run.scenario().robot().urdf();
      std::lock_guard lk(mu_);
      if (auto it = runs_.find(id); it != runs_.end()) it->second.urdf = run.scenario().robot().urdf();
    } else {
      geometry = planar_geometry(run.scenario());
    }
    return grpc::StatusCode::OK;
  }

  std::string server_, token_;
  std::unique_ptr<v1::CaptureService::Stub> stub_;
  std::deque<std::pair<std::string, std::string>> map_cache_;  ///< finished maps' JSON, most recent first
  std::mutex mu_;
  std::map<std::string, RunView> runs_;
  long seq_ = 0;
  double bucket_ = kLookupBurst;
  Clock::time_point bucket_at_ = Clock::now();
  std::map<std::string, Clock::time_point> negative_;
  std::deque<std::string> negative_order_;
  std::deque<std::pair<std::string, std::string>> traj_cache_;  ///< (id, trajectory JSON)
  std::set<std::string> replay_ids_;                           ///< --replay runs (set before serving)
};

constexpr const char* kSessionCookie = "capture_session";

/// Browser sessions: `?token=` once gives a random session id, and the cookie carries only
/// that id, never the bearer token. Cookies are not separated by port, so a cookie holding
/// the token would reach any other local service on 127.0.0.1 the browser visits, and the
/// token also works on capture-server. The id means something to this process only.
class Sessions {
 public:
  static constexpr std::size_t kMax = 1024;  ///< sessions kept; past it the oldest is forgotten
  static constexpr std::chrono::hours kLifetime{12};

  std::string open(const auth::Identity& who) {
    unsigned char raw[32];
    std::random_device rd;  // /dev/urandom on glibc
    for (std::size_t i = 0; i < sizeof raw; i += 4) {
      const unsigned v = rd();
      std::memcpy(raw + i, &v, 4);
    }
    static const char* hex = "0123456789abcdef";
    std::string id;
    for (unsigned char c : raw) id += hex[c >> 4], id += hex[c & 15];
    std::lock_guard lk(mu_);
    if (order_.size() >= kMax) {
      by_id_.erase(order_.front());
      order_.pop_front();
    }
    by_id_[id] = {who, std::chrono::steady_clock::now() + kLifetime};
    order_.push_back(id);
    return id;
  }
  bool check(const std::string& id, auth::Identity& who) {
    std::lock_guard lk(mu_);
    const auto it = by_id_.find(id);
    if (it == by_id_.end() || std::chrono::steady_clock::now() > it->second.second) return false;
    who = it->second.first;
    return true;
  }

 private:
  std::mutex mu_;
  std::map<std::string, std::pair<auth::Identity, std::chrono::steady_clock::time_point>> by_id_;
  std::deque<std::string> order_;
};

/// The value of cookie `name` in a Cookie header ("" if absent).
std::string cookie_value(const std::string& header, const std::string& name) {
  std::size_t pos = 0;
  while (pos < header.size()) {
    std::size_t end = header.find(';', pos);
    if (end == std::string::npos) end = header.size();
    std::string part = header.substr(pos, end - pos);
    pos = end + 1;
    const auto b = part.find_first_not_of(' ');
    if (b == std::string::npos) continue;
    part = part.substr(b);
    if (part.compare(0, name.size() + 1, name + "=") == 0) return part.substr(name.size() + 1);
  }
  return "";
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::atomic<bool> g_stop{false};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capture-dashboard: a live web view of capture runs, fed by DDS"};
  std::string listen = "127.0.0.1:8080", dds_config, server = "127.0.0.1:50051", port_file;
  int domain = 0;
  app.add_option("--listen", listen, "HTTP address, host:port or [v6]:port (loopback by default; port 0 picks one)")
      ->capture_default_str();
  app.add_option("--dds-domain", domain, "DDS domain of the server")->check(CLI::Range(0, 230))->capture_default_str();
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML config (default: loopback only)");
  app.add_option("--server", server, "capture-server, for run geometry and names ('' to skip)")->capture_default_str();
  app.add_option("--port-file", port_file, "write the bound host:port here once serving");
  std::string tokens_file, token;
  app.add_option("--tokens", tokens_file, "tokens file (as capture-server's): pages need a viewer token or better");
  app.add_option("--server-token", token, "bearer token for GetRun on capture-server (env CAPTURE_TOKEN)");
  HttpLimits limits;
  std::size_t max_streams = 32;
  app.add_option("--max-connections", limits.connections, "HTTP connections served at once; past it 503")
      ->check(CLI::Range(4, 4096))->capture_default_str();
  app.add_option("--max-streams", max_streams, "live pages (/events) at once; past it 503 (at most half the connections)")
      ->check(CLI::Range(1, 2048))->capture_default_str();
  double head_timeout_s = 5;
  app.add_option("--head-timeout", head_timeout_s, "[s] a request's line and headers must arrive within this")
      ->check(CLI::Range(0.1, 60.0))->capture_default_str();
  std::vector<std::string> replay;
  app.add_option("--replay", replay, "capture-sim output folder(s) (scenario.json, trajectory.csv, summary.json) "
                 "shown as finished runs, without capture-server");
  CLI11_PARSE(app, argc, argv);
  limits.head_timeout = std::chrono::milliseconds(static_cast<long>(head_timeout_s * 1000));
  if (max_streams > limits.connections / 2) {
    std::fprintf(stderr, "capture-dashboard: --max-streams %zu must be at most half of --max-connections %zu "
                 "(the rest serve the page, the API and /healthz)\n", max_streams, limits.connections);
    return 2;
  }
  if (token.empty())
    if (const char* env = std::getenv("CAPTURE_TOKEN")) token = env;
  net::Address addr;
  std::string err;
  if (!net::parse_address(listen, "--listen", addr, err)) {
    std::fprintf(stderr, "capture-dashboard: %s\n", err.c_str());
    return 2;
  }
  std::unique_ptr<auth::Tokens> tokens = std::make_unique<auth::Tokens>();
  if (!tokens_file.empty() && !(tokens = auth::Tokens::load(tokens_file, err))) {
    std::fprintf(stderr, "capture-dashboard: %s\n", err.c_str());
    return 1;
  }
  if (!addr.loopback && !tokens->enabled()) {
    std::fprintf(stderr, "capture-dashboard: %s is not loopback: give --tokens (viewer role or better)\n", listen.c_str());
    return 2;
  }

  // Its GetRun channel has no TLS: a bearer token may only travel to a server on loopback.
  if (!token.empty() && !server.empty()) {
    net::Address sa;
    std::string why;
    if (!net::parse_address(server, "--server", sa, why) || !sa.loopback) {
      std::fprintf(stderr,
                   "capture-dashboard: --server-token (or CAPTURE_TOKEN) needs a loopback --server host:port: the "
                   "dashboard's GetRun channel is plaintext and would send the token over the network (got '%s')\n",
                   server.c_str());
      return 2;
    }
  }

  std::string cfg;
  if (!dds_config.empty() && (cfg = dds::read_config(dds_config, err)).empty()) {
    std::fprintf(stderr, "capture-dashboard: %s\n", err.c_str());
    return 1;
  }
  auto p = dds::Participant::create(domain, cfg, err);
  if (!p) {
    std::fprintf(stderr, "capture-dashboard: DDS: %s\n", err.c_str());
    return 1;
  }
  Dashboard dash(server, token, max_streams);
  for (const auto& dir : replay)
    if (!dash.add_replay(dir, err)) {
      std::fprintf(stderr, "capture-dashboard: --replay %s\n", err.c_str());
      return 1;
    }
  const dds_entity_t states = p->make_state_reader({}, 64);
  const dds_entity_t events = p->make_event_reader();
  const dds_entity_t frames = p->make_frames_reader({}, 16);
  std::thread dds_thread([&] {
    void* buf[64];
    dds_sample_info_t info[64];
    while (!g_stop) {
      for (auto& b : buf) b = nullptr;
      int n = dds_take(events, buf, info, 64, 64);
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data) dash.on_event(*static_cast<const capture_v1_RunEvent*>(buf[i]));
      if (n > 0) dds_return_loan(events, buf, n);
      for (auto& b : buf) b = nullptr;  // frames before states: a sample goes with the frames of its instant
      n = dds_take(frames, buf, info, 64, 64);
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data) dash.on_frames(*static_cast<const capture_v1_RunFrames*>(buf[i]));
      if (n > 0) dds_return_loan(frames, buf, n);
      for (auto& b : buf) b = nullptr;
      n = dds_take(states, buf, info, 64, 64);
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data) dash.on_state(*static_cast<const capture_v1_RunState*>(buf[i]));
      if (n > 0) dds_return_loan(states, buf, n);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });

  std::thread names_thread([&] {
    while (!g_stop) {
      dash.fill_names();
      for (int i = 0; i < 10 && !g_stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });

  GuardedServer http(limits);
  // Every answer: no inline script, no plugins, no framing, no type sniffing, no referrer
  // (a ?token= must not leak). Strings from runs are text on the page (app.js uses textContent).
  http.set_security_headers({{"Content-Security-Policy",
                              "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self'; "
                              "object-src 'none'; base-uri 'none'; frame-ancestors 'none'; form-action 'none'"},
                             {"X-Content-Type-Options", "nosniff"},
                             {"X-Frame-Options", "DENY"},
                             {"Referrer-Policy", "no-referrer"},
                             {"Cache-Control", "no-store"}});
  // The Host header must name this dashboard (DNS rebinding: another site's name resolving
  // to this address gets 421). A wildcard listen address cannot know its names: there
  // tokens are required, and the token cookie is never sent to another site's name.
  std::set<std::string> hosts;
  Sessions sessions;
  // With tokens, every request but /healthz needs one of at least the viewer role:
  // `Authorization: Bearer TOKEN`, the cookie set from `?token=TOKEN`, or `?token=TOKEN`.
  http.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    if (req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
    if (!hosts.empty() && !hosts.count(lower(req.get_header_value("Host")))) {
      res.status = 421;
      res.set_content("this dashboard is not served under that Host name\n", "text/plain");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!tokens->enabled()) return httplib::Server::HandlerResponse::Unhandled;
    auth::Identity who;
    const std::string query = req.get_param_value("token");
    if (!query.empty() && tokens->check(query, who)) {  // every role may view
      res.set_header("Set-Cookie", std::string(kSessionCookie) + "=" + sessions.open(who) +
                                       "; HttpOnly; SameSite=Strict; Path=/");
      return httplib::Server::HandlerResponse::Unhandled;
    }
    const std::string h = req.get_header_value("Authorization");
    if (h.rfind("Bearer ", 0) == 0 && tokens->check(h.substr(7), who)) return httplib::Server::HandlerResponse::Unhandled;
    const std::string c = cookie_value(req.get_header_value("Cookie"), kSessionCookie);
    if (!c.empty() && sessions.check(c, who)) return httplib::Server::HandlerResponse::Unhandled;
    res.status = 401;
    res.set_content("a viewer token is required: ?token=... (sets a cookie) or Authorization: Bearer ...\n", "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  http.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(dashboard::kIndexHtml, "text/html"); });
  http.Get("/app.js", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard::kAppJs, "application/javascript");
  });
  // Big answers go uncompressed: cpp-httplib compresses only the exact types "application/javascript"
  // and "application/json", and brotli on 850 kB of three.js costs seconds of CPU per page (measured
  // 3.7 s on a loaded 2-core machine); with a charset parameter the bytes go as they are.
  http.Get("/three.min.js", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard::kThreeJs, "application/javascript; charset=utf-8");
  });
  http.Get("/OrbitControls.js", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard::kOrbitControlsJs, "application/javascript");
  });
  // An Answer as the response: its status and body.
  const auto send = [](httplib::Response& res, const Answer& a, const char* type) {
    res.status = a.status;
    res.set_content(a.body, type);
  };
  http.Get("/api/runs", [&](const httplib::Request&, httplib::Response& res) { res.set_content(dash.runs_json(), "application/json"); });
  http.Get(R"(/api/runs/([0-9a-f]{1,64}))", [&](const httplib::Request& req, httplib::Response& res) {
    send(res, dash.run_json(req.matches[1]), "application/json");
  });
  http.Get(R"(/api/runs/([0-9a-f]{1,64})/trajectory)", [&](const httplib::Request& req, httplib::Response& res) {
    send(res, dash.trajectory(req.matches[1]), "application/json; charset=utf-8");  // uncompressed, see /three.min.js
  });
  http.Get("/api/sweeps", [&](const httplib::Request&, httplib::Response& res) {
    send(res, dash.sweeps_json(), "application/json");
  });
  http.Get(R"(/api/sweeps/([0-9a-f]{1,64})/map)", [&](const httplib::Request& req, httplib::Response& res) {
    send(res, dash.map_json(req.matches[1]), "application/json; charset=utf-8");  // uncompressed, see /three.min.js
  });
  http.Get("/healthz", [](const httplib::Request&, httplib::Response& res) { res.set_content("ok\n", "text/plain"); });
  http.Get("/events", [&](const httplib::Request&, httplib::Response& res) {
    auto client = dash.hub.join();
    if (!client) {
      res.status = 503;
      res.set_header("Retry-After", "5");
      res.set_content("too many live pages (--max-streams)\n", "text/plain");
      return;
    }
    res.set_chunked_content_provider(
        "text/event-stream",
        [client, last_write = Clock::now()](std::size_t, httplib::DataSink& sink) mutable {
          std::deque<std::string> batch;
          {  // short waits: a stopping dashboard ends its streams within a second
            std::unique_lock lk(client->mu);
            client->cv.wait_for(lk, std::chrono::seconds(1), [&] { return !client->q.empty() || g_stop; });
            batch.swap(client->q);
          }
          if (g_stop) return false;
          if (batch.empty() && Clock::now() - last_write < std::chrono::seconds(5)) return true;
          last_write = Clock::now();
          if (batch.empty()) batch.push_back(": keepalive\n\n");
          for (const auto& m : batch)
            if (!sink.write(m.data(), m.size())) return false;
          return true;
        },
        [&dash, client](bool) { dash.hub.leave(client); });
  });
  const int port = http.bind(addr.host, addr.port);
  if (port <= 0) {
    std::fprintf(stderr, "capture-dashboard: cannot listen on %s\n", listen.c_str());
    g_stop = true;
    dds_thread.join();
    names_thread.join();
    return 1;
  }
  if (!addr.wildcard) {
    hosts.insert(lower(addr.str(port)));
    if (addr.loopback)
      for (const char* h : {"localhost", "127.0.0.1", "[::1]"}) hosts.insert(std::string(h) + ":" + std::to_string(port));
  }
  const std::string bound = addr.str(port);
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << bound << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  std::fprintf(stderr, "capture-dashboard: http://%s/ (DDS domain %d; %zu connections, %zu live pages)\n", bound.c_str(),
               domain, limits.connections, max_streams);
  static httplib::Server* g_http = &http;
  std::signal(SIGTERM, [](int) { g_stop = true; g_http->stop(); });
  std::signal(SIGINT, [](int) { g_stop = true; g_http->stop(); });
  std::signal(SIGPIPE, SIG_IGN);
  http.listen_after_bind();
  g_stop = true;
  dds_thread.join();
  names_thread.join();
  return 0;
}
