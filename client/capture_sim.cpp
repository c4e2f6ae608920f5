// capture-sim: run, validate and compare capture scenarios from files.
//
//   capture-sim run SCENARIO.json --out DIR [--realtime-factor X]
//   capture-sim validate SCENARIO.json
//   capture-sim compare DIR...
//
// Exit status: 0 ok; 1 bad input (validation errors name the field and the
// rule); 2 the run ended FAILED (reason in summary.json and on stderr).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "scenario/scenario_io.h"

namespace fs = std::filesystem;
using namespace capture;

namespace {

bool load(const std::string& path, v1::Scenario& sc) {
  std::string text, err;
  if (!io::read_file(path, text, err)) {
    std::cerr << "capture-sim: " << err << "\n";
    return false;
  }
  io::FieldError fe;
  if (!io::parse_scenario_json(text, sc, fe)) {
    std::cerr << path << ": invalid scenario JSON: " << fe.to_string() << "\n";
    return false;
  }
  const auto errors = io::validate(sc);
  for (const auto& e : errors) std::cerr << path << ": " << e.to_string() << "\n";
  return errors.empty();
}

bool write_file(const fs::path& p, const std::string& s) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(s.data(), 1, s.size(), f) == s.size();
  return std::fclose(f) == 0 && ok;
}

int cmd_run(const std::string& file, const std::string& out, double rtf) {
  v1::Scenario msg;
  if (!load(file, msg)) return 1;
  Scenario sc = io::to_core(msg);
  if (rtf >= 0) sc.sim.realtime_factor = rtf;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "capture-sim: cannot create " << out << ": " << ec.message() << "\n";
    return 1;
  }
  const fs::path csv = fs::path(out) / "trajectory.csv";
  std::FILE* f = std::fopen(csv.c_str(), "wb");
  if (!f) {
    std::cerr << "capture-sim: cannot write " << csv << "\n";
    return 1;
  }
  std::vector<char> buf(1 << 20);
  std::setvbuf(f, buf.data(), _IOFBF, buf.size());
  const auto wall0 = std::chrono::steady_clock::now();
  Simulator sim(sc);
  io::CsvSink sink(f, sc.model.n());
  sink.set_realtime_factor(sc.sim.realtime_factor);
  const Summary& s = sim.run(sink);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (std::fclose(f) != 0) {
    std::cerr << "capture-sim: error writing " << csv << "\n";
    return 1;
  }
  const v1::RunSummary ps = io::to_proto(s, sc);
  std::string timing = "{\n  \"wall_seconds\": ";
  io::append_double(timing, wall);
  timing += ",\n  \"simulated_seconds\": ";
  io::append_double(timing, s.final_time);
  timing += ",\n  \"stages\": " + std::to_string(s.stages) + "\n}\n";
  if (!write_file(fs::path(out) / "summary.json", io::summary_json(ps)) || !write_file(fs::path(out) / "timing.json", timing)) {
    std::cerr << "capture-sim: cannot write the summary in " << out << "\n";
    return 1;
  }
  std::printf("%s: %s, %s/%s, captured=%s t_capture=%.4g s, max|T|=%.3g N m, attitude drift=%.3g rad\n", file.c_str(),
              ps.outcome().c_str(), ps.method().c_str(), ps.solver().c_str(), s.captured ? "yes" : "no", s.capture_time,
              s.max_abs_reaction_torque, s.base_attitude_drift);
  if (s.outcome == Outcome::kFailed) {
    std::cerr << file << ": run FAILED: " << s.failure.data() << "\n";
    return 2;
  }
  return 0;
}

int cmd_compare(const std::vector<std::string>& dirs) {
  std::printf("%-34s %-10s %-10s %-5s %8s %11s %11s %11s %11s %9s\n", "run", "method", "solver", "capt", "t_cap[s]",
              "e_pos[m]", "e_vel[m/s]", "max|T|[Nm]", "drift[rad]", "path[m]");
  int rc = 0;
  for (const auto& d : dirs) {
    std::string text, err;
    v1::RunSummary s;
    if (!io::read_file((fs::path(d) / "summary.json").string(), text, err) || !io::parse_summary_json(text, s, err)) {
      std::cerr << "capture-sim: " << d << ": " << err << "\n";
      rc = 1;
      continue;
    }
    std::printf("%-34s %-10s %-10s %-5s %8.3f %11.3g %11.3g %11.3g %11.3g %9.3f%s\n", fs::path(d).filename().c_str(),
                s.method().c_str(), s.solver().c_str(), s.captured() ? "yes" : "no", s.capture_time(),
                s.capture_position_error(), s.capture_velocity_error(), s.max_abs_reaction_torque(),
                s.base_attitude_drift(), s.ee_path_length(), s.outcome() == "COMPLETED" ? "" : ("  " + s.outcome()).c_str());
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capture-sim: free-floating reactionless capture simulator"};
  app.require_subcommand(1);
  std::string file, out;
  double rtf = -1;
  auto* run = app.add_subcommand("run", "run a scenario, write trajectory.csv, summary.json, timing.json");
  run->add_option("scenario", file, "scenario JSON (capture.v1.Scenario)")->required();
  run->add_option("--out", out, "result folder")->required();
  run->add_option("--realtime-factor", rtf, "override sim.realtime_factor (0: unpaced, 1: wall clock)");
  auto* val = app.add_subcommand("validate", "report every problem of a scenario");
  val->add_option("scenario", file)->required();
  std::vector<std::string> dirs;
  auto* cmp = app.add_subcommand("compare", "side-by-side table of result folders");
  cmp->add_option("dirs", dirs)->required();
  CLI11_PARSE(app, argc, argv);
  if (*run) return cmd_run(file, out, rtf);
  if (*val) {
    v1::Scenario sc;
    if (!load(file, sc)) return 1;
    std::printf("%s: valid\n", file.c_str());
    return 0;
  }
  if (*cmp) return cmd_compare(dirs);
  return 1;
}
