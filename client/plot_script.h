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
/// Arm instants drawn in a stroboscopic view (planar and spatial).
inline constexpr int kStrobeFrames = 12;
/// Spatial runs: data.csv is trajectory.csv plus these columns, computed by the plotter
/// (plot.cpp) from the run's rows and scenario:
inline constexpr const char* kAttitudeErrorColumn = "base_attitude_error";  ///< [rad] 2 atan2(|vec(q0^-1 q)|, |w|)
inline constexpr const char* kMomentNormColumn = "reaction_t_norm";         ///< [N m] |T|
/// Grasp runs (trajectory.csv with grasp_fx..grasp_tz): |f| and |moment| of the grasp wrench on the target.
inline constexpr const char* kGraspForceNormColumn = "grasp_f_norm";   ///< [N] |(grasp_fx, grasp_fy, grasp_fz)|
inline constexpr const char* kGraspTorqueNormColumn = "grasp_t_norm";  ///< [N m] |(grasp_tx, grasp_ty, grasp_tz)|
/// Spatial arm.dat: per instant k four gnuplot indexes of segments, one a row
/// x0,y0,z0,x1,y1,z1 [m], world (drawn `with vectors nohead`: a tree needs no path order).
/// 4k: the arm (per body: parent joint frame -> the body's joint frame; then the end-effector
/// body's frame -> the end-effector point), 4k+1: the 12 base box edges (the box of the base's
/// mass and principal moments), 4k+2: the end-effector point from forward kinematics (a
/// segment of zero length), 4k+3: target body origin -> grasp point.
inline constexpr int kSpatialArmIndexes = 4;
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
  // Spatial runs (summary.trajectory_format "spatial/1"): links is the number of moving joints.
  bool spatial = false;
  bool pose = false;                      ///< POSE task: err_rot, err_wrot
  bool has_target = true;                 ///< false for OPEN_LOOP (target columns are 0)
  bool grasp = false;                     ///< grasp_* columns (capture.grasp_model set): the grasp wrench panel
  std::vector<std::string> joint_names;   ///< summary.joint_names (labels; may be empty)
};

struct Script {
  std::string name;  ///< fixed base name: name.gp writes name.png and name.svg
  std::string text;  ///< the whole script, both terminals
};

/// The spatial trajectory.csv columns the figures read (n moving joints), the plotter's
/// derived columns included.
std::vector<std::string> spatial_required_columns(int joints, bool pose);

/// strobe, abscissa, joints, capture_error: they read kRunData and kArmData.
/// A spatial run (run.spatial): the strobe is a 3D oblique view with the xy, xz and yz
/// projections, the reaction moment Tx, Ty, Tz, |T| and the base attitude error beneath; a grasp
/// run (run.grasp) the grasp wrench |f| [N] and |moment| [N m] between the two.
/// False with `error` naming the field (control character) or the missing column.
bool run_scripts(const ScriptRun& run, std::vector<Script>& out, std::string& error);

/// compare: reads comparison_data(i) for run i. All planar or all spatial (else an error).
bool comparison_script(const std::vector<ScriptRun>& runs, Script& out, std::string& error);

// ------------------------------------------------------------ campaigns

/// The figures of a campaign's runs, columns of campaign_<j>.csv after
/// index, the swept parameters (one column each) and captured (0/1).
struct CampaignFigure {
  const char* name;   ///< RunSummary field ("max_abs_reaction_torque"); also the --y name
  const char* label;  ///< axis label with unit
};
inline constexpr CampaignFigure kCampaignFigures[] = {
    {"max_abs_reaction_torque", "peak reaction |T| [N m]"},
    {"base_attitude_drift", "attitude drift [rad]"},
    {"capture_time", "capture time [s]"},
    {"max_abs_ddq", "peak joint acceleration [rad/s^2]"},
    {"time_saturated", "time saturated [s]"},
    {"estimation_position_error_at_capture", "estimation error at capture [m]"},
    // Grasp runs (RunSummary's grasp fields; absent: no grasp made, or COMPLIANT for the impulse).
    {"grasp_peak_force", "peak grasp |f| [N]"},
    {"grasp_peak_torque", "peak grasp |moment| [N m]"},
    {"grasp_linear_impulse", "grasp |linear impulse| [N s]"},
    {"contact_energy_lost", "contact energy lost [J]"},
};
inline constexpr int kCampaignFigureCount = 10;
/// Solver j's completed runs: index, parameters..., captured, the figures (NaN: none).
std::string campaign_data(std::size_t j);
/// The histograms' bins: one gnuplot index per figure, rows lo,hi,count_0..count_{S-1}.
inline constexpr const char* kCampaignHistData = "campaign_hist.csv";
/// The 0-based figure of `name` in kCampaignFigures, -1 if none.
int campaign_figure(const std::string& name);

struct CampaignPlot {
  std::vector<std::string> solvers;     ///< labels (Sweep.solvers)
  std::vector<std::string> parameters;  ///< swept field paths, campaign_<j>.csv columns 2..
  /// Per figure of kCampaignFigures: bins on a log10 axis; false: no run has the figure (not drawn).
  std::vector<bool> log_x, has_data;
};

/// campaign_histograms: one panel per figure with data, the solvers overlaid.
bool campaign_histogram_script(const CampaignPlot& plot, Script& out, std::string& error);

/// campaign_scatter_<figure>: the figure against each swept parameter (one
/// panel each), a colour per solver, captured runs filled, the others crosses.
/// log_y: a log10 figure axis.
bool campaign_scatter_script(const CampaignPlot& plot, int figure, bool log_y, Script& out, std::string& error);

}  // namespace capture::plot
