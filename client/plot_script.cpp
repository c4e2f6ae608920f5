#include "plot_script.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace capture::plot {

std::string comparison_data(std::size_t i) { return "data_" + std::to_string(i) + ".csv"; }

bool gp_literal(const std::string& field, const std::string& text, std::string& out, std::string& error) {
  std::string lit(1, '\'');
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      error = field + ": control character " + hex + " at byte " + std::to_string(i) + " (labels must be printable text)";
      return false;
    }
    lit += text[i];
    if (c == '\'') lit += '\'';
  }
  lit += '\'';
  out = std::move(lit);
  return true;
}

std::vector<std::string> required_columns(int links) {
  std::vector<std::string> c = {"t", "base_x", "base_y", "base_theta", "target_x", "target_y", "ee_x", "ee_y",
                                "reaction_torque", "s", "ds", "dds", "err_pos", "err_vel"};
  for (const char* p : {"q", "dq", "ddq"})
    for (int i = 1; i <= links; ++i) c.push_back(p + std::to_string(i));
  return c;
}

namespace {

/// The 1-based gnuplot column of `name`; false with `error` if the header lacks it.
bool column(const ScriptRun& run, const std::string& name, std::string& out, std::string& error) {
  for (std::size_t i = 0; i < run.columns.size(); ++i)
    if (run.columns[i] == name) {
      out = std::to_string(i + 1);
      return true;
    }
  error = "trajectory.csv of " + run.label + ": no column " + name;
  return false;
}

/// The whole script: `body` once per terminal, each writing name.png / name.svg in the working folder.
Script both_terminals(const std::string& name, const std::string& size, const std::string& body) {
  std::ostringstream f;
  for (const bool png : {true, false}) {
    f << "set terminal " << (png ? "pngcairo" : "svg") << " size " << size << " enhanced font 'DejaVu Sans,10'"
      << (png ? "" : " background '#ffffff'") << "\nset output '" << name << (png ? ".png" : ".svg") << "'\n"
      << "set datafile separator ','\nset grid\nset key top right\n"
      << body << "\nunset multiplot\nset output\nreset\n";
  }
  return {name, f.str()};
}

/// "label (method, solver)" as a literal, each part checked under its own field name.
bool run_title(const ScriptRun& run, const std::string& prefix, std::string& out, std::string& error) {
  std::string scratch;
  if (!gp_literal("result folder name", run.label, scratch, error) || !gp_literal("summary.method", run.method, scratch, error) ||
      !gp_literal("summary.solver", run.solver, scratch, error))
    return false;
  return gp_literal("title", prefix + run.label + " (" + run.method + ", " + run.solver + ")", out, error);
}

}  // namespace

bool run_scripts(const ScriptRun& run, std::vector<Script>& out, std::string& error) {
  out.clear();
  std::string title;
  if (!run_title(run, "", title, error)) return false;  // the labels first: the errors below quote them
  std::vector<std::string> cols = required_columns(run.links), idx(cols.size());
  for (std::size_t i = 0; i < cols.size(); ++i)
    if (!column(run, cols[i], idx[i], error)) return false;
  auto c = [&](const std::string& name) {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == name) return idx[i];
    return std::string("0");  // unreachable: every name used below is required
  };
  const std::string csv = std::string("'") + kRunData + "'", arm = std::string("'") + kArmData + "'";

  if (!run_title(run, "Stroboscopic view and reaction torque: ", title, error)) return false;
  std::ostringstream strobe;
  strobe << "set multiplot title " << title << " noenhanced\n"
         << "set origin 0,0.3\nset size 1,0.68\nset size ratio -1\nset xlabel 'x [m]'\nset ylabel 'y [m]'\n"
         << "plot for [k=0:11] " << arm << " index 3*k using 1:2 with linespoints lc rgb '#1f77b4' pt 7 ps 0.5 notitle, \\\n"
         << "  for [k=0:11] " << arm << " index 3*k+1 using 1:2 with lines lc rgb '#7f7f7f' notitle, \\\n"
         << "  " << csv << " using " << c("target_x") << ":" << c("target_y") << " every ::1 with lines lc rgb '#d62728' dt 2 title 'target path', \\\n"
         << "  for [k=0:11] " << arm << " index 3*k+2 using 1:2 with points pt 9 ps 1.2 lc rgb '#d62728' notitle, \\\n"
         << "  " << csv << " using " << c("ee_x") << ":" << c("ee_y") << " every ::1 with lines lc rgb '#2ca02c' title 'end-effector path', \\\n"
         << "  1/0 with linespoints lc rgb '#1f77b4' pt 7 title 'arm (12 instants)'\n"
         << "set size noratio\nset origin 0,0\nset size 1,0.3\nset xlabel 't [s]'\nset ylabel 'T [N m]'\n"
         << "plot " << csv << " using 1:" << c("reaction_torque") << " every ::1 with lines lw 1.5 title 'reaction torque on the base'";
  // Optional (results written before issue 13 lack it): max |T| over the
  // integrator stages since the previous row, the reaction between samples.
  std::string peak, no_peak;
  if (column(run, "reaction_torque_peak", peak, no_peak))
    strobe << ", \\\n  " << csv << " using 1:" << peak
           << " every ::1 with lines lw 1 dt 2 lc rgb '#ff7f0e' title 'peak |T| since the previous row'";
  strobe << "\n";
  out.push_back(both_terminals("strobe", "900,1000", strobe.str()));

  if (!run_title(run, "Curvilinear abscissa of the end-effector path: ", title, error)) return false;
  std::ostringstream abscissa;
  abscissa << "set multiplot layout 3,1 title " << title << " noenhanced\n"
           << "set xlabel 't [s]'\nset ylabel 's [m]'\nplot " << csv << " using 1:" << c("s") << " every ::1 with lines lw 1.5 title 's'\n"
           << "set ylabel 'ds/dt [m/s]'\nplot " << csv << " using 1:" << c("ds") << " every ::1 with lines lw 1.5 title 'ds/dt'\n"
           << "set ylabel 'd^2s/dt^2 [m/s^2]'\nplot " << csv << " using 1:" << c("dds") << " every ::1 with lines lw 1.5 title 'd^2s/dt^2'\n";
  out.push_back(both_terminals("abscissa", "900,900", abscissa.str()));

  if (!run_title(run, "Joints: ", title, error)) return false;
  std::ostringstream joints;
  joints << "set multiplot layout 3,1 title " << title << " noenhanced\nset xlabel 't [s]'\n";
  const char* what[3][2] = {{"q", "q [rad]"}, {"dq", "dq/dt [rad/s]"}, {"ddq", "d^2q/dt^2 [rad/s^2]"}};
  for (auto& w : what) {
    joints << "set ylabel '" << w[1] << "'\nplot ";
    for (int i = 1; i <= run.links; ++i)
      joints << (i > 1 ? ", " : "") << csv << " using 1:" << c(w[0] + std::to_string(i)) << " every ::1 with lines lw 1.5 title '"
             << w[0] << i << "'";
    joints << "\n";
  }
  out.push_back(both_terminals("joints", "900,900", joints.str()));

  if (!run_title(run, "Capture error: ", title, error)) return false;
  std::ostringstream err;
  err << "set multiplot layout 2,1 title " << title << " noenhanced\nset xlabel 't [s]'\nset logscale y\n";
  if (std::isfinite(run.capture_time) && run.capture_time >= 0)
    err << "set arrow 1 from " << run.capture_time << ", graph 0 to " << run.capture_time << ", graph 1 nohead dt 2 lc rgb '#d62728'\n"
        << "set label 1 'capture' at " << run.capture_time << ", graph 0.9 offset 0.5,0 tc rgb '#d62728'\n";
  err << "set ylabel '|e| [m]'\nplot " << csv << " using 1:(column(" << c("err_pos") << ")+1e-12) every ::1 with lines lw 1.5 title 'position error'\n"
      << "set ylabel '|de/dt| [m/s]'\nplot " << csv << " using 1:(column(" << c("err_vel") << ")+1e-12) every ::1 with lines lw 1.5 title 'velocity error'\n";
  out.push_back(both_terminals("capture_error", "900,700", err.str()));
  return true;
}

bool comparison_script(const std::vector<ScriptRun>& runs, Script& out, std::string& error) {
  struct Panel { const char* col; const char* ylabel; bool log; };
  const Panel panels[] = {{"reaction_torque", "reaction torque [N m]", false}, {"err_pos", "|e| [m]", true},
                          {"s", "s [m]", false}, {"base_theta", "base attitude [rad]", false}};
  std::vector<std::string> keys(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!gp_literal("result folder name", runs[i].label, keys[i], error)) return false;
  std::ostringstream b;
  b << "set multiplot layout 2,2 title 'Comparison'\nset xlabel 't [s]'\nset key bottom right font ',8'\n";
  for (const Panel& p : panels) {
    b << (p.log ? "set logscale y\n" : "unset logscale y\n") << "set ylabel '" << p.ylabel << "'\nplot ";
    for (std::size_t i = 0; i < runs.size(); ++i) {
      std::string col;
      if (!column(runs[i], p.col, col, error)) return false;
      b << (i ? ", " : "") << "'" << comparison_data(i) << "' using 1:" << (p.log ? "(column(" + col + ")+1e-12)" : col)
        << " every ::1 with lines lw 1.5 lc " << i + 1 << " title " << keys[i] << " noenhanced";
    }
    // The torque panel: each run's between-row peak |T| (when its CSV has it), dashed in the run's colour.
    for (std::size_t i = 0; p.col == std::string("reaction_torque") && i < runs.size(); ++i) {
      std::string col, none, key;
      if (!column(runs[i], "reaction_torque_peak", col, none)) continue;
      if (!gp_literal("result folder name", runs[i].label + " peak |T|", key, error)) return false;
      b << ", '" << comparison_data(i) << "' using 1:" << col << " every ::1 with lines lw 1 dt 2 lc " << i + 1
        << " title " << key << " noenhanced";
    }
    b << "\n";
  }
  out = both_terminals("compare", "1200,900", b.str());
  return true;
}

}  // namespace capture::plot
