// The options every run has, whatever its engine: the capture law's gains,
// tolerances and hold (CaptureOptions) and the integration (SimOptions). The
// planar Scenario and the SpatialScenario both carry them; the capture loop
// (core/capture_loop.h) and the capture monitor read them.
#pragma once

namespace capture {

enum class CaptureMethod { kParametric, kFreeShape };

struct CaptureOptions {
  CaptureMethod method = CaptureMethod::kFreeShape;
  double kp = 7.7;                    ///< [1/s^2] free-shape position gain
  double kd = 5.0;                    ///< [1/s]   free-shape velocity gain
  double position_tolerance = 1e-3;   ///< [m]
  double velocity_tolerance = 1e-3;   ///< [m/s]
  double hold = 1.0;                  ///< [s] tracking after capture, then the run ends
  double path_kp = 25.0;              ///< [1/s^2] parametric: feedback around the planned path
  double path_kd = 10.0;              ///< [1/s]
  /// [s] FREE_SHAPE start blend, 0: off. For t < start_blend
  /// the PD tracks a reference that moves from the end-effector's start x0 to
  /// the target by a quintic smoothstep sigma(t / start_blend), with its
  /// acceleration fed forward; from start_blend on, the plain law.
  double start_blend = 0.0;
  /// [m/s^2] FREE_SHAPE bound on |xdd_cmd|, 0: off. Larger
  /// commands are scaled down keeping their direction; when set, a target that
  /// cannot enter the free-floating workspace before the run ends fails the
  /// run "unreachable" (docs/solvers.md).
  double max_ee_acceleration = 0.0;
  /// Hold band: during the hold, the first state whose |e|
  /// or |e_dot| exceeds its band records capture_lost (the run still ends
  /// after the hold time, captured but not held). 0: twice the tolerance.
  double hold_position_band = 0.0;    ///< [m]
  double hold_velocity_band = 0.0;    ///< [m/s]
  // URDF robots with a POSE task: the rotation rows of the laws and
  // the orientation part of capture (the planar engine never reads these).
  double kp_rot = 7.7;                   ///< [1/s^2] free-shape orientation gain (rows -kp_rot e_R - kd_rot (w_ee - w_grasp))
  double kd_rot = 5.0;                   ///< [1/s]
  double orientation_tolerance = 1e-3;   ///< [rad] |e_R| at capture
  double angular_velocity_tolerance = 1e-3;  ///< [rad/s] |w_ee - w_grasp| at capture
  double hold_orientation_band = 0.0;    ///< [rad] 0: twice orientation_tolerance
  double hold_angular_velocity_band = 0.0;  ///< [rad/s] 0: twice angular_velocity_tolerance
};

struct SimOptions {
  double dt = 1e-3;              ///< [s] RK4 step
  double duration = 20.0;        ///< [s]
  double control_rate = 0.0;     ///< [Hz] 0: continuous (controller inside every RK4 stage)
  double output_rate = 100.0;    ///< [Hz] trajectory rows
  double realtime_factor = 0.0;  ///< 0: as fast as possible; 1: simulated time = wall time
  /// Work of all dry runs of one parametric LSEI plan search together, in steps of
  /// the 3-link reference robot (a step of an n-link arm counts ((3 + n) / 6)^2, its cost ratio). The
  /// search runs before the first step, where cancellation and the server's run budget cannot reach
  /// it, so it is bounded here: ~5 s of CPU whatever the arm (the 0-degree case at +-0.15 rad/s^2 takes
  /// 13 dry runs, ~1e5). Not a scenario field.
  double plan_search_budget = 2e6;
};

}  // namespace capture
