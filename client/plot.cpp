#include "plot.h"

#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/kinematics.h"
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
  out.label = fs::path(dir).filename().string();
  if (out.label.empty()) out.label = fs::path(dir).parent_path().filename().string();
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

bool run_gnuplot(const fs::path& script, std::string& error) {
  pid_t pid;
  std::string s = script.string();
  char arg0[] = "gnuplot";
  char* argv[] = {arg0, s.data(), nullptr};
  if (posix_spawnp(&pid, "gnuplot", nullptr, nullptr, argv, environ) != 0) {
    error = "gnuplot not found (Debian package gnuplot-nox)";
    return false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    error = "gnuplot failed on " + s;
    return false;
  }
  return true;
}

/// Writes the script twice, once per terminal, and runs it.
bool render(const fs::path& out_dir, const std::string& name, const std::string& size, const std::string& body,
            std::string& error) {
  const fs::path script = out_dir / (name + ".gp");
  std::ofstream f(script);
  for (const char* term : {"pngcairo", "svg"}) {
    const bool png = std::string(term) == "pngcairo";
    f << "set terminal " << term << " size " << size << (png ? " enhanced font 'DejaVu Sans,10'" : " enhanced font 'DejaVu Sans,10' background '#ffffff'")
      << "\nset output '" << (out_dir / (name + (png ? ".png" : ".svg"))).string() << "'\n"
      << "set datafile separator ','\nset grid\nset key top right\n"
      << body << "\nunset multiplot\nset output\nreset\n";
  }
  f.close();
  if (!f) {
    error = "cannot write " + script.string();
    return false;
  }
  return run_gnuplot(script, error);
}

/// A gnuplot double-quoted string whose text shows literally in enhanced mode.
std::string quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\'';
    else if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~') o += std::string("\\\\") + c;
    else o += c;
  }
  return o + "\"";
}

}  // namespace

/// The run's rows as gnuplot reads them (a copy beside the figures).
fs::path write_data(const RunFiles& run, const fs::path& dir) {
  const fs::path csv = dir / (run.label + ".csv");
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
  return csv;
}

bool render_run(const RunFiles& run, const std::string& out, std::string& error) {
  const fs::path dir(out);
  fs::create_directories(dir);
  const fs::path csv = write_data(run, dir);
  const int n = run.scenario.robot().links_size();
  auto c = [&](const std::string& name) { return std::to_string(run.col(name) + 1); };
  const std::string title = run.label + " (" + run.summary.method() + ", " + run.summary.solver() + ")";
  const double t_cap = run.summary.captured() ? run.summary.capture_time() : -1;

  // Stroboscopic view: the arm at regular instants, from the core's own kinematics.
  const Scenario sc = io::to_core(run.scenario);
  Workspace ws = make_workspace(sc.model);
  const fs::path arm = dir / (run.label + "_arm.dat");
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
  std::ostringstream strobe;
  strobe << "set multiplot title " << quote("Stroboscopic view and reaction torque: " + title) << "\n"
         << "set origin 0,0.3\nset size 1,0.68\nset size ratio -1\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
         << "plot for [k=0:11] '" << arm.string() << "' index 3*k using 1:2 with linespoints lc rgb '#1f77b4' pt 7 ps 0.5 notitle, \\\n"
         << "  for [k=0:11] '" << arm.string() << "' index 3*k+1 using 1:2 with lines lc rgb '#7f7f7f' notitle, \\\n"
         << "  '" << csv.string() << "' using " << c("target_x") << ":" << c("target_y") << " every ::1 with lines lc rgb '#d62728' dt 2 title 'target path', \\\n"
         << "  for [k=0:11] '" << arm.string() << "' index 3*k+2 using 1:2 with points pt 9 ps 1.2 lc rgb '#d62728' notitle, \\\n"
         << "  '" << csv.string() << "' using " << c("ee_x") << ":" << c("ee_y") << " every ::1 with lines lc rgb '#2ca02c' title 'end-effector path', \\\n"
         << "  1/0 with linespoints lc rgb '#1f77b4' pt 7 title 'arm (12 instants)'\n"
         << "set size noratio\nset origin 0,0\nset size 1,0.3\nset xlabel 't [s]'\nset ylabel 'T [N m]'\n"
         << "plot '" << csv.string() << "' using 1:" << c("reaction_torque") << " every ::1 with lines lw 1.5 title 'reaction torque on the base'\n";
  if (!render(dir, "strobe", "900,1000", strobe.str(), error)) return false;

  std::ostringstream abscissa;
  abscissa << "set multiplot layout 3,1 title " << quote("Curvilinear abscissa of the end-effector path: " + title) << "\n"
           << "set xlabel 't [s]'\nset ylabel 's [m]'\nplot '" << csv.string() << "' using 1:" << c("s") << " every ::1 with lines lw 1.5 title 's'\n"
           << "set ylabel 'ds/dt [m/s]'\nplot '" << csv.string() << "' using 1:" << c("ds") << " every ::1 with lines lw 1.5 title 'ds/dt'\n"
           << "set ylabel 'd^2s/dt^2 [m/s^2]'\nplot '" << csv.string() << "' using 1:" << c("dds") << " every ::1 with lines lw 1.5 title 'd^2s/dt^2'\n";
  if (!render(dir, "abscissa", "900,900", abscissa.str(), error)) return false;

  std::ostringstream joints;
  joints << "set multiplot layout 3,1 title " << quote("Joints: " + title) << "\nset xlabel 't [s]'\n";
  const char* what[3][3] = {{"q", "q [rad]", "q"}, {"dq", "dq/dt [rad/s]", "dq"}, {"ddq", "d^2q/dt^2 [rad/s^2]", "ddq"}};
  for (auto& w : what) {
    joints << "set ylabel '" << w[1] << "'\nplot ";
    for (int i = 1; i <= n; ++i)
      joints << (i > 1 ? ", " : "") << "'" << csv.string() << "' using 1:" << c(w[0] + std::to_string(i))
             << " every ::1 with lines lw 1.5 title '" << w[2] << i << "'";
    joints << "\n";
  }
  if (!render(dir, "joints", "900,900", joints.str(), error)) return false;

  std::ostringstream err;
  err << "set multiplot layout 2,1 title " << quote("Capture error: " + title) << "\nset xlabel 't [s]'\nset logscale y\n";
  if (t_cap >= 0) err << "set arrow 1 from " << t_cap << ", graph 0 to " << t_cap << ", graph 1 nohead dt 2 lc rgb '#d62728'\n"
                      << "set label 1 'capture' at " << t_cap << ", graph 0.9 offset 0.5,0 tc rgb '#d62728'\n";
  err << "set ylabel '|e| [m]'\nplot '" << csv.string() << "' using 1:(column(" << c("err_pos") << ")+1e-12) every ::1 with lines lw 1.5 title 'position error'\n"
      << "set ylabel '|de/dt| [m/s]'\nplot '" << csv.string() << "' using 1:(column(" << c("err_vel") << ")+1e-12) every ::1 with lines lw 1.5 title 'velocity error'\n";
  if (!render(dir, "capture_error", "900,700", err.str(), error)) return false;
  return true;
}

bool render_comparison(const std::vector<RunFiles>& runs, const std::string& out, std::string& error) {
  const fs::path dir(out);
  fs::create_directories(dir);
  std::vector<std::string> files;
  for (const auto& r : runs) files.push_back(write_data(r, dir).string());
  std::ostringstream b;
  b << "set multiplot layout 2,2 title 'Comparison'\nset xlabel 't [s]'\nset key bottom right font ',8'\n";
  struct Panel { const char* col; const char* ylabel; bool log; };
  for (const Panel p : {Panel{"reaction_torque", "reaction torque [N m]", false}, Panel{"err_pos", "|e| [m]", true},
                        Panel{"s", "s [m]", false}, Panel{"base_theta", "base attitude [rad]", false}}) {
    b << (p.log ? "set logscale y\n" : "unset logscale y\n") << "set ylabel '" << p.ylabel << "'\nplot ";
    for (std::size_t i = 0; i < runs.size(); ++i)
      b << (i ? ", " : "") << "'" << files[i] << "' using 1:" << (p.log ? "(column(" : "") << runs[i].col(p.col) + 1
        << (p.log ? ")+1e-12)" : "") << " every ::1 with lines lw 1.5 title " << quote(runs[i].label);
    b << "\n";
  }
  return render(dir, "compare", "1200,900", b.str(), error);
}

}  // namespace capture::plot
