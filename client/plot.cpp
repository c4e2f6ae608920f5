#include "plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/planar/kinematics.h"
#include "plot_script.h"
#include "scenario/scenario_io.h"

extern char** environ;

namespace capture::plot {
namespace fs = std::filesystem;

int RunFiles::col(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

bool load_run(const std::string& dir, RunFiles& out, std::string& error) {
  std::error_code ec;
  fs::path abs = fs::absolute(dir, ec).lexically_normal();  // "runs/x/", "runs/x/.." name their folder
  if (abs.filename().empty()) abs = abs.parent_path();
  out.label = abs.filename().string();
  std::string text;
  const std::string csv = (fs::path(dir) / "trajectory.csv").string();
  if (!io::read_file(csv, text, error)) return false;
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) {
    error = csv + ": empty";
    return false;
  }
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) out.columns.push_back(c);
  while (std::getline(in, line)) {
    std::vector<double> row;
    row.reserve(out.columns.size());
    const char* p = line.c_str();
    while (*p) {
      char* end = nullptr;
      row.push_back(std::strtod(p, &end));
      p = *end == ',' ? end + 1 : end;
      if (end == p && *p) break;
    }
    if (row.size() != out.columns.size()) {
      error = csv + ": row " + std::to_string(out.rows.size() + 2) + " has " + std::to_string(row.size()) + " fields, the header " +
              std::to_string(out.columns.size());
      return false;
    }
    out.rows.push_back(std::move(row));
  }
  if (out.rows.empty()) {
    error = csv + ": no rows";
    return false;
  }
  const std::string sj = (fs::path(dir) / "summary.json").string();
  if (!io::read_file(sj, text, error) || !io::parse_summary_json(text, out.summary, error)) {
    error = sj + ": " + error;
    return false;
  }
  if (out.summary.trajectory_format() == "spatial/1") {  // issue 14: the paper's figures are planar
    error = dir + ": a spatial run (trajectory_format spatial/1); capture-sim plot draws planar runs only";
    return false;
  }
  const std::string scj = (fs::path(dir) / "scenario.json").string();
  io::FieldError fe;
  if (!io::read_file(scj, text, error)) return false;
  if (!io::parse_scenario_json(text, out.scenario, fe)) {
    error = scj + ": " + fe.to_string();
    return false;
  }
  return true;
}

namespace {

/// Runs `gnuplot NAME.gp` with `dir` as its working folder (the scripts name every file relative to it).
bool run_gnuplot(const fs::path& dir, const std::string& script, std::string& error) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid;
  std::string s = script;
  char arg0[] = "gnuplot";
  char* argv[] = {arg0, s.data(), nullptr};
  const int rc = posix_spawnp(&pid, "gnuplot", &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    error = "cannot run gnuplot in " + dir.string() + ": " + std::strerror(rc) + " (Debian package gnuplot-nox)";
    return false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    error = "gnuplot failed on " + (dir / s).string();
    return false;
  }
  return true;
}

/// A file the plotter writes in the figure folder: a symbolic link there (a copied result
/// folder may hold one) is removed, never written through; anything else that is not a
/// regular file is an error.
bool replaceable(const fs::path& file, std::string& error) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(file, ec);
  if (st.type() == fs::file_type::symlink) {
    if (!fs::remove(file, ec)) {
      error = "cannot remove the link " + file.string() + ": " + ec.message();
      return false;
    }
    return true;
  }
  if (st.type() == fs::file_type::not_found || st.type() == fs::file_type::regular) return true;
  error = file.string() + " is in the way (not a regular file): the plotter writes there";
  return false;
}

/// Writes dir/NAME.gp and runs it there (it writes NAME.png and NAME.svg).
bool render(const fs::path& dir, const Script& script, std::string& error) {
  const fs::path file = dir / (script.name + ".gp");
  for (const char* ext : {".gp", ".png", ".svg"})
    if (!replaceable(dir / (script.name + ext), error)) return false;
  std::ofstream f(file);
  f << script.text;
  f.close();
  if (!f) {
    error = "cannot write " + file.string();
    return false;
  }
  return run_gnuplot(dir, script.name + ".gp", error);
}

ScriptRun script_run(const RunFiles& run) {
  ScriptRun s;
  s.label = run.label;
  s.method = run.summary.method();
  s.solver = run.summary.solver();
  s.columns = run.columns;
  s.links = run.scenario.robot().links_size();
  s.capture_time = run.summary.captured() ? run.summary.capture_time() : -1;
  return s;
}

/// The run's rows as gnuplot reads them (a copy beside the figures), under a fixed name.
bool write_data(const RunFiles& run, const fs::path& csv, std::string& error) {
  if (!replaceable(csv, error)) return false;
  std::ofstream f(csv);
  for (std::size_t i = 0; i < run.columns.size(); ++i) f << (i ? "," : "") << run.columns[i];
  f << "\n";
  std::string line;
  for (const auto& r : run.rows) {
    line.clear();
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i) line += ',';
      io::append_double(line, r[i]);
    }
    f << line << "\n";
  }
  f.close();
  if (!f) error = "cannot write " + csv.string();
  return static_cast<bool>(f);
}

bool make_dir(const fs::path& dir, std::string& error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) error = "cannot create " + dir.string() + ": " + ec.message();
  return !ec;
}

}  // namespace

bool render_run(const RunFiles& run, const std::string& out, std::string& error) {
  const fs::path dir(out);
  std::vector<Script> scripts;
  if (!run_scripts(script_run(run), scripts, error)) return false;  // first: a bad label writes nothing
  if (!make_dir(dir, error) || !write_data(run, dir / kRunData, error)) return false;
  const int n = run.scenario.robot().links_size();

  // Stroboscopic view: the arm at regular instants, from the core's own kinematics.
  const Scenario sc = io::to_core(run.scenario);
  Workspace ws = make_workspace(sc.model);
  const fs::path arm = dir / kArmData;
  if (!replaceable(arm, error)) return false;
  {
    std::ofstream f(arm);
    const int frames = 12;
    const double r_box = std::max(0.1, sc.model.mount_base.norm());
    for (int k = 0; k < frames; ++k) {
      const auto& r = run.rows[(run.rows.size() - 1) * k / (frames - 1)];
      VecX pos(sc.model.nv()), vel = VecX::Zero(sc.model.nv());
      pos[0] = r[run.col("base_x")];
      pos[1] = r[run.col("base_y")];
      pos[2] = r[run.col("base_theta")];
      for (int i = 0; i < n; ++i) pos[3 + i] = r[run.col("q" + std::to_string(i + 1))];
      forward_kinematics(sc.model, ws, pos, vel);
      f << "# t = " << r[0] << "\n" << ws.com_world[0].x() << "," << ws.com_world[0].y() << "\n";
      for (int i = 1; i <= n + 1; ++i) f << ws.joint_world[i].x() << "," << ws.joint_world[i].y() << "\n";
      f << "\n\n";  // next gnuplot index: the base outline
      const double th = pos[2];
      for (int j = 0; j <= 4; ++j) {
        const double a = th + M_PI / 4 + j * M_PI / 2;
        f << pos[0] + r_box * std::sqrt(2.0) * std::cos(a) << "," << pos[1] + r_box * std::sqrt(2.0) * std::sin(a) << "\n";
      }
      f << "\n\n";
      f << r[run.col("target_x")] << "," << r[run.col("target_y")] << "\n\n\n";
    }
  }
  for (const Script& sc : scripts)
    if (!render(dir, sc, error)) return false;
  return true;
}

bool render_comparison(const std::vector<RunFiles>& runs, const std::string& out, std::string& error) {
  const fs::path dir(out);
  std::vector<ScriptRun> srs;
  for (const auto& r : runs) srs.push_back(script_run(r));
  Script script;
  if (!comparison_script(srs, script, error) || !make_dir(dir, error)) return false;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!write_data(runs[i], dir / comparison_data(i), error)) return false;
  return render(dir, script, error);
}

}  // namespace capture::plot
