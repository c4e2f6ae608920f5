// The runner: one run on the calling worker, from its start to its stored end (server/runner/runner.h).
#include "server/runner/runner.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include "scenario/scenario_io.h"
#include "server/convert.h"
#include "server/log.h"
#include "server/runner/sinks.h"

namespace capture::server {

void Runner::execute(const std::shared_ptr<ActiveRun>& a, std::optional<RunRecord> claimed) {
  // Under a lease (replica mode) the claim has marked it RUNNING and
  // counted the attempt; every write below is fenced by the lease.
  const bool leased = a->lease.has_value();
  auto rec = claimed ? std::move(claimed) : store_.get(a->id);
  if (!leased && rec && rec->state == RunStateCode::kRunning) store_.requeue(a->id), rec = store_.get(a->id);  // a failed store retry
  if (leased && !rec) {
    // Unreadable under a held lease: give it back at once rather than hold it idle until it expires.
    warn(a->id, "cannot read the claimed run (" + store_.last_error() + "): re-queued");
    store_.requeue(*a->lease);
    return;
  }
  if (!rec || rec->state != (leased ? RunStateCode::kRunning : RunStateCode::kQueued)) return;
  v1::Scenario msg;
  std::string unfit;
  if (!msg.ParseFromString(rec->scenario)) unfit = "stored scenario is unreadable";
  // Stored by an older server under looser rules (e.g. realtime_factor 1e-9): today's rules decide.
  else if (const auto errors = io::validate(msg); !errors.empty())
    unfit = "stored scenario is invalid under this server's rules: scenario." + errors.front().to_string();
  // A run that cannot start ends FAILED with the reason, stored and published.
  auto fail_unstarted = [&](const std::string& why) {
    error(a->id, why + ": FAILED");
    if (leased) store_.finish(*a->lease, RunStateCode::kFailed, now_ns(), "", why, 0.0, 0, "");
    else store_.finish(a->id, RunStateCode::kFailed, now_ns(), "", why, 0.0, 0, "");
    if (auto r = store_.get(a->id)) fan_.update(a->watchers, stored_update(*r));
  };
  if (!unfit.empty()) return fail_unstarted(unfit);
  const int attempts = leased ? a->lease->attempt : rec->attempts + 1;
  if (!leased && !store_.mark_running(a->id, now_ns(), attempts)) {
    error(a->id, "cannot mark running (" + store_.last_error() + "): queued again, retrying in 1 s");
    a->retry = true;
    std::this_thread::sleep_for(std::chrono::seconds(1));
    return;
  }
  if (!a->sweep_id.empty()) started_(a->sweep_id, a->id);
  // The publishers learn the run's robot and attempt, and its end, whatever the path out.
  fan_.publisher().run_started(a->id, msg, attempts);
  struct Finished {
    LivePublisher& pub;
    const std::string& id;
    ~Finished() { pub.run_finished(id); }
  } finished{fan_.publisher(), a->id};
  // The loop's own CPU time: what publishing (or anything else in the sink)
  // costs a simulation, undisturbed by what else shares the cores.
  timespec cpu0{}, cpu1{};
  std::chrono::steady_clock::time_point wall0;
  auto announce = [&](auto& sink, const std::string& what, double rtf) {
    info(a->id, "RUNNING (attempt " + std::to_string(attempts) + ", " + what + ", realtime factor " + std::to_string(rtf) +
                    (a->sweep_id.empty() ? std::string()
                                         : ", sweep " + a->sweep_id + " point " + std::to_string(a->sweep_point) +
                                               " solver " + std::to_string(a->sweep_solver)) +
                    ")");
    sink.update().set_attempt(attempts);  // every update of this attempt says so
    v1::RunUpdate u = sink.update();
    u.mutable_event()->set_kind("running");
    fan_.update(a->watchers, u);
  };
  auto start_clock = [&] {
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu0);
    wall0 = std::chrono::steady_clock::now();
  };
  // The run's end, whichever engine ran it (Summary and SpatialSummary share these figures).
  auto conclude = [&](auto& sink, const auto& s, v1::RunSummary ps) {
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu1);
    const double loop_cpu_s =
        static_cast<double>(cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * static_cast<double>(cpu1.tv_nsec - cpu0.tv_nsec);
    const double loop_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (a->lost) {  // another replica holds the run now: this attempt writes nothing more
      warn(a->id, "lease lost at t = " + std::to_string(s.final_time) + " s (attempt " + std::to_string(attempts) +
                      "): fenced off, stopped without storing anything more");
      return;
    }
    if (a->interrupt && !a->cancel) {
      // Checkpoint: deterministic, so a re-run gives the same result.
      if (leased) store_.requeue(*a->lease);  // any replica takes it (if this fails, its lease expires)
      else store_.requeue(a->id);
      info(a->id, "checkpointed at t = " + std::to_string(s.final_time) + " s: QUEUED for the next start");
      return;
    }
    RunStateCode state = RunStateCode::kDone;
    if (s.outcome == Outcome::kFailed) state = RunStateCode::kFailed;
    if (s.outcome == Outcome::kCancelled) state = RunStateCode::kCancelled;
    std::string failure = s.failure.data();
    if (sink.over_budget()) {
      state = RunStateCode::kFailed;
      failure = "the wall-clock budget of " + std::to_string(opt_.max_run_seconds) + " s per run was exceeded at t = " +
                std::to_string(s.final_time) + " s (--max-run-seconds)";
      ps.set_outcome("FAILED");
      ps.set_failure(failure);
    }
    std::string summary_bytes;
    ps.SerializeToString(&summary_bytes);
    if (leased) {
      // The one completion is the fenced one: a refused end (stale epoch)
      // means another replica runs it now.
      Store::Result fr = Store::Result::kError;
      if (!sink.chunk_failed() && !a->lost)
        fr = store_.finish(*a->lease, state, now_ns(), summary_bytes, failure, s.final_time, sink.chunk_index(),
                           sink.pending());
      if (fr == Store::Result::kFenced || (fr != Store::Result::kOk && a->lost)) {
        a->lost = true;
        warn(a->id, "lease lost at its end (attempt " + std::to_string(attempts) + "): the result of another attempt counts");
        return;
      }
      if (fr != Store::Result::kOk) {
        // Back to QUEUED for any replica; if the database is down that fails
        // too, and the lease expires instead: the run is claimed again either way.
        error(a->id, "cannot store the result (" + store_.last_error() + "): queued again for any replica");
        store_.requeue(*a->lease);
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        return;
      }
    }
    if (!leased && (sink.chunk_failed() || !store_.finish(a->id, state, now_ns(), summary_bytes, failure, s.final_time,
                                                          sink.chunk_index(), sink.pending()))) {
      // Accepted work is never dropped: run it again once the store can take the result
      // (deterministic, so the result is the same). The worker backs off meanwhile.
      error(a->id, "cannot store the result (" + store_.last_error() + "): queued again, retrying in 1 s");
      store_.requeue(a->id);
      a->retry = true;
      std::this_thread::sleep_for(std::chrono::seconds(1));
      return;
    }
    v1::RunUpdate u = sink.update();
    u.set_state(state_proto(state));
    u.set_failure(failure);
    u.set_max_abs_reaction_torque(s.max_abs_reaction_torque);
    u.set_base_attitude_drift(s.base_attitude_drift);
    // The final update says what the stored summary says (update_of of the stored run gives the same).
    u.set_captured(ps.captured());
    u.set_capture_time(ps.capture_time());
    u.set_held(ps.held());
    u.set_capture_lost_time(ps.capture_lost_time());
    auto* ev = u.mutable_event();
    ev->set_t(s.final_time);
    ev->set_kind(state == RunStateCode::kDone ? "done" : state == RunStateCode::kFailed ? "failed" : "cancelled");
    ev->set_value(0.0);
    ev->set_detail(failure);
    fan_.update(a->watchers, u);
    {
      std::lock_guard lk(mu_);
      totals_.sim_s += s.final_time;
      totals_.cpu_s += loop_cpu_s;
      totals_.wall_s += loop_wall_s;
      ++totals_.runs;
    }
    char took[96];
    std::snprintf(took, sizeof took, " (loop %.1f ms wall, %.1f ms CPU)", loop_wall_s * 1e3, loop_cpu_s * 1e3);
    info(a->id, std::string(to_string(state)) + " at t = " + std::to_string(s.final_time) + " s, captured=" +
                    (s.captured ? "yes" : "no") +
                    (s.held ? " held" : s.capture_lost_time > 0 ? " lost at t = " + std::to_string(s.capture_lost_time) + " s" : "") +
                    took + (state == RunStateCode::kFailed ? ": " + failure : ""));
  };

  if (io::is_spatial(msg)) {
    // A URDF robot, as capture-sim runs it (io::to_spatial, SpatialSimulator,
    // the spatial CSV writer and io::to_proto of its summary).
    std::optional<spatial::SpatialSimulator> sim;
    std::string why;
    try {
      sim.emplace(io::to_spatial(msg));
    } catch (const std::exception& e) {
      why = e.what();
    }
    if (!sim) return fail_unstarted("cannot start the spatial run: " + why);
    const spatial::SpatialScenario& sc = sim->scenario();
    SpatialRunSink sink(*a, store_, fan_, sc, io::spatial_pose_columns(msg), sample_period(msg), opt_.publish_rate,
                        opt_.chunk_rows, opt_.max_run_seconds);
    sink.set_simulator(&*sim);
    announce(sink, sc.name + ", URDF robot " + sc.model.name + ", " + std::to_string(sc.model.n) + " joints",
             sc.sim.realtime_factor);
    start_clock();
    const spatial::SpatialSummary& s = sim->run(sink);
    sink.publish_last(s);
    conclude(sink, s, io::to_proto(s, sc));
    return;
  }
  const Scenario sc = io::to_core(msg);
  RunSink sink(*a, store_, fan_, sc, opt_.publish_rate, opt_.chunk_rows, opt_.max_run_seconds);
  announce(sink, sc.name, sc.sim.realtime_factor);
  Simulator sim(sc);
  start_clock();
  const Summary& s = sim.run(sink);
  sink.publish_last();
  conclude(sink, s, io::to_proto(s, sc));
}

void Runner::log_totals() const {
  std::lock_guard lk(mu_);
  if (totals_.runs == 0) return;
  char line[200];
  std::snprintf(line, sizeof line,
                "runs ended: %ld, simulated %.1f s in %.2f s of loop CPU (%.1f sim-s per CPU-s) and %.2f s of loop wall time",
                totals_.runs, totals_.sim_s, totals_.cpu_s, totals_.sim_s / std::max(1e-9, totals_.cpu_s), totals_.wall_s);
  info("", line);
}

}  // namespace capture::server
