// The sweeps not ended, in memory, and their end (server/sweeps/tracker.h).
#include "server/sweeps/tracker.h"

#include <cstdio>
#include <thread>

#include "scenario/statistics.h"
#include "server/convert.h"
#include "server/log.h"
#include "server/stored_text.h"
#include "text/utf8.h"

namespace capture::server {

namespace {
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

v1::SweepRun LiveSweep::snapshot() const {
  if (ended) return final;
  v1::SweepRun s = head;
  put_sweep_counts(count, s.samples(), s);
  return s;
}

std::shared_ptr<LiveSweep> SweepTracker::live(const std::string& id) {
  std::lock_guard lk(mu_);
  auto it = sweeps_.find(id);
  return it == sweeps_.end() ? nullptr : it->second;
}

v1::SweepRun SweepTracker::proto(const SweepRecord& r, bool with_sweep) {
  v1::SweepRun o;
  if (auto l = live(r.id)) {
    std::lock_guard lk(l->mu);
    o = l->snapshot();
  } else {
    o = stored_sweep(r, store_.sweep_counts(r.id));
  }
  put_sweep_record(r, with_sweep, o);
  return o;
}

void SweepTracker::track(const SweepRecord& rec, const std::vector<RunRecord>& runs) {
  auto l = std::make_shared<LiveSweep>();
  l->id = rec.id;
  l->head = proto(rec, false);
  for (const RunRecord& r : runs) l->state_of[r.id] = RunStateCode::kQueued;
  l->count[1] = static_cast<std::int64_t>(runs.size());
  std::lock_guard lk(mu_);
  sweeps_[rec.id] = l;
}

void SweepTracker::cancel_requested(const std::string& id) {
  auto l = live(id);
  if (!l) return;
  {
    std::lock_guard lk(l->mu);
    l->head.set_cancel_requested(true);
    ++l->version;
  }
  l->cv.notify_all();
}

void SweepTracker::sample_changed(const std::string& sweep_id, const std::string& run_id) {
  auto l = live(sweep_id);
  if (!l) return;
  const auto r = store_.get(run_id);
  if (!r) return;
  bool finishing = false;
  {
    std::lock_guard lk(l->mu);
    auto it = l->state_of.find(run_id);
    if (it == l->state_of.end() || it->second == r->state) return;
    --l->count[static_cast<std::size_t>(it->second)];
    ++l->count[static_cast<std::size_t>(r->state)];
    it->second = r->state;
    ++l->version;
    l->last_run = "runs/" + run_id;
    if (l->count[1] + l->count[2] == 0 && !l->finishing) finishing = l->finishing = true;
  }
  l->cv.notify_all();
  if (finishing) finish(l);
}

void SweepTracker::ended(const std::shared_ptr<LiveSweep>& l, const SweepRecord* rec) {
  {
    std::lock_guard lk(mu_);
    sweeps_.erase(l->id);  // from here the store answers for it
  }
  const v1::SweepRun final = rec ? proto(*rec, false) : v1::SweepRun();
  {
    std::lock_guard lk(l->mu);
    if (l->ended) return;
    l->final = final;
    l->ended = true;
    ++l->version;
  }
  l->cv.notify_all();
}

void SweepTracker::finish(const std::shared_ptr<LiveSweep>& l) {
  auto rec = store_.get_sweep(l->id);
  if (!rec) return;
  v1::Sweep sw;
  sw.ParseFromString(rec->sweep);
  // Every sample that ran to its end; cancelled ones count as missing.
  std::vector<io::PointResult> results;
  const auto samples = store_.sweep_samples(l->id);
  for (const SweepSampleRecord& s : samples) {
    if (s.state != RunStateCode::kDone && s.state != RunStateCode::kFailed) continue;
    results.push_back({static_cast<long>(s.point), s.solver, summary_for_statistics(s)});
  }
  const v1::SweepStatistics stats = io::sweep_statistics(sw, results);
  std::string stats_bytes;
  stats.SerializeToString(&stats_bytes);
  const RunStateCode state = rec->cancel_requested ? RunStateCode::kCancelled : RunStateCode::kDone;
  bool stored = false;
  for (int attempt = 0; attempt < 5 && !(stored = store_.finish_sweep(l->id, state, now_ns(), stats_bytes)); ++attempt) {
    if (auto again = store_.get_sweep(l->id); again && is_terminal(again->state)) {
      stored = true;  // ended by another call (or another replica): the stored end counts
      break;
    }
    log_sweep(spdlog::level::err, l->id, "cannot store the statistics (" + store_.last_error() + "): retrying in 1 s");
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  if (!stored) {
    // Stays open in the store: the next start computes the statistics again.
    log_sweep(spdlog::level::err, l->id, "the statistics were not stored; the next start computes them again");
    std::lock_guard lk(l->mu);
    l->finishing = false;
    return;
  }
  rec = store_.get_sweep(l->id);
  ended(l, rec ? &*rec : nullptr);
  std::string line = std::string(to_string(state)) + ": " + std::to_string(results.size()) + " of " +
                     std::to_string(samples.size()) + " samples ended";
  for (const auto& s : stats.solvers()) {
    char b[160];
    std::snprintf(b, sizeof b, "; %s capture rate %.3f [%.3f, %.3f] of %lld", s.solver().c_str(), s.capture().rate(),
                  s.capture().lower(), s.capture().upper(), static_cast<long long>(s.capture().trials()));
    line += b;
  }
  log_sweep(spdlog::level::info, l->id, line);
}

void SweepTracker::recover() {
  const auto open = store_.unfinished_sweeps();
  if (open.empty()) return;
  std::map<std::string, std::vector<std::string>> runs_of;  // cancelled sweeps' unfinished samples
  for (const RunRecord& r : store_.unfinished())
    if (!r.sweep_id.empty()) runs_of[r.sweep_id].push_back(r.id);
  std::vector<std::shared_ptr<LiveSweep>> complete;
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
    auto l = std::make_shared<LiveSweep>();
    l->id = s.id;
    l->head = proto(s, false);
    for (const SweepSampleRecord& r : store_.sweep_samples(s.id)) {
      l->state_of[r.run_id] = r.state;
      ++l->count[static_cast<std::size_t>(r.state)];
    }
    // Unfinished samples are queued again from the start (the source of work's recover): count them QUEUED.
    l->count[1] += l->count[2];
    l->count[2] = 0;
    for (auto& [id, st] : l->state_of)
      if (st == RunStateCode::kRunning) st = RunStateCode::kQueued;
    const bool done = l->count[1] == 0;
    if (done) l->finishing = true;
    {
      std::lock_guard lk(mu_);
      sweeps_[s.id] = l;
    }
    if (done) complete.push_back(l);
    else
      log_sweep(spdlog::level::info, s.id,
                "recovered after restart: " + std::to_string(l->count[1]) + " of " + std::to_string(s.samples) +
                    " samples to run");
  }
  // Every sample ended before the crash, the statistics not yet stored.
  for (const auto& l : complete) finish(l);
}

void SweepTracker::check(const std::string& sweep_id) {
  auto l = live(sweep_id);
  const auto rec = store_.get_sweep(sweep_id);
  if (!rec) return;  // unavailable: asked again later
  if (is_terminal(rec->state)) {
    if (l) ended(l, &*rec);
    return;
  }
  const auto n = store_.sweep_counts(sweep_id);
  if (!l) {  // a sweep submitted elsewhere (or before this start): tracked here from now on
    l = std::make_shared<LiveSweep>();
    l->id = sweep_id;
    l->head = proto(*rec, false);
    std::lock_guard lk(mu_);
    l = sweeps_.emplace(sweep_id, l).first->second;
  }
  bool finishing = false;
  {
    std::lock_guard lk(l->mu);
    if (l->count != n) {
      l->count = n;
      ++l->version;
    }
    if (rec->cancel_requested && !l->head.cancel_requested()) {
      l->head.set_cancel_requested(true);
      ++l->version;
    }
    if (n[1] + n[2] == 0 && !l->finishing && !l->ended) finishing = l->finishing = true;
  }
  l->cv.notify_all();
  // Every sample has ended: the statistics, stored once (Store::finish_sweep refuses a second end).
  if (finishing) finish(l);
}

void SweepTracker::check_all() {
  std::vector<std::string> ids;
  {
    std::lock_guard lk(mu_);
    for (auto& [id, l] : sweeps_) ids.push_back(id);
  }
  for (const auto& id : ids) check(id);
}

bool SweepTracker::next_update(const std::shared_ptr<LiveSweep>& l, long& seen, v1::WatchSweepResponse& out,
                               std::chrono::milliseconds timeout) {
  std::unique_lock lk(l->mu);
  if (!l->cv.wait_for(lk, timeout, [&] { return l->version != seen; })) return false;
  seen = l->version;
  out.Clear();
  *out.mutable_sweep() = l->snapshot();
  out.set_run(l->last_run);
  return true;
}

}  // namespace capture::server
