// The conversion layer between capture.v1 messages and the core:
// JSON parsing (protobuf's JSON utilities), validation with field paths,
// conversion to core::Scenario, and the result files (trajectory.csv,
// summary.json) that capture-sim writes and the server will serve.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"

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
  /// Stored bytes of one run's trajectory, as estimated by estimated_run_bytes.
  static constexpr double kMaxRunBytes = 256.0 * 1024 * 1024;
  /// A CSV value's widest form: shortest round-trip double ("-2.2250738585072014e-308") and its separator.
  static constexpr int kCsvValueBytes = 25;
  /// Serialized scenario: a valid one is ~2 KB; the cap keeps every stored run
  /// readable through GetRun (4 MiB message limit) whatever fields are added later.
  static constexpr std::size_t kMaxScenarioBytes = 64 * 1024;
  /// Errors reported per scenario; the rest are counted in one last entry.
  static constexpr std::size_t kMaxErrors = 100;
  /// [m] solver.length_scale (URDF robots, task POSE): a rotation of 1 rad counts as this many metres.
  static constexpr double kMinLengthScale = 1e-3;
  static constexpr double kMaxLengthScale = 1e3;
};

/// [-] solver.reaction_sigma_threshold when absent, URDF robots (planar robots:
/// SolverOptions{}.reaction_sigma_threshold = 0.1). The threshold is relative to
/// the Frobenius norm of R; with r = 3 moment rows a well-conditioned 7-joint arm
/// (robots/servicer_7dof.urdf) sits at sigma(R P) / |R| ~ 0.03-0.07, so 0.1 would
/// damp it from t = 0 and let the reaction moment grow (~10 N m).
constexpr double kSpatialReactionSigmaThreshold = 0.01;
/// solver.reaction_acceleration_ratio's default for URDF robots: near an
/// algorithmic singularity the LSE step is at most sqrt(1 + 1^2) = 1.41 times
/// the LS step's |qdd| (docs/solvers.md "Near an algorithmic singularity").
constexpr double kSpatialReactionAccelerationRatio = 1.0;
/// [s] URDF robots, LSEI: the braking horizon of a joint's position limits when
/// its velocity limit or its acceleration bounds are absent (JointLimits::braking_time).
constexpr double kDefaultBrakingTime = 0.5;

/// Parses the canonical proto3 JSON of a capture.v1.Scenario. Unknown fields,
/// unknown enum names, duplicated keys and nested arrays are errors (unknown
/// enum numbers are validate's). Returns false and fills `error`.
bool parse_scenario_json(const std::string& json, v1::Scenario& out, FieldError& error);

/// The same strict JSON parse, for any message (sweep files).
bool parse_json_strict(const std::string& json, google::protobuf::Message& out, FieldError& error);

/// Wire-level checks of any message, recursively: no unknown fields (a binary
/// message keeps them, and they would be stored and echoed) and every enum a
/// known value (proto3 keeps unknown numbers). Field paths start with
/// `prefix`; an unknown field is named by its number ("robot.999"). `skip`, a
/// field of `m` itself, is not walked.
void check_wire(const google::protobuf::Message& m, std::vector<FieldError>& out, const std::string& prefix = "",
                const google::protobuf::FieldDescriptor* skip = nullptr);

/// Every problem found (empty when valid), at most Limits::kMaxErrors of them
/// plus one that counts the rest.
std::vector<FieldError> validate(const v1::Scenario& s);
/// The same, and what loading assumed (URDF robots; docs/robots.md) into `warnings`.
std::vector<FieldError> validate(const v1::Scenario& s, std::vector<FieldError>& warnings);

/// sim.output_rate when absent: 100 Hz, or every step when 10 ms is not a whole number of steps.
double default_output_rate(double dt);

/// An upper bound of the bytes a run's trajectory.csv takes (as stored by the
/// server, or written by capture-sim): rows from sim.duration, sim.dt and the
/// output rate (one row per output period, the first and the last), columns
/// from the link count, Limits::kCsvValueBytes per value. For a scenario
/// whose sim fields are valid.
double estimated_run_bytes(const v1::Scenario& s);

/// Converts a validated scenario, applying the documented defaults.
Scenario to_core(const v1::Scenario& s);
/// capture.* with the documented defaults, for both engines (to_core, to_spatial).
CaptureOptions to_capture_options(const v1::Capture& cap);
/// solver.* with the documented defaults, for both engines; attitude_recovery
/// is to_core's (planar only), length_scale is read here (URDF robots only).
SolverOptions to_solver_options(const v1::Solver& sol);

/// Reads and parses a scenario file (no validation). False with a message
/// naming the file and, for bad JSON, the field.
bool load_scenario_file(const std::string& path, v1::Scenario& out, std::string& error);

/// `s` made safe to print on a terminal or in a log line: control characters
/// (C0, DEL, C1: ESC starts a terminal sequence, U+009B is CSI) and
/// backslashes escaped (\n, \t, \\, \x1b, \u009b), bytes that are not UTF-8
/// as \xNN. `json`: the body of a JSON string instead (quotes escaped too,
/// \u00NN, U+FFFD for bytes that are not UTF-8).
std::string escape_control(std::string_view s, bool json = false);

/// The offset of the first byte of `s` that does not start a well-formed UTF-8
/// sequence (overlong forms, surrogates and code points past U+10FFFF count as
/// malformed), or std::string_view::npos when all of `s` is UTF-8.
std::size_t invalid_utf8_at(std::string_view s);
/// Input documents (scenarios, sweeps, summaries, URDF files) are at most 8 MiB.
inline constexpr std::size_t kMaxInputFileBytes = std::size_t{8} << 20;
/// Result tables a client reads back (trajectory.csv) are at most 1 GiB.
inline constexpr std::size_t kMaxResultFileBytes = std::size_t{1} << 30;
/// Reads a regular file (links resolved) of at most `max_bytes`; false with
/// the reason in `error`, the path quoted with its control bytes escaped
/// (/dev/zero, a FIFO or a folder is refused, never read).
bool read_file(const std::string& path, std::string& out, std::string& error,
               std::size_t max_bytes = kMaxInputFileBytes);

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
/// The RunSummary fields 48-58 from either engine's figures.
void fill_uncertainty(const UncertaintyFigures& u, v1::RunSummary& p);
/// Deterministic JSON (snake_case names, every field printed).
std::string summary_json(const v1::RunSummary& s);
/// Canonical JSON of any message (snake_case names, indented): scenario.json, sweep.json.
std::string message_json(const google::protobuf::Message& m);
bool parse_summary_json(const std::string& json, v1::RunSummary& out, std::string& error);

// ------------------------------------------------------------ spatial robots

/// A URDF robot (robot.urdf or robot.urdf_file set), as opposed to the planar one.
bool is_spatial(const v1::Scenario& s);

/// Where robot.urdf_file is looked up after the scenario file's folder, in
/// this order: `flag` if non-empty (capture-sim --robots), env CAPTURE_ROBOTS,
/// the source tree's robots/ (compiled in), /usr/share/capture/robots.
std::string robots_dir(const std::string& flag = "");

/// Replaces robot.urdf_file by the file's text in robot.urdf (nothing to do
/// without urdf_file). The path must be relative with no ".." component; it
/// is looked up in `scenario_dir`, then in `library_dir` (if non-empty); the
/// file found, symlinks resolved, must stay inside the folder it was found
/// in, be a regular file and hold at most urdf_io::kMaxUrdfBytes. False with
/// an error naming robot.urdf_file and the rule.
bool resolve_urdf_file(v1::Scenario& s, const std::string& scenario_dir, const std::string& library_dir, FieldError& error);

/// The POSE columns appended to a spatial row: ee_qw..qz, ee_wx..wz,
/// target_qw..qz, target_wx..wz, err_rot, err_wrot.
inline constexpr int kSpatialPoseColumns = 16;
/// The grasp columns appended last (capture.grasp_model set): grasp_fx..grasp_tz, body_x..z,
/// body_qw..qz, body_vx..vz, body_wx..wz.
inline constexpr int kSpatialGraspColumns = 19;
/// Columns of a spatial row (43 + 4 n, kSpatialPoseColumns more for a POSE run, kSpatialGraspColumns more for a grasp).
/// wheels: attitude_control's wheel count, two columns each (wheel<i>_speed, wheel<i>_torque) appended last.
inline constexpr int spatial_columns(int n, bool pose = false, bool grasp = false, int wheels = 0) {
  return 43 + 4 * n + (pose ? kSpatialPoseColumns : 0) + (grasp ? kSpatialGraspColumns : 0) + 2 * wheels;
}
/// True when the scenario's trajectory.csv carries the POSE columns: a URDF
/// robot's closed loop (FREE_SHAPE, PARAMETRIC) with capture.task POSE.
bool spatial_pose_columns(const v1::Scenario& s);
/// True when the scenario's trajectory.csv carries the grasp columns (after the POSE ones): a URDF
/// robot's closed loop with capture.grasp_model other than NONE.
bool spatial_grasp_columns(const v1::Scenario& s);
/// The same for a converted scenario.
bool spatial_grasp_columns(const spatial::SpatialScenario& sc);
/// The wheels whose columns the scenario's trajectory.csv carries after all others: attitude_control's
/// (its wheels, or the 3 default ones); 0 without the section.
int spatial_wheel_columns(const v1::Scenario& s);
/// The same for a converted scenario.
int spatial_wheel_columns(const spatial::SpatialScenario& sc);

/// The spatial trajectory.csv header for n moving joints (trajectory_format
/// "spatial/1"); pose: with the POSE columns at the end.
std::string spatial_csv_header(int n, bool pose = false, bool grasp = false, int wheels = 0);
/// One row (no newline); pose: the POSE columns too (the header's choice).
void append_spatial_csv_row(std::string& line, const spatial::SpatialSample& s, bool pose = false, bool grasp = false,
                            int wheels = 0);

/// The model of a URDF robot as the scenario asks for it: robot.urdf loaded
/// with robot.mount, robot.joint_losses applied. warnings (optional): what
/// loading assumed, each "robot.urdf: <element>: <what was done>" (or
/// "robot.joint_losses...: ..."). Errors as urdf_io::load_urdf's.
bool load_robot(const v1::Robot& robot, spatial::SpatialModel& model, std::vector<FieldError>& errors,
                std::vector<FieldError>* warnings = nullptr);

/// Converts a validated URDF scenario (robot.urdf inline) for the core.
/// Throws std::invalid_argument naming the field (robot.urdf,
/// robot.end_effector.link) if the scenario is not valid: validate first.
spatial::SpatialScenario to_spatial(const v1::Scenario& s);
/// attitude_control with the documented defaults (absent: disabled; no wheels listed: spatial::default_wheels()).
spatial::AttitudeControlOptions to_attitude_control(const v1::Scenario& s);

v1::RunSummary to_proto(const spatial::SpatialSummary& s, const spatial::SpatialScenario& sc);

/// Writes spatial rows to a FILE (the CLI's sink); pose: the POSE columns
/// (SpatialScenario: task kPose with a closed-loop method, spatial_pose_columns).
class SpatialCsvSink : public spatial::SpatialSink {
 public:
  SpatialCsvSink(std::FILE* f, int n, bool pose = false, bool grasp = false, int wheels = 0);
  /// The sink for a scenario's run: n and pose from it.
  SpatialCsvSink(std::FILE* f, const spatial::SpatialScenario& sc);
  void on_sample(const spatial::SpatialSample& s) override;
  void on_event(const Event& e) override { events_.push_back(e); }
  bool on_step(double t) override {
    pacer_.wait_until(t);
    return true;
  }
  void set_realtime_factor(double factor) { pacer_ = Pacer(factor); }

 private:
  std::FILE* f_;
  bool pose_ = false;
  bool grasp_ = false;  ///< the grasp columns (capture.grasp_model set)
  int wheels_ = 0;      ///< attitude_control: the wheel columns
  std::string line_;
  std::vector<Event> events_;
  Pacer pacer_;
};

}  // namespace capture::io
