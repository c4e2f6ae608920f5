// The grasp (capture.grasp_model, core/spatial/grasp.h): the RIGID weld's
// impulse against the composite body of two free rigid bodies, the weld on
// the 7-DOF servicer against momentum() and the mass matrix, the welded stack
// over a run against the momentum of robot plus target body rebuilt from the
// rows, a grasp that fails its force limit, and the fields' rules.
#include <algorithm>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/spatial/dynamics.h"
#include "core/spatial/grasp.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_robot.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

using spatial::Momentum;
using spatial::RigidBodyState;
using spatial::Vector6d;

RigidBodyState body(double mass, const Vector3d& moments, const Vector3d& axis, double angle, const Vector3d& com,
                    const Vector3d& v, const Vector3d& w) {
  RigidBodyState b;
  b.mass = mass;
  const Matrix3d Q = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  b.I_world = Q * moments.asDiagonal() * Q.transpose();
  b.com = com;
  b.velocity = v;
  b.omega = w;
  return b;
}

double rel(const Vector3d& a, const Vector3d& b) { return (a - b).norm() / std::max(1e-300, b.norm()); }

// Two free rigid bodies welded at a point: after the impulse both move as the composite body
// (v = P / M, w = I_c^-1 L about the composite centre of mass), and the energy lost is
// KE_before - KE_composite. Independent of the weld: the composite's inertia by the parallel axis theorem.
TEST(Grasp, TwoFreeRigidBodiesWeldIntoTheCompositeBody) {
  RigidBodyState A = body(300.0, Vector3d(40, 55, 70), Vector3d(1, 2, 3), 0.4, Vector3d(0.1, -0.2, 0.3),
                          Vector3d(0.02, -0.01, 0.005), Vector3d(0.01, 0.02, -0.03));
  RigidBodyState B = body(80.0, Vector3d(5, 7, 9), Vector3d(-1, 0.5, 2), 1.1, Vector3d(1.4, 0.3, 0.9),
                          Vector3d(-0.03, 0.02, 0.01), Vector3d(0.2, -0.1, 0.15));
  const Vector3d p(1.0, 0.1, 0.7);  // [m] the weld point
  const Momentum PA = spatial::body_momentum(A), PB = spatial::body_momentum(B);
  const Vector3d P = PA.linear + PB.linear, L = PA.angular + PB.angular;
  const double ke0 = spatial::body_kinetic_energy(A) + spatial::body_kinetic_energy(B);

  // The composite body.
  const double M = A.mass + B.mass;
  const Vector3d c = (A.mass * A.com + B.mass * B.com) / M;
  auto shift = [](double m, const Vector3d& d) { return Matrix3d(m * (d.squaredNorm() * Matrix3d::Identity() - d * d.transpose())); };
  const Matrix3d Ic = A.I_world + shift(A.mass, A.com - c) + B.I_world + shift(B.mass, B.com - c);
  const Vector3d v_c = P / M;
  const Vector3d L_c = L - c.cross(P);  // about the composite centre of mass
  const Vector3d w_c = Ic.inverse() * L_c;
  const double ke_c = 0.5 * M * v_c.squaredNorm() + 0.5 * w_c.dot(Ic * w_c);

  Vector6d Lambda;
  ASSERT_TRUE(spatial::weld_impulse(spatial::body_inverse_inertia_at(A, p), spatial::body_inverse_inertia_at(B, p),
                                    spatial::body_twist_at(A, p) - spatial::body_twist_at(B, p), Lambda));
  spatial::apply_body_impulse(A, p, Lambda);
  spatial::apply_body_impulse(B, p, -Lambda);

  const Momentum QA = spatial::body_momentum(A), QB = spatial::body_momentum(B);
  EXPECT_LE(rel(QA.linear + QB.linear, P), 1e-12);
  EXPECT_LE(rel(QA.angular + QB.angular, L), 1e-12);
  EXPECT_LE(rel(A.omega, w_c), 1e-10);
  EXPECT_LE(rel(B.omega, w_c), 1e-10);
  EXPECT_LE(rel(A.velocity, v_c + w_c.cross(A.com - c)), 1e-10);
  EXPECT_LE(rel(B.velocity, v_c + w_c.cross(B.com - c)), 1e-10);
  const double ke1 = spatial::body_kinetic_energy(A) + spatial::body_kinetic_energy(B);
  EXPECT_NEAR(ke1, ke_c, 1e-12 * ke0);
  EXPECT_GT(ke0 - ke1, 0.0);
  EXPECT_NEAR(ke0 - ke1, ke0 - ke_c, 1e-12 * ke0);
}

/// The servicer's state at a grasp: a posture, a moving base and joints, a target body near the gripper tip.
struct ServicerWeld {
  spatial::SpatialModel m = test::load_robot("servicer_7dof.urdf");
  spatial::VecQ q;
  spatial::VecV v;
  int frame = 0;
  RigidBodyState target;
  ServicerWeld() {
    q.setZero(m.nq());
    q.head<3>() = Vector3d(0.3, -0.2, 0.1);
    q.segment<4>(3) = Eigen::Vector4d(0.9, 0.1, -0.2, 0.3).normalized();
    q.tail(7) << 0.1, 1.0, -0.2, -1.8, 0.3, 0.8, -0.1;
    v.setZero(m.nv());
    v.head<6>() << 0.01, -0.02, 0.005, 0.003, -0.004, 0.002;
    v.tail(7) << 0.05, -0.03, 0.02, 0.04, -0.06, 0.01, 0.03;
    frame = m.find_frame("gripper_tip");
    spatial::SpatialWorkspace ws(m);
    spatial::forward_kinematics(m, q, v, ws);
    const Vector3d p = spatial::frame_point(m, ws, frame, Vector3d::Zero()).position;
    target = body(150.0, Vector3d(8, 12, 15), Vector3d(0.3, 1, -0.2), 0.8, p + Vector3d(0.2, -0.1, 0.35),
                  Vector3d(0.03, -0.02, 0.01), Vector3d(0.05, -0.08, 0.04));
  }
};

// The weld on a 7-DOF free-floating robot: the momentum of robot (momentum(), the composite-rigid-body
// sums) plus target is the same before and after to round-off; the relative twist is zero after; the
// robot's velocity jump is H^-1 J^T Lambda with no joint impulse (H dv - J^T Lambda = 0, all nv rows).
TEST(Grasp, WeldOnTheServicerConservesMomentumAndCancelsTheRelativeTwist) {
  ServicerWeld s;
  spatial::SpatialWorkspace ws(s.m), wk(s.m);
  const Momentum R0 = spatial::momentum(s.m, s.q, s.v, wk);
  const Momentum T0 = spatial::body_momentum(s.target);
  const double ke0 = spatial::kinetic_energy(s.m, s.q, s.v, wk) + spatial::body_kinetic_energy(s.target);
  const spatial::VecV v0 = s.v;
  const spatial::WeldResult w = spatial::weld(s.m, s.q, s.v, s.frame, Vector3d::Zero(), s.target, ws);
  ASSERT_TRUE(w.ok);
  EXPECT_GT(w.relative_twist.norm(), 0.05);  // a real jump
  const Momentum R1 = spatial::momentum(s.m, s.q, s.v, wk);
  const Momentum T1 = spatial::body_momentum(s.target);
  const Vector3d P0 = R0.linear + T0.linear, P1 = R1.linear + T1.linear;
  const Vector3d L0 = R0.angular + T0.angular, L1 = R1.angular + T1.angular;
  EXPECT_LE(rel(P1, P0), 1e-10) << "P0 " << P0.transpose() << " P1 " << P1.transpose();
  EXPECT_LE(rel(L1, L0), 1e-10) << "L0 " << L0.transpose() << " L1 " << L1.transpose();
  // The exchanged impulse is not small next to the momenta: the check has teeth.
  EXPECT_GT(w.impulse.tail<3>().norm(), 1e-2 * T0.linear.norm());

  // Relative twist at the weld point after: zero.
  spatial::forward_kinematics(s.m, s.q, s.v, wk);
  const spatial::PointState ee = spatial::frame_point(s.m, wk, s.frame, Vector3d::Zero());
  const Vector3d w_ee = wk.v_body[s.m.frames[s.frame].body].head<3>();
  const Vector6d Vt = spatial::body_twist_at(s.target, ee.position);
  EXPECT_LE((w_ee - Vt.head<3>()).norm(), 1e-13);
  EXPECT_LE((ee.velocity - Vt.tail<3>()).norm(), 1e-13);

  // Passive joints: H (v1 - v0) = J^T Lambda, every row (base and joints).
  spatial::mass_matrix(s.m, s.q, wk);
  spatial::Mat6V J;
  spatial::frame_jacobian(s.m, wk, s.frame, Vector3d::Zero(), J);
  const spatial::VecV resid = wk.H * (s.v - v0) - J.transpose() * w.impulse;
  EXPECT_LE(resid.norm(), 1e-12 * (J.transpose() * w.impulse).norm());

  // The energy lost, from the states.
  const double ke1 = spatial::kinetic_energy(s.m, s.q, s.v, wk) + spatial::body_kinetic_energy(s.target);
  EXPECT_NEAR(w.energy_before, ke0, 1e-13 * ke0);
  EXPECT_NEAR(w.energy_after, ke1, 1e-13 * ke0);
  EXPECT_GT(ke0 - ke1, 0.0);
  // Inelastic: the loss is 1/2 dV^T (G_r + G_t)^-1 dV = -1/2 dV . Lambda.
  EXPECT_NEAR(ke0 - ke1, -0.5 * w.relative_twist.dot(w.impulse), 1e-10 * ke0);
}

// The composite link (attach_to_link): the robot with the target added to its last body has, at the
// welded velocities, the momentum and kinetic energy of robot plus target.
TEST(Grasp, CompositeLinkCarriesTheTargetsMomentum) {
  ServicerWeld s;
  spatial::SpatialWorkspace ws(s.m);
  ASSERT_TRUE(spatial::weld(s.m, s.q, s.v, s.frame, Vector3d::Zero(), s.target, ws).ok);
  const Momentum R = spatial::momentum(s.m, s.q, s.v, ws), T = spatial::body_momentum(s.target);
  const double ke = spatial::kinetic_energy(s.m, s.q, s.v, ws) + spatial::body_kinetic_energy(s.target);
  spatial::forward_kinematics(s.m, s.q, ws);
  const int b = s.m.frames[s.frame].body;
  const spatial::Placement X = ws.X_world[b];
  spatial::SpatialModel c = s.m;
  spatial::attach_to_link(c.inertia[b], s.target.mass, X.R.transpose() * (s.target.com - X.p),
                          X.R.transpose() * s.target.I_world * X.R);
  spatial::SpatialWorkspace wc(c);
  const Momentum C = spatial::momentum(c, s.q, s.v, wc);
  EXPECT_LE(rel(C.linear, R.linear + T.linear), 1e-12);
  EXPECT_LE(rel(C.angular, R.angular + T.angular), 1e-12);
  EXPECT_NEAR(spatial::kinetic_energy(c, s.q, s.v, wc), ke, 1e-12 * ke);
}

/// Every row of a run.
struct Rows : spatial::SpatialSink {
  std::vector<spatial::SpatialSample> rows;
  std::vector<Event> events;
  void on_sample(const spatial::SpatialSample& s) override { rows.push_back(s); }
  void on_event(const Event& e) override { events.push_back(e); }
};

/// Robot (the model without the target: the URDF's) plus the target body from the row's body_* columns,
/// about the world origin, world frame.
Momentum stack_momentum(const spatial::SpatialScenario& sc, const spatial::SpatialSample& r, spatial::SpatialWorkspace& ws) {
  spatial::VecQ q(sc.model.nq());
  spatial::VecV v(sc.model.nv());
  q << r.base_position, r.base_quat, r.q;
  v << r.base_velocity, r.base_omega, r.dq;
  Momentum p = spatial::momentum(sc.model, q, v, ws);
  RigidBodyState b;
  b.mass = sc.target.inertial.mass;
  const Matrix3d R = Eigen::Quaterniond(r.body_quat[0], r.body_quat[1], r.body_quat[2], r.body_quat[3]).toRotationMatrix();
  b.I_world = R * sc.target.inertial.I_com_body * R.transpose();
  b.com = r.body_position;
  b.velocity = r.body_velocity;
  b.omega = r.body_omega;
  const Momentum t = spatial::body_momentum(b);
  p.linear += t.linear;
  p.angular += t.angular;
  return p;
}

spatial::SpatialScenario shipped(const std::string& rel) { return io::to_spatial(test::load_scenario(rel)); }

const Event* find(const std::vector<Event>& ev, EventKind k) {
  for (const Event& e : ev)
    if (e.kind == k) return &e;
  return nullptr;
}

// The shipped RIGID case: the weld at capture, then the stack (robot + target on the link) runs to the
// end of sim.duration; its momentum, rebuilt from every row with the URDF's robot and the body columns,
// stays what robot plus free target had before contact.
TEST(Grasp, RigidRunKeepsTheStackMomentumAcrossTheWeld) {
  const spatial::SpatialScenario sc = shipped("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  ASSERT_EQ(sc.grasp.model, spatial::GraspModel::kRigid);
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_TRUE(s.grasp.made);
  EXPECT_FALSE(s.grasp.lost);
  EXPECT_TRUE(s.held);
  EXPECT_NEAR(s.final_time, sc.sim.duration, 1e-9);  // the run goes on past the hold
  ASSERT_NE(find(sink.events, EventKind::kGrasped), nullptr);
  EXPECT_GT(s.grasp.energy_lost, 0.0);
  spatial::SpatialWorkspace ws(sc.model);
  const Momentum M0 = stack_momentum(sc, sink.rows.front(), ws);
  double dP = 0.0, dL = 0.0;
  int after = 0;
  for (const auto& r : sink.rows) {
    const Momentum M = stack_momentum(sc, r, ws);
    dP = std::max(dP, (M.linear - M0.linear).norm());
    dL = std::max(dL, (M.angular - M0.angular).norm());
    if (r.t > s.capture_time) ++after;
  }
  EXPECT_GT(after, 500);
  EXPECT_LE(dP, 1e-10 * M0.linear.norm()) << "|P| " << M0.linear.norm();
  EXPECT_LE(dL, 1e-10 * M0.angular.norm()) << "|L| " << M0.angular.norm();
  // Welded: the target's centre of mass keeps its place on the link; the grasp frame follows the end-effector
  // (the position error stays the one at capture, the velocity error is the rotation's w x d over < 1 mm).
  for (const auto& r : sink.rows)
    if (r.t > s.capture_time + 1e-9) {
      EXPECT_NEAR(r.err_pos, s.capture_position_error, 1e-12);
      EXPECT_LE(r.err_vel, 1e-4);
    }
  std::printf("[ figures ] |P| %.6g kg m/s, max |dP| %.3g; |L| %.6g kg m^2/s, max |dL| %.3g; energy lost %.6g J\n",
              M0.linear.norm(), dP, M0.angular.norm(), dL, s.grasp.energy_lost);
}

// After contact the end-effector's velocity relative to the base (base frame, rebuilt from the row's
// base and end-effector columns) decays as exp(-k_d (t - t_0)), every component: the task rows are
// a_ee_rel = -k_d v_ee_rel (capture.post_contact_damping).
TEST(Grasp, PostContactDampingStopsTheEndEffectorRelativeToTheBase) {
  const spatial::SpatialScenario sc = shipped("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_TRUE(s.grasp.made);
  const double kd = sc.grasp.post_contact_damping;
  auto v_rel = [](const spatial::SpatialSample& r) {
    const Matrix3d R = Eigen::Quaterniond(r.base_quat[0], r.base_quat[1], r.base_quat[2], r.base_quat[3]).toRotationMatrix();
    return Vector3d(R.transpose() * (r.ee_velocity - r.base_velocity - r.base_omega.cross(r.ee_position - r.base_position)));
  };
  const spatial::SpatialSample* r0 = nullptr;
  double worst = 0.0;
  int checked = 0;
  for (const auto& r : sink.rows) {
    if (r.t <= s.capture_time + 1e-9) continue;
    if (!r0) {
      r0 = &r;
      ASSERT_GT(v_rel(r).norm(), 1e-3);  // the end-effector still moves on the base at first
      continue;
    }
    const Vector3d expect = v_rel(*r0) * std::exp(-kd * (r.t - r0->t));
    worst = std::max(worst, (v_rel(r) - expect).norm() / v_rel(*r0).norm());
    ++checked;
  }
  EXPECT_GT(checked, 500);
  EXPECT_LE(worst, 1e-8);
  EXPECT_LE(v_rel(sink.rows.back()).norm(), 1e-3 * v_rel(*r0).norm());
  std::printf("[ figures ] |v_rel| %.4g m/s at t = %.4g s, %.3g at the end; max deviation from the exponential %.3g "
              "(relative)\n", v_rel(*r0).norm(), r0->t, v_rel(sink.rows.back()).norm(), worst);
}

// The same case with capture.grasp_max_force below the constraint force: grasp_lost, the target released,
// held false; after the release the target moves freely (its centre of mass at constant velocity) and
// the stack's momentum is still that of before the contact.
TEST(Grasp, AGraspOverItsForceLimitIsLost) {
  const spatial::SpatialScenario sc = shipped("spatial/servicer_7dof_rigid_grasp_force_limit_lse_position.json");
  ASSERT_TRUE(std::isfinite(sc.grasp.max_force));
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_TRUE(s.grasp.made);
  EXPECT_TRUE(s.grasp.lost);
  EXPECT_FALSE(s.held);
  const Event* lost = find(sink.events, EventKind::kGraspLost);
  ASSERT_NE(lost, nullptr);
  EXPECT_GT(lost->value, sc.grasp.max_force);
  EXPECT_GE(lost->t, s.capture_time);
  EXPECT_GT(s.grasp.peak_force, sc.grasp.max_force);
  spatial::SpatialWorkspace ws(sc.model);
  const Momentum M0 = stack_momentum(sc, sink.rows.front(), ws);
  const spatial::SpatialSample* first_free = nullptr;
  for (const auto& r : sink.rows) {
    const Momentum M = stack_momentum(sc, r, ws);
    EXPECT_LE((M.linear - M0.linear).norm(), 1e-10 * M0.linear.norm()) << r.t;
    EXPECT_LE((M.angular - M0.angular).norm(), 1e-10 * M0.angular.norm()) << r.t;
    if (r.t > lost->t + 1e-9) {
      if (!first_free) first_free = &r;
      EXPECT_LE((r.body_velocity - first_free->body_velocity).norm(), 1e-12) << r.t;
      EXPECT_EQ(r.grasp_force.norm(), 0.0);
    }
  }
  ASSERT_NE(first_free, nullptr);
  std::printf("[ figures ] grasp lost at t = %.6g s, |f| = %.6g N over %.6g N, peak %.6g N\n", lost->t, lost->value,
              sc.grasp.max_force, s.grasp.peak_force);
}

/// Kinetic energy of robot (the URDF's model) plus target body, and the spring's energy rebuilt from the row
/// (the rest pose from the engagement row), independently of the simulator's spring code.
struct CompliantEnergy {
  const spatial::SpatialScenario& sc;
  spatial::SpatialWorkspace ws{sc.model};
  Vector3d r_body = Vector3d::Zero();
  Matrix3d R_body = Matrix3d::Identity(), R_rel0 = Matrix3d::Identity();
  static Matrix3d R(const Eigen::Vector4d& q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix(); }
  explicit CompliantEnergy(const spatial::SpatialScenario& s) : sc(s) {}
  void engage(const spatial::SpatialSample& r) {  // at rest: the rest frame is the end-effector frame, grasp axes
    const Matrix3d Rt = R(r.body_quat), Rg = R(r.target_quat);
    r_body = Rt.transpose() * (r.ee_position - r.body_position);
    R_body = Rt.transpose() * Rg;
    R_rel0 = Rg.transpose() * R(r.ee_quat);
  }
  double kinetic(const spatial::SpatialSample& r) {
    spatial::VecQ q(sc.model.nq());
    spatial::VecV v(sc.model.nv());
    q << r.base_position, r.base_quat, r.q;
    v << r.base_velocity, r.base_omega, r.dq;
    const Matrix3d Rt = R(r.body_quat);
    const Matrix3d I = Rt * sc.target.inertial.I_com_body * Rt.transpose();
    return spatial::kinetic_energy(sc.model, q, v, ws) + 0.5 * sc.target.inertial.mass * r.body_velocity.squaredNorm() +
           0.5 * r.body_omega.dot(I * r.body_omega);
  }
  double spring(const spatial::SpatialSample& r) const {
    const Matrix3d Rt = R(r.body_quat), Rg = Rt * R_body;
    const Vector3d e = Rg.transpose() * (r.ee_position - (r.body_position + Rt * r_body));
    const Eigen::AngleAxisd aa(Rg.transpose() * R(r.ee_quat) * R_rel0.transpose());
    const Vector3d phi = aa.angle() * aa.axis();
    return 0.5 * e.dot(sc.grasp.stiffness.cwiseProduct(e)) + 0.5 * phi.dot(sc.grasp.angular_stiffness.cwiseProduct(phi));
  }
};

struct CompliantRun {
  double residual = 0.0;  ///< [J] |E(end) - E(engagement) - (actuator work - damper loss)|
  double exchanged = 0.0; ///< [J] |actuator work| + damper loss (the scale)
  double dP = 0.0, dL = 0.0, P = 0.0, L = 0.0;
  double peak_spring = 0.0;  ///< [J] largest spring energy over the rows
};

CompliantRun compliant_run(spatial::SpatialScenario sc) {
  sc.sim.output_rate = 0;  // every step a row
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  CompliantRun out;
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.grasp.made);
  EXPECT_FALSE(s.grasp.lost);
  CompliantEnergy E(sc);
  spatial::SpatialWorkspace ws(sc.model);
  const Momentum M0 = stack_momentum(sc, sink.rows.front(), ws);
  out.P = M0.linear.norm();
  out.L = M0.angular.norm();
  double E0 = 0.0;
  bool engaged = false;
  for (const auto& r : sink.rows) {
    const Momentum M = stack_momentum(sc, r, ws);
    out.dP = std::max(out.dP, (M.linear - M0.linear).norm());
    out.dL = std::max(out.dL, (M.angular - M0.angular).norm());
    if (!engaged && r.t >= s.grasp.time - 1e-12) {
      E.engage(r);
      E0 = E.kinetic(r);
      engaged = true;
    }
    if (engaged) out.peak_spring = std::max(out.peak_spring, E.spring(r));
  }
  const auto& last = sink.rows.back();
  const double E1 = E.kinetic(last) + E.spring(last);
  out.residual = std::abs(E1 - E0 - (s.grasp.actuator_work - s.grasp.damper_loss));
  out.exchanged = std::abs(s.grasp.actuator_work) + s.grasp.damper_loss;
  EXPECT_GT(s.grasp.damper_loss, 0.0);
  EXPECT_NEAR(s.grasp.energy_lost, s.grasp.damper_loss, 0.0);
  return out;
}

// COMPLIANT (the shipped dual-arm case, and the same with anisotropic gains): the stack's momentum from the
// rows stays that before contact; kinetic + spring energy (rebuilt from the rows) changes by the actuator work
// less the dampers' loss, to the integrator's order (dt 1 ms and 0.5 ms).
TEST(Grasp, CompliantConservesMomentumAndBalancesEnergy) {
  spatial::SpatialScenario sc = shipped("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  ASSERT_EQ(sc.grasp.model, spatial::GraspModel::kCompliant);
  sc.sim.duration = 5.0;
  for (bool anisotropic : {false, true}) {
    spatial::SpatialScenario c = sc;
    if (anisotropic) {
      c.grasp.stiffness = Vector3d(100.0, 300.0, 600.0);
      c.grasp.damping = Vector3d(10.0, 40.0, 5.0);
      c.grasp.angular_stiffness = Vector3d(20.0, 80.0, 40.0);
      c.grasp.angular_damping = Vector3d(2.0, 6.0, 1.0);
    }
    const CompliantRun a = compliant_run(c);
    c.sim.dt = 0.5e-3;
    const CompliantRun b = compliant_run(c);
    EXPECT_LE(a.dP, 1e-10 * a.P);
    EXPECT_LE(a.dL, 1e-10 * a.L);
    EXPECT_GT(a.peak_spring, 1e-3 * a.exchanged);  // the spring does work: the balance has teeth
    EXPECT_LE(a.residual, 1e-9 * a.exchanged);
    EXPECT_LE(b.residual, 1e-9 * b.exchanged);
    std::printf("[ figures ] %s: momentum drift %.3g of %.4g kg m/s, %.3g of %.4g kg m^2/s; energy residual %.3g J "
                "(dt 1 ms), %.3g J (0.5 ms) of %.4g J exchanged, peak spring energy %.3g J\n",
                anisotropic ? "anisotropic" : "shipped", a.dP, a.P, a.dL, a.L, a.residual, b.residual, a.exchanged,
                a.peak_spring);
  }
}

// COMPLIANT past capture.grasp_max_force (on the spring-damper's wrench): grasp_lost, the spring lets go, the
// body then moves freely (its centre of mass at constant velocity), held false; momentum still conserved.
TEST(Grasp, CompliantGraspOverItsForceLimitIsLost) {
  spatial::SpatialScenario sc = shipped("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  sc.sim.duration = 5.0;
  sc.grasp.max_force = 0.1;  // [N] the shipped case peaks near 1 N
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.grasp.made);
  EXPECT_TRUE(s.grasp.lost);
  EXPECT_FALSE(s.held);
  const Event* lost = find(sink.events, EventKind::kGraspLost);
  ASSERT_NE(lost, nullptr);
  EXPECT_GT(lost->value, 0.1);
  EXPECT_GT(lost->t, s.capture_time);  // the spring needs time to stretch
  spatial::SpatialWorkspace ws(sc.model);
  const Momentum M0 = stack_momentum(sc, sink.rows.front(), ws);
  const spatial::SpatialSample* free0 = nullptr;
  for (const auto& r : sink.rows) {
    const Momentum M = stack_momentum(sc, r, ws);
    EXPECT_LE((M.linear - M0.linear).norm(), 1e-10 * M0.linear.norm()) << r.t;
    EXPECT_LE((M.angular - M0.angular).norm(), 1e-10 * M0.angular.norm()) << r.t;
    if (r.t > lost->t + 1e-9) {
      if (!free0) free0 = &r;
      EXPECT_LE((r.body_velocity - free0->body_velocity).norm(), 1e-13) << r.t;
      EXPECT_EQ(r.grasp_force.norm(), 0.0);
    }
  }
  ASSERT_NE(free0, nullptr);
  std::printf("[ figures ] COMPLIANT grasp lost at t = %.6g s, |f| = %.8g N over 0.1 N\n", lost->t, lost->value);
}

// HOLD under LSE keeps the reaction at zero only while the arm allows: at post_contact_damping 1 the shipped
// COMPLIANT case drives 'left_shoulder_yaw' to its 0.2 rad/s limit at 3.961 s; there the event
// reactionless_ended names the joint and the hold goes on by LS (the reaction then reaches the base).
TEST(Grasp, HoldUnderLseEndsAtTheArmsLimits) {
  spatial::SpatialScenario sc = shipped("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  sc.sim.duration = 4.5;
  sc.grasp.post_contact_damping = 1.0;
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  const Event* end = find(sink.events, EventKind::kReactionlessEnded);
  ASSERT_NE(end, nullptr);
  const std::string why = end->detail.data();
  EXPECT_NE(why.find("HOLD: "), std::string::npos) << why;
  EXPECT_NE(why.find("joint 'left_shoulder_yaw'"), std::string::npos) << why;
  EXPECT_NE(why.find("by LS"), std::string::npos) << why;
  double before = 0.0, after = 0.0;
  for (const auto& r : sink.rows) {
    if (r.t < s.grasp.time + 1e-9) continue;
    double& peak = r.t < end->t - 1e-9 ? before : after;
    peak = std::max(peak, r.reaction_moment.norm());
  }
  EXPECT_LT(before, 1e-9);  // reactionless until the limit
  EXPECT_GT(after, 1e-6);   // LS from there: the base takes the reaction
  EXPECT_EQ(std::count_if(sink.events.begin(), sink.events.end(),
                          [](const Event& e) { return e.kind == EventKind::kReactionlessEnded; }),
            1);
}

// held means the grasp held: the shipped COMPLIANT run's end-effector, kept still relative to the base while
// the body tumbles on, deflects the spring beyond the hold band around the grasp frame, and the run is held
// (no capture_lost) because the spring never lets go; the same band is checked again once a grasp is lost
// (the RIGID force-limit case records capture_lost after grasp_lost).
TEST(Grasp, AGraspRunIsHeldWhileTheGraspHolds) {
  spatial::SpatialScenario sc = shipped("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  sc.sim.duration = 5.0;
  ASSERT_GT(sc.capture.hold, 0.0);
  ASSERT_LT(2.287 + sc.capture.hold, sc.sim.duration);
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.grasp.made);
  EXPECT_FALSE(s.grasp.lost);
  const CaptureOptions& c = sc.capture;
  const double band_pos = c.hold_position_band > 0.0 ? c.hold_position_band : 2.0 * c.position_tolerance;
  const double band_wrot =
      c.hold_angular_velocity_band > 0.0 ? c.hold_angular_velocity_band : 2.0 * c.angular_velocity_tolerance;
  EXPECT_TRUE(s.hold_max_position_error > band_pos || s.hold_max_angular_velocity_error > band_wrot)
      << "the spring's deflection leaves the band: the rule has teeth";
  EXPECT_TRUE(s.held);
  EXPECT_EQ(s.capture_lost_time, 0.0);
  EXPECT_EQ(find(sink.events, EventKind::kCaptureLost), nullptr);

  const spatial::SpatialScenario rigid = shipped("spatial/servicer_7dof_rigid_grasp_force_limit_lse_position.json");
  spatial::SpatialSimulator sim2(rigid);
  Rows sink2;
  const spatial::SpatialSummary& s2 = sim2.run(sink2);
  ASSERT_TRUE(s2.grasp.lost);
  const Event* lost = find(sink2.events, EventKind::kGraspLost);
  const Event* band = find(sink2.events, EventKind::kCaptureLost);
  ASSERT_NE(lost, nullptr);
  ASSERT_NE(band, nullptr);
  EXPECT_GT(band->t, lost->t);
  EXPECT_FALSE(s2.held);
}

// Inverse dynamics with an end-effector wrench W (the measured wrist wrench of a COMPLIANT grasp), on the
// 7-DOF servicer at a moving state: generalized_jacobian's J^T W has the wrench's power W . (J u) for any
// velocity u, the end-effector twist taken from frame_point (not the Jacobian); the accelerations and
// torques of inverse_dynamics_free_floating satisfy H vdot + c = [0; tau] + J^T W, checked with the
// recursive Newton-Euler (not the CRBA H the inverse dynamics used); forward dynamics with the same wrench
// returns them; and the reaction model (R_moment qdd + r_moment, R_force qdd + r_force) is the base_reaction
// of those accelerations, the wrench's transmission to the base included.
TEST(Grasp, InverseDynamicsWithAnEndEffectorWrenchRoundTrips) {
  ServicerWeld s;
  const spatial::SpatialModel& m = s.m;
  spatial::SpatialWorkspace ws(m), ws2(m);
  spatial::EndEffectorFrame eef;
  eef.frame = s.frame;
  Vector6d W;
  W << 0.8, -1.3, 0.4, 6.0, -2.5, 9.0;  // [N m about the end-effector point; N], world
  IkProblem p;
  spatial::EndEffectorState ee;
  spatial::generalized_jacobian(m, s.q, s.v, eef, spatial::TaskKind::kPose, spatial::ReactionAxes::kXYZ, 1.0, ws, p, ee,
                                &W);
  const spatial::VecV gen = ws.gen_ext;
  const double scale = W.norm();
  for (int trial = 0; trial < 3; ++trial) {  // virtual power: gen . u = moment . omega_ee(u) + force . v_ee(u)
    spatial::VecV u(m.nv());
    for (int i = 0; i < m.nv(); ++i) u[i] = std::sin(1.3 * i + 0.7 * trial + 0.2);
    spatial::forward_kinematics(m, s.q, u, ws2);
    const spatial::PointState pt = spatial::frame_point(m, ws2, s.frame, Vector3d::Zero());
    const Vector3d w_ee = ws2.v_body[m.frames[s.frame].body].head<3>();
    EXPECT_NEAR(gen.dot(u), W.head<3>().dot(w_ee) + W.tail<3>().dot(pt.velocity), 1e-12 * scale * u.norm());
  }
  spatial::VecV qdd(7);
  qdd << 0.3, -0.2, 0.5, 0.1, -0.4, 0.25, -0.15;
  spatial::inverse_dynamics_free_floating(m, s.q, s.v, qdd, ws, &ws.gen_ext);
  const spatial::VecV vdot = ws.vdot, tau = ws.tau;
  EXPECT_EQ((vdot.tail(7) - qdd).norm(), 0.0);
  spatial::VecV lhs(m.nv());
  spatial::rnea(m, s.q, s.v, vdot, ws2, lhs);  // H vdot + c by Newton-Euler
  spatial::VecV expect = gen;
  expect.tail(7) += tau;
  const double force_scale = lhs.norm() + gen.norm();
  EXPECT_LE((lhs - expect).norm(), 1e-12 * force_scale) << (lhs - expect).transpose();
  spatial::forward_dynamics(m, s.q, s.v, tau, ws2, &gen);
  const double round_trip = (spatial::VecV(ws2.vdot) - vdot).norm();
  EXPECT_LE(round_trip, 1e-10 * vdot.norm()) << (ws2.vdot - vdot).transpose();
  const spatial::Wrench R = spatial::base_reaction(m, s.q, s.v, vdot);
  const Vector3d T_model = p.R_moment * qdd + p.r_moment, F_model = p.R_force * qdd + p.r_force;
  EXPECT_LE((T_model - R.moment).norm(), 1e-12 * (R.moment.norm() + 1.0));
  EXPECT_LE((F_model - R.force).norm(), 1e-12 * (R.force.norm() + 1.0));
  // The wrench matters: without it the same qdd needs other torques and moves the base differently.
  spatial::inverse_dynamics_free_floating(m, s.q, s.v, qdd, ws2);
  const spatial::Wrench R0 = spatial::base_reaction(m, s.q, s.v, ws2.vdot);
  EXPECT_GT((ws2.tau - tau).norm(), 0.1);
  EXPECT_GT((R0.moment - R.moment).norm(), 0.1);
  std::printf("[ figures ] with |W| = %.4g: |tau - tau(W = 0)| = %.4g N m, |T - T(W = 0)| = %.4g N m; RNEA residual "
              "%.3g, round trip %.3g rad/s^2\n",
              scale, (ws2.tau - tau).norm(), (R0.moment - R.moment).norm(), (lhs - expect).norm(), round_trip);
}

/// The largest |reaction moment| on the base over the rows after the grasp engaged, and the run's summary.
/// Digital control (sim.control_rate): over the rows at the control instants only (the torques are held
/// between them while the state moves on), and `between` over the others.
struct PostContactReaction {
  double peak = 0.0;     ///< [N m]
  double between = 0.0;  ///< [N m] digital control: the rows between the control instants
  int rows = 0;
  spatial::SpatialSummary summary;
};
PostContactReaction post_contact_reaction(spatial::SpatialScenario sc) {
  sc.sim.output_rate = 0;  // every step a row
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  PostContactReaction out;
  out.summary = sim.run(sink);
  EXPECT_EQ(out.summary.outcome, Outcome::kCompleted) << out.summary.failure.data();
  EXPECT_TRUE(out.summary.grasp.made);
  EXPECT_FALSE(out.summary.grasp.lost);
  const long stride = sc.sim.control_rate > 0 ? std::lround(1.0 / (sc.sim.control_rate * sc.sim.dt)) : 1;
  for (const auto& r : sink.rows)
    if (r.t > out.summary.grasp.time + 0.5 * sc.sim.dt) {
      const long step = std::lround(r.t / sc.sim.dt);
      if (step % stride != 0) {
        out.between = std::max(out.between, r.reaction_moment.norm());
        continue;
      }
      out.peak = std::max(out.peak, r.reaction_moment.norm());
      ++out.rows;
    }
  return out;
}

// COMPLIANT under LSE (plant = model, continuous control): the controller's model sees the spring-damper's
// wrench as a measured wrist wrench, so the reaction moment the plant's base actually gets (base_reaction of
// the integrated accelerations, the spring's push through the arm included) stays at round-off after
// engagement on the shipped dual-arm POSE case, at its own damping and at the default 1 1/s. (Without the
// measured wrench the shipped case let 0.0209 N m through.) Digital control at 100 Hz: the wrench measured
// at the control instant and held with the torques; the rows at the control instants at round-off too
// (between them the held torques and wrench no longer match the moving state: not zero there).
TEST(Grasp, CompliantMeasuredWristWrenchKeepsTheBaseReactionAtRoundOff) {
  spatial::SpatialScenario sc = shipped("spatial/dual_arm_servicer_compliant_grasp_free_shape_lse_pose.json");
  ASSERT_EQ(sc.grasp.model, spatial::GraspModel::kCompliant);
  ASSERT_EQ(sc.solver.kind, SolverKind::kLSE);
  ASSERT_FALSE(sc.plant_differs);
  // Engaged at 2.287 s: 1.66 s of contact. At post_contact_damping 1 'left_shoulder_yaw' reaches its velocity
  // limit at 3.961 s and the reactionless hold ends there (HOLD goes on by LS: HoldUnderLseEndsAtTheArmsLimits).
  sc.sim.duration = 3.95;
  for (double kd : {sc.grasp.post_contact_damping, 1.0}) {
    spatial::SpatialScenario c = sc;
    c.grasp.post_contact_damping = kd;
    const PostContactReaction r = post_contact_reaction(c);
    EXPECT_GT(r.rows, 1000) << kd;
    EXPECT_GT(r.summary.grasp.peak_force, 0.1) << kd;  // the spring pushes: the check has teeth
    EXPECT_LT(r.peak, 1e-9) << kd;
    std::printf("[ figures ] dual-arm POSE COMPLIANT LSE, post_contact_damping %.3g 1/s: peak |T_base| %.3g N m over "
                "%d rows after engagement at t = %.4g s; peak grasp |f| %.4g N, |moment| %.4g N m\n",
                kd, r.peak, r.rows, r.summary.grasp.time, r.summary.grasp.peak_force, r.summary.grasp.peak_torque);
  }
  spatial::SpatialScenario digital = sc;
  digital.sim.control_rate = 100.0;  // [Hz] every 10th step
  const PostContactReaction d = post_contact_reaction(digital);
  EXPECT_GT(d.rows, 100);
  EXPECT_LT(d.peak, 1e-9);
  EXPECT_GT(d.between, 1e-6);  // the held command between the instants: the check above has teeth
  std::printf("[ figures ] the same at 100 Hz control: peak |T_base| %.3g N m over %d rows at control instants, "
              "%.3g N m between them\n",
              d.peak, d.rows, d.between);
}

// A sensed target (the sensing section): the controller chases the filter's estimate until contact; the weld
// acts on the true states. Checked from the rows: the relative velocity at contact is the end-effector point's
// against the TRUE grasp point (the capture row's target_* columns are the truth), robot plus the true body
// (body_* columns) keep their momentum across the weld, the estimate at capture was off the truth (sensing
// was on), and the sensor stops at contact (no measurement after it). A few seeds of the campaign
// (scenarios/campaigns/paper_45deg_sensed_rigid_grasp.json) with the noise raised: each is captured, welded and held.
TEST(Grasp, SensedTargetIsWeldedOnTheTrueState) {
  v1::Scenario every_step = test::load_scenario("spatial/paper_t1_45deg_free_shape_lse_sensed_rigid.json");
  every_step.mutable_sim()->set_output_rate(1000.0);  // a row at every step (dt 1 ms): the capture instant among them
  const spatial::SpatialScenario sc = io::to_spatial(every_step);
  ASSERT_TRUE(sc.sensing.enabled);
  ASSERT_EQ(sc.grasp.model, spatial::GraspModel::kRigid);
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  ASSERT_TRUE(s.captured);
  EXPECT_TRUE(s.grasp.made);
  EXPECT_TRUE(s.held);
  EXPECT_NEAR(s.final_time, sc.sim.duration, 1e-9);
  EXPECT_GT(s.uncertainty.estimation_position_error_at_capture, 0.0);
  const spatial::SpatialSample* at = nullptr;
  for (const auto& r : sink.rows)
    if (std::abs(r.t - s.capture_time) < 1e-9) at = &r;
  ASSERT_NE(at, nullptr) << "the capture instant is not an output row";
  EXPECT_LE((s.grasp.relative_velocity - (at->ee_velocity - at->target_velocity)).norm(), 1e-15);
  EXPECT_LE(s.grasp.relative_velocity.norm(), sc.capture.velocity_tolerance + 1e-12);
  EXPECT_GT(s.grasp.linear_impulse.norm(), 0.0);
  EXPECT_GT(s.grasp.energy_lost, 0.0);
  spatial::SpatialWorkspace ws(sc.model);
  const Momentum M0 = stack_momentum(sc, sink.rows.front(), ws);
  double dP = 0.0, dL = 0.0;
  for (const auto& r : sink.rows) {
    const Momentum M = stack_momentum(sc, r, ws);
    dP = std::max(dP, (M.linear - M0.linear).norm());
    dL = std::max(dL, (M.angular - M0.angular).norm());
  }
  EXPECT_LE(dP, 1e-10 * M0.linear.norm()) << "|P| " << M0.linear.norm();
  EXPECT_LE(dL, 1e-10 * M0.angular.norm()) << "|L| " << M0.angular.norm();
  // Measurements are taken at `rate` from t = 0 and arrive `latency` later: none after the contact.
  const double rate = sc.sensing.rate, latency = sc.sensing.latency;
  const long by_capture = static_cast<long>(std::floor((s.capture_time - latency) * rate + 1e-9)) + 1;
  EXPECT_EQ(s.uncertainty.measurements, by_capture);
  EXPECT_LT(s.uncertainty.measurements, static_cast<long>((sc.sim.duration - latency) * rate));
  std::printf("[ figures ] sensed RIGID: captured at %.4g s, estimate off by %.3g m; |v_rel| %.3g m/s, |impulse| %.3g N s, "
              "energy lost %.3g J; %ld measurements; momentum drift %.3g of %.4g, %.3g of %.4g\n",
              s.capture_time, s.uncertainty.estimation_position_error_at_capture, s.grasp.relative_velocity.norm(),
              s.grasp.linear_impulse.norm(), s.grasp.energy_lost, static_cast<long>(s.uncertainty.measurements), dP,
              M0.linear.norm(), dL, M0.angular.norm());
  v1::Scenario m = test::load_scenario("spatial/paper_t1_45deg_free_shape_lse_sensed_rigid.json");
  m.mutable_sensing()->set_position_noise(0.002);
  for (int seed : {2, 3, 4}) {
    m.mutable_sensing()->set_seed(seed);
    ASSERT_TRUE(io::validate(m).empty()) << io::validate(m).front().to_string();
    spatial::SpatialSimulator sim2(io::to_spatial(m));
    Rows sink2;
    const spatial::SpatialSummary& s2 = sim2.run(sink2);
    EXPECT_EQ(s2.outcome, Outcome::kCompleted) << seed << ": " << s2.failure.data();
    EXPECT_TRUE(s2.grasp.made) << seed;
    EXPECT_TRUE(s2.held) << seed;
    EXPECT_GT(s2.grasp.energy_lost, 0.0) << seed;
  }
}

// A tumbling sensed target (the RIGID_BODY filter on the grasp frame) on the 7-DOF servicer: RIGID welds and
// holds it, COMPLIANT engages its spring; either way the sensor stops at contact (the measurements are those
// that arrived by the capture instant) and the contact figures are those of the true body.
TEST(Grasp, SensedTumblingTargetRigidAndCompliant) {
  v1::Scenario m = test::load_scenario("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  auto* se = m.mutable_sensing();
  se->set_rate(20.0);
  se->set_latency(0.05);
  se->set_position_noise(2e-4);
  se->set_orientation_noise(1e-3);
  se->set_seed(1);
  se->set_filter(v1::Sensing::RIGID_BODY);
  m.mutable_sim()->set_duration(8.0);
  for (const bool compliant : {false, true}) {
    if (compliant) {
      m.mutable_capture()->set_grasp_model(v1::Capture::COMPLIANT);
      // The dual-arm case's gains: [N/m], [N s/m], [N m/rad], [N m s/rad] on every axis.
      auto* k = m.mutable_capture()->mutable_compliance();
      const auto set3 = [](v1::Vec3* v, double g) {
        v->set_x(g);
        v->set_y(g);
        v->set_z(g);
      };
      set3(k->mutable_stiffness(), 200.0);
      set3(k->mutable_damping(), 40.0);
      set3(k->mutable_angular_stiffness(), 50.0);
      set3(k->mutable_angular_damping(), 10.0);
    }
    ASSERT_TRUE(io::validate(m).empty()) << io::validate(m).front().to_string();
    const spatial::SpatialScenario sc = io::to_spatial(m);
    spatial::SpatialSimulator sim(sc);
    Rows sink;
    const spatial::SpatialSummary& s = sim.run(sink);
    ASSERT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
    ASSERT_TRUE(s.captured) << compliant;
    EXPECT_TRUE(s.grasp.made) << compliant;
    EXPECT_FALSE(s.grasp.lost) << compliant;
    EXPECT_GT(s.uncertainty.estimation_position_error_at_capture, 0.0);
    const long by_capture = static_cast<long>(std::floor((s.capture_time - 0.05) * 20.0 + 1e-9)) + 1;
    EXPECT_EQ(s.uncertainty.measurements, by_capture) << compliant;
    EXPECT_GT(s.grasp.energy_lost, 0.0) << compliant;
    EXPECT_TRUE(s.held) << compliant;  // the grasp held
  }
}

// NONE (the default): no grasp columns, no grasp figures; the run ends after the hold as before.
TEST(Grasp, NoneKeepsTheRunAsItWas) {
  v1::Scenario m = test::load_scenario("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  EXPECT_TRUE(io::spatial_grasp_columns(m));
  m.mutable_capture()->clear_grasp_model();
  m.mutable_capture()->clear_post_contact_damping();
  EXPECT_TRUE(io::validate(m).empty()) << io::validate(m).front().to_string();
  EXPECT_FALSE(io::spatial_grasp_columns(m));
  const spatial::SpatialScenario sc = io::to_spatial(m);
  spatial::SpatialSimulator sim(sc);
  Rows sink;
  const spatial::SpatialSummary& s = sim.run(sink);
  ASSERT_TRUE(s.captured);
  EXPECT_FALSE(s.grasp.made);
  EXPECT_NEAR(s.final_time, s.capture_time + sc.capture.hold, 1e-9);
  EXPECT_EQ(io::spatial_csv_header(7, false).find("grasp_"), std::string::npos);
  const std::string h = io::spatial_csv_header(7, true, true);
  EXPECT_EQ(h.substr(0, io::spatial_csv_header(7, true).size()), io::spatial_csv_header(7, true));  // appended at the end
  EXPECT_NE(h.find(",target_wz,err_rot,err_wrot,grasp_fx,"), std::string::npos);
}

bool has_error(const v1::Scenario& s, const std::string& field, const std::string& words) {
  for (const auto& e : io::validate(s))
    if (e.field == field && e.rule.find(words) != std::string::npos) return true;
  return false;
}

std::string all_errors(const v1::Scenario& s) {
  std::string out;
  for (const auto& e : io::validate(s)) out += e.to_string() + "\n";
  return out;
}

TEST(Grasp, FieldRules) {
  const v1::Scenario ok = test::load_scenario("spatial/servicer_7dof_rigid_grasp_free_shape_lse_position.json");
  EXPECT_TRUE(io::validate(ok).empty()) << all_errors(ok);
  {
    v1::Scenario s = ok;
    s.mutable_target()->clear_inertial();
    EXPECT_TRUE(has_error(s, "capture.grasp_model", "RIGID needs target.inertial")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->set_grasp_max_force(-1.0);
    s.mutable_capture()->set_grasp_max_torque(0.0);
    EXPECT_TRUE(has_error(s, "capture.grasp_max_force", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "capture.grasp_max_torque", "must be > 0")) << all_errors(s);
    s.mutable_capture()->set_grasp_max_force(std::nan(""));
    EXPECT_TRUE(has_error(s, "capture.grasp_max_force", "finite")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->set_post_contact_damping(0.0);
    EXPECT_TRUE(has_error(s, "capture.post_contact_damping", "must be > 0")) << all_errors(s);
    s.mutable_capture()->set_post_contact_damping(5000.0);  // dt 1 ms: at most 1000 1/s
    EXPECT_TRUE(has_error(s, "capture.post_contact_damping", "at most 1 / sim.dt")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->mutable_compliance()->mutable_stiffness()->set_x(1.0);
    EXPECT_TRUE(has_error(s, "capture.compliance", "COMPLIANT only")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->set_grasp_model(v1::Capture::NONE);
    s.mutable_capture()->set_grasp_max_force(10.0);
    EXPECT_TRUE(has_error(s, "capture.grasp_max_force", "RIGID or COMPLIANT only")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "capture.post_contact_damping", "RIGID or COMPLIANT only")) << all_errors(s);
  }
  {
    v1::Scenario s = ok;
    s.mutable_capture()->set_grasp_model(v1::Capture::COMPLIANT);
    EXPECT_TRUE(has_error(s, "capture.compliance", "is required with capture.grasp_model COMPLIANT")) << all_errors(s);
    auto* k = s.mutable_capture()->mutable_compliance();
    k->mutable_stiffness()->set_x(100.0);
    k->mutable_stiffness()->set_y(-1.0);
    k->mutable_angular_stiffness()->set_x(10.0);
    k->mutable_angular_stiffness()->set_y(10.0);
    k->mutable_angular_stiffness()->set_z(10.0);
    k->mutable_damping()->set_z(-2.0);
    EXPECT_TRUE(has_error(s, "capture.compliance.stiffness.y", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "capture.compliance.stiffness.z", "must be > 0")) << all_errors(s);
    EXPECT_TRUE(has_error(s, "capture.compliance.damping.z", "must be >= 0")) << all_errors(s);
    k->mutable_stiffness()->set_y(100.0);
    k->mutable_stiffness()->set_z(1e9);  // omega dt far beyond 2 with a 100 kg body at dt 1 ms
    k->mutable_damping()->set_z(0.0);
    EXPECT_TRUE(has_error(s, "capture.compliance.stiffness", "too stiff for RK4")) << all_errors(s);
    k->mutable_stiffness()->set_z(100.0);
    EXPECT_TRUE(io::validate(s).empty()) << all_errors(s);
    k->mutable_angular_damping()->set_x(1e6);
    EXPECT_TRUE(has_error(s, "capture.compliance.angular_damping", "too strong for RK4")) << all_errors(s);
    s.mutable_capture()->set_grasp_model(static_cast<v1::Capture::GraspModel>(7));
    EXPECT_TRUE(has_error(s, "capture.grasp_model", "must be NONE, RIGID or COMPLIANT")) << all_errors(s);
  }
  {  // a planar robot
    v1::Scenario s = test::load_scenario("paper_t2_0deg_free_shape_lse.json");
    ASSERT_TRUE(io::validate(s).empty()) << all_errors(s);
    s.mutable_capture()->set_grasp_model(v1::Capture::RIGID);
    EXPECT_TRUE(has_error(s, "capture.grasp_model", "applies to URDF robots only")) << all_errors(s);
  }
  {  // the core refuses too, naming the field, when the scenario layer is bypassed
    spatial::SpatialScenario sc = io::to_spatial(ok);
    sc.target.rigid = false;
    spatial::SpatialSimulator sim(sc);
    ASSERT_TRUE(sim.finished());
    EXPECT_NE(std::string(sim.summary().failure.data()).find("target.inertial"), std::string::npos);
  }
}

}  // namespace
}  // namespace capture
