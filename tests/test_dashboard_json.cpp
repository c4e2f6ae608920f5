// client/dashboard/view_json: what pages receive is JSON whose strings are
// text: nothing in it can close a <script> or start markup.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "client/dashboard/view_json.h"
#include "core/spatial/model.h"
#include "scenario/scenario_io.h"
#include "urdf/urdf_loader.h"

namespace capture::dashboard {
namespace {

TEST(DashboardJson, StringsAreEscapedForJsonAndHtml) {
  EXPECT_EQ(json_string("plain"), "\"plain\"");
  EXPECT_EQ(json_string("<img src=x onerror=\"a()\">"), "\"\\u003cimg src=x onerror=\\\"a()\\\"\\u003e\"");
  EXPECT_EQ(json_string("a&b\\"), "\"a\\u0026b\\\\\"");
  EXPECT_EQ(json_string(std::string("\n\x01\x7f", 3)), "\"\\u000a\\u0001\\u007f\"");
  EXPECT_EQ(json_string("\xe2\x80\xa8"), "\"\\u2028\"");          // ends a JS string literal
  EXPECT_EQ(json_string("caf\xc3\xa9"), "\"caf\xc3\xa9\"");       // UTF-8 kept
  EXPECT_EQ(json_string("\xff\xc3"), "\"\\ufffd\\ufffd\"");       // not UTF-8: replaced
  EXPECT_EQ(json_string("\xc0\xaf"), "\"\\ufffd\\ufffd\"");       // overlong '/'
  EXPECT_EQ(json_string("\xed\xa0\x80"), "\"\\ufffd\\ufffd\\ufffd\"");  // a surrogate
}

TEST(DashboardJson, EveryStringFieldIsEscaped) {
  // update_json once gave state and kind, and esc() turned control characters into spaces but left '<' raw.
  RunSummary r;
  r.id = "</script><script>x()</script>";
  r.scenario = r.state = r.failure = r.id;
  const std::string u = update_json(r, r.id);
  EXPECT_EQ(u.find('<'), std::string::npos) << u;
  Sample s;
  s.id = s.phase = r.id;
  s.t_s = std::numeric_limits<double>::infinity();
  const std::string j = sample_json(s);
  EXPECT_EQ(j.find('<'), std::string::npos) << j;
  EXPECT_NE(j.find("\"t\":null"), std::string::npos) << j;
  const std::string all = run_json(r.id, geometry_json(1, 2, {0.5}), u, j, {{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}});
  EXPECT_EQ(all.find('<'), std::string::npos) << all;
  EXPECT_NE(all.find("\"history\":[[1,2,3,4,5,6,7,8,9,10,11,12]]"), std::string::npos) << all;
}

TEST(DashboardJson, UpdateSaysHeldOrLost) {  // the hold band
  RunSummary r;
  r.captured = true;
  r.capture_lost_time_s = 3.251;
  const std::string u = update_json(r, "done");
  EXPECT_NE(u.find("\"held\":false,\"capture_lost_time\":3.251"), std::string::npos) << u;
  r.held = true;
  r.capture_lost_time_s = 0;
  EXPECT_NE(update_json(r, "done").find("\"held\":true"), std::string::npos);
}

// The numbers after `"key":[` in a JSON text (the first occurrence).
std::vector<double> numbers_after(const std::string& json, const std::string& key, std::size_t from = 0) {
  std::vector<double> out;
  std::size_t p = json.find("\"" + key + "\":[", from);
  if (p == std::string::npos) return out;
  p = json.find('[', p) + 1;
  while (json[p] == '[') ++p;
  std::istringstream in(json.substr(p, json.find(']', p) - p));
  std::string tok;
  while (std::getline(in, tok, ',')) out.push_back(std::stod(tok));
  return out;
}

// Two z-axis revolute joints: joint 1 at 0.5 m above the base origin, joint 2 1 m along link 1's x.
// The base: a uniform 1 m x 2 m x 3 m box of 12 kg, I = m (b^2 + c^2) / 12 = 13, 10, 5 kg m^2.
constexpr const char* kTwoLinkUrdf = R"(<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="12"/>
    <inertia ixx="13" ixy="0" ixz="0" iyy="10" iyz="0" izz="5"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/></joint>
  <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
</robot>)";

TEST(DashboardJson, BaseBoxHasTheInertiaOfTheBase) {
  spatial::SpatialModel m;
  std::vector<urdf_io::UrdfError> errs;
  ASSERT_TRUE(urdf_io::load_urdf(kTwoLinkUrdf, m, errs));
  const std::string g = spatial_geometry_json(m);
  const std::vector<double> size = numbers_after(g, "size"), parent = numbers_after(g, "parent");
  ASSERT_EQ(size.size(), 3u) << g;
  // Along the principal axis of moment 5 (z) the box is 3 m long, of 10 (y) 2 m, of 13 (x) 1 m;
  // the eigen solver sorts the moments ascending: 5, 10, 13.
  EXPECT_NEAR(size[0], 3.0, 1e-9);
  EXPECT_NEAR(size[1], 2.0, 1e-9);
  EXPECT_NEAR(size[2], 1.0, 1e-9);
  EXPECT_EQ(parent, (std::vector<double>{-1, 0, 1})) << g;
}

TEST(DashboardJson, SpatialTrajectoryCarriesTheLinkFrames) {
  spatial::SpatialModel m;
  std::vector<urdf_io::UrdfError> errs;
  ASSERT_TRUE(urdf_io::load_urdf(kTwoLinkUrdf, m, errs));
  const std::string header = io::spatial_csv_header(2);
  std::vector<std::string> names;
  {
    std::istringstream in(header);
    for (std::string c; std::getline(in, c, ',');) names.push_back(c);
  }
  // Base at (1, 2, 3) m turned 90 deg about z; q1 = 90 deg, q2 = 30 deg. By hand: body 1 at
  // (1, 2, 3.5), turned 180 deg about z; body 2 at body 1 + Rz(180) (1, 0, 0) = (0, 2, 3.5).
  std::map<std::string, double> v = {{"t", 0.25},  {"base_x", 1}, {"base_y", 2}, {"base_z", 3},
                                     {"base_qw", std::sqrt(0.5)}, {"base_qz", std::sqrt(0.5)},
                                     {"q1", M_PI / 2}, {"q2", M_PI / 6}, {"tau1", 7}, {"err_pos", 0.125}};
  std::string row;
  for (std::size_t i = 0; i < names.size(); ++i) {
    row += i ? "," : "";
    io::append_double(row, v.count(names[i]) ? v[names[i]] : 0.0);
  }
  std::string error;
  const std::string j = trajectory_json("ab", header + "\n" + row + "\n", &m, error);
  ASSERT_FALSE(j.empty()) << error;
  EXPECT_NE(j.find("\"kind\":\"spatial\""), std::string::npos);
  EXPECT_EQ(j.find("\"tau1\""), std::string::npos) << "joint forces are not drawn";
  const std::vector<double> f = numbers_after(j, "frames");
  ASSERT_EQ(f.size(), 3u * 7u) << j;
  const double e[3][3] = {{1, 2, 3}, {1, 2, 3.5}, {0, 2, 3.5}};
  for (int b = 0; b < 3; ++b)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(f[7 * b + k], e[b][k], 1e-12) << "body " << b << " axis " << k;
  // Body 2 turned 90 + 90 + 30 deg about z: quaternion (cos 105 deg, 0, 0, sin 105 deg) up to sign.
  // Per body [x, y, z, qw, qx, qy, qz].
  const double a = (M_PI / 2 + M_PI / 2 + M_PI / 6) / 2, sgn = f[14 + 3] * std::cos(a) >= 0 ? 1 : -1;
  EXPECT_NEAR(f[14 + 3], sgn * std::cos(a), 1e-12);
  EXPECT_NEAR(f[14 + 4], 0, 1e-12);
  EXPECT_NEAR(f[14 + 5], 0, 1e-12);
  EXPECT_NEAR(f[14 + 6], sgn * std::sin(a), 1e-12);
}

TEST(DashboardJson, TrajectoryIsThinnedKeepingBothEnds) {
  std::string csv = "t,base_x,base_y,base_theta,q1,dq1,tau1,ee_x,ee_y,err_pos\n";
  const int rows = 5001;
  for (int i = 0; i < rows; ++i) csv += std::to_string(i * 0.001) + ",0,0,0," + std::to_string(i) + ",9,9,0,0,1\n";
  std::string error;
  const std::string j = trajectory_json("1", csv, nullptr, error, 1000);
  ASSERT_FALSE(j.empty()) << error;
  EXPECT_NE(j.find("\"columns\":[\"t\",\"base_x\",\"base_y\",\"base_theta\",\"q1\",\"ee_x\",\"ee_y\",\"err_pos\"]"),
            std::string::npos) << j.substr(0, 300);
  std::size_t n = 0;
  for (std::size_t p = j.find("\"rows\":[") + 7; (p = j.find('[', p + 1)) != std::string::npos;) ++n;
  EXPECT_EQ(n, 1000u);
  EXPECT_NE(j.find("\"rows\":[[0,0,0,0,0,"), std::string::npos) << "the first row";
  EXPECT_NE(j.find(",[5,0,0,0,5000,0,0,1]]"), std::string::npos) << "the last row";
  EXPECT_NE(j.find("\"rows_total\":5001"), std::string::npos);
}

TEST(DashboardJson, MalformedTrajectoryNamesTheRowAndColumn) {
  std::string error;
  EXPECT_EQ(trajectory_json("1", "t,q1\n0,1\n0.1,x\n", nullptr, error), "");
  EXPECT_EQ(error, "trajectory: row 2, column 'q1' is not a number");
  EXPECT_EQ(trajectory_json("1", "t,q1\n0,1,2\n", nullptr, error), "");
  EXPECT_EQ(error, "trajectory: row 1 has 3 fields, the header 2");
  EXPECT_EQ(trajectory_json("1", "time,q1\n", nullptr, error), "");
  EXPECT_EQ(error, "trajectory: the first column must be 't'");
  EXPECT_EQ(trajectory_json("1", "", nullptr, error), "");
}

}  // namespace
}  // namespace capture::dashboard
