// The coordinator: the parts wired, the workers, and the run calls the service makes (server/run_manager.h).
#include "server/run_manager.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "server/convert.h"
#include "server/log.h"
#include "server/work/leased_claims.h"
#include "server/work/local_queue.h"
#include "text/utf8.h"

namespace capture::server {

namespace {
/// The source of work of this mode; its samples' changes go to the sweeps'
/// tracker: counted one by one on one server, from the store on replicas.
std::unique_ptr<WorkSource> source_for(Store& store, FanOut& fan, SweepTracker& tracker, const ManagerOptions& opt) {
  if (opt.shared_store)
    return std::make_unique<LeasedClaims>(
        store, fan, [&tracker](const std::string& sweep_id, const std::string&) { tracker.check(sweep_id); }, opt);
  return std::make_unique<LocalQueue>(store, fan, [&tracker](const std::string& sweep_id, const std::string& run_id) {
    tracker.sample_changed(sweep_id, run_id);
  });
}
}  // namespace

RunManager::RunManager(Store& store, LivePublisher& pub, ManagerOptions opt)
    : store_(store), opt_(std::move(opt)), fan_(pub), tracker_(store), source_(source_for(store, fan_, tracker_, opt_)),
      admission_(store, *source_, fan_, opt_, draining_),
      runner_(store, fan_, opt_, [this](const std::string& sweep_id, const std::string& run_id) {
        tracker_.sample_changed(sweep_id, run_id);  // started
      }),
      sweeps_(store, *source_, tracker_, admission_, fan_, opt_), remote_(store, ms_of(opt_.watch_poll_seconds)) {}

RunManager::~RunManager() { drain(); }

void RunManager::start() {
  int recovered = 0;
  if (opt_.shared_store) {
    // Sweeps not ended are tracked (their counts from the store).
    for (const SweepRecord& s : store_.unfinished_sweeps()) tracker_.check(s.id);
  } else {
    tracker_.recover();  // first, so that a cancelled sweep's samples are not run again
    recovered = source_->recover();
  }
  // Transient-local data dies with its writer: republish where each run
  // stands. Replicas republish the runs that have ended or wait (the replicas
  // executing the others publish them). The ended ones in the order they
  // ended, after the others: the publisher's retention bound keeps the last.
  std::vector<RunRecord> stored = store_.list(0, 0, 1000);
  std::stable_sort(stored.begin(), stored.end(), [](const RunRecord& a, const RunRecord& b) {
    return (is_terminal(a.state) ? a.end_time_ns : 0) < (is_terminal(b.state) ? b.end_time_ns : 0);
  });
  for (RunRecord r : stored) {
    if (opt_.shared_store && !is_terminal(r.state) && r.state != RunStateCode::kQueued) continue;
    if (!is_terminal(r.state)) r.state = RunStateCode::kQueued;  // one server: queued again from the start
    fan_.publish(stored_update(r));
  }
  std::lock_guard lk(drain_mu_);
  for (int i = 0; i < std::max(1, opt_.workers); ++i) workers_.emplace_back([this] {
      pthread_setname_np(pthread_self(), "sim-worker");
      worker_loop();
    });
  source_->start();
  if (opt_.shared_store) {
    remote_watcher_ = std::thread([this] {
      pthread_setname_np(pthread_self(), "remote-watch");
      // Every round the watched runs other replicas execute; every third the
      // sweeps tracked here, whose samples run anywhere.
      for (int round = 1; remote_.poll(); ++round)
        if (round % 3 == 0) tracker_.check_all();
    });
    info("", "replica " + opt_.replica_id + " of a shared " + store_.backend() + " store: workers " +
                 std::to_string(workers_.size()) + ", lease " + std::to_string(opt_.lease_seconds) + " s, max queue " +
                 std::to_string(opt_.max_queue) + " (across replicas)");
    return;
  }
  info("", "workers started: " + std::to_string(workers_.size()) + ", max queue " + std::to_string(opt_.max_queue) +
               ", recovered " + std::to_string(recovered) + " runs");
  admission_.log_budget();
}

void RunManager::drain() {
  std::lock_guard dl(drain_mu_);
  draining_ = true;
  remote_.stop();
  if (workers_.empty()) return;
  const auto running = source_->stop();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(opt_.drain_timeout);
  for (auto& a : running) {
    while (a->running && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (a->running) {
      a->interrupt = true;
      a->wake();  // out of a pacing wait at once
      info(a->id, "drain timeout: checkpointing (queued again, runs from the start on restart)");
    }
  }
  for (auto& t : workers_)
    if (t.joinable()) t.join();
  workers_.clear();
  source_->join();
  if (remote_watcher_.joinable()) remote_watcher_.join();
  runner_.log_totals();
  admission_.log_latency();
}

void RunManager::worker_loop() {
  // Simulations are batch work: below the API threads, so that submissions
  // stay fast while every core simulates (docs/benchmarks.md, load).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), opt_.worker_nice);
  while (auto w = source_->next()) {
    runner_.execute(w->run, std::move(w->claimed));
    source_->ack(w->run);
    if (!opt_.shared_store) continue;
    // An attempt that stopped here without storing the run's end (its lease
    // lost, its result not stored while the database was down): the run is
    // claimed again, here or elsewhere, under a new entry, so its WatchRun
    // subscribers follow it from the store instead of waiting on this one.
    if (auto left = w->run->watchers.close(); !left.empty()) {
      info(w->run->id, "attempt ended here without the run's end: " + std::to_string(left.size()) +
                           " WatchRun subscriber(s) follow it from the store");
      remote_.follow(w->run->id, left);
    }
  }
}

grpc::Status RunManager::submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner,
                                v1::Run* out) {
  const auto t_enter = std::chrono::steady_clock::now();
  Admitted a;
  if (grpc::Status st = admission_.submit(sc, request_id, owner, a); !st.ok()) return st;
  // An earlier submission of the same key answers for this one if it was of the same scenario.
  if (a.earlier && !a.same)
    return {grpc::StatusCode::ALREADY_EXISTS, "request_id \"" + request_id + "\" was already used with a different scenario (" +
                                                  "runs/" + a.run.id + ")"};
  *out = run_reply(a.run, *source_);
  if (!a.earlier) admission_.queued(a.run, t_enter);
  return grpc::Status::OK;
}

grpc::Status RunManager::owner(const std::string& name, std::string& owner) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_run_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(store_, name);
  owner = r->owner;
  return grpc::Status::OK;
}

grpc::Status RunManager::get(const std::string& name, v1::Run* out) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_run_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(store_, name);
  *out = run_reply(*r, *source_);
  // Runs stored before unknown fields were rejected may carry them (padding up
  // to the request limit): the scenario is answered as this server reads it,
  // without them; if the reply would still be over the limit (a corrupt row),
  // the scenario is left out and the server log says so.
  auto* sc = out->mutable_scenario();
  sc->ParseFromString(r->scenario);
  sc->DiscardUnknownFields();
  if (out->ByteSizeLong() > kMaxReplyBytes) {
    out->clear_scenario();
    warn(r->id, "GetRun: the stored scenario (" + std::to_string(r->scenario.size()) +
                    " bytes) is left out of the reply (over the 4 MiB message limit)");
  }
  return grpc::Status::OK;
}

grpc::Status RunManager::list(const v1::ListRunsRequest& req, v1::ListRunsResponse* out) {
  int size = 0;
  std::int64_t before = 0;
  if (grpc::Status st = parse_page(req.page_size(), req.page_token(), "ListRuns", size, before); !st.ok()) return st;
  if (!v1::Run::State_IsValid(req.state())) return {grpc::StatusCode::INVALID_ARGUMENT, "state: unknown value"};
  std::string sweep_id;  // one sweep's samples
  if (!req.sweep().empty() && !parse_sweep_name(req.sweep(), sweep_id))
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep: must be \"sweeps/{id}\", got \"" + std::string(text::utf8_prefix(req.sweep(), 80)) + "\""};
  const auto rows = sweep_id.empty() ? store_.list(req.state(), before, size + 1)
                                     : store_.list_sweep_runs(sweep_id, req.state(), before, size + 1);
  if (rows.empty() && store_.last_code() == kStoreUnavailable) {  // the database is down, not empty
    warn("", "ListRuns: the run store is unavailable (" + store_.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable; retry"};
  }
  // A page may end early (a summary holds up to 256 events).
  const std::string next = fill_page(
      rows, size, [&](const RunRecord& r) { return run_reply(r, *source_); },
      [&](v1::Run&& run) { *out->add_runs() = std::move(run); });
  if (!next.empty()) out->set_next_page_token(next);
  return grpc::Status::OK;
}

grpc::Status RunManager::cancel(const std::string& name, v1::Run* out) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_run_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(store_, name);
  if (is_terminal(r->state))
    return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended (" + to_string(r->state) + ")"};
  if (grpc::Status st = source_->cancel(id, name); !st.ok()) return st;
  return get(name, out);
}

grpc::Status RunManager::watch(const std::string& name, double max_rate, std::shared_ptr<Watcher>& w,
                               std::optional<v1::RunUpdate>& final_update) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_run_name(name);
  if (!(max_rate >= 0) || !std::isfinite(max_rate))
    return {grpc::StatusCode::INVALID_ARGUMENT, "max_rate: must be a finite number >= 0"};
  const double rate = max_rate == 0 ? 50.0 : max_rate;
  if (auto a = source_->find(id)) {
    w = std::make_shared<Watcher>(stride_for(rate, a->dt), opt_.watch_buffer_bytes);
    if (a->watchers.add(w, rate, id, a->running)) return grpc::Status::OK;
    // Its attempt here has just stopped (RunWatchers::close): from the store, as below.
  }
  auto r = store_.get(id);
  if (!r) return store_failure(store_, name);
  if (opt_.shared_store && !is_terminal(r->state)) {
    // A run another replica executes (or none yet): its updates come from the store.
    w = std::make_shared<Watcher>(1, opt_.watch_buffer_bytes);
    remote_.watch(id, w, *r);
    return grpc::Status::OK;
  }
  final_update = stored_update(*r);
  return grpc::Status::OK;
}

void RunManager::unwatch(const std::string& name, const std::shared_ptr<Watcher>& w) {
  std::string id;
  if (!parse_run_name(name, id)) return;
  if (opt_.shared_store) remote_.unwatch(id, w);
  if (auto a = source_->find(id)) a->watchers.remove(w);
}

grpc::Status RunManager::finished_record(const std::string& name, RunRecord& rec) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_run_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(store_, name);
  if (!is_terminal(r->state))
    return {grpc::StatusCode::FAILED_PRECONDITION,
            name + " is " + to_string(r->state) + ": results are available once it has ended"};
  rec = *r;
  return grpc::Status::OK;
}

}  // namespace capture::server
