// The run loops' sinks: pacing, budget, chunks to the store, samples to the fan-out (server/runner/sinks.h).
#include "server/runner/sinks.h"

#include <algorithm>
#include <array>

#include "server/convert.h"
#include "server/log.h"

namespace capture::server {

namespace {
/// (w, x, y, z) of a rotation matrix, w >= 0.
std::array<double, 4> quat_of(const Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  const double sgn = q.w() < 0 ? -1.0 : 1.0;
  return {sgn * q.w(), sgn * q.x(), sgn * q.y(), sgn * q.z()};
}
}  // namespace

bool store_chunk(Store& store, ActiveRun& a, int index, const std::string& csv) {
  if (!a.lease) return store.append_chunk(a.id, index, csv);
  if (a.lost) return false;
  const Store::Result r = store.append_chunk(*a.lease, index, csv);
  if (r == Store::Result::kFenced) {
    a.lost = true;  // another replica holds the run: stop, write nothing more
    a.wake();
  }
  return r == Store::Result::kOk;
}

// ---------------------------------------------------------------- RunSinkCommon

template <class Base>
RunSinkCommon<Base>::RunSinkCommon(ActiveRun& a, Store& store, FanOut& fan, double realtime_factor, double sample_dt,
                                   std::string header, double publish_rate, int chunk_rows, double budget_s)
    : a_(a), store_(store), fan_(fan), samples_(a.watchers), pacer_(realtime_factor), chunk_rows_(chunk_rows),
      pub_stride_(stride_for(publish_rate, sample_dt)), budget_s_(budget_s),
      budget_end_(std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(budget_s))),
      paced_(realtime_factor > 0), publish_rate_(publish_rate) {
  buf_ = std::move(header) + "\n";
  line_.reserve(8192);
  update_.set_run_id(a.id);
  update_.set_state(v1::Run::RUNNING);
}

template <class Base>
bool RunSinkCommon<Base>::on_step(double t) {
  a_.sim_time.store(t, std::memory_order_relaxed);
  if (stopped()) return false;
  if (budget_s_ > 0 && (++budget_check_ & 255) == 0 && std::chrono::steady_clock::now() >= budget_end_) {
    over_budget_ = true;
    return false;
  }
  if (!paced_) return true;
  // The pacing wait is interruptible: cancel and drain wake it (ActiveRun::wake),
  // and the wall-clock budget, which counts the time spent waiting, ends it.
  const auto due = pacer_.due(t);
  std::unique_lock lk(a_.wake_mu);
  for (;;) {
    if (stopped()) return false;
    const auto now = std::chrono::steady_clock::now();
    if (budget_s_ > 0 && now >= budget_end_) {
      over_budget_ = true;
      return false;
    }
    if (now >= due) return true;
    a_.wake_cv.wait_until(lk, budget_s_ > 0 ? std::min(due, budget_end_) : due);
  }
}

template <class Base>
void RunSinkCommon<Base>::on_event(const Event& e) {
  if (e.kind == EventKind::kCaptured) {
    update_.set_captured(true);
    update_.set_capture_time(e.t);
  }
  if (e.kind == EventKind::kCaptureLost) update_.set_capture_lost_time(e.t);
  auto* ev = update_.mutable_event();
  ev->set_t(e.t);
  ev->set_kind(to_string(e.kind));
  ev->set_value(e.value);
  ev->set_detail(e.detail.data());
  if (e.kind == EventKind::kFailed || e.kind == EventKind::kCancelled) return;  // the final update says it
  fan_.update(a_.watchers, update_);
}

template <class Base>
void RunSinkCommon<Base>::store_line() {
  // A full chunk is stored when the next row comes, so the chunk left for
  // Store::finish is never empty (finish fsyncs it with those before it).
  if (rows_ == chunk_rows_) flush_chunk();
  buf_ += line_;
  buf_ += '\n';
  ++rows_;
}

template <class Base>
bool RunSinkCommon<Base>::wall_due() {
  if (paced_ || publish_rate_ <= 0) return true;
  const auto now = std::chrono::steady_clock::now();
  if (now < next_wall_pub_) return false;
  next_wall_pub_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(1.0 / publish_rate_));
  return true;
}

template <class Base>
void RunSinkCommon<Base>::flush_chunk() {
  if (!store_chunk(store_, a_, chunk_index_, buf_)) {
    if (!a_.lost) warn(a_.id, "cannot store trajectory chunk: " + store_.last_error());
    chunk_failed_ = true;  // the result would have a hole: the run is stored again later
  }
  ++chunk_index_;
  buf_.clear();
  rows_ = 0;
}

template class RunSinkCommon<SimulationSink>;
template class RunSinkCommon<spatial::SpatialSink>;

// ---------------------------------------------------------------- RunSink

RunSink::RunSink(ActiveRun& a, Store& store, FanOut& fan, const Scenario& sc, double publish_rate, int chunk_rows,
                 double budget_s)
    : RunSinkCommon(a, store, fan, sc.sim.realtime_factor, sc.sim.dt, io::csv_header(sc.model.n()), publish_rate,
                    chunk_rows, budget_s) {}

void RunSink::on_state(const Sample& s) {
  last_ = &s;
  published_last_ = false;
  if (step_ % pub_stride_ == 0 && wall_due()) {
    fan_.publisher().publish_state(a_.id, s);
    published_last_ = true;
  }
  if (samples_.due(step_)) {
    auto p = std::make_shared<v1::StateSample>();  // one copy, shared by every queue
    to_proto(a_.id, s, *p);
    samples_.push(p, step_);
  }
  ++step_;
}

void RunSink::on_sample(const Sample& s) {
  line_.clear();
  io::append_csv_row(line_, s);
  store_line();
}

void RunSink::publish_last() {
  if (last_ && !published_last_) fan_.publisher().publish_state(a_.id, *last_);
}

// ---------------------------------------------------------------- SpatialRunSink

SpatialRunSink::SpatialRunSink(ActiveRun& a, Store& store, FanOut& fan, const spatial::SpatialScenario& sc, bool pose,
                               double sample_dt, double publish_rate, int chunk_rows, double budget_s)
    : RunSinkCommon(a, store, fan, sc.sim.realtime_factor, sample_dt,
                    io::spatial_csv_header(sc.model.n, pose, io::spatial_grasp_columns(sc), io::spatial_wheel_columns(sc)), publish_rate,
                    chunk_rows, budget_s),
      model_(sc.model), ws_(sc.model), pose_(pose), grasp_(io::spatial_grasp_columns(sc)), wheels_(io::spatial_wheel_columns(sc)) {
  q_.resize(model_.nq());
  frames_.count = std::min<int>(LinkFrames::kMax, model_.n + 1);
  for (int i = 0; i < frames_.count; ++i) frames_.parent[i] = static_cast<std::int16_t>(model_.parent[i]);
}

void SpatialRunSink::on_sample(const spatial::SpatialSample& s) {
  line_.clear();
  io::append_spatial_csv_row(line_, s, pose_, grasp_, wheels_);
  store_line();
  if (have_pending_) emit(false);
  pending_ = s;  // fixed-capacity vectors: no allocation
  pending_phase_ = sim_ && sim_->summary().captured ? Phase::kHold : Phase::kApproach;
  have_pending_ = true;
}

void SpatialRunSink::publish_last(const spatial::SpatialSummary& s) {
  if (!have_pending_) return;
  if (s.held) pending_phase_ = Phase::kCaptured;
  emit(true);
  have_pending_ = false;
}

void SpatialRunSink::emit(bool final_row) {
  peak_ = std::max(peak_, pending_.reaction_moment.norm());
  if (final_row || (step_ % pub_stride_ == 0 && wall_due())) {
    frames();
    fan_.publisher().publish_spatial_state(a_.id, pending_, pending_phase_, peak_, frames_);
    peak_ = 0.0;
  }
  if (samples_.due(step_)) {
    auto p = std::make_shared<v1::StateSample>();  // one copy, shared by every queue
    frames();
    to_proto(a_.id, pending_, pending_phase_, frames_, *p);
    samples_.push(p, step_);
  }
  ++step_;
}

void SpatialRunSink::frames() {
  q_.head<3>() = pending_.base_position;
  q_.segment<4>(3) = pending_.base_quat;
  q_.tail(model_.n) = pending_.q;
  spatial::forward_kinematics(model_, q_, ws_);
  for (int i = 0; i < frames_.count; ++i) {
    const auto& X = ws_.X_world[static_cast<std::size_t>(i)];
    frames_.position[i] = {X.p.x(), X.p.y(), X.p.z()};
    frames_.quat[i] = quat_of(X.R);
  }
}

}  // namespace capture::server
