// The sweep calls: SubmitSweep, GetSweep, ListSweeps, CancelSweep, WatchSweep (server/sweeps/sweeps.h).
#include "server/sweeps/sweeps.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "client/map.h"
#include "scenario/scenario_io.h"
#include "scenario/sweep.h"
#include "server/convert.h"
#include "server/log.h"

namespace capture::server {

namespace {

/// At most this many problems are listed in one refusal (each names its point).
constexpr int kMaxListedErrors = 10;

std::string join_errors(const std::vector<std::string>& errors, std::size_t total) {
  std::string msg;
  for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + errors[i];
  if (total > errors.size()) msg += "; and " + std::to_string(total - errors.size()) + " more";
  return msg;
}

}  // namespace

grpc::Status Sweeps::submit(const v1::Sweep& in, const std::string& request_id, const std::string& owner,
                            v1::SweepRun* out) {
  if (auto refused = admission_.refuse_request(request_id)) return *refused;
  // The server reads no files: paths are the client's to resolve (capturectl inlines them).
  if (!in.base_file().empty())
    return {grpc::StatusCode::INVALID_ARGUMENT,
            "sweep is invalid: sweep.base_file: a path is resolved by the client; send the scenario in sweep.base"};
  if (in.base().robot().kind_case() == v1::Robot::kUrdfFile)
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: sweep.base.robot.urdf_file: a path is resolved by the "
                                                "client; send the URDF text in robot.urdf"};
  v1::Sweep sw = in;
  if (in.has_map()) {  // a map campaign: the GRID capture-sim map runs (client/map.h map_sweep)
    std::vector<std::string> errors;
    if (!map::map_sweep(in, sw, errors)) {
      if (errors.size() > kMaxListedErrors) {
        const std::size_t total = errors.size();
        errors.resize(kMaxListedErrors);
        return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: " + join_errors(errors, total)};
      }
      return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: " + join_errors(errors, errors.size())};
    }
  }
  if (const auto errors = io::prepare_sweep(sw, "", ""); !errors.empty()) {
    std::vector<std::string> listed;
    for (const auto& e : errors)
      if (listed.size() < kMaxListedErrors) listed.push_back("sweep." + e.to_string());
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: " + join_errors(listed, errors.size())};
  }
  std::string bytes;
  sw.SerializeToString(&bytes);
  auto same_request = [&](const SweepRecord& r, v1::SweepRun* o) -> grpc::Status {
    if (r.sweep != bytes)
      return {grpc::StatusCode::ALREADY_EXISTS, "request_id \"" + request_id +
                                                    "\" was already used with a different sweep (sweeps/" + r.id + ")"};
    *o = tracker_.proto(r, false);
    return grpc::Status::OK;
  };
  if (!request_id.empty())
    if (auto r = store_.find_sweep_by_request_id(owner, request_id)) return same_request(*r, out);

  const long points = io::sweep_size(sw);
  const int solvers = io::sweep_solver_count(sw);
  const std::int64_t samples = static_cast<std::int64_t>(points) * solvers;
  if (samples <= 0) return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: the sweep has no samples"};
  // Whole or not at all: the queue must take every sample (checked before the
  // points are expanded, and again when their places are taken). In replica
  // mode the bound is on the runs QUEUED in the shared store.
  auto queue_refusal = [&](const Backlog& b) -> std::optional<grpc::Status> {
    if (b.queued + samples <= opt_.max_queue) return std::nullopt;
    return grpc::Status{grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "the sweep has " + std::to_string(samples) + " samples (" + std::to_string(points) + " points x " +
                            std::to_string(solvers) + " solvers) and the run queue takes " +
                            std::to_string(std::max<std::int64_t>(0, opt_.max_queue - b.queued)) + " more (" +
                            std::to_string(b.queued) + " queued, limit " + std::to_string(opt_.max_queue) +
                            ", --max-queue): nothing was queued; retry later or raise --max-queue"};
  };
  if (auto refused = source_.hold(0, queue_refusal)) return *refused;

  // Every sample's scenario, validated as SubmitScenario validates one.
  SweepRecord rec;
  rec.id = admission_.new_id();
  rec.request_id = request_id;
  rec.owner = owner;
  rec.state = RunStateCode::kQueued;
  rec.sweep = bytes;
  rec.name = sw.base().name();
  rec.points = points;
  rec.samples = samples;
  rec.create_time_ns = now_ns();
  std::vector<RunRecord> runs;
  std::vector<std::shared_ptr<ActiveRun>> entries;  // their entries in the source of work, once stored
  runs.reserve(static_cast<std::size_t>(samples));
  std::vector<std::string> listed;
  std::size_t problems = 0;
  double est_total = 0.0;
  for (long k = 0; k < points; ++k)
    for (int j = 0; j < solvers; ++j) {
      const std::string where =
          "point " + std::to_string(k) + (solvers > 1 ? " (solver " + io::sweep_solver_label(sw, j) + ")" : "");
      auto problem = [&](const std::string& what) {
        if (listed.size() < kMaxListedErrors) listed.push_back(where + ": " + what);
        ++problems;
      };
      v1::Scenario sc;
      std::string err;
      if (!io::point_scenario(sw, k, j, sc, err)) {
        problem(err);
        continue;
      }
      if (const auto errors = io::validate(sc); !errors.empty()) {
        for (const auto& e : errors) problem("scenario." + e.to_string());
        continue;
      }
      const double b = io::estimated_run_bytes(sc);
      if (const std::string over = admission_.over_run_bytes(b); !over.empty()) {
        problem(over);
        continue;
      }
      if (problems > 0) continue;  // refused anyway: keep looking for problems only
      std::string scenario;
      sc.SerializeToString(&scenario);
      RunRecord r = admission_.new_record(sc, scenario, "", owner);
      r.create_time_ns = rec.create_time_ns;
      r.sweep_id = rec.id;
      r.sweep_point = k;
      r.sweep_solver = j;
      entries.push_back(make_active(r, sc, b));
      runs.push_back(std::move(r));
      est_total += b;
    }
  if (problems > 0)
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: " + join_errors(listed, problems)};

  const double free_bytes = store_.free_bytes();
  auto refuse = [&](const Backlog& b) -> std::optional<grpc::Status> {
    if (b.stopping) return grpc::Status{grpc::StatusCode::UNAVAILABLE, "the server is draining"};
    if (auto no = admission_.refuse_disk(free_bytes, est_total, b.reserved_bytes, "the sweep's samples",
                                         "nothing was stored"))
      return no;
    return queue_refusal(b);
  };
  if (auto refused = source_.hold(static_cast<int>(samples), refuse)) return *refused;
  std::string err;
  int code = 0;
  const bool stored = store_.insert_sweep(rec, runs, err, code);
  if (stored) {
    tracker_.track(rec, runs);  // before any sample can start
    // QUEUED before a worker can publish RUNNING: a reader's last event is never QUEUED for a running sample.
    for (const RunRecord& r : runs) fan_.publish(stored_update(r));
  }
  source_.release(static_cast<int>(samples), stored ? entries : std::vector<std::shared_ptr<ActiveRun>>{});
  if (!stored) {
    if (!request_id.empty())
      if (auto existing = store_.find_sweep_by_request_id(owner, request_id)) return same_request(*existing, out);
    return Admission::not_stored("sweep", code, err);
  }
  log_sweep(spdlog::level::info, rec.id,
            "QUEUED: " + std::to_string(samples) + " samples (" + std::to_string(points) + " points x " +
                std::to_string(solvers) + " solvers) of " + rec.name +
                (request_id.empty() ? "" : ", request_id " + request_id) + ", owner " + owner);
  *out = tracker_.proto(rec, false);
  return grpc::Status::OK;
}

grpc::Status Sweeps::owner(const std::string& name, std::string& owner) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  owner = r->owner;
  return grpc::Status::OK;
}

grpc::Status Sweeps::get(const std::string& name, v1::SweepRun* out, bool with_sweep) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  *out = tracker_.proto(*r, with_sweep);
  if (out->ByteSizeLong() > kMaxReplyBytes) {
    out->clear_sweep();
    log_sweep(spdlog::level::warn, id, "GetSweep: the stored sweep is left out of the reply (over the 4 MiB message limit)");
  }
  return grpc::Status::OK;
}

grpc::Status Sweeps::list(const v1::ListSweepsRequest& req, v1::ListSweepsResponse* out) {
  int size = 0;
  std::int64_t before = 0;
  if (grpc::Status st = parse_page(req.page_size(), req.page_token(), "ListSweeps", size, before); !st.ok()) return st;
  const std::string next = fill_page(
      store_.list_sweeps(before, size + 1), size, [&](const SweepRecord& r) { return tracker_.proto(r, false); },
      [&](v1::SweepRun&& s) { *out->add_sweeps() = std::move(s); });
  if (!next.empty()) out->set_next_page_token(next);
  return grpc::Status::OK;
}

grpc::Status Sweeps::cancel(const std::string& name, v1::SweepRun* out) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  if (is_terminal(r->state))
    return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended (" + to_string(r->state) + ")"};
  // Stored first: a restart cancels what this call does not reach.
  if (!r->cancel_requested && !store_.request_sweep_cancel(id)) {
    if (auto again = store_.get_sweep(id); again && is_terminal(again->state))
      return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended (" + to_string(again->state) + ")"};
    return {grpc::StatusCode::UNAVAILABLE, name + ": the cancellation could not be stored (" + store_.last_error() + ")"};
  }
  tracker_.cancel_requested(id);
  std::vector<std::string> cancelled;
  int running = 0;
  if (grpc::Status st = source_.cancel_samples(id, name, cancelled, running); !st.ok()) return st;
  log_sweep(spdlog::level::info, id,
            "cancel requested: " + std::to_string(cancelled.size()) + " queued samples cancelled, " +
                std::to_string(running) + " running told to stop");
  if (opt_.shared_store) {
    // Its samples run anywhere: the sweep's end comes from the store, checked
    // until it has ended (or a renewal period and 2 s have passed).
    tracker_.check(id);
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(std::lround((opt_.lease_seconds / 3.0 + 2.0) * 1000.0));
    for (;;) {
      auto now = store_.get_sweep(id);
      if (!now || is_terminal(now->state) || std::chrono::steady_clock::now() >= until) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      tracker_.check(id);
    }
  } else {
    // The running samples stop within a step; answer once the sweep has ended (or after 2 s).
    for (int i = 0; i < 400; ++i) {
      auto now = store_.get_sweep(id);
      if (!now || is_terminal(now->state)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return get(name, out, false);
}

grpc::Status Sweeps::watch(const std::string& name, std::shared_ptr<LiveSweep>& live,
                           std::optional<v1::SweepRun>& final_sweep) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  if ((live = tracker_.live(id))) return grpc::Status::OK;
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  if ((live = tracker_.live(id))) return grpc::Status::OK;  // stored a moment before it was tracked
  if (opt_.shared_store && !is_terminal(r->state)) {  // submitted on another replica: tracked from the store
    tracker_.check(id);
    if ((live = tracker_.live(id))) return grpc::Status::OK;
    if (!(r = store_.get_sweep(id))) return {grpc::StatusCode::UNAVAILABLE, "the store is unavailable; retry"};
  }
  final_sweep = tracker_.proto(*r, false);
  return grpc::Status::OK;
}

}  // namespace capture::server
