#include "plot_script.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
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

std::vector<std::string> spatial_required_columns(int joints, bool pose) {
  std::vector<std::string> c = {"t", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz",
                                "ee_x", "ee_y", "ee_z", "target_x", "target_y", "target_z",
                                "reaction_tx", "reaction_ty", "reaction_tz", "s", "ds", "dds", "err_pos", "err_vel",
                                kAttitudeErrorColumn, kMomentNormColumn};
  if (pose) {
    c.push_back("err_rot");
    c.push_back("err_wrot");
  }
  for (const char* p : {"q", "dq", "ddq"})
    for (int i = 1; i <= joints; ++i) c.push_back(p + std::to_string(i));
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

/// The 1-based gnuplot columns of the names a figure set requires.
struct Columns {
  std::vector<std::string> names, index;
  /// False with `error` naming the first name the header lacks.
  bool resolve(const ScriptRun& run, std::vector<std::string> required, std::string& error) {
    names = std::move(required);
    index.assign(names.size(), "");
    for (std::size_t i = 0; i < names.size(); ++i)
      if (!column(run, names[i], index[i], error)) return false;
    return true;
  }
  std::string operator()(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return index[i];
    return "0";  // unreachable: every name used is required
  }
};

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


/// The abscissa figure (planar and spatial): s, ds/dt, d^2s/dt^2 from columns s, ds, dds of csv.
Script abscissa_script(const std::string& title, const std::string& csv, const std::string& s, const std::string& ds,
                       const std::string& dds) {
  std::ostringstream abscissa;
  abscissa << "set multiplot layout 3,1 title " << title << " noenhanced\n"
           << "set xlabel 't [s]'\nset ylabel 's [m]'\nplot " << csv << " using 1:" << s << " every ::1 with lines lw 1.5 title 's'\n"
           << "set ylabel 'ds/dt [m/s]'\nplot " << csv << " using 1:" << ds << " every ::1 with lines lw 1.5 title 'ds/dt'\n"
           << "set ylabel 'd^2s/dt^2 [m/s^2]'\nplot " << csv << " using 1:" << dds << " every ::1 with lines lw 1.5 title 'd^2s/dt^2'\n";
  return both_terminals("abscissa", "900,900", abscissa.str());
}

/// The joints figure: q, dq/dt, d^2q/dt^2 of joints 1..run.links, column index by name from
/// `c`. Spatial runs: keys 'q3 elbow_pitch' (summary.joint_names), outside the plots.
bool joints_script(const ScriptRun& run, const std::string& title, const std::string& csv,
                   const std::function<std::string(const std::string&)>& c, Script& out, std::string& error) {
  std::ostringstream joints;
  joints << "set multiplot layout 3,1 title " << title << " noenhanced\nset xlabel 't [s]'\n"
         << (run.spatial ? "set key outside right font ',8'\n" : "");
  const char* what[3][2] = {{"q", "q [rad]"}, {"dq", "dq/dt [rad/s]"}, {"ddq", "d^2q/dt^2 [rad/s^2]"}};
  for (auto& w : what) {
    joints << "set ylabel '" << w[1] << "'\nplot ";
    for (int i = 1; i <= run.links; ++i) {
      const std::string series = w[0] + std::to_string(i);
      std::string key = "'" + series + "'";
      if (run.spatial) {
        const auto at = static_cast<std::size_t>(i - 1);
        if (!gp_literal("summary.joint_names", series + (at < run.joint_names.size() ? " " + run.joint_names[at] : ""), key, error))
          return false;
        key += " noenhanced";
      }
      joints << (i > 1 ? ", " : "") << csv << " using 1:" << c(series) << " every ::1 with lines lw 1.5 title " << key;
    }
    joints << "\n";
  }
  out = both_terminals("joints", run.spatial ? "1000,900" : "900,900", joints.str());
  return true;
}

/// Appends the abscissa and joints figures (planar and spatial), each with its title.
bool abscissa_and_joints(const ScriptRun& run, const std::string& csv, const std::function<std::string(const std::string&)>& c,
                         std::vector<Script>& out, std::string& error) {
  std::string title;
  if (!run_title(run, "Curvilinear abscissa of the end-effector path: ", title, error)) return false;
  out.push_back(abscissa_script(title, csv, c("s"), c("ds"), c("dds")));
  Script joints;
  if (!run_title(run, "Joints: ", title, error) || !joints_script(run, title, csv, c, joints, error)) return false;
  out.push_back(joints);
  return true;
}

/// Capture instant marked on the current panels (arrow + label), if captured.
void capture_marker(const ScriptRun& run, std::ostringstream& f) {
  if (std::isfinite(run.capture_time) && run.capture_time >= 0)
    f << "set arrow 1 from " << run.capture_time << ", graph 0 to " << run.capture_time << ", graph 1 nohead dt 2 lc rgb '#d62728'\n"
      << "set label 1 'capture' at " << run.capture_time << ", graph 0.9 offset 0.5,0 tc rgb '#d62728'\n";
}

bool spatial_scripts(const ScriptRun& run, std::vector<Script>& out, std::string& error) {
  std::string title;
  if (!run_title(run, "", title, error)) return false;
  Columns c;
  std::vector<std::string> required = spatial_required_columns(run.links, run.pose);
  if (run.grasp)
    for (const char* g : {kGraspForceNormColumn, kGraspTorqueNormColumn}) required.push_back(g);
  if (!c.resolve(run, std::move(required), error)) return false;

  const std::string csv = std::string("'") + kRunData + "'", arm = std::string("'") + kArmData + "'";
  const int last = kStrobeFrames - 1;
  const std::string K = std::to_string(kSpatialArmIndexes);

  auto series = [&](const std::string& a, const std::string& b, const std::string& e) {
    return c(a) + ":" + c(b) + (e.empty() ? "" : ":" + c(e));
  };
  struct View { const char* name; int ax[3]; std::string ee, tg; const char* xl; const char* yl; };
  const View views[] = {
      {"oblique", {1, 2, 3}, series("ee_x", "ee_y", "ee_z"), series("target_x", "target_y", "target_z"), "x [m]", "y [m]"},
      {"xy", {1, 2, 0}, series("ee_x", "ee_y", ""), series("target_x", "target_y", ""), "x [m]", "y [m]"},
      {"xz", {1, 3, 0}, series("ee_x", "ee_z", ""), series("target_x", "target_z", ""), "x [m]", "z [m]"},
      {"yz", {2, 3, 0}, series("ee_y", "ee_z", ""), series("target_y", "target_z", ""), "y [m]", "z [m]"}};
  // origin x, y and size w, h of each view in the 1200 x 1500 canvas; a grasp run's canvas is kGraspPx taller,
  // the grasp wrench panel between the reaction and the attitude panels: everything above it moves up.
  constexpr double kCanvasPx = 1500.0, kGraspPx = 250.0;
  double place[4][4] = {{0.0, 0.64, 0.5, 0.33}, {0.5, 0.64, 0.5, 0.33}, {0.0, 0.30, 0.5, 0.32}, {0.5, 0.30, 0.5, 0.32}};
  double reaction_y = 0.14, reaction_h = 0.16, attitude_h = 0.14, grasp_h = 0.0;
  if (run.grasp) {
    const double H = kCanvasPx + kGraspPx;
    for (auto& p : place) {
      p[1] = (p[1] * kCanvasPx + kGraspPx) / H;
      p[3] = p[3] * kCanvasPx / H;
    }
    attitude_h = attitude_h * kCanvasPx / H;
    grasp_h = kGraspPx / H;
    reaction_y = attitude_h + grasp_h;
    reaction_h = reaction_h * kCanvasPx / H;
  }

  if (!run_title(run, "Stroboscopic view and reaction moment: ", title, error)) return false;
  std::ostringstream strobe;
  // offsets: the base box's edges off the border (autoscale puts the extreme ones on it)
  strobe << "set multiplot title " << title << " noenhanced\nset key top right font ',8'\nset tics font ',8'\n"
         << "set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05\n";
  for (int v = 0; v < 4; ++v) {
    const View& w = views[v];
    const bool oblique = v == 0;
    const int dims = oblique ? 3 : 2;
    // arm.dat columns of this view: the segments' starts, their vectors (end - start), their ends.
    std::string from, vec, to;
    for (int d = 0; d < dims; ++d) {
      const std::string a0 = std::to_string(w.ax[d]), a1 = std::to_string(w.ax[d] + 3);
      from += (d ? ":" : "") + a0;
      to += (d ? ":" : "") + a1;
      vec += ":(column(" + a1 + ")-column(" + a0 + "))";
    }
    auto key = [&](const char* text) {  // the legend once, in the oblique view
      return oblique ? std::string("title '") + text + "'" : std::string("notitle");
    };
    strobe << "set origin " << place[v][0] << "," << place[v][1] << "\nset size " << place[v][2] << "," << place[v][3] << "\n"
           << "set title '" << (oblique ? "oblique view" : std::string(w.name) + " projection") << "'\n"
           << "set xlabel '" << w.xl << "'\nset ylabel '" << w.yl << "'\n";
    if (oblique)
      strobe << "set zlabel 'z [m]' rotate parallel\nset view 62,30\nset view equal xyz\nset xyplane 0\n";
    else
      strobe << "set size ratio -1\n";
    const char* cmd = oblique ? "splot" : "plot";
    strobe << cmd << " for [k=0:" << last << "] " << arm << " index " << K << "*k using " << from << vec
           << " with vectors nohead lc rgb '#1f77b4' lw 1.5 notitle, \\\n"
           << "  for [k=0:" << last << "] " << arm << " index " << K << "*k using " << to
           << " with points lc rgb '#1f77b4' pt 7 ps 0.4 notitle, \\\n"
           << "  for [k=0:" << last << "] " << arm << " index " << K << "*k+1 using " << from << vec
           << " with vectors nohead lc rgb '#7f7f7f' notitle, \\\n"
           << "  " << csv << " using " << w.ee << " every ::1 with lines lc rgb '#2ca02c' lw 1.5 " << key("end-effector path") << ", \\\n"
           << "  for [k=0:" << last << "] " << arm << " index " << K << "*k+2 using " << from
           << " with points pt 6 ps 1.0 lc rgb '#2ca02c' notitle";
    if (run.has_target)
      strobe << ", \\\n  " << csv << " using " << w.tg << " every ::1 with lines lc rgb '#d62728' dt 2 " << key("grasp point path")
             << ", \\\n  for [k=0:" << last << "] " << arm << " index " << K << "*k+3 using " << from << vec
             << " with vectors nohead lc rgb '#d62728' notitle, \\\n"
             << "  for [k=0:" << last << "] " << arm << " index " << K << "*k+3 using " << to
             << " with points lc rgb '#d62728' pt 9 ps 0.8 notitle";
    if (oblique)
      strobe << ", \\\n  1/0 with linespoints lc rgb '#1f77b4' pt 7 title 'arm (" << kStrobeFrames << " instants)'"
             << ", \\\n  1/0 with lines lc rgb '#7f7f7f' title 'base'"
             << (run.has_target ? ", \\\n  1/0 with linespoints lc rgb '#d62728' pt 9 title 'target origin to grasp point'" : "");
    strobe << "\n" << (oblique ? "unset zlabel\n" : "set size noratio\n");
  }
  strobe << "unset title\nset offsets 0, 0, 0, 0\nset tics font ',10'\nset key top right font ',8'\nset origin 0," << reaction_y
         << "\nset size 1," << reaction_h << "\nset xlabel 't [s]'\nset ylabel 'T [N m]'\n"
         << "plot " << csv << " using 1:" << c("reaction_tx") << " every ::1 with lines lw 1.2 title 'T_x', "
         << csv << " using 1:" << c("reaction_ty") << " every ::1 with lines lw 1.2 title 'T_y', "
         << csv << " using 1:" << c("reaction_tz") << " every ::1 with lines lw 1.2 title 'T_z', "
         << csv << " using 1:" << c(kMomentNormColumn) << " every ::1 with lines lw 2 lc rgb '#000000' title '|T|'\n";
  if (run.grasp)  // the grasp wrench on the target: |f| on the left axis, |moment| on the right
    strobe << "set origin 0," << attitude_h << "\nset size 1," << grasp_h << "\nset title 'grasp wrench on the target'\n"
           << "set ylabel 'grasp |f| [N]'\nset y2label 'grasp |moment| [N m]'\nset y2tics\nset ytics nomirror\n"
           << "plot " << csv << " using 1:" << c(kGraspForceNormColumn)
           << " every ::1 with lines lw 1.5 lc rgb '#8c564b' axes x1y1 title '|f| [N]', "
           << csv << " using 1:" << c(kGraspTorqueNormColumn)
           << " every ::1 with lines lw 1.5 lc rgb '#17becf' axes x1y2 title '|moment| [N m]'\n"
           << "unset title\nunset y2tics\nunset y2label\nset ytics mirror\n";
  strobe << "set origin 0,0\nset size 1," << attitude_h << "\nset ylabel 'attitude error [rad]'\n"
         << "plot " << csv << " using 1:" << c(kAttitudeErrorColumn)
         << " every ::1 with lines lw 1.5 lc rgb '#9467bd' title 'base attitude error from the initial attitude'\n";
  out.push_back(both_terminals("strobe", run.grasp ? "1200,1750" : "1200,1500", strobe.str()));

  if (!abscissa_and_joints(run, csv, c, out, error) || !run_title(run, "Capture error: ", title, error)) return false;
  std::ostringstream err;
  err << "set multiplot layout " << (run.pose ? 4 : 2) << ",1 title " << title
      << " noenhanced\nset xlabel 't [s]'\nset logscale y\nset format y '10^{%L}'\n";
  capture_marker(run, err);
  err << "set ylabel '|e| [m]'\nplot " << csv << " using 1:(column(" << c("err_pos") << ")+1e-12) every ::1 with lines lw 1.5 title 'position error'\n"
      << "set ylabel '|de/dt| [m/s]'\nplot " << csv << " using 1:(column(" << c("err_vel") << ")+1e-12) every ::1 with lines lw 1.5 title 'velocity error'\n";
  if (run.pose)
    err << "set ylabel '|e_R| [rad]'\nplot " << csv << " using 1:(column(" << c("err_rot") << ")+1e-12) every ::1 with lines lw 1.5 title 'orientation error'\n"
        << "set ylabel '|w_{ee} - w_{grasp}| [rad/s]'\nplot " << csv << " using 1:(column(" << c("err_wrot")
        << ")+1e-12) every ::1 with lines lw 1.5 title 'angular velocity error'\n";
  out.push_back(both_terminals("capture_error", run.pose ? "900,1100" : "900,700", err.str()));
  return true;
}

}  // namespace

bool run_scripts(const ScriptRun& run, std::vector<Script>& out, std::string& error) {
  out.clear();
  if (run.spatial) return spatial_scripts(run, out, error);
  std::string title;
  if (!run_title(run, "", title, error)) return false;  // the labels first: the errors below quote them
  Columns c;
  if (!c.resolve(run, required_columns(run.links), error)) return false;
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
  // Optional (results written before the column existed lack it): max |T| over the
  // integrator stages since the previous row, the reaction between samples.
  std::string peak, no_peak;
  if (column(run, "reaction_torque_peak", peak, no_peak))
    strobe << ", \\\n  " << csv << " using 1:" << peak
           << " every ::1 with lines lw 1 dt 2 lc rgb '#ff7f0e' title 'peak |T| since the previous row'";
  strobe << "\n";
  out.push_back(both_terminals("strobe", "900,1000", strobe.str()));

  if (!abscissa_and_joints(run, csv, c, out, error) || !run_title(run, "Capture error: ", title, error)) return false;
  std::ostringstream err;
  err << "set multiplot layout 2,1 title " << title << " noenhanced\nset xlabel 't [s]'\nset logscale y\n";
  capture_marker(run, err);
  err << "set ylabel '|e| [m]'\nplot " << csv << " using 1:(column(" << c("err_pos") << ")+1e-12) every ::1 with lines lw 1.5 title 'position error'\n"
      << "set ylabel '|de/dt| [m/s]'\nplot " << csv << " using 1:(column(" << c("err_vel") << ")+1e-12) every ::1 with lines lw 1.5 title 'velocity error'\n";
  out.push_back(both_terminals("capture_error", "900,700", err.str()));
  return true;
}

bool comparison_script(const std::vector<ScriptRun>& runs, Script& out, std::string& error) {
  struct Panel { const char* col; const char* ylabel; bool log; };
  const Panel planar[] = {{"reaction_torque", "reaction torque [N m]", false}, {"err_pos", "|e| [m]", true},
                          {"s", "s [m]", false}, {"base_theta", "base attitude [rad]", false}};
  const Panel spatial[] = {{kMomentNormColumn, "reaction moment |T| [N m]", false}, {"err_pos", "|e| [m]", true},
                           {"s", "s [m]", false}, {kAttitudeErrorColumn, "base attitude error [rad]", false}};
  const bool is_spatial = !runs.empty() && runs[0].spatial;
  for (const auto& r : runs)
    if (r.spatial != is_spatial) {
      error = "compare: " + runs[0].label + " and " + r.label + " are not both planar or both spatial runs";
      return false;
    }
  const Panel* panels = is_spatial ? spatial : planar;
  std::vector<std::string> keys(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!gp_literal("result folder name", runs[i].label, keys[i], error)) return false;
  std::ostringstream b;
  b << "set multiplot layout 2,2 title '" << (is_spatial ? "Comparison (spatial runs)" : "Comparison") << "'\nset xlabel 't [s]'\nset key bottom right font ',8'\n";
  for (int pi = 0; pi < 4; ++pi) {
    const Panel& p = panels[pi];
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

std::string campaign_data(std::size_t j) { return "campaign_" + std::to_string(j) + ".csv"; }

int campaign_figure(const std::string& name) {
  for (int i = 0; i < kCampaignFigureCount; ++i)
    if (name == kCampaignFigures[i].name) return i;
  return -1;
}

namespace {

/// Rows x columns of a multiplot with `n` panels.
std::string layout(std::size_t n) {
  const std::size_t cols = n <= 1 ? 1 : n <= 4 ? 2 : 3;
  return std::to_string((n + cols - 1) / cols) + "," + std::to_string(cols);
}

bool solver_keys(const CampaignPlot& plot, std::vector<std::string>& keys, std::string& error) {
  keys.resize(plot.solvers.size());
  for (std::size_t j = 0; j < plot.solvers.size(); ++j)
    if (!gp_literal("solver label", plot.solvers[j], keys[j], error)) return false;
  return true;
}

}  // namespace

bool campaign_histogram_script(const CampaignPlot& plot, Script& out, std::string& error) {
  std::vector<std::string> keys;
  if (!solver_keys(plot, keys, error)) return false;
  std::size_t panels = 0;
  for (int f = 0; f < kCampaignFigureCount; ++f) panels += plot.has_data.at(f);
  std::ostringstream b;
  b << "set multiplot layout " << layout(std::max<std::size_t>(panels, 1)) << " title 'Campaign: histograms per solver'\n"
    << "set ylabel 'runs'\nset key top right font ',8'\nset style fill transparent solid 0.45 border\nset yrange [0:*]\n"
    << "set xtics rotate by -30 font ',8'\n";
  if (panels == 0) b << "set label 'no completed runs' at graph 0.5,0.5 center\nplot [0:1][0:1] -1 notitle\n";
  for (int f = 0; f < kCampaignFigureCount; ++f) {
    if (!plot.has_data.at(f)) continue;
    b << (plot.log_x.at(f) ? "set logscale x\nset format x '10^{%L}'\n" : "unset logscale x\nset format x '%g'\n")
      << "set xlabel '" << kCampaignFigures[f].label
      << (plot.log_x.at(f) ? " (log scale)" : "") << "'\nplot ";
    for (std::size_t j = 0; j < keys.size(); ++j)
      b << (j ? ", " : "") << "'" << kCampaignHistData << "' index " << f << " using (($1+$2)/2):(0):1:2:(0):" << j + 3
        << " with boxxyerror lc " << j + 1 << " title " << keys[j] << " noenhanced";
    b << "\n";
  }
  out = both_terminals("campaign_histograms", "1200,800", b.str());
  return true;
}

bool campaign_scatter_script(const CampaignPlot& plot, int figure, bool log_y, Script& out, std::string& error) {
  if (figure < 0 || figure >= kCampaignFigureCount) {
    error = "scatter: no such figure";
    return false;
  }
  std::vector<std::string> keys;
  if (!solver_keys(plot, keys, error)) return false;
  std::vector<std::string> xlabels(plot.parameters.size());
  for (std::size_t i = 0; i < plot.parameters.size(); ++i)
    if (!gp_literal("parameters[" + std::to_string(i) + "].field", plot.parameters[i], xlabels[i], error)) return false;
  const std::size_t np = plot.parameters.size();
  const std::string fcol = std::to_string(np + 3 + static_cast<std::size_t>(figure));
  const std::string ccol = std::to_string(np + 2);
  std::ostringstream b;
  b << "set multiplot layout " << layout(std::max<std::size_t>(np, 1)) << " title 'Campaign: " << kCampaignFigures[figure].label
    << " against the swept parameters'\nset key top right font ',8' opaque\n"
    << (log_y ? "set logscale y\nset format y '10^{%L}'\n" : "")
    << "set ylabel '" << kCampaignFigures[figure].label << "'\n";
  if (np == 0) b << "set label 'no swept parameter' at graph 0.5,0.5 center\nplot [0:1][0:1] -1 notitle\n";
  for (std::size_t i = 0; i < np; ++i) {
    b << "set xlabel " << xlabels[i] << " noenhanced\nplot ";
    const std::string xcol = std::to_string(i + 2);
    for (std::size_t j = 0; j < keys.size(); ++j) {
      std::string missed;
      if (!gp_literal("solver label", plot.solvers[j] + " (not captured)", missed, error)) return false;
      b << (j ? ", " : "") << "'" << campaign_data(j) << "' using " << xcol << ":($" << ccol << " > 0.5 ? $" << fcol
        << " : NaN) every ::1 with points pt 7 ps 0.6 lc " << j + 1 << " title " << keys[j] << " noenhanced, '"
        << campaign_data(j) << "' using " << xcol << ":($" << ccol << " > 0.5 ? NaN : $" << fcol
        << ") every ::1 with points pt 2 ps 0.8 lc " << j + 1 << " title " << missed << " noenhanced";
    }
    b << (i == 0 ? "\nunset key\n" : "\n");  // the key once, on the first panel
  }
  out = both_terminals(std::string("campaign_scatter_") + kCampaignFigures[figure].name, "1200,800", b.str());
  return true;
}

}  // namespace capture::plot
