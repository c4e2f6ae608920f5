// The spatial run loop (issue 14): RK4 on the state [q (7 + n); v (6 + n); s]
// of a free-floating URDF robot under open-loop joint torques
// tau(t) = offset + amplitude sin(2 pi f t + phase), evaluated at every
// stage time. After every step the base quaternion is renormalised (and its
// sign kept continuous with the previous step). s is the arc length of the
// end-effector path [m].
//
// Closed loop (issue 15, FREE_SHAPE and PARAMETRIC), as the planar loop
// (core/planar/simulator.h), per evaluation of the right-hand side:
//   generalized_jacobian (core/spatial/jacobian.h) -> task command from the
//   shared laws (core/capture_laws.h) -> LSEI bounds (acceleration_bounds,
//   h = control period) -> solve_ik (core/solvers.h) -> qdd_cmd
//   -> inverse_dynamics_free_floating -> tau -> forward_dynamics(tau) -> vdot.
// The reaction is base_reaction of the integrated vdot, never the solver's
// prediction. The controller runs inside every RK4 stage (sim.control_rate
// = 0) or is sampled at the control rate and its torques held.
// Task commands (issue 16: the goal is the target's grasp frame,
// core/spatial/target.h, g = target.grasp(t) in closed form):
//   point rows (POSITION: 3, POSITION_XY: x, y; POSE: the first 3)
//     xdd = a_g - kp (x_ee - p_g) - kd (v_ee - v_g),
//   a_g the grasp point's acceleration (centripetal for a tumbling target; a
//   target that does not tumble has a_g = 0 and keeps issue 15's
//   constant-velocity calls, bit for bit). capture.start_blend: for t < Tb
//   the PD tracks r = x0 + sigma (p_g(t) - x0) with r' = sigma' D + sigma v_g,
//   r'' = sigma'' D + 2 sigma' v_g + sigma a_g, D = p_g(t) - x0 (derivation in
//   core/capture_laws.h). capture.max_ee_acceleration scales the point rows only.
//   POSE rotation rows
//     alpha = alpha_g (= 0) - kp_rot e_R - kd_rot (omega_ee - omega_g),
//   e_R = orientation_error(q_ee, q_g(t)) (core/spatial/jacobian.h), q_g the
//   grasp frame's orientation, gains capture.kp_rot, kd_rot.
// PARAMETRIC, POSITION_XY: the planar half circle (core/planners.h) on the xy
// projections, the base angle its yaw 2 atan2(qz, qw), the workspace from
// core/spatial/reach.h; a robot that is not a planar serial chain about z
// fails at construction. PARAMETRIC, POSITION or POSE: the 3D plan
// (core/spatial/plan3d.h: plan_capture_3d against free_floating_shell); for
// t < t_capture the rows track evaluate(plan, target, t) (x, v, a; POSE: q,
// omega, alpha) with path_kp, path_kd,
//   xdd = a_ref + path_kp (x_ref - x) + path_kd (v_ref - v),
//   alpha = alpha_ref - path_kp e_R(q_ee, q_ref) - path_kd (omega_ee - omega_ref),
// then the free-shape rows above (|xdd| bound off, as the planar loop's
// PARAMETRIC). A tumbling target with PARAMETRIC fails at construction
// naming capture.method.
// Capture, hold band, capture_lost and the events are the planar loop's; the
// position and velocity errors are those of the point against the grasp point
// on the true state (x, y only for POSITION_XY, as the planar engine's); POSE
// also needs |e_R| <= orientation_tolerance and |omega_ee - omega_g| <=
// angular_velocity_tolerance, with their hold bands (CaptureMonitor's POSE
// overload). Attitude recovery (issue 18 item 4, FREE_SHAPE with reaction
// axes XYZ): solve_ik gets T_des = T_d of core/uncertainty/recovery3d.h at
// every control evaluation, with the planar loop's recovery_limited /
// recovery_saturated events. Joint torque limits (issue 18 item 3,
// core/uncertainty/actuators.h) clamp the torque before forward_dynamics, in
// open loop too. Not carried from the planar loop: the LSEI plan-fit search
// (plan_moved), which the scenario layer rejects for URDF robots (PARAMETRIC
// with LSEI: "the plan-fit search is planar only for now"). Allowed for URDF
// robots: capture.max_ee_acceleration, whose bound on |xdd| applies as above;
// only the planar engine's early 'unreachable' failure (the bound too low to
// reach the target) is not carried.
//
// Rows follow the planar engine's rules (core/planar/simulator.cpp): a row at every
// output period (sim.output_rate) and the final state; each row is the state
// at t with the accelerations, torques and reaction the dynamics give at that
// state. step() allocates nothing.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/capture_monitor.h"
#include "core/planar/simulator.h"
#include "core/planners.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/scenario.h"
#include "core/uncertainty/actuators.h"
#include "core/uncertainty/sensor.h"

namespace capture::spatial {

/// One row of the spatial trajectory.csv (column contract: README
/// "Spatial robots"). World frame throughout.
struct SpatialSample {
  double t = 0.0;                                  ///< [s]
  Vector3d base_position = Vector3d::Zero();       ///< [m] root frame origin
  Eigen::Vector4d base_quat{1.0, 0.0, 0.0, 0.0};   ///< (w, x, y, z) base -> world
  Vector3d base_velocity = Vector3d::Zero();       ///< [m/s] root frame origin
  Vector3d base_omega = Vector3d::Zero();          ///< [rad/s]
  Vector3d base_acceleration = Vector3d::Zero();   ///< [m/s^2] classical, root frame origin
  Vector3d base_alpha = Vector3d::Zero();          ///< [rad/s^2]
  VecV q, dq, ddq, tau;                            ///< n each: [rad|m], [/s], [/s^2], [N m|N]
  Vector3d ee_position = Vector3d::Zero();         ///< [m]
  Vector3d ee_velocity = Vector3d::Zero();         ///< [m/s]
  Vector3d ee_acceleration = Vector3d::Zero();     ///< [m/s^2] classical (not a column; gives dds)
  Vector3d target_position = Vector3d::Zero();     ///< [m] 0 for OPEN_LOOP
  Vector3d target_velocity = Vector3d::Zero();     ///< [m/s] 0 for OPEN_LOOP
  Vector3d reaction_force = Vector3d::Zero();      ///< [N] on the base from the arm
  Vector3d reaction_moment = Vector3d::Zero();     ///< [N m] about the base's centre of mass
  double s = 0.0, ds = 0.0, dds = 0.0;             ///< [m], [m/s], [m/s^2] (dds: d|v_ee|/dt; |a_ee| at rest)
  double err_pos = 0.0, err_vel = 0.0;             ///< [m], [m/s] 0 for OPEN_LOOP
  // POSE runs (issue 16): the columns appended at the end of the row. Quaternions
  // (w, x, y, z), unit, sign continuous from row to row; world frame.
  Eigen::Vector4d ee_quat{1.0, 0.0, 0.0, 0.0};     ///< end-effector frame -> world
  Vector3d ee_omega = Vector3d::Zero();            ///< [rad/s]
  Eigen::Vector4d target_quat{1.0, 0.0, 0.0, 0.0}; ///< grasp frame -> world
  Vector3d target_omega = Vector3d::Zero();        ///< [rad/s]
  double err_rot = 0.0, err_wrot = 0.0;            ///< [rad] |e_R|, [rad/s] |w_ee - w_grasp| (true state)
};

class SpatialSink {
 public:
  virtual ~SpatialSink() = default;
  virtual void on_sample(const SpatialSample&) {}
  virtual void on_event(const Event&) {}
  /// Before each step at simulated time t [s]; false cancels.
  virtual bool on_step(double /*t*/) { return true; }
};

struct SpatialSummary {
  Outcome outcome = Outcome::kRunning;
  std::array<char, 200> failure{};
  double max_abs_reaction_torque = 0.0;  ///< [N m] max |T| over every integrator stage
  double rms_reaction_torque = 0.0;      ///< [N m] RMS of |T| over every integrator stage
  double max_abs_reaction_force = 0.0;   ///< [N] max |F| over every integrator stage
  double base_attitude_drift = 0.0;      ///< [rad] max rotation angle from the initial base orientation
  double final_attitude_error = 0.0;     ///< [rad] that angle at the final state
  double final_base_rate = 0.0;          ///< [rad/s] |omega_base| at the final state
  VecV max_abs_dq, max_abs_ddq;          ///< per joint
  double ee_path_length = 0.0;           ///< [m]
  double linear_momentum_drift = 0.0;    ///< [kg m/s] max |p - p0| over the steps
  double angular_momentum_drift = 0.0;   ///< [kg m^2/s] max |L - L0|, L about the system centre of mass (conserved as about any fixed point, without the p x P lever that round-off meets far from the origin)
  double joint_travel = 0.0;             ///< [rad|m] sum_i integral |qd_i| dt (trapezoid)
  std::int64_t steps = 0;
  std::int64_t stages = 0;
  double final_time = 0.0;               ///< [s]
  std::vector<Event> events;             ///< reserved up front (kMaxEvents)
  std::int64_t events_dropped = 0;
  // Closed-loop runs (issue 15), as the planar Summary (core/summary.h); 0 / false for OPEN_LOOP.
  std::string solver;                     ///< "LS", "LSE", "LSEI", "WEIGHTED"; "" for OPEN_LOOP
  bool captured = false;
  double capture_time = 0.0;              ///< [s]
  double capture_position_error = 0.0;    ///< [m] |e| at capture
  double capture_velocity_error = 0.0;    ///< [m/s] |e_dot| at capture
  bool held = false;                      ///< captured and the whole hold stayed within the band
  double capture_lost_time = 0.0;         ///< [s] > 0 iff the capture was lost
  double hold_max_position_error = 0.0;   ///< [m] max |e| from capture to the run's end
  double hold_max_velocity_error = 0.0;   ///< [m/s]
  double min_task_sigma = kInf;           ///< [m] smallest singular value of the row-scaled J* met
  double min_reaction_sigma = kInf;       ///< smallest structural sigma of R P met, relative to |R|
  double capture_lost_position_error = 0.0;  ///< [m] |e| when the capture was lost
  double capture_lost_velocity_error = 0.0;  ///< [m/s] |e_dot| then
  // POSE runs (issue 16); 0 otherwise.
  double capture_orientation_error = 0.0;       ///< [rad] |e_R| at capture
  double capture_angular_velocity_error = 0.0;  ///< [rad/s] |w_ee - w_grasp| at capture
  double hold_max_orientation_error = 0.0;      ///< [rad] from capture to the run's end
  double hold_max_angular_velocity_error = 0.0; ///< [rad/s]
  // Issue 18.
  double max_recovery_torque = 0.0;             ///< [N m] max |T_d| at the control instants (0: recovery off)
  UncertaintyFigures uncertainty;               ///< plant, sensing, actuators
};

/// Rotation angle [rad] between two unit quaternions (w, x, y, z): 2 atan2(|vec(a^-1 b)|, |w|).
double rotation_angle(const Eigen::Vector4d& a, const Eigen::Vector4d& b);

class SpatialSimulator {
 public:
  explicit SpatialSimulator(SpatialScenario scenario);
  /// One step (or the end of the run); false once ended. Allocates nothing.
  bool step(SpatialSink& sink);
  const SpatialSummary& run(SpatialSink& sink);
  const SpatialSummary& summary() const { return summary_; }
  const SpatialScenario& scenario() const { return sc_; }
  /// PARAMETRIC, POSITION_XY: the planned half circle (xy, world).
  const HalfCirclePlan& plan() const { return plan_; }
  /// PARAMETRIC, POSITION or POSE: the 3D plan.
  const CapturePlan3& plan3() const { return plan3_; }
  bool finished() const { return summary_.outcome != Outcome::kRunning; }
  double time() const { return static_cast<double>(step_) * sc_.sim.dt; }

 private:
  /// What one right-hand-side evaluation leaves (stage 1's is the row's).
  struct Stage {
    VecV tau;                               ///< n [N m|N] applied
    Wrench reaction;                        ///< from the integrated vdot
    Vector3d ee_position = Vector3d::Zero();  ///< [m] at the stage's (q, v)
    Vector3d ee_velocity = Vector3d::Zero();  ///< [m/s]
    Quaterniond ee_orientation = Quaterniond::Identity();  ///< POSE: end-effector frame -> world at (q, v)
    Vector3d ee_omega = Vector3d::Zero();     ///< [rad/s] POSE: its angular velocity, world
    SolverReport report;
    SolveStatus status = SolveStatus::kOk;
    bool ee_limited = false;  ///< |xdd| of the point rows scaled to capture.max_ee_acceleration
    double xdd_asked = 0.0;   ///< [m/s^2] |xdd| of the point rows before the bound
    Vector3d T_des = Vector3d::Zero();  ///< [N m] issue 18 item 4: attitude recovery target (0: off)
    bool recovery_saturated = false;    ///< |T_des| clipped at solver.recovery.max_torque
  };
  void init_closed_loop();
  /// PARAMETRIC with task POSITION or POSE: the 3D plan (fails the run when it cannot be planned).
  void init_parametric_3d();
  /// Derivatives at (t, q, v): qdot, vdot, sdot = |v_ee|; tau, reaction and end effector into st; reaction
  /// figures accumulated. control: run the controller (closed loop), else hold its last torques. False when
  /// the solver failed (st.status).
  bool rhs(double t, const VecQ& q, const VecV& v, VecQ& qdot, VecV& vdot, double& sdot, Stage& st, bool control);
  /// The task command xdd_ (k rows) at t from ee_ (the generalized_jacobian state); the bound into st.
  void controller(double t, Stage& st);
  /// The row's columns except the end effector's, from stage 1 (rhs at (t, q_, v_)), at every step.
  void fill_sample(double t);
  void record_event(EventKind kind, double t, double value, const char* detail);
  void flush_events(SpatialSink& sink);
  void finish(Outcome o, double t);
  void fail(double t, const char* reason);
  /// The solver's failure (st.status) at the step starting at t: crossing bounds name the URDF joint;
  /// inside_stage: in RK4 stages 2-4.
  void fail_solve(double t, const Stage& st, bool inside_stage);
  /// The row's end-effector columns (position, velocity, ds, dds) at (q_, v_, vk_[0]); only for written rows.
  void fill_sample_end_effector();
  void update_flags(double t, const SolverReport& r);
  /// Capture, the hold band and the hold's end at the row's state; true when the hold time has elapsed.
  bool update_capture(double t);
  /// Issue 18 item 4: T_d (core/uncertainty/recovery3d.h) at (q, v) into st.T_des and T_des_.
  void recovery_target(const VecQ& q, const VecV& v, Stage& st);
  /// Issue 18 item 4: the planar engine's recovery_limited / recovery_saturated events at a control instant.
  void update_recovery(double t);

  SpatialScenario sc_;
  SpatialWorkspace ws_;
  // Issue 18 (plant_differs): the plant's workspace; forward dynamics, the reaction and the momentum use
  // sc_.plant on it, the controller stays on sc_.model and ws_. Empty without a plant.
  std::optional<SpatialWorkspace> pws_;
  Momentum mom0_plant_;  ///< the plant's initial momentum (drift figures)
  VecV tau_cmd_;         ///< [N m|N] the controller's last command before saturation (the prediction's)
  int n_ = 0;
  std::int64_t step_ = 0, total_steps_ = 0, out_stride_ = 1;
  VecQ q_, qk_[4], qtmp_;
  VecV v_, vk_[4], vtmp_;
  double s_ = 0.0, sk_[4]{};
  Stage row_, stage_;
  Eigen::Vector4d quat0_{1, 0, 0, 0};
  Momentum mom0_;
  double sum_T2_ = 0.0, abs_qd_sum_prev_ = 0.0;
  std::size_t events_sent_ = 0;
  SpatialSample sample_;
  SpatialSummary summary_;
  // Closed loop (issue 15).
  bool closed_loop_ = false, parametric_ = false;
  std::int64_t ctrl_stride_ = 0;
  double h_ctrl_ = 0.0;                        ///< [s] control period (dt when continuous)
  EndEffectorFrame eef_;
  EndEffectorState ee_;                        ///< of the last generalized_jacobian call
  IkProblem problem_;
  IkRowVec xdd_;                               ///< k task command
  IkVec qdd_cmd_, lo_, hi_;                    ///< n
  VecV qdd_v_, tau_hold_;                      ///< n
  SolverReport flags_;                         ///< the last control instant's report (event edges)
  Vector3d r_ee0_ = Vector3d::Zero();          ///< [m] end-effector at t = 0 (start blend)
  HalfCirclePlan plan_;                        ///< PARAMETRIC, POSITION_XY
  bool parametric3_ = false;                   ///< PARAMETRIC, POSITION or POSE
  CapturePlan3 plan3_;
  bool ee_limited_ = false;
  CaptureMonitor capture_;  ///< capture, hold band and hold time (shared with the planar loop)
  // Issue 18.
  TorqueSaturation sat_;                       ///< item 3: joint torque limits (off unless actuators is present)
  bool recovery_ = false;                      ///< item 4: attitude recovery on (closed loop)
  IkRowVec T_des_;                             ///< item 4: r = 3 moment rows given to solve_ik
  bool recovery_limited_ = false, recovery_saturated_ = false;  ///< event edges
  // Item 2 (core/uncertainty/sensor.h): the controller's grasp frame is the filter's prediction.
  bool sensing_ = false;                       ///< sensing.enabled (closed loop)
  SpatialTargetSensor sensor_;
  /// The target the parametric plan is made from: the prior's mean when sensing, else the true target.
  const SpatialTarget& plan_target() const { return sensing_ ? sensor_.plan_target() : sc_.target; }
};

}  // namespace capture::spatial
