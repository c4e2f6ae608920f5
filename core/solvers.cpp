#include "core/solvers.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace capture {
namespace {

/// Damping lambda^2 for singular value s with threshold eps and maximum lambda.
inline double damping_sq(double s, double eps, double lambda_max) {
  if (s >= eps) return 0.0;
  const double r = s / eps;
  return (1.0 - r * r) * lambda_max * lambda_max;
}

/// Damped pseudoinverse of the 2 x n Jacobian J: Jp (n x 2). Returns sigma_min.
double task_pinv(const Mat2X& J, const SolverOptions& opt, Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxDof, 2>& Jp,
                 bool& damped) {
  // J J^T is 2 x 2: its eigenvalues in closed form give sigma_min exactly.
  const Matrix2d JJt = J * J.transpose();
  const double half_tr = 0.5 * (JJt(0, 0) + JJt(1, 1)), half_diff = 0.5 * (JJt(0, 0) - JJt(1, 1));
  const double lambda_min = half_tr - std::sqrt(half_diff * half_diff + JJt(0, 1) * JJt(0, 1));
  const double s_min = std::sqrt(std::max(lambda_min, 0.0));
  const double l2 = damping_sq(s_min, opt.task_sigma_threshold, opt.task_damping);
  damped = l2 > 0.0;
  const Matrix2d inv = (JJt + l2 * Matrix2d::Identity()).inverse();
  Jp.noalias() = J.transpose() * inv;
  return s_min;
}

/// x minimising |R x + r|^2 over x = q0 + null-space motion, min-norm: the
/// LSE closed form (Eq. 6) generalized to m reaction rows.
using PinvT = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxDof, 2>;

/// qdd holds the particular solution q0 = J+ d on entry, the minimiser on exit.
void reactionless(const Mat2X& J, const PinvT& Jp, const MatRX& R, const VecR& r, const SolverOptions& opt,
                  int n, VecX& qdd, SolverReport& rep) {
  const int m = static_cast<int>(R.rows());
  // G = R P with P = I - J+ J, formed without the n x n projector.
  const Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxReactionRows + 2, 2> RJp = R * Jp;
  MatRX G = R;
  G.noalias() -= RJp * J;                // m x n
  const double scale = std::max(R.norm(), 1e-300);
  const double eps = opt.reaction_sigma_threshold * scale;
  const double lmax = opt.reaction_damping * scale;
  const VecR resid = R * qdd + r;        // reaction of the particular solution
  const int structural = std::min(m, n - 2);
  if (m == 1) {
    const double s = G.norm();
    const double l2 = damping_sq(s, eps, lmax);
    rep.reaction_sigma = s;
    rep.reaction_sigma_relative = s / scale;
    rep.reaction_damped = l2 > 0.0;
    qdd.noalias() -= G.transpose() * (resid[0] / (s * s + l2));
    return;
  }
  // General m: G+ = G^T V diag(g) V^T over the eigenpairs of G G^T.
  MatRX GGt = G * G.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  Eigen::Matrix3d GGt3 = Eigen::Matrix3d::Zero();
  GGt3.topLeftCorner(m, m) = GGt;
  es.computeDirect(GGt3);
  Vector3d g = Vector3d::Zero();
  rep.reaction_sigma = kInf;
  for (int k = 0; k < 3; ++k) {
    const int rank_from_top = 2 - k;  // 0 = largest eigenvalue
    if (k < 3 - m || rank_from_top >= structural) continue;  // padding or beyond the structural rank
    const double s = std::sqrt(std::max(es.eigenvalues()[k], 0.0));
    const double l2 = damping_sq(s, eps, lmax);
    rep.reaction_sigma = std::min(rep.reaction_sigma, s);
    if (l2 > 0.0) rep.reaction_damped = true;
    if (s * s + l2 > 0.0) g[k] = 1.0 / (s * s + l2);
  }
  rep.reaction_sigma_relative = rep.reaction_sigma / scale;
  Eigen::Matrix3d Vt = es.eigenvectors();
  Vector3d res3 = Vector3d::Zero();
  res3.head(m) = resid;
  const Vector3d w = Vt * g.cwiseProduct(Vt.transpose() * res3);
  qdd.noalias() -= G.transpose() * w.head(m);
}

/// LS particular solution qdd = J+ d; returns J+ for the null-space step.
void least_squares(const SolverOptions& opt, const Workspace& ws, const Vector2d& d, PinvT& Jp, VecX& qdd,
                   SolverReport& rep) {
  Jp.resize(ws.n, 2);
  bool damped = false;
  rep.task_sigma = task_pinv(ws.J_star, opt, Jp, damped);
  rep.task_damped = damped;
  qdd.noalias() = Jp * d;
}

/// min |T - T_des|^2 s.t. the task: the closed form with r replaced by r - T_des
/// (r - 0.0 == r bit for bit, so T_des = 0 is the reactionless LSE).
void lse(const SolverOptions& opt, const Workspace& ws, const Vector2d& d, double T_des, VecX& qdd, SolverReport& rep) {
  PinvT Jp;
  least_squares(opt, ws, d, Jp, qdd, rep);
  const MatRX R = ws.R_map.topRows(1);
  VecR r = ws.r_bias.head(1);
  r[0] -= T_des;
  reactionless(ws.J_star, Jp, R, r, opt, ws.n, qdd, rep);
}

inline bool within(const VecX& x, const VecX& lo, const VecX& hi) {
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

int min_links(SolverKind k) { return k == SolverKind::kLS ? 2 : 3; }

double recovery_torque(const AttitudeRecovery& rec, double I_b, double omega_b, double theta_err, bool& saturated) {
  const double T = -I_b * (rec.k_omega * omega_b + rec.k_theta * theta_err);
  saturated = std::abs(T) > rec.max_torque;
  return saturated ? std::copysign(rec.max_torque, T) : T;
}

bool min_norm_in_box(const MatRX& A, const VecR& b, const VecX& lo, const VecX& hi, VecX& x) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols());
  using MatR = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxReactionRows + 2, kMaxReactionRows + 2>;
  MatR AAt = A * A.transpose();
  const double reg = 1e-14 * std::max(AAt.trace(), 1e-300);
  MatR Hreg = AAt;
  Hreg.diagonal().array() += reg;
  VecR y = Hreg.ldlt().solve(b);
  VecX u(n);
  x.resize(n);
  auto phi = [&](const VecR& yy) {
    u.noalias() = A.transpose() * yy;
    x = u.cwiseMax(lo).cwiseMin(hi);
    return b.dot(yy) + 0.5 * x.squaredNorm() - u.dot(x);
  };
  const double scale = 1.0 + b.lpNorm<Eigen::Infinity>();
  double f = phi(y);
  for (int it = 0; it < 200; ++it) {
    const VecR g = b - A * x;  // dual gradient
    if (g.lpNorm<Eigen::Infinity>() <= 1e-12 * scale * (1.0 + A.lpNorm<Eigen::Infinity>() * x.lpNorm<Eigen::Infinity>()))
      return true;
    MatR Hf = MatR::Zero(m, m);
    for (int i = 0; i < n; ++i)
      if (u[i] > lo[i] && u[i] < hi[i]) Hf.noalias() += A.col(i) * A.col(i).transpose();
    Hf.diagonal().array() += reg;
    const VecR dy = Hf.ldlt().solve(g);
    const double slope = g.dot(dy);
    double t = 1.0;
    VecR y_try = y + dy;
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

void acceleration_bounds(const Model& model, const VecX& q, const VecX& qd, double h, VecX& lo, VecX& hi) {
  const int n = model.n();
  lo.resize(n);
  hi.resize(n);
  for (int i = 0; i < n; ++i) {
    const JointLimits& L = model.links[i].limits;
    double l = L.qdd_min, u = L.qdd_max;
    if (std::isfinite(L.qd_max)) {
      u = std::min(u, (L.qd_max - qd[i]) / h);
      l = std::max(l, (-L.qd_max - qd[i]) / h);
    }
    if (std::isfinite(L.q_max)) u = std::min(u, 2.0 * (L.q_max - q[i] - h * qd[i]) / (h * h));
    if (std::isfinite(L.q_min)) l = std::max(l, 2.0 * (L.q_min - q[i] - h * qd[i]) / (h * h));
    lo[i] = l;
    hi[i] = u;
  }
}

SolveStatus solve_ik(const SolverOptions& opt, const Workspace& ws, const Vector2d& xdd_des, const VecX& qdd_lo,
                     const VecX& qdd_hi, VecX& qdd, SolverReport& rep, double T_des) {
  rep = SolverReport{};
  const int n = ws.n;
  const Vector2d d = xdd_des - ws.b_star;
  qdd.resize(n);
  switch (opt.kind) {
    case SolverKind::kLS: {
      PinvT Jp;
      least_squares(opt, ws, d, Jp, qdd, rep);
      return SolveStatus::kOk;
    }
    case SolverKind::kLSE:
      lse(opt, ws, d, T_des, qdd, rep);
      return SolveStatus::kOk;
    case SolverKind::kWeighted: {
      PinvT Jp;
      least_squares(opt, ws, d, Jp, qdd, rep);
      const Vector3d w(opt.torque_weight, opt.force_weight, opt.force_weight);
      MatRX R = w.asDiagonal() * ws.R_map;
      VecR r = ws.r_bias;
      r[0] -= T_des;  // torque row target T_des, force rows 0
      r = w.cwiseProduct(r);
      reactionless(ws.J_star, Jp, R, r, opt, n, qdd, rep);
      return SolveStatus::kOk;
    }
    case SolverKind::kLSEI: {
      for (int i = 0; i < n; ++i)
        if (!(qdd_lo[i] <= qdd_hi[i])) {
          rep.infeasible_joint = i;
          return SolveStatus::kBoundsInconsistent;
        }
      lse(opt, ws, d, T_des, qdd, rep);
      if (within(qdd, qdd_lo, qdd_hi)) return SolveStatus::kOk;  // bounds inactive: exactly LSE
      rep.bounds_active = true;
      MatRX A(3, n);
      A.topRows<2>() = ws.J_star;
      A.row(2) = ws.R_map.row(0);
      VecR b(3);
      b << d, (T_des == 0.0 ? -ws.r_bias[0] : T_des - ws.r_bias[0]);  // (T_des = 0: today's bits, signed zeros too)
      if (min_norm_in_box(A, b, qdd_lo, qdd_hi, qdd)) return SolveStatus::kOk;  // T = T_des within bounds
      // T = T_des is out of reach: find the feasible torque closest to it.
      MatRX Aj = ws.J_star;
      VecR bj = d;
      VecX x_feas(n);
      if (!min_norm_in_box(Aj, bj, qdd_lo, qdd_hi, x_feas)) return SolveStatus::kTaskInfeasible;
      rep.reaction_raised = true;
      double t_in = T_des;                                      // infeasible torque
      double t_out = ws.R_map.row(0).dot(x_feas) + ws.r_bias[0];  // feasible torque
      qdd = x_feas;
      for (int it = 0; it < 60 && std::abs(t_out - t_in) > 1e-13 * (1.0 + std::abs(t_out)); ++it) {
        const double mid = 0.5 * (t_in + t_out);
        b[2] = mid - ws.r_bias[0];
        VecX x_mid(n);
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
