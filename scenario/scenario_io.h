// The conversion layer between capture.v1 messages and the core:
// JSON parsing (protobuf's JSON utilities), validation with field paths,
// conversion to core::Scenario, and the result files (trajectory.csv,
// summary.json) that capture-sim writes and the server will serve.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "core/simulator.h"

namespace capture::io {

/// One rejection: the field path (`robot.links[2].mass`) and the rule broken.
struct FieldError {
  std::string field;
  std::string rule;
  std::string to_string() const { return field + ": " + rule; }
};

/// Scenario limits: they cap the work of one run.
struct Limits {
  static constexpr int kMaxLinks = capture::kMaxLinks;
  static constexpr double kMinDt = 1e-5;            ///< [s]
  static constexpr double kMaxDt = 0.05;            ///< [s]
  static constexpr double kMaxDuration = 3600.0;    ///< [s]
  static constexpr double kMaxSteps = 1e7;          ///< duration / dt
  static constexpr double kMaxOutputRows = 1e6;     ///< duration * output_rate
  static constexpr double kMinRealtimeFactor = 0.01;  ///< slowest pacing (0 = unpaced is allowed too)
  static constexpr double kMaxRealtimeFactor = 1e3;
  static constexpr std::size_t kMaxNameLength = 128;
};

/// Parses the canonical proto3 JSON of a capture.v1.Scenario. Unknown fields
/// and unknown enum values are errors. Returns false and fills `error`.
bool parse_scenario_json(const std::string& json, v1::Scenario& out, FieldError& error);

/// Every problem found (empty when valid).
std::vector<FieldError> validate(const v1::Scenario& s);

/// Converts a validated scenario, applying the documented defaults.
Scenario to_core(const v1::Scenario& s);

/// Reads and parses a scenario file (no validation). False with a message
/// naming the file and, for bad JSON, the field.
bool load_scenario_file(const std::string& path, v1::Scenario& out, std::string& error);

/// Reads a file; false with the OS error in `error`.
bool read_file(const std::string& path, std::string& out, std::string& error);

/// Shortest decimal form that parses back to the same double.
void append_double(std::string& out, double v);

/// The trajectory.csv header for n joints.
std::string csv_header(int n);

/// Paces a run: simulated time advances at `factor` times the wall clock
/// (0: unpaced). Call wait_until(t) before simulating time t, or, to wait
/// interruptibly (the server: cancel, drain, budget), wait yourself until due(t).
class Pacer {
 public:
  explicit Pacer(double factor = 0.0) : factor_(factor) {}
  void wait_until(double t_sim);
  /// The steady-clock instant at which simulated time t_sim is due (the
  /// first call starts the clock); time_point::min() when unpaced.
  std::chrono::steady_clock::time_point due(double t_sim);
  double factor() const { return factor_; }

 private:
  double factor_;
  double wall_start_ = -1.0;
};

/// Writes trajectory rows to a FILE as they come (the CLI's sink).
class CsvSink : public SimulationSink {
 public:
  explicit CsvSink(std::FILE* f, int n);
  void on_sample(const Sample& s) override;
  void on_event(const Event& e) override;
  bool on_step(double t) override;
  /// Pacing: simulated time runs at `factor` times the wall clock (0: unpaced).
  void set_realtime_factor(double factor);
  const std::vector<Event>& events() const { return events_; }

 private:
  std::FILE* f_;
  std::string line_;
  std::vector<Event> events_;
  Pacer pacer_;
};

/// Appends one CSV row (no newline) for a sample.
void append_csv_row(std::string& line, const Sample& s);

v1::RunSummary to_proto(const Summary& s, const Scenario& sc);
/// Deterministic JSON (snake_case names, every field printed).
std::string summary_json(const v1::RunSummary& s);
/// Canonical JSON of any message (snake_case names, indented): scenario.json, sweep.json.
std::string message_json(const google::protobuf::Message& m);
bool parse_summary_json(const std::string& json, v1::RunSummary& out, std::string& error);

}  // namespace capture::io
