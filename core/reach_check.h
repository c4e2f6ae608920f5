// The early "unreachable" rule of the free-shape law with a bounded |xdd|
// (capture.max_ee_acceleration), written once for both engines: a run fails as
// soon as the target cannot be reached, instead of chasing it into a
// singularity until the run ends.
//
// The free-floating workspace is a shell (a planar annulus, or a spherical
// shell in 3D) of radii [r_min, r_max] about C + R_b w0_base, C the system
// centre of mass and R_b the base's orientation (core/planners.h
// virtual_workspace, core/spatial/reach.h, core/spatial/plan3d.h
// free_floating_shell). The base's orientation is not held (T = 0 keeps its
// rate, LS and recovery change it), so the rules about the future hold for
// every orientation: the centre stays within |w0_base| of C, so the target
// is out of reach for all of them while its distance d_C from C exceeds
// r_max + |w0_base| (or stays below r_min - |w0_base|). C and the target's
// reference point move at constant velocities, so d_C(t') is convex in t':
// its minimum over [t, duration] is a closed form and its maximum is at an
// end. A grasp point held at a fixed distance rho from that reference point
// (a tumbling target's, the point on its body origin's line) widens both
// rules by rho.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>

namespace capture {

/// The end-effector is "at the edge" of the shell within this fraction of r_max.
inline constexpr double kUnreachableMargin = 0.02;

/// What the rule reads at one control instant (world frame; Vec a 2-D or 3-D vector).
template <class Vec>
struct ReachQuery {
  Vec target;                  ///< [m] the target's reference point now (the controller's estimate when sensing)
  Vec target_velocity;         ///< [m/s] its constant velocity
  double rho = 0.0;            ///< [m] the grasp point's fixed distance from that point (0: the point itself)
  Vec com;                     ///< [m] system centre of mass now
  Vec com_velocity;            ///< [m/s] its constant velocity
  Vec centre;                  ///< [m] the shell's centre now: com + R_b w0_base
  Vec ee;                      ///< [m] the end-effector now
  double r_min = 0.0, r_max = 0.0, w0_len = 0.0;  ///< [m] the shell and |w0_base|
  double horizon = 0.0;        ///< [s] time left in the run
  bool task_damped = false;    ///< J* damped at the last control instant
  bool reaction_damped = false;  ///< (R P) damped at the last control instant
};

/// The shell's radii and |w0_base| [m], the time left [s] and the last control instant's solver flags
/// (Flags: a SolverReport) into `in`.
template <class Vec, class Flags>
void set_reach(ReachQuery<Vec>& in, double r_min, double r_max, double w0_len, double horizon, const Flags& flags) {
  in.r_min = r_min;
  in.r_max = r_max;
  in.w0_len = w0_len;
  in.horizon = horizon;
  in.task_damped = flags.task_damped;
  in.reaction_damped = flags.reaction_damped;
}

/// True (with the reason) when the target cannot be reached: out of the shell
/// (or in its hole) for every base orientation until the run ends, or out of
/// it now while the arm has met a limit chasing it (the end-effector at the
/// shell's edge within the margin, J* damped, or (R P) damped): the PD would
/// drive it on into the singularity. Pessimistic, not conservative: a target
/// that would come into reach later is refused too, because the free-shape
/// law cannot wait for it (the parametric method can).
template <class Vec>
bool target_unreachable(const ReachQuery<Vec>& in, char* reason, std::size_t size) {
  const Vec rel_c = in.target - in.com;                  // [m] target from the CoM
  const Vec rel_v = in.target_velocity - in.com_velocity;  // [m/s]
  const double vv = rel_v.squaredNorm();
  const double t_min = vv > 0.0 ? std::clamp(-rel_c.dot(rel_v) / vv, 0.0, in.horizon) : 0.0;
  const double dc_now = rel_c.norm(), dc_min = (rel_c + t_min * rel_v).norm();
  const double dc_max = std::max(dc_now, (rel_c + in.horizon * rel_v).norm());
  if (dc_min - in.rho > in.r_max + in.w0_len) {
    std::snprintf(reason, size,
                  "unreachable: the target stays outside the free-floating workspace until the run ends (%.4g m from "
                  "the system CoM now, at least %.4g m; reach %.4g m + base offset %.4g m)",
                  dc_now, dc_min, in.r_max, in.w0_len);
    return true;
  }
  if (dc_max + in.rho < in.r_min - in.w0_len) {
    std::snprintf(reason, size,
                  "unreachable: the target stays inside the free-floating workspace's inner hole until the run ends "
                  "(%.4g m from the system CoM, at most %.4g m; inner reach %.4g m - base offset %.4g m)",
                  dc_now, dc_max, in.r_min, in.w0_len);
    return true;
  }
  // Now, at the current base orientation.
  const double d_now = (in.target - in.centre).norm();
  const double d_ee = (in.ee - in.centre).norm();
  const double margin = kUnreachableMargin * in.r_max;
  const char* limit = d_ee >= in.r_max - margin || (in.r_min > 0.0 && d_ee <= in.r_min + margin) ? "at the workspace edge"
                      : in.task_damped                                                          ? "J* singular"
                      : in.reaction_damped ? "at an algorithmic singularity" : nullptr;
  if ((d_now - in.rho > in.r_max || d_now + in.rho < in.r_min) && limit) {
    std::snprintf(reason, size,
                  "unreachable: the target is outside the free-floating workspace (distance %.4g m; reach %.4g..%.4g m) "
                  "and the arm is %s chasing it (end-effector %.4g m from the centre)",
                  d_now, in.r_min, in.r_max, limit, d_ee);
    return true;
  }
  return false;
}

}  // namespace capture
