// Parameter sweeps: expand a capture.v1.Sweep into points, set scenario
// fields by path, and tabulate results (sweep.csv).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "capture/v1/sweep.pb.h"
#include "core/uncertainty/rng.h"
#include "scenario/scenario_io.h"

namespace capture::io {

inline constexpr long kMaxSweepPoints = 100000;
/// A sweep parameter's field path (`capture.kp`, `initial_state.q[2]`) has at most this many characters.
inline constexpr std::size_t kMaxFieldPath = 256;

/// Checks the sweep (design, parameters, field paths, count limits) and
/// loads base_file relative to `sweep_dir`. Fills `base`. A base with
/// robot.urdf_file gets its URDF inlined (resolve_urdf_file: the base's folder,
/// then `robots_library`). Every problem named.
std::vector<FieldError> prepare_sweep(v1::Sweep& sweep, const std::string& sweep_dir,
                                      const std::string& robots_library = robots_dir());

/// Number of points of a prepared sweep.
long sweep_size(const v1::Sweep& sweep);

/// The parameter values of point k (one per parameter, in order).
std::vector<double> sweep_point(const v1::Sweep& sweep, long k);

/// Sets a numeric field by path ("robot.links[2].mass"). False with `error`.
bool set_field(v1::Scenario& sc, const std::string& path, double value, std::string& error);

/// The scenario of point k: base with the point's values set (and, with
/// Sweep.solvers, solvers[0]). Same as point_scenario(sweep, k, 0, ...).
bool point_scenario(const v1::Sweep& sweep, long k, v1::Scenario& out, std::string& error);

/// The scenario of point k run with solver `solver` (an index into
/// Sweep.solvers, which replaces base.solver; ignored when that is empty):
/// base with the point's values set, sensing.seed = sweep_sensing_seed(sweep, k)
/// when the base has a sensing section (unless a parameter sets it), and the
/// name "<base name>#<k>" ("#<k>/<solver label>" with solvers).
bool point_scenario(const v1::Sweep& sweep, long k, int solver, v1::Scenario& out, std::string& error);

/// Runs per point: the number of Sweep.solvers, at least 1.
int sweep_solver_count(const v1::Sweep& sweep);

/// The label of solver j: its kind ("LSE", "LS"), "_2", "_3" on a repeated
/// kind; Sweep.solvers empty: base.solver's kind.
std::string sweep_solver_label(const v1::Sweep& sweep, int j);

/// splitmix64 (core/uncertainty/rng.h, docs/campaigns.md "Random numbers"):
/// output number `index` (0-based) of the splitmix64 sequence started at `seed`.
using capture::derive_seed;

/// The sensing.seed of point k: derive_seed(derive_seed(sweep.seed, k), 0).
std::uint64_t sweep_sensing_seed(const v1::Sweep& sweep, long k);

/// sweep.csv header and one row per point (with Sweep.solvers: one row per
/// point and solver, and a "solver" column after "index").
std::string sweep_csv_header(const v1::Sweep& sweep);
std::string sweep_csv_row(long k, const std::vector<double>& values, const v1::RunSummary& s);
std::string sweep_csv_row(const v1::Sweep& sweep, long k, int solver, const std::vector<double>& values,
                          const v1::RunSummary& s);

/// point_scenario, then validate: true with `out` the valid scenario of point k and solver `solver`;
/// false with `invalid` the run's summary (outcome INVALID, failure the reason or the validation
/// errors "; "-joined), as capture-sim sweep and capture.sweep (Python) record it.
bool valid_point_scenario(const v1::Sweep& sweep, long k, int solver, v1::Scenario& out, v1::RunSummary& invalid);

}  // namespace capture::io
