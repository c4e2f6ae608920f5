// The spatial engine of the capture loop (core/capture_loop.h, docs/loop.md):
// a free-floating URDF robot, RK4 on [q (7 + n); v (6 + n); s], the base
// quaternion renormalised after every step (its sign kept continuous), s the
// arc length of the end-effector path [m]. OPEN_LOOP drives the joints by
// tau(t) = offset + amplitude sin(2 pi f t + phase) at every stage time.
//
// Closed loop, per evaluation of the right-hand side:
//   generalized_jacobian (core/spatial/jacobian.h) -> task command from the
//   shared laws (core/capture_laws.h) -> LSEI bounds (h = control period)
//   -> solve_ik (core/solvers.h) -> inverse_dynamics_free_floating -> tau
//   -> forward_dynamics(tau) -> vdot; the reaction is base_reaction of the
//   integrated vdot, never the solver's prediction.
// Task commands toward the target's grasp frame g = target.grasp(t)
// (core/spatial/target.h):
//   point rows (POSITION: 3, POSITION_XY: x, y; POSE: the first 3)
//     xdd = a_g - kp (x_ee - p_g) - kd (v_ee - v_g),
//   a_g the grasp point's (centripetal) acceleration, 0 for a target that does
//   not tumble (whose calls are the constant-velocity laws, bit for bit);
//   capture.start_blend tracks r = x0 + sigma (p_g(t) - x0) for t < Tb
//   (core/capture_laws.h); capture.max_ee_acceleration scales the point rows;
//   POSE rotation rows
//     alpha = -kp_rot e_R - kd_rot (omega_ee - omega_g),  e_R = orientation_error(q_ee, q_g(t)).
// PARAMETRIC, POSITION_XY: the planar half circle (core/planners.h) on the xy
// projections, the base angle its yaw, the workspace of core/spatial/reach.h
// (a robot that is not a planar chain about z fails at construction);
// POSITION or POSE: the 3D plan (core/spatial/plan3d.h). Before t_capture the
// rows track the plan with path_kp, path_kd,
//   xdd = a_ref + path_kp (x_ref - x) + path_kd (v_ref - v),
//   alpha = alpha_ref - path_kp e_R(q_ee, q_ref) - path_kd (omega_ee - omega_ref),
// then the free-shape rows (no |xdd| bound). A tumbling target with PARAMETRIC
// fails at construction naming capture.method.
// Errors for capture and hold are the point's against the grasp point on the
// true state (x, y only for POSITION_XY); POSE adds |e_R| and |omega_ee -
// omega_g|. Attitude recovery (FREE_SHAPE, reaction axes XYZ): solve_ik gets
// T_des of core/uncertainty/recovery3d.h. Torque limits clamp in open loop too.
// The grasp (capture.grasp_model, core/spatial/grasp.h): at the capture state RIGID welds the
// end-effector to the target by an impulse (v_ jumps, the target's inertia joins the end-effector
// body in the plant and the controller's model), COMPLIANT engages a spring-damper (the target a free
// body integrated stage by stage beside the robot); either way stage 1 is evaluated again at the new
// state, the task rows become a_ee_rel = -k_d v_ee_rel, the constraint or spring wrench is checked
// against the grasp limits at every step, and the run goes on to sim.duration. COMPLIANT: the
// controller's model sees the spring-damper's wrench W on the end-effector link as a measured wrist
// wrench (H vdot + c = [0; tau] + J^T W: generalized_jacobian's base bias and inverse dynamics), the
// stage's own when control is continuous, the control instant's when digital.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "core/capture_loop.h"
#include "core/capture_monitor.h"
#include "core/planar/simulator.h"
#include "core/planners.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/scenario.h"
#include "core/uncertainty/actuators.h"
#include "core/uncertainty/sensor.h"

namespace capture::spatial {

/// One row of the spatial trajectory.csv (column contract: docs/spatial.md).
/// World frame throughout.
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
  // POSE runs: the columns appended at the end of the row. Quaternions
  // (w, x, y, z), unit, sign continuous from row to row; world frame.
  Eigen::Vector4d ee_quat{1.0, 0.0, 0.0, 0.0};     ///< end-effector frame -> world
  Vector3d ee_omega = Vector3d::Zero();            ///< [rad/s]
  Eigen::Vector4d target_quat{1.0, 0.0, 0.0, 0.0}; ///< grasp frame -> world
  Vector3d target_omega = Vector3d::Zero();        ///< [rad/s]
  double err_rot = 0.0, err_wrot = 0.0;            ///< [rad] |e_R|, [rad/s] |w_ee - w_grasp| (true state)
  // capture.grasp_model set: the columns appended after those (world frame).
  Vector3d grasp_force = Vector3d::Zero();         ///< [N] the link's constraint force on the target (0 unless welded)
  Vector3d grasp_torque = Vector3d::Zero();        ///< [N m] its moment about the grasp point
  Vector3d body_position = Vector3d::Zero();       ///< [m] the target's centre of mass
  Eigen::Vector4d body_quat{1.0, 0.0, 0.0, 0.0};   ///< target body -> world (w, x, y, z), sign continuous
  Vector3d body_velocity = Vector3d::Zero();       ///< [m/s] of its centre of mass
  Vector3d body_omega = Vector3d::Zero();          ///< [rad/s]
  // attitude_control set: the columns appended last.
  VecW wheel_speed;                                ///< [rad/s] each wheel's speed relative to the base
  VecW wheel_torque;                               ///< [N m] each wheel's motor torque (on the wheel)
  VecW wheel_accel;                                ///< [rad/s^2] d/dt of wheel_speed (not a column)
};

class SpatialSink {
 public:
  virtual ~SpatialSink() = default;
  virtual void on_sample(const SpatialSample&) {}
  virtual void on_event(const Event&) {}
  /// Before each step at simulated time t [s]; false cancels.
  virtual bool on_step(double /*t*/) { return true; }
};

/// A spatial run's figures: the shared ones (core/summary.h) and the closed loop's solver and POSE errors.
struct SpatialSummary : RunFigures<VecV> {
  std::string solver;                           ///< "LS", "LSE", "LSEI", "WEIGHTED"; "" for OPEN_LOOP
  // POSE runs; 0 otherwise.
  double capture_orientation_error = 0.0;       ///< [rad] |e_R| at capture
  double capture_angular_velocity_error = 0.0;  ///< [rad/s] |w_ee - w_grasp| at capture
  double hold_max_orientation_error = 0.0;      ///< [rad] from capture to the run's end
  double hold_max_angular_velocity_error = 0.0; ///< [rad/s]
  JointLimitPeaks limit_peaks;                  ///< each joint's extremes, against model.limits
  GraspFigures grasp;                           ///< capture.grasp_model: the contact's figures
  WheelFigures wheels;                          ///< attitude_control: the wheels' and the controller's figures
};

/// Rotation angle [rad] between two unit quaternions (w, x, y, z): 2 atan2(|vec(a^-1 b)|, |w|).
double rotation_angle(const Eigen::Vector4d& a, const Eigen::Vector4d& b);

class SpatialSimulator : public CaptureLoop<SpatialSimulator, SpatialSummary, SpatialSink> {
 public:
  explicit SpatialSimulator(SpatialScenario scenario);
  const SpatialScenario& scenario() const { return sc_; }
  /// PARAMETRIC, POSITION_XY: the planned half circle (xy, world).
  const HalfCirclePlan& plan() const { return plan_; }
  /// PARAMETRIC, POSITION or POSE: the 3D plan.
  const CapturePlan3& plan3() const { return plan3_; }

 private:
  friend class CaptureLoop<SpatialSimulator, SpatialSummary, SpatialSink>;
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
    Vector3d T_des = Vector3d::Zero();  ///< [N m] attitude recovery target (0: off)
    bool recovery_saturated = false;    ///< |T_des| clipped at solver.recovery.max_torque
    // attitude_control
    VecW wheel_tau;                     ///< [N m] motor torques
    Vector3d wheel_moment = Vector3d::Zero();  ///< [N m] the wheels' moment on the base, world
    int torque_wheel = -1, speed_wheel = -1;   ///< a wheel at its torque / speed limit (wheel_command)
    double torque_asked = 0.0, torque_scale = 1.0;  ///< torque_wheel's |tau| asked [N m], the common scale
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
  /// The row's end-effector columns (position, velocity, ds, dds) at (q_, v_, vk_[0]); only for written rows.
  void fill_sample_end_effector();
  /// Attitude recovery: T_d (core/uncertainty/recovery3d.h) at (q, v) into st.T_des and T_des_.
  void recovery_target(const VecQ& q, const VecV& v, Stage& st);

  // The engine's side of the capture loop (core/capture_loop.h).
  bool stage(int k, double t, double h, bool control);
  bool row_finite() const { return vk_[0].allFinite() && row_.tau.allFinite(); }
  const char* nonfinite_row_reason() const {
    return closed_loop_ ? "the controller produced a non-finite joint acceleration or torque"
                        : "the dynamics produced a non-finite acceleration";
  }
  /// The solver's failure (row_ or stage_ status): crossing bounds name the URDF joint; inside_stage: RK4 stages 2-4.
  void fail_solve(double t, bool inside_stage);
  double row_reaction_torque() const { return row_.reaction.moment.norm(); }
  void recovery_miss(double& miss, double& demand) const {
    miss = (row_.reaction.moment - row_.T_des).norm();
    demand = row_.T_des.norm();
  }
  /// The early "unreachable" rule (core/reach_check.h) with capture.max_ee_acceleration, FREE_SHAPE.
  bool check_after_control(double t);
  void observe(double t);
  bool update_capture(double t);
  void emit(SpatialSink& sink, bool row, bool held);
  void integrate(double dt);
  bool dry_run_done() const { return false; }
  bool end_step();
  /// The joint limits on the row's state (sample_): events; FAIL past the margin fails the run.
  bool check_state(double t);
  const char* nonfinite_state_reason() const { return state_reason_.data(); }
  void finish_state();

  SpatialScenario sc_;
  SpatialWorkspace ws_;
  JointLimitMonitor limit_monitor_;
  std::array<char, 200> state_reason_{};  ///< end_step's reason when it refuses the state
  // The plant's workspace when it differs from the model (plant_differs): forward dynamics, the reaction and
  // the momentum use sc_.plant on it, the controller stays on sc_.model and ws_. Empty without a plant.
  std::optional<SpatialWorkspace> pws_;
  Momentum mom0_plant_;  ///< the plant's initial momentum (drift figures)
  VecV tau_cmd_;         ///< [N m|N] the controller's last command before saturation (the prediction's)
  int n_ = 0;
  VecQ q_, qk_[4], qtmp_;
  VecV v_, vk_[4], vtmp_;
  double s_ = 0.0, sk_[4]{};
  Eigen::Vector4d quat_prev_{1, 0, 0, 0};  ///< the base quaternion before the step (sign continuity)
  Stage row_, stage_;
  Eigen::Vector4d quat0_{1, 0, 0, 0};
  Momentum mom0_;
  SpatialSample sample_;
  bool parametric_ = false;
  EndEffectorFrame eef_;
  EndEffectorState ee_;                        ///< of the last generalized_jacobian call
  IkProblem problem_;
  IkRowVec xdd_;                               ///< k task command
  IkVec qdd_cmd_, lo_, hi_;                    ///< n
  VecV qdd_v_, tau_hold_;                      ///< n
  Vector3d r_ee0_ = Vector3d::Zero();          ///< [m] end-effector at t = 0 (start blend)
  HalfCirclePlan plan_;                        ///< PARAMETRIC, POSITION_XY
  bool parametric3_ = false;                   ///< PARAMETRIC, POSITION or POSE
  CapturePlan3 plan3_;
  IkRowVec T_des_;                             ///< attitude recovery: r = 3 moment rows given to solve_ik
  /// The reach of the early "unreachable" rule: none, the planar annulus (POSITION_XY on a planar chain), or
  /// the 3D shell (POSITION, POSE).
  enum class Reach { kNone, kAnnulus, kShell } reach_ = Reach::kNone;
  VirtualWorkspace vw_;
  ReachShell shell_;
  TargetTrack track_;                          ///< a rigid target's rotation, integrated with the robot's RK4
  SpatialTargetSensor sensor_;                 ///< sensing: the controller's grasp frame is the filter's prediction (stopped at contact, end_step)
  // The grasp (capture.grasp_model, core/spatial/grasp.h).
  /// Weld at the capture state (t, q_, v_): the impulse, the target onto the link, stage 0 again.
  void grasp_weld(double t);
  /// Welded: the constraint wrench at the row (stage 0's accelerations) into sample_, the limits; past them, release.
  void grasp_check(double t);
  /// The target leaves the link with the link's motion at (q_, v_): free again (TargetTrack restarted).
  void grasp_release(double t);
  /// Stage 0 again at (t, q_, v_) after the state or the model changed (the weld, the release).
  void restage(double t);
  /// The target body's state at the step boundary t: welded, from the link at (q_, v_); else the track's.
  RigidBodyState target_body(double t);
  /// After contact: the task rows become a_ee_rel = -k_d v_ee_rel (relative to the base) on J_m qdd + b_rel.
  void post_contact_command(const VecQ& q, const VecV& v, Stage& st);
  /// The body columns and, welded, the grasp frame from the link into sample_ (grasp runs).
  void fill_sample_grasp(double t);
  /// Welded: the grasp frame from the end-effector link at (q_, v_) (acceleration, alpha: 0).
  GraspState link_grasp();
  // COMPLIANT: the target is a free body integrated here, the spring-damper engaged at capture.
  /// Engage at the capture state (t, q_, v_): the rest pose, the stability check, stage 0 again.
  void grasp_engage(double t);
  /// Inside rhs, first: the spring-damper's wrench at the stage's plant state (q, v) and body state into
  /// spring_w_ and w_link_ (on the end-effector link; rhs turns it into gen_spring_, its generalized force on
  /// the plant, only when the plant's forward dynamics runs).
  void spring_measure(const SpatialModel& mp, SpatialWorkspace& wp, const VecQ& q, const VecV& v, Stage& st);
  /// Inside rhs, last: the body's stage rate under spring_measure's wrench (none once released).
  void spring_stage(const VecV& v, Stage& st);
  /// The grasp frame of the free body at the step boundary.
  GraspState body_grasp() const;
  bool spring_ = false, body_free_ = false;
  // attitude_control (core/spatial/wheels.h): the wheels' relative speeds are state, integrated with the robot's.
  /// Inside rhs after every other force: the wheels' torques and their correction of vdot; the wheels' rate.
  bool wheel_stage(const VecQ& q, const VecV& v, const SpatialWorkspace& wp, VecV& vdot, Stage& st);
  /// The row's wheel figures and events (after contact), at every step.
  void wheel_observe(double t);
  /// [J] kinetic energy of robot (rotors locked) and free target at (q_, v_).
  double stack_energy();
  /// [kg m^2/s] world: the wheels' spin momentum relative to the base at (q_, Om_); zero without wheels.
  Vector3d wheels_momentum() const;
  /// DISTRIBUTED after contact: qdd = -s k qd, s from reaction_scale (the arm's predicted reaction within the
  /// wheels' torque); inverse dynamics at the result left in ws_ (as after solve_ik).
  void distributed_command(const VecQ& q, const VecV& v, Stage& st);
  /// REACTIONLESS after contact: at the row, whether the null space or a joint range ran out; then the hand-over.
  void reactionless_check(double t);
  PostCaptureMethod phase_ = PostCaptureMethod::kHold;  ///< after contact: the law now in force
  SolverOptions rl_solver_;                    ///< REACTIONLESS: the scenario's solver as LSE
  SolverOptions ls_solver_;                    ///< HOLD once a reactionless hold ran out: the scenario's solver as LS
  bool hold_ls_ = false;                       ///< HOLD takes the reaction on the base (LS) from now on
  double wheel_torque_cap_ = 0.0;              ///< [N m] DISTRIBUTED: the bound on the arm's predicted |T|
  bool wheels_ = false;                        ///< attitude_control set
  bool driven_ = false;                        ///< this step: the controller drives the motors
  bool att_was_on_ = false;
  int wheel_k_ = 0;                            ///< the RK4 stage wheel_stage writes the rates of
  WheelAssembly wa_;
  WheelWorkspace wws_;
  VecW Om_, Om_cur_, Omk_[4];                  ///< [rad/s] relative speeds: state, stage value, stage rates
  double t_contact_ = 0.0;
  Quaterniond q_ref_ = Quaterniond::Identity();  ///< the base's attitude at contact
  std::array<bool, kMaxWheels> torque_sat_{}, speed_sat_{};  ///< a wheel at that limit at the last row
  int stage_k_ = 0;
  FreeBodyState by_, by_cur_, by_k_[4];
  SpringRest rest_;
  SpringWrench row_spring_;
  SpringWrench spring_w_;                      ///< the wrench on the target at the stage (spring_measure)
  Vector3d spring_point_ = Vector3d::Zero();   ///< [m] p_e at the stage, world
  /// [N m; N] the wrench on the end-effector link at p_e: [-N; -F] (the controller's measured wrist wrench)
  Vector6d w_link_ = Vector6d::Zero();
  VecV gen_spring_;                            ///< nv: J_plant^T w_link_ at the stage (when forward dynamics runs)
  Momentum mom0_stack_;                        ///< robot + free body about the world origin (drift figures)
  bool ee_filled_ = false;                     ///< the weld filled the row's end-effector columns before the impulse
  std::optional<SpatialWorkspace> gws_;        ///< the grasp's own workspace (built only with a grasp model)
  bool welded_ = false, post_contact_ = false, hold_done_ = false, held_frozen_ = false;
  int ee_body_ = 0;
  BodyInertia link_model_, link_plant_;        ///< the end-effector body's inertia before the weld
  Vector3d com_frame_ = Vector3d::Zero();      ///< [m] target centre of mass in the end-effector frame (ee_frame coordinates)
  Vector3d grasp_frame_ = Vector3d::Zero();    ///< [m] the grasp point in the end-effector frame
  Matrix3d R_body_link_ = Matrix3d::Identity();   ///< target body -> end-effector body
  Matrix3d R_grasp_link_ = Matrix3d::Identity();  ///< grasp frame -> end-effector body
  VecV v_rel_, zero_v_;                        ///< nv scratch: [0; qd], and 0
  /// The target the parametric plan is made from: the prior's mean when sensing, else the true target.
  const SpatialTarget& plan_target() const { return sensing_ ? sensor_.plan_target() : sc_.target; }
};

}  // namespace capture::spatial
