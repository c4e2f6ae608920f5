// The capture laws, written once over the task space: both
// engines' run loops take their end-effector acceleration command from here.
// Vec is any fixed-size Eigen vector (Vector2d for the planar engine and
// POSITION_XY, Vector3d for POSITION, and the rotation rows of POSE).
// The formulas are the planar engine's, unchanged bit for bit.
#pragma once

#include <Eigen/Core>

namespace capture {

/// Free-shape law (paper Eq. 8, the target's acceleration zero):
///   xdd = -kp (x - x_T) - kd (v - v_T)   [1/s^2] kp, [1/s] kd.
template <class Vec>
Vec free_shape_command(double kp, double kd, const Vec& x, const Vec& v, const Vec& x_target, const Vec& v_target) {
  return -kp * (x - x_target) - kd * (v - v_target);
}

/// The start blend: for t < Tb the PD tracks
///   r(t) = x0 + sigma(u) (x_T(t) - x0),  u = t / Tb,
/// sigma = 10u^3 - 15u^4 + 6u^5 (sigma' = sigma'' = 0 at u = 0 and 1), with
/// r_ddot fed forward. At rest at t = 0 the command is 0; at u = 1 the plain law.
/// x_target is the target at t, v_target its (constant) velocity.
/// sigma(u), d sigma / dt [1/s], d^2 sigma / dt^2 [1/s^2] of the start blend at u = t / Tb.
struct BlendProfile {
  double sig, dsig, ddsig;
};
inline BlendProfile blend_profile(double t, double Tb) {
  const double u = t / Tb;
  return {u * u * u * (10.0 + u * (-15.0 + 6.0 * u)), 30.0 * u * u * (1.0 - u) * (1.0 - u) / Tb,
          60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (Tb * Tb)};
}

template <class Vec>
Vec start_blend_command(double kp, double kd, double t, double Tb, const Vec& x0, const Vec& x, const Vec& v,
                        const Vec& x_target, const Vec& v_target) {
  const auto [sig, dsig, ddsig] = blend_profile(t, Tb);
  const Vec D = x_target - x0;
  const Vec r = x0 + sig * D;
  const Vec r_dot = dsig * D + sig * v_target;
  const Vec r_ddot = ddsig * D + 2.0 * dsig * v_target;
  return r_ddot - kp * (x - r) - kd * (v - r_dot);
}

/// Free-shape law with the target's acceleration fed forward (the
/// grasp point of a tumbling target, whose acceleration is centripetal):
///   xdd = a_T - kp (x - x_T) - kd (v - v_T).
/// The rotation rows of POSE use it with x = e_R, x_T = 0, v = omega_ee,
/// v_T = omega_grasp, a_T = alpha_grasp. With a_T = 0 the value equals
/// free_shape_command's (callers with a non-accelerating target keep that one).
template <class Vec>
Vec free_shape_command(double kp, double kd, const Vec& x, const Vec& v, const Vec& x_target, const Vec& v_target,
                       const Vec& a_target) {
  return a_target - kp * (x - x_target) - kd * (v - v_target);
}

/// The start blend toward an accelerating target. With
/// D(t) = x_T(t) - x0 (so D' = v_T(t), D'' = a_T(t)) the reference
///   r   = x0 + sigma D
///   r'  = sigma' D + sigma v_T
///   r'' = sigma'' D + 2 sigma' v_T + sigma a_T
/// (product rule twice; sigma' = dsigma/dt = (dsigma/du) / Tb). The PD tracks
/// r with r'' fed forward: xdd = r'' - kp (x - r) - kd (v - r'). At u = 1
/// (sigma = 1, sigma' = sigma'' = 0) it is the feed-forward free-shape law;
/// with a_T = 0 the value equals the constant-velocity start_blend_command's.
template <class Vec>
Vec start_blend_command(double kp, double kd, double t, double Tb, const Vec& x0, const Vec& x, const Vec& v,
                        const Vec& x_target, const Vec& v_target, const Vec& a_target) {
  const auto [sig, dsig, ddsig] = blend_profile(t, Tb);
  const Vec D = x_target - x0;
  const Vec r = x0 + sig * D;
  const Vec r_dot = dsig * D + sig * v_target;
  const Vec r_ddot = ddsig * D + 2.0 * dsig * v_target + sig * a_target;
  return r_ddot - kp * (x - r) - kd * (v - r_dot);
}

/// Path tracking around a planned reference (x_r, v_r, a_r):
///   xdd = a_r + path_kp (x_r - x) + path_kd (v_r - v).
template <class Vec>
Vec path_command(double path_kp, double path_kd, const Vec& x, const Vec& v, const Vec& x_ref, const Vec& v_ref,
                 const Vec& a_ref) {
  return a_ref + path_kp * (x_ref - x) + path_kd * (v_ref - v);
}

/// scales xdd down to |xdd| = max_norm (> 0) when larger,
/// keeping its direction (a command within the bound passes bit for bit).
/// asked: |xdd| before. Returns whether it scaled.
template <class Vec>
bool limit_norm(Vec& xdd, double max_norm, double& asked) {
  asked = xdd.norm();
  const bool limited = asked > max_norm;
  if (limited) xdd *= max_norm / asked;
  return limited;
}

}  // namespace capture
