#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <set>

#include "dds/live.h"
#include "server/convert.h"
#include "server/publisher.h"

namespace capture::server {
namespace {

capture_v1_RunStateKind to_dds(v1::Run::State s) {
  switch (s) {
    case v1::Run::QUEUED: return capture_v1_QUEUED;
    case v1::Run::RUNNING: return capture_v1_RUNNING;
    case v1::Run::DONE: return capture_v1_DONE;
    case v1::Run::FAILED: return capture_v1_FAILED;
    case v1::Run::CANCELLED: return capture_v1_CANCELLED;
    default: return capture_v1_STATE_UNSPECIFIED;
  }
}

class DdsPublisher : public LivePublisher {
 public:
  DdsPublisher(std::unique_ptr<dds::Participant> p, bool reliable, int retained_runs)
      : p_(std::move(p)), retained_(static_cast<std::size_t>(retained_runs < 1 ? 1 : retained_runs)) {
    dds::QosOptions q;
    q.state_reliable = reliable;
    state_writer_ = p_->make_state_writer(q);
    frames_writer_ = p_->make_frames_writer(q);
    event_writer_ = p_->make_event_writer();
  }
  bool ok() const { return state_writer_ > 0 && frames_writer_ > 0 && event_writer_ > 0; }

  void publish_state(const std::string& run_id, const Sample& s) override {
    capture_v1_RunState m{};
    dds::to_dds(run_id, s, m);
    m.attempt = attempt_of(run_id);
    dds_write(state_writer_, &m);  // best effort: a slow reader never blocks the run
  }

  /// A spatial row: the RunState (v1.1 members; run_state.idl) then the RunFrames
  /// of the same (run_id, t), on the same QoS. Nothing is allocated: the
  /// messages and the frames' storage (3.8 KiB) are on the stack, the joint
  /// sequences point into `s`.
  void publish_spatial_state(const std::string& run_id, const spatial::SpatialSample& s, Phase phase,
                             double reaction_torque_peak, const LinkFrames& frames) override {
    capture_v1_RunState m{};
    dds::to_dds(run_id, s, phase, reaction_torque_peak, m);
    m.attempt = attempt_of(run_id);
    dds_write(state_writer_, &m);

    std::array<capture_v1_BodyPose, LinkFrames::kMax> bodies;
    const int n = frames.count < 0 ? 0 : frames.count > LinkFrames::kMax ? LinkFrames::kMax : frames.count;
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) bodies[i].position[k] = frames.position[i][k];
      for (int k = 0; k < 4; ++k) bodies[i].quat[k] = frames.quat[i][k];
    }
    capture_v1_RunFrames f{};
    dds::copy_bounded(f.run_id, run_id);
    f.t = s.t;
    f.bodies._maximum = f.bodies._length = static_cast<uint32_t>(n);
    f.bodies._buffer = n > 0 ? bodies.data() : nullptr;
    f.bodies._release = false;
    f.parent._maximum = f.parent._length = static_cast<uint32_t>(n);
    f.parent._buffer = n > 0 ? const_cast<std::int16_t*>(frames.parent.data()) : nullptr;
    f.parent._release = false;
    dds_write(frames_writer_, &f);
  }

  void publish_update(const v1::RunUpdate& u) override {
    capture_v1_RunEvent m{};
    dds::copy_bounded(m.run_id, u.run_id());
    m.state = to_dds(u.state());
    m.t = u.event().t();
    dds::copy_bounded(m.kind, u.event().kind());
    m.value = u.event().value();
    dds::copy_bounded(m.detail, u.event().detail());
    m.captured = u.captured();
    m.capture_time = u.capture_time();
    m.max_abs_reaction_torque = u.max_abs_reaction_torque();
    m.base_attitude_drift = u.base_attitude_drift();
    dds::copy_bounded(m.failure, u.failure());
    m.held = u.held();
    m.capture_lost_time = u.capture_lost_time();
    m.attempt = u.attempt();
    {
      std::lock_guard lk(mu_);
      dds_write(event_writer_, &m);
    }
    if (is_terminal(u.state())) ended(u.run_id());
  }

  /// The attempt each sample of the run carries (RunState.attempt).
  void run_started(const std::string& run_id, const v1::Scenario&, int attempt) override {
    std::lock_guard lk(amu_);
    attempts_[run_id] = attempt;
  }
  void run_finished(const std::string& run_id) override {
    std::lock_guard lk(amu_);
    attempts_.erase(run_id);
  }

 private:
  /// The retention bound: run `id` has ended (its terminal update is written). It joins
  /// the ended runs (once: a run's end published again keeps its place); the oldest
  /// past the bound leaves them and its instances are unregistered, unless it runs
  /// here again. At a run's end, never in its loop: allocates.
  void ended(const std::string& id) {
    std::string old;
    {
      std::lock_guard lk(emu_);
      if (!ended_set_.insert(id).second) return;
      ended_.push_back(id);
      if (ended_.size() <= retained_) return;
      old = std::move(ended_.front());
      ended_.pop_front();
      ended_set_.erase(old);
    }
    {
      std::lock_guard lk(amu_);
      if (attempts_.count(old) > 0) return;  // started again here: its instances are live
    }
    unregister(old);
  }

  /// Unregisters run `id`'s instance on the three writers (a writer that never
  /// wrote it sends its readers an unregister they ignore).
  void unregister(const std::string& id) {
    capture_v1_RunState st{};
    dds::copy_bounded(st.run_id, id);
    dds_unregister_instance(state_writer_, &st);
    capture_v1_RunFrames f{};
    dds::copy_bounded(f.run_id, id);
    dds_unregister_instance(frames_writer_, &f);
    capture_v1_RunEvent e{};
    dds::copy_bounded(e.run_id, id);
    std::lock_guard lk(mu_);
    dds_unregister_instance(event_writer_, &e);
  }

  /// A lookup, no allocation (the run loop's thread; the map changes at a run's start and end only).
  int attempt_of(const std::string& run_id) {
    std::lock_guard lk(amu_);
    auto it = attempts_.find(run_id);
    return it == attempts_.end() ? 0 : it->second;
  }
  std::mutex amu_;
  std::map<std::string, int, std::less<>> attempts_;  ///< runs this replica executes -> their attempt (amu_)
  std::unique_ptr<dds::Participant> p_;
  dds_entity_t state_writer_ = 0, frames_writer_ = 0, event_writer_ = 0;
  std::mutex mu_;
  const std::size_t retained_;               ///< DdsOptions::retained_runs
  std::mutex emu_;                           ///< guards ended_ and ended_set_
  std::deque<std::string> ended_;            ///< the retained ended runs, in the order they ended (emu_)
  std::set<std::string, std::less<>> ended_set_;  ///< the same, to find one (emu_)
};

}  // namespace

std::unique_ptr<LivePublisher> make_dds_publisher(const DdsOptions& opt, std::string& error) {
  auto p = dds::Participant::create(opt.domain, opt.config_xml, error);
  if (!p) return nullptr;
  auto pub = std::make_unique<DdsPublisher>(std::move(p), opt.state_reliable, opt.retained_runs);
  if (!pub->ok()) {
    error = "cannot create DDS writers";
    return nullptr;
  }
  return pub;
}

}  // namespace capture::server
