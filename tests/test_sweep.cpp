// Sweep expansion: grid order, seeded random points re-runnable alone,
// field paths, and the limits.
#include <gtest/gtest.h>

#include <google/protobuf/util/json_util.h>

#include "scenario/sweep.h"

namespace capture {
namespace {

v1::Sweep load(const std::string& name) {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/" + name, text, err)) << err;
  v1::Sweep sw;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(text, &sw).ok());
  const auto errors = io::prepare_sweep(sw, std::string(CAPTURE_SOURCE_DIR) + "/scenarios");
  for (const auto& e : errors) ADD_FAILURE() << e.to_string();
  return sw;
}

TEST(Sweep, GridIsTheCartesianProductLastParameterFastest) {
  const v1::Sweep sw = load("sweep_heading_speed.json");
  ASSERT_EQ(io::sweep_size(sw), 15);
  EXPECT_EQ(io::sweep_point(sw, 0), (std::vector<double>{0.0, 0.05}));
  EXPECT_EQ(io::sweep_point(sw, 1), (std::vector<double>{0.0, 0.1}));
  EXPECT_EQ(io::sweep_point(sw, 3)[1], 0.05);
  EXPECT_DOUBLE_EQ(io::sweep_point(sw, 3)[0], 1.5707963267948966 / 4);
  EXPECT_DOUBLE_EQ(io::sweep_point(sw, 14)[0], 1.5707963267948966);
  v1::Scenario sc;
  std::string err;
  ASSERT_TRUE(io::point_scenario(sw, 14, sc, err)) << err;
  EXPECT_DOUBLE_EQ(sc.target().speed(), 0.2);
  EXPECT_DOUBLE_EQ(sc.target().heading(), 1.5707963267948966);
  EXPECT_DOUBLE_EQ(sc.target().position().x(), sw.base().target().position().x());  // the rest untouched
}

TEST(Sweep, RandomPointsDependOnlyOnSeedAndIndex) {
  const v1::Sweep sw = load("sweep_random_gains.json");
  ASSERT_EQ(io::sweep_size(sw), 16);
  const auto p5 = io::sweep_point(sw, 5);
  for (int k = 0; k < 16; ++k) io::sweep_point(sw, k);  // order does not matter
  EXPECT_EQ(io::sweep_point(sw, 5), p5);
  EXPECT_NE(io::sweep_point(sw, 6), p5);
  for (int k = 0; k < 16; ++k) {
    const auto p = io::sweep_point(sw, k);
    EXPECT_GE(p[0], 2.0);
    EXPECT_LT(p[0], 20.0);
    EXPECT_GE(p[2], -2.0);
    EXPECT_LT(p[2], -1.2);
  }
  v1::Sweep other = sw;
  other.set_seed(sw.seed() + 1);
  EXPECT_NE(io::sweep_point(other, 5), p5);
  v1::Scenario sc;
  std::string err;
  ASSERT_TRUE(io::point_scenario(sw, 5, sc, err));
  EXPECT_EQ(sc.initial_state().q(1), p5[2]);
}

TEST(Sweep, FieldPathsAreCheckedAndNamed) {
  v1::Scenario sc;
  sc.mutable_robot()->add_links();
  std::string err;
  EXPECT_TRUE(io::set_field(sc, "robot.links[0].mass", 3.0, err)) << err;
  EXPECT_EQ(sc.robot().links(0).mass(), 3.0);
  EXPECT_FALSE(io::set_field(sc, "robot.links[4].mass", 3.0, err));
  EXPECT_NE(err.find("out of range"), std::string::npos);
  EXPECT_FALSE(io::set_field(sc, "robot.lnks[0].mass", 3.0, err));
  EXPECT_NE(err.find("no field 'lnks'"), std::string::npos);
  EXPECT_FALSE(io::set_field(sc, "capture.method", 1.0, err));
  EXPECT_NE(err.find("numeric"), std::string::npos);
  EXPECT_FALSE(io::set_field(sc, "robot.links.mass", 1.0, err));
  EXPECT_NE(err.find("give an index"), std::string::npos);
}

TEST(Sweep, BadSweepsAreRejectedWithEveryProblem) {
  v1::Sweep sw = load("sweep_heading_speed.json");
  sw.set_design(v1::Sweep::DESIGN_UNSPECIFIED);
  sw.mutable_parameters(0)->set_field("target.nope");
  sw.mutable_parameters(1)->set_count(1000000);
  const auto errors = io::prepare_sweep(sw, ".");
  ASSERT_GE(errors.size(), 2u);
  EXPECT_EQ(errors[0].field, "design");
  EXPECT_EQ(errors[1].field, "parameters[0].field");
  v1::Sweep huge = load("sweep_heading_speed.json");
  huge.mutable_parameters(0)->set_count(100000);
  bool limit = false;
  for (const auto& e : io::prepare_sweep(huge, ".")) limit |= e.rule.find("the limit is") != std::string::npos;
  EXPECT_TRUE(limit);
  // A count of 2^31 - 1 is refused by the same limit without building its grid (16 GB) first.
  v1::Sweep vast = load("sweep_heading_speed.json");
  vast.mutable_parameters(0)->set_count(2147483647);
  limit = false;
  for (const auto& e : io::prepare_sweep(vast, ".")) limit |= e.rule.find("the limit is") != std::string::npos;
  EXPECT_TRUE(limit);
}

TEST(Sweep, AGridOverAnIntegerFieldMustGiveWholeNumbers) {
  v1::Sweep sw = load("sweep_heading_speed.json");
  sw.mutable_base()->mutable_sensing()->set_rate(20);
  sw.mutable_base()->mutable_sensing()->set_position_noise(1e-3);
  sw.clear_parameters();
  auto* p = sw.add_parameters();
  p->set_field("sensing.seed");
  p->set_min(0);
  p->set_max(10);
  p->set_count(4);  // 0, 3.33, 6.67, 10
  bool named = false;
  for (const auto& e : io::prepare_sweep(sw, "."))
    named |= e.field == "parameters[0].count" && e.rule.find("integer field") != std::string::npos;
  EXPECT_TRUE(named);
  p->set_count(11);  // 0, 1, ..., 10
  for (const auto& e : io::prepare_sweep(sw, ".")) EXPECT_NE(e.field, "parameters[0].count") << e.rule;
}

}  // namespace
}  // namespace capture
