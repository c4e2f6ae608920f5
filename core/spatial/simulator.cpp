// Spatial run loop, open loop and closed loop: see simulator.h.
#include "core/spatial/simulator.h"

#include <cmath>
#include <cstdio>

#include "core/capture_laws.h"
#include "core/reach_check.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/reach.h"
#include "core/uncertainty/recovery3d.h"

namespace capture::spatial {
namespace {

constexpr double kTwoPi = 6.283185307179586;
/// [-] PARAMETRIC: |qx|, |qy| of the initial base quaternion above this is not a rotation about z.
constexpr double kPlanarBaseTolerance = 1e-9;

/// a and b hold the same numbers, bit for bit (a NaN never matches).
bool same_torques(const VecV& a, const VecV& b) { return a.size() == b.size() && (a.array() == b.array()).all(); }

Quaterniond as_quat(const Eigen::Vector4d& q) { return Quaterniond(q[0], q[1], q[2], q[3]); }

/// (w, x, y, z) of q, its sign flipped when that makes the dot with prev negative (q and -q: one rotation).
Eigen::Vector4d continuous_wxyz(const Quaterniond& q, const Eigen::Vector4d& prev) {
  Eigen::Vector4d c(q.w(), q.x(), q.y(), q.z());
  if (c.dot(prev) < 0.0) c = -c;
  return c;
}

}  // namespace

double JointTorqueProfile::at(double t) const { return offset + amplitude * std::sin(kTwoPi * frequency * t + phase); }

double rotation_angle(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Quaterniond d = as_quat(a).conjugate() * as_quat(b);
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

SpatialSimulator::SpatialSimulator(SpatialScenario scenario) : sc_(std::move(scenario)), ws_(sc_.model) {
  const SpatialModel& m = sc_.model;
  n_ = m.n;
  init_loop(sc_.sim, n_, sc_.method != SpatialMethod::kOpenLoop);
  q_ = sc_.q0;
  v_ = sc_.v0;
  for (auto& x : qk_) x.setZero(m.nq());
  for (auto& x : vk_) x.setZero(m.nv());
  qtmp_.setZero(m.nq());
  vtmp_.setZero(m.nv());
  for (Stage* s : {&row_, &stage_}) s->tau.setZero(n_);
  for (VecV* x : {&sample_.q, &sample_.dq, &sample_.ddq, &sample_.tau}) x->setZero(n_);
  quat0_ = q_.segment<4>(3);
  mom0_ = momentum_about_com(m, q_, v_, ws_);  // L about the system CoM: no p_b x P lever far from the origin
  if (sc_.actuators.enabled)  // the URDF joint names (joint_names[0] is unused)
    sat_.init(sc_.actuators, std::vector<std::string>(m.joint_names.begin() + 1, m.joint_names.begin() + 1 + n_));
  mom0_plant_ = mom0_;
  summary_.uncertainty.plant_differs = sc_.plant_differs;
  if (sc_.plant_differs) {  // the plant's own workspace and initial momentum
    pws_.emplace(sc_.plant);
    tau_cmd_.setZero(n_);
    mom0_plant_ = momentum_about_com(sc_.plant, q_, v_, *pws_);
  }
  wheels_ = sc_.attitude.enabled;
  rl_solver_ = sc_.solver;
  rl_solver_.kind = SolverKind::kLSE;
  ls_solver_ = sc_.solver;
  ls_solver_.kind = SolverKind::kLS;
  if (wheels_) {  // the wheels' relative speeds join the state; their momentum the conserved total
    wa_.init(sc_.attitude.wheels);
    wws_.init(m.nv());
    Om_.setZero(wa_.nw);
    for (int i = 0; i < wa_.nw; ++i) Om_[i] = sc_.attitude.wheels[i].initial_speed;
    Om_cur_ = Om_;
    for (auto& x : Omk_) x.setZero(wa_.nw);
    for (Stage* s : {&row_, &stage_}) s->wheel_tau.setZero(wa_.nw);
    sample_.wheel_speed = Om_;
    sample_.wheel_torque.setZero(wa_.nw);
    sample_.wheel_accel.setZero(wa_.nw);
    mom0_plant_.angular += wa_.momentum(as_quat(quat0_).normalized().toRotationMatrix(), Om_);
    summary_.wheels.wheel_momentum_capacity = wa_.J.cwiseProduct(wa_.max_speed).maxCoeff();
    summary_.wheels.wheel_torque_capacity = wa_.max_torque.maxCoeff();
    wheel_torque_cap_ = wa_.max_torque.minCoeff();  // orthogonal wheels: each axis's authority
  }
  limit_monitor_.init(sc_.model, sc_.limit_policy, sc_.method != SpatialMethod::kOpenLoop, summary_.limit_peaks);
  if (sc_.method != SpatialMethod::kOpenLoop) init_closed_loop();
}

void SpatialSimulator::init_closed_loop() {
  const SpatialModel& m = sc_.model;
  const double dt = sc_.sim.dt;
  parametric_ = sc_.method == SpatialMethod::kParametric;
  summary_.solver = to_string(sc_.solver.kind);
  track_reaction_sigma_ = sc_.solver.kind != SolverKind::kLS;
  capture_.init(sc_.capture, dt);
  sensing_ = sc_.sensing.enabled;
  // A rigid target's rotation is integrated beside the robot's state; the sensor reads its truth a latency back.
  track_.init(sc_.target, dt, sensing_ ? sc_.sensing.latency : 0.0);
  if (sensing_) sensor_.init(sc_.sensing, sc_.target, dt, &track_);
  if (sc_.grasp.model != GraspModel::kNone) {  // the scenario layer refuses these first, naming the fields
    const char* g = to_string(sc_.grasp.model);
    char why[200];
    if (!sc_.target.rigid) {
      std::snprintf(why, sizeof why, "capture.grasp_model %s needs target.inertial (the target's mass properties)", g);
      fail(0.0, why);
      return;
    }
    gws_.emplace(sc_.plant_differs ? sc_.plant : m);
    ee_body_ = m.frames[sc_.ee_frame].body;
    v_rel_.setZero(m.nv());
    zero_v_.setZero(m.nv());
    gen_spring_.setZero(m.nv());
  }
  eef_.frame = sc_.ee_frame;
  eef_.offset = sc_.ee_offset;
  eef_.rotation = sc_.ee_rotation;
  const int k = task_rows(sc_.task), r = reaction_rows(sc_.reaction_axes);
  xdd_.setZero(k);
  for (IkVec* x : {&qdd_cmd_, &lo_, &hi_}) x->setZero(n_);
  // Without LSEI the bounds are never read; infinite ones keep a stray read harmless.
  lo_.setConstant(-kInf);
  hi_.setConstant(kInf);
  qdd_v_.setZero(n_);
  tau_hold_.setZero(n_);
  recovery_ = sc_.solver.recovery.enabled;  // the scenario layer needs reaction_axes XYZ
  if (recovery_) T_des_.setZero(r);
  if (recovery_ && r != 3) {  // the scenario layer refuses it first, naming solver.reaction_axes
    fail(0.0, "solver.attitude_recovery needs solver.reaction_axes XYZ (T_d has three moment components)");
    return;
  }
  // The end-effector at t = 0 (start blend, POSE goal, the plan's start); ws_.H, c at (q0, v0) too.
  generalized_jacobian(m, q_, v_, eef_, sc_.task, sc_.reaction_axes, sc_.solver.length_scale, ws_, problem_, ee_);
  r_ee0_ = ee_.position;

  char buf[200];
  if (n_ < min_joints(sc_.solver.kind, k, r)) {
    std::snprintf(buf, sizeof buf, "solver %s needs at least %d joints for the %s task and %s reaction; the model has %d",
                  to_string(sc_.solver.kind), min_joints(sc_.solver.kind, k, r), to_string(sc_.task),
                  to_string(sc_.reaction_axes), n_);
    fail(0.0, buf);
    return;
  }
  if (sc_.solver.kind == SolverKind::kLSEI && static_cast<int>(sc_.limits.size()) != n_) {
    std::snprintf(buf, sizeof buf, "LSEI needs limits for every moving joint: %d given, the model has %d",
                  static_cast<int>(sc_.limits.size()), n_);
    fail(0.0, buf);
    return;
  }
  if (sc_.solver.kind == SolverKind::kWeighted) {
    const int rows = (sc_.solver.torque_weight != 0.0 ? r : 0) + (sc_.solver.force_weight != 0.0 ? 3 : 0);
    if (n_ - k < rows) {
      std::snprintf(buf, sizeof buf,
                    "%d redundant DOF against %d weighted reaction components: the reaction is minimised, not zeroed",
                    n_ - k, rows);
      record_event(EventKind::kRedundancyDeficit, 0.0, n_ - k, buf);
    }
  }
  if (!parametric_) {
    if (sc_.capture.max_ee_acceleration > 0.0) {  // the reach of the "unreachable" rule (none: the rule is off)
      std::array<char, 200> why{};
      if (sc_.task == TaskKind::kPositionXY)
        reach_ = planar_virtual_workspace(m, eef_, vw_, why) ? Reach::kAnnulus : Reach::kNone;
      else
        reach_ = free_floating_shell(m, eef_, shell_, why) ? Reach::kShell : Reach::kNone;
    }
    return;
  }

  if (sc_.target.tumbling()) {  // the scenario layer refuses it first, naming capture.method
    std::snprintf(buf, sizeof buf,
                  "capture.method PARAMETRIC needs a target that does not tumble (its plan assumes a straight-line "
                  "target without rotation); target.angular_velocity has |omega| = %.4g rad/s: use FREE_SHAPE",
                  sc_.target.omega_world.norm());
    fail(0.0, buf);
    return;
  }
  if (sc_.task != TaskKind::kPositionXY) {
    init_parametric_3d();
    return;
  }
  // PARAMETRIC, POSITION_XY: the planar half circle on the xy projections.
  VirtualWorkspace vw;
  std::array<char, 200> why{};
  if (!planar_virtual_workspace(m, eef_, vw, why)) {
    fail(0.0, why.data());
    return;
  }
  const Eigen::Vector4d& qb = quat0_;  // (w, x, y, z)
  if (std::abs(qb[1]) > kPlanarBaseTolerance || std::abs(qb[2]) > kPlanarBaseTolerance) {
    fail(0.0, "PARAMETRIC needs a planar serial chain (all joint axes along z): the base's initial orientation is "
              "not a rotation about the world z axis");
    return;
  }
  const Vector3d vT = plan_target().velocity_world;
  TargetMotion target;
  target.position0_world = plan_target().position0_world.head<2>();
  target.speed = vT.head<2>().norm();
  target.heading = std::atan2(vT.y(), vT.x());
  const Vector3d com = system_com(m, q_, ws_);
  BaseAnglePrediction base;  // T_z = 0 keeps the base's rate about z
  base.theta0 = 2.0 * std::atan2(qb[3], qb[0]);
  base.omega0 = v_[5];
  const PlanOutcome po = plan_capture_arc(target, r_ee0_.head<2>(), 0.0, vw, com.head<2>(),
                                          mom0_.linear.head<2>() / m.total_mass(), base, 0.0, plan_);
  if (po.error != PlanError::kNone) {
    fail(0.0, po.reason.data());
    return;
  }
  record_event(EventKind::kPlanned, 0.0, plan_.t_capture, "half circle planned; value = capture time [s]");
  if (plan_.delay > 0.0) record_event(EventKind::kStartDelayed, 0.0, plan_.delay, "start delayed so that sdot >= 0");
}

void SpatialSimulator::init_parametric_3d() {
  // PARAMETRIC, POSITION or POSE: the half circle in the plane of the target line and the
  // end-effector's start (core/spatial/plan3d.h), checked against the free-floating reach shell.
  const SpatialModel& m = sc_.model;
  parametric3_ = true;
  ReachShell shell;
  std::array<char, 200> why{};
  if (!free_floating_shell(m, eef_, shell, why)) {
    fail(0.0, why.data());
    return;
  }
  const Vector3d com = system_com(m, q_, ws_);
  const PlanOutcome po = plan_capture_3d(plan_target(), r_ee0_, ee_.orientation, sc_.task == TaskKind::kPose, 0.0, shell,
                                         as_quat(quat0_), v_.segment<3>(3), com, mom0_.linear / m.total_mass(), plan3_);
  if (po.error != PlanError::kNone) {
    fail(0.0, po.reason.data());
    return;
  }
  record_event(EventKind::kPlanned, 0.0, plan3_.arc.t_capture, "half circle planned; value = capture time [s]");
  if (plan3_.arc.delay > 0.0)
    record_event(EventKind::kStartDelayed, 0.0, plan3_.arc.delay, "start delayed so that sdot >= 0");
}

void SpatialSimulator::controller(double t, Stage& st) {
  const CaptureOptions& c = sc_.capture;
  const double Tb = c.start_blend;
  // The goal: the grasp frame at t (closed form, core/spatial/target.h). A target that does not tumble moves
  // its grasp point on a straight line (acceleration exactly 0): it keeps the constant-velocity laws,
  // so those runs (the POSITION_XY paper twins among them) are unchanged bit for bit.
  // with sensing, the filter's prediction to t (and its own centripetal acceleration).
  // A rigid target: the grasp frame at this RK4 stage's state of its rotation (TargetTrack).
  const GraspState g = sensing_ ? sensor_.grasp(t) : track_.active() ? track_.stage_grasp(t) : sc_.target.grasp(t);
  const bool ff = sensing_ ? sensor_.tumbling() : sc_.target.tumbling();  // feed the grasp point's (centripetal) acceleration forward
  st.ee_limited = false;
  st.xdd_asked = 0.0;
  if (sc_.task == TaskKind::kPositionXY) {
    const Vector2d x = ee_.position.head<2>(), v = ee_.velocity.head<2>();
    const Vector2d xT = g.position.head<2>(), vT = g.velocity.head<2>(), aT = g.acceleration.head<2>();
    Vector2d xdd;
    if (parametric_ && t < plan_.t_capture) {
      const PathSample ref = evaluate(plan_, t);
      xdd = path_command(c.path_kp, c.path_kd, x, v, ref.x, ref.v, ref.a);
    } else if (Tb > 0.0 && t < Tb) {
      xdd = ff ? start_blend_command<Vector2d>(c.kp, c.kd, t, Tb, r_ee0_.head<2>(), x, v, xT, vT, aT)
               : start_blend_command<Vector2d>(c.kp, c.kd, t, Tb, r_ee0_.head<2>(), x, v, xT, vT);
    } else {
      xdd = ff ? free_shape_command<Vector2d>(c.kp, c.kd, x, v, xT, vT, aT)
               : free_shape_command<Vector2d>(c.kp, c.kd, x, v, xT, vT);
    }
    if (c.max_ee_acceleration > 0.0 && !parametric_) st.ee_limited = limit_norm(xdd, c.max_ee_acceleration, st.xdd_asked);
    xdd_ = xdd;
    return;
  }
  const Vector3d& x = ee_.position;
  const Vector3d& v = ee_.velocity;
  const bool pose = sc_.task == TaskKind::kPose;
  Vector3d xdd;
  if (parametric3_ && t < plan3_.arc.t_capture) {
    // Track the planned reference; rotation rows with the free-shape rows' signs:
    //   alpha = alpha_ref - path_kp e_R(q_ee, q_ref) - path_kd (w_ee - w_ref).
    const PathSample3 ref = evaluate(plan3_, plan_target(), t);
    xdd = path_command(c.path_kp, c.path_kd, x, v, ref.x, ref.v, ref.a);
    xdd_.head<3>() = xdd;
    if (pose)
      xdd_.tail<3>() = free_shape_command<Vector3d>(c.path_kp, c.path_kd, orientation_error(ee_.orientation, ref.q),
                                                    ee_.omega, Vector3d::Zero(), ref.omega, ref.alpha);
    return;
  }
  if (Tb > 0.0 && t < Tb) {
    xdd = ff ? start_blend_command<Vector3d>(c.kp, c.kd, t, Tb, r_ee0_, x, v, g.position, g.velocity, g.acceleration)
             : start_blend_command<Vector3d>(c.kp, c.kd, t, Tb, r_ee0_, x, v, g.position, g.velocity);
  } else {
    xdd = ff ? free_shape_command<Vector3d>(c.kp, c.kd, x, v, g.position, g.velocity, g.acceleration)
             : free_shape_command<Vector3d>(c.kp, c.kd, x, v, g.position, g.velocity);
  }
  if (c.max_ee_acceleration > 0.0 && !parametric3_) st.ee_limited = limit_norm(xdd, c.max_ee_acceleration, st.xdd_asked);
  xdd_.head<3>() = xdd;
  if (pose) {
    // Rotation rows: the free-shape law on the orientation toward the grasp frame (angular acceleration 0):
    //   alpha = -kp_rot e_R - kd_rot (w_ee - w_grasp),  e_R = 2 Log(q_ee q_grasp^-1), world.
    // A rigid target's grasp frame accelerates (alpha = R w_b'): fed forward, as its point's acceleration is.
    const Vector3d e_R = orientation_error(ee_.orientation, g.orientation);
    xdd_.tail<3>() = track_.active() && !sensing_
                         ? free_shape_command<Vector3d>(c.kp_rot, c.kd_rot, e_R, ee_.omega, Vector3d::Zero(), g.omega, g.alpha)
                         : free_shape_command<Vector3d>(c.kp_rot, c.kd_rot, e_R, ee_.omega, Vector3d::Zero(), g.omega);
  }
}

bool SpatialSimulator::rhs(double t, const VecQ& q, const VecV& v, VecQ& qdot, VecV& vdot, double& sdot, Stage& st,
                           bool control) {
  const SpatialModel& m = sc_.model;
  const SpatialModel& mp = pws_ ? sc_.plant : m;  // the plant (kinematics: the same tree as the model's)
  SpatialWorkspace& wp = pws_ ? *pws_ : ws_;
  // COMPLIANT: the spring-damper's wrench at this stage's state; the wrist sensor reads it when the controller runs
  // (every stage when continuous, the control instant's when digital: the torques are then held with it).
  if (spring_) spring_measure(mp, wp, q, v, st);
  const Vector6d* wrist = spring_ ? &w_link_ : nullptr;
  if (!closed_loop_) {
    for (int j = 0; j < n_; ++j) st.tau[j] = sc_.torques[j].at(t);
    if (sat_.enabled()) sat_.apply(st.tau, &st == &row_);
  } else if (control) {
    generalized_jacobian(m, q, v, eef_, sc_.task, sc_.reaction_axes, sc_.solver.length_scale, ws_, problem_, ee_,
                         wrist);
    if (post_contact_ && phase_ == PostCaptureMethod::kDistributed) {
      distributed_command(q, v, st);  // joint space: no task solve
    } else {
      if (post_contact_)
        post_contact_command(q, v, st);
      else
        controller(t, st);
      if (sc_.solver.kind == SolverKind::kLSEI)
        for (int j = 0; j < n_; ++j) acceleration_bounds(sc_.limits[j], q[7 + j], v[6 + j], h_ctrl_, lo_[j], hi_[j]);
      if (recovery_) recovery_target(q, v, st);  // at every control evaluation: the sample when digital
      // REACTIONLESS: the task rows of HOLD with the reaction held at zero (rl_solver_); the measured wrist
      // wrench is already in the reaction's bias (generalized_jacobian) and in inverse dynamics.
      // HOLD after a reactionless hold ran out (or after REACTIONLESS without wheels): LS.
      const bool rl = post_contact_ && phase_ == PostCaptureMethod::kReactionless;
      const SolverOptions& so = rl ? rl_solver_ : post_contact_ && hold_ls_ ? ls_solver_ : sc_.solver;
      st.status = solve_ik(so, problem_, xdd_, lo_, hi_, qdd_cmd_, st.report, recovery_ ? &T_des_ : nullptr);
      if (st.status != SolveStatus::kOk) return false;
      qdd_v_ = qdd_cmd_;
      inverse_dynamics_free_floating(m, q, v, qdd_v_, ws_, wrist ? &ws_.gen_ext : nullptr);
      st.tau = ws_.tau;
    }
    if (sat_.enabled()) sat_.apply(st.tau, &st == &row_);  // the plant's torque limits
    tau_hold_ = st.tau;
  } else {
    st.tau = tau_hold_;
    st.report = flags_;
  }
  if (pws_) {  // what the controller's model predicts for its command (before saturation), then the plant
    if (!closed_loop_)
      for (int j = 0; j < n_; ++j) tau_cmd_[j] = sc_.torques[j].at(t);
    else if (control)
      tau_cmd_ = ws_.tau;  // inverse dynamics' torques (saturation acts on st.tau); held when digital
    // The measured wrench as the controller last saw it (J^T W of its last control evaluation, held when digital).
    forward_dynamics(m, q, v, tau_cmd_, ws_, wrist ? &ws_.gen_ext : nullptr);
    const double T_pred = base_reaction(m, q, v, ws_.vdot).moment.norm();
    double& peak = summary_.uncertainty.predicted_max_abs_reaction_torque;
    if (std::isfinite(T_pred)) peak = std::max(peak, T_pred);
  }
  // The plant is the controller's model and the torques are inverse dynamics'
  // own, unsaturated: inverse dynamics' vdot satisfies H vdot + c = [0; tau]
  // (+ J^T W of the spring-damper, measured at this very state) by
  // construction, so forward dynamics of them would return it again (to
  // round-off, docs/benchmarks.md). Otherwise (a plant that is not the model,
  // saturated or held torques, open loop) the plant's forward dynamics, with
  // the spring-damper's wrench on the end-effector link.
  if (closed_loop_ && control && !pws_ && same_torques(st.tau, ws_.tau)) {
    vdot = ws_.vdot;  // wp = ws_ holds X_world, v_body and H at (q, v) from generalized_jacobian
  } else {
    if (spring_) {  // the spring-damper's wrench on the plant's end-effector link as a generalized force, J_p^T w_link_
      frame_jacobian(mp, wp, sc_.ee_frame, sc_.ee_offset, gws_->jac_frame);  // wp at (q, v) since spring_measure
      gen_spring_.noalias() = gws_->jac_frame.transpose() * w_link_;
    }
    forward_dynamics(mp, q, v, st.tau, wp, spring_ ? &gen_spring_ : nullptr);  // leaves wp.X_world, wp.v_body at (q, v)
    vdot = wp.vdot;
  }
  if (body_free_) spring_stage(v, st);           // COMPLIANT: the body's rate under the spring's wrench
  if (wheels_) wheel_stage(q, v, wp, vdot, st);  // after every other force (a NaN vdot fails the step)
  config_rate(m, q, v, qdot);
  const PointState ee = frame_point(m, wp, sc_.ee_frame, sc_.ee_offset);
  st.ee_position = ee.position;
  st.ee_velocity = ee.velocity;
  if (sc_.task == TaskKind::kPose) {  // the end-effector frame at (q, v), as generalized_jacobian's EndEffectorState
    const Frame& F = m.frames[sc_.ee_frame];
    st.ee_orientation = Quaterniond(wp.X_world[F.body].R * F.X_body.R * sc_.ee_rotation).normalized();
    st.ee_omega = wp.v_body[F.body].head<3>();
  }
  sdot = ee.velocity.norm();
  st.reaction = base_reaction(mp, q, v, vdot);
  // With wheels that is the net moment on the base (rotors included, as if locked): the arm's is the rest.
  if (wheels_) st.reaction.moment -= st.wheel_moment;
  ++summary_.stages;
  if (!st.reaction.moment.allFinite() || !st.reaction.force.allFinite()) return true;  // the step fails on its state
  const double T = st.reaction.moment.norm();
  add_stage_reaction(T, T, st.reaction.force.norm());
  return true;
}

void SpatialSimulator::fill_sample(double t) {
  SpatialSample& s = sample_;
  const VecV& vd = vk_[0];
  s.t = t;
  s.base_position = q_.head<3>();
  s.base_quat = q_.segment<4>(3);
  s.base_velocity = v_.head<3>();
  s.base_omega = v_.segment<3>(3);
  s.base_acceleration = vd.head<3>();
  s.base_alpha = vd.segment<3>(3);
  s.q = q_.tail(n_);
  s.dq = v_.tail(n_);
  s.ddq = vd.tail(n_);
  s.tau = row_.tau;  // stage 1's torques, at the row's state
  s.reaction_force = row_.reaction.force;  // stage 1's reaction, at (q, v, vdot) of the row
  s.reaction_moment = row_.reaction.moment;
  s.s = s_;
  if (closed_loop_) {  // the errors on the true state (stage 1's kinematics at (q, v)) against the grasp frame
    const GraspState g = welded_       ? link_grasp()
                         : body_free_    ? body_grasp()
                         : track_.active() ? track_.grasp_now(t)
                                           : sc_.target.grasp(t);
    s.target_position = g.position;
    s.target_velocity = g.velocity;
    const Vector3d e = row_.ee_position - s.target_position, ed = row_.ee_velocity - s.target_velocity;
    const bool xy = sc_.task == TaskKind::kPositionXY;  // the planar engine's errors are 2-D
    s.err_pos = xy ? e.head<2>().norm() : e.norm();
    s.err_vel = xy ? ed.head<2>().norm() : ed.norm();
    if (sc_.task == TaskKind::kPose) {
      // Sign continuous from step to step (every step fills the sample; the first row takes w >= 0).
      const bool first = step_ == 0;
      s.ee_quat = continuous_wxyz(row_.ee_orientation, first ? Eigen::Vector4d(1, 0, 0, 0) : s.ee_quat);
      s.target_quat = continuous_wxyz(g.orientation, first ? Eigen::Vector4d(1, 0, 0, 0) : s.target_quat);
      s.ee_omega = row_.ee_omega;
      s.target_omega = g.omega;
      s.err_rot = orientation_error(row_.ee_orientation, g.orientation).norm();
      s.err_wrot = (row_.ee_omega - g.omega).norm();
    }
  }
}

void SpatialSimulator::fill_sample_end_effector() {
  SpatialSample& s = sample_;
  // Runs the kinematics at (q_, v_) again and the acceleration pass (its contract); rows only.
  const PointState ee = frame_point_acceleration(sc_.model, q_, v_, vk_[0], ws_, sc_.ee_frame, sc_.ee_offset);
  s.ee_position = ee.position;
  s.ee_velocity = ee.velocity;
  s.ee_acceleration = ee.acceleration;
  s.ds = s.ee_velocity.norm();
  s.dds = s.ds > kDsRest ? s.ee_velocity.dot(s.ee_acceleration) / s.ds : s.ee_acceleration.norm();
}

void SpatialSimulator::finish_state() {
  if (std::isfinite(s_)) summary_.ee_path_length = s_;
  if (q_.allFinite() && v_.allFinite()) {
    summary_.final_attitude_error = rotation_angle(quat0_, q_.segment<4>(3));
    summary_.final_base_rate = v_.segment<3>(3).norm();
  }
  if (wheels_ && post_contact_) summary_.wheels.energy_final = stack_energy();
}

void SpatialSimulator::fail_solve(double t, bool inside_stage) {
  const Stage& st = inside_stage ? stage_ : row_;
  char buf[200];
  if (st.status == SolveStatus::kBoundsInconsistent) {
    const int j = st.report.infeasible_joint;  // 0-based moving joint; its URDF name is joint_names[j + 1]
    const bool named = j >= 0 && j + 1 < static_cast<int>(sc_.model.joint_names.size()) &&
                       !sc_.model.joint_names[j + 1].empty();
    std::snprintf(buf, sizeof buf, "LSEI: the acceleration bounds of joint '%s' cross (qdd_lo > qdd_hi) %s t = %.6g s",
                  named ? sc_.model.joint_names[j + 1].c_str() : "?",
                  inside_stage ? "inside an integrator stage of the step at" : "at", t);
  } else if (inside_stage) {  // the planar engine's reason, word for word (the twin tests compare it)
    std::snprintf(buf, sizeof buf, "LSEI: no joint acceleration within the bounds meets the task inside an integrator stage");
  } else {
    std::snprintf(buf, sizeof buf, "LSEI: no joint acceleration within the bounds meets the task at t = %.6g s", t);
  }
  fail(t, buf);
}

void SpatialSimulator::recovery_target(const VecQ& q, const VecV& v, Stage& st) {
  const Quaterniond qb = as_quat(q.segment<4>(3)).normalized();  // RK4 stages carry an unnormalised quaternion
  const Matrix3d R = qb.toRotationMatrix();
  const Matrix3d I_W = R * sc_.model.inertia[0].I_com * R.transpose();  // the controller's (nominal) base
  const Vector3d omega = v.segment<3>(3);
  const Vector3d dtheta = attitude_error_world(qb, as_quat(quat0_));
  st.T_des = recovery_torque_3d(sc_.solver.recovery, I_W, omega, dtheta, st.recovery_saturated);
  T_des_ = st.T_des;
}

bool SpatialSimulator::update_capture(double t) {
  auto record = recorder();
  const bool was_captured = summary_.captured;
  const bool held =
      sc_.task == TaskKind::kPose
          ? capture_.update(step_, t, sample_.err_pos, sample_.err_vel, sample_.err_rot, sample_.err_wrot, summary_, record)
          : capture_.update(step_, t, sample_.err_pos, sample_.err_vel, summary_, record);
  if (sc_.grasp.model == GraspModel::kNone) return held;
  // A grasp run goes on to sim.duration. held: the grasp not lost until the hold time has elapsed (frozen
  // then); from contact on the grasp, not the hold band, holds the target (the band's peak errors are still
  // recorded: under COMPLIANT, the spring's deflection).
  fill_sample_grasp(t);
  if (!was_captured && summary_.captured) {
    capture_.grasped();
    if (sc_.grasp.model == GraspModel::kRigid)
      grasp_weld(t);
    else
      grasp_engage(t);
  } else if (welded_ || spring_) {
    grasp_check(t);
  }
  if (held && !hold_done_) {
    hold_done_ = true;
    held_frozen_ = summary_.held && !summary_.grasp.lost;
  }
  summary_.held = hold_done_ && held_frozen_;
  // REACTIONLESS, and HOLD with a reactionless solver: the reaction held at zero only while the arm allows.
  const bool rl_hold = phase_ == PostCaptureMethod::kHold && !hold_ls_ &&
                       (sc_.solver.kind == SolverKind::kLSE || sc_.solver.kind == SolverKind::kLSEI);
  if (post_contact_ && (phase_ == PostCaptureMethod::kReactionless || rl_hold)) reactionless_check(t);
  wheel_observe(t);
  return false;
}

// ---------------------------------------------------------------- the grasp

RigidBodyState SpatialSimulator::target_body(double t) {
  RigidBodyState b;
  const TargetInertia& ti = sc_.target.inertial;
  b.mass = ti.mass;
  if (welded_) {  // from the end-effector link at (q_, v_)
    const SpatialModel& m = sc_.model;
    forward_kinematics(m, q_, v_, *gws_);
    const PointState c = frame_point(m, *gws_, sc_.ee_frame, com_frame_);
    const Matrix3d R = gws_->X_world[ee_body_].R * R_body_link_;
    b.com = c.position;
    b.velocity = c.velocity;
    b.orientation = Quaterniond(R).normalized();
    b.omega = gws_->v_body[ee_body_].head<3>();
    b.I_world = R * ti.I_com_body * R.transpose();
    return b;
  }
  if (body_free_) return rigid_body(by_, ti.mass, ti.I_com_body);
  const TargetSpin& y = track_.spin();
  const Quaterniond R = Quaterniond(y.quat_wxyz[0], y.quat_wxyz[1], y.quat_wxyz[2], y.quat_wxyz[3]).normalized();
  const SpatialTarget& T = track_.target();
  b.com = T.line_point(t);
  b.velocity = T.line_velocity();
  b.orientation = R;
  b.omega = R * y.omega_body;
  const Matrix3d Rm = R.toRotationMatrix();
  b.I_world = Rm * ti.I_com_body * Rm.transpose();
  return b;
}

GraspState SpatialSimulator::link_grasp() {
  const SpatialModel& m = sc_.model;
  forward_kinematics(m, q_, v_, *gws_);
  const PointState p = frame_point(m, *gws_, sc_.ee_frame, grasp_frame_);
  GraspState g;
  g.position = p.position;
  g.velocity = p.velocity;
  g.orientation = Quaterniond(gws_->X_world[ee_body_].R * R_grasp_link_).normalized();
  g.omega = gws_->v_body[ee_body_].head<3>();
  return g;
}

void SpatialSimulator::fill_sample_grasp(double t) {
  const RigidBodyState b = target_body(t);
  SpatialSample& s = sample_;
  s.body_position = b.com;
  s.body_velocity = b.velocity;
  s.body_omega = b.omega;
  s.body_quat = continuous_wxyz(b.orientation, step_ == 0 ? Eigen::Vector4d(1, 0, 0, 0) : s.body_quat);
  s.grasp_force.setZero();
  s.grasp_torque.setZero();
}

void SpatialSimulator::restage(double t) {
  const bool control = ctrl_stride_ == 0 || step_ % ctrl_stride_ == 0;
  if (!stage(0, t, 0.0, control)) fail_solve(t, false);
}

GraspState SpatialSimulator::body_grasp() const {
  const SpatialTarget& T = sc_.target;
  const RigidBodyState b = rigid_body(by_, T.inertial.mass, T.inertial.I_com_body);
  GraspState g;
  const Vector3d d = b.orientation * (T.grasp_position_body - T.inertial.com_body);
  g.position = b.com + d;
  g.velocity = b.velocity + b.omega.cross(d);
  g.orientation = (b.orientation * T.grasp_orientation_body).normalized();
  g.omega = b.omega;
  return g;
}

void SpatialSimulator::spring_measure(const SpatialModel& mp, SpatialWorkspace& wp, const VecQ& q, const VecV& v,
                                      Stage& st) {
  const TargetInertia& ti = sc_.target.inertial;
  const RigidBodyState b = rigid_body(by_cur_, ti.mass, ti.I_com_body);
  forward_kinematics(mp, q, v, wp);
  const Frame& Fr = mp.frames[sc_.ee_frame];
  const PointState ee = frame_point(mp, wp, sc_.ee_frame, sc_.ee_offset);
  const Matrix3d R_ee = wp.X_world[Fr.body].R * Fr.X_body.R * sc_.ee_rotation;
  spring_w_ = spring_wrench(sc_.grasp, rest_, b, ee.position, R_ee, ee.velocity, wp.v_body[Fr.body].head<3>());
  spring_point_ = ee.position;
  if (&st == &row_) row_spring_ = spring_w_;
  // The opposite wrench on the end-effector link at p_e, and its generalized force on the plant: J_p^T [-N; -F].
  w_link_.head<3>() = -spring_w_.moment;
  w_link_.tail<3>() = -spring_w_.force;
}

void SpatialSimulator::spring_stage(const VecV& v, Stage& st) {
  const TargetInertia& ti = sc_.target.inertial;
  const RigidBodyState b = rigid_body(by_cur_, ti.mass, ti.I_com_body);
  Vector3d F = Vector3d::Zero(), N = Vector3d::Zero(), p = b.com;
  if (spring_) {  // spring_measure's wrench at this stage (the target gets F at p_e and N)
    F = spring_w_.force;
    N = spring_w_.moment;
    p = spring_point_;
  }
  FreeBodyState& k = by_k_[stage_k_];
  free_body_rate(by_cur_, ti.mass, ti.I_com_body, sc_.target.I_inv_body, F, p, N, k);
  if (spring_) {
    k.actuator_work = st.tau.dot(v.tail(n_));
    k.damper_loss = spring_w_.damper_power;
  }
}

void SpatialSimulator::grasp_engage(double t) {
  const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
  GraspFigures& G = summary_.grasp;
  const TargetInertia& ti = sc_.target.inertial;
  const RigidBodyState b = target_body(t);  // the free target's truth at t
  const GraspState g = track_.grasp_now(t);
  forward_kinematics(mp, q_, v_, *gws_);
  const Frame& Fr = mp.frames[sc_.ee_frame];
  const PointState ee = frame_point(mp, *gws_, sc_.ee_frame, sc_.ee_offset);
  const Matrix3d R_ee = gws_->X_world[Fr.body].R * Fr.X_body.R * sc_.ee_rotation;
  const Matrix3d R_t = b.orientation.toRotationMatrix(), R_g = g.orientation.toRotationMatrix();
  G.relative_velocity = ee.velocity - g.velocity;
  G.relative_omega = gws_->v_body[Fr.body].head<3>() - g.omega;
  G.base_velocity_before = G.base_velocity_after = v_.head<3>();
  G.base_omega_before = G.base_omega_after = v_.segment<3>(3);
  // RK4 on the spring-damper with the effective mass at contact: (G_robot + G_target) at the end-effector point.
  const Matrix6d Gm = robot_inverse_inertia_at(mp, q_, sc_.ee_frame, sc_.ee_offset, *gws_) +
                      body_inverse_inertia_at(b, ee.position);
  const double dt = sc_.sim.dt;
  for (int which : {1, 2}) {
    double w_max = 0.0, d_rate = 0.0;
    spring_rates(sc_.grasp, R_g, Gm, which, w_max, d_rate);
    const bool lin = which == 1;
    char why[200];
    if (w_max * dt > 2.0 || d_rate * dt > 2.0) {
      const bool k = w_max * dt > 2.0;
      std::snprintf(why, sizeof why,
                    "capture.compliance.%s: RK4 cannot integrate it at sim.dt = %.4g s with the effective mass at "
                    "contact (%s dt = %.4g > 2)",
                    k ? (lin ? "stiffness" : "angular_stiffness") : (lin ? "damping" : "angular_damping"), dt,
                    k ? "omega" : "rate", k ? w_max * dt : d_rate * dt);
      fail(t, why);
      return;
    }
  }
  by_ = FreeBodyState{};
  by_.com = b.com;
  by_.velocity = b.velocity;
  by_.quat_wxyz << b.orientation.w(), b.orientation.x(), b.orientation.y(), b.orientation.z();
  by_.omega_body = R_t.transpose() * b.omega;
  rest_.r_body = R_t.transpose() * (ee.position - b.com);
  rest_.R_body = R_t.transpose() * R_g;
  rest_.R_rel0 = R_g.transpose() * R_ee;
  G.made = true;
  G.time = t;
  G.energy0 = kinetic_energy(mp, q_, v_, *gws_) + body_kinetic_energy(b);
  const Momentum r = momentum(mp, q_, v_, *gws_), bm = body_momentum(b);
  mom0_stack_.linear = r.linear + bm.linear;
  mom0_stack_.angular = r.angular + bm.angular;
  mom0_stack_.angular += wheels_momentum();
  spring_ = body_free_ = post_contact_ = true;
  t_contact_ = t;
  phase_ = sc_.post_capture.method;
  q_ref_ = as_quat(q_.segment<4>(3));
  if (wheels_) summary_.wheels.energy_at_contact = stack_energy();
  record_event(EventKind::kGrasped, t, 0.0,
               "COMPLIANT grasp: the spring-damper engaged at rest at the relative pose; value = 0 (no impulse)");
  restage(t);
  if (!finished()) grasp_check(t);
}

void SpatialSimulator::grasp_weld(double t) {
  const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
  GraspFigures& G = summary_.grasp;
  // The row at the capture instant shows the state before the impulse.
  fill_sample_end_effector();
  ee_filled_ = true;
  RigidBodyState body = target_body(t);
  const GraspState g = track_.grasp_now(t);
  G.relative_velocity = sample_.ee_velocity - g.velocity;  // the end-effector point against the grasp point
  G.base_velocity_before = v_.head<3>();
  G.base_omega_before = v_.segment<3>(3);
  gws_->memo.clear();
  const WeldResult w = weld(mp, q_, v_, sc_.ee_frame, sc_.ee_offset, body, *gws_);
  if (!w.ok) {
    fail(t, "capture.grasp_model RIGID: the weld's inverse inertia J H^-1 J^T + G_target is not positive definite");
    return;
  }
  G.made = true;
  G.time = t;
  G.relative_omega = w.relative_twist.head<3>();  // w_ee - w_target
  G.angular_impulse = w.impulse.head<3>();
  G.linear_impulse = w.impulse.tail<3>();
  G.energy_lost = w.energy_before - w.energy_after;
  G.base_velocity_after = v_.head<3>();
  G.base_omega_after = v_.segment<3>(3);
  // The target's pose in the end-effector link (the actual relative pose at contact).
  forward_kinematics(mp, q_, v_, *gws_);
  const Placement& Xb = gws_->X_world[ee_body_];
  const Frame& F = sc_.model.frames[sc_.ee_frame];
  const Matrix3d R_t = body.orientation.toRotationMatrix();
  R_body_link_ = Xb.R.transpose() * R_t;
  R_grasp_link_ = Xb.R.transpose() * g.orientation.toRotationMatrix();
  const Vector3d com_link = Xb.R.transpose() * (body.com - Xb.p);
  com_frame_ = F.X_body.R.transpose() * (com_link - F.X_body.p);
  grasp_frame_ = F.X_body.R.transpose() * (Xb.R.transpose() * (g.position - Xb.p) - F.X_body.p);
  const Matrix3d I_link = R_body_link_ * sc_.target.inertial.I_com_body * R_body_link_.transpose();
  // The target becomes part of the end-effector body: in the plant and in the controller's model.
  link_model_ = sc_.model.inertia[ee_body_];
  attach_to_link(sc_.model.inertia[ee_body_], body.mass, com_link, I_link);
  ws_.memo.clear();
  if (pws_) {
    link_plant_ = sc_.plant.inertia[ee_body_];
    attach_to_link(sc_.plant.inertia[ee_body_], body.mass, com_link, I_link);
    pws_->memo.clear();
  }
  gws_->memo.clear();
  welded_ = post_contact_ = true;
  phase_ = sc_.post_capture.method;
  // The momentum drift figures now follow robot + target (conserved by the impulse to round-off).
  const SpatialModel& mp2 = pws_ ? sc_.plant : sc_.model;
  mom0_plant_ = momentum_about_com(mp2, q_, v_, pws_ ? *pws_ : ws_);
  t_contact_ = t;
  q_ref_ = as_quat(q_.segment<4>(3));
  if (wheels_) {
    mom0_plant_.angular += wheels_momentum();
    summary_.wheels.energy_at_contact = stack_energy();
  }
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "RIGID grasp: end-effector welded to the target, |impulse| %.4g N s, %.4g N m s; value = energy lost [J]",
                G.linear_impulse.norm(), G.angular_impulse.norm());
  record_event(EventKind::kGrasped, t, G.energy_lost, buf);
  restage(t);
  if (!finished()) grasp_check(t);
}

void SpatialSimulator::grasp_check(double t) {
  Vector3d f, n;
  if (spring_) {  // COMPLIANT: the spring-damper's wrench at the row (stage 0), its moment about the rest point
    const RigidBodyState b = rigid_body(by_, sc_.target.inertial.mass, sc_.target.inertial.I_com_body);
    const Vector3d p_rest = b.com + b.orientation * rest_.r_body;
    forward_kinematics(sc_.model, q_, v_, *gws_);
    const Vector3d p_e = frame_point(sc_.model, *gws_, sc_.ee_frame, sc_.ee_offset).position;
    f = row_spring_.force;
    n = row_spring_.moment + (p_e - p_rest).cross(f);
    summary_.grasp.actuator_work = by_.actuator_work;
    summary_.grasp.damper_loss = by_.damper_loss;
    summary_.grasp.energy_lost = by_.damper_loss;
  } else {
    // RIGID: the wrench the link puts on the target at the grasp point, from the row's accelerations (stage 0):
    //   f = m a_com,  n_com = I alpha + omega x I omega,  n_grasp = n_com + (c - p_grasp) x f.
    const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
    const PointState c = frame_point_acceleration(mp, q_, v_, vk_[0], *gws_, sc_.ee_frame, com_frame_);
    const Vector3d alpha = gws_->a_body[ee_body_].head<3>();
    const Vector3d omega = gws_->v_body[ee_body_].head<3>();
    const Matrix3d R = gws_->X_world[ee_body_].R * R_body_link_;
    const Matrix3d I_w = R * sc_.target.inertial.I_com_body * R.transpose();
    const PointState p = frame_point(mp, *gws_, sc_.ee_frame, grasp_frame_);
    f = sc_.target.inertial.mass * c.acceleration;
    n = I_w * alpha + omega.cross(I_w * omega) + (c.position - p.position).cross(f);
  }
  sample_.grasp_force = f;
  sample_.grasp_torque = n;
  GraspFigures& G = summary_.grasp;
  G.peak_force = std::max(G.peak_force, f.norm());
  G.peak_torque = std::max(G.peak_torque, n.norm());
  const bool over_f = f.norm() > sc_.grasp.max_force, over_n = n.norm() > sc_.grasp.max_torque;
  if (!over_f && !over_n) return;
  char buf[200];
  std::snprintf(buf, sizeof buf, "grasp lost: %s %.6g %s over capture.%s %.6g at t = %.6g s; value = |f| [N]",
                over_f ? "|f|" : "|moment|", over_f ? f.norm() : n.norm(), over_f ? "N" : "N m",
                over_f ? "grasp_max_force" : "grasp_max_torque", over_f ? sc_.grasp.max_force : sc_.grasp.max_torque,
                t);
  record_event(EventKind::kGraspLost, t, f.norm(), buf);
  G.lost = true;
  G.lost_time = t;
  grasp_release(t);
}

void SpatialSimulator::grasp_release(double t) {
  capture_.released();  // nothing holds the target any more: the hold band is checked again
  if (spring_) {  // COMPLIANT: the spring lets go; the body goes on free (its state is already its own)
    spring_ = false;
    restage(t);
    return;
  }
  const RigidBodyState b = target_body(t);  // welded: the link's motion at (q_, v_)
  welded_ = false;
  sc_.model.inertia[ee_body_] = link_model_;
  ws_.memo.clear();
  if (pws_) {
    sc_.plant.inertia[ee_body_] = link_plant_;
    pws_->memo.clear();
  }
  gws_->memo.clear();
  // Free again, from its state at t: a rigid target whose centre of mass passes b.com at t at b.velocity.
  SpatialTarget T = sc_.target;
  T.orientation0 = b.orientation;
  T.omega_world = b.omega;
  const Vector3d c_off = b.orientation * T.inertial.com_body;
  T.velocity_world = b.velocity - b.omega.cross(c_off);
  T.position0_world = b.com - t * b.velocity - c_off;
  track_.init(T, sc_.sim.dt, 0.0);
  const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
  mom0_plant_ = momentum_about_com(mp, q_, v_, pws_ ? *pws_ : ws_);  // the robot alone again
  mom0_plant_.angular += wheels_momentum();
  restage(t);
}

void SpatialSimulator::post_contact_command(const VecQ& q, const VecV& v, Stage& st) {
  // The end-effector's twist relative to the base, world axes at the end-effector point: V_rel = J_m qd (the
  // joint columns of ws_.jac_frame, generalized_jacobian's), and its rate in the base frame
  //   a_rel = J_m qdd + b_rel,  b_rel: the point's acceleration with the base held still and qdd = 0.
  // The task rows become J_m qdd + b_rel = -k_d V_rel (rows in the task's order).
  static constexpr int kPositionRows[] = {3, 4, 5};
  static constexpr int kPoseRows[] = {3, 4, 5, 0, 1, 2};
  static constexpr int kPositionXYRows[] = {3, 4};
  const int* rows = sc_.task == TaskKind::kPose ? kPoseRows : sc_.task == TaskKind::kPositionXY ? kPositionXYRows : kPositionRows;
  const SpatialModel& m = sc_.model;
  v_rel_.head<6>().setZero();
  v_rel_.tail(n_) = v.tail(n_);
  const PointState a = frame_point_acceleration(m, q, v_rel_, zero_v_, *gws_, sc_.ee_frame, sc_.ee_offset);
  Vector6d b_rel, V_rel;
  b_rel.head<3>() = gws_->a_body[m.frames[sc_.ee_frame].body].head<3>();
  b_rel.tail<3>() = a.acceleration;
  V_rel.noalias() = ws_.jac_frame.rightCols(n_) * v.tail(n_);
  const double kd = sc_.grasp.post_contact_damping;
  for (int i = 0; i < problem_.k(); ++i) {
    problem_.J.row(i) = ws_.jac_frame.row(rows[i]).tail(n_);
    problem_.b[i] = b_rel[rows[i]];
    xdd_[i] = -kd * V_rel[rows[i]];
  }
  st.ee_limited = false;
  st.xdd_asked = 0.0;
}

bool SpatialSimulator::check_after_control(double t) {
  if (reach_ == Reach::kNone || summary_.captured) return true;
  const SpatialModel& m = sc_.model;
  // A controller decision, so on the estimate when sensing. The reference point moves on a straight line: the
  // grasp point of a target that does not turn, else the body origin with the grasp point at |r_g| from it.
  const SpatialTarget& T = sensing_ ? sensor_.estimate() : sc_.target;
  const double tau = sensing_ ? t - sensor_.estimate_time() : t;
  // (A rigid target's line is its centre of mass's; the sensed estimate is a kinematic target.)
  const bool turning = T.tumbling();
  const Vector3d ref = turning ? T.line_point(tau) : T.grasp(tau).position;
  const Vector3d com = system_com(m, q_, ws_);
  const Vector3d com_velocity = mom0_.linear / m.total_mass();
  const Matrix3d R_base = as_quat(q_.segment<4>(3)).toRotationMatrix();
  const double rho = turning ? T.grasp_radius() : 0.0, horizon = std::max(0.0, sc_.sim.duration - t);
  char why[200];
  bool out = false;
  if (reach_ == Reach::kAnnulus) {  // the xy projections (the task's rows)
    ReachQuery<Vector2d> in{ref.head<2>(), T.line_velocity().head<2>(), rho, com.head<2>(), com_velocity.head<2>(),
                            com.head<2>() + (R_base * Vector3d(vw_.w0_base.x(), vw_.w0_base.y(), 0.0)).head<2>(),
                            row_.ee_position.head<2>()};
    set_reach(in, vw_.r_min, vw_.r_max, vw_.w0_base.norm(), horizon, flags_);
    out = target_unreachable(in, why, sizeof why);
  } else {
    ReachQuery<Vector3d> in{ref, T.line_velocity(), rho, com, com_velocity, com + R_base * shell_.w0_base, row_.ee_position};
    set_reach(in, shell_.r_min, shell_.r_max, shell_.w0_base.norm(), horizon, flags_);
    out = target_unreachable(in, why, sizeof why);
  }
  if (!out) return true;
  fail(t, why);
  return false;
}

bool SpatialSimulator::stage(int k, double t, double h, bool control) {
  if (track_.active()) track_.stage(k, h);
  if (wheels_) {  // the controller's window holds for the whole step (decided at its start)
    if (k == 0) {
      const double since = t - t_contact_;
      driven_ = post_contact_ && phase_ != PostCaptureMethod::kReactionless && since >= sc_.attitude.delay &&
                since < sc_.attitude.off_time;
      Om_cur_ = Om_;
    } else {
      Om_cur_ = Om_ + h * Omk_[k - 1];
    }
    wheel_k_ = k;
  }
  if (body_free_) {
    by_cur_ = k == 0 ? by_ : axpy(by_, h, by_k_[k - 1]);
    stage_k_ = k;
  }
  if (k == 0) return rhs(t, q_, v_, qk_[0], vk_[0], sk_[0], row_, control);
  qtmp_ = q_ + h * qk_[k - 1];
  vtmp_ = v_ + h * vk_[k - 1];
  return rhs(t, qtmp_, vtmp_, qk_[k], vk_[k], sk_[k], stage_, control);
}

void SpatialSimulator::observe(double t) {
  fill_sample(t);
  Momentum mom = pws_ ? momentum_about_com(sc_.plant, q_, v_, *pws_) : momentum_about_com(sc_.model, q_, v_, ws_);
  if (body_free_) {  // COMPLIANT: robot + free body, about the world origin, against its value at engagement
    const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
    const Momentum r = momentum(mp, q_, v_, *gws_);
    const Momentum b = body_momentum(rigid_body(by_, sc_.target.inertial.mass, sc_.target.inertial.I_com_body));
    mom.linear = r.linear + b.linear - mom0_stack_.linear + mom0_plant_.linear;
    mom.angular = r.angular + b.angular - mom0_stack_.angular + mom0_plant_.angular;
  }
  mom.angular += wheels_momentum();
  summary_.linear_momentum_drift = std::max(summary_.linear_momentum_drift, (mom.linear - mom0_plant_.linear).norm());
  summary_.angular_momentum_drift = std::max(summary_.angular_momentum_drift, (mom.angular - mom0_plant_.angular).norm());
  summary_.base_attitude_drift = std::max(summary_.base_attitude_drift, rotation_angle(quat0_, sample_.base_quat));
  summary_.ee_path_length = s_;
}

void SpatialSimulator::emit(SpatialSink& sink, bool row, bool /*held*/) {
  const bool filled = ee_filled_;
  ee_filled_ = false;
  if (!row) return;
  if (!filled) fill_sample_end_effector();
  sink.on_sample(sample_);
}

void SpatialSimulator::integrate(double dt) {
  quat_prev_ = q_.segment<4>(3);
  q_ += (dt / 6.0) * (qk_[0] + 2.0 * qk_[1] + 2.0 * qk_[2] + qk_[3]);
  v_ += (dt / 6.0) * (vk_[0] + 2.0 * vk_[1] + 2.0 * vk_[2] + vk_[3]);
  s_ += (dt / 6.0) * (sk_[0] + 2.0 * sk_[1] + 2.0 * sk_[2] + sk_[3]);
  if (track_.active()) track_.integrate();
  if (wheels_) Om_ += (dt / 6.0) * (Omk_[0] + 2.0 * Omk_[1] + 2.0 * Omk_[2] + Omk_[3]);
  if (body_free_) {
    FreeBodyState sum = by_k_[0];
    for (int k : {1, 2}) sum = axpy(sum, 2.0, by_k_[k]);
    sum = axpy(sum, 1.0, by_k_[3]);
    by_ = axpy(by_, dt / 6.0, sum);
    by_.quat_wxyz.normalize();
  }
}

bool SpatialSimulator::check_state(double t) {
  char why[200];
  if (limit_monitor_.update(t, sample_.q, sample_.dq, sample_.tau, summary_.limit_peaks, recorder(), why, sizeof why))
    return true;
  fail(t, why);
  return false;
}

bool SpatialSimulator::end_step() {
  // After contact (a grasp made at the step just taken) the target is held: the controller damps the end effector
  // relative to the base and reads no estimate, so the sensor and its filter stop (no more measurements, the
  // estimation figures end at the contact; the capture step's figures were recorded before this).
  if (post_contact_) sensing_ = false;
  if (!state_sane(sc_.model, q_, v_, time(), state_reason_.data(), state_reason_.size())) return false;
  const double qn = q_.segment<4>(3).norm();
  if (!(qn > 0.0)) {
    copy_text(state_reason_.data(), state_reason_.size(), "the state became non-finite: the base quaternion is zero");
    return false;
  }
  q_.segment<4>(3) /= qn;
  // Sign continuity in time (q and -q are the same attitude): RK4 moves the
  // quaternion by P(h Omega / 2) quat_prev, P the 4th-order Taylor polynomial
  // of exp, whose scalar part 1 - x^2/2 + x^4/24 (x = |omega| dt / 2) is
  // negative for |omega| dt in about (3.2, 6.2) rad: only a step far too
  // coarse for the spin flips the sign, and this undoes it.
  if (q_.segment<4>(3).dot(quat_prev_) < 0.0) q_.segment<4>(3) = -q_.segment<4>(3);
  return true;
}

// ---------------------------------------------------------------- after contact: REACTIONLESS, DISTRIBUTED

void SpatialSimulator::distributed_command(const VecQ& q, const VecV& v, Stage& st) {
  // Every joint damped relative to the base, qdd = -s k qd, against the load the grasp puts on the end-effector
  // link (COMPLIANT: the spring-damper's wrench W as the wrist sensor reads it, ws_.gen_ext = J^T W from
  // generalized_jacobian; RIGID: the target is in the model). H vdot + c = [0; tau] + J^T W gives the free-
  // floating inverse dynamics, affine in qdd, so the arm's reaction moment on the base is
  // T(s) = T0 + s (T1 - T0): s is the largest in [0, 1] that keeps |T| within the wheels' torque (reaction_scale).
  const SpatialModel& m = sc_.model;
  const double k = sc_.post_capture.joint_damping;
  const VecV* wrist = spring_ ? &ws_.gen_ext : nullptr;
  auto solve = [&](double scale, Vector3d& T) {
    qdd_v_ = -scale * k * v.tail(n_);
    inverse_dynamics_free_floating(m, q, v, qdd_v_, ws_, wrist);
    T = base_reaction(m, q, v, ws_.vdot).moment;
  };
  Vector3d T0, T1;
  solve(0.0, T0);
  solve(1.0, T1);
  const double s = reaction_scale(T0, T1, wheel_torque_cap_);
  if (s < 1.0) solve(s, T1);
  st.tau = ws_.tau;
  qdd_cmd_ = qdd_v_;
  st.status = SolveStatus::kOk;
  st.report = SolverReport{};
  st.ee_limited = false;
  st.xdd_asked = 0.0;
}

void SpatialSimulator::reactionless_check(double t) {
  char why[200];
  why[0] = '\0';
  if (row_.report.reaction_damped || row_.report.acceleration_bounded) {
    std::snprintf(why, sizeof why,
                  "reactionless ended: the reaction null space ran out (sigma(R P) / |R| = %.4g, the step %s); "
                  "value = t - contact [s]",
                  row_.report.reaction_sigma_relative, row_.report.reaction_damped ? "damped" : "bounded");
  } else {
    const double margin = sc_.post_capture.joint_limit_margin;
    for (int j = 0; j < n_ && why[0] == '\0'; ++j) {
      const SpatialJointLimits& L = sc_.model.limits[j + 1];
      const double qj = q_[7 + j], qd = v_[6 + j];
      if (qj < L.lower + margin || qj > L.upper - margin)
        std::snprintf(why, sizeof why,
                      "reactionless ended: joint '%s' at q = %.6g within %.3g of its range [%.6g, %.6g]; value = t - "
                      "contact [s]",
                      sc_.model.joint_names[j + 1].c_str(), qj, margin, L.lower, L.upper);
      else if (std::abs(qd) >= L.velocity)
        std::snprintf(why, sizeof why,
                      "reactionless ended: joint '%s' at |qd| = %.6g, its velocity limit %.6g; value = t - contact [s]",
                      sc_.model.joint_names[j + 1].c_str(), std::abs(qd), L.velocity);
    }
  }
  if (why[0] == '\0') return;
  if (phase_ == PostCaptureMethod::kReactionless) {
    phase_ = wheels_ ? PostCaptureMethod::kDistributed : PostCaptureMethod::kHold;
    hold_ls_ = !wheels_;  // HOLD from here takes the reaction on the base: LS
    record_event(EventKind::kReactionlessEnded, t, t - t_contact_, why);
  } else {  // HOLD under LSE / LSEI: the same end, then the same task rows by LS
    hold_ls_ = true;
    char buf[260];
    std::snprintf(buf, sizeof buf, "HOLD: %s; the hold goes on by LS", why);
    record_event(EventKind::kReactionlessEnded, t, t - t_contact_, buf);
  }
  restage(t);
}

// ---------------------------------------------------------------- the wheels

bool SpatialSimulator::wheel_stage(const VecQ& q, const VecV& v, const SpatialWorkspace& wp, VecV& vdot, Stage& st) {
  const Quaterniond qb = as_quat(q.segment<4>(3)).normalized();  // RK4 stages carry an unnormalised quaternion
  const Matrix3d R = qb.toRotationMatrix();
  const Vector3d omega = v.segment<3>(3);
  VecW& rate = Omk_[wheel_k_];
  st.torque_wheel = st.speed_wheel = -1;
  if (driven_) {
    WheelCommand cmd;
    wheel_command(wa_, sc_.attitude, sc_.model.inertia[0].I_com, attitude_error_body(qb, q_ref_),
                  R.transpose() * omega, Om_cur_, cmd);
    st.wheel_tau = cmd.tau;
    st.torque_wheel = cmd.torque_wheel;
    st.speed_wheel = cmd.speed_wheel;
    st.torque_scale = cmd.torque_scale;
    st.torque_asked = cmd.torque_wheel >= 0 ? std::abs(cmd.tau_asked[cmd.torque_wheel]) : 0.0;
  } else if (Om_cur_.isZero(0.0)) {
    // Held at zero relative speed: the rotors are simply part of the base (vdot as it is); the motors' torque
    // J_i a_i . omegadot keeps them so.
    rate.setZero(wa_.nw);
    st.wheel_tau = wa_.J.cwiseProduct((R * wa_.A).transpose() * vdot.segment<3>(3));
    st.wheel_moment.setZero();
    return true;
  }
  const bool ok = wheel_dynamics(wa_, R, omega, Om_cur_, driven_, wp.H, vdot, st.wheel_tau, rate, wws_);
  // The wheels' moment on the rest of the stack: minus the rate of their relative momentum,
  //   -(omega x h_r + R A (J .* Omegadot)).
  st.wheel_moment = -(omega.cross(wa_.momentum(R, Om_cur_)) + wa_.momentum(R, rate));
  return ok;
}

Vector3d SpatialSimulator::wheels_momentum() const {
  if (!wheels_) return Vector3d::Zero();
  return wa_.momentum(as_quat(q_.segment<4>(3)).toRotationMatrix(), Om_);
}

double SpatialSimulator::stack_energy() {
  const SpatialModel& mp = pws_ ? sc_.plant : sc_.model;
  double E = kinetic_energy(mp, q_, v_, *gws_);
  if (body_free_) E += body_kinetic_energy(rigid_body(by_, sc_.target.inertial.mass, sc_.target.inertial.I_com_body));
  return E;  // the rotors counted as locked: their spin relative to the base is the motors' work, not the stack's
}

void SpatialSimulator::wheel_observe(double t) {
  if (!wheels_) return;
  sample_.wheel_speed = Om_;
  sample_.wheel_torque = row_.wheel_tau;
  sample_.wheel_accel = Omk_[0];
  if (!post_contact_) return;
  WheelFigures& W = summary_.wheels;
  if (driven_ != att_was_on_) {
    record_event(driven_ ? EventKind::kAttitudeControlOn : EventKind::kAttitudeControlOff, t, t - t_contact_,
                 driven_ ? "attitude_control: the wheels hold the base at its attitude at contact; value = t - contact [s]"
                         : "attitude_control.off_time: each wheel keeps its speed relative to the base; value = t - "
                           "contact [s]");
    att_was_on_ = driven_;
  }
  const Eigen::Vector4d ref(q_ref_.w(), q_ref_.x(), q_ref_.y(), q_ref_.z());
  W.peak_attitude_error = std::max(W.peak_attitude_error, rotation_angle(ref, sample_.base_quat));
  W.peak_assembly_momentum = std::max(W.peak_assembly_momentum, wheels_momentum().norm());
  W.peak_arm_moment = std::max(W.peak_arm_moment, row_.reaction.moment.norm());
  W.peak_wheel_moment = std::max(W.peak_wheel_moment, row_.wheel_moment.norm());
  W.peak_net_moment = std::max(W.peak_net_moment, (row_.reaction.moment + row_.wheel_moment).norm());
  char buf[200];
  for (int i = 0; i < wa_.nw; ++i) {
    W.peak_wheel_momentum = std::max(W.peak_wheel_momentum, std::abs(wa_.J[i] * Om_[i]));
    W.peak_speed_fraction = std::max(W.peak_speed_fraction, std::abs(Om_[i]) / wa_.max_speed[i]);
    W.peak_wheel_torque = std::max(W.peak_wheel_torque, std::abs(row_.wheel_tau[i]));
    const bool at_torque = row_.torque_wheel == i, at_speed = std::abs(Om_[i]) >= wa_.max_speed[i];
    if (at_torque && !torque_sat_[i]) {
      std::snprintf(buf, sizeof buf,
                    "wheel %d at its torque limit %.4g N m (asked %.4g N m): every motor torque scaled by %.4g; "
                    "value = the wheel (1-based)",
                    i + 1, wa_.max_torque[i], row_.torque_asked, row_.torque_scale);
      record_event(EventKind::kWheelSaturated, t, i + 1, buf);
      ++W.saturation_events;
    }
    if (at_speed && !speed_sat_[i]) {
      std::snprintf(buf, sizeof buf,
                    "wheel %d at its speed limit %.4g rad/s (%.6g rad/s relative to the base): its motor stops "
                    "pushing it further; value = the wheel (1-based)",
                    i + 1, wa_.max_speed[i], Om_[i]);
      record_event(EventKind::kWheelSaturated, t, i + 1, buf);
      ++W.saturation_events;
    }
    torque_sat_[i] = at_torque;
    speed_sat_[i] = at_speed;
  }
  if (!W.at_rest && v_.segment<3>(3).norm() < kRestAngularVelocity && sample_.body_omega.norm() < kRestAngularVelocity &&
      (n_ == 0 || v_.tail(n_).cwiseAbs().maxCoeff() < kRestJointRate)) {
    W.at_rest = true;
    W.time_to_rest = t - t_contact_;
    std::snprintf(buf, sizeof buf,
                  "at rest: |omega_base|, |omega_target| < %.3g rad/s and |qd| < %.3g; value = t - contact [s]",
                  kRestAngularVelocity, kRestJointRate);
    record_event(EventKind::kAtRest, t, W.time_to_rest, buf);
  }
}

}  // namespace capture::spatial
