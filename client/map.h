// Reactionless capture maps (capture-sim map, docs/maps.md): a GRID sweep of
// the target's position at t = 0 over a plane, each cell run once per solver
// from the scenario's start state, tabulated (map.csv, map.json) and drawn
// (heat maps through gnuplot, as plot.h draws runs).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "capture/v1/sweep.pb.h"
#include "plot_script.h"

namespace capture::map {

/// One axis of the grid, from "--x MIN:MAX:N".
struct Axis {
  double min = 0, max = 0;
  long count = 0;
};

inline constexpr double kMaxCoordinate = 1e6;  ///< [m] |MIN|, |MAX| of an axis
inline constexpr double kMinCell = 1e-6;        ///< [m] the smallest grid spacing

/// Parses "MIN:MAX:N" (MIN, MAX finite decimals, N a whole number). False with
/// `error` naming `option` and the rule: malformed, N < 2, MIN >= MAX, |MIN| or |MAX| above
/// kMaxCoordinate, a spacing below kMinCell.
bool parse_axis(const std::string& option, const std::string& text, Axis& out, std::string& error);

/// The rules of parse_axis on an axis given as numbers (Sweep.map.x, .y). False with `error`
/// naming `option` and the rule.
bool check_axis(const std::string& option, const Axis& a, std::string& error);

/// The solver kinds a map may compare, in the order of Solver.Kind.
inline constexpr const char* kMapSolvers[] = {"LS", "LSE", "LSEI", "WEIGHTED"};
/// "LSE,LS" -> {"LSE", "LS"}. False with `error` naming --solvers: an empty
/// list or entry, an unknown name, a name given twice.
bool parse_solvers(const std::string& text, std::vector<std::string>& out, std::string& error);

/// Reactionless solvers: every kind but LS (the ones whose runs report min_reaction_sigma).
inline bool reactionless(const std::string& solver) { return solver != "LS"; }

/// How errors name what the user gave: capture-sim map's options, or the server's fields.
struct Names {
  std::string x = "--x", y = "--y", plane = "--plane", at = "--at", solvers = "--solvers", threshold = "--threshold";
  std::string scenario = "scenario ";  ///< before a base scenario field ("scenario capture.method")
  std::string other = "map: ";         ///< before any other sweep problem
  static Names server() {              ///< SubmitSweep's: sweep.map.<field>
    return {"sweep.map.x", "sweep.map.y", "sweep.map.plane", "sweep.map.at", "sweep.map.solvers", "sweep.map.threshold",
            "sweep.base.", "sweep: "};
  }
};

/// What the user asked for (capture-sim map's options).
struct Request {
  Names names;                ///< how errors name the options
  Axis x, y;                  ///< the plane's first and second axis
  std::string plane;          ///< "xy", "xz", "yz"; empty: not given (xy)
  bool has_at = false;        ///< --at given
  double at = 0;              ///< the third coordinate [m]
  std::vector<std::string> solvers = {"LSE", "LS"};
  double threshold = 1e-9;    ///< [N m] the reactionless region: peak |T| <= threshold
};

/// The map a request makes of a scenario: its plane and the sweep that runs it.
struct Map {
  std::string plane = "xy";       ///< "xy" for a planar robot
  char axis[2] = {'x', 'y'};      ///< target.position components of the map's x and y
  char fixed_axis = 'z';          ///< the third component
  double fixed = 0;               ///< its value [m] (the scenario's, or --at)
  bool spatial = false;
  std::vector<double> xs, ys;     ///< grid values (as the sweep computes them)
  std::vector<std::string> solvers;
  double threshold = 1e-9;
  std::string scenario_name;
  double base[2] = {0, 0};        ///< base position at t = 0, in the plane [m]
  double target[2] = {0, 0};      ///< the scenario's own target position, in the plane [m]
  double target_velocity[2] = {0, 0};  ///< [m/s] in the plane
  /// The arm at its start posture, projected on the plane [m]: planar, the base's centre of mass,
  /// joints 1..n and the end-effector; URDF, the base frame's origin, the joint origins of the
  /// chain to the end-effector's body and the end-effector point (core forward kinematics at t = 0).
  std::vector<std::array<double, 2>> arm;
  /// The free-floating reach at t = 0 (core/reach_check.h): radii [r_min, r_max] about
  /// C + R_b w0_base (C the system centre of mass, R_b the base's orientation at t = 0).
  /// kAnnulus: the planar annulus (a planar robot, or a URDF robot's POSITION_XY task, its xy
  /// projections: a cylinder about z in 3-D); kShell: the spherical shell of a URDF robot's
  /// POSITION and POSE tasks; kNone: none (a URDF robot with a prismatic joint, say).
  enum class Reach { kNone, kAnnulus, kShell } reach = Reach::kNone;
  double reach_centre[3] = {0, 0, 0};  ///< [m] world x, y, z (planar: z = 0)
  double reach_r_min = 0, reach_r_max = 0;  ///< [m]
  v1::Sweep sweep;                ///< GRID over target.position.<axis[0]>, <axis[1]>; Sweep.solvers
};

/// Builds the map of `scenario` (loaded, URDF resolved, valid). False with
/// every problem in `errors`, each naming the option and the rule (--plane or
/// --at on a planar robot, too many runs, a solver that does not fit the scenario).
bool make_map(const v1::Scenario& scenario, const Request& request, Map& out, std::vector<std::string>& errors);

/// The map of a Sweep whose `map` is set (SubmitSweep): design, seed, samples, parameters and
/// solvers unset, every MapDesign field checked (errors naming sweep.map.<field> and the rule), then
/// make_map of sweep.base: `out` is the map's GRID sweep (capture-sim map's, point for point) with
/// `map` kept. False with every problem in `errors`.
bool map_sweep(const v1::Sweep& in, v1::Sweep& out, std::vector<std::string>& errors, Map* map = nullptr);

/// Solver `kind` for the base scenario: base.solver with its kind replaced and
/// the fields that kind does not take dropped (LS: the reaction and recovery
/// settings; every kind but WEIGHTED: the weights; every kind but LSEI: joint_bounds).
v1::Solver solver_for(const v1::Solver& base, const std::string& kind);

/// One cell x solver of a map: the figures of its run.
struct Cell {
  long ix = 0, iy = 0;
  double x = 0, y = 0;
  int solver = 0;
  std::string outcome = "MISSING";  ///< COMPLETED, FAILED, INVALID, IO_ERROR, MISSING
  bool captured = false, held = false;
  double capture_time;            ///< [s] NaN: not captured
  double max_abs_reaction_torque; ///< [N m] NaN: no run
  double min_reaction_sigma;      ///< NaN: LS, or no run
  double joint_rate_fraction;     ///< max over joints of max |qd| / velocity limit; NaN: no limit declared
  bool reactionless = false;      ///< COMPLETED, captured and max |T| <= threshold
};

/// The cell figures of run (k, solver) from its summary (`s` null: MISSING).
Cell cell(const Map& m, const v1::Scenario& base, long k, int solver, const v1::RunSummary* s);

/// Category of a cell in the captured-and-held figure: 0 not captured, 1 captured but not held,
/// 2 captured and held, 3 the run FAILED, was INVALID or is missing.
int category(const Cell& c);

/// map.csv: header and one row per cell x solver (cells in sweep order, solvers inner).
std::string map_csv(const Map& m, const std::vector<Cell>& cells);
/// map.json: the grid axes, plane, fixed coordinate, solvers, threshold, scenario name.
std::string map_json(const Map& m, long missing);

/// The figure names (each NAME.png and NAME.svg).
inline constexpr const char* kMapFigures[] = {"map_captured", "map_capture_time", "map_reaction_torque",
                                              "map_reaction_sigma", "map_joint_rate"};
/// Data files of the figures (fixed names, in the figure folder): per solver j map_<j>.csv, the
/// reactionless region's edges, the marks (base, target, velocity).
std::string map_data(std::size_t j);
inline constexpr const char* kMapRegionData = "map_region.csv";
inline constexpr const char* kMapMarksData = "map_marks.csv";
inline constexpr const char* kMapArmData = "map_arm.csv";      ///< the arm's polyline (index 0) and joints
inline constexpr const char* kMapReachData = "map_reach.csv";  ///< the reach's section: polylines, blank-line separated

/// The gnuplot scripts of the map figures (pure: labels through plot::gp_literal).
bool map_scripts(const Map& m, const std::vector<Cell>& cells, std::vector<plot::Script>& out, std::string& error);
/// The data files' text: map_<j>.csv, the region edges, the marks.
std::string map_data_text(const Map& m, const std::vector<Cell>& cells, int solver);
std::string map_region_text(const Map& m, const std::vector<Cell>& cells);
std::string map_marks_text(const Map& m);
std::string map_arm_text(const Map& m);
/// The section of the reach on the map plane, as polylines [m] (circles of 241 points, or
/// straight lines across the frame for an annulus cut along z); empty when the plane misses it.
std::vector<std::vector<std::array<double, 2>>> reach_section(const Map& m);
std::string map_reach_text(const Map& m);

/// The solver whose region is drawn: the first reactionless one of the map (-1: none).
int region_solver(const Map& m);

}  // namespace capture::map
