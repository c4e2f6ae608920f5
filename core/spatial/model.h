// The constant model of a spatial free-floating robot: a free base (6 DOF)
// and a kinematic tree of up to kMaxJoints moving joints (revolute or
// prismatic). Built from a URDF document by urdf/urdf_loader.h; the core
// never sees URDF or protobuf.
//
// Conventions (docs/spatial.md):
// - Body 0 is the base: the URDF root link, with the fixed children merged
//   into it. Body i (1..n) is the child of moving joint i. Joints are numbered
//   in pre-order depth-first order from the root, passing through fixed
//   joints, a link's child joints in the URDF document's order; so
//   parent[i] < i.
// - Configuration q (nq = 7 + n): [p_base (3) world; quat (w, x, y, z) base
//   frame to world, Hamilton; joint positions (n)] [m, -, rad or m].
// - Velocity v (nv = 6 + n): [v_base (3): velocity of the base frame's origin,
//   world; omega_base (3): angular velocity, world; qd (n)].
// - Acceleration vdot = d v / dt: [classical acceleration of the base origin,
//   world; angular acceleration, world; qdd]. H(q) vdot + c(q, v) = [0; 0; tau].
// - No gravity, no external force.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

namespace capture::spatial {

inline constexpr int kMaxJoints = 64;                 // moving joints n
inline constexpr int kBaseDof = 6;                    // free base
inline constexpr int kMaxNv = kBaseDof + kMaxJoints;  // 70
inline constexpr int kMaxNq = kMaxNv + 1;             // quaternion: 4 numbers for 3 DOF
inline constexpr int kMaxBodies = kMaxJoints + 1;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// Fixed-capacity generalized vectors and matrices: storage inline, no heap
/// in the step loop whatever n.
using VecQ = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxNq, 1>;    ///< nq = 7 + n
using VecV = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxNv, 1>;    ///< nv = 6 + n, or n
using MatV = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxNv, kMaxNv>;  ///< nv x nv
/// 6 x nv matrices (frame Jacobians, base rows).
using Mat6V = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxNv>;
using Mat3V = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxNv>;

/// A rigid placement: a point with coordinates p_child in the child frame is
/// at R * p_child + p in the parent frame.
struct Placement {
  Matrix3d R = Matrix3d::Identity();
  Vector3d p = Vector3d::Zero();  ///< [m]
};

enum class JointType { kRevolute, kPrismatic };

/// URDF limit values; infinite where not given (continuous joints: position unbounded).
struct SpatialJointLimits {
  double lower = -kInf;     ///< [rad] or [m]
  double upper = kInf;      ///< [rad] or [m]
  double velocity = kInf;   ///< [rad/s] or [m/s], bound on |qd|
  double effort = kInf;     ///< [N m] or [N], bound on |tau|
};

/// Rigid-body inertia: mass, centre of mass and rotational inertia about the
/// centre of mass, all in the body's frame.
struct BodyInertia {
  double mass = 0.0;                         ///< [kg]
  Vector3d com = Vector3d::Zero();           ///< [m] body frame
  Matrix3d I_com = Matrix3d::Zero();         ///< [kg m^2] about com, body frame axes
};

/// A named frame rigidly attached to a body: a URDF link (also one merged
/// into its parent by a fixed joint).
struct Frame {
  std::string name;   ///< URDF link name
  int body = 0;       ///< body it is attached to (0: base)
  Placement X_body;   ///< the frame in the body's frame
};

struct SpatialModel {
  std::string name;                      ///< URDF robot name
  int n = 0;                             ///< moving joints
  /// Per body 0..n (size n + 1).
  std::vector<int> parent;               ///< parent body; -1 for the base
  std::vector<BodyInertia> inertia;      ///< after merging fixed children
  std::vector<std::string> body_names;   ///< URDF link name of the body's own link
  /// Per joint 1..n, stored at index i (index 0 unused, kept for alignment with bodies).
  std::vector<std::string> joint_names;  ///< URDF joint names
  std::vector<JointType> joint_type;
  std::vector<Placement> X_tree;         ///< joint frame in the parent body's frame (q = 0)
  std::vector<Vector3d> axis;            ///< unit joint axis, joint frame (= child body frame)
  std::vector<SpatialJointLimits> limits;
  /// Joint losses (URDF <dynamics>), per joint at index i (index 0 unused, 0):
  /// internal torques between the joint's two bodies,
  ///   tau_loss_i = -damping_i qd_i - friction_i tanh(qd_i / friction_smoothing_velocity)
  /// (docs/robots.md), applied by forward_dynamics and compensated by
  /// inverse_dynamics_free_floating. Both empty: no losses (the loader
  /// leaves them empty for a lossless robot, which then runs exactly as
  /// before); otherwise both of size n + 1.
  std::vector<double> damping;   ///< [N m s/rad] or [N s/m] viscous
  std::vector<double> friction;  ///< [N m] or [N] Coulomb
  /// [rad/s] or [m/s] the smooth Coulomb law's velocity scale (> 0 where friction is).
  double friction_smoothing_velocity = 0.01;
  /// Every URDF link, moving or merged, by name (for end-effectors and drawing).
  std::vector<Frame> frames;

  int nq() const { return 7 + n; }
  /// Some joint has non-zero damping or friction.
  bool has_losses() const;

  int nv() const { return kBaseDof + n; }
  double total_mass() const;
  /// Index into `frames`, or -1.
  int find_frame(const std::string& link) const;
};

}  // namespace capture::spatial
