// "The plant is not the model" (docs/uncertainty.md): the scenario
// section `plant` (scenario/plant_io.cpp, core/uncertainty/plant.h) and the
// engines' two-model path (the controller on the model, RK4 on the plant).
//  - A plant section with zero deviations takes the two-model path and gives
//    the bits of the run without it (trajectory rows and summary), planar and
//    spatial.
//  - A perturbed plant: its momentum, computed here from the rows with the
//    plant's parameters by closed-form planar kinematics, is conserved; the
//    nominal model's momentum of the same rows is not (so RK4 integrated the
//    plant, not the model).
//  - LSE's peak reaction grows linearly with the size of the model error.
//  - Validation names the field and the rule for each rule of BodyDeviation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "core/planar/simulator.h"
#include "core/spatial/simulator.h"
#include "core/uncertainty/plant.h"
#include "scenario/scenario_io.h"
#include "tests/test_plant_util.h"

namespace capture {
namespace {

using test::errors_of;
using test::PlanarRows;
using test::SpatialRows;
v1::Scenario load(const std::string& rel) { return test::load_source_scenario(rel); }

v1::BodyDeviation* add_body(v1::Scenario& s, const std::string& name) {
  v1::BodyDeviation* b = s.mutable_plant()->add_bodies();
  b->set_body(name);
  return b;
}

// ---- planar runs -------------------------------------------------------------

std::vector<double> flat(const Sample& s) {
  std::vector<double> v{s.t, s.s, s.ds, s.dds, s.err_pos, s.err_vel, s.reaction_torque_peak};
  for (const auto* x : {&s.base_pose, &s.base_velocity, &s.base_acceleration, &s.reaction}) v.insert(v.end(), x->data(), x->data() + 3);
  for (const auto* x : {&s.q, &s.dq, &s.ddq, &s.tau}) v.insert(v.end(), x->data(), x->data() + x->size());
  for (const auto* x : {&s.ee_position, &s.ee_velocity}) v.insert(v.end(), x->data(), x->data() + 2);
  return v;
}

/// The figures both engines' summaries share, flattened (Summary, SpatialSummary).
template <class S>
std::vector<double> flat_summary(const S& s) {
  std::vector<double> v{s.max_abs_reaction_torque, s.rms_reaction_torque,  s.max_abs_reaction_force,
                        s.base_attitude_drift,     s.final_attitude_error, s.final_base_rate,
                        s.linear_momentum_drift,   s.angular_momentum_drift, s.joint_travel,
                        s.ee_path_length,          s.capture_time,         s.final_time,
                        static_cast<double>(s.steps), static_cast<double>(s.stages)};
  v.insert(v.end(), s.max_abs_ddq.data(), s.max_abs_ddq.data() + s.max_abs_ddq.size());
  return v;
}

Summary run_planar(const v1::Scenario& s, PlanarRows* rows = nullptr) {
  EXPECT_EQ(errors_of(s), "");
  Simulator sim(io::to_core(s));
  PlanarRows none;
  return sim.run(rows ? *rows : none);
}

// Bitwise equality of two double vectors (NaN-safe, -0 != +0).
void expect_same_bits(const std::vector<double>& a, const std::vector<double>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_EQ(std::memcmp(&a[i], &b[i], sizeof(double)), 0) << what << " [" << i << "]: " << a[i] << " vs " << b[i];
}

// Equality to round-off: |a - b| <= tol (1 + |a|), the same counts.
void expect_close(const std::vector<double>& a, const std::vector<double>& b, double tol, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_LE(std::abs(a[i] - b[i]), tol * (1.0 + std::abs(a[i]))) << what << " [" << i << "]: " << a[i] << " vs " << b[i];
}

// As in the spatial engine: the one-model path integrates inverse dynamics'
// accelerations, the two-model path the plant's forward dynamics of the same
// torques: the same to round-off, not to the bit.
TEST(Plant, ZeroDeviationsGiveTheOldResultsToRoundOffPlanar) {
  for (const char* file : {"scenarios/paper_t1_45deg_free_shape_lse.json", "scenarios/paper_t2_0deg_parametric_ls.json"}) {
    const v1::Scenario base = load(file);
    v1::Scenario zero = base;
    add_body(zero, "link_2");  // present, no field set
    add_body(zero, "base")->set_mass_relative(0.0);
    add_body(zero, "link_3")->mutable_inertia_offset();
    PlanarRows a, b;
    const Summary sa = run_planar(base, &a), sb = run_planar(zero, &b);
    EXPECT_FALSE(sa.uncertainty.plant_differs);
    EXPECT_EQ(sa.uncertainty.predicted_max_abs_reaction_torque, 0.0);
    EXPECT_TRUE(sb.uncertainty.plant_differs) << file;
    ASSERT_TRUE(sa.captured) << file;
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (std::size_t i = 0; i < a.rows.size(); ++i) expect_close(flat(a.rows[i]), flat(b.rows[i]), 1e-11, std::string(file) + " row " + std::to_string(i));
    expect_close(flat_summary(sa), flat_summary(sb), 1e-11, std::string(file) + " summary");
    // The model's prediction is the plant's reaction when they are the same robot.
    EXPECT_EQ(sb.uncertainty.predicted_max_abs_reaction_torque, sb.max_abs_reaction_torque) << file;
  }
}

/// A plant a few % off the paper robot on every kind of parameter; `scale` multiplies every error.
void perturb(v1::Scenario& s, double scale) {
  auto* base = add_body(s, "base");
  base->set_mass_relative(0.03 * scale);
  base->set_inertia_relative(-0.04 * scale);
  auto* l1 = add_body(s, "link_1");
  l1->mutable_com_offset()->set_x(0.02 * scale);
  l1->mutable_inertia_offset()->set_izz(0.02 * scale);
  auto* l2 = add_body(s, "link_2");
  l2->set_mass_relative(0.05 * scale);
  l2->set_mass_offset(-0.1 * scale);
  auto* l3 = add_body(s, "link_3");
  l3->set_inertia_relative(0.04 * scale);
  l3->mutable_com_offset()->set_x(-0.01 * scale);
}

/// Momentum of a planar robot with parameters `m` at a row, by closed-form
/// kinematics (no code of the engine): linear [kg m/s] and angular about the
/// world origin [kg m^2/s].
void planar_momentum(const Model& m, const Sample& r, Vector2d& p, double& L) {
  auto cross = [](const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  auto perp = [](double w, const Vector2d& a) { return Vector2d(-w * a.y(), w * a.x()); };  // w x a
  const Vector2d rb = r.base_pose.head<2>(), vb = r.base_velocity.head<2>();
  double phi = r.base_pose[2], w = r.base_velocity[2];
  p = m.base_mass * vb;
  L = m.base_mass * cross(rb, vb) + m.base_inertia * w;
  const Vector2d mount(std::cos(phi) * m.mount_base.x() - std::sin(phi) * m.mount_base.y(),
                       std::sin(phi) * m.mount_base.x() + std::cos(phi) * m.mount_base.y());
  Vector2d rj = rb + mount, vj = vb + perp(w, mount);
  for (int i = 0; i < m.n(); ++i) {
    phi += r.q[i];
    w += r.dq[i];
    const Vector2d e(std::cos(phi), std::sin(phi));
    const LinkParams& k = m.links[i];
    const Vector2d rc = rj + k.com * e, vc = vj + perp(w, k.com * e);
    p += k.mass * vc;
    L += k.mass * cross(rc, vc) + k.inertia * w;
    rj += k.length * e;
    vj += perp(w, k.length * e);
  }
}

TEST(Plant, PerturbedPlantConservesItsMomentumNotTheModels) {
  v1::Scenario s = load("scenarios/paper_t1_45deg_free_shape_lse.json");
  perturb(s, 1.0);
  const Scenario core = io::to_core(s);
  ASSERT_TRUE(core.plant_differs);
  PlanarRows rows;
  const Summary sum = run_planar(s, &rows);
  ASSERT_TRUE(sum.captured);
  EXPECT_GT(sum.max_abs_reaction_torque, 1e-3);  // the model error breaks the reactionless property
  Vector2d p0, p0_nom;
  double L0, L0_nom;
  planar_momentum(core.plant, rows.rows.front(), p0, L0);
  planar_momentum(core.model, rows.rows.front(), p0_nom, L0_nom);
  double drift_p = 0, drift_L = 0, nominal_drift = 0;
  for (const Sample& r : rows.rows) {
    Vector2d p, pn;
    double L, Ln;
    planar_momentum(core.plant, r, p, L);
    planar_momentum(core.model, r, pn, Ln);
    drift_p = std::max(drift_p, (p - p0).norm());
    drift_L = std::max(drift_L, std::abs(L - L0));
    nominal_drift = std::max(nominal_drift, (pn - p0_nom).norm() + std::abs(Ln - L0_nom));
  }
  // Both start at rest: p0 = 0, L0 = 0; RK4 at dt = 1 ms conserves them to round-off (the paper case: ~1e-11).
  EXPECT_LT(drift_p, 1e-9);
  EXPECT_LT(drift_L, 1e-9);
  EXPECT_GT(nominal_drift, 1e-3) << "the nominal model's momentum of the plant's motion should not be conserved";
  // The engine's own drift figures are the plant's (same order as the independent ones).
  EXPECT_LT(sum.linear_momentum_drift, 1e-9);
  EXPECT_LT(sum.angular_momentum_drift, 1e-9);
  // What the controller believes: its model predicts (almost) no reaction for its own command.
  EXPECT_LT(sum.uncertainty.predicted_max_abs_reaction_torque, 1e-9);
}

TEST(Plant, LseReactionGrowsLinearlyWithTheModelError) {
  double T[3];
  const double scales[3] = {0.25, 0.5, 1.0};
  for (int k = 0; k < 3; ++k) {
    v1::Scenario s = load("scenarios/paper_t1_45deg_free_shape_lse.json");
    perturb(s, scales[k]);
    T[k] = run_planar(s).max_abs_reaction_torque;
  }
  // First order in the error: doubling it doubles the peak |T| (to a few % of second-order terms).
  EXPECT_NEAR(T[1] / T[0], 2.0, 0.1) << T[0] << " " << T[1] << " " << T[2];
  EXPECT_NEAR(T[2] / T[1], 2.0, 0.1) << T[0] << " " << T[1] << " " << T[2];
  EXPECT_GT(T[0], 1e-4);
}

// The shipped scenarios of docs/uncertainty.md (+5 % on every body's mass and inertia): valid, and LSE's
// reaction, no longer zero, stays far below LS's on the same plant.
TEST(Plant, ShippedFivePercentScenariosLseStaysFarBelowLs) {
  const Summary lse = run_planar(load("scenarios/uncertainty/paper_t1_45deg_free_shape_lse_plant5.json"));
  const Summary ls = run_planar(load("scenarios/uncertainty/paper_t1_45deg_free_shape_ls_plant5.json"));
  EXPECT_TRUE(lse.uncertainty.plant_differs && ls.uncertainty.plant_differs);
  EXPECT_TRUE(lse.captured && ls.captured);
  EXPECT_GT(lse.max_abs_reaction_torque, 1e3 * lse.uncertainty.predicted_max_abs_reaction_torque);
  EXPECT_LT(lse.max_abs_reaction_torque, 0.01 * ls.max_abs_reaction_torque);
}

// The prediction is the controller's belief: its model's reaction for the torques it commands, before the
// plant's actuators saturate them. With a saturating joint and an exact model (zero deviations), the plant
// shows the reaction the saturation causes while the model predicts none.
TEST(Plant, PredictionIsOfTheCommandBeforeSaturation) {
  v1::Scenario s = load("scenarios/uncertainty/paper_t1_45deg_free_shape_lse_saturated.json");
  add_body(s, "base");
  const Summary sum = run_planar(s);
  ASSERT_TRUE(sum.uncertainty.plant_differs);
  ASSERT_GT(sum.uncertainty.saturation_events, 0);
  EXPECT_GT(sum.max_abs_reaction_torque, 1e-3);
  EXPECT_LT(sum.uncertainty.predicted_max_abs_reaction_torque, 1e-9);
}

// ---- spatial runs ------------------------------------------------------------

std::vector<double> flat(const spatial::SpatialSample& s) {
  std::vector<double> v{s.t, s.s, s.ds, s.dds, s.err_pos, s.err_vel, s.err_rot, s.err_wrot};
  for (const auto* x : {&s.base_position, &s.base_velocity, &s.base_omega, &s.base_acceleration, &s.base_alpha,
                        &s.ee_position, &s.ee_velocity, &s.ee_acceleration, &s.reaction_force, &s.reaction_moment})
    v.insert(v.end(), x->data(), x->data() + 3);
  for (const auto* x : {&s.q, &s.dq, &s.ddq, &s.tau}) v.insert(v.end(), x->data(), x->data() + x->size());
  v.insert(v.end(), s.base_quat.data(), s.base_quat.data() + 4);
  return v;
}

spatial::SpatialSummary run_spatial(const v1::Scenario& s, SpatialRows& rows) {
  EXPECT_EQ(errors_of(s), "");
  spatial::SpatialSimulator sim(io::to_spatial(s));
  return sim.run(rows);
}

// The spatial one-model path integrates inverse dynamics' accelerations (the
// forward dynamics of its own unsaturated torques would return them again),
// the two-model path the plant's forward dynamics: the same to round-off, not
// to the bit.
TEST(Plant, ZeroDeviationsGiveTheOldResultsToRoundOffSpatial) {
  v1::Scenario base = load("scenarios/spatial/servicer_7dof_free_shape_lse_position.json");
  base.mutable_sim()->set_duration(3.0);  // the two-model path, not the capture, is under test
  v1::Scenario zero = base;
  add_body(zero, "base");
  add_body(zero, "forearm")->set_inertia_relative(0.0);
  add_body(zero, "wrist_3")->mutable_com_offset();  // the gripper and its tip are merged into wrist_3
  SpatialRows a, b;
  const spatial::SpatialSummary sa = run_spatial(base, a), sb = run_spatial(zero, b);
  EXPECT_FALSE(sa.uncertainty.plant_differs);
  EXPECT_TRUE(sb.uncertainty.plant_differs);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  ASSERT_GT(a.rows.size(), 100u);
  for (std::size_t i = 0; i < a.rows.size(); ++i) expect_close(flat(a.rows[i]), flat(b.rows[i]), 1e-11, "row " + std::to_string(i));
  expect_close(flat_summary(sa), flat_summary(sb), 1e-11, "summary");
  EXPECT_EQ(sa.steps, sb.steps);
  EXPECT_EQ(sa.captured, sb.captured);
  EXPECT_EQ(sb.uncertainty.predicted_max_abs_reaction_torque, sb.max_abs_reaction_torque);
}

TEST(Plant, PerturbedSpatialPlantKeepsItsMomentumAndShowsAReaction) {
  v1::Scenario s = load("scenarios/spatial/servicer_7dof_free_shape_lse_position.json");
  s.mutable_sim()->set_duration(3.0);
  add_body(s, "base")->set_inertia_relative(0.05);
  auto* ua = add_body(s, "upper_arm");
  ua->set_mass_relative(0.04);
  ua->mutable_com_offset()->set_z(0.02);
  auto* fa = add_body(s, "forearm");
  fa->mutable_inertia_offset()->set_ixz(0.02);  // the principal axes turn (ixy would break a rod's triangle inequality)
  SpatialRows rows;
  const spatial::SpatialSummary sum = run_spatial(s, rows);
  EXPECT_TRUE(sum.uncertainty.plant_differs);
  EXPECT_GT(sum.max_abs_reaction_torque, 1e-3);
  EXPECT_LT(sum.uncertainty.predicted_max_abs_reaction_torque, 1e-6 * sum.max_abs_reaction_torque + 1e-9);
  // Conservation of the plant's momentum (checked independently against MuJoCo's momentum in
  // test_plant_mujoco; here the figure the summary reports): round-off of RK4 at 1 ms.
  EXPECT_LT(sum.linear_momentum_drift, 1e-8);
  EXPECT_LT(sum.angular_momentum_drift, 1e-8);
}

// ---- the physics of a deviation ------------------------------------------------

TEST(Plant, DeviationOrderAndConsistencyCheck) {
  spatial::BodyInertia b;
  b.mass = 10.0;
  b.com = Eigen::Vector3d(0.1, 0.0, 0.2);
  b.I_com = Eigen::Vector3d(1.0, 2.0, 2.5).asDiagonal();
  uncertainty::InertiaDeviation d;
  d.mass_relative = 0.1;
  d.mass_offset = -1.0;
  d.com_offset = Eigen::Vector3d(0.0, 0.05, 0.0);
  d.inertia_relative = 0.2;
  d.inertia_offset(0, 1) = d.inertia_offset(1, 0) = 0.3;
  const spatial::BodyInertia p = uncertainty::apply_deviation(b, d);
  EXPECT_DOUBLE_EQ(p.mass, 10.0 * 1.1 - 1.0);  // relative first, then the offset
  EXPECT_TRUE(p.com.isApprox(Eigen::Vector3d(0.1, 0.05, 0.2)));
  EXPECT_DOUBLE_EQ(p.I_com(0, 0), 1.2);  // no parallel-axis term
  EXPECT_DOUBLE_EQ(p.I_com(2, 2), 3.0);
  EXPECT_DOUBLE_EQ(p.I_com(0, 1), 0.3);
  EXPECT_EQ(uncertainty::check_inertia(p.I_com).check, uncertainty::InertiaCheck::kOk);
  // A thin-plate edge case: I3 = I1 + I2 exactly is consistent; beyond it is not.
  EXPECT_EQ(uncertainty::check_inertia(Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal()).check, uncertainty::InertiaCheck::kOk);
  const auto tri = uncertainty::check_inertia(Eigen::Vector3d(1.0, 2.0, 3.1).asDiagonal());
  EXPECT_EQ(tri.check, uncertainty::InertiaCheck::kTriangle);
  EXPECT_DOUBLE_EQ(tri.moments[2], 3.1);
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  rot(0, 1) = rot(1, 0) = 1.5;  // eigenvalues -0.5, 1, 2.5
  EXPECT_EQ(uncertainty::check_inertia(rot).check, uncertainty::InertiaCheck::kNotPositiveDefinite);
}

// ---- validation ---------------------------------------------------------------

/// A copy of `base` edited by `set`.
template <class F>
v1::Scenario edited(const v1::Scenario& base, F set) {
  v1::Scenario s = base;
  set(s);
  return s;
}

/// validate() reports `field` with a rule that contains `rule`.
void expect_error(const v1::Scenario& s, const std::string& field, const std::string& rule) {
  for (const auto& e : io::validate(s))
    if (e.field == field && e.rule.find(rule) != std::string::npos) return;
  ADD_FAILURE() << "expected " << field << ": ..." << rule << "...; got:\n" << errors_of(s);
}

TEST(Plant, ValidationNamesTheFieldAndTheRulePlanar) {
  const v1::Scenario base = load("scenarios/paper_t1_45deg_free_shape_lse.json");
  {
    v1::Scenario s = base;
    perturb(s, 1.0);
    EXPECT_EQ(errors_of(s), "");
  }
  auto one = [&](auto set) { return edited(base, set); };
  expect_error(one([](v1::Scenario& s) { add_body(s, ""); }), "plant.bodies[0].body", "required");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_4"); }), "plant.bodies[0].body", "\"link_1\"..\"link_3\"");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_01"); }), "plant.bodies[0].body", "not a body");
  expect_error(one([](v1::Scenario& s) {
                 add_body(s, "link_1");
                 add_body(s, "link_1");
               }),
               "plant.bodies[1].body", "more than once");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->set_mass_relative(-1.0); }), "plant.bodies[0].mass_relative", "> -1");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_2")->set_mass_offset(-10.0); }), "plant.bodies[0].mass_offset", "> 0");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_2")->set_mass_offset(NAN); }), "plant.bodies[0].mass_offset", "finite");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->mutable_com_offset()->set_x(0.1); }),
               "plant.bodies[0].com_offset", "planar base");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_1")->mutable_com_offset()->set_y(0.1); }),
               "plant.bodies[0].com_offset", "y = z = 0");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_1")->mutable_com_offset()->set_x(INFINITY); }),
               "plant.bodies[0].com_offset.x", "finite");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_3")->set_inertia_relative(-2.0); }),
               "plant.bodies[0].inertia_relative", "> -1");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_3")->mutable_inertia_offset()->set_ixx(0.1); }),
               "plant.bodies[0].inertia_offset", "izz only");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->mutable_inertia_offset()->set_izz(-5.0); }),
               "plant.bodies[0].inertia_offset.izz", "> 0");
  // Finite inputs whose plant overflows or is no model error (review: 1e308 passed as finite and > -1).
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_1")->set_mass_relative(1e308); }),
               "plant.bodies[0].mass_relative", "<= 1000");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_1")->set_inertia_relative(1e308); }),
               "plant.bodies[0].inertia_relative", "<= 1000");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_2")->set_mass_offset(1e308); }),
               "plant.bodies[0].mass_offset", "at most 1e+06 kg");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->mutable_inertia_offset()->set_izz(1e308); }),
               "plant.bodies[0].inertia_offset.izz", "at most 1e+06");
  expect_error(one([](v1::Scenario& s) { add_body(s, "link_1")->mutable_com_offset()->set_x(1e3); }),
               "plant.bodies[0].com_offset.x", "within +-100 m");
}

TEST(Plant, ValidationNamesTheFieldAndTheRuleUrdf) {
  const v1::Scenario base = load("scenarios/spatial/servicer_7dof_free_shape_lse_position.json");
  auto one = [&](auto set) { return edited(base, set); };
  EXPECT_EQ(errors_of(one([](v1::Scenario& s) {
              add_body(s, "base")->mutable_com_offset()->set_x(0.05);  // URDF base: allowed
              add_body(s, "forearm")->mutable_inertia_offset()->set_ixz(0.02);
              add_body(s, "upper_arm_root")->mutable_inertia_offset()->set_ixy(0.002);
            })),
            "");
  expect_error(one([](v1::Scenario& s) { add_body(s, "elbow"); }), "plant.bodies[0].body", "not a link");
  expect_error(one([](v1::Scenario& s) { add_body(s, "gripper"); }), "plant.bodies[0].body", "merged");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->set_mass_offset(-600.0); }), "plant.bodies[0].mass_offset", "> 0");
  // forearm: Ixx = Iyy = 1.68, Izz = 0.036 (a rod). An ixy of 2 makes it indefinite.
  expect_error(one([](v1::Scenario& s) { add_body(s, "forearm")->mutable_inertia_offset()->set_ixy(2.0); }),
               "plant.bodies[0].inertia_offset", "not positive definite");
  // A rod made fatter along one axis only: Izz + Iyy < Ixx.
  expect_error(one([](v1::Scenario& s) { add_body(s, "forearm")->mutable_inertia_offset()->set_ixx(2.0); }),
               "plant.bodies[0].inertia_offset", "triangle inequality");
  expect_error(one([](v1::Scenario& s) { add_body(s, "forearm")->mutable_com_offset()->set_z(NAN); }),
               "plant.bodies[0].com_offset.z", "finite");
  expect_error(one([](v1::Scenario& s) { add_body(s, "base")->set_mass_offset(1e308); }),
               "plant.bodies[0].mass_offset", "at most 1e+06 kg");
  expect_error(one([](v1::Scenario& s) {
                 auto* o = add_body(s, "forearm")->mutable_inertia_offset();
                 o->set_ixx(1e300), o->set_iyy(1e300), o->set_izz(1e300);
               }),
               "plant.bodies[0].inertia_offset", "within 1e+06 kg m^2");
}

}  // namespace
}  // namespace capture
