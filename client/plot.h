// The paper's figures from a run's files, rendered by gnuplot (Debian's
// gnuplot-nox, driven as a subprocess): PNG and SVG.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "plot_script.h"
#include "scenario/statistics.h"

namespace capture::plot {

/// One run's files: trajectory.csv, summary.json, scenario.json (for the arm geometry).
struct RunFiles {
  std::string label;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  v1::Scenario scenario;
  v1::RunSummary summary;
  int col(const std::string& name) const;  ///< -1 if absent
  /// summary.json trajectory_format "spatial/1": a URDF robot (scenario.json holds its text).
  bool spatial() const { return summary.trajectory_format() == "spatial/1"; }
};

/// Reads a result folder. False with `error` naming the file.
bool load_run(const std::string& dir, RunFiles& out, std::string& error);

/// strobe (arm + target + reaction torque), abscissa (s, ds, dds), joints (q, dq, ddq),
/// capture_error: .png and .svg each, in out_dir, with the .gp scripts (plot_script.h) and their
/// data files (data.csv, arm.dat). False with `error` naming a bad label field or missing column.
/// A spatial run: the strobe in 3D (oblique view, xy, xz, yz projections) with the arm from the
/// URDF of scenario.json (forward kinematics at each strobe row's q), the reaction moment
/// Tx, Ty, Tz, |T| and the base attitude error beneath; capture_error adds err_rot, err_wrot
/// for POSE runs.
bool render_run(const RunFiles& run, const std::string& out_dir, std::string& error);

/// compare.png/.svg: reaction torque, capture error, arc length and base attitude, overlaid
/// (run i read from data_<i>.csv in out_dir). Spatial runs: |T| and the base attitude error
/// angle; planar and spatial runs together are an error.
bool render_comparison(const std::vector<RunFiles>& runs, const std::string& out_dir, std::string& error);

/// A campaign's figures in out_dir: campaign_histograms.png/.svg
/// (one panel per figure of plot_script.h kCampaignFigures, the solvers
/// overlaid; log10 bins when a figure spans more than 3 decades) and, per
/// name in `scatter` (kCampaignFigures names), campaign_scatter_<name>.png/.svg
/// against every swept parameter. Over the COMPLETED runs of `results`.
/// Data files: campaign_<j>.csv, campaign_hist.csv. False with `error`.
bool render_campaign(const v1::Sweep& sweep, const std::vector<io::PointResult>& results,
                     const std::vector<std::string>& scatter, const std::string& out_dir, std::string& error);

/// Writes dir/NAME.gp and runs gnuplot there (it writes NAME.png and NAME.svg), as the figures
/// above are drawn. False with `error`.
bool render_script(const std::string& dir, const Script& script, std::string& error);
/// Writes a data file of the figures (a symbolic link there is removed, never written through).
bool write_plot_file(const std::string& file, const std::string& text, std::string& error);
/// An executable `gnuplot` in one of $PATH's folders (what posix_spawnp would run).
bool gnuplot_available();

}  // namespace capture::plot
