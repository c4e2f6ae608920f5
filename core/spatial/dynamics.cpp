// Spatial free-floating dynamics in world-axis Plücker coordinates about the
// current base origin p_b (a fixed point of space that coincides with the base
// frame's origin at the instant of evaluation): every motion vector is
// [omega; v_B] with v_B the velocity of the body point at p_b, every force
// vector [moment about p_b; force]. Positions inside the algebra are measured
// from p_b (p - p_b), so nothing depends on where the robot is in the world
// (no m c c^T terms of size |p_b|^2 cancelling); only the outputs that are
// world positions (X_world, frame_point positions, system_com) and the angular
// momentum about the world origin add p_b back.
// In world coordinates the joint motion axes S_i move with the bodies, so
// d/dt S_i = v_i x S_i, and no coordinate transforms are needed between
// bodies: CRBA sums the inertias, RNEA the wrenches, directly.
#include "core/spatial/dynamics.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <limits>

namespace capture::spatial {

Matrix3d skew(const Vector3d& a) {
  Matrix3d S;
  S << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return S;
}

namespace {

/// Motion cross product v x m.
Vector6d cross_motion(const Vector6d& v, const Vector6d& mv) {
  Vector6d r;
  r.head<3>() = v.head<3>().cross(mv.head<3>());
  r.tail<3>() = v.head<3>().cross(mv.tail<3>()) + v.tail<3>().cross(mv.head<3>());
  return r;
}

/// Force cross product v x* f.
Vector6d cross_force(const Vector6d& v, const Vector6d& f) {
  Vector6d r;
  r.head<3>() = v.head<3>().cross(f.head<3>()) + v.tail<3>().cross(f.tail<3>());
  r.tail<3>() = v.head<3>().cross(f.tail<3>());
  return r;
}

/// Spatial inertia about the base origin p_b of mass m [kg] with its CoM at c
/// [m] from p_b and rotational inertia Ic [kg m^2] about the CoM, world axes.
Matrix6d spatial_inertia(double m, const Vector3d& c, const Matrix3d& Ic) {
  const Matrix3d C = skew(c);
  Matrix6d I;
  I.topLeftCorner<3, 3>() = Ic + m * C * C.transpose();
  I.topRightCorner<3, 3>() = m * C;
  I.bottomLeftCorner<3, 3>() = m * C.transpose();
  I.bottomRightCorner<3, 3>() = m * Matrix3d::Identity();
  return I;
}

Quaterniond base_quat(const VecQ& q) { return Quaterniond(q[3], q[4], q[5], q[6]).normalized(); }

/// The joint's own motion: child frame in the joint frame at position qi.
Placement joint_motion(const SpatialModel& m, int i, double qi) {
  Placement X;
  if (m.joint_type[i] == JointType::kRevolute)
    X.R = Eigen::AngleAxisd(qi, m.axis[i]).toRotationMatrix();
  else
    X.p = m.axis[i] * qi;
  return X;
}

/// Placements, inertias and axes (position pass).
[[gnu::flatten]] void position_pass(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  Placement& X0 = ws.X_world[0];
  X0.R = base_quat(q).toRotationMatrix();
  X0.p = q.head<3>();
  ws.p_rel[0].setZero();
  // About p_b the base origin's velocity is v_B itself: [omega; v_origin].
  ws.S_base.setZero();
  ws.S_base.block<3, 3>(3, 0).setIdentity();  // v_origin
  ws.S_base.block<3, 3>(0, 3).setIdentity();  // omega
  for (int i = 0; i <= m.n; ++i) {
    if (i > 0) {
      const int pa = m.parent[i];
      const Matrix3d& R_parent = ws.X_world[pa].R;
      const Placement& T = m.X_tree[i];
      const Placement J = joint_motion(m, i, q[7 + i - 1]);
      // world <- parent <- joint frame <- child, positions from p_b
      const Matrix3d R_joint = R_parent * T.R;
      Placement& X = ws.X_world[i];
      X.R = R_joint * J.R;
      ws.p_rel[i] = R_joint * J.p + R_parent * T.p + ws.p_rel[pa];
      X.p = ws.p_rel[i] + X0.p;
      const Vector3d a = X.R * m.axis[i];  // the axis is fixed in both the joint and the child frame
      Vector6d& S = ws.S[i];
      if (m.joint_type[i] == JointType::kRevolute) {
        S.head<3>() = a;
        S.tail<3>() = ws.p_rel[i].cross(a);  // rotation about the line through the child origin
      } else {
        S.head<3>().setZero();
        S.tail<3>() = a;
      }
    }
    const BodyInertia& B = m.inertia[i];
    const Matrix3d& R = ws.X_world[i].R;
    ws.I_world[i] = spatial_inertia(B.mass, R * B.com + ws.p_rel[i], R * B.I_com * R.transpose());
  }
}

/// Body velocities (velocity pass). Requires position_pass.
[[gnu::flatten]] void velocity_pass(const SpatialModel& m, const VecV& v, SpatialWorkspace& ws) {
  ws.v_body[0] = ws.S_base * v.head<6>();
  for (int i = 1; i <= m.n; ++i) ws.v_body[i] = ws.v_body[m.parent[i]] + ws.S[i] * v[kBaseDof + i - 1];
}

/// Accelerations and wrenches for vdot (or vdot = 0 when null) into gen.
/// Requires the position and velocity passes.
[[gnu::flatten]] void newton_euler(const SpatialModel& m, const VecV& v, const VecV* vdot, SpatialWorkspace& ws, VecV& gen) {
  // About the fixed point B = p_b(t0): v_B = v_origin + (p_b - B) x omega, so
  // d/dt at t0 = vdot_origin + v_origin x omega (p_b moves at v_origin).
  const Vector3d v_origin = v.head<3>();
  const Vector3d omega = v.segment<3>(3);
  Vector6d& a0 = ws.a_body[0];
  a0.setZero();
  a0.tail<3>() = v_origin.cross(omega);
  if (vdot) a0 += ws.S_base * vdot->head<6>();
  for (int i = 1; i <= m.n; ++i) {
    const double qd = v[kBaseDof + i - 1];
    Vector6d& a = ws.a_body[i];
    a = ws.a_body[m.parent[i]] + cross_motion(ws.v_body[i], ws.S[i] * qd);
    if (vdot) a += ws.S[i] * (*vdot)[kBaseDof + i - 1];
  }
  for (int i = 0; i <= m.n; ++i) {
    const Vector6d h = ws.I_world[i] * ws.v_body[i];
    ws.f_body[i] = ws.I_world[i] * ws.a_body[i] + cross_force(ws.v_body[i], h);
  }
  for (int i = m.n; i >= 1; --i) {
    gen[kBaseDof + i - 1] = ws.S[i].dot(ws.f_body[i]);
    ws.f_body[m.parent[i]] += ws.f_body[i];
  }
  gen.head<6>() = ws.S_base.transpose() * ws.f_body[0];
}

[[gnu::flatten]] void crba(const SpatialModel& m, SpatialWorkspace& ws) {
  for (int i = 0; i <= m.n; ++i) ws.Ic[i] = ws.I_world[i];
  for (int i = m.n; i >= 1; --i) ws.Ic[m.parent[i]] += ws.Ic[i];
  MatV& H = ws.H;
  H.setZero();  // joints on different branches do not couple
  for (int i = 1; i <= m.n; ++i) {
    const int ci = kBaseDof + i - 1;
    const Vector6d F = ws.Ic[i] * ws.S[i];
    H(ci, ci) = ws.S[i].dot(F);
    for (int j = m.parent[i]; j >= 1; j = m.parent[j]) {
      const int cj = kBaseDof + j - 1;
      H(ci, cj) = H(cj, ci) = ws.S[j].dot(F);
    }
    const Vector6d Hb = ws.S_base.transpose() * F;
    H.block<6, 1>(0, ci) = Hb;
    H.block<1, 6>(ci, 0) = Hb.transpose();
  }
  H.topLeftCorner<6, 6>() = ws.S_base.transpose() * ws.Ic[0] * ws.S_base;
}

// Reuse of the passes (SpatialWorkspace::Memo): each ensure_* runs its pass
// only if the workspace does not already hold it for these inputs, bit for bit.
template <class Vec>
bool same_bits(const Vec& a, const Vec& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

void ensure_position(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  SpatialWorkspace::Memo& M = ws.memo;
  if (M.position && M.model == &m && same_bits(M.q, q)) return;
  M.clear();
  position_pass(m, q, ws);
  M.model = &m;
  M.q = q;
  M.position = true;
}

void ensure_velocity(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_position(m, q, ws);
  SpatialWorkspace::Memo& M = ws.memo;
  if (M.velocity && same_bits(M.v, v)) return;
  M.velocity = M.bias = false;
  velocity_pass(m, v, ws);
  M.v = v;
  M.velocity = true;
}

void ensure_mass(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  ensure_position(m, q, ws);
  SpatialWorkspace::Memo& M = ws.memo;
  if (M.mass) return;
  M.hbb = false;
  crba(m, ws);
  M.mass = true;
}

/// H, c and the bias accelerations at (q, v).
void ensure_dynamics(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_velocity(m, q, v, ws);
  ensure_mass(m, q, ws);
  if (ws.memo.bias) return;
  newton_euler(m, v, nullptr, ws, ws.c);
  ws.memo.bias = true;
}

/// The dof tree of H: lam[k] (nv) is dof k's parent, -1 for dof 0 (the base's
/// six dofs a chain, a joint's dof the child of its parent body's joint dof or
/// of the last base dof); parents precede children. run[k] is where the chain
/// through k starts: lam[t] = t - 1 for every t in (run[k], k], so the
/// ancestors of k are the index ranges [run[k], k], then [run[e], e] from
/// e = lam[run[k]], and so on (one range for a serial arm: the loops below
/// walk them as plain index ranges).
void dof_tree(const SpatialModel& m, int* lam, int* run) {
  const int nv = m.nv();
  for (int k = 0; k < kBaseDof; ++k) lam[k] = k - 1;
  for (int i = 1; i <= m.n; ++i) lam[kBaseDof + i - 1] = m.parent[i] == 0 ? kBaseDof - 1 : kBaseDof + m.parent[i] - 1;
  for (int k = 0; k < nv; ++k) run[k] = k > 0 && lam[k] == k - 1 ? run[k - 1] : k;
}

/// H = L^T L in the tree's sparsity (Featherstone, RBDA 6.5: no fill-in when
/// every dof's parent precedes it), stored transposed: U = L^T in the upper
/// triangle, so that a dof's ancestors run down one column. False if H is not
/// positive definite. Only the entries (k, i) of H with i an ancestor dof of
/// k, or k, are read.
bool factor_ltl(const MatV& H, int nv, const int* lam, const int* run, MatV& U) {
  for (int k = 0; k < nv; ++k)
    for (int e = k; e >= 0; e = lam[run[e]])
      for (int i = run[e]; i <= e; ++i) U(i, k) = H(k, i);  // the lower triangle (H_bb is symmetric only to round-off)
  for (int k = nv - 1; k >= 0; --k) {
    const double d = U(k, k);
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double a = std::sqrt(d);
    U(k, k) = a;
    double* Uk = &U(0, k);
    for (int e = lam[k]; e >= 0; e = lam[run[e]])
      for (int i = run[e]; i <= e; ++i) Uk[i] /= a;
    for (int e = lam[k]; e >= 0; e = lam[run[e]])
      for (int i = e; i >= run[e]; --i) {
        const double lki = Uk[i];
        double* Ui = &U(0, i);
        for (int f = i; f >= 0; f = lam[run[f]])  // i and its ancestors
          for (int j = run[f]; j <= f; ++j) Ui[j] -= lki * Uk[j];
      }
  }
  return true;
}

/// x = H^-1 x with H = L^T L, U = L^T (factor_ltl).
void solve_ltl(const MatV& U, int nv, const int* lam, const int* run, VecV& x) {
  for (int i = nv - 1; i >= 0; --i) {  // L^T y = x
    x[i] /= U(i, i);
    const double xi = x[i];
    const double* Ui = &U(0, i);
    for (int e = lam[i]; e >= 0; e = lam[run[e]])
      for (int j = e; j >= run[e]; --j) x[j] -= Ui[j] * xi;
  }
  for (int i = 0; i < nv; ++i) {  // L x = y
    double xi = x[i];
    const double* Ui = &U(0, i);
    for (int e = lam[i]; e >= 0; e = lam[run[e]])
      for (int j = e; j >= run[e]; --j) xi -= Ui[j] * x[j];
    x[i] = xi / U(i, i);
  }
}

}  // namespace

SpatialWorkspace::SpatialWorkspace(const SpatialModel& m)
    : X_world(m.n + 1),
      p_rel(m.n + 1, Vector3d::Zero()),
      v_body(m.n + 1, Vector6d::Zero()),
      H(MatV::Zero(m.nv(), m.nv())),
      c(VecV::Zero(m.nv())),
      vdot(VecV::Zero(m.nv())),
      tau(VecV::Zero(m.n)),
      Ic(m.n + 1, Matrix6d::Zero()),
      a_body(m.n + 1, Vector6d::Zero()),
      f_body(m.n + 1, Vector6d::Zero()),
      S(m.n + 1, Vector6d::Zero()),
      I_world(m.n + 1, Matrix6d::Zero()),
      S_base(Matrix6d::Zero()),
      llt(MatV::Identity(m.nv(), m.nv())),  // info() Success until a factorisation fails
      rhs(VecV::Zero(m.nv())),
      jac_frame(Mat6V::Zero(6, m.nv())),
      jac_base(Mat6V::Zero(6, m.n)),
      jac_star(Mat6V::Zero(6, m.n)),
      gen_ext(VecV::Zero(m.nv())),
      L(MatV::Zero(m.nv(), m.nv())) {
  memo.q = VecQ::Zero(m.nq());
  memo.v = VecV::Zero(m.nv());
}

void forward_kinematics(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) { ensure_position(m, q, ws); }

void forward_kinematics(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_velocity(m, q, v, ws);
}

void mass_matrix(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) { ensure_mass(m, q, ws); }

void bias_forces(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_velocity(m, q, v, ws);
  if (ws.memo.bias) return;
  newton_euler(m, v, nullptr, ws, ws.c);
  ws.memo.bias = true;
}

void mass_matrix_and_bias(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_dynamics(m, q, v, ws);
}

void rnea(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot, SpatialWorkspace& ws, VecV& gen) {
  ensure_velocity(m, q, v, ws);
  ws.memo.bias = false;  // a_body, f_body (and c, if gen is ws.c) now for vdot
  newton_euler(m, v, &vdot, ws, gen);
}

namespace {
/// gen.tail(n) += tau_loss(qd) (model.h): viscous and smooth Coulomb losses at the joint rates v.tail(n).
void add_joint_losses(const SpatialModel& m, const VecV& v, VecV& gen) {
  for (int i = 1; i <= m.n; ++i) {
    const double d = m.damping[static_cast<std::size_t>(i)], f = m.friction[static_cast<std::size_t>(i)];
    const double w = v[kBaseDof + i - 1];
    double t = 0.0;
    if (d != 0.0) t -= d * w;
    if (f != 0.0) t -= f * std::tanh(w / m.friction_smoothing_velocity);
    gen[kBaseDof + i - 1] += t;
  }
}
}  // namespace

[[gnu::flatten]] void forward_dynamics(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& tau, SpatialWorkspace& ws,
                                      const VecV* gen_ext) {
  ensure_dynamics(m, q, v, ws);
  ws.rhs = -ws.c;
  ws.rhs.tail(m.n) += tau;
  if (gen_ext) ws.rhs += *gen_ext;
  if (!m.damping.empty()) add_joint_losses(m, v, ws.rhs);  // internal torques: the joint rows only
  ws.vdot = ws.rhs;
  int lam[kMaxNv], run[kMaxNv];
  dof_tree(m, lam, run);
  if (factor_ltl(ws.H, m.nv(), lam, run, ws.L)) {
    if (ws.llt.info() != Eigen::Success) ws.llt.compute(MatV::Identity(m.nv(), m.nv()));  // report this success
    solve_ltl(ws.L, m.nv(), lam, run, ws.vdot);
    return;
  }
  // Not positive definite in the tree's factorisation: let Eigen's dense one judge and report.
  ws.llt.compute(ws.H);
  if (ws.llt.info() != Eigen::Success) {
    ws.vdot.setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  ws.llt.solveInPlace(ws.vdot);
}

[[gnu::flatten]] void inverse_dynamics_free_floating(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& qdd,
                                    SpatialWorkspace& ws, const VecV* gen_ext) {
  ensure_dynamics(m, q, v, ws);
  const int n = m.n;
  // Base rows, unactuated: H_bb a_b + H_bm qdd + c_b = 0 (- gen_ext_b: the external wrenches reach the base).
  Vector6d rhs_b = -(ws.H.topRightCorner(6, n) * qdd + ws.c.head<6>());
  if (gen_ext) rhs_b += gen_ext->head<6>();
  const SpatialWorkspace::BaseBlockFactor* bb = base_block_factor(m, q, ws);
  if (bb == nullptr) {  // a massless base: a model error
    ws.vdot.setConstant(std::numeric_limits<double>::quiet_NaN());
    ws.tau.setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  Vector6d a_b = rhs_b;
  bb->solve_in_place(a_b);
  ws.vdot.head<6>() = a_b;
  ws.vdot.tail(n) = qdd;
  ws.tau = ws.H.bottomLeftCorner(n, 6) * ws.vdot.head<6>() + ws.H.bottomRightCorner(n, n) * qdd + ws.c.tail(n);
  if (gen_ext) ws.tau -= gen_ext->tail(n);  // the joints need less where the external wrench already pushes
  if (!m.damping.empty()) {  // the actuators also overcome the losses the model knows
    ws.rhs.setZero(m.nv());
    add_joint_losses(m, v, ws.rhs);
    ws.tau -= ws.rhs.tail(n);
  }
}

bool SpatialWorkspace::BaseBlockFactor::compute(const Matrix6d& A) {
  ok = false;
  for (int j = 0; j < 6; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    L(j, j) = std::sqrt(d);
    inv_diag[j] = 1.0 / L(j, j);
    for (int i = j + 1; i < 6; ++i) {
      double s = A(i, j);
      for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
      L(i, j) = s * inv_diag[j];
    }
  }
  double W[6][6] = {};  // L^-1, lower
  for (int j = 0; j < 6; ++j) {
    W[j][j] = inv_diag[j];
    for (int i = j + 1; i < 6; ++i) {
      double s = 0.0;
      for (int k = j; k < i; ++k) s -= L(i, k) * W[k][j];
      W[i][j] = s * inv_diag[i];
    }
  }
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = 0.0;
      for (int k = i; k < 6; ++k) s += W[k][i] * W[k][j];  // (W^T W)(i, j), k >= max(i, j) = i
      inv(i, j) = inv(j, i) = s;
    }
  return ok = true;
}

void SpatialWorkspace::BaseBlockFactor::solve_in_place(Vector6d& x) const {
  for (int i = 0; i < 6; ++i) {  // L y = x
    double s = x[i];
    for (int k = 0; k < i; ++k) s -= L(i, k) * x[k];
    x[i] = s * inv_diag[i];
  }
  for (int i = 5; i >= 0; --i) {  // L^T x = y
    double s = x[i];
    for (int k = i + 1; k < 6; ++k) s -= L(k, i) * x[k];
    x[i] = s * inv_diag[i];
  }
}

const SpatialWorkspace::BaseBlockFactor* base_block_factor(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  ensure_mass(m, q, ws);
  if (!ws.memo.hbb) {
    ws.hbb.compute(ws.H.topLeftCorner<6, 6>());
    ws.memo.hbb = true;
  }
  return ws.hbb.ok ? &ws.hbb : nullptr;
}

double joint_loss_rate(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  if (m.damping.empty() || m.n == 0) return 0.0;
  const int n = m.n;
  mass_matrix(m, q, ws);
  const Eigen::MatrixXd H = ws.H.topLeftCorner(m.nv(), m.nv());
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> bb(H.topLeftCorner<6, 6>());
  const Eigen::MatrixXd M = H.bottomRightCorner(n, n) - H.bottomLeftCorner(n, 6) * bb.solve(H.topRightCorner(6, n));
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n);
  for (int i = 1; i <= n; ++i)
    C(i - 1, i - 1) = m.damping[static_cast<std::size_t>(i)] +
                      (m.friction[static_cast<std::size_t>(i)] != 0.0
                           ? m.friction[static_cast<std::size_t>(i)] / m.friction_smoothing_velocity
                           : 0.0);
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(C, 0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().maxCoeff();
}

namespace {
/// [kg m/s, kg m^2/s] [angular about p_b; linear]. Requires the velocity pass.
Vector6d momentum_about_base(const SpatialModel& m, const SpatialWorkspace& ws) {
  Vector6d h = Vector6d::Zero();
  for (int i = 0; i <= m.n; ++i) h += ws.I_world[i] * ws.v_body[i];
  return h;
}

/// [m] system centre of mass from p_b, world axes. Requires the position pass.
Vector3d com_from_base(const SpatialModel& m, const SpatialWorkspace& ws) {
  Vector3d s = Vector3d::Zero();
  double M = 0.0;
  for (int i = 0; i <= m.n; ++i) {
    const BodyInertia& B = m.inertia[i];
    s += B.mass * (ws.X_world[i].R * B.com + ws.p_rel[i]);
    M += B.mass;
  }
  return M > 0.0 ? Vector3d(s / M) : Vector3d::Zero();
}
}  // namespace

Momentum momentum(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  ensure_velocity(m, q, v, ws);
  const Vector6d h = momentum_about_base(m, ws);
  Momentum M;
  M.linear = h.tail<3>();
  // h.head is about p_b; about the world origin add p_b x P (the one term in
  // which a large p_b legitimately enters).
  M.angular = h.head<3>() + ws.X_world[0].p.cross(M.linear);
  return M;
}

Momentum momentum_about_com(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  forward_kinematics(m, q, v, ws);
  const Vector6d h = momentum_about_base(m, ws);
  Momentum M;
  M.linear = h.tail<3>();
  M.angular = h.head<3>() - com_from_base(m, ws).cross(M.linear);
  return M;
}

double kinetic_energy(const SpatialModel& m, const VecQ& q, const VecV& v, SpatialWorkspace& ws) {
  forward_kinematics(m, q, v, ws);
  double T = 0.0;
  for (int i = 0; i <= m.n; ++i) T += 0.5 * ws.v_body[i].dot(ws.I_world[i] * ws.v_body[i]);
  return T;
}

Vector3d system_com(const SpatialModel& m, const VecQ& q, SpatialWorkspace& ws) {
  ensure_position(m, q, ws);
  return com_from_base(m, ws) + ws.X_world[0].p;
}

Wrench base_reaction(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot) {
  const BodyInertia& B = m.inertia[0];
  const Matrix3d R = base_quat(q).toRotationMatrix();
  const Vector3d r = R * B.com;  // [m] origin to CoM, world
  const Vector3d omega = v.segment<3>(3);
  const Vector3d alpha = vdot.segment<3>(3);
  const Vector3d a_com = vdot.head<3>() + alpha.cross(r) + omega.cross(omega.cross(r));
  const Matrix3d I_W = R * B.I_com * R.transpose();
  Wrench w;
  w.force = B.mass * a_com;
  w.moment = I_W * alpha + omega.cross(I_W * omega);
  return w;
}

namespace {
/// [m] the frame point from the base origin p_b, world axes.
Vector3d point_from_base(const SpatialModel& m, const SpatialWorkspace& ws, int frame, const Vector3d& offset_frame) {
  const Frame& F = m.frames[frame];
  return ws.X_world[F.body].R * (F.X_body.R * offset_frame + F.X_body.p) + ws.p_rel[F.body];
}
}  // namespace

PointState frame_point(const SpatialModel& m, const SpatialWorkspace& ws, int frame, const Vector3d& offset_frame) {
  const Vector6d& V = ws.v_body[m.frames[frame].body];
  const Vector3d r = point_from_base(m, ws, frame, offset_frame);
  PointState s;
  s.position = r + ws.X_world[0].p;
  s.velocity = V.tail<3>() + V.head<3>().cross(r);
  return s;
}

void frame_jacobian(const SpatialModel& m, const SpatialWorkspace& ws, int frame, const Vector3d& offset_frame,
                    Mat6V& J) {
  const Frame& F = m.frames[frame];
  const Vector3d x = point_from_base(m, ws, frame, offset_frame);
  // a spatial column [s_w; s_B] moves the point at p_b + x with s_B + s_w x x
  auto point_column = [&](const Vector6d& s) {
    Vector6d c;
    c.head<3>() = s.head<3>();
    c.tail<3>() = s.tail<3>() + s.head<3>().cross(x);
    return c;
  };
  J.setZero(6, m.nv());
  for (int k = 0; k < 6; ++k) J.col(k) = point_column(ws.S_base.col(k));
  for (int i = F.body; i >= 1; i = m.parent[i]) J.col(kBaseDof + i - 1) = point_column(ws.S[i]);
}

PointState frame_point_acceleration(const SpatialModel& m, const VecQ& q, const VecV& v, const VecV& vdot,
                                    SpatialWorkspace& ws, int frame, const Vector3d& offset_frame) {
  ensure_velocity(m, q, v, ws);
  ws.memo.bias = false;  // a_body, f_body now for vdot
  newton_euler(m, v, &vdot, ws, ws.rhs);
  PointState s = frame_point(m, ws, frame, offset_frame);
  const Vector3d r = point_from_base(m, ws, frame, offset_frame);
  const Vector6d& A = ws.a_body[m.frames[frame].body];
  const Vector3d omega = ws.v_body[m.frames[frame].body].head<3>();
  // classical = spatial (at the point) + omega x velocity of the point
  s.acceleration = A.tail<3>() + A.head<3>().cross(r) + omega.cross(s.velocity);
  return s;
}

void integrate_config(const SpatialModel& m, const VecQ& q, const VecV& v, double h, VecQ& q_out) {
  q_out.resize(m.nq());
  q_out.head<3>() = q.head<3>() + h * v.head<3>();
  const Vector3d phi = h * v.segment<3>(3);  // [rad] rotation vector, world
  const double th = phi.norm();
  // exp(phi) = (cos th/2, sin(th/2)/th phi), sin(x/2)/x by its series near 0
  const double s = th < 1e-4 ? 0.5 - th * th / 48.0 : std::sin(0.5 * th) / th;
  const Quaterniond dq(std::cos(0.5 * th), s * phi.x(), s * phi.y(), s * phi.z());
  const Quaterniond q0(q[3], q[4], q[5], q[6]);
  const Quaterniond q1 = (dq * q0).normalized();
  q_out[3] = q1.w();
  q_out[4] = q1.x();
  q_out[5] = q1.y();
  q_out[6] = q1.z();
  q_out.tail(m.n) = q.tail(m.n) + h * v.tail(m.n);
}

void config_rate(const SpatialModel& m, const VecQ& q, const VecV& v, VecQ& qdot) {
  qdot.resize(m.nq());
  qdot.head<3>() = v.head<3>();
  const Quaterniond w(0.0, v[3], v[4], v[5]);
  const Quaterniond q0(q[3], q[4], q[5], q[6]);
  const Quaterniond r = w * q0;
  qdot[3] = 0.5 * r.w();
  qdot[4] = 0.5 * r.x();
  qdot[5] = 0.5 * r.y();
  qdot[6] = 0.5 * r.z();
  qdot.tail(m.n) = v.tail(m.n);
}

}  // namespace capture::spatial
