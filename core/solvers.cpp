#include "core/solvers.h"

#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>

namespace capture {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// n x k: the (damped) task pseudoinverse J*+.
using PinvMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkJoints, kMaxTaskRows>;
/// k x k (task) and m x m (reaction rows, stacked LSEI constraints) square matrices.
using TaskSq = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxTaskRows, kMaxTaskRows>;
using RowSq = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkRows, kMaxIkRows>;
/// m x k: reaction rows times J*+.
using RowByTask = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkRows, kMaxTaskRows>;
/// 2 x n: the planar-sized task Jacobian (k = 2 keeps its closed form).
using Task2 = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxIkJoints>;
/// Rows the iterative eigen-solver handles (reaction rows of WEIGHTED: r + f <= 6).
constexpr int kMaxEigRows = kMaxMomentRows + kMaxForceRows;
using EigSq = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxEigRows, kMaxEigRows>;
using EigVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxEigRows, 1>;

/// Damping lambda^2 for singular value s with threshold eps and maximum lambda.
inline double damping_sq(double s, double eps, double lambda_max) {
  if (s >= eps) return 0.0;
  const double r = s / eps;
  return (1.0 - r * r) * lambda_max * lambda_max;
}

/// True when p.task_row_scale is given and not all ones.
bool row_scaled(const IkProblem& p) {
  if (p.task_row_scale.size() != p.k()) return false;
  for (int i = 0; i < p.k(); ++i)
    if (p.task_row_scale[i] != 1.0) return true;
  return false;
}

/// sigma_min of S J for k >= 3 task rows (S = diag(task_row_scale) when
/// scaled): the eigenvalues of the k x k M = (S J)(S J)^T, which is left in M
/// (and S J in SJ).
double general_task_sigma(const IkProblem& p, bool scaled, IkMat& SJ, TaskSq& M) {
  const int k = p.k();
  SJ = p.J;
  if (scaled) SJ = p.task_row_scale.asDiagonal() * SJ;
  M.resize(k, k);
  M.noalias() = SJ * SJ.transpose();
  double lambda_min = kInfinity;
  if (k == 3) {
    // 3 x 3: the closed-form eigenvalues (as for the reaction rows; absolute
    // error ~1e-16 of the largest, enough for a threshold and a report).
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es3;
    es3.computeDirect(Eigen::Matrix3d(M), Eigen::EigenvaluesOnly);
    lambda_min = es3.eigenvalues()[0];
  } else if (k > 0) {
    Eigen::SelfAdjointEigenSolver<TaskSq> es;
    es.compute(M, Eigen::EigenvaluesOnly);  // ascending
    lambda_min = es.eigenvalues()[0];
  }
  return std::sqrt(std::max(lambda_min, 0.0));
}

/// Damped pseudoinverse Jp (n x k) of the k x n task Jacobian: with S =
/// diag(task_row_scale), Jp = (S J)^T ((S J)(S J)^T + l2 I)^-1 S, l2 from the
/// smallest singular value of S J. Returns that singular value.
double task_pinv(const IkProblem& p, const SolverOptions& opt, PinvMat& Jp, bool& damped) {
  const int k = p.k(), n = p.n;
  const bool scaled = row_scaled(p);
  if (k == 2) {
    // (S J)(S J)^T is 2 x 2: its eigenvalues in closed form give sigma_min exactly.
    Task2 J2 = p.J;
    if (scaled) J2 = p.task_row_scale.head<2>().asDiagonal() * J2;
    const Eigen::Matrix2d JJt = J2 * J2.transpose();
    const double half_tr = 0.5 * (JJt(0, 0) + JJt(1, 1)), half_diff = 0.5 * (JJt(0, 0) - JJt(1, 1));
    const double lambda_min = half_tr - std::sqrt(half_diff * half_diff + JJt(0, 1) * JJt(0, 1));
    const double s_min = std::sqrt(std::max(lambda_min, 0.0));
    const double l2 = damping_sq(s_min, opt.task_sigma_threshold, opt.task_damping);
    damped = l2 > 0.0;
    const Eigen::Matrix2d inv = (JJt + l2 * Eigen::Matrix2d::Identity()).inverse();
    Jp.resize(n, 2);
    Jp.noalias() = J2.transpose() * inv;
    if (scaled) Jp = Jp * p.task_row_scale.head<2>().asDiagonal();
    return s_min;
  }
  // General k: the eigenpairs of the k x k (S J)(S J)^T.
  IkMat SJ;
  TaskSq M;
  const double s_min = general_task_sigma(p, scaled, SJ, M);
  const double l2 = damping_sq(s_min, opt.task_sigma_threshold, opt.task_damping);
  damped = l2 > 0.0;
  Eigen::SelfAdjointEigenSolver<TaskSq> es;
  TaskSq inv(k, k);
  if (l2 > 0.0 || s_min > 0.0) {
    // M + l2 I is positive definite: one LDLT (a third of the eigenvector pass).
    M.diagonal().array() += l2;
    inv = M.ldlt().solve(TaskSq::Identity(k, k));
  } else {
    // Singular and undamped (task_damping = 0): the pseudoinverse over the non-zero eigenvalues.
    es.compute(M);
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxTaskRows, 1> g(k);
    for (int i = 0; i < k; ++i) g[i] = es.eigenvalues()[i] > 0.0 ? 1.0 / es.eigenvalues()[i] : 0.0;
    inv.noalias() = es.eigenvectors() * g.asDiagonal() * es.eigenvectors().transpose();
  }
  Jp.resize(n, k);
  Jp.noalias() = SJ.transpose() * inv;
  if (scaled) Jp = Jp * p.task_row_scale.asDiagonal();
  return s_min;
}

/// Thin SVD of the c x m matrix W (m <= kMaxEigRows columns, c rows) by
/// one-sided Jacobi (Hestenes): plane rotations on the right make W's columns
/// orthogonal, W V = U diag(sv), so every singular value is found to
/// relative accuracy (Demmel and Veselic), the small ones too, and on fixed
/// small storage (no Householder preconditioning, no dynamic-size kernels).
/// On exit W holds U (unit columns; a zero column stays zero), sorted with sv
/// descending.
using AtMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkJoints, kMaxEigRows>;
void one_sided_jacobi_svd(AtMat& W, EigSq& V, EigVec& sv) {
  const int c = static_cast<int>(W.rows()), m = static_cast<int>(W.cols());
  V.setIdentity(m, m);
  sv.resize(m);
  constexpr double tol = 4.0 * std::numeric_limits<double>::epsilon();
  for (int sweep = 0; sweep < 40; ++sweep) {
    bool rotated = false;
    for (int i = 0; i + 1 < m; ++i)
      for (int j = i + 1; j < m; ++j) {
        double a = 0.0, b = 0.0, g = 0.0;
        const double* wi = &W(0, i);
        const double* wj = &W(0, j);
        for (int r = 0; r < c; ++r) {
          a += wi[r] * wi[r];
          b += wj[r] * wj[r];
          g += wi[r] * wj[r];
        }
        if (!(std::abs(g) > tol * std::sqrt(a * b))) continue;  // orthogonal to working precision (or a zero column)
        rotated = true;
        // Columns i, j rotated by (cs, sn) become orthogonal: t the smaller root of t^2 + 2 zeta t - 1 = 0.
        const double zeta = (b - a) / (2.0 * g);
        const double t = std::copysign(1.0, zeta) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double cs = 1.0 / std::sqrt(1.0 + t * t), sn = cs * t;
        double* ui = &W(0, i);
        double* uj = &W(0, j);
        for (int r = 0; r < c; ++r) {
          const double x = ui[r], y = uj[r];
          ui[r] = cs * x - sn * y;
          uj[r] = sn * x + cs * y;
        }
        for (int r = 0; r < m; ++r) {
          const double x = V(r, i), y = V(r, j);
          V(r, i) = cs * x - sn * y;
          V(r, j) = sn * x + cs * y;
        }
      }
    if (!rotated) break;
  }
  for (int i = 0; i < m; ++i) {
    sv[i] = W.col(i).norm();
    if (sv[i] > 0.0) W.col(i) /= sv[i];
  }
  for (int i = 0; i + 1 < m; ++i) {  // selection sort, descending (m <= 6)
    int best = i;
    for (int j = i + 1; j < m; ++j)
      if (sv[j] > sv[best]) best = j;
    if (best != i) {
      std::swap(sv[i], sv[best]);
      W.col(i).swap(W.col(best));
      V.col(i).swap(V.col(best));
    }
  }
}

/// Damped minimum-norm step y = -A+ b over the SVD of A^T (c x m, m <= 6
/// reaction rows): the conditioning of A enters once (the eigenpairs of A A^T
/// squared it). Singular values beyond `structural` (from the top) are dropped,
/// the others damped by damping_sq with eps, lmax; the smallest kept one goes
/// to rep.reaction_sigma. y has c rows. At is overwritten (with U).
void damped_min_norm_step(AtMat& At, const IkRowVec& b, int structural, double eps, double lmax, double scale,
                          IkVec& y, SolverReport& rep) {
  EigSq V;
  EigVec sv;
  one_sided_jacobi_svd(At, V, sv);
  // At = U S V^T, A = V S U^T, A+ b = U S+ V^T b (singular values descending).
  const int ns = static_cast<int>(sv.size());
  EigVec c = V.transpose() * b;  // ns rows
  rep.reaction_sigma = kInfinity;
  for (int i = 0; i < ns; ++i) {
    if (i >= structural) {
      c[i] = 0.0;  // beyond the structural rank
      continue;
    }
    const double s = sv[i];
    const double l2 = damping_sq(s, eps, lmax);
    rep.reaction_sigma = std::min(rep.reaction_sigma, s);
    if (l2 > 0.0) rep.reaction_damped = true;
    c[i] = s * s + l2 > 0.0 ? -c[i] * s / (s * s + l2) : 0.0;
  }
  rep.reaction_sigma_relative = rep.reaction_sigma / scale;
  y.noalias() = At * c;
}

/// J^T = Q [T; 0] by k <= 6 Householder reflections H_j = I - beta_j v_j v_j^T
/// (v_j zero above row j), on fixed storage with plain loops: the QR route of
/// LSE (lse_by_qr).
struct TaskQr {
  using JtMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxIkJoints, kMaxTaskRows>;
  JtMat A;  ///< n x k: v_j in rows j.. of column j, T above the diagonal
  std::array<double, kMaxTaskRows> beta{}, diag{};  ///< beta_j; T(j, j)
  int n = 0, k = 0;
  void compute(const IkMat& J) {
    k = static_cast<int>(J.rows());
    n = static_cast<int>(J.cols());
    A = J.transpose();
    for (int j = 0; j < k; ++j) {
      double* a = &A(0, j);
      double norm2 = 0.0;
      for (int i = j; i < n; ++i) norm2 += a[i] * a[i];
      const double norm = std::sqrt(norm2);
      const double alpha = a[j] > 0.0 ? -norm : norm;  // H_j a = alpha e_j, no cancellation in v_j[j]
      diag[j] = alpha;
      a[j] -= alpha;  // v_j = a - alpha e_j
      const double vv = norm2 - 2.0 * alpha * (a[j] + alpha) + alpha * alpha;  // |v_j|^2
      beta[j] = vv > 0.0 ? 2.0 / vv : 0.0;
      for (int c = j + 1; c < k; ++c) {
        double* b = &A(0, c);
        double dot = 0.0;
        for (int i = j; i < n; ++i) dot += a[i] * b[i];
        dot *= beta[j];
        for (int i = j; i < n; ++i) b[i] -= dot * a[i];
      }
    }
  }
  void reflect(int j, double* y) const {
    const double* a = &A(0, j);
    double dot = 0.0;
    for (int i = j; i < n; ++i) dot += a[i] * y[i];
    dot *= beta[j];
    for (int i = j; i < n; ++i) y[i] -= dot * a[i];
  }
  void apply_qt(double* y) const {  // y := Q^T y = H_{k-1} ... H_0 y
    for (int j = 0; j < k; ++j) reflect(j, y);
  }
  void apply_q(double* y) const {  // y := Q y = H_0 ... H_{k-1} y
    for (int j = k - 1; j >= 0; --j) reflect(j, y);
  }
  /// T(i, j), i <= j.
  double t(int i, int j) const { return i == j ? diag[i] : A(i, j); }
};

/// qdd += N z: the damped min-norm z of (R N) z = -resid on the null space N
/// of J (the last n - k columns of qr's Q), by the SVD of (R N)^T = rows k..
/// of Q^T R^T; resid = R qdd + r, the reaction of the particular solution.
void null_space_step(const TaskQr& qr, const IkMat& R, const IkRowVec& resid, int structural, double eps, double lmax,
                     double scale, IkVec& qdd, SolverReport& rep) {
  const int n = qr.n, k = qr.k, m = static_cast<int>(R.rows());
  AtMat RNt(n - k, m);
  IkVec col(n);
  for (int c = 0; c < m; ++c) {
    col = R.row(c).transpose();
    qr.apply_qt(col.data());
    RNt.col(c) = col.tail(n - k);
  }
  IkVec z;
  damped_min_norm_step(RNt, resid, structural, eps, lmax, scale, z, rep);
  IkVec dx = IkVec::Zero(n);
  dx.tail(n - k) = z;
  qr.apply_q(dx.data());  // N z
  qdd += dx;
}

/// qdd holds the particular solution q0 = J+ d on entry; on exit the x
/// minimising |R x + r|^2 over x = q0 + null-space motion, min-norm: the LSE
/// closed form (Eq. 6) generalised to m reaction rows.
/// m = 1: G = R P with P = I - J+ J (formed without the n x n projector),
/// x = q0 - G^T (R q0 + r) / (|G|^2 + l2).
/// m >= 2 with J undamped: N = orthonormal basis of null(J) from a Householder
/// QR of J^T (J^T = Q [T; 0], N = the last n - k columns of Q, never formed),
/// z = damped min-norm solution of (R N) z = -(R q0 + r) by a one-sided
/// Jacobi SVD of (R N)^T = (Q^T R^T) rows k.., x = q0 + N z (TaskQr,
/// null_space_step; for k >= 3 lse_by_qr's QR also gives q0). R N has the singular values of
/// R P (P = N N^T) and at most min(m, n - k) of them (the structural rank);
/// its small singular directions lie in null(J) to round-off, so |T| ~
/// 1e-16 |R| / sigma(R P) relative, not its square.
/// m >= 2 with J damped (P is then not a projector): the SVD of G^T, G = R P.
void reactionless(const IkMat& J, const PinvMat& Jp, bool task_damped, const IkMat& R, const IkRowVec& r,
                  const SolverOptions& opt, int n, IkVec& qdd, SolverReport& rep) {
  const int m = static_cast<int>(R.rows()), k = static_cast<int>(J.rows());
  if (m == 0) return;
  const double scale = std::max(R.norm(), 1e-300);
  const double eps = opt.reaction_sigma_threshold * scale;
  const double lmax = opt.reaction_damping * scale;
  const int structural = std::min(m, n - k);
  if (m == 1) {
    const RowByTask RJp = R * Jp;
    IkMat G = R;
    G.noalias() -= RJp * J;  // 1 x n
    const IkRowVec resid = R * qdd + r;  // reaction of the particular solution
    const double s = G.norm();
    const double l2 = damping_sq(s, eps, lmax);
    rep.reaction_sigma = s;
    rep.reaction_sigma_relative = s / scale;
    rep.reaction_damped = l2 > 0.0;
    if (s * s + l2 > 0.0) qdd.noalias() -= G.transpose() * (resid[0] / (s * s + l2));
    return;
  }
  const IkRowVec resid = R * qdd + r;
  if (!task_damped && k > 0 && n > k) {
    TaskQr qr;
    qr.compute(J);
    null_space_step(qr, R, resid, structural, eps, lmax, scale, qdd, rep);
    return;
  }
  const RowByTask RJp = R * Jp;
  AtMat Gt = R.transpose();
  Gt.noalias() -= J.transpose() * RJp.transpose();  // (R P)^T, n x m
  IkVec dx;
  damped_min_norm_step(Gt, resid, structural, eps, lmax, scale, dx, rep);
  qdd += dx;
}

/// LSE with an undamped task of k >= 3 rows and m >= 2 reaction rows, by one
/// QR of J^T (the route `reactionless` takes for the null space, here also
/// for the particular solution): J = [T^T 0] Q^T, so the minimum-norm q0 =
/// J+ d = Q [T^-T d; 0] (J has full row rank: sigma_min > 0), and the null
/// space N is Q's last n - k columns. The same solution as the pseudoinverse
/// of least_squares to round-off, without forming it.
void lse_by_qr(const SolverOptions& opt, const IkProblem& p, const IkRowVec& d, const IkRowVec& r, IkVec& qdd,
               IkVec* q0, SolverReport& rep) {
  const int n = p.n, k = p.k();
  const int m = static_cast<int>(p.R_moment.rows());
  TaskQr qr;
  qr.compute(p.J);
  // T^T y = d (forward substitution), q0 = Q [y; 0].
  qdd.setZero(n);
  for (int i = 0; i < k; ++i) {
    double yi = d[i];
    for (int j = 0; j < i; ++j) yi -= qr.t(j, i) * qdd[j];
    qdd[i] = yi / qr.diag[i];
  }
  qr.apply_q(qdd.data());
  if (q0 != nullptr) *q0 = qdd;
  const IkMat& R = p.R_moment;
  const double scale = std::max(R.norm(), 1e-300);
  const double eps = opt.reaction_sigma_threshold * scale;
  const double lmax = opt.reaction_damping * scale;
  const int structural = std::min(m, n - k);
  const IkRowVec resid = R * qdd + r;  // reaction of the particular solution
  null_space_step(qr, R, resid, structural, eps, lmax, scale, qdd, rep);
}

/// LS particular solution qdd = J+ d; returns J+ for the null-space step.
void least_squares(const SolverOptions& opt, const IkProblem& p, const IkRowVec& d, PinvMat& Jp, IkVec& qdd,
                   SolverReport& rep) {
  bool damped = false;
  rep.task_sigma = task_pinv(p, opt, Jp, damped);
  rep.task_damped = damped;
  qdd.noalias() = Jp * d;
}

/// min |T - T_des|^2 s.t. the task: the closed form with r replaced by r - T_des
/// (r - 0.0 == r bit for bit, so T_des = 0 is the reactionless LSE).
void lse(const SolverOptions& opt, const IkProblem& p, const IkRowVec& d, const IkRowVec* T_des, IkVec& qdd,
         SolverReport& rep) {
  IkRowVec r = p.r_moment;
  if (T_des != nullptr) r -= *T_des;
  // Reactionless only: with a reaction target (attitude recovery) the blend toward LS would give up T_des.
  const bool bound = opt.reaction_acceleration_ratio > 0.0 && T_des == nullptr;
  IkVec q0;
  const int k = p.k();
  bool by_qr = false;
  if (k >= 3 && p.R_moment.rows() >= 2 && p.n > k) {
    // The task's sigma_min first: undamped and full rank, one QR serves both the
    // particular solution and the null space.
    IkMat SJ;
    TaskSq M;
    const double s_min = general_task_sigma(p, row_scaled(p), SJ, M);
    by_qr = s_min > 0.0 && damping_sq(s_min, opt.task_sigma_threshold, opt.task_damping) == 0.0;
    if (by_qr) {
      rep.task_sigma = s_min;
      rep.task_damped = false;
      lse_by_qr(opt, p, d, r, qdd, bound ? &q0 : nullptr, rep);
    }
  }
  if (!by_qr) {
    PinvMat Jp;
    least_squares(opt, p, d, Jp, qdd, rep);
    if (bound) q0 = qdd;
    reactionless(p.J, Jp, rep.task_damped || !(rep.task_sigma > 0.0), p.R_moment, r, opt, p.n, qdd, rep);
  }
  if (bound && rep.reaction_sigma_relative < kReactionBoundBand * opt.reaction_sigma_threshold) {
    // Near the algorithmic singularity: the null-space step dx = qdd - q0 at
    // most ratio |q0|. Along the segment from q0 (LS) to q0 + dx the reaction
    // does not rise: in the singular directions of R P it is the LS
    // residual times 1 - a s^2 / (s^2 + l2), in [0, 1] for a in [0, 1].
    const double dx = (qdd - q0).norm(), cap = opt.reaction_acceleration_ratio * q0.norm();
    if (dx > cap) {
      const double a = cap / dx;
      qdd = q0 + a * (qdd - q0);
      rep.acceleration_bounded = true;
    }
  }
}

inline bool within(const IkVec& x, const IkVec& lo, const IkVec& hi) {
  for (int i = 0; i < x.size(); ++i) {
    const double tol = 1e-12 * (1.0 + std::abs(x[i]));
    if (x[i] < lo[i] - tol || x[i] > hi[i] + tol) return false;
  }
  return true;
}

}  // namespace

const char* to_string(SolverKind k) {
  switch (k) {
    case SolverKind::kLS: return "LS";
    case SolverKind::kLSE: return "LSE";
    case SolverKind::kLSEI: return "LSEI";
    case SolverKind::kWeighted: return "WEIGHTED";
  }
  return "?";
}

int min_joints(SolverKind kind, int k, int r) {
  switch (kind) {
    case SolverKind::kLS: return k;
    case SolverKind::kLSE:
    case SolverKind::kLSEI: return k + r;
    case SolverKind::kWeighted: return k + 1;
  }
  return k + r;
}

double recovery_torque(const AttitudeRecovery& rec, double I_b, double omega_b, double theta_err, bool& saturated) {
  const double T = -I_b * (rec.k_omega * omega_b + rec.k_theta * theta_err);
  saturated = std::abs(T) > rec.max_torque;
  return saturated ? std::copysign(rec.max_torque, T) : T;
}

bool min_norm_in_box(const IkMat& A, const IkRowVec& b, const IkVec& lo, const IkVec& hi, IkVec& x) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols());
  RowSq AAt(m, m);
  AAt.noalias() = A * A.transpose();
  double trace = 0.0;
  for (int i = 0; i < m; ++i) trace += AAt(i, i);
  const double reg = 1e-14 * std::max(trace, 1e-300);
  RowSq Hreg = AAt;
  Hreg.diagonal().array() += reg;
  IkRowVec y = Hreg.ldlt().solve(b);
  IkVec u(n);
  x.resize(n);
  auto phi = [&](const IkRowVec& yy) {
    u.noalias() = A.transpose() * yy;
    x = u.cwiseMax(lo).cwiseMin(hi);
    return b.dot(yy) + 0.5 * x.squaredNorm() - u.dot(x);
  };
  const double scale = 1.0 + b.lpNorm<Eigen::Infinity>();
  double f = phi(y);
  for (int it = 0; it < 200; ++it) {
    const IkRowVec g = b - A * x;  // dual gradient
    if (g.lpNorm<Eigen::Infinity>() <= 1e-12 * scale * (1.0 + A.lpNorm<Eigen::Infinity>() * x.lpNorm<Eigen::Infinity>()))
      return true;
    RowSq Hf = RowSq::Zero(m, m);
    for (int i = 0; i < n; ++i)
      if (u[i] > lo[i] && u[i] < hi[i]) Hf.noalias() += A.col(i) * A.col(i).transpose();
    Hf.diagonal().array() += reg;
    const IkRowVec dy = Hf.ldlt().solve(g);
    const double slope = g.dot(dy);
    double t = 1.0;
    IkRowVec y_try = y + dy;
    double f_try = phi(y_try);
    while (f_try < f + 1e-4 * t * slope && t > 1e-20) {
      t *= 0.5;
      y_try = y + t * dy;
      f_try = phi(y_try);
    }
    y = y_try;
    f = f_try;
    if (!std::isfinite(f) || y.lpNorm<Eigen::Infinity>() > 1e13 * scale) return false;
  }
  return false;
}

void acceleration_bounds(const JointLimits& L, double q, double qd, double h, double& lo, double& hi) {
  double l = L.qdd_min, u = L.qdd_max;
  if (std::isfinite(L.qd_max)) {
    u = std::min(u, (L.qd_max - qd) / h);
    l = std::max(l, (-L.qd_max - qd) / h);
  }
  if (std::isfinite(L.q_max)) u = std::min(u, 2.0 * (L.q_max - q - h * qd) / (h * h));
  if (std::isfinite(L.q_min)) l = std::max(l, 2.0 * (L.q_min - q - h * qd) / (h * h));
  if (L.braking_time > 0.0) {
    // qd + h qdd <= (q_max - q - h qd - h^2 qdd / 2) / T_b, solved for qdd (and the mirror image at q_min).
    const double Tb = L.braking_time, den = h + h * h / (2.0 * Tb);
    if (std::isfinite(L.q_max)) u = std::min(u, ((L.q_max - q - h * qd) / Tb - qd) / den);
    if (std::isfinite(L.q_min)) l = std::max(l, ((L.q_min - q - h * qd) / Tb - qd) / den);
  }
  lo = l;
  hi = u;
}

SolveStatus solve_ik(const SolverOptions& opt, const IkProblem& p, const IkRowVec& xdd_des, const IkVec& qdd_lo,
                     const IkVec& qdd_hi, IkVec& qdd, SolverReport& rep, const IkRowVec* T_des) {
  rep = SolverReport{};
  const int n = p.n, k = p.k(), r = p.r();
  const IkRowVec d = xdd_des - p.b;
  qdd.resize(n);
  switch (opt.kind) {
    case SolverKind::kLS: {
      PinvMat Jp;
      least_squares(opt, p, d, Jp, qdd, rep);
      return SolveStatus::kOk;
    }
    case SolverKind::kLSE:
      lse(opt, p, d, T_des, qdd, rep);
      return SolveStatus::kOk;
    case SolverKind::kWeighted: {
      PinvMat Jp;
      least_squares(opt, p, d, Jp, qdd, rep);
      // Rows [w_T R_moment; w_F R_force], bias w (r - [T_des; 0]): the moment
      // rows target T_des, the force rows 0.
      // Only blocks with a non-zero weight are stacked (zero rows would add
      // zero singular values inside the structural rank: a false singularity).
      const int r_on = opt.torque_weight != 0.0 ? r : 0;
      const int f_on = opt.force_weight != 0.0 ? static_cast<int>(p.R_force.rows()) : 0;
      IkMat R(r_on + f_on, n);
      IkRowVec rb(r_on + f_on);
      if (r_on > 0) {
        R.topRows(r_on) = opt.torque_weight * p.R_moment;
        rb.head(r_on) = p.r_moment;
        if (T_des != nullptr) rb.head(r_on) -= *T_des;
        rb.head(r_on) *= opt.torque_weight;
      }
      if (f_on > 0) {
        R.bottomRows(f_on) = opt.force_weight * p.R_force;
        rb.tail(f_on) = p.r_force;
        rb.tail(f_on) *= opt.force_weight;
      }
      reactionless(p.J, Jp, rep.task_damped || !(rep.task_sigma > 0.0), R, rb, opt, n, qdd, rep);
      return SolveStatus::kOk;
    }
    case SolverKind::kLSEI: {
      for (int i = 0; i < n; ++i)
        if (!(qdd_lo[i] <= qdd_hi[i])) {
          rep.infeasible_joint = i;
          qdd.setConstant(std::numeric_limits<double>::quiet_NaN());  // no solution: never unset memory
          return SolveStatus::kBoundsInconsistent;
        }
      lse(opt, p, d, T_des, qdd, rep);
      if (within(qdd, qdd_lo, qdd_hi)) return SolveStatus::kOk;  // bounds inactive: exactly LSE
      rep.bounds_active = true;
      IkMat A(k + r, n);
      A.topRows(k) = p.J;
      A.bottomRows(r) = p.R_moment;
      IkRowVec b(k + r);
      b.head(k) = d;
      for (int i = 0; i < r; ++i) {
        const double Ti = T_des != nullptr ? (*T_des)[i] : 0.0;
        b[k + i] = Ti == 0.0 ? -p.r_moment[i] : Ti - p.r_moment[i];  // (T_des = 0: the T_des-free bits, signed zeros too)
      }
      if (min_norm_in_box(A, b, qdd_lo, qdd_hi, qdd)) return SolveStatus::kOk;  // T = T_des within bounds
      // T = T_des is out of reach: bisect along the segment from T_des to the
      // moment of the task-only box solution (feasible) for the feasible T
      // closest to T_des on it (the closest of all for r = 1).
      const IkMat& Aj = p.J;
      IkVec x_feas(n);
      if (!min_norm_in_box(Aj, d, qdd_lo, qdd_hi, x_feas)) return SolveStatus::kTaskInfeasible;
      rep.reaction_raised = true;
      IkRowVec t_in(r);  // infeasible moment
      for (int i = 0; i < r; ++i) t_in[i] = T_des != nullptr ? (*T_des)[i] : 0.0;
      IkRowVec t_out = p.R_moment * x_feas + p.r_moment;  // feasible moment
      qdd = x_feas;
      IkVec x_mid(n);
      for (int it = 0;
           it < 60 && (t_out - t_in).lpNorm<Eigen::Infinity>() > 1e-13 * (1.0 + t_out.lpNorm<Eigen::Infinity>());
           ++it) {
        const IkRowVec mid = 0.5 * (t_in + t_out);
        b.tail(r) = mid - p.r_moment;
        if (min_norm_in_box(A, b, qdd_lo, qdd_hi, x_mid)) {
          t_out = mid;
          qdd = x_mid;
        } else {
          t_in = mid;
        }
      }
      return SolveStatus::kOk;
    }
  }
  return SolveStatus::kOk;
}

}  // namespace capture
