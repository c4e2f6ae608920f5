// Hostile and mistaken inputs around URDF scenarios (issue 14 review):
// URDF text that is not UTF-8 is refused by name (robot.urdf is a protobuf
// string: another encoding would be rewritten on its way into scenario.json,
// so the recorded scenario would not be what ran), and a sweep cannot switch
// a URDF robot into a planar one through robot.base.*.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "scenario/scenario_io.h"
#include "core/spatial/simulator.h"
#include "scenario/sweep.h"

namespace capture {
namespace {

namespace fs = std::filesystem;

v1::Scenario servicer_case() {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(dir + "open_loop_servicer_7dof.json", sc, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(sc, dir, io::robots_dir(), fe)) << fe.to_string();
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdf);
  return sc;
}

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

}  // namespace
}  // namespace capture
