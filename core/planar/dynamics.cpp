#include "core/planar/dynamics.h"

#include <Eigen/LU>
#include <cmath>

namespace capture {
namespace {

/// Motion subspace of revolute joint i at world point p.
inline Motion joint_axis(const Vector2d& p) { return Motion(1.0, p.y(), -p.x()); }

/// Spatial force cross product v x* f (planar).
inline Force cross_force(const Motion& v, const Force& f) {
  return Force(v[1] * f[2] - v[2] * f[1], -v[0] * f[2], v[0] * f[1]);
}

/// I v: the product of the matrix PlanarInertia stands for, term by term in
/// the matrix's order (its zeros left out).
inline Force operator*(const PlanarInertia& I, const Motion& v) {
  return Force(I.Io * v[0] + -I.hy * v[1] + I.hx * v[2], -I.hy * v[0] + I.m * v[1], I.hx * v[0] + I.m * v[2]);
}

inline PlanarInertia planar_inertia(double m, const Vector2d& c, double I_c) {
  return {m, m * c.x(), m * c.y(), I_c + m * c.squaredNorm()};
}

/// Base motion subspace: columns for vx, vy, omega of the base CoM at c0.
inline Matrix3d base_axes(const Vector2d& c0) {
  Matrix3d S;
  S << 0.0, 0.0, 1.0,  //
      1.0, 0.0, c0.y(),  //
      0.0, 1.0, -c0.x();
  return S;
}

/// d/dt of joint i's motion subspace times qd: [0, pdot_y, -pdot_x] qd, with
/// pdot the velocity of the joint point (moving with body i-1).
inline Motion joint_axis_rate(const Motion& V_parent, const Vector2d& p, double qd) {
  const Vector2d pdot = Vector2d(V_parent[1], V_parent[2]) + V_parent[0] * perp(p);
  return Motion(0.0, pdot.y(), -pdot.x()) * qd;
}

/// Spatial accelerations and body wrenches of a Newton-Euler pass with
/// generalized acceleration vel_dot (zero for the bias). Writes A, F (F[i] is
/// the wrench transmitted into body i, that is, of bodies i..n) and the
/// generalized forces.
template <class VelDot>
void newton_euler(const Workspace& ws, const VecX& vel, const VelDot& vel_dot,
                  std::array<Motion, kMaxLinks + 1>& A, std::array<Force, kMaxLinks + 1>& F,
                  VecX& gen) {
  const int n = ws.n;
  const Vector2d& c0 = ws.com_world[0];
  const Matrix3d S_b = base_axes(c0);
  const double w0 = vel[2];
  A[0] = S_b * vel_dot.template head<3>() + Motion(0.0, w0 * vel[1], -w0 * vel[0]);
  for (int i = 1; i <= n; ++i) {
    const Vector2d& p = ws.joint_world[i];
    A[i] = A[i - 1] + joint_axis(p) * vel_dot[kBaseDof + i - 1] +
           joint_axis_rate(ws.V[i - 1], p, vel[kBaseDof + i - 1]);
  }
  for (int i = n; i >= 0; --i) {
    const Force h = ws.I_world[i] * ws.V[i];
    F[i] = ws.I_world[i] * A[i] + cross_force(ws.V[i], h);
    if (i < n) F[i] += F[i + 1];
  }
  for (int i = 1; i <= n; ++i) gen[kBaseDof + i - 1] = joint_axis(ws.joint_world[i]).dot(F[i]);
  gen.head<3>() = S_b.transpose() * F[0];
}

/// Recovers vel from the spatial velocities, so the bias pass needs no argument.
inline void vel_from_workspace(const Workspace& ws, VecX& vel) {
  const Vector2d& c0 = ws.com_world[0];
  const double w0 = ws.V[0][0];
  vel[0] = ws.V[0][1] - w0 * c0.y();
  vel[1] = ws.V[0][2] + w0 * c0.x();
  vel[2] = w0;
  for (int i = 1; i <= ws.n; ++i) vel[kBaseDof + i - 1] = ws.V[i][0] - ws.V[i - 1][0];
}

/// H = L L^T in plain loops: at nv <= 15 this beats Eigen's dynamic-size LLT
/// (no block expressions). A non-positive pivot gives NaN, which the run
/// loop reports as a non-finite state.
void cholesky(const MatX& H, MatX& L, VecX& inv_diag) {
  const int nv = static_cast<int>(H.rows());
  for (int j = 0; j < nv; ++j) {
    double d = H(j, j);
    for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    const double ljj = std::sqrt(d);
    L(j, j) = ljj;
    inv_diag[j] = 1.0 / ljj;
    for (int i = j + 1; i < nv; ++i) {
      double s = H(i, j);
      for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
      L(i, j) = s * inv_diag[j];
    }
  }
}

/// Solves L L^T x = b in place.
void cholesky_solve(const MatX& L, const VecX& inv_diag, VecX& x) {
  const int nv = static_cast<int>(L.rows());
  for (int i = 0; i < nv; ++i) {
    double s = x[i];
    for (int k = 0; k < i; ++k) s -= L(i, k) * x[k];
    x[i] = s * inv_diag[i];
  }
  for (int i = nv - 1; i >= 0; --i) {
    double s = x[i];
    for (int k = i + 1; k < nv; ++k) s -= L(k, i) * x[k];
    x[i] = s * inv_diag[i];
  }
}

}  // namespace

void compute_dynamics(const Model& model, Workspace& ws) {
  const int n = ws.n;
  ws.I_world[0] = planar_inertia(model.base_mass, ws.com_world[0], model.base_inertia);
  for (int i = 1; i <= n; ++i) {
    const LinkParams& L = model.links[i - 1];
    ws.I_world[i] = planar_inertia(L.mass, ws.com_world[i], L.inertia);
  }
  // CRBA: composite inertias from the tip, then H_ij = S_i^T Ic_max(i,j) S_j,
  // written out on the four numbers (S_b's and S_j's zeros and ones left out).
  ws.Ic_world[n] = ws.I_world[n];
  for (int i = n - 1; i >= 0; --i) {
    ws.Ic_world[i] = ws.I_world[i];
    ws.Ic_world[i] += ws.Ic_world[i + 1];
  }
  const double c0x = ws.com_world[0].x(), c0y = ws.com_world[0].y();
  {
    // H_bb = S_b^T Ic_0 S_b, S_b = [e_vx, e_vy, (1, c0y, -c0x)] (base_axes).
    const PlanarInertia& I = ws.Ic_world[0];
    const double t20 = I.Io - c0y * I.hy - c0x * I.hx;  // row omega of S_b^T Ic_0
    const double t21 = -I.hy + c0y * I.m, t22 = I.hx - c0x * I.m;
    ws.H(0, 0) = I.m;
    ws.H(0, 1) = 0.0;
    ws.H(0, 2) = t21;
    ws.H(1, 0) = 0.0;
    ws.H(1, 1) = I.m;
    ws.H(1, 2) = t22;
    ws.H(2, 0) = t21;
    ws.H(2, 1) = t22;
    ws.H(2, 2) = t20 + t21 * c0y - t22 * c0x;
  }
  for (int j = 1; j <= n; ++j) {
    const Force Fj = ws.Ic_world[j] * joint_axis(ws.joint_world[j]);
    const int cj = kBaseDof + j - 1;
    ws.H(0, cj) = ws.H(cj, 0) = Fj[1];  // S_b^T F_j
    ws.H(1, cj) = ws.H(cj, 1) = Fj[2];
    ws.H(2, cj) = ws.H(cj, 2) = Fj[0] + c0y * Fj[1] - c0x * Fj[2];
    for (int i = 1; i <= j; ++i) {
      const Vector2d& p = ws.joint_world[i];
      const double hij = Fj[0] + p.y() * Fj[1] - p.x() * Fj[2];  // S_i . F_j
      ws.H(kBaseDof + i - 1, cj) = hij;
      ws.H(cj, kBaseDof + i - 1) = hij;
    }
  }
  // RNEA at vel_dot = 0 for the bias forces.
  vel_from_workspace(ws, ws.scratch);
  newton_euler(ws, ws.scratch, VecX::Zero(ws.nv), ws.A_bias, ws.F_bias, ws.c);
  ws.H_chol_valid = false;  // factored when forward dynamics needs it (a controlled stage may not)
  ws.H_bb_inv = ws.H.topLeftCorner<3, 3>().inverse();
}

const VecX& forward_dynamics(const Model&, Workspace& ws, const VecX& tau) {
  if (!ws.H_chol_valid) {
    cholesky(ws.H, ws.H_chol, ws.H_chol_inv_diag);
    ws.H_chol_valid = true;
  }
  ws.tau_full.head<3>().setZero();
  ws.tau_full.tail(ws.n) = tau;
  ws.vel_dot = ws.tau_full - ws.c;
  cholesky_solve(ws.H_chol, ws.H_chol_inv_diag, ws.vel_dot);
  return ws.vel_dot;
}

void inverse_dynamics_free_floating(const Model&, Workspace& ws, const VecX& qdd, Vector3d& a_base,
                                    VecX& tau) {
  const int n = ws.n;
  a_base.noalias() = -ws.H_bb_inv * (ws.H.topRightCorner(kBaseDof, n) * qdd + ws.c.head<3>());
  tau.noalias() = ws.H.bottomLeftCorner(n, kBaseDof) * a_base;
  tau.noalias() += ws.H.bottomRightCorner(n, n) * qdd;
  tau += ws.c.tail(n);
}

void rnea(const Model&, Workspace& ws, const VecX& vel_dot, VecX& gen_force, Force& joint1_wrench_world) {
  std::array<Motion, kMaxLinks + 1> A;
  std::array<Force, kMaxLinks + 1> F;
  VecX vel(ws.nv);
  vel_from_workspace(ws, vel);
  gen_force.resize(ws.nv);
  newton_euler(ws, vel, vel_dot, A, F, gen_force);
  joint1_wrench_world = ws.n >= 1 ? F[1] : Force::Zero();
}

Vector3d base_reaction(const Model& model, const VecX& vel_dot) {
  return Vector3d(model.base_inertia * vel_dot[2], model.base_mass * vel_dot[0],
                  model.base_mass * vel_dot[1]);
}

Momentum momentum(const Workspace& ws) {
  Force h = Force::Zero();
  for (int i = 0; i <= ws.n; ++i) h += ws.I_world[i] * ws.V[i];
  return {h[0], Vector2d(h[1], h[2])};
}

double kinetic_energy(const Workspace& ws, const VecX& vel) { return 0.5 * vel.dot(ws.H * vel); }

}  // namespace capture
