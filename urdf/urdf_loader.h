// URDF text -> capture::spatial::SpatialModel, parsed with Debian's urdfdom.
// urdfdom's console_bridge messages are captured (never printed) and become
// errors. Every error names the URDF element (link or joint) and the rule.
#pragma once

#include <string>
#include <vector>

#include "core/spatial/model.h"

namespace capture::urdf_io {

/// [bytes] URDF text larger than this is rejected before parsing.
inline constexpr std::size_t kMaxUrdfBytes = 1024 * 1024;
/// Joints of a document, fixed ones included (at most spatial::kMaxJoints of
/// them moving). urdfdom recurses once per link along a chain; this bounds its
/// stack depth (a 1 MiB chain of ~10^4 fixed links needs ~15,600 frames).
inline constexpr std::size_t kMaxUrdfJoints = 1024;

struct UrdfError {
  std::string element;  ///< e.g. "link 'arm_3'", "joint 'wrist'", "robot"
  std::string rule;     ///< what is wrong
  std::string to_string() const { return element + ": " + rule; }
};

/// Parses and checks; on success fills `out` and returns true. On failure
/// `errors` lists every problem found (at least one) and `out` is unspecified.
/// Rules: see docs/spatial.md (root = free base; revolute, continuous,
/// prismatic moving joints; fixed joints merged exactly; floating, planar,
/// mimic, non-zero dynamics damping/friction rejected; positive mass and
/// positive-definite inertia obeying the triangle inequality on every moving
/// body; non-zero axis; one root, no loop; at most spatial::kMaxJoints moving
/// joints; at most kMaxUrdfBytes of text).
bool load_urdf(const std::string& urdf_text, spatial::SpatialModel& out, std::vector<UrdfError>& errors);

}  // namespace capture::urdf_io
