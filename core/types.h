// Fixed-capacity Eigen types used throughout the core.
//
// Every matrix has a compile-time maximum size (kMaxDof), so Eigen keeps its
// storage inline and nothing in the step loop touches the heap, whatever the
// link count n (1..kMaxLinks).
#pragma once

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <limits>

namespace capture {

inline constexpr int kMaxLinks = 12;             // n, revolute joints of the arm
inline constexpr int kBaseDof = 3;               // base x, y, theta
inline constexpr int kMaxDof = kBaseDof + kMaxLinks;
inline constexpr int kMaxReactionRows = 3;       // torque, fx, fy
inline constexpr double kInf = std::numeric_limits<double>::infinity();

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

/// Generalized vector, length 3 + n (base) or n (joints).
using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
/// Square generalized matrix, (3 + n) x (3 + n) or n x n.
using MatX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;
/// 2 x m matrices (task Jacobians).
using Mat2X = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxDof>;
/// 3 x m matrices (base rows, reaction maps).
using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxDof>;
/// Up-to-3 x m matrices (selected reaction rows, active constraints).
using MatRX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxReactionRows + 2, kMaxDof>;
using VecR = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxReactionRows + 2, 1>;
/// ODE state [pos (3+n); vel (3+n); s], see simulator.h.
inline constexpr int kMaxState = 2 * kMaxDof + 1;
using VecS = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxState, 1>;

/// Planar spatial vectors in world-frame Plücker coordinates about the world
/// origin: motion [omega; v_Ox; v_Oy], force [n_Oz; f_x; f_y].
using Motion = Vector3d;
using Force = Vector3d;

/// z-hat cross r for a planar vector r.
inline Vector2d perp(const Vector2d& r) { return {-r.y(), r.x()}; }
/// z component of the planar cross product a x b.
inline double cross2(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace capture
