// the 3-D attitude recovery law, see recovery3d.h.
#include "core/uncertainty/recovery3d.h"

#include <cmath>

namespace capture {

Eigen::Vector3d attitude_error_world(const Eigen::Quaterniond& q_b, const Eigen::Quaterniond& q_ref) {
  Eigen::Quaterniond d = q_b * q_ref.conjugate();
  if (d.w() < 0.0) d.coeffs() = -d.coeffs();  // the shorter rotation
  const double s = d.vec().norm();
  if (s < 1e-12) return 2.0 * d.vec();  // 2 atan2(s, w) / s -> 2 / w, w -> 1
  return (2.0 * std::atan2(s, d.w()) / s) * d.vec();
}

Eigen::Vector3d recovery_torque_3d(const AttitudeRecovery& rec, const Eigen::Matrix3d& I_W, const Eigen::Vector3d& omega,
                                   const Eigen::Vector3d& dtheta, bool& saturated) {
  const Eigen::Vector3d Iw = I_W * omega;
  Eigen::Vector3d T = I_W * (-rec.k_omega * omega - rec.k_theta * dtheta) + omega.cross(Iw);
  const double norm = T.norm();
  saturated = norm > rec.max_torque;
  if (saturated) T *= rec.max_torque / norm;
  return T;
}

}  // namespace capture
