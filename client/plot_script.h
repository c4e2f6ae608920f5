// The gnuplot scripts of the paper's figures, as a pure function of a run's
// labels and column layout (no files, no processes: fuzz/fuzz_plot_script.cpp
// checks it). No byte of data ever reaches gnuplot as program text:
//  - the rows go through data files whose names are fixed here (data.csv,
//    arm.dat, data_<i>.csv), relative to gnuplot's working folder, which the
//    caller sets to the figure folder: no path is ever written into a script,
//    so no file name can start with '<' or '|' (gnuplot would run a shell);
//  - labels (folder names, summary.method, summary.solver) become gnuplot
//    single-quoted strings (no backquote substitution, no macros, no escapes;
//    a quote is doubled) shown `noenhanced`; a control character (which could
//    end the command line) is an error naming the field.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace capture::plot {

inline constexpr const char* kRunData = "data.csv";  ///< one run's rows, in its figure folder
inline constexpr const char* kArmData = "arm.dat";   ///< the stroboscopic arm frames
/// The comparison's copy of run i's rows: data_<i>.csv.
std::string comparison_data(std::size_t i);

/// `text` as a gnuplot single-quoted string literal ('' for a quote). False
/// with `error` naming `field` if it holds a control character (< 0x20, 0x7f).
bool gp_literal(const std::string& field, const std::string& text, std::string& out, std::string& error);

/// The trajectory.csv columns the figures read, for an arm of `links` links.
std::vector<std::string> required_columns(int links);

struct ScriptRun {
  std::string label;                 ///< the result folder's name
  std::string method;                ///< summary.method
  std::string solver;                ///< summary.solver
  std::vector<std::string> columns;  ///< trajectory.csv header
  int links = 0;
  double capture_time = -1;          ///< [s]; < 0 (or not finite): not captured
};

struct Script {
  std::string name;  ///< fixed base name: name.gp writes name.png and name.svg
  std::string text;  ///< the whole script, both terminals
};

/// strobe, abscissa, joints, capture_error: they read kRunData and kArmData.
/// False with `error` naming the field (control character) or the missing column.
bool run_scripts(const ScriptRun& run, std::vector<Script>& out, std::string& error);

/// compare: reads comparison_data(i) for run i.
bool comparison_script(const std::vector<ScriptRun>& runs, Script& out, std::string& error);

}  // namespace capture::plot
