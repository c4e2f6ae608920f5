// Parameter sweeps: expand a capture.v1.Sweep into points, set scenario
// fields by path, and tabulate results (sweep.csv).
#pragma once

#include <string>
#include <vector>

#include "capture/v1/sweep.pb.h"
#include "scenario/scenario_io.h"

namespace capture::io {

inline constexpr long kMaxSweepPoints = 100000;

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

/// The scenario of point k: base with the point's values set.
bool point_scenario(const v1::Sweep& sweep, long k, v1::Scenario& out, std::string& error);

/// sweep.csv header and one row per point.
std::string sweep_csv_header(const v1::Sweep& sweep);
std::string sweep_csv_row(long k, const std::vector<double>& values, const v1::RunSummary& s);

}  // namespace capture::io
