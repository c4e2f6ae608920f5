// the planar attitude recovery law (core/solvers.h
// AttitudeRecovery, docs/solvers.md) carried to 3D (docs/uncertainty.md
// "Attitude recovery in 3D"):
//   T_d = I_W (-k_omega omega - k_theta dtheta) + omega x I_W omega,
//   dtheta = 2 Log(q_b (x) q_ref^-1)  (world frame rotation vector, |dtheta| <= pi),
// I_W the base body's rotational inertia about its centre of mass in world
// axes, omega the base's angular velocity (world), q_ref the initial base
// attitude; |T_d| saturated at max_torque by scaling the vector (direction
// kept). With T = T_d met exactly (the reaction is T = I_W alpha + omega x
// I_W omega, core/spatial/dynamics.h) the base obeys alpha = -k_omega omega -
// k_theta dtheta: for small angles theta'' + k_omega theta' + k_theta theta =
// 0 per world axis.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/solvers.h"
#include "core/summary.h"

namespace capture {

/// [rad] 2 Log(q_b q_ref^-1), world frame; the shorter rotation (|.| <= pi).
Eigen::Vector3d attitude_error_world(const Eigen::Quaterniond& q_b, const Eigen::Quaterniond& q_ref);

/// [N m] T_d of the law above; saturated reports |T_d| clipped at rec.max_torque.
Eigen::Vector3d recovery_torque_3d(const AttitudeRecovery& rec, const Eigen::Matrix3d& I_W, const Eigen::Vector3d& omega,
                                   const Eigen::Vector3d& dtheta, bool& saturated);

/// The recovery events of both engines at a control instant: recovery_limited while the achieved reaction
/// misses T_des by more than 1e-6 (1 + |T_des|) N m (value: miss = |T - T_des| [N m]), recovery_saturated
/// while |T_des| is clipped (value: max_torque). limited_was, saturated_was: the edges' state.
template <class Record>
void recovery_events(double t, double miss, double T_des_norm, bool saturated, double max_torque, bool& limited_was,
                     bool& saturated_was, Record&& record) {
  constexpr double kRecoveryTolerance = 1e-6;  // [N m], plus the same relative to |T_des|
  const bool limited = miss > kRecoveryTolerance * (1.0 + T_des_norm);
  if (limited != limited_was)
    record(limited ? EventKind::kRecoveryLimitedEnter : EventKind::kRecoveryLimitedLeave, t, miss,
           limited ? "attitude recovery: reaction differs from T_des (damped singularity or bounds), task kept; "
                     "value = |T - T_des| [N m]"
                   : "");
  limited_was = limited;
  if (saturated != saturated_was)
    record(saturated ? EventKind::kRecoverySaturatedEnter : EventKind::kRecoverySaturatedLeave, t, max_torque,
           saturated ? "attitude recovery: |T_des| clipped; value = max_torque [N m]" : "");
  saturated_was = saturated;
}

}  // namespace capture
