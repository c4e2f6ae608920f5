// The JSON capture-dashboard sends to pages (/api and /events), built from
// plain values so that it has no DDS, HTTP or gRPC dependency (the fuzz preset
// builds it: fuzz/fuzz_dashboard_json.cpp).
//
// Every string is escaped for JSON and for embedding in HTML: '<', '>', '&',
// U+2028 and U+2029 as \uXXXX, control characters as \u00XX, and a byte that
// is not well-formed UTF-8 as U+FFFD. Non-finite numbers are null.
#pragma once

#include <array>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

namespace capture::spatial {
struct SpatialModel;
}

namespace capture::dashboard {

/// `s` as a quoted JSON string (see above).
std::string json_string(std::string_view s);
/// Shortest round-trip decimal, or null if not finite.
std::string json_number(double v);

/// A run as the run list shows it (RunEvent, and GetRun for the scenario name).
struct RunSummary {
  std::string id, scenario, state = "UNKNOWN", failure;
  bool captured = false;
  double capture_time_s = 0, max_abs_reaction_torque_Nm = 0, base_attitude_drift_rad = 0;
  bool held = false;              ///< final update: held within the hold band
  double capture_lost_time_s = 0; ///< > 0 once the capture was lost
  long seq = 0;  ///< order of first sight in this dashboard
};
std::string update_json(const RunSummary& r, std::string_view kind);

/// One RunState sample.
struct Sample {
  std::string id, phase;
  double t_s = 0;
  std::array<double, 3> base{};  ///< x [m], y [m], theta [rad]
  std::vector<double> q_rad;
  std::array<double, 2> ee_m{}, target_m{};
  double reaction_torque_Nm = 0, err_pos_m = 0, err_vel_mps = 0;
  double reaction_torque_peak_Nm = 0;  ///< max |T| over the stages since the previous row
  // Spatial runs (RunState v1.1): then "spatial":true, and ee/target are 3-vectors.
  bool spatial = false;
  std::array<double, 3> ee3_m{}, grasp_m{}, reaction_moment_Nm{}, reaction_force_N{};
  std::array<double, 3> base_position_m{};
  std::array<double, 4> base_quat{1, 0, 0, 0};  ///< (w, x, y, z) base frame -> world
  double err_rot_rad = 0;
  /// The latest link frames (RunFrames): per body [x, y, z, qw, qx, qy, qz] [m, -], world; and parents.
  std::vector<double> frames;
  std::vector<int> parent;
  double frames_t_s = 0;  ///< [s] the instant of `frames`
};
std::string sample_json(const Sample& s);

/// The arm: base mount point [m] and link lengths [m].
std::string geometry_json(double mount_x_m, double mount_y_m, const std::vector<double>& lengths_m);

/// One history point: t [s], reaction torque (planar) or |reaction moment| (spatial) [N m], err_pos [m],
/// ee x, y, z [m], reaction moment x, y, z [N m] (spatial; 0 planar), target (grasp point) x, y, z [m].
using HistoryPoint = std::array<double, 12>;
/// /api/runs/<id>: geometry, update and last are JSON texts from the functions above, or empty for null.
std::string run_json(std::string_view id, const std::string& geometry, const std::string& update, const std::string& last,
                     const std::deque<HistoryPoint>& history);

/// A spatial robot for drawing: {"spatial":true,"parent":[-1,0,..],"names":[..],
/// "base_box":{"size":[lx,ly,lz] [m],"center":[x,y,z] [m] base frame,"quat":[w,x,y,z] base frame}}.
/// The base box is the uniform box with the base's mass and principal moments
/// (I_xx = m (l_y^2 + l_z^2) / 12 ...), on its principal axes about its centre of mass.
std::string spatial_geometry_json(const spatial::SpatialModel& m);

/// Rows a trajectory is thinned to for a page (evenly strided, the first and last kept).
inline constexpr std::size_t kTrajectoryRows = 1200;

/// /api/runs/<id>/trajectory from a trajectory.csv (capture-sim's, or
/// GetRunResult's chunks concatenated): {"id","kind":"planar"|"spatial",
/// "rows_total":N,"columns":[names],"rows":[[..]..]} with at most max_rows rows
/// and only the columns a page draws (t, base pose, q, ee, target, reaction, s, errors);
/// for a spatial run with its model, "frames": per row, the world placement
/// of every body 0..n as [x,y,z,qw,qx,qy,qz]* (forward kinematics of the row's
/// base pose and q). "" and `error` set if the CSV is malformed (the rule named).
std::string trajectory_json(std::string_view id, std::string_view csv, const spatial::SpatialModel* model,
                            std::string& error, std::size_t max_rows = kTrajectoryRows);

}  // namespace capture::dashboard
