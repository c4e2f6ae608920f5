// The spatial closed loop. The paper's planar cases (headings 45
// and 0 degrees, PARAMETRIC and FREE_SHAPE, LSE and LS) run through the
// spatial engine on robots/paper_planar.urdf (task POSITION_XY, reaction Z)
// reproduce the planar engine's rows column by column to 1e-9 relative, and
// stay in their plane to 1e-12; a 3-D FREE_SHAPE capture on servicer_7dof
// (POSITION, reaction XYZ) with LSE keeps the base still (|T| from the
// integrated dynamics, recomputed here from the rows as I_W alpha + omega x
// I_W omega) while LS turns it; PARAMETRIC refuses a robot that is not a
// planar chain; the spatial virtual workspace of paper_planar is the planar
// one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "core/planar/kinematics.h"
#include "core/planar/simulator.h"
#include "core/planar/workspace.h"
#include "core/spatial/reach.h"
#include "core/spatial/simulator.h"
#include "urdf/urdf_loader.h"
#include "tests/heavy.h"
#include "tests/shipped_robot.h"

namespace capture {
namespace {

using spatial::SpatialModel;
using spatial::SpatialSample;
using spatial::SpatialScenario;
using spatial::Vector3d;

using test::load_robot;

struct PlanarRows : SimulationSink {
  std::vector<Sample> rows;
  void on_sample(const Sample& s) override { rows.push_back(s); }
};
struct SpatialRows : spatial::SpatialSink {
  std::vector<SpatialSample> rows;
  std::vector<Event> events;
  void on_sample(const SpatialSample& s) override { rows.push_back(s); }
  void on_event(const Event& e) override { events.push_back(e); }
};

/// The planar scenario as a spatial one on paper_planar.urdf: the base (its origin is its CoM) at
/// (x, y, 0) turned by theta about z, the same joints, the target in the plane z = 0.
SpatialScenario to_spatial_twin(const Scenario& p, const SpatialModel& model) {
  SpatialScenario s;
  s.name = p.name + "_spatial";
  s.model = model;
  const int n = model.n;
  const double th = p.initial.base_pose[2];
  s.q0.setZero(7 + n);
  s.q0 << p.initial.base_pose[0], p.initial.base_pose[1], 0.0, std::cos(th / 2), 0.0, 0.0, std::sin(th / 2),
      p.initial.q;
  s.v0.setZero(6 + n);
  s.v0[0] = p.initial.base_velocity[0];
  s.v0[1] = p.initial.base_velocity[1];
  s.v0[5] = p.initial.base_velocity[2];
  if (p.initial.qd.size() == n) s.v0.tail(n) = p.initial.qd;
  s.ee_frame = model.find_frame("end_effector");
  s.method = p.capture.method == CaptureMethod::kParametric ? spatial::SpatialMethod::kParametric
                                                             : spatial::SpatialMethod::kFreeShape;
  s.task = spatial::TaskKind::kPositionXY;
  s.reaction_axes = spatial::ReactionAxes::kZ;
  s.target.position0_world << p.target.position0_world, 0.0;
  s.target.velocity_world << p.target.velocity(), 0.0;
  s.capture = p.capture;
  s.solver = p.solver;
  s.limits.assign(n, JointLimits{});  // the planar model has none
  s.sim = p.sim;
  return s;
}

/// Columns of a row in the planar engine's terms, and the out-of-plane values of a spatial row.
std::vector<double> planar_columns(const Sample& s) {
  std::vector<double> c = {s.t, s.base_pose[0], s.base_pose[1], s.base_pose[2], s.base_velocity[0],
                           s.base_velocity[1], s.base_velocity[2], s.base_acceleration[0], s.base_acceleration[1],
                           s.base_acceleration[2]};
  for (const VecX* v : {&s.q, &s.dq, &s.ddq, &s.tau})
    for (int i = 0; i < v->size(); ++i) c.push_back((*v)[i]);
  for (double x : {s.ee_position.x(), s.ee_position.y(), s.ee_velocity.x(), s.ee_velocity.y(), s.target_position.x(),
                   s.target_position.y(), s.target_velocity.x(), s.target_velocity.y(), s.reaction[0], s.reaction[1],
                   s.reaction[2], s.s, s.ds, s.dds, s.err_pos, s.err_vel})
    c.push_back(x);
  return c;
}
std::vector<double> spatial_columns(const SpatialSample& s, double theta) {
  std::vector<double> c = {s.t, s.base_position.x(), s.base_position.y(), theta, s.base_velocity.x(),
                           s.base_velocity.y(), s.base_omega.z(), s.base_acceleration.x(), s.base_acceleration.y(),
                           s.base_alpha.z()};
  for (const spatial::VecV* v : {&s.q, &s.dq, &s.ddq, &s.tau})
    for (int i = 0; i < v->size(); ++i) c.push_back((*v)[i]);
  for (double x : {s.ee_position.x(), s.ee_position.y(), s.ee_velocity.x(), s.ee_velocity.y(), s.target_position.x(),
                   s.target_position.y(), s.target_velocity.x(), s.target_velocity.y(), s.reaction_moment.z(),
                   s.reaction_force.x(), s.reaction_force.y(), s.s, s.ds, s.dds, s.err_pos, s.err_vel})
    c.push_back(x);
  return c;
}
std::vector<std::string> column_names(int n) {
  std::vector<std::string> c = {"t", "base_x", "base_y", "base_theta", "base_vx", "base_vy", "base_omega",
                                "base_ax", "base_ay", "base_alpha"};
  for (const char* p : {"q", "dq", "ddq", "tau"})
    for (int i = 1; i <= n; ++i) c.push_back(p + std::to_string(i));
  for (const char* x : {"ee_x", "ee_y", "ee_vx", "ee_vy", "target_x", "target_y", "target_vx", "target_vy",
                        "reaction_torque", "reaction_fx", "reaction_fy", "s", "ds", "dds", "err_pos", "err_vel"})
    c.push_back(x);
  return c;
}
double out_of_plane(const SpatialSample& s) {
  double m = 0.0;
  for (double x : {s.base_position.z(), s.base_quat[1], s.base_quat[2], s.base_velocity.z(), s.base_omega.x(),
                   s.base_omega.y(), s.base_acceleration.z(), s.base_alpha.x(), s.base_alpha.y(),
                   s.reaction_moment.x(), s.reaction_moment.y(), s.reaction_force.z(), s.ee_position.z(),
                   s.ee_velocity.z()})
    m = std::max(m, std::abs(x));
  return m;
}

TEST(SpatialCapture, PaperPlanarBaseOriginIsItsCentreOfMass) {
  const SpatialModel m = load_robot("paper_planar.urdf");
  ASSERT_EQ(m.n, 3);
  EXPECT_EQ(m.inertia[0].com.norm(), 0.0);  // the planar base pose is the base CoM: the same point
  EXPECT_GE(m.find_frame("end_effector"), 0);
}

TEST(SpatialCapture, PlanarVirtualWorkspaceOfPaperPlanarIsThePlanarOne) {
  const SpatialModel m = load_robot("paper_planar.urdf");
  spatial::EndEffectorFrame ee;
  ee.frame = m.find_frame("end_effector");
  VirtualWorkspace vw;
  std::array<char, 200> why{};
  ASSERT_TRUE(spatial::planar_virtual_workspace(m, ee, vw, why)) << why.data();
  const VirtualWorkspace ref = virtual_workspace(reference_robot());
  EXPECT_NEAR(vw.r_max, ref.r_max, 1e-12);
  EXPECT_NEAR(vw.r_min, ref.r_min, 1e-12);
  EXPECT_NEAR((vw.w0_base - ref.w0_base).norm(), 0.0, 1e-12);
  // By hand (M = 130 kg): w0 = 0.25 * 100/130; w_i = (1 * cum_i - 0.5 * 10) / 130, cum = 110, 120, 130.
  EXPECT_NEAR(vw.r_max, (105.0 + 115.0 + 125.0) / 130.0, 1e-12);
  EXPECT_NEAR(vw.w0_base.x(), 25.0 / 130.0, 1e-12);
}

struct CaseResult {
  double worst_rel = 0.0;
  std::string worst_column;
  double worst_out_of_plane = 0.0;
};

CaseResult compare_case(double heading, CaptureMethod method, SolverKind kind, const SpatialModel& model) {
  CaseResult r;
  const Scenario p = paper_case(heading, method, kind);
  PlanarRows pr;
  Simulator psim(p);
  const Summary ps = psim.run(pr);
  SpatialRows sr;
  spatial::SpatialSimulator ssim(to_spatial_twin(p, model));
  const spatial::SpatialSummary ss = ssim.run(sr);
  const std::string label = std::to_string(static_cast<int>(heading)) + " deg " +
                            (method == CaptureMethod::kParametric ? "PARAMETRIC " : "FREE_SHAPE ") + to_string(kind);
  EXPECT_EQ(ps.outcome, Outcome::kCompleted) << label << ": " << ps.failure.data();
  EXPECT_EQ(ss.outcome, ps.outcome) << label << ": " << ss.failure.data();
  EXPECT_EQ(ss.solver, to_string(kind));
  EXPECT_EQ(ss.captured, ps.captured) << label;
  EXPECT_EQ(ss.capture_time, ps.capture_time) << label;  // the same step: time = step dt in both
  EXPECT_EQ(ss.held, ps.held) << label;
  EXPECT_EQ(ss.steps, ps.steps) << label;
  EXPECT_NEAR(ss.min_task_sigma, ps.min_task_sigma, 1e-9 * std::max(1.0, ps.min_task_sigma)) << label;
  // The same events (kinds, times) in the same order.
  EXPECT_EQ(ss.events.size(), ps.events.size()) << label;
  for (std::size_t i = 0; i < std::min(ss.events.size(), ps.events.size()); ++i) {
    EXPECT_EQ(ss.events[i].kind, ps.events[i].kind) << label << " event " << i;
    EXPECT_EQ(ss.events[i].t, ps.events[i].t) << label << " event " << i;
  }
  EXPECT_EQ(sr.rows.size(), pr.rows.size()) << label;
  if (sr.rows.size() != pr.rows.size() || pr.rows.empty()) return r;
  const int n = model.n;
  const std::vector<std::string> names = column_names(n);
  std::vector<double> max_planar(names.size(), 0.0), max_diff(names.size(), 0.0);
  double theta_prev = 0.0;
  for (std::size_t k = 0; k < pr.rows.size(); ++k) {
    const SpatialSample& s = sr.rows[k];
    double theta = 2.0 * std::atan2(s.base_quat[3], s.base_quat[0]);  // z-rotation base: yaw, unwrapped
    if (k > 0) theta += 2 * std::numbers::pi * std::round((theta_prev - theta) / (2 * std::numbers::pi));
    theta_prev = theta;
    const std::vector<double> a = planar_columns(pr.rows[k]), b = spatial_columns(s, theta);
    for (std::size_t c = 0; c < names.size(); ++c) {
      max_planar[c] = std::max(max_planar[c], std::abs(a[c]));
      max_diff[c] = std::max(max_diff[c], std::abs(b[c] - a[c]));
    }
    r.worst_out_of_plane = std::max(r.worst_out_of_plane, out_of_plane(s));
  }
  for (std::size_t c = 0; c < names.size(); ++c) {
    const double rel = max_diff[c] / std::max(1.0, max_planar[c]);
    EXPECT_LE(rel, 1e-9) << label << " column " << names[c] << ": max |spatial - planar| " << max_diff[c];
    if (rel >= r.worst_rel) r.worst_rel = rel, r.worst_column = names[c];
  }
  EXPECT_LT(r.worst_out_of_plane, 1e-12) << label;
  std::printf("[ reproduce ] %-26s rows %5zu  capture %s t = %.3f s  worst rel %.3e (%s)  out of plane %.3e\n",
              label.c_str(), pr.rows.size(), ps.captured ? "yes" : "no ", ps.capture_time, r.worst_rel,
              r.worst_column.c_str(), r.worst_out_of_plane);
  return r;
}

TEST(SpatialCapture, PaperCasesThroughTheSpatialEngineReproduceThePlanarEngine) {
  const SpatialModel model = load_robot("paper_planar.urdf");
  ASSERT_EQ(model.n, 3);
  for (double heading : {45.0, 0.0})
    for (CaptureMethod method : {CaptureMethod::kParametric, CaptureMethod::kFreeShape})
      for (SolverKind kind : {SolverKind::kLSE, SolverKind::kLS}) compare_case(heading, method, kind, model);
}

// Digital control (sampled and held at 100 Hz), the start blend with the acceleration bound, LSEI with active
// acceleration bounds and WEIGHTED (its force rows: Fx, Fy planar; Fx, Fy, Fz = 0 spatial): the same rules in
// both engines.
TEST(SpatialCapture, DigitalBlendLseiAndWeightedReproduceThePlanarEngine) {
  const SpatialModel model = load_robot("paper_planar.urdf");
  Scenario dig = paper_case(45, CaptureMethod::kParametric, SolverKind::kLSE);
  dig.sim.control_rate = 100;
  Scenario blend = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kLSE);
  blend.capture.start_blend = 2.5;
  blend.capture.max_ee_acceleration = 0.3;  // active (limited from the start), and the planar reach check stays quiet
  // LSEI: the bounds become active, forbid T = 0 (reaction_raised) and then the task: the run fails inside an
  // integrator stage, in both engines at the same step with the same reason.
  Scenario lsei = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSEI);
  lsei.capture.start_blend = 2.0;
  for (auto& L : lsei.model.links) L.limits.qdd_max = 0.6, L.limits.qdd_min = -0.6;
  Scenario weighted = paper_case(0, CaptureMethod::kFreeShape, SolverKind::kWeighted);
  const char* labels[] = {"digital 100 Hz", "start blend + bound", "LSEI +-0.6 rad/s^2", "WEIGHTED"};
  int idx = 0;
  for (const Scenario& p : {dig, blend, lsei, weighted}) {
    const char* label = labels[idx++];
    PlanarRows pr;
    Simulator psim(p);
    const Summary ps = psim.run(pr);
    SpatialRows sr;
    SpatialScenario twin = to_spatial_twin(p, model);
    for (int i = 0; i < model.n; ++i) twin.limits[i] = p.model.links[i].limits;
    spatial::SpatialSimulator ssim(twin);
    const spatial::SpatialSummary ss = ssim.run(sr);
    EXPECT_EQ(ps.outcome, p.solver.kind == SolverKind::kLSEI ? Outcome::kFailed : Outcome::kCompleted)
        << label << ": " << ps.failure.data();
    EXPECT_EQ(ss.outcome, ps.outcome) << label << ": " << ss.failure.data();
    EXPECT_STREQ(ss.failure.data(), ps.failure.data()) << label;
    EXPECT_EQ(ss.final_time, ps.final_time) << label;
    ASSERT_EQ(sr.rows.size(), pr.rows.size()) << label;
    EXPECT_EQ(ss.captured, ps.captured) << label;
    EXPECT_EQ(ss.capture_time, ps.capture_time) << label;
    ASSERT_EQ(ss.events.size(), ps.events.size()) << label;
    for (std::size_t i = 0; i < ss.events.size(); ++i) {
      EXPECT_EQ(ss.events[i].kind, ps.events[i].kind) << label << " event " << i;
      EXPECT_EQ(ss.events[i].t, ps.events[i].t) << label << " event " << i;
    }
    const std::vector<std::string> names = column_names(model.n);
    double worst = 0.0;
    std::vector<double> max_planar(names.size(), 0.0), max_diff(names.size(), 0.0);
    for (std::size_t k = 0; k < pr.rows.size(); ++k) {
      const SpatialSample& s = sr.rows[k];
      const std::vector<double> a = planar_columns(pr.rows[k]),
                                b = spatial_columns(s, 2.0 * std::atan2(s.base_quat[3], s.base_quat[0]));
      for (std::size_t c = 0; c < names.size(); ++c) {
        max_planar[c] = std::max(max_planar[c], std::abs(a[c]));
        max_diff[c] = std::max(max_diff[c], std::abs(b[c] - a[c]));
      }
    }
    for (std::size_t c = 0; c < names.size(); ++c) {
      const double rel = max_diff[c] / std::max(1.0, max_planar[c]);
      EXPECT_LE(rel, 1e-9) << label << " column " << names[c];
      worst = std::max(worst, rel);
    }
    std::printf("[ reproduce ] %-26s rows %5zu  capture %s t = %.3f s  worst rel %.3e  events %zu%s%s\n", label,
                pr.rows.size(), ps.captured ? "yes" : "no ", ps.capture_time, worst, ps.events.size(),
                ps.outcome == Outcome::kFailed ? "  failed: " : "", ps.failure.data());
  }
}

/// [rad/s^2] LSEI test: binds from t = 0 for about 0.15 s (below 1 the task is infeasible at t = 0, from
/// about 2.5 the bounds never bind).
constexpr double kServicerQddBound = 1.0;

/// servicer_7dof at its open-loop scenario's joints, the target drifting near the end-effector.
SpatialScenario servicer_capture(SolverKind kind) {
  SpatialScenario s;
  s.name = "servicer_capture";
  s.model = load_robot("servicer_7dof.urdf");
  const int n = s.model.n;
  s.q0.setZero(7 + n);
  s.q0[3] = 1.0;
  s.q0.tail(n) << 0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0;
  s.v0.setZero(6 + n);
  s.ee_frame = s.model.find_frame("gripper_tip");
  spatial::SpatialWorkspace ws(s.model);
  spatial::forward_kinematics(s.model, s.q0, s.v0, ws);
  const Vector3d ee0 = spatial::frame_point(s.model, ws, s.ee_frame, Vector3d::Zero()).position;
  s.method = spatial::SpatialMethod::kFreeShape;
  s.task = spatial::TaskKind::kPosition;
  s.reaction_axes = spatial::ReactionAxes::kXYZ;
  s.target.position0_world = ee0 + Vector3d(0.10, -0.05, 0.08);
  s.target.velocity_world = Vector3d(0.01, 0.005, -0.005);
  s.solver.kind = kind;
  // Measured min sigma(R P) / |R| (SpatialSummary.min_reaction_sigma) on the servicer runs, reaction XYZ:
  // 0.041 from this pose (LSE and LSEI), 0.068 from the pose of the shipped
  // scenarios/spatial/servicer_7dof_free_shape_lse_position.json; so 0.04-0.07 (reaction Z only, POSE + Z:
  // 0.56-0.70). SolverOptions' default threshold (0.1, the planar robot's) would damp (R P)+ from the first
  // step and let the reaction rise (4 N m); 0.01 is also the scenario layer's URDF default.
  s.solver.reaction_sigma_threshold = 0.01;
  s.limits.assign(n, JointLimits{});
  s.sim.duration = 15.0;
  return s;
}

/// max over rows of |T_row - (I_W alpha + omega x I_W omega)|, I_W the base's inertia about its CoM in world
/// axes from the row's quaternion (an independent evaluation of the reaction from the integrated base motion).
double reaction_recomputed_error(const SpatialModel& m, const std::vector<SpatialSample>& rows, double& max_T) {
  double worst = 0.0;
  max_T = 0.0;
  for (const SpatialSample& s : rows) {
    const Eigen::Matrix3d R = Eigen::Quaterniond(s.base_quat[0], s.base_quat[1], s.base_quat[2], s.base_quat[3])
                                  .normalized()
                                  .toRotationMatrix();
    const Eigen::Matrix3d I = R * m.inertia[0].I_com * R.transpose();
    const Vector3d T = I * s.base_alpha + s.base_omega.cross(I * s.base_omega);
    worst = std::max(worst, (T - s.reaction_moment).norm());
    max_T = std::max(max_T, s.reaction_moment.norm());
  }
  return worst;
}

TEST(SpatialCapture, ServicerLseCapturesWithoutTurningTheBase) {
  const SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  EXPECT_LE(s.capture_position_error, sc.capture.position_tolerance);
  // The last row: the hold has ended with the end-effector on the target.
  EXPECT_LE(rows.rows.back().err_pos, 2 * sc.capture.position_tolerance);
  EXPECT_NEAR(rows.rows.back().err_pos,
              (rows.rows.back().ee_position - sc.target.position(rows.rows.back().t)).norm(), 1e-12);
  // Reactionless: the moment on the base from the integrated accelerations is round-off, the base does not turn.
  double max_T_rows = 0.0;
  const double recomputed = reaction_recomputed_error(sc.model, rows.rows, max_T_rows);
  EXPECT_LE(recomputed, 1e-9);
  EXPECT_LE(s.max_abs_reaction_torque, 1e-8);  // [N m] over every integrator stage
  EXPECT_LE(max_T_rows, 1e-8);
  EXPECT_LE(s.base_attitude_drift, 1e-9);  // [rad]
  EXPECT_LE(s.final_base_rate, 1e-9);      // [rad/s]
  for (const Event& e : s.events) EXPECT_NE(e.kind, EventKind::kReactionSingularityEnter) << e.detail.data();
  std::printf("[ servicer LSE ] capture t = %.3f s  max|T| = %.3e N m  base angle %.3e rad  |T - I a - w x I w| %.3e"
              "  min sigma(RP)/|R| %.4f\n",
              s.capture_time, s.max_abs_reaction_torque, s.base_attitude_drift, recomputed, s.min_reaction_sigma);
}

TEST(SpatialCapture, ServicerLsCapturesAndTurnsTheBase) {
  const SpatialScenario sc = servicer_capture(SolverKind::kLS);
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  double max_T_rows = 0.0;
  EXPECT_LE(reaction_recomputed_error(sc.model, rows.rows, max_T_rows), 1e-9 * std::max(1.0, max_T_rows));
  EXPECT_GT(s.max_abs_reaction_torque, 1.0);  // [N m]
  EXPECT_GT(s.base_attitude_drift, 1e-3);     // [rad]
  std::printf("[ servicer LS ] capture t = %.3f s  max|T| = %.3e N m  base angle %.3e rad\n", s.capture_time,
              s.max_abs_reaction_torque, s.base_attitude_drift);
}

/// The end-effector orientation (frame -> world) at the configuration q, from the model's kinematics.
Eigen::Quaterniond ee_orientation(const SpatialScenario& sc, const spatial::VecQ& q) {
  spatial::SpatialWorkspace ws(sc.model);
  spatial::forward_kinematics(sc.model, q, ws);
  const spatial::Frame& f = sc.model.frames[sc.ee_frame];
  return Eigen::Quaterniond(ws.X_world[f.body].R * f.X_body.R);
}

// POSE (k = 6) with the reaction about z (r = 1) on the 7-joint servicer: the point captures the target while
// the rotation rows hold the end-effector's initial orientation (the grasp frame: the target's orientation is
// set to it, the grasp point is its body origin), and T_z stays round-off.
TEST(SpatialCapture, ServicerPoseHoldsTheOrientationAndZeroesTz) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  sc.task = spatial::TaskKind::kPose;
  sc.reaction_axes = spatial::ReactionAxes::kZ;
  sc.target.orientation0 = ee_orientation(sc, sc.q0);  // grasp frame = body frame (grasp orientation identity)
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  // The end-effector orientation from the model's kinematics at each row's state, against t = 0.
  spatial::SpatialWorkspace ws(sc.model);
  auto orientation = [&](const SpatialSample& r) {
    spatial::VecQ q(7 + sc.model.n);
    q << r.base_position, r.base_quat, r.q;
    spatial::forward_kinematics(sc.model, q, ws);
    const spatial::Frame& f = sc.model.frames[sc.ee_frame];
    return Eigen::Quaterniond(ws.X_world[f.body].R * f.X_body.R);
  };
  const Eigen::Quaterniond q0 = orientation(rows.rows.front());
  double worst_angle = 0.0, worst_Tz = 0.0;
  for (const SpatialSample& r : rows.rows) {
    worst_angle = std::max(worst_angle, q0.angularDistance(orientation(r)));
    worst_Tz = std::max(worst_Tz, std::abs(r.reaction_moment.z()));
  }
  EXPECT_LE(worst_angle, 1e-6);  // [rad] the rotation rows' PD starts at rest on its goal
  EXPECT_LE(s.capture_orientation_error, sc.capture.orientation_tolerance);
  EXPECT_LE(s.hold_max_orientation_error, 1e-6);
  EXPECT_LE(worst_Tz, 1e-8);     // [N m]
  std::printf("[ servicer POSE+Z LSE ] capture t = %.3f s  max angle from q_goal %.3e rad  max |T_z| %.3e N m  "
              "max |T| %.3e N m  min sigma(RP)/|R| %.4f\n", s.capture_time, worst_angle, worst_Tz,
              s.max_abs_reaction_torque, s.min_reaction_sigma);
}

// POSE with a goal orientation 0.1 rad from the start (at rest; the grasp frame of a target that does not
// tumble: the body turned 0.1 rad from the end-effector's start, the grasp frame tilted in the body by R_g):
// the rotation rows' PD omega_dot = -kp_rot e_R - kd_rot omega, e_R = 2 Log(q_ee q_goal^-1) (world), must drive e_R along the linear law
// e'' + kd e' + kp e = 0 from e(0) = e0, e'(0) = 0: with e and omega parallel (omega starts at 0 and
// omega_dot is along e) d e_R/dt = J_l^-1(e_R) omega = omega exactly, so e_R(t) = e0 g(t),
// g = exp(-zeta t) (cos(w t) + zeta / w sin(w t)), zeta = kd_rot / 2 = 2.7 /s, w = sqrt(kp_rot - zeta^2) = 1.1 rad/s.
// e_R is measured here from the rows' joints by the model's kinematics and Eigen's AngleAxis (not
// orientation_error). A flipped sign (+kp e_R, or e_R = Log(q_goal q_ee^-1) with the same law) gives
// e'' + kd e' - kp e = 0 with the root (-kd + sqrt(kd^2 + 4 kp)) / 2 = +1.3 /s: |e_R| grows from the start and
// both the match to g and the decay below 1e-3 |e0| fail; a body-frame error against the world omega turns
// e_R off the axis e0 (the orthogonal part is asserted ~0).
TEST(SpatialCapture, ServicerPoseGoalOrientationDecaysAsThePdLawPredicts) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  sc.task = spatial::TaskKind::kPose;
  sc.reaction_axes = spatial::ReactionAxes::kZ;
  sc.capture.hold = 4.0;  // [s] the run outlasts the orientation's settling (|g| < 1e-3 from t = 2.9 s)
  const Eigen::Quaterniond q_ee0 = ee_orientation(sc, sc.q0);
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  const double angle0 = 0.1;  // [rad]
  const Eigen::Quaterniond q_goal = Eigen::Quaterniond(Eigen::AngleAxisd(angle0, axis)) * q_ee0;
  sc.target.grasp_orientation_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vector3d(0.6, 0.0, 0.8)));
  sc.target.orientation0 = q_goal * sc.target.grasp_orientation_body.conjugate();  // R0 R_g = q_goal
  const Eigen::Vector3d e0 = -angle0 * axis;  // 2 Log(q_ee0 q_goal^-1) = 2 Log(AngleAxis(-0.1, axis))
  sc.capture.kp_rot = 8.5, sc.capture.kd_rot = 5.4;  // not the point rows' gains: the rotation rows read these
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  const double kp = sc.capture.kp_rot, kd = sc.capture.kd_rot, zeta = 0.5 * kd, w = std::sqrt(kp - zeta * zeta);
  const double envelope_gain = std::sqrt(1.0 + zeta * zeta / (w * w));  // |g(t)| <= this exp(-zeta t)
  double worst_dev = 0.0, worst_off_axis = 0.0, worst_over_envelope = -1.0, last_ratio = 1.0, start = 0.0;
  bool settled_seen = false;
  for (const SpatialSample& r : rows.rows) {
    spatial::VecQ q(7 + sc.model.n);
    q << r.base_position, r.base_quat, r.q;
    Eigen::Quaterniond d = ee_orientation(sc, q) * q_goal.conjugate();
    if (d.w() < 0.0) d.coeffs() = -d.coeffs();  // the shortest way
    const Eigen::AngleAxisd aa(d);
    const Eigen::Vector3d e = aa.angle() * aa.axis();
    if (r.t == 0.0) start = e.norm();
    const double g = std::exp(-zeta * r.t) * (std::cos(w * r.t) + zeta / w * std::sin(w * r.t));
    worst_dev = std::max(worst_dev, (e - g * e0).norm());
    worst_off_axis = std::max(worst_off_axis, (e - e.dot(axis) * axis).norm());
    worst_over_envelope = std::max(worst_over_envelope, e.norm() - angle0 * envelope_gain * std::exp(-zeta * r.t));
    if (r.t >= 3.5) {
      settled_seen = true;
      EXPECT_LE(e.norm(), 1e-3 * start) << "t = " << r.t;
    }
    last_ratio = e.norm() / angle0;
  }
  EXPECT_NEAR(start, angle0, 1e-12);     // the run starts 0.1 rad from its goal
  EXPECT_TRUE(settled_seen) << "the run ended before the settling time";
  EXPECT_LE(worst_dev, 1e-6 * angle0);   // [rad] e_R(t) = e0 g(t)
  EXPECT_LE(worst_off_axis, 1e-6 * angle0);
  EXPECT_LE(worst_over_envelope, 1e-9);  // within the decaying envelope
  std::printf("[ servicer POSE goal 0.1 rad ] capture t = %.3f s  end t = %.3f s  max |e_R - e0 g| %.3e rad  "
              "off axis %.3e rad  |e_R(end)|/|e0| %.3e  min sigma(RP)/|R| %.4f\n",
              s.capture_time, rows.rows.back().t, worst_dev, worst_off_axis, last_ratio, s.min_reaction_sigma);
}

// LSEI on the 7-joint servicer (POSITION, XYZ) with joint acceleration bounds that bind during the approach:
// the run captures, the bounds_active event appears, every row's ddq (from the integrated dynamics) stays
// within the bounds, and while the bounds still allow T = 0 (no reaction_raised in force) the reaction from the
// integrated accelerations stays round-off (and where it is in force the reaction is real).
TEST(SpatialCapture, ServicerLseiCapturesWithActiveAccelerationBounds) {
  CAPTURE_RELEASE_STAGE_ONLY();
  SpatialScenario sc = servicer_capture(SolverKind::kLSEI);
  const double qdd_bound = kServicerQddBound;  // [rad/s^2] every joint
  for (JointLimits& L : sc.limits) L.qdd_min = -qdd_bound, L.qdd_max = qdd_bound;
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  bool bounds_active_seen = false;
  int raised_events = 0;
  for (const Event& e : s.events) {
    bounds_active_seen |= e.kind == EventKind::kBoundsActive;
    raised_events += e.kind == EventKind::kReactionRaised;
  }
  EXPECT_TRUE(bounds_active_seen);
  // Whether reaction_raised is in force at t: the last raised / restored edge at or before t (events are stamped
  // at the step's time, rows are steps).
  auto in_force = [&](double t, EventKind on, EventKind off) {
    bool active = false;
    for (const Event& e : s.events) {
      if (e.t > t) break;
      if (e.kind == on) active = true;
      if (e.kind == off) active = false;
    }
    return active;
  };
  auto raised_at = [&](double t) { return in_force(t, EventKind::kReactionRaised, EventKind::kReactionRestored); };
  double worst_excess = 0.0, max_T_free = 0.0, max_T_raised = 0.0, max_ddq = 0.0;
  int free_rows = 0, bound_free_rows = 0;  // rows without reaction_raised; of them, with the bounds active
  for (const SpatialSample& r : rows.rows) {
    worst_excess = std::max(worst_excess, r.ddq.cwiseAbs().maxCoeff() - qdd_bound);
    max_ddq = std::max(max_ddq, r.ddq.cwiseAbs().maxCoeff());
    const double T = r.reaction_moment.norm();
    if (raised_at(r.t)) {
      max_T_raised = std::max(max_T_raised, T);
    } else {
      max_T_free = std::max(max_T_free, T);
      ++free_rows;
      bound_free_rows += in_force(r.t, EventKind::kBoundsActive, EventKind::kBoundsInactive);
    }
  }
  EXPECT_LE(worst_excess, 1e-9);  // [rad/s^2] within the bounds
  EXPECT_GT(max_ddq, 0.999 * qdd_bound);  // and they bind
  EXPECT_GT(free_rows, 0);
  // With one redundant joint (n - k - r = 7 - 3 - 3) a binding bound leaves no freedom for T = 0: the raised
  // reaction is real, and the rows where the bounds bind without it (bound_free_rows) are few.
  EXPECT_GE(raised_events, 1);
  EXPECT_GT(max_T_raised, 1.0);  // [N m]
  EXPECT_LE(max_T_free, 1e-8);    // [N m]
  double max_T_rows = 0.0;
  EXPECT_LE(reaction_recomputed_error(sc.model, rows.rows, max_T_rows), 1e-9 * std::max(1.0, max_T_rows));
  std::printf("[ servicer LSEI +-%.2f rad/s^2 ] capture t = %.3f s  max |ddq| %.4f  rows %zu (%d free of "
              "reaction_raised, %d of them bounded, %d raised edges)  max |T| free %.3e raised %.3e N m  min sigma(RP)/|R| %.4f\n",
              qdd_bound, s.capture_time, max_ddq, rows.rows.size(), free_rows, bound_free_rows, raised_events, max_T_free,
              max_T_raised, s.min_reaction_sigma);
}

// A joint whose acceleration bounds cross names its URDF joint: at the row's state (stage 1) and inside an
// RK4 stage (stages 2-4). shoulder_pitch (joint 2) moves at 1 rad/s toward its upper limit with |qdd| <= 1:
// at a gap of 0 the position bound asks qdd <= -2 qd / h = -2000 at t = 0; at a gap a hair over h qd the
// row's upper bound is ~0 (feasible) and stage 2, half a step on, asks qdd <= -qd / h - qdd_1 ~ -1000.
TEST(SpatialCapture, CrossingBoundsNameTheUrdfJointInEveryStage) {
  for (double gap : {0.0, 1.000001e-3}) {
    SpatialScenario sc = servicer_capture(SolverKind::kLSEI);
    const int j = 1;  // shoulder_pitch
    sc.v0[6 + j] = 1.0;  // [rad/s]
    sc.limits[j].qdd_min = -1.0, sc.limits[j].qdd_max = 1.0;  // the other joints unbounded
    sc.limits[j].q_max = sc.q0[7 + j] + gap;
    spatial::SpatialSimulator sim(sc);
    SpatialRows rows;
    const spatial::SpatialSummary& s = sim.run(rows);
    ASSERT_EQ(s.outcome, Outcome::kFailed) << "gap " << gap;
    const std::string why = s.failure.data();
    EXPECT_NE(why.find("bounds of joint 'shoulder_pitch' cross"), std::string::npos) << why;
    EXPECT_EQ(why.find("inside an integrator stage") != std::string::npos, gap > 0.0) << why;
    EXPECT_EQ(s.final_time, 0.0) << why;
  }
}

TEST(SpatialCapture, ParametricRefusesARobotThatIsNotAPlanarChain) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  sc.method = spatial::SpatialMethod::kParametric;
  sc.task = spatial::TaskKind::kPositionXY;
  sc.reaction_axes = spatial::ReactionAxes::kZ;
  spatial::SpatialSimulator sim(sc);
  EXPECT_EQ(sim.summary().outcome, Outcome::kFailed);
  EXPECT_NE(std::string(sim.summary().failure.data()).find("PARAMETRIC needs a planar serial chain (all joint axes along z)"),
            std::string::npos)
      << sim.summary().failure.data();
  EXPECT_EQ(sim.summary().steps, 0);
}

TEST(SpatialCapture, TooFewJointsFailsAtConstruction) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  sc.task = spatial::TaskKind::kPose;  // k = 6, r = 3: LSE needs 9 joints, the servicer has 7
  spatial::SpatialSimulator sim(sc);
  EXPECT_EQ(sim.summary().outcome, Outcome::kFailed);
  EXPECT_NE(std::string(sim.summary().failure.data()).find("needs at least 9 joints"), std::string::npos)
      << sim.summary().failure.data();
}


// ---------------------------------------------------------------------------------------------------------------
// The grasp frame of a moving, tumbling target.

/// The index of the first row at or after t (rows.size() when none).
std::size_t first_row_at(const std::vector<SpatialSample>& rows, double t) {
  std::size_t i = 0;
  while (i < rows.size() && rows[i].t < t) ++i;
  return i;
}

/// A whole run, its rows and a workspace for the independent kinematics of the checks.
struct Ran {
  explicit Ran(const SpatialScenario& sc) : sim(sc), ws(sc.model) { sim.run(rows); }
  SpatialRows rows;
  spatial::SpatialSimulator sim;
  spatial::SpatialWorkspace ws;
};


/// The end-effector frame's state at a row's (q, v), from forward_kinematics and the frame's placement (not the
/// run loop's generalized_jacobian / rhs path).
struct FrameState {
  Vector3d position, velocity, omega;
  Eigen::Quaterniond orientation;
};
FrameState frame_state(const SpatialScenario& sc, const SpatialSample& r, spatial::SpatialWorkspace& ws) {
  const int n = sc.model.n;
  spatial::VecQ q(7 + n);
  q << r.base_position, r.base_quat, r.q;
  spatial::VecV v(6 + n);
  v << r.base_velocity, r.base_omega, r.dq;
  spatial::forward_kinematics(sc.model, q, v, ws);
  const spatial::Frame& f = sc.model.frames[sc.ee_frame];
  const spatial::PointState p = spatial::frame_point(sc.model, ws, sc.ee_frame, sc.ee_offset);
  return {p.position, p.velocity, ws.v_body[f.body].head<3>(),
          Eigen::Quaterniond(ws.X_world[f.body].R * f.X_body.R * sc.ee_rotation).normalized()};
}
/// [rad] the angle between two orientations by Eigen's AngleAxis (not orientation_error).
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a * b.conjugate()).angle() > std::numbers::pi
             ? 2 * std::numbers::pi - Eigen::AngleAxisd(a * b.conjugate()).angle()
             : Eigen::AngleAxisd(a * b.conjugate()).angle();
}
struct FrameErrors {
  double pos, vel, rot, wrot;
};
FrameErrors frame_errors(const SpatialScenario& sc, const SpatialSample& r, spatial::SpatialWorkspace& ws) {
  const FrameState f = frame_state(sc, r, ws);
  const spatial::GraspState g = sc.target.grasp(r.t);
  return {(f.position - g.position).norm(), (f.velocity - g.velocity).norm(), angle_between(f.orientation, g.orientation),
          (f.omega - g.omega).norm()};
}

/// The dual-arm servicer (14 joints) at its open-loop scenario's joints, the left tip on a POSE task; the target
/// tumbles at 0.07 rad/s about a tilted axis and drifts; its grasp point is 0.25 m from the body origin, at t = 0
/// 0.11 m from the tip, its grasp frame 0.15 rad from the tip's frame.
SpatialScenario dual_arm_tumbling(SolverKind kind) {
  SpatialScenario s;
  s.name = "dual_arm_tumbling";
  s.model = load_robot("dual_arm_servicer.urdf");
  const int n = s.model.n;
  s.q0.setZero(7 + n);
  s.q0[3] = 1.0;
  s.q0.tail(n) << 0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0, 0.0, -0.5, 0.0, 1.0, 0.0, -0.5, 0.0;
  s.v0.setZero(6 + n);
  s.ee_frame = s.model.find_frame("left_tool_tip");
  s.method = spatial::SpatialMethod::kFreeShape;
  s.task = spatial::TaskKind::kPose;
  s.reaction_axes = spatial::ReactionAxes::kXYZ;
  spatial::SpatialWorkspace ws(s.model);
  spatial::forward_kinematics(s.model, s.q0, s.v0, ws);
  const Vector3d ee0 = spatial::frame_point(s.model, ws, s.ee_frame, Vector3d::Zero()).position;
  const Eigen::Quaterniond q_ee0 = ee_orientation(s, s.q0);
  const Vector3d p_g0 = ee0 + Vector3d(0.08, -0.05, 0.06);  // [m] grasp point at t = 0
  const Eigen::Quaterniond q_g0 = Eigen::Quaterniond(Eigen::AngleAxisd(0.15, Vector3d(0.3, 0.8, -0.5).normalized())) * q_ee0;
  const Vector3d r_g0 = 0.25 * Vector3d(0.4, 0.7, -0.2).normalized();  // [m] body origin -> grasp point, world, t = 0
  s.target.orientation0 = Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Vector3d(1.0, 0.3, -0.2).normalized()));
  s.target.position0_world = p_g0 - r_g0;
  s.target.velocity_world = Vector3d(0.005, -0.003, 0.002);
  s.target.omega_world = 0.07 * Vector3d(0.3, -0.5, 0.8).normalized();
  s.target.grasp_position_body = s.target.orientation0.conjugate() * r_g0;
  s.target.grasp_orientation_body = s.target.orientation0.conjugate() * q_g0;
  s.solver.kind = kind;
  s.solver.reaction_sigma_threshold = 0.01;  // the scenario layer's URDF default
  s.limits.assign(n, JointLimits{});
  s.sim.dt = 1e-3;
  s.sim.duration = 8.0;
  s.sim.output_rate = 0;  // a row at every step: the capture row is one
  return s;
}

// (a) Tumbling target, dual-arm servicer, POSE free-shape LSE, reaction XYZ (14 >= 6 + 3): captured within the
// four tolerances (checked here from the rows' states by frame kinematics against target.grasp), held, the
// reaction at round-off, the base still, the right arm's joints in the redundancy; the rows' POSE columns.
TEST(SpatialCapture, DualArmLseCapturesATumblingTargetWithoutReaction) {
  SpatialScenario sc = dual_arm_tumbling(SolverKind::kLSE);
  sc.capture.hold = 4.0;  // [s] long enough for the transient to die (exp(-2.5 t), t ~ 6 s)
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  const auto& rows = run.rows;
  spatial::SpatialWorkspace& ws = run.ws;
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  // The grasp point's centripetal acceleration is fed forward: the tracking error decays to round-off instead of
  // settling at the PD's steady-state lag |a_g| / kp (1.6e-4 m here), or twice that with the sign flipped.
  const FrameErrors e_end = frame_errors(sc, rows.rows.back(), ws);
  const double lag = sc.target.grasp(rows.rows.back().t).acceleration.norm() / sc.capture.kp;  // [m]
  EXPECT_GT(lag, 1e-4);
  EXPECT_LE(e_end.pos, 0.01 * lag);
  EXPECT_LE(e_end.rot, 1e-6);  // [rad] the rotation rows track omega_grasp (alpha_grasp = 0: no lag)
  const CaptureOptions& c = sc.capture;
  // (b) The capture row, independently: all four errors within tolerance; the row before, some not.
  const std::size_t ic = first_row_at(rows.rows, s.capture_time);
  ASSERT_LT(ic, rows.rows.size());
  ASSERT_GT(ic, 0u);
  EXPECT_EQ(rows.rows[ic].t, s.capture_time);
  const FrameErrors ec = frame_errors(sc, rows.rows[ic], ws), eb = frame_errors(sc, rows.rows[ic - 1], ws);
  EXPECT_LE(ec.pos, c.position_tolerance);
  EXPECT_LE(ec.vel, c.velocity_tolerance);
  EXPECT_LE(ec.rot, c.orientation_tolerance);
  EXPECT_LE(ec.wrot, c.angular_velocity_tolerance);
  EXPECT_TRUE(eb.pos > c.position_tolerance || eb.vel > c.velocity_tolerance || eb.rot > c.orientation_tolerance ||
              eb.wrot > c.angular_velocity_tolerance);
  EXPECT_NEAR(s.capture_orientation_error, ec.rot, 1e-12);
  EXPECT_NEAR(s.capture_angular_velocity_error, ec.wrot, 1e-12);
  // The hold: every row from capture on within the bands (twice the tolerances), the last one too.
  double hold_rot = 0.0, hold_wrot = 0.0, worst_col = 0.0, min_quat_dot = 1.0;
  for (std::size_t i = 0; i < rows.rows.size(); ++i) {
    const SpatialSample& r = rows.rows[i];
    const FrameErrors e = frame_errors(sc, r, ws);
    if (i >= ic) {
      EXPECT_LE(e.pos, 2 * c.position_tolerance) << "t = " << r.t;
      EXPECT_LE(e.rot, 2 * c.orientation_tolerance) << "t = " << r.t;
      hold_rot = std::max(hold_rot, e.rot);
      hold_wrot = std::max(hold_wrot, e.wrot);
    }
    // The row's columns against the independent values.
    const spatial::GraspState g = sc.target.grasp(r.t);
    const FrameState f = frame_state(sc, r, ws);
    const Eigen::Quaterniond qe(r.ee_quat[0], r.ee_quat[1], r.ee_quat[2], r.ee_quat[3]);
    const Eigen::Quaterniond qt(r.target_quat[0], r.target_quat[1], r.target_quat[2], r.target_quat[3]);
    for (double d : {(r.target_position - g.position).norm(), (r.target_velocity - g.velocity).norm(),
                     (r.target_omega - g.omega).norm(), (r.ee_omega - f.omega).norm(), angle_between(qe, f.orientation),
                     angle_between(qt, g.orientation), std::abs(r.err_pos - e.pos), std::abs(r.err_vel - e.vel),
                     std::abs(r.err_rot - e.rot), std::abs(r.err_wrot - e.wrot), std::abs(r.ee_quat.norm() - 1),
                     std::abs(r.target_quat.norm() - 1)})
      worst_col = std::max(worst_col, d);
    if (i > 0) {
      min_quat_dot = std::min(min_quat_dot, r.ee_quat.dot(rows.rows[i - 1].ee_quat));
      min_quat_dot = std::min(min_quat_dot, r.target_quat.dot(rows.rows[i - 1].target_quat));
    }
  }
  EXPECT_LE(worst_col, 1e-12);
  EXPECT_GT(min_quat_dot, 0.99);  // the sign is continuous (a flip would give ~ -1)
  EXPECT_NEAR(s.hold_max_orientation_error, hold_rot, 1e-12);
  EXPECT_NEAR(s.hold_max_angular_velocity_error, hold_wrot, 1e-12);
  // The grasp point moved on its tumbling path (not a straight line): the capture is of a rotating frame.
  const spatial::GraspState g_end = sc.target.grasp(rows.rows.back().t);
  EXPECT_GT((g_end.velocity - sc.target.velocity_world).norm(), 0.01);  // [m/s] omega x R r_g
  // Reactionless.
  double max_T_rows = 0.0;
  EXPECT_LE(reaction_recomputed_error(sc.model, rows.rows, max_T_rows), 1e-9);
  EXPECT_LE(s.max_abs_reaction_torque, 1e-9);  // [N m] every integrator stage
  EXPECT_LE(s.base_attitude_drift, 1e-9);      // [rad]
  // The right arm, with no task of its own, moves: its joints are in the redundancy.
  const double right_dq = s.max_abs_dq.tail(7).maxCoeff();
  EXPECT_GT(right_dq, 1e-3);  // [rad/s]
  std::printf("[ dual-arm tumbling POSE LSE ] final |e| %.2e m (PD lag without feed-forward %.2e m) |e_R| %.2e rad\n",
              e_end.pos, lag, e_end.rot);
  std::printf("[ dual-arm tumbling POSE LSE ] capture t = %.3f s  errors at capture %.2e m %.2e m/s %.2e rad "
              "%.2e rad/s  max|T| = %.3e N m  base angle %.3e rad  right arm max|dq| %.3e rad/s  min sigma(RP)/|R| "
              "%.4f\n",
              s.capture_time, ec.pos, ec.vel, ec.rot, ec.wrot, s.max_abs_reaction_torque, s.base_attitude_drift,
              right_dq, s.min_reaction_sigma);
}

// (a) Its LS twin: the task is met (captured) but the reaction is not zeroed.
TEST(SpatialCapture, DualArmLsCapturesATumblingTargetAndTurnsTheBase) {
  const SpatialScenario sc = dual_arm_tumbling(SolverKind::kLS);
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  const auto& rows = run.rows;
  spatial::SpatialWorkspace& ws = run.ws;
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  const FrameErrors e = frame_errors(sc, rows.rows.back(), ws);
  EXPECT_LE(e.pos, 2 * sc.capture.position_tolerance);
  EXPECT_LE(e.rot, 2 * sc.capture.orientation_tolerance);
  double max_T_rows = 0.0;
  EXPECT_LE(reaction_recomputed_error(sc.model, rows.rows, max_T_rows), 1e-9 * std::max(1.0, max_T_rows));
  EXPECT_GT(s.max_abs_reaction_torque, 1e-3);  // [N m]
  EXPECT_GT(s.base_attitude_drift, 1e-6);      // [rad]
  std::printf("[ dual-arm tumbling POSE LS ] capture t = %.3f s  max|T| = %.3e N m  base angle %.3e rad\n",
              s.capture_time, s.max_abs_reaction_torque, s.base_attitude_drift);
}

// (c) servicer_7dof, free-shape LSE, POSITION: the drifting target's grasp point 0.22 m from its body origin,
// the body turned (not tumbling): the tip captures the grasp point c0 + v t + R0 r_g (not the body origin).
TEST(SpatialCapture, ServicerLseCapturesAnOffsetGraspPoint) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  const Vector3d p_g0 = sc.target.position0_world;  // the grasp point where the plain test's target was
  sc.target.orientation0 = Eigen::Quaterniond(Eigen::AngleAxisd(0.9, Vector3d(0.2, -0.6, 0.77).normalized()));
  sc.target.grasp_position_body = Vector3d(0.12, -0.15, 0.1);  // |r_g| = 0.22 m
  sc.target.grasp_orientation_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Vector3d::UnitX()));  // unused (POSITION)
  sc.target.position0_world = p_g0 - sc.target.orientation0 * sc.target.grasp_position_body;
  sc.sim.duration = 8.0;
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  const auto& rows = run.rows;
  spatial::SpatialWorkspace& ws = run.ws;
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  const SpatialSample& last = rows.rows.back();
  const FrameState f = frame_state(sc, last, ws);
  const Eigen::Matrix3d R0 = sc.target.orientation0.toRotationMatrix();
  const Vector3d grasp = sc.target.position0_world + last.t * sc.target.velocity_world + R0 * sc.target.grasp_position_body;
  EXPECT_LE((f.position - grasp).norm(), 2 * sc.capture.position_tolerance);
  EXPECT_LE((f.velocity - sc.target.velocity_world).norm(), 2 * sc.capture.velocity_tolerance);
  EXPECT_GT((f.position - sc.target.position(last.t)).norm(), 0.2);  // not the body origin
  EXPECT_LE(s.max_abs_reaction_torque, 1e-8);  // [N m]
  EXPECT_LE(s.base_attitude_drift, 1e-9);      // [rad]
  std::printf("[ servicer LSE offset grasp ] capture t = %.3f s  final |e| %.2e m  max|T| = %.3e N m  base angle "
              "%.3e rad\n", s.capture_time, (f.position - grasp).norm(), s.max_abs_reaction_torque, s.base_attitude_drift);
}

// A tumbling target with PARAMETRIC fails at construction, naming capture.method.
TEST(SpatialCapture, ParametricRefusesATumblingTarget) {
  SpatialScenario sc = dual_arm_tumbling(SolverKind::kLSE);
  sc.method = spatial::SpatialMethod::kParametric;
  spatial::SpatialSimulator sim(sc);
  EXPECT_EQ(sim.summary().outcome, Outcome::kFailed);
  EXPECT_NE(std::string(sim.summary().failure.data()).find("capture.method PARAMETRIC needs a target that does not tumble"),
            std::string::npos)
      << sim.summary().failure.data();
  EXPECT_EQ(sim.summary().steps, 0);
}


// PARAMETRIC in 3D (plan3d.h): the servicer's tip on the half circle in the plane of the target line and the
// start, POSITION, reaction XYZ. Before t_capture the tip tracks the plan (checked against evaluate()), at
// t_capture it meets the grasp point with its velocity (captured at once, within tolerance); LSE keeps the base
// still, the LS twin turns it.
SpatialScenario servicer_parametric(SolverKind kind) {
  SpatialScenario s = servicer_capture(kind);
  s.name = "servicer_parametric";
  s.method = spatial::SpatialMethod::kParametric;
  s.q0.tail(7) << 0.0, 1.0, 0.0, -1.8, 0.0, 0.8, 0.0;  // scenarios/spatial/servicer_7dof_free_shape_lse_position.json
  s.target.position0_world = Vector3d(0.714, 0.1, 2.472);
  s.target.velocity_world = Vector3d(-0.01, 0.005, 0.004);
  s.sim.duration = 20.0;
  return s;
}

TEST(SpatialCapture, ServicerParametric3dLseTracksThePlanWithoutReaction) {
  const SpatialScenario sc = servicer_parametric(SolverKind::kLSE);
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  const auto& rows = run.rows;
  spatial::SpatialWorkspace& ws = run.ws;
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  const spatial::CapturePlan3& plan = run.sim.plan3();
  EXPECT_TRUE(s.captured);
  EXPECT_TRUE(s.held);
  // The plan meets the grasp point with its velocity at t_capture; the errors enter the tolerances a little
  // before (the profile's relative speed falls to 0 there).
  EXPECT_LE(s.capture_time, plan.arc.t_capture);
  EXPECT_GT(s.capture_time, plan.arc.t_capture - 1.0);
  double worst_track = 0.0, at_capture_pos = kInf, at_capture_vel = kInf;
  for (const SpatialSample& r : rows.rows) {
    if (r.t > plan.arc.t_capture) {
      const FrameState f = frame_state(sc, r, ws);  // the first row after t_capture (rows every 0.01 s)
      at_capture_pos = (f.position - sc.target.grasp(r.t).position).norm();
      at_capture_vel = (f.velocity - sc.target.grasp(r.t).velocity).norm();
      break;
    }
    const FrameState f = frame_state(sc, r, ws);
    worst_track = std::max(worst_track, (f.position - spatial::evaluate(plan, sc.target, r.t).x).norm());
  }
  EXPECT_LE(at_capture_pos, 1e-6);  // [m]
  EXPECT_LE(at_capture_vel, 1e-5);  // [m/s]
  EXPECT_LE(worst_track, 1e-6);  // [m] the tip on the plan
  EXPECT_LE(s.max_abs_reaction_torque, 1e-9);  // [N m]
  EXPECT_LE(s.base_attitude_drift, 1e-9);      // [rad]
  std::printf("[ servicer PARAMETRIC 3D LSE ] t_capture (plan) %.3f s  captured t = %.3f s  max |x - x_ref| %.2e m  "
              "just after t_capture |e| %.2e m |e_dot| %.2e m/s  max|T| %.3e N m  base angle %.3e rad\n",
              plan.arc.t_capture, s.capture_time, worst_track, at_capture_pos, at_capture_vel, s.max_abs_reaction_torque, s.base_attitude_drift);
}

TEST(SpatialCapture, ServicerParametric3dLsTurnsTheBase) {
  const SpatialScenario sc = servicer_parametric(SolverKind::kLS);
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  EXPECT_GT(s.max_abs_reaction_torque, 1e-3);  // [N m]
  std::printf("[ servicer PARAMETRIC 3D LS ] captured t = %.3f s  max|T| %.3e N m  base angle %.3e rad\n",
              s.capture_time, s.max_abs_reaction_torque, s.base_attitude_drift);
}

// PARAMETRIC POSE on the dual-arm servicer (a drifting target that does not tumble): the orientation follows the
// plan's slerp and ends on the grasp frame (checked independently at the capture row).
TEST(SpatialCapture, DualArmParametricPoseReachesTheGraspFrame) {
  SpatialScenario sc = dual_arm_tumbling(SolverKind::kLSE);
  sc.method = spatial::SpatialMethod::kParametric;
  sc.target.omega_world.setZero();
  sc.target.velocity_world = Vector3d(-0.01, 0.006, 0.004);
  sc.target.position0_world += Vector3d(0.05, 0.0, 0.0);
  sc.sim.duration = 20.0;
  sc.sim.dt = 2e-3;  // [s] a 10 s run of 14 joints: half the steps
  Ran run(sc);
  const spatial::SpatialSummary& s = run.sim.summary();
  const auto& rows = run.rows;
  spatial::SpatialWorkspace& ws = run.ws;
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  const spatial::CapturePlan3& plan = run.sim.plan3();
  const std::size_t ic = first_row_at(rows.rows, s.capture_time);
  ASSERT_LT(ic, rows.rows.size());
  const FrameErrors ec = frame_errors(sc, rows.rows[ic], ws);
  EXPECT_LE(ec.rot, sc.capture.orientation_tolerance);
  EXPECT_LE(ec.wrot, sc.capture.angular_velocity_tolerance);
  double worst_rot = 0.0;
  for (const SpatialSample& r : rows.rows) {
    if (r.t > plan.arc.t_capture) break;
    worst_rot = std::max(worst_rot, angle_between(frame_state(sc, r, ws).orientation, spatial::evaluate(plan, sc.target, r.t).q));
  }
  EXPECT_LE(worst_rot, 1e-6);  // [rad] on the slerp
  EXPECT_LE(s.max_abs_reaction_torque, 1e-9);
  // The slerp's rate at the end of the arc (lambda' = sdot / s_T > 0 there: the reference's angular velocity
  // steps to the grasp frame's 0 at t_capture, and the free-shape rows take that step up after it).
  const double w_ref_end = spatial::evaluate(plan, sc.target, plan.arc.t_capture - 1e-9).omega.norm();
  std::printf("[ dual-arm PARAMETRIC POSE LSE ] t_capture (plan) %.3f s  captured t = %.3f s  |e_R| at capture %.2e rad"
              "  max |angle to q_ref| %.2e rad  |w_ref(t_capture-)| %.2e rad/s  max|T| %.3e N m\n",
              plan.arc.t_capture, s.capture_time, ec.rot, worst_rot, w_ref_end, s.max_abs_reaction_torque);
}

// The early "unreachable" rule (core/reach_check.h) in both engines. The shipped planar case
// scenarios/unreachable_far_line_free_shape_lse.json (the target on a line 3 m out, beyond the arm's
// free-floating reach of 2.65 m about the system CoM) fails at t = 0 in the planar engine; its spatial twin
// on paper_planar.urdf fails the same way, at the same time, with the same figures (the annulus of the
// spatial virtual workspace is the planar one).
Scenario unreachable_planar() {
  Scenario p = paper_case(0.0, CaptureMethod::kFreeShape, SolverKind::kLSE);
  p.name = "unreachable_far_line";
  p.target.position0_world = Vector2d(0.65, 3.0);
  p.target.heading = 0.0;
  p.target.speed = 0.1;
  p.capture.max_ee_acceleration = 2.0;
  p.sim.duration = 20.0;
  return p;
}

TEST(SpatialCapture, UnreachableTargetFailsInBothEnginesAlike) {
  const Scenario p = unreachable_planar();
  PlanarRows pr;
  Simulator psim(p);
  const Summary ps = psim.run(pr);
  ASSERT_EQ(ps.outcome, Outcome::kFailed);
  const std::string pf = ps.failure.data();
  EXPECT_EQ(pf.rfind("unreachable: the target stays outside the free-floating workspace until the run ends", 0), 0u) << pf;

  const SpatialModel model = load_robot("paper_planar.urdf");
  SpatialRows sr;
  spatial::SpatialSimulator ssim(to_spatial_twin(p, model));
  const spatial::SpatialSummary ss = ssim.run(sr);
  ASSERT_EQ(ss.outcome, Outcome::kFailed) << "the spatial engine chased an unreachable target";
  EXPECT_EQ(std::string(ss.failure.data()), pf);  // the same figures, printed to 4 digits
  EXPECT_EQ(ss.final_time, ps.final_time);

  // Independently: the target's distance from the system CoM never comes within reach plus the base offset.
  // The system starts at rest, so its CoM stays where it starts.
  const VirtualWorkspace vw = virtual_workspace(p.model);
  Workspace ws = make_workspace(p.model);
  VecX pos(p.model.nv()), vel = VecX::Zero(p.model.nv());
  pos << p.initial.base_pose, p.initial.q;
  forward_kinematics(p.model, ws, pos, vel);
  const Vector2d com = system_com(p.model, ws);
  double dmin = 1e9;
  for (double t = 0.0; t <= p.sim.duration; t += 0.01) dmin = std::min(dmin, (p.target.position(t) - com).norm());
  EXPECT_GT(dmin, vw.r_max + vw.w0_base.norm());
}

// 3-D: the servicer with its target 6 m away and leaving fails at t = 0, naming the reach; the same run with
// the target at hand captures (the rule does not refuse what the arm can reach).
TEST(SpatialCapture, UnreachableTargetFailsInThreeDimensions) {
  SpatialScenario sc = servicer_capture(SolverKind::kLSE);
  sc.capture.max_ee_acceleration = 2.0;
  {
    SpatialRows rows;
    spatial::SpatialSimulator sim(sc);
    const spatial::SpatialSummary& s = sim.run(rows);
    EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
    EXPECT_TRUE(s.captured);
  }
  sc.target.position0_world += Vector3d(6.0, 0.0, 0.0);
  sc.target.velocity_world = Vector3d(0.05, 0.0, 0.0);
  SpatialRows rows;
  spatial::SpatialSimulator sim(sc);
  const spatial::SpatialSummary& s = sim.run(rows);
  ASSERT_EQ(s.outcome, Outcome::kFailed);
  EXPECT_EQ(std::string(s.failure.data()).rfind("unreachable: the target stays outside", 0), 0u) << s.failure.data();
  EXPECT_EQ(s.final_time, 0.0);
  // The shell, independently of the rule: the target is farther from the system CoM than reach + base offset.
  spatial::EndEffectorFrame eef;
  eef.frame = sc.ee_frame;
  spatial::ReachShell shell;
  std::array<char, 200> why{};
  ASSERT_TRUE(spatial::free_floating_shell(sc.model, eef, shell, why)) << why.data();
  spatial::SpatialWorkspace ws(sc.model);
  const Vector3d com = spatial::system_com(sc.model, sc.q0, ws);
  EXPECT_GT((sc.target.position0_world - com).norm(), shell.r_max + shell.w0_base.norm());
}

}  // namespace
}  // namespace capture
