// The step loop performs no heap allocation, for every solver and both
// control modes. Global operator new is replaced to count.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <new>

#include "core/planar/simulator.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/simulator.h"
#include "urdf/urdf_loader.h"
#include "core/spatial/jacobian.h"
#include "tests/spatial_tree_util.h"

#include "tests/counting_new.h"

namespace capture {
namespace {

long allocations_over_steps(Scenario sc, int steps) {
  Simulator sim(std::move(sc));
  SimulationSink sink;
  for (int i = 0; i < 10; ++i) sim.step(sink);  // past start-up
  g_allocs = 0;
  g_counting = true;
  for (int i = 0; i < steps && sim.step(sink); ++i) {
  }
  g_counting = false;
  return g_allocs.load();
}

TEST(NoAllocation, StepLoopAllocatesNothing) {
  for (auto method : {CaptureMethod::kParametric, CaptureMethod::kFreeShape})
    for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted}) {
      Scenario sc = paper_case(45, method, kind);
      EXPECT_EQ(allocations_over_steps(sc, 2000), 0) << to_string(kind);
    }
}

TEST(NoAllocation, ActiveBoundsAndDigitalControlAllocateNothing) {
  Scenario sc = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kLSEI);
  for (auto& L : sc.model.links) L.limits.qdd_max = 0.05, L.limits.qdd_min = -0.05;
  EXPECT_EQ(allocations_over_steps(sc, 500), 0);
  // The start blend, the active acceleration bound and the reach check.
  Scenario blend = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kLSE);
  blend.capture.start_blend = 2.5;
  blend.capture.max_ee_acceleration = 0.5;
  EXPECT_EQ(allocations_over_steps(blend, 500), 0);
  Scenario dig = paper_case(0, CaptureMethod::kParametric, SolverKind::kLSE);
  dig.sim.control_rate = 100;
  EXPECT_EQ(allocations_over_steps(dig, 500), 0);
  // Attitude recovery, LSE from a spinning base and LSEI with raised torque.
  for (auto kind : {SolverKind::kLSE, SolverKind::kLSEI}) {
    Scenario rec = paper_case(45, CaptureMethod::kFreeShape, kind);
    rec.solver.recovery.enabled = true;
    rec.initial.base_velocity[2] = 0.05;
    for (auto& L : rec.model.links) L.limits.qdd_max = 2.5, L.limits.qdd_min = -2.5;
    EXPECT_EQ(allocations_over_steps(rec, 500), 0) << to_string(kind);
  }
  // The counter is live: an allocation in the window is seen.
  g_allocs = 0;
  g_counting = true;
  auto* p = new std::vector<int>(100);
  g_counting = false;
  delete p;
  EXPECT_GT(g_allocs.load(), 0);
}

// The shared solvers at their largest spatial size (k = 6 task
// rows, r = 3 moment rows, f = 3 force rows, n = 64 joints), every solver and
// the LSEI paths (bounds inactive, active, the reaction raised).
TEST(NoAllocation, SharedSolversAtSixTaskRowsThreeMomentRowsAnd64JointsAllocateNothing) {
  const int k = 6, r = 3, f = 3, n = 64;
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  IkProblem p;
  p.n = n;
  p.J.resize(k, n);
  p.R_moment.resize(r, n);
  p.R_force.resize(f, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < k; ++i) p.J(i, j) = U(rng);
    for (int i = 0; i < r; ++i) p.R_moment(i, j) = 5.0 * U(rng);
    for (int i = 0; i < f; ++i) p.R_force(i, j) = 20.0 * U(rng);
  }
  p.b = IkRowVec::Constant(k, 0.1);
  p.r_moment = IkRowVec::Constant(r, 0.5);
  p.r_force = IkRowVec::Constant(f, 2.0);
  p.task_row_scale = IkRowVec::Ones(k);
  p.task_row_scale.tail(3).setConstant(2.0);
  const IkRowVec xdd = IkRowVec::Constant(k, 0.3);
  const IkRowVec T_zero = IkRowVec::Zero(r), T_far = IkRowVec::Constant(r, 1e4);
  const IkVec wide_lo = IkVec::Constant(n, -1e6), wide_hi = IkVec::Constant(n, 1e6);
  const IkVec tight_lo = IkVec::Constant(n, -0.02), tight_hi = IkVec::Constant(n, 0.02);
  IkVec qdd(n);
  SolverReport rep;
  bool active = false, raised = false;
  g_allocs = 0;
  g_counting = true;
  for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted}) {
    SolverOptions opt;
    opt.kind = kind;
    solve_ik(opt, p, xdd, wide_lo, wide_hi, qdd, rep);
    solve_ik(opt, p, xdd, wide_lo, wide_hi, qdd, rep, &T_zero);
    solve_ik(opt, p, xdd, tight_lo, tight_hi, qdd, rep);
    active = active || rep.bounds_active;
    solve_ik(opt, p, xdd, tight_lo, tight_hi, qdd, rep, &T_far);
    raised = raised || rep.reaction_raised;
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_TRUE(active);  // the paths were taken
  EXPECT_TRUE(raised);
}

// The spatial dynamics of a 20-joint tree, every function the
// spatial step loop calls, after the workspace is built.
TEST(NoAllocation, SpatialDynamicsAllocateNothing) {
  using namespace capture::spatial;
  std::mt19937 rng(14);
  test::TreeOptions o;
  o.n = 20;
  const SpatialModel m = test::random_tree(o, rng);
  SpatialWorkspace ws(m);
  const test::State s = test::random_state(m, rng);
  VecV tau = VecV::Constant(m.n, 0.5), qdd = VecV::Constant(m.n, 0.2), gen(m.nv()), vd(m.nv());
  VecQ q_next(m.nq()), q_rate(m.nq());
  Mat6V J(6, m.nv());
  const int ee = static_cast<int>(m.frames.size()) - 1;
  double sink = 0;
  g_allocs = 0;
  g_counting = true;
  for (int k = 0; k < 100; ++k) {
    forward_kinematics(m, s.q, ws);
    forward_kinematics(m, s.q, s.v, ws);
    mass_matrix(m, s.q, ws);
    bias_forces(m, s.q, s.v, ws);
    forward_dynamics(m, s.q, s.v, tau, ws);
    vd = ws.vdot;
    inverse_dynamics_free_floating(m, s.q, s.v, qdd, ws);
    rnea(m, s.q, s.v, vd, ws, gen);
    const Wrench w = base_reaction(m, s.q, s.v, vd);
    const Momentum M = momentum(m, s.q, s.v, ws);
    sink += w.force.x() + M.angular.y() + kinetic_energy(m, s.q, s.v, ws) + system_com(m, s.q, ws).z() +
            momentum_about_com(m, s.q, s.v, ws).angular.x();
    forward_kinematics(m, s.q, s.v, ws);
    sink += frame_point(m, ws, ee, Vector3d(0.1, 0, 0)).velocity.x();
    frame_jacobian(m, ws, ee, Vector3d(0.1, 0, 0), J);
    sink += frame_point_acceleration(m, s.q, s.v, vd, ws, ee, Vector3d::Zero()).acceleration.y();
    integrate_config(m, s.q, s.v, 1e-3, q_next);
    config_rate(m, s.q, s.v, q_rate);
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_TRUE(std::isfinite(sink + q_next.sum() + q_rate.sum() + gen.sum() + J.sum()));
}

// The spatial closed loop, every solver, both methods, digital control, the start blend with the
// acceleration bound, LSEI with active bounds, a POSE task.
spatial::SpatialModel load_robot(const std::string& file) {
  std::ifstream in(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + file);
  std::stringstream ss;
  ss << in.rdbuf();
  spatial::SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  EXPECT_TRUE(urdf_io::load_urdf(ss.str(), m, errors)) << file;
  return m;
}

long spatial_allocations_over_steps(spatial::SpatialScenario sc, int steps) {
  spatial::SpatialSimulator sim(std::move(sc));
  EXPECT_FALSE(sim.finished()) << sim.summary().failure.data();
  spatial::SpatialSink sink;
  for (int i = 0; i < 10; ++i) sim.step(sink);  // past start-up
  g_allocs = 0;
  g_counting = true;
  for (int i = 0; i < steps && sim.step(sink); ++i) {
  }
  g_counting = false;
  EXPECT_FALSE(sim.summary().outcome == Outcome::kFailed) << sim.summary().failure.data();
  return g_allocs.load();
}

/// servicer_7dof, free shape, posture (0, 0.5, 0, -1, 0, 0.5, 0) rad, the base turning at base_omega
/// [rad/s], the target 0.1, -0.05, 0.08 m from the end-effector moving at (0.01, 0.005, -0.005) m/s,
/// no joint limits (the solver kind is the default, LSE).
spatial::SpatialScenario servicer_free_shape(const Vector3d& base_omega = Vector3d::Zero()) {
  using namespace capture::spatial;
  SpatialScenario base;
  base.model = load_robot("servicer_7dof.urdf");
  const int n = base.model.n;
  base.q0.setZero(7 + n);
  base.q0[3] = 1.0;
  base.q0.tail(n) << 0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0;
  base.v0.setZero(6 + n);
  base.v0.segment<3>(3) = base_omega;
  base.ee_frame = base.model.find_frame("gripper_tip");
  SpatialWorkspace ws(base.model);
  forward_kinematics(base.model, base.q0, base.v0, ws);
  base.target.position0_world = frame_point(base.model, ws, base.ee_frame, Vector3d::Zero()).position +
                                Vector3d(0.1, -0.05, 0.08);
  base.target.velocity_world = Vector3d(0.01, 0.005, -0.005);
  base.method = SpatialMethod::kFreeShape;
  base.limits.assign(n, JointLimits{});
  return base;
}

/// servicer_free_shape with a rigid 40 kg target spinning at 0.05 rad/s about z (its centre of mass 0.3 m
/// off the body origin): the grasp tests' target.
spatial::SpatialScenario servicer_with_spinning_body() {
  using namespace capture::spatial;
  SpatialScenario sc = servicer_free_shape();
  sc.target.omega_world = Vector3d(0.0, 0.0, 0.05);
  TargetInertia in;
  in.mass = 40.0;
  in.com_body = Vector3d(0.0, 0.0, 0.3);
  in.I_com_body = Vector3d(2.0, 2.5, 1.5).asDiagonal();
  sc.target.set_inertia(in);
  return sc;
}

TEST(NoAllocation, SpatialClosedLoopAllocatesNothing) {
  using namespace capture::spatial;
  SpatialScenario base = servicer_free_shape();
  for (auto kind : {SolverKind::kLS, SolverKind::kLSE, SolverKind::kLSEI, SolverKind::kWeighted}) {
    SpatialScenario sc = base;
    sc.solver.kind = kind;
    EXPECT_EQ(spatial_allocations_over_steps(sc, 500), 0) << to_string(kind);
  }
  SpatialScenario bounded = base;  // LSEI with bounds that become active (the command grows with the blend)
  bounded.solver.kind = SolverKind::kLSEI;
  bounded.capture.start_blend = 2.0;
  for (auto& L : bounded.limits) L.qdd_max = 0.2, L.qdd_min = -0.2;
  EXPECT_EQ(spatial_allocations_over_steps(bounded, 300), 0);
  SpatialScenario blend = base;
  blend.capture.start_blend = 2.5;
  blend.capture.max_ee_acceleration = 0.05;
  blend.sim.control_rate = 100;
  EXPECT_EQ(spatial_allocations_over_steps(blend, 300), 0);
  SpatialScenario pose = base;
  pose.task = TaskKind::kPose;
  pose.reaction_axes = ReactionAxes::kZ;
  EXPECT_EQ(spatial_allocations_over_steps(pose, 300), 0);
  SpatialScenario lossy = base;  // joint losses: forward dynamics and the inverse dynamics' compensation
  lossy.model.damping.assign(static_cast<std::size_t>(lossy.model.n) + 1, 0.2);
  lossy.model.friction.assign(static_cast<std::size_t>(lossy.model.n) + 1, 0.1);
  lossy.model.friction_smoothing_velocity = 1.0;
  EXPECT_EQ(spatial_allocations_over_steps(lossy, 300), 0);
  // PARAMETRIC on the paper's planar robot.
  Scenario p = paper_case(45, CaptureMethod::kParametric, SolverKind::kLSE);
  SpatialScenario par;
  par.model = load_robot("paper_planar.urdf");
  par.q0.setZero(10);
  par.q0[3] = 1.0;
  par.q0.tail(3) = p.initial.q;
  par.v0.setZero(9);
  par.ee_frame = par.model.find_frame("end_effector");
  par.method = SpatialMethod::kParametric;
  par.task = TaskKind::kPositionXY;
  par.reaction_axes = ReactionAxes::kZ;
  par.target.position0_world << p.target.position0_world, 0.0;
  par.target.velocity_world << p.target.velocity(), 0.0;
  par.limits.assign(3, JointLimits{});
  EXPECT_EQ(spatial_allocations_over_steps(par, 500), 0);
}

// capture.grasp_model RIGID and COMPLIANT: the weld at capture (J H^-1 J^T, the impulse, the composite link), the
// post-contact damping law, the constraint wrench at every step, and a release past grasp_max_force
// allocate nothing: counted from start-up to well past the capture.
TEST(NoAllocation, RigidGraspWeldDampingAndReleaseAllocateNothing) {
  using namespace capture::spatial;
  SpatialScenario sc = servicer_with_spinning_body();
  sc.grasp.model = GraspModel::kRigid;
  sc.sim.duration = 12.0;
  for (double max_force : {spatial::kInf, 1e-3}) {
    SpatialScenario c = sc;
    c.grasp.max_force = max_force;
    SpatialSimulator sim(c);
    SpatialSink sink;
    for (int i = 0; i < 10; ++i) sim.step(sink);
    g_allocs = 0;
    g_counting = true;
    while (sim.step(sink)) {
    }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << "max_force " << max_force;
    EXPECT_EQ(sim.summary().outcome, Outcome::kCompleted) << sim.summary().failure.data();
    EXPECT_TRUE(sim.summary().grasp.made);
    EXPECT_EQ(sim.summary().grasp.lost, std::isfinite(max_force));
  }
  {  // a sensed target (the RIGID_BODY filter until contact, the sensor off after it)
    SpatialScenario c = sc;
    c.sensing.enabled = true;
    c.sensing.rate = 20.0;
    c.sensing.latency = 0.05;
    c.sensing.position_noise = 1e-4;
    c.sensing.filter = FilterKind::kRigidBody;
    c.sensing.orientation_noise = 1e-3;
    SpatialSimulator sim(c);
    SpatialSink sink;
    for (int i = 0; i < 10; ++i) sim.step(sink);
    g_allocs = 0;
    g_counting = true;
    while (sim.step(sink)) {
    }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << "sensed";
    EXPECT_EQ(sim.summary().outcome, Outcome::kCompleted) << sim.summary().failure.data();
    EXPECT_TRUE(sim.summary().grasp.made) << "sensed";
  }
  // COMPLIANT: the free body's RK4 stages, the spring-damper on the link, its stability check at contact, and
  // the release past grasp_max_force.
  sc.grasp.model = GraspModel::kCompliant;
  sc.grasp.stiffness = Vector3d(200.0, 300.0, 400.0);
  sc.grasp.damping = Vector3d(20.0, 30.0, 40.0);
  sc.grasp.angular_stiffness = Vector3d(50.0, 60.0, 70.0);
  sc.grasp.angular_damping = Vector3d(5.0, 6.0, 7.0);
  for (double max_force : {spatial::kInf, 1e-4}) {
    SpatialScenario c = sc;
    c.grasp.max_force = max_force;
    SpatialSimulator sim(c);
    SpatialSink sink;
    for (int i = 0; i < 10; ++i) sim.step(sink);
    g_allocs = 0;
    g_counting = true;
    while (sim.step(sink)) {
    }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << "COMPLIANT max_force " << max_force;
    EXPECT_EQ(sim.summary().outcome, Outcome::kCompleted) << sim.summary().failure.data();
    EXPECT_TRUE(sim.summary().grasp.made);
    EXPECT_EQ(sim.summary().grasp.lost, std::isfinite(max_force));
  }
}

// attitude_control after either grasp: the wheels' RK4 state, their correction of the accelerations, the PD law
// and its saturation, and each post-capture method (REACTIONLESS with its hand-over, DISTRIBUTED's scaled joint
// damping against the spring's load) allocate nothing per step.
TEST(NoAllocation, WheelsAndPostCaptureMethodsAllocateNothing) {
  using namespace capture::spatial;
  SpatialScenario sc = servicer_with_spinning_body();
  sc.sim.duration = 12.0;
  sc.attitude.enabled = true;
  sc.attitude.wheels = default_wheels();
  sc.attitude.wheels[0].initial_speed = 20.0;  // a spinning wheel before contact: the gyroscopic coupling
  sc.attitude.delay = 0.0;
  for (GraspModel g : {GraspModel::kRigid, GraspModel::kCompliant})
    for (PostCaptureMethod method : {PostCaptureMethod::kHold, PostCaptureMethod::kReactionless, PostCaptureMethod::kDistributed}) {
      SpatialScenario c = sc;
      c.grasp.model = g;
      c.grasp.stiffness = Vector3d(200.0, 300.0, 400.0);
      c.grasp.damping = Vector3d(20.0, 30.0, 40.0);
      c.grasp.angular_stiffness = Vector3d(50.0, 60.0, 70.0);
      c.grasp.angular_damping = Vector3d(5.0, 6.0, 7.0);
      c.post_capture.method = method;
      SpatialSimulator sim(c);
      SpatialSink sink;
      for (int i = 0; i < 10; ++i) sim.step(sink);
      g_allocs = 0;
      g_counting = true;
      while (sim.step(sink)) {
      }
      g_counting = false;
      EXPECT_EQ(g_allocs.load(), 0) << to_string(g) << " " << to_string(method);
      EXPECT_EQ(sim.summary().outcome, Outcome::kCompleted) << sim.summary().failure.data();
      EXPECT_TRUE(sim.summary().grasp.made) << to_string(g) << " " << to_string(method);
    }
}

// A POSE run on a tumbling target (dual-arm servicer, the feed-forward laws, the POSE capture and
// sample columns, the start blend) and a 3D PARAMETRIC run (servicer_7dof, POSITION) allocate nothing per step.
/// The dual-arm servicer's left arm after a tumbling target's grasp frame, POSE task, LSE.
spatial::SpatialScenario dual_arm_tumbling_pose() {
  using namespace capture::spatial;
  SpatialScenario pose;
  pose.model = load_robot("dual_arm_servicer.urdf");
  const int n = pose.model.n;
  pose.q0.setZero(7 + n);
  pose.q0[3] = 1.0;
  pose.q0.tail(n) << 0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0, 0.0, -0.5, 0.0, 1.0, 0.0, -0.5, 0.0;
  pose.v0.setZero(6 + n);
  pose.ee_frame = pose.model.find_frame("left_tool_tip");
  SpatialWorkspace ws(pose.model);
  forward_kinematics(pose.model, pose.q0, pose.v0, ws);
  pose.target.position0_world = frame_point(pose.model, ws, pose.ee_frame, Vector3d::Zero()).position;
  pose.target.velocity_world = Vector3d(0.005, -0.003, 0.002);
  pose.target.omega_world = Vector3d(0.03, -0.05, 0.06);
  pose.target.grasp_position_body = Vector3d(0.1, 0.2, -0.1);
  pose.target.orientation0 = Quaterniond(Eigen::AngleAxisd(0.6, Vector3d(1.0, 0.3, -0.2).normalized()));
  pose.method = SpatialMethod::kFreeShape;
  pose.task = TaskKind::kPose;
  pose.reaction_axes = ReactionAxes::kXYZ;
  pose.solver.kind = SolverKind::kLSE;
  pose.solver.reaction_sigma_threshold = 0.01;
  pose.limits.assign(n, JointLimits{});
  pose.sim.output_rate = 0;
  return pose;
}

TEST(NoAllocation, SpatialTumblingPoseAndParametric3dAllocateNothing) {
  using namespace capture::spatial;
  SpatialScenario pose = dual_arm_tumbling_pose();
  EXPECT_EQ(spatial_allocations_over_steps(pose, 300), 0);
  pose.capture.start_blend = 1.0;
  EXPECT_EQ(spatial_allocations_over_steps(pose, 300), 0);
  SpatialScenario par;
  par.model = load_robot("servicer_7dof.urdf");
  const int n7 = par.model.n;
  par.q0.setZero(7 + n7);
  par.q0[3] = 1.0;
  par.q0.tail(n7) << 0.0, 1.0, 0.0, -1.8, 0.0, 0.8, 0.0;
  par.v0.setZero(6 + n7);
  par.ee_frame = par.model.find_frame("gripper_tip");
  par.method = SpatialMethod::kParametric;
  par.task = TaskKind::kPosition;
  par.target.position0_world = Vector3d(0.714, 0.1, 2.472);
  par.target.velocity_world = Vector3d(-0.01, 0.005, 0.004);
  par.solver.kind = SolverKind::kLSE;
  par.solver.reaction_sigma_threshold = 0.01;
  par.limits.assign(n7, JointLimits{});
  EXPECT_EQ(spatial_allocations_over_steps(par, 500), 0);
}

// The spatial Generalized Jacobian for every task and reaction
// choice, and the orientation error, on a 20-joint and a 64-joint tree
// (IkMat's full width), after the workspace is built.
TEST(NoAllocation, SpatialGeneralizedJacobianAllocatesNothing) {
  using namespace capture::spatial;
  for (int n : {20, 64}) {
    std::mt19937 rng(15 + n);
    test::TreeOptions o;
    o.n = n;
    const SpatialModel m = test::random_tree(o, rng);
    SpatialWorkspace ws(m);
    const test::State s = test::random_state(m, rng);
    EndEffectorFrame ee_frame;
    ee_frame.frame = static_cast<int>(m.frames.size()) - 1;
    ee_frame.offset = Vector3d(0.1, 0.0, 0.05);
    IkProblem p;
    EndEffectorState ee;
    const Quaterniond goal(0.5, 0.5, -0.5, 0.5);
    double sink = 0;
    g_allocs = 0;
    g_counting = true;
    for (int k = 0; k < 20; ++k)
      for (TaskKind t : {TaskKind::kPosition, TaskKind::kPose, TaskKind::kPositionXY})
        for (ReactionAxes a : {ReactionAxes::kXYZ, ReactionAxes::kZ}) {
          generalized_jacobian(m, s.q, s.v, ee_frame, t, a, 1.5, ws, p, ee);
          sink += p.J(0, 0) + p.b[0] + p.R_moment(0, n - 1) + p.r_force[2] + ee.position.x() +
                  orientation_error(ee.orientation, goal).norm();
        }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << "n = " << n;
    EXPECT_TRUE(std::isfinite(sink));
  }
}

// The sensor, the filters and the controller's prediction at every step (measurements at
// 20 Hz with latency; the planar CV filter in both methods, the spatial CV and RIGID_BODY filters).
TEST(NoAllocation, SensingAndTheKalmanFiltersAllocateNothing) {
  SensingOptions o;
  o.enabled = true;
  o.rate = 20.0;
  o.latency = 0.05;
  o.position_noise = 1e-3;
  o.process_noise = 1e-6;
  for (auto method : {CaptureMethod::kParametric, CaptureMethod::kFreeShape}) {
    Scenario sc = paper_case(45, method, SolverKind::kLSE);
    sc.sensing = o;
    EXPECT_EQ(allocations_over_steps(sc, 1000), 0);
  }
  using namespace capture::spatial;
  SpatialScenario pose = dual_arm_tumbling_pose();
  pose.sensing = o;
  pose.sensing.filter = FilterKind::kRigidBody;
  pose.sensing.orientation_noise = 1e-3;
  EXPECT_EQ(spatial_allocations_over_steps(pose, 300), 0);
  pose.task = TaskKind::kPosition;
  pose.target.omega_world.setZero();
  pose.sensing.filter = FilterKind::kConstantVelocity;
  EXPECT_EQ(spatial_allocations_over_steps(pose, 300), 0);
}

// A plant that differs from the model (second workspace, nominal prediction, plant momentum),
// planar (continuous and digital) and spatial, allocates nothing per step.
TEST(NoAllocation, PlantDiffersAllocatesNothing) {
  for (double rate : {0.0, 100.0}) {
    Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSE);
    sc.plant = sc.model;
    sc.plant.base_inertia *= 1.05;
    sc.plant.links[1].mass *= 1.04;
    sc.plant.links[2].com += 0.01;
    sc.plant_differs = true;
    sc.sim.control_rate = rate;
    EXPECT_EQ(allocations_over_steps(sc, 1000), 0) << "control_rate " << rate;
  }
  using namespace capture::spatial;
  SpatialScenario sp = servicer_free_shape();
  sp.solver.kind = SolverKind::kLSE;
  sp.plant = sp.model;
  sp.plant.inertia[0].I_com *= 1.05;
  sp.plant.inertia[3].mass *= 1.04;
  sp.plant.inertia[3].com.x() += 0.01;
  sp.plant_differs = true;
  EXPECT_EQ(spatial_allocations_over_steps(sp, 500), 0);
}

// Joint torque saturation (both engines, continuous and digital, with events during the
// counted steps) and the 3-D attitude recovery allocate nothing per step.
TEST(NoAllocation, TorqueSaturationAndRecovery3dAllocateNothing) {
  Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSE);
  std::vector<double> peak(sc.model.n(), 0.0);
  {
    struct Peak : SimulationSink {
      std::vector<double>* p;
      void on_state(const Sample& x) override {
        for (int i = 0; i < x.tau.size(); ++i) (*p)[i] = std::max((*p)[i], std::abs(x.tau[i]));
      }
    } pk;
    pk.p = &peak;
    Simulator probe(sc);
    for (int i = 0; i < 2010 && probe.step(pk); ++i) {
    }
  }
  sc.actuators.enabled = true;
  sc.actuators.max_torque.assign(sc.model.n(), std::numeric_limits<double>::infinity());
  sc.actuators.max_torque[1] = 0.5 * peak[1];
  for (double rate : {0.0, 100.0}) {
    Scenario s = sc;
    s.sim.control_rate = rate;
    Simulator sim(s);
    SimulationSink sink;
    for (int i = 0; i < 10; ++i) sim.step(sink);
    g_allocs = 0;
    g_counting = true;
    for (int i = 0; i < 2000 && sim.step(sink); ++i) {
    }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << rate;
    EXPECT_GT(sim.summary().uncertainty.saturation_events, 0) << rate;
  }
  using namespace capture::spatial;
  SpatialScenario base = servicer_free_shape(Vector3d(0.003, 0.0, 0.004));
  const int n = base.model.n;
  base.solver.recovery.enabled = true;
  base.solver.recovery.max_torque = 1.0;  // clipped at first: recovery_saturated events too
  base.actuators.enabled = true;
  base.actuators.max_torque.assign(n, 200.0);
  base.actuators.max_torque[3] = 2.0;
  for (double rate : {0.0, 100.0}) {
    SpatialScenario s = base;
    s.sim.control_rate = rate;
    EXPECT_EQ(spatial_allocations_over_steps(s, 500), 0) << rate;
  }
}

}  // namespace
}  // namespace capture
