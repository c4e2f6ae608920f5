// The sinks the run loops hand their output to inside the server: pacing,
// cancellation and the wall-clock budget at every step, the trajectory in
// chunks to the store (fenced by the run's lease in replica mode), events
// as updates, and samples to the fan-out.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "core/spatial/dynamics.h"
#include "scenario/scenario_io.h"
#include "server/active_run.h"
#include "server/fanout/fan_out.h"
#include "server/store.h"

namespace capture::server {

/// A trajectory chunk of `a`, fenced by its lease when it has one (replica
/// mode); a lost lease sets a.lost. False: not stored.
bool store_chunk(Store& store, ActiveRun& a, int index, const std::string& csv);

/// What both run loops' sinks share. Base: SimulationSink (planar) or
/// spatial::SpatialSink.
template <class Base>
class RunSinkCommon : public Base {
 public:
  /// sample_dt [s]: the simulated time between the samples the loop hands
  /// over (planar: every step, dt; spatial: every row, the output period).
  RunSinkCommon(ActiveRun& a, Store& store, FanOut& fan, double realtime_factor, double sample_dt, std::string header,
                double publish_rate, int chunk_rows, double budget_s);

  /// Pacing, cancellation and the wall-clock budget; false: the loop stops.
  bool on_step(double t) override;
  bool stopped() const { return a_.cancel.load() || a_.interrupt.load() || a_.lost.load(); }
  void on_event(const Event& e) override;

  /// line_ (one CSV row, no newline) into the stored trajectory.
  void store_line();
  /// Unpaced runs race ahead of the wall clock (hundreds of simulated seconds
  /// per second): their stream is capped at the publish rate in wall time
  /// too, since no reader can use more. Paced runs publish on simulated time.
  bool wall_due();
  void flush_chunk();
  int chunk_index() const { return chunk_index_; }
  bool over_budget() const { return over_budget_; }
  bool chunk_failed() const { return chunk_failed_; }
  const std::string& pending() const { return buf_; }
  v1::RunUpdate& update() { return update_; }

 protected:
  ActiveRun& a_;
  Store& store_;
  FanOut& fan_;
  SampleFanOut samples_;  ///< the WatchRun side of the live samples
  io::Pacer pacer_;
  int chunk_rows_;
  int pub_stride_;
  long step_ = 0;  ///< samples handed over so far (planar: steps; spatial: rows)
  int rows_ = 0, chunk_index_ = 0;
  std::string buf_, line_;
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
};

/// The planar run loop's sink: CSV chunks to the store, decimated samples
/// (of every step's state) to DDS and watchers, events as updates.
class RunSink : public RunSinkCommon<SimulationSink> {
 public:
  RunSink(ActiveRun& a, Store& store, FanOut& fan, const Scenario& sc, double publish_rate, int chunk_rows,
          double budget_s);
  void on_state(const Sample& s) override;
  void on_sample(const Sample& s) override;
  /// The final sample, if decimation skipped it.
  void publish_last();

 private:
  const Sample* last_ = nullptr;
};

/// The spatial run loop's sink: the rows of the spatial trajectory.csv
/// (io::append_spatial_csv_row, the writer capture-sim's SpatialCsvSink
/// uses) to the store; live samples are rows (the spatial engine hands over
/// no per-step state), decimated to the publish rate, with the bodies' world
/// poses. A row goes out live when the next one arrives (or the run ends), so
/// the final one carries the final phase (CAPTURED after a hold). Allocates
/// nothing per row but the WatchRun copy, as the planar sink.
class SpatialRunSink : public RunSinkCommon<spatial::SpatialSink> {
 public:
  SpatialRunSink(ActiveRun& a, Store& store, FanOut& fan, const spatial::SpatialScenario& sc, bool pose, double sample_dt,
                 double publish_rate, int chunk_rows, double budget_s);
  /// The simulator whose summary tells the phase (captured) at each row.
  void set_simulator(const spatial::SpatialSimulator* sim) { sim_ = sim; }
  void on_sample(const spatial::SpatialSample& s) override;
  /// The final row, always published (its phase from the run's summary).
  void publish_last(const spatial::SpatialSummary& s);

 private:
  void emit(bool final_row);
  /// forward_kinematics at the pending row's configuration [p; quat; q].
  void frames();

  const spatial::SpatialModel& model_;
  spatial::SpatialWorkspace ws_;
  bool pose_;
  bool grasp_;  ///< the grasp columns (capture.grasp_model set)
  int wheels_;  ///< attitude_control: the wheel columns
  const spatial::SpatialSimulator* sim_ = nullptr;
  spatial::VecQ q_;
  LinkFrames frames_;
  spatial::SpatialSample pending_;
  Phase pending_phase_ = Phase::kApproach;
  bool have_pending_ = false;
  double peak_ = 0.0;  ///< [N m] max |T| over the rows since the last published one
};

}  // namespace capture::server
