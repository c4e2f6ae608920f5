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
/// At most this many bytes in a robot, link or joint name: names are repeated in every
/// run summary, every MCAP JointState and TF frame, every figure, so their length bounds
/// what a run's outputs weigh (the longest name of the field URDFs here has 28).
inline constexpr std::size_t kMaxUrdfNameBytes = 128;

struct UrdfError {
  std::string element;  ///< e.g. "link 'arm_3'", "joint 'wrist'", "robot"
  std::string rule;     ///< what is wrong
  std::string to_string() const { return element + ": " + rule; }
};

/// What the loader assumed where the document is silent or uses urdfdom's
/// placeholders: the element and what was done (docs/robots.md).
using UrdfWarning = UrdfError;

/// A base the URDF's root link is fixed to (an arm description with a fixed,
/// massless root mounted on a spacecraft): the base's inertia and the pose of
/// the root link on it. The base becomes body 0, the root link one of its frames.
struct BaseMount {
  std::string name = "mount";        ///< frame name of the base's own frame
  double mass = 0.0;                 ///< [kg] > 0
  spatial::Vector3d com = spatial::Vector3d::Zero();      ///< [m] base frame
  spatial::Matrix3d I_com = spatial::Matrix3d::Zero();    ///< [kg m^2] about com, base axes
  spatial::Placement X_base_root;    ///< the root link's frame in the base's frame
};

struct LoadOptions {
  const BaseMount* mount = nullptr;  ///< nullptr: the root link is the free base
};

/// Parses and checks; on success fills `out` and returns true. On failure
/// `errors` lists every problem found (at least one) and `out` is unspecified.
/// `warnings` (optional) receives what was assumed (cleared first).
/// Rules: see docs/robots.md and docs/spatial.md (root = free base, or a
/// mount; revolute, continuous, prismatic moving joints; fixed joints merged
/// exactly; a mimic joint locked at its offset; floating, planar rejected;
/// <dynamics> damping and friction kept as joint losses; a revolute or
/// prismatic joint without <limit>, and urdfdom's placeholders 0, read as no
/// limit; positive mass and positive-definite inertia obeying the triangle
/// inequality on every moving body after merging (a merged link may have zero
/// or semi-definite inertia, or no mass); non-zero axis; one root, no loop; at
/// most spatial::kMaxJoints moving joints; at most kMaxUrdfBytes of text).
bool load_urdf(const std::string& urdf_text, spatial::SpatialModel& out, std::vector<UrdfError>& errors,
               std::vector<UrdfWarning>* warnings = nullptr, const LoadOptions& options = {});

}  // namespace capture::urdf_io
