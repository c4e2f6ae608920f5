// The mutable workspace of one model: every intermediate the algorithms
// write, sized once by make_workspace(model). Nothing here allocates after
// construction.
//
// Generalized coordinates (dim nv = 3 + n):
//   pos = [x_b, y_b, theta_b, q_1 .. q_n]   base CoM [m] in world, base angle, joints [rad]
//   vel = [vx_b, vy_b, omega_b, qd_1 .. qd_n]
// Index 0..2 are the base ("b" blocks), 3.. the joints ("m" blocks).
#pragma once

#include <array>

#include "core/planar/model.h"

namespace capture {

/// A body's planar spatial inertia about the world origin in four numbers: the
/// matrix [[Io, -hy, hx], [-hy, m, 0], [hx, 0, m]] (world Plücker coordinates) with
/// m [kg], h = m c_world [kg m], Io = I_c + m |c_world|^2 [kg m^2].
struct PlanarInertia {
  double m = 0.0, hx = 0.0, hy = 0.0, Io = 0.0;
  PlanarInertia& operator+=(const PlanarInertia& o) {
    m += o.m;
    hx += o.hx;
    hy += o.hy;
    Io += o.Io;
    return *this;
  }
};

struct Workspace {
  int n = 0;
  int nv = 0;

  // ---- POSITION dependent, computed by forward_kinematics ----------------
  std::array<double, kMaxLinks + 1> angle{};        ///< [rad] body angle in world (0 = base)
  std::array<Vector2d, kMaxLinks + 2> joint_world{}; ///< [m] joint i (1..n); [n+1] = end-effector
  std::array<Vector2d, kMaxLinks + 1> com_world{};  ///< [m] CoM of body i (0 = base)
  Vector2d r_ee_world = Vector2d::Zero();           ///< [m] end-effector
  Mat2X J_ee;          ///< 2 x nv: d r_ee_world / d vel
  // ---- VELOCITY dependent -----------------------------------------------
  std::array<Motion, kMaxLinks + 1> V{};            ///< spatial velocity of body i (world Plücker)
  Vector2d v_ee_world = Vector2d::Zero();           ///< [m/s]
  Vector2d Jdot_v = Vector2d::Zero();               ///< [m/s^2] ee acceleration at vel_dot = 0

  // ---- computed by compute_dynamics (CRBA + RNEA) -----------------------
  std::array<PlanarInertia, kMaxLinks + 1> I_world{};   ///< spatial inertia of body i (world origin)
  std::array<PlanarInertia, kMaxLinks + 1> Ic_world{};  ///< composite inertia of bodies i..n (world origin)
  std::array<Motion, kMaxLinks + 1> A_bias{};       ///< spatial acceleration at vel_dot = 0
  std::array<Force, kMaxLinks + 1> F_bias{};        ///< wrench transmitted into body i at vel_dot = 0
  MatX H;              ///< nv x nv generalized inertia
  VecX c;              ///< nv bias forces (Coriolis, centrifugal)
  MatX H_chol;         ///< nv x nv lower Cholesky factor of H (H = L L^T), by forward_dynamics
  VecX H_chol_inv_diag; ///< nv, 1 / L(i, i)
  bool H_chol_valid = false;  ///< H_chol is H's: reset by compute_dynamics, set by forward_dynamics
  Matrix3d H_bb_inv = Matrix3d::Identity();

  // ---- computed by generalized_jacobian ---------------------------------
  Mat3X X_base;        ///< 3 x n: base_acc = -X_base qdd - y_base
  Vector3d y_base = Vector3d::Zero();
  Mat2X J_star;        ///< 2 x n generalized Jacobian: xdd_ee = J_star qdd + b_star
  Vector2d b_star = Vector2d::Zero();
  Mat3X R_map;         ///< 3 x n: [T; Fx; Fy] = R_map qdd + r_bias (reaction on base)
  Vector3d r_bias = Vector3d::Zero();

  // ---- scratch ------------------------------------------------------------
  VecX tau_full;       ///< nv
  VecX vel_dot;        ///< nv
  VecX scratch;        ///< nv
  /// The IkProblem the planar solve_ik fills at each call (core/planar/ik.h):
  /// scratch, kept here so that no 20 kB problem sits on the stack per stage.
  mutable IkProblem ik;
};

/// Sizes a workspace for `model`. The only allocation-free guarantee is after this.
Workspace make_workspace(const Model& model);

}  // namespace capture
