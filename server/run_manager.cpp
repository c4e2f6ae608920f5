#include "server/run_manager.h"

#include <google/protobuf/util/time_util.h>

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cmath>
#include <random>

#include <optional>
#include <tuple>

#include "core/spatial/dynamics.h"
#include "scenario/scenario_io.h"
#include "server/log.h"
#include "server/stored_text.h"
#include "text/utf8.h"

namespace capture::server {

using google::protobuf::util::TimeUtil;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

bool parse_run_name(const std::string& name, std::string& id) {
  static const std::string prefix = "runs/";
  if (name.compare(0, prefix.size(), prefix) != 0 || name.size() == prefix.size() || name.size() > 64) return false;
  id = name.substr(prefix.size());
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
  return true;
}

namespace {

/// Replies stay under the 4 MiB message limit (main.cpp), with room for gRPC's framing.
constexpr std::size_t kMaxReplyBytes = (4u << 20) - (64u << 10);

std::string mib(double bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", bytes / (1024.0 * 1024.0));
  return b;
}

v1::Run::State state_proto(RunStateCode s) { return static_cast<v1::Run::State>(static_cast<int>(s)); }

grpc::Status bad_name(const std::string& name) {
  return {grpc::StatusCode::INVALID_ARGUMENT, "name: must be \"runs/{id}\", got \"" + std::string(text::utf8_prefix(name, 80)) + "\""};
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

/// The update that describes a stored run as it stands.
v1::RunUpdate update_of(const RunRecord& r) {
  v1::RunUpdate u;
  u.set_run_id(r.id);
  u.set_state(state_proto(r.state));
  u.set_failure(text::repair_utf8(r.failure));  // the row may predate the UTF-8 rules
  u.set_attempt(r.attempts);
  v1::RunSummary s;
  if (!r.summary.empty() && parse_stored(r.summary, s)) {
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

/// [s] the simulated time between the samples a run's loop hands its sink:
/// planar, every step (dt); spatial, every trajectory row (the output period,
/// core/spatial/simulator.cpp's stride).
double sample_period(const v1::Scenario& sc) {
  const double dt = sc.sim().has_dt() ? sc.sim().dt() : 1e-3;
  if (!io::is_spatial(sc)) return dt;
  const double rate = sc.sim().has_output_rate() ? sc.sim().output_rate() : io::default_output_rate(dt);
  return dt * (rate > 0 ? std::max(1.0, std::round(1.0 / (rate * dt))) : 1.0);
}

/// Issue 17: the robot of a validated scenario: ("planar", links) or ("urdf", moving joints).
std::pair<std::string, int> robot_of(const v1::Scenario& sc) {
  if (io::is_spatial(sc)) return {"urdf", sc.initial_state().q_size()};
  return {"planar", sc.robot().links_size()};
}

int stride_for(double rate, double dt) {
  if (rate <= 0) return 1;
  return std::max(1, static_cast<int>(std::lround(1.0 / (rate * dt))));
}

}  // namespace

namespace detail {  // issue 19: the run path's helpers that server/sweeps.cpp uses (run_manager.h)
std::string mib_text(double bytes) { return mib(bytes); }
v1::RunUpdate stored_update(const RunRecord& r) { return update_of(r); }
double sample_period_of(const v1::Scenario& sc) { return sample_period(sc); }
std::pair<std::string, int> robot_kind_of(const v1::Scenario& sc) { return robot_of(sc); }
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
}  // namespace detail

// ---------------------------------------------------------------- Watcher

bool Watcher::pop(v1::WatchRunResponse& out, std::chrono::milliseconds timeout) {
  Entry e;
  {
    std::unique_lock lk(mu_);
    if (!cv_.wait_for(lk, timeout, [&] { return !q_.empty(); })) return false;
    e = std::move(q_.front());
    q_.pop_front();
    bytes_ -= e.bytes;
  }
  // The copy into the message is made outside the lock: the run loop never waits for it.
  if (e.sample) *out.mutable_sample() = *e.sample;
  else *out.mutable_update() = *e.update;
  return true;
}

void Watcher::push_sample(const std::shared_ptr<const v1::StateSample>& s, std::size_t bytes, long step) {
  if (!wants(step)) return;
  std::unique_lock lk(mu_, std::try_to_lock);
  if (!lk.owns_lock() || q_.size() >= kMaxQueued || bytes_ + bytes > max_bytes_) {
    dropped_samples_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  q_.push_back({s, nullptr, bytes});
  bytes_ += bytes;
  lk.unlock();
  cv_.notify_one();
}

void Watcher::shed_for_update() {
  // The oldest samples first, then the oldest updates; the newest entry stays.
  for (bool samples : {true, false}) {
    for (auto it = q_.begin(); (q_.size() > kMaxQueued || bytes_ > max_bytes_) && it != q_.end() && std::next(it) != q_.end();) {
      if ((it->sample != nullptr) != samples) {
        ++it;
        continue;
      }
      bytes_ -= it->bytes;
      (samples ? dropped_samples_ : dropped_updates_).fetch_add(1, std::memory_order_relaxed);
      it = q_.erase(it);
    }
  }
}

void Watcher::push_update(const v1::RunUpdate& u) {
  auto p = std::make_shared<const v1::RunUpdate>(u);
  const std::size_t bytes = p->ByteSizeLong() + sizeof(Entry);
  {
    std::lock_guard lk(mu_);
    q_.push_back({nullptr, std::move(p), bytes});
    bytes_ += bytes;
    shed_for_update();
  }
  cv_.notify_one();
}

// ---------------------------------------------------------------- Active run

// RunManager::Active: run_manager.h.


namespace {

/// What both run loops' sinks inside the server share: pacing, cancellation
/// and the wall-clock budget (on_step), CSV chunks to the store, events as
/// updates, and the WatchRun fan-out's pacing. Base: SimulationSink (planar)
/// or spatial::SpatialSink.
template <class Base>
class RunSinkCommon : public Base {
 public:
  /// sample_dt [s]: the simulated time between the samples the loop hands
  /// over (planar: every step, dt; spatial: every row, the output period).
  RunSinkCommon(RunManager::Active& a, Store& store, LivePublisher& pub, double realtime_factor, double sample_dt,
                std::string header, double publish_rate, int chunk_rows, double budget_s)
      : a_(a), store_(store), pub_(pub), pacer_(realtime_factor), chunk_rows_(chunk_rows),
        pub_stride_(stride_for(publish_rate, sample_dt)), budget_s_(budget_s),
        budget_end_(std::chrono::steady_clock::now() +
                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(budget_s))),
        paced_(realtime_factor > 0), publish_rate_(publish_rate) {
    buf_ = std::move(header) + "\n";
    line_.reserve(8192);
    update_.set_run_id(a.id);
    update_.set_state(v1::Run::RUNNING);
  }

  bool on_step(double t) override {
    a_.sim_time.store(t, std::memory_order_relaxed);
    if (stopped()) return false;
    if (budget_s_ > 0 && (++budget_check_ & 255) == 0 && std::chrono::steady_clock::now() >= budget_end_) {
      over_budget_ = true;
      return false;
    }
    if (!paced_) return true;
    // The pacing wait is interruptible: cancel and drain wake it (Active::wake),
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
  bool stopped() const { return a_.cancel.load() || a_.interrupt.load() || a_.lost.load(); }

  void on_event(const Event& e) override {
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
    pub_.publish_update(update_);
    a_.broadcast(update_);
  }

  /// line_ (one CSV row, no newline) into the stored trajectory.
  void store_line() {
    // A full chunk is stored when the next row comes, so the chunk left for
    // Store::finish is never empty (finish fsyncs it with those before it).
    if (rows_ == chunk_rows_) flush_chunk();
    buf_ += line_;
    buf_ += '\n';
    ++rows_;
  }

  /// The WatchRun subscribers that want sample number `step`, and whether a
  /// sample is due now, never waiting on any: the loop keeps its own copy of
  /// the subscriber list (refreshed when it changed and nobody holds it), and
  /// each subscriber's queue is only tried (try_lock).
  bool fan_out_due() {
    if (const long v = a_.watchers_version.load(); v != watchers_seen_) {
      std::unique_lock lk(a_.mu, std::try_to_lock);
      if (lk.owns_lock()) {
        watchers_.clear();
        for (auto& [w, rate] : a_.watchers) watchers_.push_back(w);
        watchers_seen_ = a_.watchers_version.load();
      }
    }
    bool wanted = false;
    for (auto& w : watchers_) wanted = wanted || w->wants(step_);
    if (!wanted) return false;
    // However high a reader's max_rate, an unpaced (or fast-paced) run builds at most
    // kMaxWatchWallRate samples per wall second: a viewer cannot add work to every step.
    const auto now = std::chrono::steady_clock::now();
    if (now < next_fan_out_) return false;
    next_fan_out_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(1.0 / kMaxWatchWallRate));
    return true;
  }
  void fan_out(const std::shared_ptr<v1::StateSample>& p) {
    const std::size_t bytes = p->ByteSizeLong() + sizeof(v1::StateSample);
    for (auto& w : watchers_) w->push_sample(p, bytes, step_);
  }

  /// Unpaced runs race ahead of the wall clock (hundreds of simulated seconds
  /// per second): their stream is capped at the publish rate in wall time
  /// too, since no reader can use more. Paced runs publish on simulated time.
  bool wall_due() {
    if (paced_ || publish_rate_ <= 0) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_wall_pub_) return false;
    next_wall_pub_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(1.0 / publish_rate_));
    return true;
  }

  void flush_chunk() {
    if (!detail::store_chunk(store_, a_, chunk_index_, buf_)) {
      if (!a_.lost) warn(a_.id, "cannot store trajectory chunk: " + store_.last_error());
      chunk_failed_ = true;  // the result would have a hole: the run is stored again later
    }
    ++chunk_index_;
    buf_.clear();
    rows_ = 0;
  }
  int chunk_index() const { return chunk_index_; }
  bool over_budget() const { return over_budget_; }
  bool chunk_failed() const { return chunk_failed_; }
  const std::string& pending() const { return buf_; }
  v1::RunUpdate& update() { return update_; }

 protected:
  RunManager::Active& a_;
  Store& store_;
  LivePublisher& pub_;
  io::Pacer pacer_;
  int chunk_rows_;
  int pub_stride_;
  long step_ = 0;  ///< samples handed over so far (planar: steps; spatial: rows)
  int rows_ = 0, chunk_index_ = 0;
  std::string buf_, line_;
  std::vector<std::shared_ptr<Watcher>> watchers_;  ///< the loop's copy of Active::watchers
  long watchers_seen_ = -1;                          ///< the version it was copied at
  v1::RunUpdate update_;
  bool published_last_ = false;
  double budget_s_;
  std::chrono::steady_clock::time_point budget_end_;
  long budget_check_ = 0;
  bool over_budget_ = false;
  bool chunk_failed_ = false;
  bool paced_;
  double publish_rate_;
  std::chrono::steady_clock::time_point next_wall_pub_{};
  static constexpr double kMaxWatchWallRate = 2000.0;  ///< [Hz] WatchRun samples built per wall second, per run
  std::chrono::steady_clock::time_point next_fan_out_{};
};

/// The planar run loop's sink: CSV chunks to the store, decimated samples
/// (of every step's state) to DDS and watchers, events as updates.
class RunSink : public RunSinkCommon<SimulationSink> {
 public:
  RunSink(RunManager::Active& a, Store& store, LivePublisher& pub, const Scenario& sc, double publish_rate, int chunk_rows,
          double budget_s)
      : RunSinkCommon(a, store, pub, sc.sim.realtime_factor, sc.sim.dt, io::csv_header(sc.model.n()), publish_rate,
                      chunk_rows, budget_s) {}

  void on_state(const Sample& s) override {
    last_ = &s;
    published_last_ = false;
    if (step_ % pub_stride_ == 0 && wall_due()) {
      pub_.publish_state(a_.id, s);
      published_last_ = true;
    }
    if (fan_out_due()) {
      auto p = std::make_shared<v1::StateSample>();  // one copy, shared by every queue
      to_proto(a_.id, s, *p);
      fan_out(p);
    }
    ++step_;
  }

  void on_sample(const Sample& s) override {
    line_.clear();
    io::append_csv_row(line_, s);
    store_line();
  }

  /// The final sample, if decimation skipped it.
  void publish_last() {
    if (last_ && !published_last_) pub_.publish_state(a_.id, *last_);
  }

 private:
  const Sample* last_ = nullptr;
};

/// (w, x, y, z) of a rotation matrix, w >= 0.
std::array<double, 4> quat_of(const Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  const double sgn = q.w() < 0 ? -1.0 : 1.0;
  return {sgn * q.w(), sgn * q.x(), sgn * q.y(), sgn * q.z()};
}

/// The spatial run loop's sink (issue 17): the rows of the spatial
/// trajectory.csv (io::append_spatial_csv_row, the writer capture-sim's
/// SpatialCsvSink uses) to the store; live samples are rows (the spatial
/// engine hands over no per-step state), decimated to the publish rate, with
/// the bodies' world poses. A row goes out live when the next one arrives (or
/// the run ends), so the final one carries the final phase (CAPTURED after a
/// hold). Allocates nothing per row but the WatchRun copy, as the planar sink.
class SpatialRunSink : public RunSinkCommon<spatial::SpatialSink> {
 public:
  SpatialRunSink(RunManager::Active& a, Store& store, LivePublisher& pub, const spatial::SpatialScenario& sc,
                 bool pose, double sample_dt, double publish_rate, int chunk_rows, double budget_s)
      : RunSinkCommon(a, store, pub, sc.sim.realtime_factor, sample_dt, io::spatial_csv_header(sc.model.n, pose),
                      publish_rate, chunk_rows, budget_s),
        model_(sc.model), ws_(sc.model), pose_(pose) {
    q_.resize(model_.nq());
    frames_.count = std::min<int>(LinkFrames::kMax, model_.n + 1);
    for (int i = 0; i < frames_.count; ++i) frames_.parent[i] = static_cast<std::int16_t>(model_.parent[i]);
  }
  /// The simulator whose summary tells the phase (captured) at each row.
  void set_simulator(const spatial::SpatialSimulator* sim) { sim_ = sim; }

  void on_sample(const spatial::SpatialSample& s) override {
    line_.clear();
    io::append_spatial_csv_row(line_, s, pose_);
    store_line();
    if (have_pending_) emit(false);
    pending_ = s;  // fixed-capacity vectors: no allocation
    pending_phase_ = sim_ && sim_->summary().captured ? Phase::kHold : Phase::kApproach;
    have_pending_ = true;
  }

  /// The final row, always published (its phase from the run's summary).
  void publish_last(const spatial::SpatialSummary& s) {
    if (!have_pending_) return;
    if (s.held) pending_phase_ = Phase::kCaptured;
    emit(true);
    have_pending_ = false;
  }

 private:
  void emit(bool final_row) {
    peak_ = std::max(peak_, pending_.reaction_moment.norm());
    if (final_row || (step_ % pub_stride_ == 0 && wall_due())) {
      frames();
      pub_.publish_spatial_state(a_.id, pending_, pending_phase_, peak_, frames_);
      peak_ = 0.0;
    }
    if (fan_out_due()) {
      auto p = std::make_shared<v1::StateSample>();  // one copy, shared by every queue
      to_proto(a_.id, pending_, pending_phase_, *p);
      fan_out(p);
    }
    ++step_;
  }

  /// forward_kinematics at the pending row's configuration [p; quat; q].
  void frames() {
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

  void to_proto(const std::string& run_id, const spatial::SpatialSample& s, Phase phase, v1::StateSample& o) {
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
    frames();
    for (int i = 0; i < frames_.count; ++i) {
      for (double v : frames_.position[i]) x->add_link_position(v);
      for (double v : frames_.quat[i]) x->add_link_quat(v);
      x->add_link_parent(frames_.parent[i]);
    }
  }

  const spatial::SpatialModel& model_;
  spatial::SpatialWorkspace ws_;
  bool pose_;
  const spatial::SpatialSimulator* sim_ = nullptr;
  spatial::VecQ q_;
  LinkFrames frames_;
  spatial::SpatialSample pending_;
  Phase pending_phase_ = Phase::kApproach;
  bool have_pending_ = false;
  double peak_ = 0.0;  ///< [N m] max |T| over the rows since the last published one
};

}  // namespace

// ---------------------------------------------------------------- RunManager

RunManager::RunManager(Store& store, LivePublisher& pub, ManagerOptions opt)
    : store_(store), pub_(pub), opt_(opt), id_state_(std::random_device{}() ^ (static_cast<std::uint64_t>(now_ns()) << 1)) {}

RunManager::~RunManager() { drain(); }

std::string RunManager::new_id() {
  std::lock_guard lk(id_mu_);
  // splitmix64: unique, unguessable enough for names (not a secret).
  std::uint64_t z = (id_state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(z));
  return buf;
}

std::shared_ptr<RunManager::Active> RunManager::active_of(const RunRecord& r) {
  v1::Scenario sc;
  sc.ParseFromString(r.scenario);
  auto a = std::make_shared<Active>();
  a->id = r.id;
  a->sweep_id = r.sweep_id;
  a->sweep_point = r.sweep_point;
  a->sweep_solver = r.sweep_solver;
  a->duration = sc.sim().duration();
  a->dt = sample_period(sc);
  a->est_bytes = io::estimated_run_bytes(sc);
  return a;
}

void RunManager::start() {
  if (opt_.shared_store) return start_replica();  // issue 22: server/replica.cpp
  recover_sweeps();  // issue 19: first, so that a cancelled sweep's samples are not run again
  const auto unfinished = store_.unfinished();
  for (const RunRecord& r : unfinished) {
    if (!store_.requeue(r.id)) {
      error(r.id, "cannot re-queue after restart: " + store_.last_error());
      continue;
    }
    auto a = active_of(r);
    std::lock_guard lk(mu_);
    active_[r.id] = a;
    queue_.push_back(r.id);
    info(r.id, std::string("recovered after restart: was ") + to_string(r.state) + ", queued again from the start");
  }
  // Transient-local data dies with its writer: republish where each run stands.
  for (const RunRecord& r : store_.list(0, 0, 1000)) {
    RunRecord cur = r;
    if (!is_terminal(cur.state)) cur.state = RunStateCode::kQueued;
    pub_.publish_update(update_of(cur));
  }
  std::lock_guard lk(mu_);
  for (int i = 0; i < std::max(1, opt_.workers); ++i) workers_.emplace_back([this] {
      pthread_setname_np(pthread_self(), "sim-worker");
      worker_loop();
    });
  info("", "workers started: " + std::to_string(workers_.size()) + ", max queue " + std::to_string(opt_.max_queue) +
               ", recovered " + std::to_string(unfinished.size()) + " runs");
  const double free_bytes = store_.free_bytes();
  info("", "disk budget: data dir " + (free_bytes >= 0 ? mib(free_bytes) + " MiB free" : std::string("free space unknown")) +
               "; a run may store up to " + mib(opt_.max_run_bytes) + " MiB (--max-run-mib); " +
               (opt_.min_free_bytes < 0 ? std::string("no free-space check (--min-free-mib -1)")
                                        : "submissions are refused unless the free space covers their estimate, the queued "
                                          "and running runs' and " + mib(opt_.min_free_bytes) + " MiB (--min-free-mib)"));
}

void RunManager::drain() {
  std::lock_guard dl(drain_mu_);
  draining_ = true;
  if (workers_.empty()) return;
  std::vector<std::shared_ptr<Active>> running;
  {
    std::lock_guard lk(mu_);
    stop_ = true;
    for (auto& [id, a] : active_)
      if (a->running) running.push_back(a);
  }
  cv_.notify_all();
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
  workers_done_ = true;
  remote_cv_.notify_all();  // issue 22: the renewer and the remote watcher see stop_
  for (std::thread* t : {&renewer_, &remote_watcher_})
    if (t->joinable()) t->join();
  if (loop_totals_.runs > 0) {
    char line[200];
    std::snprintf(line, sizeof line,
                  "runs ended: %ld, simulated %.1f s in %.2f s of loop CPU (%.1f sim-s per CPU-s) and %.2f s of loop wall time",
                  loop_totals_.runs, loop_totals_.sim_s, loop_totals_.cpu_s, loop_totals_.sim_s / std::max(1e-9, loop_totals_.cpu_s),
                  loop_totals_.wall_s);
    info("", line);
  }
  if (submit_latency_.count() > 0) {
    char line[200];
    std::snprintf(line, sizeof line, "submissions stored: %llu, time inside the server p50 %.3f ms, p99 %.3f ms, max %.3f ms",
                  static_cast<unsigned long long>(submit_latency_.count()), submit_latency_.quantile(0.5) * 1e3,
                  submit_latency_.quantile(0.99) * 1e3, submit_latency_.max() * 1e3);
    info("", line);
  }
}

void RunManager::worker_loop() {
  // Simulations are batch work: below the API threads, so that submissions
  // stay fast while every core simulates (docs/benchmarks.md, load).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), opt_.worker_nice);
  for (;;) {
    std::shared_ptr<Active> a;
    {
      std::unique_lock lk(mu_);
      cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      const std::string id = queue_.front();
      queue_.pop_front();
      auto it = active_.find(id);
      if (it == active_.end()) continue;  // cancelled while queued
      a = it->second;
      a->running = true;
    }
    execute(a);
    {
      std::lock_guard lk(mu_);
      a->running = false;
      if (a->retry && !stop_) {
        a->retry = false;
        queue_.push_back(a->id);
        cv_.notify_one();
      } else {
        active_.erase(a->id);
      }
    }
    if (!a->sweep_id.empty()) sweep_sample_changed(a->sweep_id, a->id);  // issue 19: ended (or queued again)
  }
}

void RunManager::execute(const std::shared_ptr<Active>& a, std::optional<RunRecord> claimed) {
  // Issue 22: under a lease (replica mode) the claim has marked it RUNNING and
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
    if (auto r = store_.get(a->id)) {
      const v1::RunUpdate u = update_of(*r);
      pub_.publish_update(u);
      a->broadcast(u);
    }
  };
  if (!unfit.empty()) return fail_unstarted(unfit);
  const int attempts = leased ? a->lease->attempt : rec->attempts + 1;
  if (!leased && !store_.mark_running(a->id, now_ns(), attempts)) {
    error(a->id, "cannot mark running (" + store_.last_error() + "): queued again, retrying in 1 s");
    a->retry = true;
    std::this_thread::sleep_for(std::chrono::seconds(1));
    return;
  }
  if (!a->sweep_id.empty()) sweep_sample_changed(a->sweep_id, a->id);  // issue 19: started
  // Issues 21/22: the publishers learn the run's robot and attempt, and its end, whatever the path out.
  pub_.run_started(a->id, msg, attempts);
  struct Finished {
    LivePublisher& pub;
    const std::string& id;
    ~Finished() { pub.run_finished(id); }
  } finished{pub_, a->id};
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
    sink.update().set_attempt(attempts);  // every update of this attempt says so (issue 22)
    v1::RunUpdate u = sink.update();
    u.mutable_event()->set_kind("running");
    pub_.publish_update(u);
    a->broadcast(u);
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
    if (a->lost) {  // issue 22: another replica holds the run now; this attempt writes nothing more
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
      // Issue 22: the one completion is the fenced one; a refused end (stale
      // epoch) means another replica runs it now.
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
    pub_.publish_update(u);
    a->broadcast(u);
    {
      std::lock_guard lk(mu_);
      loop_totals_.sim_s += s.final_time;
      loop_totals_.cpu_s += loop_cpu_s;
      loop_totals_.wall_s += loop_wall_s;
      ++loop_totals_.runs;
    }
    char took[96];
    std::snprintf(took, sizeof took, " (loop %.1f ms wall, %.1f ms CPU)", loop_wall_s * 1e3, loop_cpu_s * 1e3);
    info(a->id, std::string(to_string(state)) + " at t = " + std::to_string(s.final_time) + " s, captured=" +
                    (s.captured ? "yes" : "no") +
                    (s.held ? " held" : s.capture_lost_time > 0 ? " lost at t = " + std::to_string(s.capture_lost_time) + " s" : "") +
                    took + (state == RunStateCode::kFailed ? ": " + failure : ""));
  };

  if (io::is_spatial(msg)) {
    // Issue 17: a URDF robot, as capture-sim runs it (io::to_spatial, SpatialSimulator,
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
    SpatialRunSink sink(*a, store_, pub_, sc, io::spatial_pose_columns(msg), sample_period(msg), opt_.publish_rate,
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
  RunSink sink(*a, store_, pub_, sc, opt_.publish_rate, opt_.chunk_rows, opt_.max_run_seconds);
  announce(sink, sc.name, sc.sim.realtime_factor);
  Simulator sim(sc);
  start_clock();
  const Summary& s = sim.run(sink);
  sink.publish_last();
  conclude(sink, s, io::to_proto(s, sc));
}

grpc::Status RunManager::validate(const v1::Scenario& sc, v1::ValidateScenarioResponse* out) {
  const auto errors = io::validate(sc);
  out->set_valid(errors.empty());
  for (const auto& e : errors) {
    auto* v = out->add_violations();
    v->set_field(e.field);
    v->set_description(e.rule);
  }
  return grpc::Status::OK;
}

grpc::Status RunManager::owner(const std::string& name, std::string& owner) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(name);
  owner = r->owner;
  return grpc::Status::OK;
}

grpc::Status RunManager::submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner,
                                v1::Run* out) {
  const auto t_enter = std::chrono::steady_clock::now();
  if (draining_) return {grpc::StatusCode::UNAVAILABLE, "the server is draining; retry on another instance or later"};
  if (request_id.size() > 128) return {grpc::StatusCode::INVALID_ARGUMENT, "request_id: must be at most 128 characters"};
  // PostgreSQL's text refuses NUL (SQLSTATE 22021): refused here on both backends, never a retryable UNAVAILABLE.
  if (request_id.find('\0') != std::string::npos)
    return {grpc::StatusCode::INVALID_ARGUMENT, "request_id: must not contain a NUL character"};
  const auto errors = io::validate(sc);
  if (!errors.empty()) {
    std::string msg = "scenario is invalid: ";
    for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + ("scenario." + errors[i].to_string());
    return {grpc::StatusCode::INVALID_ARGUMENT, msg};
  }
  const double est_bytes = io::estimated_run_bytes(sc);
  if (est_bytes > opt_.max_run_bytes)
    return {grpc::StatusCode::INVALID_ARGUMENT,
            "scenario is invalid: scenario.sim.output_rate: the trajectory would take up to " + mib(est_bytes) +
                " MiB, over this server's limit of " + mib(opt_.max_run_bytes) +
                " MiB per run (--max-run-mib): lower sim.duration or sim.output_rate"};
  std::string bytes;
  sc.SerializeToString(&bytes);
  auto same_request = [&](const RunRecord& r, v1::Run* o) -> grpc::Status {
    if (r.scenario != bytes)
      return {grpc::StatusCode::ALREADY_EXISTS, "request_id \"" + request_id + "\" was already used with a different scenario (" +
                                                    "runs/" + r.id + ")"};
    *o = to_proto(r);
    return grpc::Status::OK;
  };
  // Idempotency keys are the submitter's own: (owner, request_id).
  if (!request_id.empty())
    if (auto r = store_.find_by_request_id(owner, request_id)) return same_request(*r, out);
  if (opt_.shared_store) return submit_replica(sc, bytes, request_id, owner, est_bytes, out, t_enter);  // issue 22

  const double free_bytes = store_.free_bytes();
  RunRecord r;
  {
    std::lock_guard lk(mu_);
    if (stop_) return {grpc::StatusCode::UNAVAILABLE, "the server is draining"};
    double reserved = 0.0;  // what the runs queued and running may still write
    for (const auto& [id, act] : active_) reserved += act->est_bytes;
    if (opt_.min_free_bytes >= 0 && free_bytes >= 0 && free_bytes < est_bytes + reserved + opt_.min_free_bytes)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              "the data dir has " + mib(free_bytes) + " MiB free: this run may store up to " + mib(est_bytes) +
                  " MiB, the runs queued and running " + mib(reserved) + " MiB, and " + mib(opt_.min_free_bytes) +
                  " MiB are kept free (--min-free-mib): the run was not stored; retry later"};
    // Stores in flight hold a queue place, so the bound holds without
    // holding the lock across the commit.
    if (static_cast<int>(queue_.size()) + inserting_ >= opt_.max_queue)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              "the run queue is full (" + std::to_string(opt_.max_queue) + " queued); retry later"};
    ++inserting_;
  }
  r = new_record(sc, bytes, request_id, owner);
  std::string err;
  int code = 0;
  const bool stored = store_.insert(r, err, code);  // group commit with concurrent submissions
  {
    std::lock_guard lk(mu_);
    --inserting_;
    if (stored) {
      // Queued even if a drain began meanwhile: it is stored QUEUED, so the
      // next start runs it if these workers do not.
      auto a = std::make_shared<Active>();
      a->id = r.id;
      a->duration = sc.sim().duration();
      a->dt = sample_period(sc);
      a->est_bytes = est_bytes;
      active_[r.id] = a;
      queue_.push_back(r.id);
      cv_.notify_one();
    }
  }
  if (!stored) {
    if (!request_id.empty())
      if (auto existing = store_.find_by_request_id(owner, request_id)) return same_request(*existing, out);
    // Nothing was stored; the server goes on serving reads and recovers when the disk does.
    if (code == kStoreFull)
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the data dir is full: the run was not stored (" + err + ")"};
    if (code == kStoreReadOnly || code == kStoreIoErr || code == kStoreCantOpen)
      return {grpc::StatusCode::UNAVAILABLE, "the data dir cannot be written: the run was not stored (" + err + ")"};
    return {grpc::StatusCode::UNAVAILABLE, "cannot store the run: " + err};
  }
  *out = to_proto(r);
  info(r.id, "QUEUED (" + sc.name() + (request_id.empty() ? "" : ", request_id " + request_id) + ")");
  v1::RunUpdate u = update_of(r);
  pub_.publish_update(u);
  submit_latency_.record(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_enter).count());
  return grpc::Status::OK;
}

RunRecord RunManager::new_record(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                                const std::string& owner) {
  RunRecord r;
  r.id = new_id();
  r.request_id = request_id;
  r.state = RunStateCode::kQueued;
  r.scenario = bytes;
  r.scenario_name = sc.name();
  r.create_time_ns = now_ns();
  r.owner = owner;
  std::tie(r.robot_kind, r.joint_count) = robot_of(sc);
  return r;
}

v1::Run RunManager::to_proto(const RunRecord& r) const {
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
  if (!r.sweep_id.empty()) {  // issue 19: a sample of a sweep
    o.set_sweep("sweeps/" + r.sweep_id);
    o.set_sweep_point(r.sweep_point);
    o.set_sweep_solver(r.sweep_solver);
  }
  double duration = 0.0;
  double sim_time = r.sim_time;
  {
    std::lock_guard lk(const_cast<std::mutex&>(mu_));
    auto it = active_.find(r.id);
    if (it != active_.end()) {
      duration = it->second->duration;
      if (r.state == RunStateCode::kRunning) sim_time = it->second->sim_time.load();
    }
  }
  if (duration <= 0) {
    v1::Scenario sc;
    if (sc.ParseFromString(r.scenario)) duration = sc.sim().duration();
  }
  o.set_sim_time(sim_time);
  o.set_progress(r.state == RunStateCode::kDone ? 1.0 : duration > 0 ? std::min(1.0, sim_time / duration) : 0.0);
  if (!r.summary.empty() && parse_stored(r.summary, *o.mutable_summary()) && o.summary().trajectory_format().empty())
    o.mutable_summary()->set_trajectory_format("planar/1");  // stored by a server that knew only planar robots
  return o;
}

grpc::Status RunManager::get(const std::string& name, v1::Run* out) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(name);
  *out = to_proto(*r);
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
  if (grpc::Status st = detail::parse_page(req.page_size(), req.page_token(), "ListRuns", size, before); !st.ok()) return st;
  if (!v1::Run::State_IsValid(req.state())) return {grpc::StatusCode::INVALID_ARGUMENT, "state: unknown value"};
  std::string sweep_id;  // issue 19: one sweep's samples
  if (!req.sweep().empty() && !parse_sweep_name(req.sweep(), sweep_id))
    return {grpc::StatusCode::INVALID_ARGUMENT, "sweep: must be \"sweeps/{id}\", got \"" + std::string(text::utf8_prefix(req.sweep(), 80)) + "\""};
  const auto rows = sweep_id.empty() ? store_.list(req.state(), before, size + 1)
                                     : store_.list_sweep_runs(sweep_id, req.state(), before, size + 1);
  if (rows.empty() && store_.last_code() == kStoreUnavailable) {  // issue 22: the database is down, not empty
    warn("", "ListRuns: the run store is unavailable (" + store_.last_error() + ")");
    return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable; retry"};
  }
  // A page ends early rather than go over the message limit (a summary holds
  // up to 256 events): every page stays readable.
  std::size_t taken = 0, bytes = 0;
  for (; taken < rows.size() && static_cast<int>(taken) < size; ++taken) {
    v1::Run run = to_proto(rows[taken]);
    const std::size_t b = run.ByteSizeLong() + 8;  // with its tag and length
    if (taken > 0 && bytes + b > kMaxReplyBytes) break;
    bytes += b;
    *out->add_runs() = std::move(run);
  }
  if (taken < rows.size()) out->set_next_page_token(std::to_string(rows[taken - 1].seq));
  return grpc::Status::OK;
}

grpc::Status RunManager::cancel(const std::string& name, v1::Run* out) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(name);
  if (opt_.shared_store && !is_terminal(r->state)) return cancel_replica(id, name, out);  // issue 22
  if (is_terminal(r->state))
    return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended (" + to_string(r->state) + ")"};
  auto ended = [&] {
    const auto rr = store_.get(id);
    return !rr || is_terminal(rr->state);
  };
  std::shared_ptr<Active> a;
  bool was_queued = false, already = false;
  // A run is stored QUEUED a moment before it is queued in memory (submit);
  // one that is in neither place has just ended.
  for (int i = 0; i < 100; ++i) {
    {
      std::lock_guard lk(mu_);
      auto it = active_.find(id);
      if (it != active_.end()) {
        a = it->second;
        already = a->cancel.exchange(true);
        a->wake();  // a running loop stops within its current step, pacing wait included
        if (!a->running && !already) {
          // Out of the queue at once, but still in active_ until its final
          // update is out: a WatchRun arriving meanwhile subscribes and gets
          // that update, instead of reading a store that still says QUEUED.
          was_queued = true;
          queue_.erase(std::remove(queue_.begin(), queue_.end(), id), queue_.end());
        }
        break;
      }
    }
    if (ended()) return {grpc::StatusCode::FAILED_PRECONDITION, name + " has already ended"};
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (!a) return {grpc::StatusCode::UNAVAILABLE, name + ": the run is not in the queue yet; retry"};
  if (was_queued && !store_.cancel_queued(id, now_ns())) {
    // Not stored as cancelled: keep the run where it was, and say so.
    const std::string why = store_.last_error();
    std::lock_guard lk(mu_);
    a->cancel = false;
    queue_.push_front(id);
    cv_.notify_one();
    return {grpc::StatusCode::UNAVAILABLE, name + ": the cancellation could not be stored (" + why + ")"};
  }
  if (was_queued) {
    info(id, "CANCELLED while queued");
    v1::RunUpdate u;
    if (auto rr = store_.get(id)) {
      u = update_of(*rr);
    } else {  // stored, but not readable back: the update says what was stored
      u.set_run_id(id);
      u.set_state(v1::Run::CANCELLED);
      u.mutable_event()->set_kind("cancelled");
    }
    pub_.publish_update(u);
    a->broadcast(u);
    {
      std::lock_guard lk(mu_);
      active_.erase(id);
    }
    if (!a->sweep_id.empty()) sweep_sample_changed(a->sweep_id, id);  // issue 19
  } else {
    // Running, or being cancelled by another call: the loop stops within one
    // step, the other call stores it; wait briefly so the answer is final.
    for (int i = 0; i < 500 && (a->running || (already && !ended())); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (already && !a->running && !ended())
      return {grpc::StatusCode::UNAVAILABLE, name + ": a concurrent cancellation did not complete; retry"};
    info(id, already ? "cancel requested again" : "cancel requested while running");
  }
  return get(name, out);
}

grpc::Status RunManager::watch(const std::string& name, double max_rate, std::shared_ptr<Watcher>& w,
                               std::optional<v1::RunUpdate>& final_update) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_name(name);
  if (!(max_rate >= 0) || !std::isfinite(max_rate))
    return {grpc::StatusCode::INVALID_ARGUMENT, "max_rate: must be a finite number >= 0"};
  const double rate = max_rate == 0 ? 50.0 : max_rate;
  {
    std::lock_guard lk(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) {
      auto& a = it->second;
      w = std::make_shared<Watcher>(stride_for(rate, a->dt), opt_.watch_buffer_bytes);
      std::lock_guard alk(a->mu);
      a->watchers.emplace_back(w, rate);
      ++a->watchers_version;
      if (a->last.run_id().empty()) {
        v1::RunUpdate u;
        u.set_run_id(id);
        u.set_state(a->running ? v1::Run::RUNNING : v1::Run::QUEUED);
        u.mutable_event()->set_kind(a->running ? "running" : "queued");
        w->push_update(u);
      } else {
        w->push_update(a->last);
      }
      return grpc::Status::OK;
    }
  }
  auto r = store_.get(id);
  if (!r) return store_failure(name);
  if (opt_.shared_store && !is_terminal(r->state)) {
    // Issue 22: a run another replica executes (or none yet): its updates come from the store.
    w = std::make_shared<Watcher>(1, opt_.watch_buffer_bytes);
    watch_remote(id, w, *r);
    return grpc::Status::OK;
  }
  final_update = update_of(*r);
  return grpc::Status::OK;
}

void RunManager::unwatch(const std::string& name, const std::shared_ptr<Watcher>& w) {
  std::string id;
  if (!parse_run_name(name, id)) return;
  if (opt_.shared_store) unwatch_remote(id, w);  // issue 22
  std::lock_guard lk(mu_);
  auto it = active_.find(id);
  if (it == active_.end()) return;
  std::lock_guard alk(it->second->mu);
  auto& ws = it->second->watchers;
  ws.erase(std::remove_if(ws.begin(), ws.end(), [&](const auto& p) { return p.first == w; }), ws.end());
  ++it->second->watchers_version;
}

grpc::Status RunManager::finished_record(const std::string& name, RunRecord& rec) {
  std::string id;
  if (!parse_run_name(name, id)) return bad_name(name);
  auto r = store_.get(id);
  if (!r) return store_failure(name);
  if (!is_terminal(r->state))
    return {grpc::StatusCode::FAILED_PRECONDITION,
            name + " is " + to_string(r->state) + ": results are available once it has ended"};
  rec = *r;
  return grpc::Status::OK;
}

}  // namespace capture::server
