// Issue 19: campaigns on the server. A sweep is validated whole, stored with
// all its samples in one transaction, and its samples queued as ordinary runs
// (tagged with the sweep id, point and solver); when the last one ends, the
// statistics (io::sweep_statistics, what capture-sim sweep writes to
// statistics.json) are computed from the stored summaries and stored with
// the sweep. Everything a sweep needs survives a restart: the store holds
// the sweep, its samples and its cancellation; recover_sweeps() rebuilds the
// in-memory counts.
#include <google/protobuf/util/time_util.h>

#include <algorithm>
#include <set>
#include <unordered_map>

#include "scenario/statistics.h"
#include "scenario/sweep.h"
#include "server/log.h"
#include "server/stored_text.h"
#include "text/utf8.h"
#include "server/run_manager.h"

namespace capture::server {

using google::protobuf::util::TimeUtil;

bool parse_sweep_name(const std::string& name, std::string& id) {
  static const std::string prefix = "sweeps/";
  if (name.compare(0, prefix.size(), prefix) != 0 || name.size() == prefix.size() || name.size() > 64) return false;
  id = name.substr(prefix.size());
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
  return true;
}

/// A sweep that has not ended: its samples' states (kept in step with the
/// store by sweep_sample_changed), and its watchers' wake-up.
struct RunManager::SweepActive {
  std::string id;
  std::mutex mu;
  std::condition_variable cv;
  v1::SweepRun head;  ///< name, request_id, sweep_name, create_time, points, samples (mu)
  std::unordered_map<std::string, RunStateCode> state_of;  ///< run id -> its state (mu)
  std::array<std::int64_t, 6> count{};                     ///< samples by RunStateCode (mu)
  long version = 0;        ///< bumped on every change (mu)
  std::string last_run;    ///< the sample of the latest change (mu)
  bool finishing = false;  ///< its end is being computed (mu)
  bool ended = false;      ///< `final` is set (mu)
  v1::SweepRun final;      ///< the stored sweep at its end, without its Sweep (mu)

  /// Where it stands (mu held).
  v1::SweepRun snapshot() const {
    if (ended) return final;
    v1::SweepRun s = head;
    const std::int64_t ended_n = count[3] + count[4] + count[5];
    s.set_state(count[2] + ended_n > 0 ? v1::Run::RUNNING : v1::Run::QUEUED);
    s.set_queued(count[1]);
    s.set_running(count[2]);
    s.set_done(count[3]);
    s.set_failed(count[4]);
    s.set_cancelled(count[5]);
    s.set_progress(s.samples() > 0 ? static_cast<double>(ended_n) / static_cast<double>(s.samples()) : 1.0);
    return s;
  }
};

namespace {

grpc::Status bad_sweep_name(const std::string& name) {
  return {grpc::StatusCode::INVALID_ARGUMENT, "name: must be \"sweeps/{id}\", got \"" + std::string(text::utf8_prefix(name, 80)) + "\""};
}

/// At most this many problems are listed in one refusal (each names its point).
constexpr int kMaxListedErrors = 10;

std::string join_errors(const std::vector<std::string>& errors, std::size_t total) {
  std::string msg;
  for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + errors[i];
  if (total > errors.size()) msg += "; and " + std::to_string(total - errors.size()) + " more";
  return msg;
}

/// The run's summary for the statistics: as stored, or, for a run that ended
/// FAILED before it started (no summary), its failure as capture-sim would
/// report a failed run.
v1::RunSummary summary_for_statistics(const SweepSampleRecord& r) {
  v1::RunSummary s;
  if (!r.summary.empty() && parse_stored(r.summary, s)) return s;
  s.Clear();
  s.set_outcome("FAILED");
  s.set_failure(text::repair_utf8(r.failure));
  return s;
}

}  // namespace

std::shared_ptr<RunManager::SweepActive> RunManager::live_sweep(const std::string& id) {
  std::lock_guard lk(sweeps_mu_);
  auto it = sweeps_.find(id);
  return it == sweeps_.end() ? nullptr : it->second;
}

v1::SweepRun RunManager::sweep_proto(const SweepRecord& r, bool with_sweep) {
  v1::SweepRun o;
  if (auto live = live_sweep(r.id)) {
    std::lock_guard lk(live->mu);
    o = live->snapshot();
  } else {
    o.set_name("sweeps/" + r.id);
    o.set_request_id(r.request_id);
    o.set_sweep_name(r.name);
    o.set_points(r.points);
    o.set_samples(r.samples);
    if (r.create_time_ns) *o.mutable_create_time() = TimeUtil::NanosecondsToTimestamp(r.create_time_ns);
    const auto n = store_.sweep_counts(r.id);
    o.set_queued(n[1]);
    o.set_running(n[2]);
    o.set_done(n[3]);
    o.set_failed(n[4]);
    o.set_cancelled(n[5]);
    const std::int64_t ended = n[3] + n[4] + n[5];
    o.set_progress(r.samples > 0 ? static_cast<double>(ended) / static_cast<double>(r.samples) : 1.0);
    o.set_state(is_terminal(r.state) ? static_cast<v1::Run::State>(static_cast<int>(r.state))
                : n[2] + ended > 0   ? v1::Run::RUNNING
                                     : v1::Run::QUEUED);
  }
  o.set_cancel_requested(r.cancel_requested);
  if (is_terminal(r.state)) {
    o.set_state(static_cast<v1::Run::State>(static_cast<int>(r.state)));
    if (r.end_time_ns) *o.mutable_end_time() = TimeUtil::NanosecondsToTimestamp(r.end_time_ns);
    parse_stored(r.statistics, *o.mutable_statistics());
  }
  if (with_sweep) parse_stored(r.sweep, *o.mutable_sweep());
  return o;
}

grpc::Status RunManager::submit_sweep(const v1::Sweep& in, const std::string& request_id, const std::string& owner,
                                      v1::SweepRun* out) {
  if (draining_) return {grpc::StatusCode::UNAVAILABLE, "the server is draining; retry on another instance or later"};
  if (request_id.size() > 128) return {grpc::StatusCode::INVALID_ARGUMENT, "request_id: must be at most 128 characters"};
  // PostgreSQL's text refuses NUL (SQLSTATE 22021): refused here on both backends, never a retryable UNAVAILABLE.
  if (request_id.find('\0') != std::string::npos)
    return {grpc::StatusCode::INVALID_ARGUMENT, "request_id: must not contain a NUL character"};
  // The server reads no files: paths are the client's to resolve (capturectl inlines them).
  if (!in.base_file().empty())
    return {grpc::StatusCode::INVALID_ARGUMENT,
            "sweep is invalid: sweep.base_file: a path is resolved by the client; send the scenario in sweep.base"};
  if (in.base().robot().kind_case() == v1::Robot::kUrdfFile)
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: sweep.base.robot.urdf_file: a path is resolved by the "
                                                "client; send the URDF text in robot.urdf"};
  v1::Sweep sw = in;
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
    *o = sweep_proto(r, false);
    return grpc::Status::OK;
  };
  if (!request_id.empty())
    if (auto r = store_.find_sweep_by_request_id(owner, request_id)) return same_request(*r, out);

  const long points = io::sweep_size(sw);
  const int solvers = io::sweep_solver_count(sw);
  const std::int64_t samples = static_cast<std::int64_t>(points) * solvers;
  if (samples <= 0) return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: the sweep has no samples"};
  // Whole or not at all: the queue must take every sample (checked before the
  // points are expanded, and again when their places are taken).
  // Issue 22: in replica mode the bound is on the runs QUEUED in the shared store.
  const std::int64_t store_queued = opt_.shared_store ? queued_in_store(0) : 0;
  auto queue_refusal = [&]() -> std::optional<grpc::Status> {
    const std::int64_t queued = opt_.shared_store ? store_queued : static_cast<std::int64_t>(queue_.size()) + inserting_;
    if (queued + samples <= opt_.max_queue) return std::nullopt;
    return grpc::Status{grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "the sweep has " + std::to_string(samples) + " samples (" + std::to_string(points) + " points x " +
                            std::to_string(solvers) + " solvers) and the run queue takes " +
                            std::to_string(std::max<std::int64_t>(0, opt_.max_queue - queued)) + " more (" +
                            std::to_string(queued) + " queued, limit " + std::to_string(opt_.max_queue) +
                            ", --max-queue): nothing was queued; retry later or raise --max-queue"};
  };
  {
    std::lock_guard lk(mu_);
    if (auto refused = queue_refusal()) return *refused;
  }

  // Every sample's scenario, validated as SubmitScenario validates one.
  SweepRecord rec;
  rec.id = new_id();
  rec.request_id = request_id;
  rec.owner = owner;
  rec.state = RunStateCode::kQueued;
  rec.sweep = bytes;
  rec.name = sw.base().name();
  rec.points = points;
  rec.samples = samples;
  rec.create_time_ns = now_ns();
  std::vector<RunRecord> runs;
  std::vector<double> est;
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
      if (b > opt_.max_run_bytes) {
        problem("scenario.sim.output_rate: the trajectory would take up to " + detail::mib_text(b) +
                " MiB, over this server's limit of " + detail::mib_text(opt_.max_run_bytes) +
                " MiB per run (--max-run-mib): lower sim.duration or sim.output_rate");
        continue;
      }
      if (problems > 0) continue;  // refused anyway: keep looking for problems only
      RunRecord r;
      r.id = new_id();
      r.state = RunStateCode::kQueued;
      sc.SerializeToString(&r.scenario);
      r.scenario_name = sc.name();
      r.create_time_ns = rec.create_time_ns;
      r.owner = owner;
      std::tie(r.robot_kind, r.joint_count) = detail::robot_kind_of(sc);
      r.sweep_id = rec.id;
      r.sweep_point = k;
      r.sweep_solver = j;
      runs.push_back(std::move(r));
      est.push_back(b);
      est_total += b;
    }
  if (problems > 0)
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep is invalid: " + join_errors(listed, problems)};

  const double free_bytes = store_.free_bytes();
  {
    std::lock_guard lk(mu_);
    if (stop_) return {grpc::StatusCode::UNAVAILABLE, "the server is draining"};
    double reserved = 0.0;
    for (const auto& [id, act] : active_) reserved += act->est_bytes;
    if (opt_.min_free_bytes >= 0 && free_bytes >= 0 && free_bytes < est_total + reserved + opt_.min_free_bytes)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              "the data dir has " + detail::mib_text(free_bytes) + " MiB free: the sweep's samples may store up to " +
                  detail::mib_text(est_total) + " MiB, the runs queued and running " + detail::mib_text(reserved) +
                  " MiB, and " + detail::mib_text(opt_.min_free_bytes) +
                  " MiB are kept free (--min-free-mib): nothing was stored; retry later"};
    if (auto refused = queue_refusal()) return *refused;
    inserting_ += static_cast<int>(samples);
  }
  std::string err;
  int code = 0;
  const bool stored = store_.insert_sweep(rec, runs, err, code);
  std::shared_ptr<SweepActive> live;
  if (stored) {
    // Tracked before any sample can start.
    live = std::make_shared<SweepActive>();
    live->id = rec.id;
    live->head = sweep_proto(rec, false);
    for (const RunRecord& r : runs) live->state_of[r.id] = RunStateCode::kQueued;
    live->count[1] = samples;
    std::lock_guard lk(sweeps_mu_);
    sweeps_[rec.id] = live;
  }
  {
    std::lock_guard lk(mu_);
    inserting_ -= static_cast<int>(samples);
    if (stored && opt_.shared_store) {  // issue 22: the workers of every replica claim them from the store
      for (int i = static_cast<int>(queue_.size()); i < std::max(1, opt_.workers); ++i) queue_.emplace_back();
      cv_.notify_all();
    } else if (stored) {
      for (std::size_t i = 0; i < runs.size(); ++i) {
        v1::Scenario sc;
        sc.ParseFromString(runs[i].scenario);
        auto a = std::make_shared<Active>();
        a->id = runs[i].id;
        a->sweep_id = rec.id;
        a->sweep_point = runs[i].sweep_point;
        a->sweep_solver = runs[i].sweep_solver;
        a->duration = sc.sim().duration();
        a->dt = detail::sample_period_of(sc);
        a->est_bytes = est[i];
        active_[a->id] = a;
        queue_.push_back(a->id);
      }
      cv_.notify_all();
    }
  }
  if (!stored) {
    if (!request_id.empty())
      if (auto existing = store_.find_sweep_by_request_id(owner, request_id)) return same_request(*existing, out);
    if (code == kStoreFull)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the data dir is full: the sweep was not stored (" + err + ")"};
    if (code == kStoreInvalidData)  // issue 22: PostgreSQL refuses a value (class 22): retrying cannot help
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "the run store refuses a value of the sweep (a NUL character in a name?): not stored"};
    if (code == kStoreReadOnly || code == kStoreIoErr || code == kStoreCantOpen)
      return {grpc::StatusCode::UNAVAILABLE, "the data dir cannot be written: the sweep was not stored (" + err + ")"};
    return {grpc::StatusCode::UNAVAILABLE, "cannot store the sweep: " + err};
  }
  for (const RunRecord& r : runs) pub_.publish_update(detail::stored_update(r));
  log_sweep(spdlog::level::info, rec.id,
            "QUEUED: " + std::to_string(samples) + " samples (" + std::to_string(points) + " points x " +
                std::to_string(solvers) + " solvers) of " + rec.name +
                (request_id.empty() ? "" : ", request_id " + request_id) + ", owner " + owner);
  *out = sweep_proto(rec, false);
  return grpc::Status::OK;
}

void RunManager::sweep_sample_changed(const std::string& sweep_id, const std::string& run_id) {
  auto live = live_sweep(sweep_id);
  if (!live) return;
  const auto r = store_.get(run_id);
  if (!r) return;
  bool finish = false;
  {
    std::lock_guard lk(live->mu);
    auto it = live->state_of.find(run_id);
    if (it == live->state_of.end() || it->second == r->state) return;
    --live->count[static_cast<std::size_t>(it->second)];
    ++live->count[static_cast<std::size_t>(r->state)];
    it->second = r->state;
    ++live->version;
    live->last_run = "runs/" + run_id;
    if (live->count[1] + live->count[2] == 0 && !live->finishing) finish = live->finishing = true;
  }
  live->cv.notify_all();
  if (finish) finish_sweep(live);
}

void RunManager::finish_sweep(const std::shared_ptr<SweepActive>& live) {
  auto rec = store_.get_sweep(live->id);
  if (!rec) return;
  v1::Sweep sw;
  sw.ParseFromString(rec->sweep);
  // Every sample that ran to its end; cancelled ones count as missing.
  std::vector<io::PointResult> results;
  const auto samples = store_.sweep_samples(live->id);
  for (const SweepSampleRecord& s : samples) {
    if (s.state != RunStateCode::kDone && s.state != RunStateCode::kFailed) continue;
    results.push_back({static_cast<long>(s.point), s.solver, summary_for_statistics(s)});
  }
  const v1::SweepStatistics stats = io::sweep_statistics(sw, results);
  std::string stats_bytes;
  stats.SerializeToString(&stats_bytes);
  const RunStateCode state = rec->cancel_requested ? RunStateCode::kCancelled : RunStateCode::kDone;
  bool stored = false;
  for (int attempt = 0; attempt < 5 && !(stored = store_.finish_sweep(live->id, state, now_ns(), stats_bytes)); ++attempt) {
    if (auto again = store_.get_sweep(live->id); again && is_terminal(again->state)) {
      stored = true;  // ended by another call (issue 22: or another replica): the stored end counts
      break;
    }
    log_sweep(spdlog::level::err, live->id, "cannot store the statistics (" + store_.last_error() + "): retrying in 1 s");
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  if (!stored) {
    // Stays open in the store: the next start computes the statistics again.
    log_sweep(spdlog::level::err, live->id, "the statistics were not stored; the next start computes them again");
    std::lock_guard lk(live->mu);
    live->finishing = false;
    return;
  }
  rec = store_.get_sweep(live->id);
  {
    std::lock_guard sk(sweeps_mu_);
    sweeps_.erase(live->id);  // from here the store answers for it
  }
  const v1::SweepRun final = rec ? sweep_proto(*rec, false) : v1::SweepRun();
  {
    std::lock_guard lk(live->mu);
    live->final = final;
    live->ended = true;
    ++live->version;
  }
  live->cv.notify_all();
  std::string line = std::string(to_string(state)) + ": " + std::to_string(results.size()) + " of " +
                     std::to_string(samples.size()) + " samples ended";
  for (const auto& s : stats.solvers()) {
    char b[160];
    std::snprintf(b, sizeof b, "; %s capture rate %.3f [%.3f, %.3f] of %lld", s.solver().c_str(), s.capture().rate(),
                  s.capture().lower(), s.capture().upper(), static_cast<long long>(s.capture().trials()));
    line += b;
  }
  log_sweep(spdlog::level::info, live->id, line);
}

void RunManager::recover_sweeps() {
  const auto open = store_.unfinished_sweeps();
  if (open.empty()) return;
  std::map<std::string, std::vector<std::string>> runs_of;  // cancelled sweeps' unfinished samples
  for (const RunRecord& r : store_.unfinished())
    if (!r.sweep_id.empty()) runs_of[r.sweep_id].push_back(r.id);
  std::vector<std::shared_ptr<SweepActive>> complete;
  for (const SweepRecord& s : open) {
    if (s.cancel_requested && runs_of.count(s.id)) {
      // The cancellation outlives the crash: its samples are not run again.
      std::vector<std::string> ids = runs_of[s.id], cancelled;
      for (const auto& id : ids) store_.requeue(id);  // RUNNING -> QUEUED, partial trajectory removed
      if (!store_.cancel_queued_many(ids, now_ns(), cancelled))
        log_sweep(spdlog::level::err, s.id, "cannot cancel the samples of the cancelled sweep: " + store_.last_error());
      else
        log_sweep(spdlog::level::info, s.id,
                  "recovered after restart: cancelled, " + std::to_string(cancelled.size()) + " unfinished samples cancelled");
    }
    auto live = std::make_shared<SweepActive>();
    live->id = s.id;
    live->head = sweep_proto(s, false);
    for (const SweepSampleRecord& r : store_.sweep_samples(s.id)) {
      live->state_of[r.run_id] = r.state;
      ++live->count[static_cast<std::size_t>(r.state)];
    }
    // Unfinished samples are queued again from the start (start()): count them QUEUED.
    live->count[1] += live->count[2];
    live->count[2] = 0;
    for (auto& [id, st] : live->state_of)
      if (st == RunStateCode::kRunning) st = RunStateCode::kQueued;
    const bool done = live->count[1] == 0;
    if (done) live->finishing = true;
    {
      std::lock_guard lk(sweeps_mu_);
      sweeps_[s.id] = live;
    }
    if (done) complete.push_back(live);
    else
      log_sweep(spdlog::level::info, s.id,
                "recovered after restart: " + std::to_string(live->count[1]) + " of " + std::to_string(s.samples) +
                    " samples to run");
  }
  // Every sample ended before the crash, the statistics not yet stored.
  for (const auto& live : complete) finish_sweep(live);
}

grpc::Status RunManager::sweep_owner(const std::string& name, std::string& owner) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  owner = r->owner;
  return grpc::Status::OK;
}

grpc::Status RunManager::get_sweep(const std::string& name, v1::SweepRun* out, bool with_sweep) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  *out = sweep_proto(*r, with_sweep);
  if (out->ByteSizeLong() > detail::kMaxReplyBytes) {
    out->clear_sweep();
    log_sweep(spdlog::level::warn, id, "GetSweep: the stored sweep is left out of the reply (over the 4 MiB message limit)");
  }
  return grpc::Status::OK;
}

grpc::Status RunManager::list_sweeps(const v1::ListSweepsRequest& req, v1::ListSweepsResponse* out) {
  int size = 0;
  std::int64_t before = 0;
  if (grpc::Status st = detail::parse_page(req.page_size(), req.page_token(), "ListSweeps", size, before); !st.ok()) return st;
  const auto rows = store_.list_sweeps(before, size + 1);
  std::size_t taken = 0, bytes = 0;
  for (; taken < rows.size() && static_cast<int>(taken) < size; ++taken) {
    v1::SweepRun s = sweep_proto(rows[taken], false);
    const std::size_t b = s.ByteSizeLong() + 8;
    if (taken > 0 && bytes + b > detail::kMaxReplyBytes) break;
    bytes += b;
    *out->add_sweeps() = std::move(s);
  }
  if (taken < rows.size()) out->set_next_page_token(std::to_string(rows[taken - 1].seq));
  return grpc::Status::OK;
}

grpc::Status RunManager::cancel_sweep(const std::string& name, v1::SweepRun* out) {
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
  if (auto live = live_sweep(id)) {
    {
      std::lock_guard lk(live->mu);
      live->head.set_cancel_requested(true);
      ++live->version;
    }
    live->cv.notify_all();
  }
  if (opt_.shared_store) return cancel_sweep_replica(id, name, out);  // issue 22: its samples run anywhere
  // Every sample at once, under the queue's lock: the queued ones leave the
  // queue (no worker starts them), the running ones stop within one step.
  std::vector<std::string> queued;
  std::vector<std::shared_ptr<Active>> queued_active;
  int running = 0;
  {
    std::lock_guard lk(mu_);
    for (auto& [rid, a] : active_) {
      if (a->sweep_id != id) continue;
      const bool already = a->cancel.exchange(true);
      a->wake();
      if (a->running) ++running;
      else if (!already) {
        queued.push_back(rid);
        queued_active.push_back(a);
      }
    }
    const std::set<std::string> gone(queued.begin(), queued.end());
    queue_.erase(std::remove_if(queue_.begin(), queue_.end(), [&](const std::string& q) { return gone.count(q) > 0; }),
                 queue_.end());
  }
  std::vector<std::string> cancelled;
  if (!queued.empty() && !store_.cancel_queued_many(queued, now_ns(), cancelled)) {
    const std::string why = store_.last_error();
    std::lock_guard lk(mu_);
    for (auto& a : queued_active) {
      a->cancel = false;
      queue_.push_back(a->id);
    }
    cv_.notify_all();
    return {grpc::StatusCode::UNAVAILABLE,
            name + ": the cancellation of its queued samples could not be stored (" + why + "); retry"};
  }
  const std::set<std::string> done(cancelled.begin(), cancelled.end());
  for (auto& a : queued_active) {
    if (!done.count(a->id)) {
      // Not QUEUED in the store (a retry in flight): a worker runs it, and it stops at its first step.
      std::lock_guard lk(mu_);
      queue_.push_back(a->id);
      cv_.notify_one();
      continue;
    }
    v1::RunUpdate u;
    if (auto rr = store_.get(a->id)) u = detail::stored_update(*rr);
    else {
      u.set_run_id(a->id);
      u.set_state(v1::Run::CANCELLED);
      u.mutable_event()->set_kind("cancelled");
    }
    pub_.publish_update(u);
    a->broadcast(u);
    {
      std::lock_guard lk(mu_);
      active_.erase(a->id);
    }
    sweep_sample_changed(id, a->id);
  }
  log_sweep(spdlog::level::info, id,
            "cancel requested: " + std::to_string(cancelled.size()) + " queued samples cancelled, " +
                std::to_string(running) + " running told to stop");
  // The running samples stop within a step; answer once the sweep has ended (or after 2 s).
  for (int i = 0; i < 400; ++i) {
    auto now = store_.get_sweep(id);
    if (!now || is_terminal(now->state)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return get_sweep(name, out, false);
}

grpc::Status RunManager::watch_sweep(const std::string& name, std::shared_ptr<SweepActive>& live,
                                     std::optional<v1::SweepRun>& final_sweep) {
  std::string id;
  if (!parse_sweep_name(name, id)) return bad_sweep_name(name);
  if ((live = live_sweep(id))) return grpc::Status::OK;
  auto r = store_.get_sweep(id);
  if (!r) return {grpc::StatusCode::NOT_FOUND, name + " does not exist"};
  if ((live = live_sweep(id))) return grpc::Status::OK;  // stored a moment before it was tracked
  if (opt_.shared_store && !is_terminal(r->state)) {  // issue 22: submitted on another replica: tracked from the store
    replica_sweep_check(id);
    if ((live = live_sweep(id))) return grpc::Status::OK;
    if (!(r = store_.get_sweep(id))) return {grpc::StatusCode::UNAVAILABLE, "the store is unavailable; retry"};
  }
  final_sweep = sweep_proto(*r, false);
  return grpc::Status::OK;
}

bool RunManager::next_sweep_update(const std::shared_ptr<SweepActive>& live, long& seen, v1::WatchSweepResponse& out,
                                   std::chrono::milliseconds timeout) {
  std::unique_lock lk(live->mu);
  if (!live->cv.wait_for(lk, timeout, [&] { return live->version != seen; })) return false;
  seen = live->version;
  out.Clear();
  *out.mutable_sweep() = live->snapshot();
  out.set_run(live->last_run);
  return true;
}

// ---------------------------------------------------------------- replica mode (issue 22)

void RunManager::replica_sweep_check(const std::string& sweep_id) {
  auto live = live_sweep(sweep_id);
  const auto rec = store_.get_sweep(sweep_id);
  if (!rec) return;  // unavailable: asked again later
  if (is_terminal(rec->state)) {
    if (!live) return;
    {
      std::lock_guard sk(sweeps_mu_);
      sweeps_.erase(sweep_id);  // from here the store answers for it
    }
    const v1::SweepRun final = sweep_proto(*rec, false);
    {
      std::lock_guard lk(live->mu);
      if (live->ended) return;
      live->final = final;
      live->ended = true;
      ++live->version;
    }
    live->cv.notify_all();
    return;
  }
  const auto n = store_.sweep_counts(sweep_id);
  if (!live) {  // a sweep submitted elsewhere (or before this start): tracked here from now on
    live = std::make_shared<SweepActive>();
    live->id = sweep_id;
    live->head = sweep_proto(*rec, false);
    std::lock_guard sk(sweeps_mu_);
    live = sweeps_.emplace(sweep_id, live).first->second;
  }
  bool finish = false;
  {
    std::lock_guard lk(live->mu);
    if (live->count != n) {
      live->count = n;
      ++live->version;
    }
    if (rec->cancel_requested && !live->head.cancel_requested()) {
      live->head.set_cancel_requested(true);
      ++live->version;
    }
    if (n[1] + n[2] == 0 && !live->finishing && !live->ended) finish = live->finishing = true;
  }
  live->cv.notify_all();
  // Every sample has ended: the statistics, stored once (Store::finish_sweep refuses a second end).
  if (finish) finish_sweep(live);
}

grpc::Status RunManager::cancel_sweep_replica(const std::string& id, const std::string& name, v1::SweepRun* out) {
  // Its cancellation is stored (cancel_sweep); now its samples, wherever they are.
  std::vector<std::string> queued, cancelled;
  int running = 0;
  for (const SweepSampleRecord& s : store_.sweep_samples(id)) {
    if (s.state == RunStateCode::kQueued) queued.push_back(s.run_id);
    if (s.state != RunStateCode::kRunning) continue;
    ++running;
    std::shared_ptr<Active> a;
    {
      std::lock_guard lk(mu_);
      auto it = active_.find(s.run_id);
      if (it != active_.end()) a = it->second;
    }
    if (a) {
      a->cancel = true;
      a->wake();
    } else {
      store_.request_cancel(s.run_id);  // its replica stops it at its next renewal
    }
  }
  // A sample claimed in this instant escapes the cancellation and runs to its end (docs/replicas.md).
  if (!queued.empty() && !store_.cancel_queued_many(queued, now_ns(), cancelled))
    return {grpc::StatusCode::UNAVAILABLE,
            name + ": the cancellation of its queued samples could not be stored (" + store_.last_error() + "); retry"};
  for (const auto& rid : cancelled)
    if (auto rr = store_.get(rid)) pub_.publish_update(detail::stored_update(*rr));
  log_sweep(spdlog::level::info, id,
            "cancel requested: " + std::to_string(cancelled.size()) + " queued samples cancelled, " +
                std::to_string(running) + " running told to stop");
  replica_sweep_check(id);
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(std::lround((opt_.lease_seconds / 3.0 + 2.0) * 1000.0));
  for (;;) {
    auto now = store_.get_sweep(id);
    if (!now || is_terminal(now->state) || std::chrono::steady_clock::now() >= until) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    replica_sweep_check(id);
  }
  return get_sweep(name, out, false);
}

}  // namespace capture::server
