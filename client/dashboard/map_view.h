// A finished map campaign as the dashboard draws it (/api/sweeps/<id>/map): the grid, the
// per-solver figures of every cell (the map figures' values: client/map.h), and the overlays.
#pragma once

#include <string>
#include <vector>

#include "client/map.h"

namespace capture::dashboard {

/// The figure keys of the JSON, in the order of map::kMapFigures (without "map_").
inline constexpr const char* kMapViewFigures[] = {"captured", "capture_time", "reaction_torque", "reaction_sigma",
                                                  "joint_rate"};

/// {"name", "state", "scenario", "plane", "axes":[a,b], "fixed":{"axis","value"}, "xs":[..] [m],
/// "ys":[..] [m], "solvers":[..], "threshold" [N m], "region_solver", "base":[x,y] [m],
/// "target":[x,y] [m], "arm":[[x,y]..] [m], "reach":[[[x,y]..]..] [m] (the section's polylines),
/// "missing", "cells":[per solver {"captured":[category 0..3], "capture_time" [s],
/// "reaction_torque" [N m], "reaction_sigma", "joint_rate", "reactionless":[bool]}]}: each list
/// nx * ny long, cell ix * ny + iy; a value the figures do not draw (NaN, a run that did not
/// COMPLETE) is null. Strings escaped as every dashboard string (json_string).
std::string map_view_json(const std::string& name, const std::string& state, const map::Map& m,
                          const std::vector<map::Cell>& cells, long missing);

}  // namespace capture::dashboard
