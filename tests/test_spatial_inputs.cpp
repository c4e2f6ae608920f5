// Hostile and mistaken inputs around URDF scenarios:
// URDF text that is not UTF-8 is refused by name (robot.urdf is a protobuf
// string: another encoding would be rewritten on its way into scenario.json,
// so the recorded scenario would not be what ran), and a sweep cannot switch
// a URDF robot into a planar one through robot.base.*.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <cmath>
#include <limits>

#include "scenario/scenario_io.h"
#include "core/spatial/simulator.h"
#include "scenario/sweep.h"

namespace capture {
namespace {

namespace fs = std::filesystem;

/// The shipped file scenarios/<folder><file>, urdf_file inlined (not validated).
v1::Scenario shipped_file(const std::string& folder, const std::string& file) {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + folder;
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(dir + file, sc, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(sc, dir, io::robots_dir(), fe)) << fe.to_string();
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdf);
  return sc;
}

v1::Scenario servicer_case() { return shipped_file("", "open_loop_servicer_7dof.json"); }

bool has_error(const v1::Scenario& sc, const std::string& field, const std::string& part) {
  for (const auto& e : io::validate(sc))
    if (e.field == field && e.rule.find(part) != std::string::npos) return true;
  return false;
}

TEST(Utf8, FirstMalformedByte) {
  EXPECT_EQ(io::invalid_utf8_at("plain ascii"), std::string_view::npos);
  EXPECT_EQ(io::invalid_utf8_at("M\xc3\xbcller \xe2\x82\xac \xf0\x9f\x9a\x80"), std::string_view::npos);  // ü € rocket
  EXPECT_EQ(io::invalid_utf8_at("M\xfcller"), 1u);             // Latin-1 ü
  EXPECT_EQ(io::invalid_utf8_at("ab\xc0\xaf"), 2u);            // overlong '/'
  EXPECT_EQ(io::invalid_utf8_at("x\xed\xa0\x80"), 1u);         // surrogate U+D800
  EXPECT_EQ(io::invalid_utf8_at("\xf4\x90\x80\x80"), 0u);      // past U+10FFFF
  EXPECT_EQ(io::invalid_utf8_at("abc\xe2\x82"), 3u);           // truncated at the end
}

TEST(Utf8, InlineUrdfNotUtf8IsNamed) {
  v1::Scenario sc = servicer_case();
  ASSERT_TRUE(io::validate(sc).empty());
  std::string text = sc.robot().urdf();
  const std::size_t at = text.find("<robot");
  text.insert(at, "<!-- M\xfcller -->\n");
  sc.mutable_robot()->set_urdf(text);
  EXPECT_TRUE(has_error(sc, "robot.urdf", "not UTF-8 text (byte " + std::to_string(at + 6) + " starts"));
}

TEST(Utf8, UrdfFileNotUtf8IsRefusedBeforeInlining) {
  const fs::path dir = fs::temp_directory_path() / ("capture_test_utf8_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string text = servicer_case().robot().urdf();
  text.insert(text.find("<robot"), "<!-- M\xfcller -->\n");
  std::ofstream(dir / "latin1.urdf") << text;
  v1::Scenario sc = servicer_case();
  sc.mutable_robot()->set_urdf_file("latin1.urdf");
  io::FieldError fe;
  EXPECT_FALSE(io::resolve_urdf_file(sc, dir.string(), "", fe));
  EXPECT_EQ(fe.field, "robot.urdf_file");
  EXPECT_NE(fe.rule.find("not UTF-8"), std::string::npos) << fe.rule;
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdfFile);  // nothing half-inlined
  fs::remove_all(dir);
}

TEST(SweepOneof, PlanarFieldOnUrdfRobotIsRefusedByName) {
  v1::Scenario sc = servicer_case();
  const std::string urdf = sc.robot().urdf();
  std::string error;
  EXPECT_FALSE(io::set_field(sc, "robot.base.mass", 500.0, error));
  EXPECT_NE(error.find("robot.base.mass"), std::string::npos) << error;
  EXPECT_NE(error.find("'urdf'"), std::string::npos) << error;
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdf);  // the URDF is still there
  EXPECT_EQ(sc.robot().urdf(), urdf);
  // A spatial field sweeps as before.
  EXPECT_TRUE(io::set_field(sc, "initial_state.base_angular_velocity.z", 0.01, error)) << error;
  EXPECT_EQ(sc.initial_state().base_angular_velocity().z(), 0.01);
  EXPECT_TRUE(io::validate(sc).empty());
  // And a planar robot still sweeps its base.
  v1::Scenario planar;
  planar.mutable_robot()->mutable_base()->set_mass(100.0);
  EXPECT_TRUE(io::set_field(planar, "robot.base.mass", 120.0, error)) << error;
  EXPECT_EQ(planar.robot().base().mass(), 120.0);
}


/// The joint trajectory of a run, every row.
struct Recorder : spatial::SpatialSink {
  std::vector<spatial::VecV> q, tau;
  std::vector<Eigen::Vector3d> reaction_moment;
  void on_sample(const spatial::SpatialSample& s) override {
    q.push_back(s.q);
    tau.push_back(s.tau);
    reaction_moment.push_back(s.reaction_moment);
  }
};

// Free-floating dynamics do not depend on where the base is: the same run
// with the base 7,000 km from the world origin (an orbit radius) moves the
// arm identically, and the angular momentum drift stays at round-off (the
// review found 8 % errors and a FAILED run there before the algebra was
// written about the base origin).
TEST(FarFromTheOrigin, SameMotionAndMomentumDrift) {
  const v1::Scenario near = servicer_case();
  v1::Scenario far = near;
  far.mutable_initial_state()->mutable_base_position()->set_x(7e6);
  far.mutable_initial_state()->mutable_base_position()->set_y(-3e6);
  ASSERT_TRUE(io::validate(far).empty());
  Recorder a, b;
  spatial::SpatialSimulator sa(io::to_spatial(near)), sb(io::to_spatial(far));
  const spatial::SpatialSummary ra = sa.run(a), rb = sb.run(b);
  ASSERT_EQ(ra.outcome, Outcome::kCompleted);
  ASSERT_EQ(rb.outcome, Outcome::kCompleted);
  ASSERT_EQ(a.q.size(), b.q.size());
  double dq = 0.0, qmax = 0.0, dT = 0.0, Tmax = 0.0;
  for (std::size_t k = 0; k < a.q.size(); ++k) {
    dq = std::max(dq, (a.q[k] - b.q[k]).cwiseAbs().maxCoeff());
    qmax = std::max(qmax, a.q[k].cwiseAbs().maxCoeff());
    dT = std::max(dT, (a.reaction_moment[k] - b.reaction_moment[k]).norm());
    Tmax = std::max(Tmax, a.reaction_moment[k].norm());
  }
  EXPECT_LE(dq, 1e-12 * qmax);
  EXPECT_LE(dT, 1e-9 * Tmax);
  EXPECT_LT(rb.angular_momentum_drift, 1e-9) << "near the origin: " << ra.angular_momentum_drift;
  EXPECT_LT(rb.linear_momentum_drift, 1e-9);
}


// ------------------------------------------------------------------ closed-loop fields

/// A shipped closed-loop file, urdf_file inlined.
v1::Scenario closed_loop_case(const std::string& file) {
  v1::Scenario sc = shipped_file("spatial/", file);
  for (const auto& e : io::validate(sc)) ADD_FAILURE() << file << ": " << e.to_string();
  return sc;
}
v1::Scenario paper_urdf() { return closed_loop_case("paper_t1_45deg_free_shape_lse.json"); }
v1::Scenario servicer_closed() { return closed_loop_case("servicer_7dof_free_shape_lse_position.json"); }

v1::Scenario planar_case() {
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", sc, err))
      << err;
  EXPECT_TRUE(io::validate(sc).empty());
  return sc;
}

std::string all_errors(const v1::Scenario& sc) {
  std::string m;
  for (const auto& e : io::validate(sc)) m += e.to_string() + "\n";
  return m;
}

TEST(TargetVec3, WireAndJsonCompatibleWithTheVec2ItWas) {
  v1::Vec2 old;
  old.set_x(0.613604);
  old.set_y(-0.212132);
  v1::Vec3 now;
  ASSERT_TRUE(now.ParseFromString(old.SerializeAsString()));
  EXPECT_EQ(now.x(), old.x());
  EXPECT_EQ(now.y(), old.y());
  EXPECT_EQ(now.z(), 0.0);
  // A planar file's {"x", "y"} parses and still validates (every shipped planar file: test_validation).
  const v1::Scenario p = planar_case();
  EXPECT_EQ(p.target().position().x(), 0.613604);
  EXPECT_EQ(p.target().position().z(), 0.0);
}

TEST(PlanarRobot, RefusesTheSpatialFieldsByName) {
  v1::Scenario sc = planar_case();
  sc.mutable_target()->mutable_position()->set_z(0.1);
  EXPECT_TRUE(has_error(sc, "target.position.z", "must be 0 for a planar robot")) << all_errors(sc);
  sc = planar_case();
  sc.mutable_target()->mutable_velocity()->set_x(0.1);
  EXPECT_TRUE(has_error(sc, "target.velocity", "URDF robots only")) << all_errors(sc);
  sc = planar_case();
  sc.mutable_capture()->set_task(v1::Capture::POSITION_XY);
  EXPECT_TRUE(has_error(sc, "capture.task", "URDF robots only")) << all_errors(sc);
  sc = planar_case();
  sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  EXPECT_TRUE(has_error(sc, "solver.reaction_axes", "URDF robots only")) << all_errors(sc);
  sc = planar_case();
  sc.mutable_solver()->set_length_scale(1.0);
  EXPECT_TRUE(has_error(sc, "solver.length_scale", "URDF robots only")) << all_errors(sc);
  sc = planar_case();
  sc.mutable_solver()->add_joint_bounds()->set_joint("joint_1");
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds", "robot.links[i].limits")) << all_errors(sc);
}

TEST(UrdfTarget, HeadingAndSpeedArePlanarOnly) {
  v1::Scenario sc = paper_urdf();
  sc.mutable_target()->set_heading(0.5);
  EXPECT_TRUE(has_error(sc, "target.heading", "use target.velocity")) << all_errors(sc);
  sc = paper_urdf();
  sc.mutable_target()->set_speed(0.1);
  EXPECT_TRUE(has_error(sc, "target.speed", "use target.velocity")) << all_errors(sc);
  sc = paper_urdf();
  sc.mutable_target()->mutable_velocity()->set_z(std::nan(""));
  EXPECT_TRUE(has_error(sc, "target.velocity.z", "finite")) << all_errors(sc);
  sc = paper_urdf();
  sc.mutable_target()->mutable_velocity()->set_x(150.0);
  EXPECT_TRUE(has_error(sc, "target.velocity", "at most 100 m/s")) << all_errors(sc);
  sc = paper_urdf();
  sc.mutable_target()->mutable_position()->set_z(std::numeric_limits<double>::infinity());
  EXPECT_TRUE(has_error(sc, "target.position.z", "finite")) << all_errors(sc);
  sc = paper_urdf();
  sc.clear_target();
  EXPECT_TRUE(has_error(sc, "target", "is required with capture.method FREE_SHAPE")) << all_errors(sc);
}

TEST(UrdfMethod, ParametricNeedsAMovingTarget) {
  // PARAMETRIC takes POSITION (the default) and POSE too, by the 3D plan.
  v1::Scenario sc = closed_loop_case("paper_t1_45deg_parametric_lse.json");
  sc.mutable_capture()->clear_task();  // default POSITION
  sc.mutable_solver()->set_kind(v1::Solver::LS);
  sc.mutable_solver()->clear_reaction_axes();
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  sc.mutable_target()->clear_velocity();
  EXPECT_TRUE(has_error(sc, "target.velocity", "must be non-zero for the PARAMETRIC method")) << all_errors(sc);
  sc = closed_loop_case("paper_t1_45deg_parametric_lse.json");
  sc.mutable_capture()->set_task(v1::Capture::POSE);  // 3 joints: LSE needs 6 + 1 with reaction Z
  EXPECT_TRUE(has_error(sc, "solver.kind", "the robot has 3 (3 < 6 + 1)")) << all_errors(sc);
  EXPECT_EQ(io::validate(sc).size(), 1u) << all_errors(sc);
  sc = closed_loop_case("paper_t1_45deg_parametric_lse.json");
  sc.mutable_target()->mutable_velocity()->set_x(0.0);
  sc.mutable_target()->mutable_velocity()->set_y(0.0);
  sc.mutable_target()->mutable_velocity()->set_z(0.1);
  EXPECT_TRUE(has_error(sc, "target.velocity", "non-zero x-y component for the PARAMETRIC")) << all_errors(sc);
  // FREE_SHAPE takes any task.
  sc = paper_urdf();
  sc.mutable_capture()->set_task(v1::Capture::POSITION);
  sc.mutable_solver()->set_kind(v1::Solver::LS);
  sc.mutable_solver()->clear_reaction_axes();  // LS does not use them
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  // Unspecified method, and open_loop with a closed-loop method.
  sc = paper_urdf();
  sc.mutable_capture()->clear_method();
  EXPECT_TRUE(has_error(sc, "capture.method", "OPEN_LOOP, FREE_SHAPE or PARAMETRIC")) << all_errors(sc);
  sc = paper_urdf();
  sc.mutable_open_loop()->add_joints();
  EXPECT_TRUE(has_error(sc, "open_loop", "applies to capture.method OPEN_LOOP only, got FREE_SHAPE")) << all_errors(sc);
  // OPEN_LOOP keeps its rules: a task is a capture field it does not use.
  sc = servicer_case();
  sc.mutable_capture()->set_task(v1::Capture::POSE);
  EXPECT_TRUE(has_error(sc, "capture", "only capture.method applies to OPEN_LOOP")) << all_errors(sc);
  // A closed-loop URDF run may sample its controller; OPEN_LOOP has none.
  sc = paper_urdf();
  sc.mutable_sim()->set_control_rate(100.0);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  sc = servicer_case();
  sc.mutable_sim()->set_control_rate(100.0);
  EXPECT_TRUE(has_error(sc, "sim.control_rate", "OPEN_LOOP")) << all_errors(sc);
}

// n >= k + r (LSE, LSEI), n >= k (LS), n >= k + 1 (WEIGHTED): the counts in
// the message are checked against the task and axes tables written here.
TEST(JointCount, TheRuleNamesTheCounts) {
  struct Case {
    bool servicer;  // n = 7, else paper_planar n = 3
    v1::Capture::Task task;
    v1::Solver::ReactionAxes axes;
    v1::Solver::Kind kind;
    const char* message;  // empty: valid
  };
  const Case cases[] = {
      {true, v1::Capture::POSE, v1::Solver::XYZ, v1::Solver::LSE,
       "LSE needs at least k + r = 6 + 3 = 9 moving joints for capture.task POSE with solver.reaction_axes XYZ "
       "(exact reactionless motion); the robot has 7 (7 < 6 + 3)"},
      {true, v1::Capture::POSE, v1::Solver::REACTION_AXES_UNSPECIFIED, v1::Solver::LSEI,
       "LSEI needs at least k + r = 6 + 3 = 9 moving joints for capture.task POSE with solver.reaction_axes XYZ "
       "(exact reactionless motion); the robot has 7 (7 < 6 + 3)"},
      {true, v1::Capture::POSE, v1::Solver::Z, v1::Solver::LSE, ""},       // 6 + 1 = 7
      {true, v1::Capture::POSE, v1::Solver::REACTION_AXES_UNSPECIFIED, v1::Solver::LS, ""},  // 6
      {true, v1::Capture::POSE, v1::Solver::XYZ, v1::Solver::WEIGHTED, ""},  // 6 + 1
      {true, v1::Capture::POSITION, v1::Solver::XYZ, v1::Solver::LSE, ""},   // 3 + 3
      {false, v1::Capture::POSITION, v1::Solver::XYZ, v1::Solver::LSE,
       "LSE needs at least k + r = 3 + 3 = 6 moving joints for capture.task POSITION with solver.reaction_axes XYZ "
       "(exact reactionless motion); the robot has 3 (3 < 3 + 3)"},
      {false, v1::Capture::POSITION_XY, v1::Solver::XYZ, v1::Solver::LSE,
       "LSE needs at least k + r = 2 + 3 = 5 moving joints for capture.task POSITION_XY with solver.reaction_axes XYZ "
       "(exact reactionless motion); the robot has 3 (3 < 2 + 3)"},
      {false, v1::Capture::TASK_UNSPECIFIED, v1::Solver::Z, v1::Solver::LSE,
       "LSE needs at least k + r = 3 + 1 = 4 moving joints for capture.task POSITION with solver.reaction_axes Z "
       "(exact reactionless motion); the robot has 3 (3 < 3 + 1)"},
      {false, v1::Capture::POSITION_XY, v1::Solver::Z, v1::Solver::LSE, ""},  // the paper: 2 + 1 = 3
      {false, v1::Capture::POSITION, v1::Solver::REACTION_AXES_UNSPECIFIED, v1::Solver::LS, ""},  // 3
      {false, v1::Capture::POSE, v1::Solver::REACTION_AXES_UNSPECIFIED, v1::Solver::LS,
       "LS needs at least k = 6 moving joints for capture.task POSE; the robot has 3 (3 < 6)"},
      {false, v1::Capture::POSITION, v1::Solver::Z, v1::Solver::WEIGHTED,
       "WEIGHTED needs at least k + 1 = 3 + 1 = 4 moving joints for capture.task POSITION (one redundant joint to "
       "minimise the reaction); the robot has 3 (3 < 3 + 1)"},
      {false, v1::Capture::POSITION_XY, v1::Solver::XYZ, v1::Solver::WEIGHTED, ""},  // 2 + 1
  };
  for (const Case& c : cases) {
    v1::Scenario sc = c.servicer ? servicer_closed() : paper_urdf();
    sc.mutable_capture()->set_task(c.task);
    sc.mutable_solver()->set_reaction_axes(c.axes);
    sc.mutable_solver()->set_kind(c.kind);
    const std::string msg = c.message;
    SCOPED_TRACE(msg);
    if (msg.empty()) {
      EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
    } else {
      const auto errors = io::validate(sc);
      ASSERT_EQ(errors.size(), 1u) << all_errors(sc);
      EXPECT_EQ(errors[0].field, "solver.kind");
      EXPECT_EQ(errors[0].rule, msg);
    }
  }
}

TEST(UrdfSolver, LengthScaleRecoveryAndJointBounds) {
  v1::Scenario sc = servicer_closed();
  sc.mutable_capture()->set_task(v1::Capture::POSE);
  sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  sc.mutable_solver()->set_length_scale(0.0);
  EXPECT_TRUE(has_error(sc, "solver.length_scale", "must be within [0.001, 1000] m, got 0")) << all_errors(sc);
  sc = servicer_closed();
  sc.mutable_solver()->mutable_attitude_recovery();  // URDF robots too, with reaction axes XYZ
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  EXPECT_TRUE(has_error(sc, "solver.reaction_axes", "with solver.attitude_recovery")) << all_errors(sc);

  auto with_bound = [](v1::Scenario sc, const std::string& joint, double lo, double hi) {
    sc.mutable_solver()->set_kind(v1::Solver::LSEI);  // the only solver that takes them
    auto* b = sc.mutable_solver()->add_joint_bounds();
    b->set_joint(joint);
    b->set_qdd_min(lo);
    b->set_qdd_max(hi);
    return sc;
  };
  EXPECT_TRUE(io::validate(with_bound(servicer_closed(), "elbow_pitch", -0.5, 0.5)).empty());
  sc = with_bound(servicer_closed(), "elbow", -0.5, 0.5);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].joint", "'elbow' is not a moving joint of the URDF; its moving joints: "
                                                            "'shoulder_yaw'"))
      << all_errors(sc);
  sc = with_bound(servicer_closed(), "gripper_mount", -0.5, 0.5);  // a fixed joint
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].joint", "not a moving joint")) << all_errors(sc);
  sc = with_bound(servicer_closed(), "", -0.5, 0.5);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].joint", "must name a moving joint")) << all_errors(sc);
  sc = with_bound(with_bound(servicer_closed(), "wrist_roll", -0.5, 0.5), "wrist_roll", -1.0, 1.0);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[1].joint", "'wrist_roll' is listed twice")) << all_errors(sc);
  sc = with_bound(servicer_closed(), "wrist_roll", 0.5, -0.5);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0]", "qdd_min must be <= qdd_max")) << all_errors(sc);
  sc = with_bound(servicer_closed(), "wrist_roll", 0.1, 0.5);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].qdd_min", "must be <= 0")) << all_errors(sc);
  sc = with_bound(servicer_closed(), "wrist_roll", -0.5, -0.1);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].qdd_max", "must be >= 0")) << all_errors(sc);
  sc = with_bound(servicer_closed(), "wrist_roll", -std::numeric_limits<double>::infinity(), 0.5);
  EXPECT_TRUE(has_error(sc, "solver.joint_bounds[0].qdd_min", "finite")) << all_errors(sc);
  // LSEI starts within the URDF's lower/upper.
  sc = servicer_closed();
  sc.mutable_solver()->set_kind(v1::Solver::LSEI);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  sc.mutable_initial_state()->set_q(3, -3.0);  // elbow_pitch: [-2.618, 2.618]
  EXPECT_TRUE(has_error(sc, "initial_state.q[3]", "within the URDF limits of joint 'elbow_pitch'")) << all_errors(sc);
  // LSEI on a robot whose joints have no limits at all: allowed, bounds inactive.
  sc = paper_urdf();
  sc.mutable_solver()->set_kind(v1::Solver::LSEI);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
}

TEST(ToSpatial, ClosedLoopFieldsAndDefaults) {
  v1::Scenario msg = servicer_closed();
  msg.mutable_capture()->clear_task();
  msg.mutable_solver()->clear_reaction_axes();
  msg.mutable_solver()->set_kind(v1::Solver::LSEI);
  auto* b = msg.mutable_solver()->add_joint_bounds();
  b->set_joint("elbow_pitch");
  b->set_qdd_min(-0.25);
  b->set_qdd_max(0.5);
  ASSERT_TRUE(io::validate(msg).empty()) << all_errors(msg);
  const spatial::SpatialScenario sc = io::to_spatial(msg);
  EXPECT_EQ(sc.method, spatial::SpatialMethod::kFreeShape);
  EXPECT_EQ(sc.task, spatial::TaskKind::kPosition);           // default
  EXPECT_EQ(sc.reaction_axes, spatial::ReactionAxes::kXYZ);  // default
  EXPECT_EQ(sc.solver.kind, SolverKind::kLSEI);
  EXPECT_EQ(sc.solver.length_scale, 1.0);  // default
  v1::Scenario pose = servicer_closed();
  pose.mutable_capture()->set_task(v1::Capture::POSE);
  pose.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  pose.mutable_solver()->set_length_scale(0.4);
  ASSERT_TRUE(io::validate(pose).empty()) << all_errors(pose);
  EXPECT_EQ(io::to_spatial(pose).solver.length_scale, 0.4);
  EXPECT_EQ(sc.target.position0_world.x(), msg.target().position().x());
  EXPECT_EQ(sc.target.position0_world.z(), msg.target().position().z());
  EXPECT_EQ(sc.target.velocity_world.z(), msg.target().velocity().z());
  ASSERT_EQ(sc.limits.size(), 7u);
  // The URDF text: elbow_pitch (joint 4) lower="-2.618" upper="2.618" velocity="0.2".
  EXPECT_EQ(sc.limits[3].q_min, -2.618);
  EXPECT_EQ(sc.limits[3].q_max, 2.618);
  EXPECT_EQ(sc.limits[3].qd_max, 0.2);
  EXPECT_EQ(sc.limits[3].qdd_min, -0.25);
  EXPECT_EQ(sc.limits[3].qdd_max, 0.5);
  EXPECT_EQ(sc.limits[0].qdd_max, std::numeric_limits<double>::infinity());  // not listed: unbounded
  // paper_planar: continuous joints, no limits.
  const spatial::SpatialScenario pp = io::to_spatial(paper_urdf());
  EXPECT_EQ(pp.task, spatial::TaskKind::kPositionXY);
  EXPECT_EQ(pp.reaction_axes, spatial::ReactionAxes::kZ);
  for (const auto& l : pp.limits) {
    EXPECT_EQ(l.q_min, -std::numeric_limits<double>::infinity());
    EXPECT_EQ(l.qd_max, std::numeric_limits<double>::infinity());
  }
  // The summary names the task and the axes.
  spatial::SpatialSummary s;
  s.outcome = Outcome::kCompleted;
  s.solver = "LSE";
  s.captured = true;
  s.capture_time = 4.5;
  const v1::RunSummary p = io::to_proto(s, sc);
  EXPECT_EQ(p.method(), "FREE_SHAPE");
  EXPECT_EQ(p.solver(), "LSE");
  EXPECT_EQ(p.task(), "POSITION");
  EXPECT_EQ(p.reaction_axes(), "XYZ");
  spatial::SpatialScenario ls = sc;
  ls.solver.kind = SolverKind::kLS;
  EXPECT_EQ(io::to_proto(s, ls).reaction_axes(), "");  // LS does not use the reaction
  EXPECT_TRUE(p.captured());
  EXPECT_EQ(p.capture_time(), 4.5);
  EXPECT_EQ(p.min_task_sigma(), 0.0);  // never met (infinite): 0 in JSON
  const v1::RunSummary o = io::to_proto(s, io::to_spatial(servicer_case()));
  EXPECT_EQ(o.method(), "OPEN_LOOP");
  EXPECT_EQ(o.task(), "");
}

// ------------------------------------------------------------------ what validate once let through

/// The failure text of a run the simulator refuses at t = 0 (empty if it runs).
std::string simulator_refusal(const v1::Scenario& msg) {
  v1::Scenario short_run = msg;
  short_run.mutable_sim()->set_duration(0.01);
  spatial::SpatialSimulator sim(io::to_spatial(short_run));
  Recorder rec;
  const spatial::SpatialSummary r = sim.run(rec);
  return r.outcome == Outcome::kFailed ? std::string(r.failure.data()) : std::string();
}

/// The servicer's closed-loop file turned into a PARAMETRIC case that passes every other rule.
v1::Scenario servicer_parametric() {
  v1::Scenario sc = servicer_closed();
  sc.mutable_capture()->set_method(v1::Capture::PARAMETRIC);
  sc.mutable_capture()->set_task(v1::Capture::POSITION_XY);
  return sc;
}

// Item 1: PARAMETRIC's planar-chain checks are validate's, with the
// simulator's words: the servicer's first joint turns about z, its second
// (shoulder_pitch, axis "0 1 0" in the URDF text) does not.
TEST(SpatialReviewParametric, NonPlanarChainIsRefusedByValidateAsByTheSimulator) {
  const v1::Scenario sc = servicer_parametric();
  const auto errors = io::validate(sc);
  ASSERT_EQ(errors.size(), 1u) << all_errors(sc);
  EXPECT_EQ(errors[0].field, "capture.method");
  EXPECT_NE(errors[0].rule.find("all joint axes along z"), std::string::npos) << errors[0].rule;
  EXPECT_NE(errors[0].rule.find("an axis not along the base z axis at joint shoulder_pitch"), std::string::npos)
      << errors[0].rule;
  EXPECT_EQ(simulator_refusal(sc), errors[0].rule);  // the same check, the same words
}

// Item 1: the base must start turned about z only (|qx|, |qy| <= 1e-9).
TEST(SpatialReviewParametric, TiltedBaseIsRefusedByValidateAsByTheSimulator) {
  v1::Scenario sc = closed_loop_case("paper_t1_45deg_parametric_lse.json");
  auto* q = sc.mutable_initial_state()->mutable_base_orientation();
  q->set_w(std::cos(0.05));
  q->set_x(std::sin(0.05));  // 0.1 rad about x
  const auto errors = io::validate(sc);
  ASSERT_EQ(errors.size(), 1u) << all_errors(sc);
  EXPECT_EQ(errors[0].field, "capture.method");
  EXPECT_NE(errors[0].rule.find("initial_state.base_orientation must be a rotation about the world z axis"),
            std::string::npos) << errors[0].rule;
  EXPECT_NE(simulator_refusal(sc).find("not a rotation about the world z axis"), std::string::npos);
  // Just inside the tolerance, and a turn about z: valid, and the simulator runs.
  q->set_w(1.0);
  q->set_x(0.5e-9);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  q->set_w(std::cos(0.3));
  q->set_x(0.0);
  q->set_z(std::sin(0.3));
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  EXPECT_EQ(simulator_refusal(sc), "");
  // FREE_SHAPE takes a tilted base and a non-planar chain.
  v1::Scenario free_shape = servicer_closed();
  free_shape.mutable_initial_state()->mutable_base_orientation()->set_w(std::cos(0.05));
  free_shape.mutable_initial_state()->mutable_base_orientation()->set_x(std::sin(0.05));
  EXPECT_TRUE(io::validate(free_shape).empty()) << all_errors(free_shape);
}

// Item 2: the spatial loop has no plan-fit search, so PARAMETRIC + LSEI is
// refused; FREE_SHAPE + LSEI and FREE_SHAPE + max_ee_acceleration stay.
TEST(SpatialReviewParametric, LseiNeedsThePlanarPlanFit) {
  v1::Scenario sc = closed_loop_case("paper_t1_45deg_parametric_lse.json");
  sc.mutable_solver()->set_kind(v1::Solver::LSEI);
  const auto errors = io::validate(sc);
  ASSERT_EQ(errors.size(), 1u) << all_errors(sc);
  EXPECT_EQ(errors[0].to_string(),
            "capture.method: PARAMETRIC with solver.kind LSEI needs the plan-fit search, which is planar only for now");
  sc = paper_urdf();
  sc.mutable_solver()->set_kind(v1::Solver::LSEI);
  sc.mutable_capture()->set_max_ee_acceleration(0.05);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  // The planar engine keeps PARAMETRIC + LSEI (its planner moves the plan to fit the bounds).
  v1::Scenario planar;
  std::string err;
  ASSERT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_parametric_lse.json",
                                     planar, err)) << err;
  planar.mutable_solver()->set_kind(v1::Solver::LSEI);
  EXPECT_TRUE(io::validate(planar).empty()) << all_errors(planar);
}

// Item 3: fields a solver or task would silently ignore are refused by name.
TEST(SpatialReviewIgnoredFields, JointBoundsLengthScaleReactionAxes) {
  for (const auto kind : {v1::Solver::LS, v1::Solver::LSE, v1::Solver::WEIGHTED}) {
    v1::Scenario sc = servicer_closed();
    sc.mutable_solver()->set_kind(kind);
    sc.mutable_solver()->clear_reaction_axes();
    sc.mutable_solver()->add_joint_bounds()->set_joint("elbow_pitch");
    SCOPED_TRACE(v1::Solver::Kind_Name(kind));
    EXPECT_TRUE(has_error(sc, "solver.joint_bounds", "applies to LSEI only")) << all_errors(sc);
    EXPECT_EQ(io::validate(sc).size(), 1u) << all_errors(sc);
  }
  for (const auto task : {v1::Capture::TASK_UNSPECIFIED, v1::Capture::POSITION, v1::Capture::POSITION_XY}) {
    v1::Scenario sc = servicer_closed();
    sc.mutable_capture()->set_task(task);
    sc.mutable_solver()->set_length_scale(0.5);
    SCOPED_TRACE(v1::Capture::Task_Name(task));
    EXPECT_TRUE(has_error(sc, "solver.length_scale", "applies to capture.task POSE only")) << all_errors(sc);
    EXPECT_EQ(io::validate(sc).size(), 1u) << all_errors(sc);
  }
  for (const auto axes : {v1::Solver::XYZ, v1::Solver::Z}) {
    v1::Scenario sc = servicer_closed();
    sc.mutable_solver()->set_kind(v1::Solver::LS);
    sc.mutable_solver()->set_reaction_axes(axes);
    EXPECT_TRUE(has_error(sc, "solver.reaction_axes", "LS does not use the reaction")) << all_errors(sc);
    EXPECT_EQ(io::validate(sc).size(), 1u) << all_errors(sc);
    sc.mutable_solver()->set_kind(v1::Solver::WEIGHTED);  // WEIGHTED minimises it: the axes apply
    EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  }
}

// urdfdom reads a <limit> without lower / upper as 0 / 0: the loader takes
// that placeholder as "no position limit" and says so in a warning.
TEST(SpatialReviewUrdfLimits, MissingLowerUpperIsUnlimitedWithAWarning) {
  v1::Scenario sc = servicer_closed();
  std::string urdf = sc.robot().urdf();
  const std::string limit = R"(<limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>)";  // wrist_pitch
  const std::size_t at = urdf.find(limit);
  ASSERT_NE(at, std::string::npos);
  ASSERT_EQ(urdf.find(limit, at + 1), std::string::npos);  // only wrist_pitch's
  urdf.replace(at, limit.size(), R"(<limit velocity="0.3" effort="50"/>)");
  sc.mutable_robot()->set_urdf(urdf);
  EXPECT_EQ(io::to_spatial(sc).limits[5].q_min, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(io::to_spatial(sc).limits[5].q_max, std::numeric_limits<double>::infinity());
  EXPECT_EQ(io::to_spatial(sc).load_warnings.size(), 1u);
  sc.mutable_solver()->set_kind(v1::Solver::LSEI);
  std::vector<io::FieldError> warnings;
  EXPECT_TRUE(io::validate(sc, warnings).empty()) << all_errors(sc);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].to_string(),
            "robot.urdf: joint 'wrist_pitch': <limit> lower = upper = 0 (urdfdom's value when absent): position unlimited");
}

// Item 5: solver.length_scale within [1e-3, 1e3] m.
TEST(SpatialReviewLengthScale, Range) {
  for (const double v : {1e-3, 0.4, 1.0, 1e3}) {
    v1::Scenario sc = servicer_closed();
    sc.mutable_capture()->set_task(v1::Capture::POSE);
    sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
    sc.mutable_solver()->set_length_scale(v);
    EXPECT_TRUE(io::validate(sc).empty()) << v << ": " << all_errors(sc);
  }
  for (const double v : {-1.0, 0.0, 0.99e-3, 1.01e3, std::numeric_limits<double>::infinity()}) {
    v1::Scenario sc = servicer_closed();
    sc.mutable_capture()->set_task(v1::Capture::POSE);
    sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
    sc.mutable_solver()->set_length_scale(v);
    EXPECT_TRUE(has_error(sc, "solver.length_scale", std::isfinite(v) ? "must be within [0.001, 1000] m" : "finite"))
        << v << ": " << all_errors(sc);
  }
}

// Item 6: a URDF robot's reaction threshold defaults to 0.01, a planar
// robot's stays 0.1; a value in the file wins for both.
TEST(SpatialReviewReactionThreshold, UrdfDefaultIsOneHundredth) {
  v1::Scenario sc = servicer_closed();
  sc.mutable_solver()->clear_reaction_sigma_threshold();
  EXPECT_EQ(io::to_spatial(sc).solver.reaction_sigma_threshold, 0.01);
  EXPECT_EQ(io::kSpatialReactionSigmaThreshold, 0.01);
  sc.mutable_solver()->set_reaction_sigma_threshold(0.2);
  EXPECT_EQ(io::to_spatial(sc).solver.reaction_sigma_threshold, 0.2);
  v1::Scenario p = planar_case();
  p.mutable_solver()->clear_reaction_sigma_threshold();
  EXPECT_EQ(io::to_core(p).solver.reaction_sigma_threshold, 0.1);
  EXPECT_EQ(io::to_core(p).solver.reaction_sigma_threshold, SolverOptions{}.reaction_sigma_threshold);
}

// ------------------------------------------------------------------ the target in 3D, POSE capture

using Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void set_quat(v1::Quaternion* q, double w, double x, double y, double z) {
  q->set_w(w);
  q->set_x(x);
  q->set_y(y);
  q->set_z(z);
}
void set_vec(v1::Vec3* v, double x, double y, double z) {
  v->set_x(x);
  v->set_y(y);
  v->set_z(z);
}

/// The servicer's closed-loop file as a tumbling-target POSE case that uses
/// every field of the 3-D target and POSE capture (7 joints: LSE with reaction Z, 7 >= 6 + 1).
v1::Scenario servicer_pose_tumbling() {
  v1::Scenario sc = servicer_closed();
  sc.mutable_capture()->set_task(v1::Capture::POSE);
  sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  auto* t = sc.mutable_target();
  set_quat(t->mutable_orientation(), std::cos(0.2), 0.0, std::sin(0.2), 0.0);  // 0.4 rad about y
  set_vec(t->mutable_angular_velocity(), 0.03, -0.02, 0.05);
  set_vec(t->mutable_grasp()->mutable_position(), 0.1, -0.05, 0.2);
  set_quat(t->mutable_grasp()->mutable_orientation(), std::cos(0.3), 0.0, 0.0, std::sin(0.3));  // 0.6 rad about z
  auto* cap = sc.mutable_capture();
  cap->set_kp_rot(9.0);
  cap->set_kd_rot(6.0);
  cap->set_orientation_tolerance(2e-3);
  cap->set_angular_velocity_tolerance(3e-3);
  cap->set_hold_orientation_band(5e-3);
  cap->set_hold_angular_velocity_band(7e-3);
  return sc;
}

/// The single error of sc (fails the test if there is not exactly one).
io::FieldError only_error(const v1::Scenario& sc) {
  const auto errors = io::validate(sc);
  EXPECT_EQ(errors.size(), 1u) << all_errors(sc);
  return errors.empty() ? io::FieldError{} : errors[0];
}

// Nothing accepted is lost: every new field reaches the core as written (the
// quaternions normalised), and the summary carries the POSE errors.
TEST(TargetFrameInputs, TheGoodScenarioPassesAndEveryFieldReachesTheCore) {
  const v1::Scenario msg = servicer_pose_tumbling();
  ASSERT_TRUE(io::validate(msg).empty()) << all_errors(msg);
  const spatial::SpatialScenario sc = io::to_spatial(msg);
  EXPECT_NEAR(sc.target.orientation0.w(), std::cos(0.2), 1e-15);
  EXPECT_NEAR(sc.target.orientation0.y(), std::sin(0.2), 1e-15);
  EXPECT_EQ(sc.target.orientation0.x(), 0.0);
  EXPECT_EQ(sc.target.omega_world, Vector3d(0.03, -0.02, 0.05));
  EXPECT_TRUE(sc.target.tumbling());
  EXPECT_EQ(sc.target.grasp_position_body, Vector3d(0.1, -0.05, 0.2));
  EXPECT_NEAR(sc.target.grasp_orientation_body.z(), std::sin(0.3), 1e-15);
  EXPECT_NEAR(sc.target.grasp_orientation_body.w(), std::cos(0.3), 1e-15);
  EXPECT_EQ(sc.capture.kp_rot, 9.0);
  EXPECT_EQ(sc.capture.kd_rot, 6.0);
  EXPECT_EQ(sc.capture.orientation_tolerance, 2e-3);
  EXPECT_EQ(sc.capture.angular_velocity_tolerance, 3e-3);
  EXPECT_EQ(sc.capture.hold_orientation_band, 5e-3);
  EXPECT_EQ(sc.capture.hold_angular_velocity_band, 7e-3);
  // The grasp frame the core derives: R0 R_g at t = 0, written out here.
  const Eigen::Quaterniond expect = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vector3d::UnitY())) *
                                    Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Vector3d::UnitZ()));
  EXPECT_LT(sc.target.grasp(0.0).orientation.angularDistance(expect), 1e-12);
  // Absent: the documented defaults, identity quaternions, no spin, the body origin.
  v1::Scenario bare = servicer_closed();
  bare.mutable_capture()->set_task(v1::Capture::POSE);
  bare.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  ASSERT_TRUE(io::validate(bare).empty()) << all_errors(bare);
  const spatial::SpatialScenario d = io::to_spatial(bare);
  EXPECT_EQ(d.capture.kp_rot, 7.7);
  EXPECT_EQ(d.capture.kd_rot, 5.0);
  EXPECT_EQ(d.capture.orientation_tolerance, 1e-3);
  EXPECT_EQ(d.capture.angular_velocity_tolerance, 1e-3);
  EXPECT_EQ(d.capture.hold_orientation_band, 0.0);  // 0: twice the tolerance
  EXPECT_EQ(d.capture.hold_angular_velocity_band, 0.0);
  EXPECT_EQ(d.target.orientation0.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(d.target.grasp_orientation_body.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_FALSE(d.target.tumbling());
  EXPECT_EQ(d.target.grasp_position_body, Vector3d::Zero());
  // An all-zero quaternion is absent (the identity), as initial_state.base_orientation.
  v1::Scenario zero = msg;
  set_quat(zero.mutable_target()->mutable_orientation(), 0, 0, 0, 0);
  set_quat(zero.mutable_target()->mutable_grasp()->mutable_orientation(), 0, 0, 0, 0);
  ASSERT_TRUE(io::validate(zero).empty()) << all_errors(zero);
  EXPECT_EQ(io::to_spatial(zero).target.orientation0.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(io::to_spatial(zero).target.grasp_orientation_body.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  // Within 1e-6 of unit: accepted and normalised.
  v1::Scenario near_unit = msg;
  set_quat(near_unit.mutable_target()->mutable_orientation(), 1.0 + 5e-7, 0, 0, 0);
  ASSERT_TRUE(io::validate(near_unit).empty()) << all_errors(near_unit);
  EXPECT_EQ(io::to_spatial(near_unit).target.orientation0.w(), 1.0);
  // The summary: the four POSE errors for a POSE run, 0 (absent) for another task.
  spatial::SpatialSummary s;
  s.outcome = Outcome::kCompleted;
  s.captured = true;
  s.capture_orientation_error = 4e-4;
  s.capture_angular_velocity_error = 5e-4;
  s.hold_max_orientation_error = 6e-4;
  s.hold_max_angular_velocity_error = 7e-4;
  const v1::RunSummary p = io::to_proto(s, sc);
  EXPECT_EQ(p.capture_orientation_error(), 4e-4);
  EXPECT_EQ(p.capture_angular_velocity_error(), 5e-4);
  EXPECT_EQ(p.hold_max_orientation_error(), 6e-4);
  EXPECT_EQ(p.hold_max_angular_velocity_error(), 7e-4);
  EXPECT_NE(io::summary_json(p).find("\"capture_orientation_error\": 0.0004"), std::string::npos) << io::summary_json(p);
  EXPECT_EQ(io::to_proto(s, io::to_spatial(servicer_closed())).capture_orientation_error(), 0.0);
}

TEST(TargetFrameInputs, QuaternionsAreUnitAndFinite) {
  for (const char* which : {"target.orientation", "target.grasp.orientation"}) {
    SCOPED_TRACE(which);
    auto field = [&](v1::Scenario& sc) {
      return std::string(which) == "target.orientation" ? sc.mutable_target()->mutable_orientation()
                                                        : sc.mutable_target()->mutable_grasp()->mutable_orientation();
    };
    v1::Scenario sc = servicer_pose_tumbling();
    set_quat(field(sc), 1.0, 0.0, 0.0, 0.1);  // |q| = 1.005
    io::FieldError e = only_error(sc);
    EXPECT_EQ(e.field, which);
    EXPECT_NE(e.rule.find("must be a unit quaternion (w, x, y, z) within 1e-6, got |q| = 1.00498"), std::string::npos)
        << e.rule;
    sc = servicer_pose_tumbling();
    set_quat(field(sc), 1.0 + 2e-6, 0.0, 0.0, 0.0);
    EXPECT_EQ(only_error(sc).field, which);
    sc = servicer_pose_tumbling();
    set_quat(field(sc), 1.0, kNaN, 0.0, 0.0);
    e = only_error(sc);
    EXPECT_EQ(e.field, std::string(which) + ".x");
    EXPECT_NE(e.rule.find("must be a finite number"), std::string::npos) << e.rule;
  }
}

TEST(TargetFrameInputs, AngularVelocityAndGraspOffsetAreFiniteAndCapped) {
  v1::Scenario sc = servicer_pose_tumbling();
  set_vec(sc.mutable_target()->mutable_angular_velocity(), 0.0, kInf, 0.0);
  io::FieldError e = only_error(sc);
  EXPECT_EQ(e.field, "target.angular_velocity.y");
  EXPECT_NE(e.rule.find("finite"), std::string::npos) << e.rule;
  // |omega| <= 1 rad/s: 0.6^2 + 0.8^2 = 1 passes, a little more does not.
  sc = servicer_pose_tumbling();
  set_vec(sc.mutable_target()->mutable_angular_velocity(), 0.6, 0.0, 0.8);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  set_vec(sc.mutable_target()->mutable_angular_velocity(), 0.6, 0.0, 0.81);
  e = only_error(sc);
  EXPECT_EQ(e.field, "target.angular_velocity");
  EXPECT_NE(e.rule.find("|angular_velocity| must be at most 1 rad/s"), std::string::npos) << e.rule;
  // |r_g| <= 100 m.
  sc = servicer_pose_tumbling();
  set_vec(sc.mutable_target()->mutable_grasp()->mutable_position(), kNaN, 0.0, 0.0);
  e = only_error(sc);
  EXPECT_EQ(e.field, "target.grasp.position.x");
  EXPECT_NE(e.rule.find("finite"), std::string::npos) << e.rule;
  set_vec(sc.mutable_target()->mutable_grasp()->mutable_position(), 60.0, 0.0, 80.0);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  set_vec(sc.mutable_target()->mutable_grasp()->mutable_position(), 60.0, 0.0, 80.5);
  e = only_error(sc);
  EXPECT_EQ(e.field, "target.grasp.position");
  EXPECT_NE(e.rule.find("|position| must be at most 100 m"), std::string::npos) << e.rule;
}

TEST(TargetFrameInputs, PlanarRobotsRefuseTheRigidBodyTargetAndTheRotationFields) {
  struct Case {
    const char* field;
    void (*set)(v1::Scenario&);
  };
  const Case cases[] = {
      {"target.orientation", [](v1::Scenario& s) { s.mutable_target()->mutable_orientation()->set_w(1.0); }},
      {"target.angular_velocity", [](v1::Scenario& s) { s.mutable_target()->mutable_angular_velocity()->set_z(0.1); }},
      {"target.grasp", [](v1::Scenario& s) { s.mutable_target()->mutable_grasp()->mutable_position()->set_x(0.1); }},
      {"capture.kp_rot", [](v1::Scenario& s) { s.mutable_capture()->set_kp_rot(7.7); }},
      {"capture.kd_rot", [](v1::Scenario& s) { s.mutable_capture()->set_kd_rot(5.0); }},
      {"capture.orientation_tolerance", [](v1::Scenario& s) { s.mutable_capture()->set_orientation_tolerance(1e-3); }},
      {"capture.angular_velocity_tolerance",
       [](v1::Scenario& s) { s.mutable_capture()->set_angular_velocity_tolerance(1e-3); }},
      {"capture.hold_orientation_band", [](v1::Scenario& s) { s.mutable_capture()->set_hold_orientation_band(2e-3); }},
      {"capture.hold_angular_velocity_band",
       [](v1::Scenario& s) { s.mutable_capture()->set_hold_angular_velocity_band(2e-3); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    v1::Scenario sc = planar_case();
    ASSERT_TRUE(io::validate(sc).empty()) << all_errors(sc);
    c.set(sc);
    const io::FieldError e = only_error(sc);
    EXPECT_EQ(e.field, c.field);
    EXPECT_NE(e.rule.find("applies to URDF robots only"), std::string::npos) << e.rule;
  }
}

TEST(TargetFrameInputs, RotationFieldsAndGraspOrientationAreForPoseOnly) {
  for (const auto task : {v1::Capture::TASK_UNSPECIFIED, v1::Capture::POSITION, v1::Capture::POSITION_XY}) {
    SCOPED_TRACE(v1::Capture::Task_Name(task));
    v1::Scenario sc = servicer_pose_tumbling();
    sc.mutable_capture()->set_task(task);
    sc.mutable_solver()->set_reaction_axes(v1::Solver::XYZ);  // 7 >= 3 + 3
    const auto errors = io::validate(sc);
    EXPECT_EQ(errors.size(), 7u) << all_errors(sc);  // six capture fields and the grasp frame
    for (const char* f : {"capture.kp_rot", "capture.kd_rot", "capture.orientation_tolerance",
                          "capture.angular_velocity_tolerance", "capture.hold_orientation_band",
                          "capture.hold_angular_velocity_band"})
      EXPECT_TRUE(has_error(sc, f, "applies to capture.task POSE only")) << f << ": " << all_errors(sc);
    EXPECT_TRUE(has_error(sc, "target.grasp.orientation", "applies to capture.task POSE only")) << all_errors(sc);
    // The rest of the rigid body (orientation, spin, grasp point) moves the grasp point: kept for any task.
    sc.mutable_capture()->clear_kp_rot();
    sc.mutable_capture()->clear_kd_rot();
    sc.mutable_capture()->clear_orientation_tolerance();
    sc.mutable_capture()->clear_angular_velocity_tolerance();
    sc.mutable_capture()->clear_hold_orientation_band();
    sc.mutable_capture()->clear_hold_angular_velocity_band();
    sc.mutable_target()->mutable_grasp()->clear_orientation();
    EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  }
}

TEST(TargetFrameInputs, RotationGainsTolerancesAndBands) {
  struct Case {
    const char* field;
    void (*set)(v1::Capture&, double);
  };
  const Case positive[] = {
      {"capture.kp_rot", [](v1::Capture& c, double v) { c.set_kp_rot(v); }},
      {"capture.kd_rot", [](v1::Capture& c, double v) { c.set_kd_rot(v); }},
      {"capture.orientation_tolerance", [](v1::Capture& c, double v) { c.set_orientation_tolerance(v); }},
      {"capture.angular_velocity_tolerance", [](v1::Capture& c, double v) { c.set_angular_velocity_tolerance(v); }},
      {"capture.hold_orientation_band", [](v1::Capture& c, double v) { c.set_hold_orientation_band(v); }},
      {"capture.hold_angular_velocity_band", [](v1::Capture& c, double v) { c.set_hold_angular_velocity_band(v); }},
  };
  for (const Case& c : positive) {
    SCOPED_TRACE(c.field);
    for (const double v : {0.0, -1.0}) {
      v1::Scenario sc = servicer_pose_tumbling();
      c.set(*sc.mutable_capture(), v);
      EXPECT_TRUE(has_error(sc, c.field, "must be > 0, got " + std::string(v == 0 ? "0" : "-1"))) << all_errors(sc);
    }
    v1::Scenario sc = servicer_pose_tumbling();
    c.set(*sc.mutable_capture(), kInf);
    EXPECT_TRUE(has_error(sc, c.field, "must be a finite number")) << all_errors(sc);
  }
  // A band no tighter than its tolerance (given or default).
  v1::Scenario sc = servicer_pose_tumbling();
  sc.mutable_capture()->set_hold_orientation_band(1.5e-3);  // < 2e-3
  io::FieldError e = only_error(sc);
  EXPECT_EQ(e.to_string(), "capture.hold_orientation_band: must be >= capture.orientation_tolerance (0.002 rad), got 0.0015");
  sc = servicer_pose_tumbling();
  sc.mutable_capture()->clear_angular_velocity_tolerance();  // default 1e-3
  sc.mutable_capture()->set_hold_angular_velocity_band(0.5e-3);
  e = only_error(sc);
  EXPECT_EQ(e.to_string(),
            "capture.hold_angular_velocity_band: must be >= capture.angular_velocity_tolerance (0.001 rad/s), got 5e-04");
  sc.mutable_capture()->set_hold_angular_velocity_band(1e-3);  // equal: allowed
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
}

/// The servicer as a PARAMETRIC case (3D plan) with the given task.
v1::Scenario servicer_parametric_3d(v1::Capture::Task task) {
  v1::Scenario sc = servicer_closed();
  sc.mutable_capture()->set_method(v1::Capture::PARAMETRIC);
  sc.mutable_capture()->set_task(task);
  if (task == v1::Capture::POSE) sc.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  return sc;
}

TEST(TargetFrameInputs, ParametricIn3dForARevoluteTreeAndATargetThatDoesNotTumble) {
  for (const auto task : {v1::Capture::POSITION, v1::Capture::POSE}) {
    SCOPED_TRACE(v1::Capture::Task_Name(task));
    v1::Scenario sc = servicer_parametric_3d(task);
    EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
    // A grasp point off the body origin and a turned body: still a straight line, allowed.
    set_vec(sc.mutable_target()->mutable_grasp()->mutable_position(), 0.05, 0.0, 0.0);
    set_quat(sc.mutable_target()->mutable_orientation(), std::cos(0.1), std::sin(0.1), 0.0, 0.0);
    EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
    // Tumbling: refused, naming capture.method.
    sc.mutable_target()->mutable_angular_velocity()->set_z(0.02);
    io::FieldError e = only_error(sc);
    EXPECT_EQ(e.field, "capture.method");
    EXPECT_NE(e.rule.find("PARAMETRIC plans for a target on a straight line without rotation: "
                          "target.angular_velocity must be 0"),
              std::string::npos) << e.rule;
    sc.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);  // the free-shape law takes it
    EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
    // A target at rest: nothing to be tangent to.
    sc = servicer_parametric_3d(task);
    sc.mutable_target()->clear_velocity();
    e = only_error(sc);
    EXPECT_EQ(e.field, "target.velocity");
    EXPECT_NE(e.rule.find("must be non-zero for the PARAMETRIC method"), std::string::npos) << e.rule;
    // LSEI: the plan-fit search is planar only.
    sc = servicer_parametric_3d(task);
    sc.mutable_solver()->set_kind(v1::Solver::LSEI);
    e = only_error(sc);
    EXPECT_EQ(e.to_string(),
              "capture.method: PARAMETRIC with solver.kind LSEI needs the plan-fit search, which is planar only for now");
  }
  // A prismatic joint: the reach shell's vectors change length; refused with the shell's reason.
  v1::Scenario sc = servicer_parametric_3d(v1::Capture::POSITION);
  std::string urdf = sc.robot().urdf();
  const std::string joint = R"(<joint name="wrist_roll" type="revolute">)";
  const std::size_t at = urdf.find(joint);
  ASSERT_NE(at, std::string::npos);
  urdf.replace(at, joint.size(), R"(<joint name="wrist_roll" type="prismatic">)");
  sc.mutable_robot()->set_urdf(urdf);
  sc.mutable_initial_state()->set_q(4, 0.0);
  const io::FieldError e = only_error(sc);
  EXPECT_EQ(e.field, "capture.method");
  EXPECT_NE(e.rule.find("PARAMETRIC (capture.task POSITION) needs the 3D plan's reach shell"), std::string::npos) << e.rule;
  EXPECT_NE(e.rule.find("wrist_roll"), std::string::npos) << e.rule;
  // What the validator says is what the simulator refuses at t = 0.
  EXPECT_NE(simulator_refusal(sc), "");
  // FREE_SHAPE takes the prismatic joint.
  sc.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
  // POSITION_XY keeps the planar plan's rules (the servicer is not a planar chain about z).
  EXPECT_TRUE(has_error(servicer_parametric(), "capture.method", "all joint axes along z"));
}

// The non-redundant case: the shipped file, the 6-joint arm with a POSE task and LSE.
TEST(TargetFrameInputs, SixJointArmWithAPoseTaskIsNotRedundant) {
  v1::Scenario sc = shipped_file("invalid/", "arm6_on_base_pose_lse.json");
  const io::FieldError e = only_error(sc);
  EXPECT_EQ(e.to_string(),
            "solver.kind: LSE needs at least k + r = 6 + 3 = 9 moving joints for capture.task POSE with "
            "solver.reaction_axes XYZ (exact reactionless motion); the robot has 6 (6 < 6 + 3)");
  // LS (no reaction rows) takes it: 6 >= 6.
  sc.mutable_solver()->set_kind(v1::Solver::LS);
  sc.mutable_solver()->clear_reaction_axes();
  EXPECT_TRUE(io::validate(sc).empty()) << all_errors(sc);
}


// ---------------------------------------------------------------------------
// Robot files from elsewhere (docs/robots.md): the field scenarios, the
// mount, the joint losses' switch and their stability at dt.

namespace field {

std::vector<io::FieldError> warnings_of(const v1::Scenario& sc) {
  std::vector<io::FieldError> w;
  const auto errors = io::validate(sc, w);
  EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors[0].to_string());
  return w;
}

spatial::SpatialSummary run(const v1::Scenario& sc) {
  spatial::SpatialSimulator sim(io::to_spatial(sc));
  spatial::SpatialSink sink;
  sim.run(sink);
  return sim.summary();
}

}  // namespace field

TEST(FieldRobots, SpartSpacecraftArmCapturesReactionlessAboutZ) {
  // Three joints: an exact reactionless step needs k + r <= 3, so the task is
  // POSITION_XY (k = 2) and the reaction the moment about z (r = 1); the base
  // is tilted 45 degrees about y so that the two parallel joints' motion has
  // a z moment too (upright, only Joint_1 makes one and the 3 x 3 step is singular).
  const v1::Scenario sc = shipped_file("field/", "spart_sc3dof_free_shape_lse_xy_z.json");
  const auto w = field::warnings_of(sc);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0].to_string(), "robot.urdf: joint 'Joint_1': no <limit>: loaded as unlimited (position, velocity and effort)");
  const spatial::SpatialScenario ss = io::to_spatial(sc);
  EXPECT_EQ(ss.load_warnings.size(), 3u);
  const v1::RunSummary p = io::to_proto(field::run(sc), ss);
  EXPECT_EQ(p.outcome(), "COMPLETED") << p.failure();
  EXPECT_TRUE(p.captured());
  EXPECT_TRUE(p.held());
  EXPECT_EQ(p.warnings_size(), 3);
}

TEST(FieldRobots, KukaArmsMountedOnABaseCaptureWithLse) {
  for (const char* file : {"spart_kuka_iiwa_mounted_free_shape_lse.json", "spart_kuka_lwr_mounted_free_shape_lse.json"}) {
    SCOPED_TRACE(file);
    v1::Scenario sc = shipped_file("field/", file);
    const auto w = field::warnings_of(sc);
    EXPECT_GE(w.size(), 7u);  // the damping of each joint
    const spatial::SpatialSummary s = field::run(sc);
    EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
    EXPECT_TRUE(s.captured);
    EXPECT_TRUE(s.held);
    EXPECT_LT(s.angular_momentum_drift, 1e-9);
    // The reaction rows are near their algorithmic singularity here (sigma(R P)/|R| ~ 1e-5 to 1e-3 on these
    // mounts), where LSE's step is bounded toward LS's: never more reaction than LS on the same capture.
    v1::Scenario ls = sc;
    ls.mutable_solver()->set_kind(v1::Solver::LS);
    const spatial::SpatialSummary l = field::run(ls);
    EXPECT_TRUE(l.captured);
    EXPECT_LE(s.max_abs_reaction_torque, l.max_abs_reaction_torque);
    std::printf("[ field ] %s: peak |T| LSE %.3g N m, LS %.3g N m\n", file, s.max_abs_reaction_torque,
                l.max_abs_reaction_torque);
    // Without the mount the massless root is refused, pointing at the mount.
    sc.mutable_robot()->clear_mount();
    EXPECT_TRUE(has_error(sc, "robot.urdf", "robot.mount")) << io::validate(sc)[0].to_string();
  }
}

TEST(FieldRobots, MountFieldsAreChecked) {
  const v1::Scenario good = shipped_file("field/", "spart_kuka_iiwa_mounted_free_shape_lse.json");
  v1::Scenario sc = good;
  sc.mutable_robot()->mutable_mount()->set_mass(0);
  EXPECT_TRUE(has_error(sc, "robot.mount.mass", "must be > 0"));
  sc = good;
  sc.mutable_robot()->mutable_mount()->mutable_inertia()->set_izz(50);
  EXPECT_TRUE(has_error(sc, "robot.mount.inertia", "triangle"));
  sc = good;
  sc.mutable_robot()->mutable_mount()->mutable_inertia()->set_ixx(-1);
  EXPECT_TRUE(has_error(sc, "robot.mount.inertia", "positive definite"));
  sc = good;
  sc.mutable_robot()->mutable_mount()->mutable_root_pose()->mutable_orientation()->set_w(2);
  EXPECT_TRUE(has_error(sc, "robot.mount.root_pose.orientation", ""));
  sc = good;
  sc.mutable_robot()->mutable_mount()->set_name("lbr_iiwa_link_3");
  EXPECT_TRUE(has_error(sc, "robot.mount.name", "also a link"));
  // A planar robot has no mount.
  v1::Scenario planar;
  std::string err;
  ASSERT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json",
                                     planar, err))
      << err;
  planar.mutable_robot()->mutable_mount()->set_mass(1);
  EXPECT_TRUE(has_error(planar, "robot.mount", "URDF robots only"));
}

TEST(FieldRobots, JointLossesCanBeSwitchedOffAndMustBeStableAtDt) {
  const v1::Scenario good = shipped_file("field/", "spart_kuka_iiwa_mounted_free_shape_lse.json");
  v1::Scenario sc = good;
  sc.mutable_robot()->mutable_joint_losses()->set_off(true);
  const auto w = field::warnings_of(sc);
  ASSERT_FALSE(w.empty());
  EXPECT_EQ(w.back().field, "robot.joint_losses.off");
  for (const auto& x : w)
    if (x.field == "robot.urdf") EXPECT_EQ(x.rule.find("<dynamics>"), std::string::npos) << x.to_string();
  EXPECT_FALSE(io::to_spatial(sc).model.has_losses());
  EXPECT_TRUE(io::to_spatial(good).model.has_losses());
  // Damping far beyond what RK4 resolves at dt = 1 ms: refused naming sim.dt.
  sc = good;
  std::string urdf = sc.robot().urdf();
  for (std::size_t at = 0; (at = urdf.find("damping=\"0.5\"", at)) != std::string::npos;) urdf.replace(at, 13, "damping=\"500\"");
  sc.mutable_robot()->set_urdf(urdf);
  EXPECT_TRUE(has_error(sc, "sim.dt", "too fast for sim.dt")) << io::validate(sc)[0].to_string();
  // Coulomb friction with a tiny smoothing velocity: refused naming it.
  sc = good;
  urdf = sc.robot().urdf();
  for (std::size_t at = 0; (at = urdf.find("damping=\"0.5\"", at)) != std::string::npos; at += 26)
    urdf.replace(at, 13, "damping=\"0.5\" friction=\"2\"");
  sc.mutable_robot()->set_urdf(urdf);
  // the default 0.01 rad/s makes the light wrist's friction a 200 N m s/rad damper: too stiff at 1 ms
  EXPECT_TRUE(has_error(sc, "robot.joint_losses.friction_smoothing_velocity", "raise friction_smoothing_velocity"))
      << io::validate(sc)[0].to_string();
  sc.mutable_robot()->mutable_joint_losses()->set_friction_smoothing_velocity(5.0);
  EXPECT_TRUE(field::warnings_of(sc).size() >= 7u);
  EXPECT_GT(field::run(sc).ee_path_length, 0.0);
  sc.mutable_robot()->mutable_joint_losses()->set_friction_smoothing_velocity(1e-3);
  EXPECT_TRUE(has_error(sc, "robot.joint_losses.friction_smoothing_velocity", "raise friction_smoothing_velocity"))
      << io::validate(sc)[0].to_string();
  sc.mutable_robot()->mutable_joint_losses()->set_friction_smoothing_velocity(-1);
  EXPECT_TRUE(has_error(sc, "robot.joint_losses.friction_smoothing_velocity", "must be > 0"));
}

TEST(FieldRobots, ThePlantMayDeviateTheJointLosses) {
  const v1::Scenario good = shipped_file("field/", "spart_kuka_iiwa_mounted_free_shape_lse.json");
  v1::Scenario sc = good;
  auto* j = sc.mutable_plant()->add_joint_losses();
  j->set_joint("lbr_iiwa_joint_2");
  j->set_damping(2.0);
  j->set_friction(0.0);
  EXPECT_TRUE(io::validate(sc).empty()) << io::validate(sc)[0].to_string();
  const spatial::SpatialScenario ss = io::to_spatial(sc);
  EXPECT_TRUE(ss.plant_differs);
  EXPECT_EQ(ss.plant.damping[2], 2.0);
  EXPECT_EQ(ss.model.damping[2], 0.5);  // the controller's model keeps the URDF's
  const spatial::SpatialSummary s = field::run(sc);
  EXPECT_EQ(s.outcome, Outcome::kCompleted) << s.failure.data();
  EXPECT_TRUE(s.captured);
  EXPECT_GT(s.uncertainty.predicted_max_abs_reaction_torque, 0.0);
  // Names and values are checked.
  j->set_joint("no_such_joint");
  EXPECT_TRUE(has_error(sc, "plant.joint_losses[0].joint", "not a moving joint"));
  j->set_joint("lbr_iiwa_joint_2");
  j->set_damping(-1.0);
  EXPECT_TRUE(has_error(sc, "plant.joint_losses[0].damping", ">= 0"));
  j->set_damping(1e4);  // far beyond RK4 at 1 ms: the plant's losses are checked too
  EXPECT_TRUE(has_error(sc, "plant.joint_losses", "too fast for sim.dt"));
}

}  // namespace
}  // namespace capture
