// The paper's four cases (and their LS twins), from the shipped scenario
// files through the same path capture-sim takes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>

#include "scenario/scenario_io.h"

namespace capture {
namespace {

Scenario load(const std::string& name) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + name + ".json", text, err)) << err;
  v1::Scenario msg;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(text, msg, fe)) << fe.to_string();
  EXPECT_TRUE(io::validate(msg).empty());
  return io::to_core(msg);
}

/// Collects the CSV text and the events of a run.
struct TextSink : SimulationSink {
  std::string csv;
  std::vector<Event> events;
  void on_sample(const Sample& s) override {
    io::append_csv_row(line, s);
    csv += line + "\n";
    line.clear();
  }
  void on_event(const Event& e) override { events.push_back(e); }
  std::string line;
};

const std::map<std::string, Summary>& results() {
  static const auto* r = [] {
    auto* m = new std::map<std::string, Summary>;
    for (const char* t : {"t1_45deg", "t2_0deg"})
      for (const char* meth : {"parametric", "free_shape"})
        for (const char* s : {"lse", "ls"}) {
          const std::string name = std::string("paper_") + t + "_" + meth + "_" + s;
          Simulator sim(load(name));
          SimulationSink sink;
          (*m)[name] = sim.run(sink);
        }
    return m;
  }();
  return *r;
}

TEST(PaperCases, AllFourAreCapturedWithinToleranceWithoutReaction) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_lse";
      const Summary& s = results().at(name);
      SCOPED_TRACE(name);
      EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
      ASSERT_TRUE(s.captured);
      EXPECT_LE(s.capture_position_error, 1e-3);
      EXPECT_LE(s.capture_velocity_error, 1e-3);
      EXPECT_LT(s.max_abs_reaction_torque, 1e-6);
      EXPECT_LT(s.base_attitude_drift, 1e-6);
      // The run ends after the hold.
      EXPECT_NEAR(s.final_time, s.capture_time + 1.0, 1e-9);
      // Free-floating invariants hold along the controlled motion too.
      EXPECT_LT(s.linear_momentum_drift, 1e-9);
      EXPECT_LT(s.angular_momentum_drift, 1e-9);
    }
}

TEST(PaperCases, LeastSquaresShowsClearReactionAndAttitudeDrift) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_ls";
      const Summary& s = results().at(name);
      SCOPED_TRACE(name);
      EXPECT_TRUE(s.captured);
      EXPECT_GT(s.max_abs_reaction_torque, 0.1);
      EXPECT_GT(s.base_attitude_drift, 0.01);
    }
}

TEST(PaperCases, FreeShapeCapturesEarlierThanParametric) {
  for (const char* t : {"t1_45deg", "t2_0deg"}) {
    const std::string base = std::string("paper_") + t + "_";
    EXPECT_LT(results().at(base + "free_shape_lse").capture_time, results().at(base + "parametric_lse").capture_time);
  }
}

TEST(PaperCases, ParametricCapturesWhenTheTargetReachesTheCapturePoint) {
  for (const char* t : {"t1_45deg", "t2_0deg"}) {
    const Summary& s = results().at(std::string("paper_") + t + "_parametric_lse");
    EXPECT_NEAR(s.capture_time, 6.0, 0.05);
  }
}

TEST(PaperCases, SameScenarioGivesTheSameBits) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  TextSink a, b;
  Simulator(sc).run(a);
  Simulator(sc).run(b);
  EXPECT_GT(a.csv.size(), 10000u);
  EXPECT_EQ(a.csv, b.csv);
}

TEST(PaperCases, CsvNumbersRoundTrip) {
  Scenario sc = load("paper_t2_0deg_parametric_lse");
  sc.sim.duration = 1.0;
  TextSink a;
  Simulator(sc).run(a);
  std::size_t pos = 0, fields = 0;
  while (pos < a.csv.size()) {
    std::size_t end = a.csv.find_first_of(",\n", pos);
    const std::string tok = a.csv.substr(pos, end - pos);
    const double v = std::strtod(tok.c_str(), nullptr);
    std::string again;
    io::append_double(again, v);
    ASSERT_EQ(again, tok);
    pos = end + 1;
    ++fields;
  }
  EXPECT_GT(fields, 1000u);
}

/// Digital control: torque held over the control period. The reaction is
/// null only at the sampling instants; attitude drift is first order in the
/// period, so it halves when the period halves.
TEST(PaperCases, DigitalControlDriftHalvesWithThePeriod) {
  double drift[3];
  int k = 0;
  for (double rate : {50.0, 100.0, 200.0}) {
    Scenario sc = load("paper_t1_45deg_parametric_lse");
    sc.sim.control_rate = rate;
    SimulationSink sink;
    const Summary s = Simulator(sc).run(sink);
    EXPECT_TRUE(s.captured) << to_string(s.outcome) << ": " << s.failure.data();
    EXPECT_GT(s.max_abs_reaction_torque, 1e-6);  // not hidden between samples
    drift[k++] = s.base_attitude_drift;
  }
  EXPECT_NEAR(drift[0] / drift[1], 2.0, 0.3) << drift[0] << " " << drift[1];
  EXPECT_NEAR(drift[1] / drift[2], 2.0, 0.3) << drift[1] << " " << drift[2];
}

/// The target line 0.3 m below-right of the end-effector at 45 degrees,
/// with free-shape, drives the reference robot into a singularity. The
/// policy: events, no NaN, and either completion or FAILED with a reason.
TEST(PaperCases, SingularApproachFollowsThePolicy) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  // The 45-degree line mirrored to the other side of the end-effector.
  sc.target.position0_world = Vector2d(1.25, 0.0) + 0.3 * Vector2d(std::sqrt(0.5), -std::sqrt(0.5)) -
                              0.6 * Vector2d(std::sqrt(0.5), std::sqrt(0.5));
  TextSink sink;
  Simulator sim(sc);
  const Summary& s = sim.run(sink);
  EXPECT_NE(s.outcome, Outcome::kRunning);
  if (s.outcome == Outcome::kFailed) EXPECT_GT(std::strlen(s.failure.data()), 10u);
  EXPECT_EQ(sink.csv.find("nan"), std::string::npos);
  EXPECT_EQ(sink.csv.find("inf"), std::string::npos);
  bool singular_event = false;
  for (const Event& e : s.events)
    singular_event |= e.kind == EventKind::kReactionSingularityEnter || e.kind == EventKind::kTaskSingularityEnter;
  EXPECT_TRUE(singular_event);
}

// ---- issue 13, items 1, 2 and 8 (capture lost, dds at rest, reaction_torque_peak) ----
namespace outputs13 {

/// Keeps every live state (on_state: every step) and every row (on_sample).
struct KeepSink : SimulationSink {
  std::vector<Sample> states, rows;
  void on_state(const Sample& s) override { states.push_back(s); }
  void on_sample(const Sample& s) override { rows.push_back(s); }
};

const Event* find_event(const Summary& s, EventKind k) {
  for (const Event& e : s.events)
    if (e.kind == k) return &e;
  return nullptr;
}

}  // namespace outputs13

/// Item 1: the paper's four cases hold within the default band (twice the
/// tolerances) for the whole hold: held, no capture_lost, hold errors inside.
TEST(PaperCases, PaperCasesAreHeldWithinTheBand) {
  for (const char* t : {"t1_45deg", "t2_0deg"})
    for (const char* meth : {"parametric", "free_shape"}) {
      const std::string name = std::string("paper_") + t + "_" + meth + "_lse";
      SCOPED_TRACE(name);
      const Summary& s = results().at(name);
      ASSERT_TRUE(s.captured);
      EXPECT_TRUE(s.held);
      EXPECT_EQ(outputs13::find_event(s, EventKind::kCaptureLost), nullptr);
      EXPECT_EQ(s.capture_lost_time, 0.0);
      EXPECT_GE(s.hold_max_position_error, s.capture_position_error);
      EXPECT_LE(s.hold_max_position_error, 2e-3);
      EXPECT_LE(s.hold_max_velocity_error, 2e-3);
    }
}

/// Item 1: the mirrored 45-degree line crosses an algorithmic singularity and
/// ends its hold ~7 mm off. It is captured, COMPLETED after the hold time, but
/// not held: a capture_lost event at the first state (of every step) whose
/// error leaves the band, and the final row stays in HOLD.
TEST(PaperCases, SingularApproachLosesTheCapture) {
  Scenario sc = load("paper_t1_45deg_free_shape_lse");
  sc.target.position0_world = Vector2d(1.25, 0.0) + 0.3 * Vector2d(std::sqrt(0.5), -std::sqrt(0.5)) -
                              0.6 * Vector2d(std::sqrt(0.5), std::sqrt(0.5));
  outputs13::KeepSink sink;
  const Summary s = Simulator(sc).run(sink);
  const double band_pos = 2.0 * sc.capture.position_tolerance, band_vel = 2.0 * sc.capture.velocity_tolerance;
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_FALSE(s.held);
  EXPECT_NEAR(s.final_time, s.capture_time + sc.capture.hold, 1e-9);  // the hold time is kept
  const Event* lost = outputs13::find_event(s, EventKind::kCaptureLost);
  ASSERT_NE(lost, nullptr);
  EXPECT_GT(lost->t, s.capture_time);
  EXPECT_EQ(lost->t, s.capture_lost_time);
  EXPECT_NE(std::strstr(lost->detail.data(), "hold band"), nullptr) << lost->detail.data();
  // The event's error is the one that left its band.
  EXPECT_TRUE((lost->value == s.capture_lost_position_error && lost->value > band_pos) ||
              (lost->value == s.capture_lost_velocity_error && lost->value > band_vel))
      << lost->value;
  // Independently, from the states: the first one after capture outside the band.
  double first_out = -1, max_pos = 0;
  for (const Sample& x : sink.states) {
    if (x.t < s.capture_time) continue;
    max_pos = std::max(max_pos, x.err_pos);
    if (first_out < 0 && (x.err_pos > band_pos || x.err_vel > band_vel)) first_out = x.t;
  }
  EXPECT_EQ(first_out, s.capture_lost_time);
  EXPECT_EQ(max_pos, s.hold_max_position_error);
  EXPECT_GT(s.hold_max_position_error, 5e-3);  // the review's ~7.2 mm
  ASSERT_FALSE(sink.rows.empty());
  EXPECT_EQ(sink.rows.back().phase, Phase::kHold);
  EXPECT_GT(sink.rows.back().err_pos, band_pos);
  // A band wide enough for what the hold met: held, the same run otherwise.
  sc.capture.hold_position_band = 1.01 * s.hold_max_position_error;
  sc.capture.hold_velocity_band = 1.01 * s.hold_max_velocity_error;
  outputs13::KeepSink wide_sink;
  const Summary wide = Simulator(sc).run(wide_sink);
  EXPECT_TRUE(wide.held);
  EXPECT_EQ(outputs13::find_event(wide, EventKind::kCaptureLost), nullptr);
  EXPECT_EQ(wide.hold_max_position_error, s.hold_max_position_error);
  EXPECT_EQ(wide_sink.rows.back().phase, Phase::kCaptured);
}

/// Item 2: at rest (ds = 0), dds is the one-sided limit d|v|/dt -> |a_ee|,
/// checked against the end-effector velocities of the next two steps
/// (v(0) = 0: a = (4 v(h) - v(2h)) / (2h) + O(h^2)).
TEST(PaperCases, DdsAtRestIsTheEndEffectorAccelerationNorm) {
  for (const char* name : {"paper_t1_45deg_free_shape_lse", "paper_t2_0deg_free_shape_lse"}) {
    SCOPED_TRACE(name);
    Scenario sc = load(name);
    sc.sim.duration = 0.01;
    outputs13::KeepSink sink;
    Simulator(sc).run(sink);
    ASSERT_GE(sink.states.size(), 3u);
    const Sample& r0 = sink.rows.front();
    ASSERT_EQ(r0.ds, 0.0);
    const double h = sc.sim.dt;
    const Vector2d a = (4.0 * sink.states[1].ee_velocity - sink.states[2].ee_velocity) / (2.0 * h);
    EXPECT_NEAR(r0.dds, a.norm(), 1e-4 * a.norm());
    EXPECT_NEAR(r0.dds, 4.7, 0.3);
    // The next row is no longer at rest and continues from the limit.
    EXPECT_NEAR(sink.states[1].dds, r0.dds, 0.05 * r0.dds);
  }
}

/// Item 8, digital control: rows on the sampling instants show T ~ 0, the
/// peak column shows what the stages between them met, and the largest peak
/// is the summary's max |T| (the same set of stages, each in one row).
TEST(PaperCases, ReactionTorquePeakShowsTheBetweenSampleReaction) {
  Scenario sc = load("paper_t1_45deg_parametric_lse");
  sc.sim.control_rate = 50.0;
  sc.sim.output_rate = 50.0;  // every row on a sampling instant (but the last)
  sc.sim.duration = 3.0;
  outputs13::KeepSink sink;
  const Summary s = Simulator(sc).run(sink);
  ASSERT_NE(s.outcome, Outcome::kFailed) << s.failure.data();
  ASSERT_GT(sink.rows.size(), 100u);
  double max_peak = 0, max_row_T = 0;
  std::size_t above = 0;  // rows whose peak exceeds 1e-6 N m
  for (std::size_t i = 0; i < sink.rows.size(); ++i) {
    const Sample& r = sink.rows[i];
    max_peak = std::max(max_peak, r.reaction_torque_peak);
    EXPECT_GE(r.reaction_torque_peak, std::abs(r.reaction[0]));
    if (i == 0 || i + 1 == sink.rows.size()) continue;
    max_row_T = std::max(max_row_T, std::abs(r.reaction[0]));
    above += r.reaction_torque_peak > 1e-6;
  }
  EXPECT_LT(max_row_T, 1e-9);                   // the rows alone hide the reaction
  EXPECT_GT(above, sink.rows.size() / 2);       // the peak column shows it (the slow start stays below)
  EXPECT_EQ(sink.rows.front().reaction_torque_peak, std::abs(sink.rows.front().reaction[0]));
  EXPECT_EQ(max_peak, s.max_abs_reaction_torque);
  // The CSV row ends with it.
  EXPECT_EQ(io::csv_header(3).substr(io::csv_header(3).rfind(',') + 1), "reaction_torque_peak");
  std::string line;
  io::append_csv_row(line, sink.rows[5]);
  std::string last;
  io::append_double(last, sink.rows[5].reaction_torque_peak);
  EXPECT_EQ(line.substr(line.rfind(',') + 1), last);
}

/// Item 8, continuous control (LS: a clear reaction): peak >= |T| on every
/// row and every live state; the rows' peaks reach the summary's max |T|.
TEST(PaperCases, ReactionTorquePeakBoundsTheRowReaction) {
  Scenario sc = load("paper_t2_0deg_free_shape_ls");
  sc.sim.duration = 2.0;
  outputs13::KeepSink sink;
  const Summary s = Simulator(sc).run(sink);
  double max_peak = 0;
  for (const Sample& r : sink.rows) {
    EXPECT_GE(r.reaction_torque_peak, std::abs(r.reaction[0])) << r.t;
    max_peak = std::max(max_peak, r.reaction_torque_peak);
  }
  for (const Sample& x : sink.states) EXPECT_GE(x.reaction_torque_peak, std::abs(x.reaction[0])) << x.t;
  EXPECT_GT(max_peak, 0.1);
  EXPECT_EQ(max_peak, s.max_abs_reaction_torque);
}

}  // namespace
}  // namespace capture
