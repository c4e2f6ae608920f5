// capture-sim: run, validate and compare capture scenarios from files.
//
//   capture-sim run SCENARIO.json --out DIR [--realtime-factor X] [--robots DIR] [--mcap FILE]
//   capture-sim validate SCENARIO.json [--robots DIR] [--strict]  (warnings on stderr; --strict: they fail it)
//   capture-sim compare DIR...
//   capture-sim sweep SWEEP.json --out DIR [--index K] [--jobs N]
//   capture-sim sweep-merge DIR
//   capture-sim plot-sweep DIR --out FIGDIR [--x FIELD]...
//   capture-sim map SCENARIO --x MIN:MAX:N --y MIN:MAX:N --out DIR [--plane xy|xz|yz --at V]
//                   [--solvers LSE,LS] [--threshold T] [--jobs N] [--index K] [--trajectories]
//
// Exit status: 0 ok; 1 bad input (validation errors name the field and the
// rule); 2 the run ended FAILED (reason in summary.json and on stderr).
#include <algorithm>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "scenario/scenario_io.h"
#include "scenario/statistics.h"
#include "scenario/sweep.h"
#include "map.h"
#include "plot.h"
#include "ros2/run_mcap.h"

#include <google/protobuf/util/json_util.h>
#include <atomic>
#include <mutex>
#include <set>
#include <thread>

namespace fs = std::filesystem;
using namespace capture;

namespace {

/// Text from a file, a folder's name, a run or the command line, as the terminal gets it: C0, DEL and C1
/// controls (ESC starts a terminal sequence) and bytes that are not UTF-8 escaped (io::escape_control).
/// Every print of such text goes through it (docs/security.md "Data as log lines and terminal control").
std::string shown(std::string_view s) { return io::escape_control(s); }

/// Multi-line text (the statistics table): each line shown(), its line ends kept.
std::string shown_lines(std::string_view s) {
  std::string out;
  for (std::size_t pos = 0; pos < s.size();) {
    const std::size_t nl = s.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? s.size() : nl;
    out += shown(s.substr(pos, end - pos));
    if (nl != std::string_view::npos) out += '\n';
    pos = end + 1;
  }
  return out;
}

/// "held", "lost@<t>" (the capture left the hold band at t [s]) or "-"
/// (not captured, or the run ended before the hold time).
std::string hold_status(const v1::RunSummary& s) {
  if (s.held()) return "held";
  if (s.captured() && s.capture_lost_time() > 0) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "lost@%.4g", s.capture_lost_time());
    return buf;
  }
  return "-";
}

/// --robots: the robot library searched for robot.urdf_file after the scenario's folder.
std::string g_robots;

/// Loads, resolves and validates; the validation errors go to stderr. warnings (optional): what loading assumed.
bool load(const std::string& path, v1::Scenario& sc, std::vector<io::FieldError>* warnings = nullptr) {
  std::string err;
  if (!io::load_scenario_file(path, sc, err)) {
    std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
    return false;
  }
  if (io::FieldError fe; !io::resolve_urdf_file(sc, fs::path(path).parent_path().string(), io::robots_dir(g_robots), fe)) {
    std::cerr << shown(path) << ": " << io::escape_control(fe.to_string()) << "\n";
    return false;
  }
  std::vector<io::FieldError> local;
  const auto errors = io::validate(sc, warnings != nullptr ? *warnings : local);
  for (const auto& e : errors) std::cerr << shown(path) << ": " << io::escape_control(e.to_string()) << "\n";
  return errors.empty();
}

bool write_file(const fs::path& p, const std::string& s) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(s.data(), 1, s.size(), f) == s.size();
  return std::fclose(f) == 0 && ok;
}

/// trajectory.csv in `out` (created), buffered; null with a message on failure. keep false
/// (capture-sim map): the rows go to /dev/null (the run and its summary are the same).
std::FILE* open_csv(const std::string& out, fs::path& csv, bool keep = true) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "capture-sim: cannot create " << shown(out) << ": " << ec.message() << "\n";
    return nullptr;
  }
  csv = keep ? fs::path(out) / "trajectory.csv" : fs::path("/dev/null");
  std::FILE* f = std::fopen(csv.c_str(), "wb");
  if (!f) std::cerr << "capture-sim: cannot write " << shown(csv.string()) << "\n";
  return f;
}

/// summary.json, timing.json and scenario.json next to trajectory.csv.
bool write_results(const std::string& out, const v1::Scenario& msg, const v1::RunSummary& summary, double wall,
                   double simulated, std::int64_t stages) {
  std::string timing = "{\n  \"wall_seconds\": ";
  io::append_double(timing, wall);
  timing += ",\n  \"simulated_seconds\": ";
  io::append_double(timing, simulated);
  timing += ",\n  \"stages\": " + std::to_string(stages) + "\n}\n";
  if (!write_file(fs::path(out) / "summary.json", io::summary_json(summary)) || !write_file(fs::path(out) / "timing.json", timing) ||
      !write_file(fs::path(out) / "scenario.json", io::message_json(msg))) {
    std::cerr << "capture-sim: cannot write the summary in " << shown(out) << "\n";
    return false;
  }
  return true;
}

/// A URDF robot's run: open loop or closed loop (FREE_SHAPE,
/// PARAMETRIC); spatial trajectory.csv ("spatial/1").
int run_spatial_to_dir(const v1::Scenario& msg, const std::string& out, double rtf, v1::RunSummary& summary, bool quiet,
                       bool keep_csv) {
  spatial::SpatialScenario sc = io::to_spatial(msg);
  if (rtf >= 0) sc.sim.realtime_factor = rtf;
  fs::path csv;
  std::FILE* f = open_csv(out, csv, keep_csv);
  if (!f) return 1;
  std::vector<char> buf(1 << 20);
  std::setvbuf(f, buf.data(), _IOFBF, buf.size());
  const auto wall0 = std::chrono::steady_clock::now();
  spatial::SpatialSimulator sim(std::move(sc));
  io::SpatialCsvSink sink(f, sim.scenario());  // POSE runs: the POSE columns too
  sink.set_realtime_factor(sim.scenario().sim.realtime_factor);
  const spatial::SpatialSummary& s = sim.run(sink);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (std::fclose(f) != 0) {
    std::cerr << "capture-sim: error writing " << shown(csv.string()) << "\n";
    return 1;
  }
  summary = io::to_proto(s, sim.scenario());
  if (!write_results(out, msg, summary, wall, s.final_time, s.stages)) return 1;
  if (!quiet && sim.scenario().method == spatial::SpatialMethod::kOpenLoop)
    std::printf("%s: %s, OPEN_LOOP, %d joints, max|T|=%.3g N m, max|F|=%.3g N, attitude drift=%.3g rad, "
                "momentum drift=%.3g kg m/s, %.3g kg m^2/s\n",
                shown(msg.name()).c_str(), summary.outcome().c_str(), sim.scenario().model.n, s.max_abs_reaction_torque,
                s.max_abs_reaction_force, s.base_attitude_drift, s.linear_momentum_drift, s.angular_momentum_drift);
  else if (!quiet)
    std::printf("%s: %s, %s/%s, task %s, reaction %s, %d joints, captured=%s t_capture=%.4g s, hold=%s, "
                "max|T|=%.3g N m, max|F|=%.3g N, attitude drift=%.3g rad\n",
                shown(msg.name()).c_str(), summary.outcome().c_str(), summary.method().c_str(), summary.solver().c_str(),
                summary.task().c_str(), summary.reaction_axes().c_str(), sim.scenario().model.n,
                s.captured ? "yes" : "no", s.capture_time, hold_status(summary).c_str(), s.max_abs_reaction_torque,
                s.max_abs_reaction_force, s.base_attitude_drift);
  char lost_at[64];
  std::snprintf(lost_at, sizeof lost_at, "lost@%.6g s", s.grasp.lost_time);
  const bool rigid = sim.scenario().grasp.model == spatial::GraspModel::kRigid;
  char impulse[96] = "";
  if (rigid)
    std::snprintf(impulse, sizeof impulse, " impulse %.3g N s %.3g N m s,", s.grasp.linear_impulse.norm(),
                  s.grasp.angular_impulse.norm());
  if (!quiet && s.grasp.made)  // capture.grasp_model: the contact's figures
    std::printf("%s: grasp %s at t=%.4g s: |dv|=%.3g m/s |dw|=%.3g rad/s,%s %s %.3g J, peak |f|=%.3g N |n|=%.3g N m, "
                "%s\n",
                shown(msg.name()).c_str(), summary.grasp_model().c_str(), s.grasp.time, s.grasp.relative_velocity.norm(),
                s.grasp.relative_omega.norm(), impulse, rigid ? "energy lost" : "damper loss", s.grasp.energy_lost,
                s.grasp.peak_force, s.grasp.peak_torque, s.grasp.lost ? lost_at : "held to the end");
  if (!quiet && s.grasp.made && sim.scenario().attitude.enabled) {  // attitude_control: the wheels' figures
    const spatial::WheelFigures& w = s.wheels;
    char rest[64] = "not at rest";
    if (w.at_rest) std::snprintf(rest, sizeof rest, "at rest %.4g s after contact", w.time_to_rest);
    std::printf("%s: %s, wheels: %s, peak attitude error %.3g rad, peak wheel momentum %.3g of %.3g N m s, peak "
                "torque %.3g of %.3g N m, %d saturation events\n",
                shown(msg.name()).c_str(), spatial::to_string(sim.scenario().post_capture.method), rest, w.peak_attitude_error,
                w.peak_wheel_momentum, w.wheel_momentum_capacity, w.peak_wheel_torque, w.wheel_torque_capacity,
                w.saturation_events);
  }
  if (s.outcome == Outcome::kFailed) {
    if (!quiet) std::cerr << shown(msg.name()) << ": run FAILED: " << shown(s.failure.data()) << "\n";
    return 2;
  }
  return 0;
}

/// Runs one scenario into `out` (trajectory.csv, summary.json, timing.json).
/// Returns 0, 1 (I/O error) or 2 (the run FAILED); fills `summary`.
int run_to_dir(const v1::Scenario& msg, const std::string& out, double rtf, v1::RunSummary& summary, bool quiet,
               bool keep_csv = true) {
  if (io::is_spatial(msg)) return run_spatial_to_dir(msg, out, rtf, summary, quiet, keep_csv);
  Scenario sc = io::to_core(msg);
  if (rtf >= 0) sc.sim.realtime_factor = rtf;
  fs::path csv;
  std::FILE* f = open_csv(out, csv, keep_csv);
  if (!f) return 1;
  std::vector<char> buf(1 << 20);
  std::setvbuf(f, buf.data(), _IOFBF, buf.size());
  const auto wall0 = std::chrono::steady_clock::now();
  Simulator sim(sc);
  io::CsvSink sink(f, sc.model.n());
  sink.set_realtime_factor(sc.sim.realtime_factor);
  const Summary& s = sim.run(sink);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (std::fclose(f) != 0) {
    std::cerr << "capture-sim: error writing " << shown(csv.string()) << "\n";
    return 1;
  }
  summary = io::to_proto(s, sc);
  if (!write_results(out, msg, summary, wall, s.final_time, s.stages)) return 1;
  if (!quiet)
    std::printf("%s: %s, %s/%s, captured=%s t_capture=%.4g s, hold=%s, max|T|=%.3g N m, attitude drift=%.3g rad\n",
                shown(msg.name()).c_str(), summary.outcome().c_str(), summary.method().c_str(), summary.solver().c_str(),
                s.captured ? "yes" : "no", s.capture_time, hold_status(summary).c_str(), s.max_abs_reaction_torque,
                s.base_attitude_drift);
  if (s.outcome == Outcome::kFailed) {
    if (!quiet) std::cerr << shown(msg.name()) << ": run FAILED: " << shown(s.failure.data()) << "\n";
    return 2;
  }
  return 0;
}

/// --mcap: the result folder as an MCAP file of ROS 2 messages (ros2/run_mcap.h).
int write_mcap(const std::string& out, const std::string& mcap) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string err;
  ros2::McapStats st;
  if (!ros2::write_run_mcap(out, mcap, err, &st)) {
    std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
    return 1;
  }
  const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s: MCAP, %zu rows, %zu messages, %zu bytes, written in %.1f ms\n", shown(mcap).c_str(), st.rows, st.messages,
              st.bytes, ms);
  return 0;
}

int cmd_run(const std::string& file, const std::string& out, double rtf, const std::string& mcap) {
  v1::Scenario msg;
  if (!load(file, msg)) return 1;
  if (std::string err; !mcap.empty() && !ros2::check_mcap_path(mcap, err)) {  // before the run, not after it
    std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
    return 1;
  }
  if (!std::isnan(rtf)) {  // given: the override obeys the scenario's rule (sim.realtime_factor)
    v1::Scenario paced = msg;
    paced.mutable_sim()->set_realtime_factor(rtf);
    const auto errors = io::validate(paced);
    for (const auto& e : errors) std::cerr << "--realtime-factor: " << shown(e.to_string()) << "\n";
    if (!errors.empty()) return 1;
  }
  if (msg.name().empty()) msg.set_name(file);
  v1::RunSummary summary;
  const int rc = run_to_dir(msg, out, rtf, summary, false);
  if (rc == 1 || mcap.empty()) return rc;
  if (const int mrc = write_mcap(out, mcap); mrc != 0) return mrc;
  return rc;  // a FAILED run's files (and its MCAP) are written too
}

// ------------------------------------------------------------------ sweeps

std::string point_dir(const std::string& out, long k) {
  char b[32];
  std::snprintf(b, sizeof b, "%06ld", k);
  return (fs::path(out) / "points" / b).string();
}

bool load_sweep(const std::string& file, v1::Sweep& sw) {
  std::string text, err;
  if (!io::read_file(file, text, err)) {
    std::cerr << "capture-sim: " << shown(err) << "\n";
    return false;
  }
  io::FieldError fe;
  if (!io::parse_json_strict(text, sw, fe)) {
    std::cerr << shown(file) << ": invalid sweep JSON: " << io::escape_control(fe.to_string()) << "\n";
    return false;
  }
  return true;
}

/// The folder of run (k, solver j): points/00000k, or points/00000k/<label> with Sweep.solvers.
std::string run_dir(const v1::Sweep& sw, const std::string& out, long k, int j) {
  const std::string d = point_dir(out, k);
  return sw.solvers_size() == 0 ? d : (fs::path(d) / io::sweep_solver_label(sw, j)).string();
}

/// Runs point k into its folder (with point.json: the index and values),
/// once per solver of Sweep.solvers (each in its own subfolder).
/// keep_csv false (capture-sim map): no trajectory.csv, the summaries only.
std::vector<v1::RunSummary> run_point(const v1::Sweep& sw, long k, const std::string& out, bool keep_csv = true) {
  fs::create_directories(point_dir(out, k));
  const auto values = io::sweep_point(sw, k);
  std::string pj = "{\"index\": " + std::to_string(k) + ", \"values\": [";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) pj += ", ";
    io::append_double(pj, values[i]);
  }
  write_file(fs::path(point_dir(out, k)) / "point.json", pj + "]}\n");
  std::vector<v1::RunSummary> results;
  for (int j = 0; j < io::sweep_solver_count(sw); ++j) {
    v1::Scenario sc;
    v1::RunSummary& s = results.emplace_back();
    const std::string dir = run_dir(sw, out, k, j);
    fs::create_directories(dir);
    if (io::valid_point_scenario(sw, k, j, sc, s)) {
      if (run_to_dir(sc, dir, 0.0, s, true, keep_csv) == 1) s.set_outcome("IO_ERROR");
      continue;
    }
    write_file(fs::path(dir) / "summary.json", io::summary_json(s));
  }
  return results;
}

/// Every run's summary of a sweep folder (a run without one: `missing`, and
/// outcome MISSING in the csv rows, when `csv` is given).
std::vector<io::PointResult> gather(const v1::Sweep& sw, const std::string& out, std::string* csv, long& missing) {
  const long n = io::sweep_size(sw);
  const int ns = io::sweep_solver_count(sw);
  std::vector<io::PointResult> results;
  for (long k = 0; k < n; ++k) {
    const auto values = io::sweep_point(sw, k);
    for (int j = 0; j < ns; ++j) {
      std::string text, err;
      v1::RunSummary s;
      if (!io::read_file((fs::path(run_dir(sw, out, k, j)) / "summary.json").string(), text, err) ||
          !io::parse_summary_json(text, s, err)) {
        s.set_outcome("MISSING");
        ++missing;
      } else {
        results.push_back({k, j, s});
      }
      if (csv) *csv += io::sweep_csv_row(sw, k, j, values, s) + "\n";
    }
  }
  return results;
}

int merge(const v1::Sweep& sw, const std::string& out) {
  const long n = io::sweep_size(sw);
  const int ns = io::sweep_solver_count(sw);
  std::string csv = io::sweep_csv_header(sw) + "\n";
  long missing = 0;
  const std::vector<io::PointResult> results = gather(sw, out, &csv, missing);
  const v1::SweepStatistics st = io::sweep_statistics(sw, results);
  if (!write_file(fs::path(out) / "sweep.csv", csv) ||
      !write_file(fs::path(out) / "statistics.json", io::statistics_json(st))) {
    std::cerr << "capture-sim: cannot write " << shown(out) << "/sweep.csv, statistics.json\n";
    return 1;
  }
  std::printf("%s", shown_lines(io::statistics_table(st)).c_str());  // failure reasons come from summary files
  if (ns > 1) std::printf("%s/sweep.csv: %ld points x %d solvers, %ld missing runs\n", shown(out).c_str(), n, ns, missing);
  else std::printf("%s/sweep.csv: %ld points, %ld missing\n", shown(out).c_str(), n, missing);
  std::printf("%s/statistics.json\n", shown(out).c_str());
  return missing ? 1 : 0;
}

/// Runs the points of `sw` on `jobs` threads, skipping those with skip[k] set.
void run_points(const v1::Sweep& sw, const std::string& out, int jobs, const std::vector<bool>& skip, bool keep_csv) {
  const long n = io::sweep_size(sw);
  std::atomic<long> next{0};
  std::vector<std::thread> pool;
  for (int j = 0; j < std::max(1, jobs); ++j)
    pool.emplace_back([&] {
      for (long k; (k = next++) < n;)
        if (skip.empty() || !skip[static_cast<std::size_t>(k)]) run_point(sw, k, out, keep_csv);
    });
  for (auto& t : pool) t.join();
}

int cmd_sweep(const std::string& file, const std::string& out, long index, int jobs) {
  v1::Sweep sw;
  if (!load_sweep(file, sw)) return 1;
  const auto errors = io::prepare_sweep(sw, fs::path(file).parent_path().string(), io::robots_dir(g_robots));
  for (const auto& e : errors) std::cerr << shown(file) << ": " << shown(e.to_string()) << "\n";
  if (!errors.empty()) return 1;
  const long n = io::sweep_size(sw);
  if (index >= n) {
    std::cerr << "capture-sim: --index " << index << " is out of range: the sweep has " << n << " points (0.." << n - 1 << ")\n";
    return 1;
  }
  fs::create_directories(out);
  // The expanded sweep (base inlined, seed, parameters) goes with the results.
  const fs::path recorded = fs::path(out) / "sweep.json";
  if (index < 0 || !fs::exists(recorded)) write_file(recorded, io::message_json(sw));
  if (index >= 0) {
    const auto results = run_point(sw, index, out);
    bool io_error = false;
    for (std::size_t j = 0; j < results.size(); ++j) {
      const auto& s = results[j];
      if (sw.solvers_size() > 0) std::printf("point %ld %s: %s captured=%s\n", index,
                                             io::sweep_solver_label(sw, static_cast<int>(j)).c_str(),
                                             s.outcome().c_str(), s.captured() ? "yes" : "no");
      else std::printf("point %ld: %s captured=%s\n", index, s.outcome().c_str(), s.captured() ? "yes" : "no");
      io_error |= s.outcome() == "IO_ERROR";
    }
    return io_error ? 1 : 0;
  }
  run_points(sw, out, jobs, {}, true);
  return merge(sw, out);
}

int cmd_plot(const std::vector<std::string>& dirs, const std::string& out) {
  std::vector<plot::RunFiles> runs(dirs.size());
  std::string err;
  for (std::size_t i = 0; i < dirs.size(); ++i)
    if (!plot::load_run(dirs[i], runs[i], err)) {
      std::cerr << "capture-sim: " << shown(err) << "\n";
      return 1;
    }
  std::set<std::string> used;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const auto& r = runs[i];
    // One subfolder per run, named after its folder unless that would leave --out or clash.
    const std::string base = r.label.empty() || r.label == "." || r.label == ".." ? "run" : r.label;
    std::string sub = base;
    for (int k = 2; !used.insert(sub).second; ++k) sub = base + "_" + std::to_string(k);
    const std::string d = dirs.size() == 1 ? out : (fs::path(out) / sub).string();
    if (!plot::render_run(r, d, err)) {
      std::cerr << "capture-sim: " << shown(err) << "\n";
      return 1;
    }
    std::printf("%s: strobe, abscissa, joints, capture_error (.png, .svg) in %s\n", shown(r.label).c_str(), shown(d).c_str());
  }
  if (runs.size() > 1) {
    if (!plot::render_comparison(runs, out, err)) {
      std::cerr << "capture-sim: " << shown(err) << "\n";
      return 1;
    }
    std::printf("comparison: %s/compare.png, compare.svg\n", shown(out).c_str());
  }
  return 0;
}

/// DIR/sweep.json, checked as `sweep` checks a sweep file (its point count bounds what is read).
bool load_recorded_sweep(const std::string& dir, v1::Sweep& sw) {
  const std::string file = (fs::path(dir) / "sweep.json").string();
  if (!load_sweep(file, sw)) return false;
  const auto errors = io::prepare_sweep(sw, dir, io::robots_dir(g_robots));
  for (const auto& e : errors) std::cerr << shown(file) << ": " << io::escape_control(e.to_string()) << "\n";
  return errors.empty();
}

/// plot-sweep: the campaign figures of a sweep folder (plot.h render_campaign).
int cmd_plot_sweep(const std::string& dir, const std::string& fig, std::vector<std::string> scatter) {
  v1::Sweep sw;
  if (!load_recorded_sweep(dir, sw)) return 1;
  long missing = 0;
  const auto results = gather(sw, dir, nullptr, missing);
  if (scatter.empty()) scatter = {"max_abs_reaction_torque", "base_attitude_drift"};
  std::string err;
  if (!plot::render_campaign(sw, results, scatter, fig, err)) {
    std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
    return 1;
  }
  std::printf("%s: campaign_histograms", shown(fig).c_str());
  for (const auto& y : scatter) std::printf(", campaign_scatter_%s", shown(y).c_str());
  std::printf(" (.png, .svg) from %zu runs%s\n", results.size(),
              missing ? (", " + std::to_string(missing) + " missing").c_str() : "");
  return 0;
}

int cmd_sweep_merge(const std::string& out) {
  v1::Sweep sw;
  if (!load_recorded_sweep(out, sw)) return 1;
  return merge(sw, out);
}

// ------------------------------------------------------------------ maps

/// The summary of run (k, j) of a sweep folder; false when it has none (not run yet).
bool read_run_summary(const v1::Sweep& sw, const std::string& out, long k, int j, v1::RunSummary& s) {
  std::string text, err;
  return io::read_file((fs::path(run_dir(sw, out, k, j)) / "summary.json").string(), text, err) &&
         io::parse_summary_json(text, s, err);
}

struct MapOptions {
  std::string x, y, plane, solvers = "LSE,LS";
  double at = 0;
  bool has_at = false;  // --at given
  double threshold = 1e-9;
  long index = -1;
  int jobs = 1;
  bool trajectories = false;
};

/// capture-sim map: a GRID sweep of target.position over a plane (client/map.h, docs/maps.md),
/// resumable (points with every summary are not run again), then map.csv, map.json and the figures.
int cmd_map(const std::string& file, const std::string& out, const MapOptions& o) {
  map::Request rq;
  std::string err;
  bool ok = map::parse_axis("--x", o.x, rq.x, err);
  if (!ok) std::cerr << "capture-sim: " << shown(err) << "\n";
  if (!map::parse_axis("--y", o.y, rq.y, err)) {
    std::cerr << "capture-sim: " << shown(err) << "\n";
    ok = false;
  }
  if (!map::parse_solvers(o.solvers, rq.solvers, err)) {
    std::cerr << "capture-sim: " << shown(err) << "\n";
    ok = false;
  }
  if (!ok) return 1;
  rq.plane = o.plane;
  rq.has_at = o.has_at;
  rq.at = o.at;
  rq.threshold = o.threshold;
  v1::Scenario msg;
  if (!load(file, msg)) return 1;
  if (msg.name().empty()) msg.set_name(fs::path(file).stem().string());
  map::Map m;
  std::vector<std::string> errors;
  if (!map::make_map(msg, rq, m, errors)) {
    for (const auto& e : errors) std::cerr << "capture-sim: " << io::escape_control(e) << "\n";
    return 1;
  }
  const v1::Sweep& sw = m.sweep;
  const long n = io::sweep_size(sw);
  const int ns = io::sweep_solver_count(sw);
  if (o.index >= n) {
    std::cerr << "capture-sim: --index " << o.index << " is out of range: the map has " << n << " cells (0.." << n - 1 << ")\n";
    return 1;
  }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "capture-sim: cannot create " << shown(out) << ": " << ec.message() << "\n";
    return 1;
  }
  // The recorded sweep: a folder of another map (or sweep) is refused, not mixed with this one.
  const fs::path recorded = fs::path(out) / "sweep.json";
  const std::string sweep_text = io::message_json(sw);
  if (fs::exists(recorded)) {
    std::string text;
    if (!io::read_file(recorded.string(), text, err) || text != sweep_text) {
      std::cerr << "capture-sim: --out " << shown(out) << " holds another map or sweep (its sweep.json differs from this map's): "
                << "choose another folder, or remove it\n";
      return 1;
    }
  } else if (!write_file(recorded, sweep_text)) {
    std::cerr << "capture-sim: cannot write " << shown(recorded.string()) << "\n";
    return 1;
  }
  if (o.index >= 0) {  // one cell, as a Kubernetes Indexed Job completion; a later map call gathers
    const auto results = run_point(sw, o.index, out, o.trajectories);
    bool io_error = false;
    for (std::size_t j = 0; j < results.size(); ++j) {
      std::printf("cell %ld %s: %s captured=%s\n", o.index, m.solvers[j].c_str(), results[j].outcome().c_str(),
                  results[j].captured() ? "yes" : "no");
      io_error |= results[j].outcome() == "IO_ERROR";
    }
    return io_error ? 1 : 0;
  }
  std::vector<bool> done(static_cast<std::size_t>(n), false);
  long resumed = 0;
  for (long k = 0; k < n; ++k) {
    bool all = true;
    for (int j = 0; j < ns && all; ++j) {
      v1::RunSummary s;
      all = read_run_summary(sw, out, k, j, s) && s.outcome() != "IO_ERROR";
    }
    done[static_cast<std::size_t>(k)] = all;
    resumed += all;
  }
  const auto wall0 = std::chrono::steady_clock::now();
  run_points(sw, out, o.jobs, done, o.trajectories);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // sweep.csv and statistics.json, as capture-sim sweep leaves them (plot-sweep, sweep-merge read the folder too).
  const int merged = merge(sw, out);
  std::vector<map::Cell> cells;
  long missing = 0;
  for (long k = 0; k < n; ++k)
    for (int j = 0; j < ns; ++j) {
      v1::RunSummary s;
      const bool have = read_run_summary(sw, out, k, j, s);
      missing += !have;
      cells.push_back(map::cell(m, sw.base(), k, j, have ? &s : nullptr));
    }
  if (!write_file(fs::path(out) / "map.csv", map::map_csv(m, cells)) ||
      !write_file(fs::path(out) / "map.json", map::map_json(m, missing))) {
    std::cerr << "capture-sim: cannot write " << shown(out) << "/map.csv, map.json\n";
    return 1;
  }
  std::printf("%s/map.csv: %zu x %zu cells x %d solvers, %ld runs in %.1f s (--jobs %d)%s, %ld missing\n", shown(out).c_str(),
              m.xs.size(), m.ys.size(), ns, (n - resumed) * ns, wall, o.jobs,
              resumed ? (", " + std::to_string(resumed) + " cells already run").c_str() : "", missing);
  if (const int rs = map::region_solver(m); rs >= 0) {
    long in = 0;
    for (const auto& c : cells) in += c.solver == rs && c.reactionless;
    std::printf("%s reactionless (captured, peak |T| <= %g N m) in %ld of %ld cells\n", m.solvers[rs].c_str(), m.threshold, in, n);
  }
  std::printf("%s/map.json\n", shown(out).c_str());
  // The figures: as capture-sim plot draws them; without gnuplot the map files stand alone.
  std::vector<plot::Script> scripts;
  if (!map::map_scripts(m, cells, scripts, err)) {  // a label gnuplot must not see: nothing drawn
    std::cerr << "capture-sim: figures: " << io::escape_control(err) << "\n";
    return 1;
  }
  if (!plot::gnuplot_available()) {
    std::cerr << "capture-sim: figures skipped: gnuplot is not on PATH (Debian package gnuplot-nox); "
              << shown(out) << "/map.csv and map.json are written\n";
    return merged == 0 && missing == 0 ? 0 : 1;
  }
  for (int j = 0; j < ns; ++j)
    if (!plot::write_plot_file((fs::path(out) / map::map_data(j)).string(), map::map_data_text(m, cells, j), err)) {
      std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
      return 1;
    }
  if (!plot::write_plot_file((fs::path(out) / map::kMapRegionData).string(), map::map_region_text(m, cells), err) ||
      !plot::write_plot_file((fs::path(out) / map::kMapMarksData).string(), map::map_marks_text(m), err) ||
      !plot::write_plot_file((fs::path(out) / map::kMapArmData).string(), map::map_arm_text(m), err) ||
      !plot::write_plot_file((fs::path(out) / map::kMapReachData).string(), map::map_reach_text(m), err)) {
    std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
    return 1;
  }
  for (const auto& sc : scripts)
    if (!plot::render_script(out, sc, err)) {
      std::cerr << "capture-sim: " << io::escape_control(err) << "\n";
      return 1;
    }
  std::printf("%s:", shown(out).c_str());
  for (std::size_t i = 0; i < scripts.size(); ++i) std::printf("%s %s", i ? "," : "", scripts[i].name.c_str());
  std::printf(" (.png, .svg)\n");
  return merged == 0 && missing == 0 ? 0 : 1;
}

int cmd_compare(const std::vector<std::string>& dirs) {
  // final_base_rate is the signed omega [rad/s] of a planar run but |omega| of
  // a spatial one ("spatial/1"): two columns, the second only when a spatial
  // run is listed (a planar-only table is unchanged).
  std::vector<std::pair<std::string, v1::RunSummary>> runs;
  int rc = 0;
  for (const auto& d : dirs) {
    std::string text, err;
    v1::RunSummary s;
    if (!io::read_file((fs::path(d) / "summary.json").string(), text, err) || !io::parse_summary_json(text, s, err)) {
      std::cerr << "capture-sim: " << shown(d) << ": " << shown(err) << "\n";
      rc = 1;
      continue;
    }
    runs.emplace_back(d, std::move(s));
  }
  const auto spatial = [](const v1::RunSummary& s) { return s.trajectory_format() == "spatial/1"; };
  const bool any_spatial = std::any_of(runs.begin(), runs.end(), [&](const auto& r) { return spatial(r.second); });
  std::printf("%-34s %-10s %-10s %-5s %8s %-12s %11s %11s %11s %11s %9s %11s", "run", "method", "solver", "capt",
              "t_cap[s]", "hold", "e_pos[m]", "e_vel[m/s]", "max|T|[Nm]", "drift[rad]", "path[m]", "w_end[r/s]");
  if (any_spatial) std::printf(" %13s", "|w|_end[r/s]");
  std::printf(" %11s\n", "travel[rad]");
  for (const auto& [d, s] : runs) {
    std::printf("%-34s %-10s %-10s %-5s %8.3f %-12s %11.3g %11.3g %11.3g %11.3g %9.3f ", shown(fs::path(d).filename().string()).c_str(),
                shown(s.method()).c_str(), shown(s.solver()).c_str(), s.captured() ? "yes" : "no", s.capture_time(),
                hold_status(s).c_str(), s.capture_position_error(), s.capture_velocity_error(),
                s.max_abs_reaction_torque(), s.base_attitude_drift(), s.ee_path_length());
    if (!spatial(s)) std::printf("%11.3g", s.final_base_rate());
    else std::printf("%11s", "-");
    if (any_spatial) {
      if (spatial(s)) std::printf(" %13.3g", s.final_base_rate());
      else std::printf(" %13s", "-");
    }
    std::printf(" %11.4f%s\n", s.joint_travel(), s.outcome() == "COMPLETED" ? "" : ("  " + shown(s.outcome())).c_str());
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capture-sim: free-floating reactionless capture simulator"};
  app.require_subcommand(1);
  std::string file, out, mcap;
  double rtf = std::nan("");  // not given
  auto* run = app.add_subcommand("run", "run a scenario, write trajectory.csv, summary.json, timing.json");
  run->add_option("scenario", file, "scenario JSON (capture.v1.Scenario)")->required();
  run->add_option("--out", out, "result folder")->required();
  run->add_option("--realtime-factor", rtf, "override sim.realtime_factor (0: unpaced, else [0.01, 1000]; 1: wall clock)");
  const char* robots_help = "robot library searched for robot.urdf_file after the scenario's folder "
                            "(default: $CAPTURE_ROBOTS, else the shipped robots/)";
  run->add_option("--robots", g_robots, robots_help);
  run->add_option("--mcap", mcap, "also write the run as an MCAP file of ROS 2 messages (Foxglove; docs/ros2.md)");
  auto* val = app.add_subcommand("validate", "report every problem of a scenario");
  val->add_option("scenario", file)->required();
  val->add_option("--robots", g_robots, robots_help);
  bool strict = false;
  val->add_flag("--strict", strict, "warnings (what loading the URDF assumed) fail the validation (exit 1)");
  std::vector<std::string> dirs;
  auto* cmp = app.add_subcommand("compare", "side-by-side table of result folders");
  cmp->add_option("dirs", dirs)->required();
  long index = -1;
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  auto* sweep = app.add_subcommand("sweep", "run a parameter sweep: one folder per point and sweep.csv");
  sweep->add_option("sweep", file, "sweep JSON (capture.v1.Sweep)")->required();
  sweep->add_option("--out", out, "result folder")->required();
  sweep->add_option("--index", index, "run only point K (a Kubernetes Indexed Job completion)")->check(CLI::NonNegativeNumber);
  sweep->add_option("--jobs", jobs, "points run in parallel")->check(CLI::Range(1, 1024));
  sweep->add_option("--robots", g_robots, robots_help);
  auto* smerge = app.add_subcommand("sweep-merge", "gather the points of a sweep folder into sweep.csv");
  smerge->add_option("dir", out)->required();
  auto* plotc = app.add_subcommand("plot", "the paper's figures of result folders (and a comparison of several)");
  std::vector<std::string> plot_dirs;
  plotc->add_option("dirs", plot_dirs, "result folders (trajectory.csv, summary.json, scenario.json)")->required();
  plotc->add_option("--out", out, "figure folder")->required();
  auto* psweep = app.add_subcommand("plot-sweep", "a campaign's figures: histograms, and scatter plots against the swept parameters");
  std::string sweep_dir;
  std::vector<std::string> scatter;
  psweep->add_option("dir", sweep_dir, "sweep folder (sweep.json, points/)")->required();
  psweep->add_option("--out", out, "figure folder")->required();
  psweep->add_option("--y", scatter,
                     "figures scattered against every swept parameter (default: max_abs_reaction_torque "
                     "base_attitude_drift; also capture_time, max_abs_ddq, time_saturated, "
                     "estimation_position_error_at_capture, and of grasp runs grasp_peak_force, grasp_peak_torque, "
                     "grasp_linear_impulse, contact_energy_lost)");
  MapOptions mo;
  mo.jobs = jobs;
  auto* mapc = app.add_subcommand("map", "a reactionless capture map: the target's start position over a plane, "
                                          "each cell run per solver (map.csv, map.json, heat maps; docs/maps.md)");
  mapc->add_option("scenario", file, "scenario JSON (capture.v1.Scenario)")->required();
  mapc->add_option("--x", mo.x, "the plane's first axis: MIN:MAX:N (target position at t = 0 [m], N >= 2)")->required();
  mapc->add_option("--y", mo.y, "the plane's second axis: MIN:MAX:N")->required();
  mapc->add_option("--plane", mo.plane, "URDF robots: xy (default), xz or yz (--x, --y: its two axes in that order)")
      ->check(CLI::IsMember({"xy", "xz", "yz"}));
  mapc->add_option("--at", mo.at, "URDF robots: the third coordinate [m] (default: the scenario target's)");
  mapc->add_option("--solvers", mo.solvers, "comma-separated: LSE, LS, LSEI, WEIGHTED (default LSE,LS)");
  mapc->add_option("--threshold", mo.threshold, "[N m] the reactionless region: captured with peak |T| <= T (default 1e-9)");
  mapc->add_option("--jobs", mo.jobs, "cells run in parallel")->check(CLI::Range(1, 1024));
  mapc->add_option("--index", mo.index, "run only cell K (then map again to gather)")->check(CLI::NonNegativeNumber);
  mapc->add_option("--out", out, "result folder")->required();
  mapc->add_option("--robots", g_robots, robots_help);
  mapc->add_flag("--trajectories", mo.trajectories, "keep every run's trajectory.csv (default: the summaries only)");
  CLI11_PARSE(app, argc, argv);
  if (*mapc) {
    mo.has_at = mapc->get_option("--at")->count() > 0;
    return cmd_map(file, out, mo);
  }
  if (*psweep) return cmd_plot_sweep(sweep_dir, out, scatter);
  if (*plotc) return cmd_plot(plot_dirs, out);
  if (*run) return cmd_run(file, out, rtf, mcap);
  if (*sweep) return cmd_sweep(file, out, index, jobs);
  if (*smerge) return cmd_sweep_merge(out);
  if (*val) {
    v1::Scenario sc;
    std::vector<io::FieldError> warnings;
    const bool ok = load(file, sc, &warnings);
    for (const auto& w : warnings) std::cerr << shown(file) << ": warning: " << io::escape_control(w.to_string()) << "\n";
    if (!ok) return 1;
    if (strict && !warnings.empty()) {
      std::cerr << shown(file) << ": --strict: " << warnings.size() << " warning(s) count as errors\n";
      return 1;
    }
    if (io::is_spatial(sc)) {
      // Closed loop: the checks the run makes before its first step (the PARAMETRIC plan, a planar chain).
      if (sc.capture().method() != v1::Capture::OPEN_LOOP) {
        const spatial::SpatialSimulator sim(io::to_spatial(sc));
        if (sim.finished()) {
          std::cerr << shown(file) << ": plan: " << io::escape_control(sim.summary().failure.data()) << "\n";
          return 1;
        }
      }
      std::printf("%s: valid\n", shown(file).c_str());
      return 0;
    }
    // The plan checks (parametric reachability, the LSEI plan search) run before the first step: a scenario
    // whose run would end FAILED there is not valid either.
    const Simulator sim(io::to_core(sc));
    if (sim.finished()) {
      std::cerr << shown(file) << ": plan: " << io::escape_control(sim.summary().failure.data()) << "\n";
      return 1;
    }
    std::printf("%s: valid\n", shown(file).c_str());
    return 0;
  }
  if (*cmp) return cmd_compare(dirs);
  return 1;
}
