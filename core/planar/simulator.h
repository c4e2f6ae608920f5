// The planar engine of the capture loop (core/capture_loop.h, docs/loop.md):
// the paper's base and n-link arm, RK4 on y = [pos (nv); vel (nv); s] (dim
// 2 nv + 1), s the arc length of the actual end-effector path [m].
//
// Per evaluation of the right-hand side:
//   forward_kinematics -> compute_dynamics -> generalized_jacobian
//   -> controller (half circle / free-shape) -> solve_ik -> qdd_cmd
//   -> inverse_dynamics_free_floating -> tau -> forward_dynamics(tau) -> vel_dot
// The reaction on the base is taken from vel_dot (what is integrated), never
// from the controller's own prediction.
#pragma once

#include <array>
#include <cstdint>

#include "core/capture_loop.h"
#include "core/capture_monitor.h"
#include "core/planar/scenario.h"
#include "core/summary.h"
#include "core/uncertainty/actuators.h"
#include "core/uncertainty/sensor.h"

namespace capture {

enum class Phase {
  kApproach,  ///< before capture
  kHold,      ///< captured, tracking the target for the hold time
  kCaptured,  ///< the final sample of a run that captured and held (a lost hold ends in kHold)
};
const char* to_string(Phase p);

/// One trajectory row: the state at t and the accelerations, torques and
/// reactions that the dynamics give at that state under the applied torques.
struct Sample {
  double t = 0.0;                                   ///< [s]
  Vector3d base_pose = Vector3d::Zero();            ///< [m, m, rad] base CoM, world
  Vector3d base_velocity = Vector3d::Zero();        ///< [m/s, m/s, rad/s]
  Vector3d base_acceleration = Vector3d::Zero();    ///< [m/s^2, m/s^2, rad/s^2] classical, world
  VecX q, dq, ddq, tau;                             ///< [rad], [rad/s], [rad/s^2], [N m], dim n
  Vector2d ee_position = Vector2d::Zero();          ///< [m] world
  Vector2d ee_velocity = Vector2d::Zero();          ///< [m/s] world
  Vector2d target_position = Vector2d::Zero();      ///< [m] world
  Vector2d target_velocity = Vector2d::Zero();      ///< [m/s] world
  Vector3d reaction = Vector3d::Zero();             ///< [N m, N, N] T about base CoM; F in world
  /// [m], [m/s], [m/s^2] actual ee path; dds = d|v_ee|/dt, and at rest
  /// (ds <= kDsRest) its one-sided limit |a_ee|.
  double s = 0.0, ds = 0.0, dds = 0.0;
  double err_pos = 0.0, err_vel = 0.0;              ///< [m], [m/s] |e|, |e_dot|
  Phase phase = Phase::kApproach;
  /// [N m] the largest |T| over every integrator stage
  /// (right-hand-side evaluation) since the previous trajectory row, this
  /// state's own stage included: >= |reaction[0]|; at the first row, |T(0)|.
  /// A live on_state sample carries the running value since the previous
  /// row (so the state at a row instant equals the row).
  double reaction_torque_peak = 0.0;
};

/// [m/s] below this end-effector speed a row counts as at rest: dds is then
/// |a_ee|, the limit of d|v_ee|/dt as the arm leaves rest (v ~ a_ee t), not
/// the projection on a direction that is round-off (the first step from
/// rest of the paper cases already moves at ~5e-3 m/s).
inline constexpr double kDsRest = 1e-9;

/// The field names of Sample, in order. The DDS type capture::v1::RunState
/// (proto/capture/v1/run_state.idl) and the protobuf capture.v1.StateSample
/// mirror them; tests/test_schema_mirror.cpp checks that all three agree.
inline constexpr std::array<const char*, 20> kSampleFields = {
    "t", "base_pose", "base_velocity", "base_acceleration", "q", "dq", "ddq", "tau", "ee_position", "ee_velocity",
    "target_position", "target_velocity", "reaction", "s", "ds", "dds", "err_pos", "err_vel", "phase",
    "reaction_torque_peak"};
/// The field names of Event (core/summary.h), mirrored the same way.
inline constexpr std::array<const char*, 4> kEventFields = {"t", "kind", "value", "detail"};

/// Where a run reports. The core knows no transport: CSV files, DDS and
/// gRPC streams are sinks given to the loop.
class SimulationSink {
 public:
  virtual ~SimulationSink() = default;
  /// Trajectory rows, at sim.output_rate (and the final state).
  virtual void on_sample(const Sample&) {}
  /// The state at every step (live streams decimate it themselves).
  virtual void on_state(const Sample&) {}
  virtual void on_event(const Event&) {}
  /// Called before each step at simulated time t [s]. Return false to cancel
  /// (pacing and cancellation live here).
  virtual bool on_step(double /*t*/) { return true; }
};

class Simulator : public CaptureLoop<Simulator, Summary, SimulationSink> {
 public:
  /// Takes a validated scenario. Plans the manoeuvre; a plan that cannot be
  /// carried out ends the run FAILED before its first step.
  /// Parametric LSEI: the plan is dry-run on the nominal model before the
  /// first step and, where it does not fit the bounds, moved to the earliest
  /// later capture point that fits (event plan_moved); where none fits, the
  /// run ends FAILED before its first step.
  explicit Simulator(Scenario scenario);

  const Scenario& scenario() const { return sc_; }
  const HalfCirclePlan& plan() const { return plan_; }

 private:
  friend class CaptureLoop<Simulator, Summary, SimulationSink>;
  struct Stage {
    VecX qdd_cmd, tau, vel_dot;
    Vector3d reaction = Vector3d::Zero();
    SolverReport report;
    SolveStatus status = SolveStatus::kOk;
    double T_des = 0.0;               ///< [N m] attitude recovery target given to the solver (0: off)
    bool recovery_saturated = false;  ///< |T_des| clipped at solver.recovery.max_torque
    bool ee_limited = false;          ///< |xdd_cmd| was scaled down to capture.max_ee_acceleration
    double xdd_asked = 0.0;           ///< [m/s^2] |xdd_cmd| before the bound
  };
  /// A plan's dry run: the same machinery flying a given plan, without the
  /// fit search, stopping at the first raised-reaction stage.
  Simulator(Scenario scenario, const HalfCirclePlan* dry_plan);
  enum class Fit { kFits, kDoesNot, kOverBudget };
  /// Whether `p` fits: see fit_plan_to_bounds in simulator.cpp. Adds its
  /// work to dry_work_; a dry run that would pass sim.plan_search_budget is not run.
  Fit plan_fits(const HalfCirclePlan& p, Summary* lse_figures = nullptr);
  /// Moves plan_ later until it fits the LSEI bounds; false (run FAILED) if no point does.
  bool fit_plan_to_bounds(const VirtualWorkspace& vw, const Vector2d& com, const Vector2d& com_velocity,
                          const BaseAnglePrediction& base);
  bool rhs(double t, const VecS& y, VecS& ydot, Stage& st, bool control);
  Vector2d controller(double t) const;
  void fill_sample(double t, const Stage& st);

  // The engine's side of the capture loop (core/capture_loop.h).
  bool stage(int k, double t, double h, bool control);
  bool row_finite() const { return row_.vel_dot.allFinite() && row_.tau.allFinite(); }
  const char* nonfinite_row_reason() const { return "the controller produced a non-finite joint acceleration or torque"; }
  void fail_solve(double t, bool inside_stage);
  double row_reaction_torque() const { return std::abs(row_.reaction[0]); }
  void recovery_miss(double& miss, double& demand) const {
    miss = std::abs(row_.reaction[0] - row_.T_des);
    demand = std::abs(row_.T_des);
  }
  bool check_after_control(double t);
  void observe(double t);
  bool update_capture(double t) { return capture_.update(step_, t, sample_.err_pos, sample_.err_vel, summary_, recorder()); }
  void emit(SimulationSink& sink, bool row, bool held);
  void integrate(double dt) { y_ += (dt / 6.0) * (k_[0] + 2.0 * k_[1] + 2.0 * k_[2] + k_[3]); }
  bool dry_run_done() const { return dry_run_ && raised_stages_ > 0; }
  bool end_step() const { return y_.allFinite(); }
  bool check_state(double /*t*/) { return true; }
  const char* nonfinite_state_reason() const { return "the state became non-finite"; }
  void finish_state();

  Scenario sc_;
  Workspace ws_;
  // The plant's workspace when it differs from the model (plant_differs): RK4 integrates sc_.plant on it
  // (forward dynamics, reaction, momentum); ws_ stays the controller's (sc_.model).
  Workspace pws_;
  Vector2d p0_plant_ = Vector2d::Zero();  ///< [kg m/s] the plant's initial momentum (drift figures)
  double L0_plant_ = 0.0;                 ///< [kg m^2/s]
  VecX tau_cmd_;                          ///< [N m] the controller's last command before saturation (held when digital)
  int n_ = 0, nv_ = 0;
  VecS y_, k_[4], ytmp_;
  VecX pos_, vel_, lo_, hi_, tau_hold_;
  VecX tau_id_;                           ///< [N m] inverse dynamics' torques of the stage (before saturation)
  Vector3d a_base_id_ = Vector3d::Zero(); ///< the base acceleration inverse dynamics gave with them
  Stage row_, stage_;
  Sample sample_;
  HalfCirclePlan plan_;
  VirtualWorkspace vw_;  ///< free-floating workspace of the model (constant): the planner and the reach check
  bool parametric_ = false;
  double theta0_ = 0.0, L0_ = 0.0;
  Vector2d p0_ = Vector2d::Zero();
  Vector2d target_velocity_ = Vector2d::Zero();  ///< [m/s] constant, cached (no trig per stage)
  Vector2d target_position(double t) const { return sc_.target.position0_world + t * target_velocity_; }
  Vector2d r_ee0_world_ = Vector2d::Zero();  ///< [m] end-effector at t = 0 (start blend)
  bool dry_run_ = false;             ///< a plan's dry run (no search, stops when raised)
  double dry_work_ = 0.0;            ///< the fit search's dry-run work so far [reference steps]
  std::int64_t raised_stages_ = 0;   ///< stages in which LSEI reported that the bounds forbid T = 0
  double row_peak_T_ = 0.0;          ///< [N m] max |T| over the stages since the previous row
  PlanarTargetSensor sensor_;        ///< sensing: the controller's target is the filter's prediction
  /// The target the parametric plan is made from: the prior's mean when sensing, else the true target.
  const TargetMotion& plan_target() const { return sensing_ ? sensor_.prior_target() : sc_.target; }
};

}  // namespace capture
