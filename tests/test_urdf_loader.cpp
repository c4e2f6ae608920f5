// The URDF loader (urdf/urdf_loader.h): every rule of docs/spatial.md
// ("URDF conventions") rejects with an error naming the element; fixed joints
// merge exactly (checked against a composite computed by hand); joints are
// numbered in pre-order, children in document order; the shipped robots
// load with their documented figures; nothing is printed while rejecting;
// hostile inputs (size, NUL, nesting depth) are refused without a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/planar/model.h"
#include "tests/spatial_random.h"
#include "text/utf8.h"
#include "urdf/urdf_loader.h"

namespace capture {
namespace {

using spatial::SpatialModel;
using urdf_io::load_urdf;
using urdf_io::UrdfError;
using Eigen::Matrix3d;
using Eigen::Vector3d;

std::string read_robot(const std::string& name) {
  std::ifstream f(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + name);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string all(const std::vector<UrdfError>& errors) {
  std::string s;
  for (const UrdfError& e : errors) s += e.to_string() + "\n";
  return s;
}

/// True if some error names `element` and its rule contains `rule_part`.
bool has_error(const std::vector<UrdfError>& errors, const std::string& element, const std::string& rule_part) {
  for (const UrdfError& e : errors)
    if (e.element == element && e.rule.find(rule_part) != std::string::npos) return true;
  return false;
}

// A small valid robot in pieces, for the rule tests.
const char* const kBoxInertial =
    "<inertial><mass value=\"2\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>";

std::string link(const std::string& name, const std::string& body = kBoxInertial) {
  return "<link name=\"" + name + "\">" + body + "</link>\n";
}
std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& extra = "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"10\"/>") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" + child +
         "\"/>" + extra + "</joint>\n";
}
std::string robot(const std::string& body) { return "<?xml version=\"1.0\"?>\n<robot name=\"t\">\n" + body + "</robot>\n"; }

/// Loads text expected to fail; returns the errors.
std::vector<UrdfError> rejected(const std::string& text) {
  SpatialModel m;
  std::vector<UrdfError> errors;
  EXPECT_FALSE(load_urdf(text, m, errors)) << text;
  EXPECT_FALSE(errors.empty());
  return errors;
}
SpatialModel loaded(const std::string& text) {
  SpatialModel m;
  std::vector<UrdfError> errors;
  EXPECT_TRUE(load_urdf(text, m, errors)) << all(errors) << text.substr(0, 2000);
  return m;
}

// ---------------------------------------------------------------------------
// The shipped robots.

TEST(UrdfLoader, PaperPlanarEqualsReferenceRobot) {
  const SpatialModel m = loaded(read_robot("paper_planar.urdf"));
  const Model ref = reference_robot();
  ASSERT_EQ(m.n, ref.n());
  EXPECT_EQ(m.inertia[0].mass, ref.base_mass);
  EXPECT_EQ(m.inertia[0].I_com(2, 2), ref.base_inertia);
  EXPECT_EQ(m.inertia[0].com, Vector3d::Zero());
  EXPECT_EQ(m.X_tree[1].p, Vector3d(ref.mount_base.x(), ref.mount_base.y(), 0.0));
  for (int i = 1; i <= m.n; ++i) {
    const LinkParams& L = ref.links[i - 1];
    EXPECT_EQ(m.parent[i], i - 1);
    EXPECT_EQ(m.joint_type[i], spatial::JointType::kRevolute);
    EXPECT_EQ(m.axis[i], Vector3d::UnitZ());
    EXPECT_EQ(m.inertia[i].mass, L.mass);
    EXPECT_EQ(m.inertia[i].com, Vector3d(L.com, 0, 0));
    EXPECT_EQ(m.inertia[i].I_com(2, 2), L.inertia);
    // continuous: no position bound; no <limit>: no velocity or effort bound either
    EXPECT_EQ(m.limits[i].lower, -spatial::kInf);
    EXPECT_EQ(m.limits[i].upper, spatial::kInf);
    EXPECT_EQ(m.limits[i].velocity, spatial::kInf);
    EXPECT_TRUE(m.X_tree[i].R.isIdentity(0.0));
    if (i > 1) {
      EXPECT_EQ(m.X_tree[i].p, Vector3d(ref.links[i - 2].length, 0, 0));
    }
  }
  // The end-effector: the last link's length along its x axis.
  const int ee = m.find_frame("end_effector");
  ASSERT_GE(ee, 0);
  EXPECT_EQ(m.frames[ee].body, 3);
  EXPECT_EQ(m.frames[ee].X_body.p, Vector3d(ref.links[2].length, 0, 0));
  EXPECT_DOUBLE_EQ(m.total_mass(), ref.total_mass());
}

struct Shipped {
  const char* file;
  int n;
  int frames;
  double mass;  // [kg] sum of the URDF masses (the robots' comments)
};

TEST(UrdfLoader, ShippedRobotsLoad) {
  const Shipped robots[] = {
      {"paper_planar.urdf", 3, 5, 130.0},
      {"servicer_7dof.urdf", 7, 10, 500.0 + 79.0 + 8.0},
      {"dual_arm_servicer.urdf", 14, 20, 800.0 + 2 * (79.0 + 8.0) + 40.0},
      {"arm6_on_base.urdf", 6, 10, 300.0 + 32.0 + 2.0 + 0.5},
      {"four_arm_servicer.urdf", 28, 39, 1200.0 + 4 * (79.0 + 8.0) + 2 * 40.0},
  };
  for (const Shipped& r : robots) {
    SCOPED_TRACE(r.file);
    const SpatialModel m = loaded(read_robot(r.file));
    EXPECT_EQ(m.n, r.n);
    EXPECT_EQ(static_cast<int>(m.frames.size()), r.frames);
    EXPECT_NEAR(m.total_mass(), r.mass, 1e-9 * r.mass);
    ASSERT_EQ(m.parent.size(), static_cast<std::size_t>(m.n + 1));
    for (int i = 1; i <= m.n; ++i) {
      EXPECT_LT(m.parent[i], i);
      EXPECT_NEAR(m.axis[i].norm(), 1.0, 1e-15);
      EXPECT_GT(m.inertia[i].mass, 0.0);
    }
    // every frame's name is unique and found
    for (std::size_t f = 0; f < m.frames.size(); ++f) EXPECT_EQ(m.find_frame(m.frames[f].name), static_cast<int>(f));
  }
}

TEST(UrdfLoader, EndEffectorFramesOfFixedLinks) {
  const SpatialModel s = loaded(read_robot("servicer_7dof.urdf"));
  const int tip = s.find_frame("gripper_tip");
  ASSERT_GE(tip, 0);
  EXPECT_EQ(s.frames[tip].body, 7);  // merged into wrist_3
  EXPECT_NEAR((s.frames[tip].X_body.p - Vector3d(0, 0, 0.10 + 0.25)).norm(), 0.0, 1e-15);
  EXPECT_EQ(s.find_frame("no_such_link"), -1);

  const SpatialModel d = loaded(read_robot("dual_arm_servicer.urdf"));
  EXPECT_EQ(d.joint_names[1], "left_shoulder_yaw");   // document order: the left arm first
  EXPECT_EQ(d.joint_names[8], "right_shoulder_yaw");
  EXPECT_EQ(d.parent[8], 0);
  EXPECT_EQ(d.frames[d.find_frame("left_tool_tip")].body, 7);
  EXPECT_EQ(d.frames[d.find_frame("right_tool_tip")].body, 14);
  const spatial::Frame& solar = d.frames[d.find_frame("solar_array")];
  EXPECT_EQ(solar.body, 0);
  EXPECT_EQ(solar.X_body.p, Vector3d(0, -1.6, 0));
  // The solar array (40 kg at y = -1.6 m) moves the base's centre of mass: 40 * -1.6 / 840.
  EXPECT_NEAR(d.inertia[0].com.y(), 40.0 * -1.6 / 840.0, 1e-15);
}

// ---------------------------------------------------------------------------
// Fixed-joint merge against a composite computed by hand.

TEST(UrdfLoader, FixedMergeEqualsHandComputedComposite) {
  // Box A: 2 kg, sides (0.2, 0.4, 0.6) m along the base's (x, y, z), at the origin.
  // Box B: 3 kg, sides (0.1, 0.2, 0.3) m in its inertial frame; link b at
  // (1, 0, 0), turned 90 deg about z; B's inertial frame at (0.5, 0, 0) in b,
  // turned 90 deg about x. Rx(90) takes the sides to (0.1, 0.3, 0.2) in b,
  // Rz(90) to (0.3, 0.1, 0.2) in the base; B's centre: Rz(90) (0.5, 0, 0) +
  // (1, 0, 0) = (1, 0.5, 0).
  const std::string text = robot(
      "<link name=\"a\"><inertial><mass value=\"2\"/><inertia ixx=\"" + std::to_string(2.0 / 12 * (0.16 + 0.36)) +
      "\" ixy=\"0\" ixz=\"0\" iyy=\"" + std::to_string(2.0 / 12 * (0.04 + 0.36)) + "\" iyz=\"0\" izz=\"" +
      std::to_string(2.0 / 12 * (0.04 + 0.16)) + "\"/></inertial></link>\n" +
      "<link name=\"b\"><inertial><origin xyz=\"0.5 0 0\" rpy=\"1.5707963267948966 0 0\"/><mass value=\"3\"/>"
      "<inertia ixx=\"0.0325\" ixy=\"0\" ixz=\"0\" iyy=\"0.025\" iyz=\"0\" izz=\"0.0125\"/></inertial></link>\n" +
      joint("a_to_b", "fixed", "a", "b", "<origin xyz=\"1 0 0\" rpy=\"0 0 1.5707963267948966\"/>"));
  const SpatialModel m = loaded(text);
  ASSERT_EQ(m.n, 0);
  const double IA[3] = {std::stod(std::to_string(2.0 / 12 * (0.16 + 0.36))), std::stod(std::to_string(2.0 / 12 * (0.04 + 0.36))),
                        std::stod(std::to_string(2.0 / 12 * (0.04 + 0.16)))};
  // B about its centre, base axes: 3/12 (0.1^2 + 0.2^2, 0.3^2 + 0.2^2, 0.3^2 + 0.1^2) = (0.0125, 0.0325, 0.025).
  const double IB[3] = {0.0125, 0.0325, 0.025};
  // Composite: 5 kg, centre (3 (1, 0.5, 0)) / 5 = (0.6, 0.3, 0); offsets dA = (-0.6, -0.3, 0), dB = (0.4, 0.2, 0).
  // m (|d|^2 E - d d^T): A: 2 [[0.09, -0.18, 0], [-0.18, 0.36, 0], [0, 0, 0.45]]
  //                      B: 3 [[0.04, -0.08, 0], [-0.08, 0.16, 0], [0, 0, 0.20]]
  Matrix3d expected;
  expected << IA[0] + IB[0] + 0.18 + 0.12, -0.36 - 0.24, 0,  //
      -0.36 - 0.24, IA[1] + IB[1] + 0.72 + 0.48, 0,          //
      0, 0, IA[2] + IB[2] + 0.90 + 0.60;
  EXPECT_DOUBLE_EQ(m.inertia[0].mass, 5.0);
  EXPECT_NEAR((m.inertia[0].com - Vector3d(0.6, 0.3, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((m.inertia[0].I_com - expected).norm(), 0.0, 1e-14) << m.inertia[0].I_com;
  // The merged link's frame: on the base, at (1, 0, 0), turned 90 deg about z.
  const spatial::Frame& fb = m.frames[m.find_frame("b")];
  EXPECT_EQ(fb.body, 0);
  EXPECT_EQ(fb.X_body.p, Vector3d(1, 0, 0));
  EXPECT_NEAR((fb.X_body.R - Eigen::AngleAxisd(M_PI / 2, Vector3d::UnitZ()).toRotationMatrix()).norm(), 0.0, 1e-15);
}

TEST(UrdfLoader, FixedMergeIntoMovingBodyThroughAChain) {
  // base -(revolute)- arm -(fixed)- m1 -(fixed)- m2: point masses approximated by
  // tiny spheres: arm 1 kg at (0,0,0), m1 1 kg at (1,0,0), m2 2 kg at (1,1,0) in arm.
  const std::string tiny = "<inertia ixx=\"1e-6\" ixy=\"0\" ixz=\"0\" iyy=\"1e-6\" iyz=\"0\" izz=\"1e-6\"/>";
  const std::string text = robot(link("base") +
                                 link("arm", "<inertial><mass value=\"1\"/>" + tiny + "</inertial>") +
                                 link("m1", "<inertial><mass value=\"1\"/>" + tiny + "</inertial>") +
                                 link("m2", "<inertial><mass value=\"2\"/>" + tiny + "</inertial>") +
                                 joint("hinge", "revolute", "base", "arm") +
                                 joint("f1", "fixed", "arm", "m1", "<origin xyz=\"1 0 0\"/>") +
                                 joint("f2", "fixed", "m1", "m2", "<origin xyz=\"0 1 0\"/>"));
  const SpatialModel m = loaded(text);
  ASSERT_EQ(m.n, 1);
  EXPECT_DOUBLE_EQ(m.inertia[1].mass, 4.0);
  EXPECT_NEAR((m.inertia[1].com - Vector3d(0.75, 0.5, 0)).norm(), 0.0, 1e-15);
  // About the centre: sum m (|d|^2 E - d d^T) + 3 * 1e-6 E, by hand:
  // d = (-0.75, -0.5), (0.25, -0.5), (0.25, 0.5) with masses 1, 1, 2.
  // Ixx = sum m dy^2 = 0.25 + 0.25 + 0.5 = 1.0; Iyy = sum m dx^2 = 0.5625 + 0.0625 + 0.125 = 0.75;
  // Izz = 1.75; Ixy = -sum m dx dy = -(0.375 - 0.125 + 0.25) = -0.5.
  Matrix3d expected;
  expected << 1.0 + 3e-6, -0.5, 0, -0.5, 0.75 + 3e-6, 0, 0, 0, 1.75 + 3e-6;
  EXPECT_NEAR((m.inertia[1].I_com - expected).norm(), 0.0, 1e-14);
  EXPECT_EQ(m.frames[m.find_frame("m2")].body, 1);
  EXPECT_EQ(m.frames[m.find_frame("m2")].X_body.p, Vector3d(1, 1, 0));
}

// ---------------------------------------------------------------------------
// Joint order.

TEST(UrdfLoader, JointOrderIsPreOrderInDocumentOrder) {
  // Document order of the root's joints: zeta, alpha (alphabetical order is the
  // reverse: urdfdom keeps joints in a std::map, so a link's child_joints come
  // alphabetically; the loader restores the document's order).
  //   r -zeta-> a -mid(fixed)-> c -beta-> d
  //   r -alpha-> b -gamma-> e
  const std::string text = robot(link("r") + link("a") + link("b") + link("c") + link("d") + link("e") +
                                 joint("zeta", "revolute", "r", "a") + joint("alpha", "prismatic", "r", "b") +
                                 joint("mid", "fixed", "a", "c", "<origin xyz=\"0 0 1\"/>") +
                                 joint("beta", "continuous", "c", "d") + joint("gamma", "revolute", "b", "e"));
  const SpatialModel m = loaded(text);
  ASSERT_EQ(m.n, 4);
  const std::vector<std::string> names(m.joint_names.begin() + 1, m.joint_names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"zeta", "beta", "alpha", "gamma"}));
  EXPECT_EQ(m.parent, (std::vector<int>{-1, 0, 1, 0, 3}));
  EXPECT_EQ(m.body_names, (std::vector<std::string>{"r", "a", "d", "b", "e"}));
  EXPECT_EQ(m.joint_type[3], spatial::JointType::kPrismatic);
  EXPECT_EQ(m.X_tree[2].p, Vector3d(0, 0, 1));  // beta's frame in body a: through the fixed joint
  EXPECT_EQ(m.limits[2].lower, -spatial::kInf);  // continuous, with a <limit>: position unbounded
  EXPECT_EQ(m.limits[2].velocity, 1.0);          //   but velocity and effort kept
  EXPECT_EQ(m.limits[1].lower, -1.0);
  EXPECT_EQ(m.limits[1].upper, 1.0);
  EXPECT_EQ(m.limits[1].effort, 10.0);
}

TEST(UrdfLoader, RandomTreesLoadWithTheRequestedJointCount) {
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    const int n = static_cast<int>(seed % 20) + (seed > 30 ? 44 : 0);
    const std::string text = test::random_tree_urdf(seed, n);
    EXPECT_EQ(text, test::random_tree_urdf(seed, n));  // deterministic
    const SpatialModel m = loaded(text);
    EXPECT_EQ(m.n, n) << "seed " << seed;
    for (int i = 1; i <= m.n; ++i) EXPECT_LT(m.parent[i], i);
    for (const auto& b : m.inertia) {
      EXPECT_GT(b.mass, 0.0);
      EXPECT_EQ(b.I_com, Matrix3d(b.I_com.transpose()));  // exactly symmetric (rotated inertias merged)
    }
  }
}

// ---------------------------------------------------------------------------
// The rules, one by one: the error names the element.

TEST(UrdfLoader, RejectsFloatingAndPlanarJoints) {
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("c") + joint("float_j", "floating", "b", "c", ""))),
                        "joint 'float_j'", "floating"));
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("c") + joint("plane_j", "planar", "b", "c", "<axis xyz=\"0 0 1\"/>"))),
                        "joint 'plane_j'", "planar"));
}

TEST(UrdfLoader, MimicIsLockedAtItsOffsetAndLossesAreKept) {
  const std::string lim = "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"10\"/>";
  const std::string base = link("b") + link("c") + link("d") + joint("j1", "revolute", "b", "c");
  {
    SpatialModel m;
    std::vector<UrdfError> errors, warnings;
    ASSERT_TRUE(load_urdf(robot(base + joint("copy", "revolute", "c", "d",
                                             lim + "<mimic joint=\"j1\" multiplier=\"-1\" offset=\"0.5\"/>")),
                          m, errors, &warnings))
        << all(errors);
    EXPECT_EQ(m.n, 1);  // the mimic joint is fixed at its offset: d is merged into c
    EXPECT_TRUE(has_error(warnings, "joint 'copy'", "locked at its offset 0.5")) << all(warnings);
    const int d = m.find_frame("d");
    ASSERT_GE(d, 0);
    EXPECT_EQ(m.frames[d].body, 1);
    EXPECT_NEAR(m.frames[d].X_body.R(1, 0), std::sin(0.5), 1e-15);  // rotated by the offset about z
    EXPECT_NEAR(m.inertia[1].mass, 4.0, 1e-15);
  }
  {
    SpatialModel m;
    std::vector<UrdfError> errors, warnings;
    ASSERT_TRUE(load_urdf(robot(base + joint("damped", "revolute", "c", "d",
                                             lim + "<dynamics damping=\"0.1\" friction=\"2\"/>")),
                          m, errors, &warnings))
        << all(errors);
    ASSERT_EQ(m.n, 2);
    ASSERT_EQ(m.damping.size(), 3u);
    EXPECT_EQ(m.damping[1], 0.0);
    EXPECT_EQ(m.damping[2], 0.1);
    EXPECT_EQ(m.friction[2], 2.0);
    EXPECT_TRUE(m.has_losses());
    EXPECT_TRUE(has_error(warnings, "joint 'damped'", "joint losses")) << all(warnings);
  }
  EXPECT_TRUE(has_error(rejected(robot(base + joint("gain", "revolute", "c", "d", lim + "<dynamics damping=\"-0.1\"/>"))),
                        "joint 'gain'", "damping < 0"));
  EXPECT_TRUE(has_error(rejected(robot(base + joint("push", "revolute", "c", "d", lim + "<dynamics friction=\"-2\"/>"))),
                        "joint 'push'", "friction < 0"));
  // zero damping and friction: a lossless model (no loss vectors at all, the dynamics run as before)
  const SpatialModel m = loaded(robot(base + joint("lossless", "revolute", "c", "d", lim + "<dynamics damping=\"0\" friction=\"0\"/>")));
  EXPECT_TRUE(m.damping.empty());
  EXPECT_FALSE(m.has_losses());
}

/// Loads text expected to succeed; returns the warnings.
std::vector<UrdfError> warned(const std::string& text, SpatialModel* model = nullptr,
                              const urdf_io::LoadOptions& options = {}) {
  SpatialModel m;
  std::vector<UrdfError> errors, warnings;
  EXPECT_TRUE(load_urdf(text, m, errors, &warnings, options)) << all(errors) << text.substr(0, 2000);
  if (model != nullptr) *model = m;
  return warnings;
}

TEST(UrdfLoader, MissingLimitLoadsUnlimitedWithAWarning) {
  SpatialModel m;
  const auto w = warned(robot(link("b") + link("c") + link("d") + joint("spin", "revolute", "b", "c", "<axis xyz=\"0 0 1\"/>") +
                              joint("slide", "prismatic", "c", "d", "<axis xyz=\"1 0 0\"/>")),
                        &m);
  ASSERT_EQ(m.n, 2);
  for (int i = 1; i <= 2; ++i) {
    EXPECT_EQ(m.limits[i].lower, -spatial::kInf);
    EXPECT_EQ(m.limits[i].upper, spatial::kInf);
    EXPECT_EQ(m.limits[i].velocity, spatial::kInf);
    EXPECT_EQ(m.limits[i].effort, spatial::kInf);
  }
  EXPECT_TRUE(has_error(w, "joint 'spin'", "no <limit>: loaded as unlimited")) << all(w);
  EXPECT_TRUE(has_error(w, "joint 'slide'", "no <limit>: loaded as unlimited")) << all(w);
  EXPECT_EQ(w.size(), 2u) << all(w);
  // A document needing no patch gives no warning at all.
  EXPECT_TRUE(warned(robot(link("b") + link("c") + joint("j", "revolute", "b", "c"))).empty());
}

TEST(UrdfLoader, UrdfdomPlaceholdersMeanNoLimit) {
  SpatialModel m;
  const auto w = warned(robot(link("b") + link("c") + link("d") +
                              joint("free", "revolute", "b", "c", "<axis xyz=\"0 0 1\"/><limit effort=\"0\" velocity=\"0\"/>") +
                              joint("half", "revolute", "c", "d",
                                    "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"5\" velocity=\"0\"/>")),
                        &m);
  EXPECT_EQ(m.limits[1].lower, -spatial::kInf);
  EXPECT_EQ(m.limits[1].upper, spatial::kInf);
  EXPECT_EQ(m.limits[1].velocity, spatial::kInf);
  EXPECT_EQ(m.limits[1].effort, spatial::kInf);
  EXPECT_TRUE(has_error(w, "joint 'free'", "lower = upper = 0")) << all(w);
  EXPECT_TRUE(has_error(w, "joint 'free'", "velocity = 0")) << all(w);
  EXPECT_TRUE(has_error(w, "joint 'free'", "effort = 0")) << all(w);
  EXPECT_EQ(m.limits[2].lower, -1.0);
  EXPECT_EQ(m.limits[2].effort, 5.0);
  EXPECT_EQ(m.limits[2].velocity, spatial::kInf);
  EXPECT_TRUE(has_error(w, "joint 'half'", "velocity = 0")) << all(w);
  EXPECT_FALSE(has_error(w, "joint 'half'", "effort")) << all(w);
  EXPECT_EQ(w.size(), 4u) << all(w);
}

TEST(UrdfLoader, MergedLinksMayBePointMassesOrMassless) {
  const std::string point = "<inertial><mass value=\"1\"/><inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial>";
  const std::string massless_rotor =
      "<inertial><mass value=\"0\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.02\"/></inertial>";
  // Three point masses off a line, welded: a positive-definite body.
  SpatialModel m;
  warned(robot(link("p0", point) + link("p1", point) + link("p2", point) + link("r", massless_rotor) +
               joint("w1", "fixed", "p0", "p1", "<origin xyz=\"1 0 0\"/>") +
               joint("w2", "fixed", "p0", "p2", "<origin xyz=\"0 1 0\"/>") + joint("w3", "fixed", "p0", "r", "")),
         &m);
  EXPECT_EQ(m.n, 0);
  EXPECT_EQ(m.inertia[0].mass, 3.0);
  EXPECT_NEAR(m.inertia[0].I_com(2, 2), 4.0 / 3.0 + 0.02, 1e-14);  // sum m d^2 about the centre, plus the rotor
  // A point-mass moving body alone is not positive definite: refused naming it.
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("tip", point) + joint("j", "revolute", "b", "tip"))), "link 'tip'",
                        "positive definite"));
  // A massless moving body (only a rotor-like inertia): refused naming it.
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("ghost", massless_rotor) + joint("j", "revolute", "b", "ghost"))),
                        "link 'ghost'", "mass > 0"));
  // A merged link's inertia must still be positive semi-definite.
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("y", "<inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"-1\"/></inertial>") + joint("f", "fixed", "b", "y", ""))),
                        "link 'y'", "semi-definite"));
}

TEST(UrdfLoader, IgnoredElementsAreListedOnce) {
  const std::string extra = "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"10\"/>"
                            "<safety_controller k_velocity=\"1\"/><calibration rising=\"0\"/>";
  const auto w = warned(robot(link("b") + link("c") + link("d") + joint("j1", "revolute", "b", "c", extra) +
                              joint("j2", "revolute", "c", "d", extra) + "<gazebo reference=\"c\"/><gazebo/>\n" +
                              "<transmission name=\"t\"><joint name=\"j1\"/></transmission>\n"));
  ASSERT_EQ(w.size(), 1u) << all(w);
  EXPECT_EQ(w[0].element, "robot");
  EXPECT_NE(w[0].rule.find("<safety_controller>, <calibration>, <gazebo>, <transmission>"), std::string::npos) << w[0].rule;
}

TEST(UrdfLoader, MountFixesTheRootOnABase) {
  const std::string massless_root =
      "<inertial><mass value=\"0\"/><inertia ixx=\"0.05\" ixy=\"0\" ixz=\"0\" iyy=\"0.06\" iyz=\"0\" izz=\"0.03\"/></inertial>";
  const std::string text = robot(link("root", massless_root) + link("a") + joint("j", "revolute", "root", "a"));
  // Alone, the massless root is refused, pointing at the mount.
  EXPECT_TRUE(has_error(rejected(text), "link 'root'", "robot.mount"));
  urdf_io::BaseMount mount;
  mount.name = "bus";
  mount.mass = 100.0;
  mount.com = Vector3d(0, 0, -0.5);
  mount.I_com = Matrix3d::Identity() * 10.0;
  mount.X_base_root.p = Vector3d(0, 0, 0.5);
  mount.X_base_root.R = Eigen::AngleAxisd(0.3, Vector3d::UnitX()).toRotationMatrix();
  urdf_io::LoadOptions options;
  options.mount = &mount;
  SpatialModel m;
  warned(text, &m, options);
  ASSERT_EQ(m.n, 1);
  EXPECT_EQ(m.body_names[0], "bus");
  EXPECT_EQ(m.frames[0].name, "bus");
  const int root = m.find_frame("root");
  ASSERT_GE(root, 0);
  EXPECT_EQ(m.frames[root].body, 0);
  EXPECT_EQ(m.frames[root].X_body.p, Vector3d(0, 0, 0.5));
  EXPECT_EQ(m.inertia[0].mass, 100.0);
  EXPECT_EQ(m.inertia[0].com, Vector3d(0, 0, -0.5));
  // the root's rotor-like inertia is merged in, in the base's axes
  const Matrix3d R = mount.X_base_root.R;
  Matrix3d I_root = Vector3d(0.05, 0.06, 0.03).asDiagonal();
  EXPECT_TRUE(m.inertia[0].I_com.isApprox(Matrix3d::Identity() * 10.0 + R * I_root * R.transpose(), 1e-15));
  EXPECT_TRUE(m.X_tree[1].p.isApprox(Vector3d(0, 0, 0.5), 1e-15));
  EXPECT_TRUE(m.X_tree[1].R.isApprox(R, 1e-15));
}

// SPART's URDF_models (robots/third_party/spart): what the field writes.
TEST(UrdfLoader, SpartFilesLoadAsDocumented) {
  SpatialModel m;
  auto w = warned(read_robot("third_party/spart/SC_3DoF.urdf"), &m);
  EXPECT_EQ(m.n, 3);
  EXPECT_NEAR(m.total_mass(), 130.0, 1e-12);
  EXPECT_EQ(w.size(), 3u) << all(w);  // no <limit> on Joint_1..3
  EXPECT_TRUE(has_error(w, "joint 'Joint_2'", "no <limit>")) << all(w);
  EXPECT_GE(m.find_frame("Link_EE"), 0);

  w = warned(read_robot("third_party/spart/Simple_Spacecraft.urdf"), &m);
  EXPECT_EQ(m.n, 0);  // a body without joints: point masses merged into a positive-definite body
  EXPECT_NEAR(m.total_mass(), 160.0, 1e-12);
  EXPECT_TRUE(w.empty()) << all(w);

  urdf_io::BaseMount mount;
  mount.mass = 200.0;
  mount.I_com = Matrix3d::Identity() * 20.0;
  mount.X_base_root.p = Vector3d(0, 0, 0.5);
  urdf_io::LoadOptions options;
  options.mount = &mount;
  for (const char* file : {"third_party/spart/kuka_iiwa.urdf", "third_party/spart/kuka_lwr.urdf"}) {
    SCOPED_TRACE(file);
    const std::string text = read_robot(file);
    const std::vector<UrdfError> e = rejected(text);
    ASSERT_EQ(e.size(), 1u) << all(e);
    EXPECT_NE(e[0].rule.find("robot.mount"), std::string::npos) << all(e);
    w = warned(text, &m, options);
    EXPECT_EQ(m.n, 7);
    EXPECT_TRUE(m.has_losses());
    EXPECT_EQ(m.friction[7], 0.0);
    EXPECT_GT(m.damping[7], 0.0);
    EXPECT_TRUE(has_error(w, "joint '" + m.joint_names[1] + "'", "<dynamics> damping")) << all(w);
  }
}

TEST(UrdfLoader, RejectsMasslessMovingBodiesAndBase) {
  const std::string base = link("b");
  EXPECT_TRUE(has_error(rejected(robot(base + link("bare", "") + joint("j", "revolute", "b", "bare"))), "link 'bare'",
                        "mass > 0"));
  EXPECT_TRUE(has_error(rejected(robot(base + link("zero", "<inertial><mass value=\"0\"/><inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" "
                                                           "iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial>") +
                                       joint("j", "revolute", "b", "zero"))),
                        "link 'zero'", "mass > 0"));
  EXPECT_TRUE(has_error(rejected(robot(base + link("neg", "<inertial><mass value=\"-1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" "
                                                          "iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>") +
                                       joint("j", "revolute", "b", "neg"))),
                        "link 'neg'", "mass < 0"));
  // The base too, after merging: a massless root with a massless fixed child.
  EXPECT_TRUE(has_error(rejected(robot(link("root", "") + link("plate", "") + link("arm") +
                                       joint("weld", "fixed", "root", "plate", "") + joint("j", "revolute", "plate", "arm"))),
                        "link 'root'", "free base"));
  // A moving link with no inertial of its own, but a massive fixed child: accepted (mass after merging).
  const SpatialModel m = loaded(robot(base + link("hollow", "") + link("weight") + joint("j", "revolute", "b", "hollow") +
                                      joint("w", "fixed", "hollow", "weight", "<origin xyz=\"0.5 0 0\"/>")));
  EXPECT_EQ(m.inertia[1].mass, 2.0);
  EXPECT_EQ(m.inertia[1].com, Vector3d(0.5, 0, 0));
}

std::string inertia_link(const std::string& name, const std::string& ixx, const std::string& iyy, const std::string& izz,
                         const std::string& ixy = "0") {
  return link(name, "<inertial><mass value=\"1\"/><inertia ixx=\"" + ixx + "\" ixy=\"" + ixy + "\" ixz=\"0\" iyy=\"" + iyy +
                        "\" iyz=\"0\" izz=\"" + izz + "\"/></inertial>");
}

TEST(UrdfLoader, RejectsUnphysicalInertia) {
  const std::string base = link("b");
  auto with = [&](const std::string& l) { return robot(base + l + joint("j", "revolute", "b", "x")); };
  EXPECT_TRUE(has_error(rejected(with(inertia_link("x", "1", "1", "-1"))), "link 'x'", "positive semi-definite"));
  EXPECT_TRUE(has_error(rejected(with(inertia_link("x", "1", "1", "1", "2"))), "link 'x'", "positive semi-definite"));
  EXPECT_TRUE(has_error(rejected(with(inertia_link("x", "1", "1", "0"))), "link 'x'", "positive definite"));  // thin rod
  EXPECT_TRUE(has_error(rejected(with(inertia_link("x", "1", "1", "2.01"))), "link 'x'", "triangle"));
  // Exact boundary (a flat plate: Ixx + Iyy = Izz): accepted.
  loaded(with(inertia_link("x", "1", "2", "3")));
  // ... also when the boundary tensor is rotated (eigen-decomposition round-off).
  loaded(with(link("x", "<inertial><origin rpy=\"0.3 -1.1 2.0\"/><mass value=\"1\"/><inertia ixx=\"0.1\" ixy=\"0\" ixz=\"0\" "
                        "iyy=\"0.2\" iyz=\"0\" izz=\"0.3\"/></inertial>")));
  // A merged (fixed) link's own inertia is checked too.
  EXPECT_TRUE(has_error(rejected(robot(base + inertia_link("y", "1", "1", "5") + joint("f", "fixed", "b", "y", ""))),
                        "link 'y'", "triangle"));
}

TEST(UrdfLoader, RejectsNonFiniteNumbers) {
  // urdfdom refuses "nan" and "inf" itself (robot-level error, urdfdom's message).
  EXPECT_FALSE(rejected(robot(link("b") + inertia_link("x", "nan", "1", "1") + joint("j", "revolute", "b", "x"))).empty());
  // Finite inputs whose merge overflows: 1e200 kg at 1e200 m.
  const std::string far = link("far", "<inertial><origin xyz=\"1e200 0 0\"/><mass value=\"1e200\"/><inertia ixx=\"1\" ixy=\"0\" "
                                      "ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>");
  EXPECT_TRUE(has_error(rejected(robot(link("b") + far + joint("f", "fixed", "b", "far", ""))), "link 'b'", "not finite"));
}

TEST(UrdfLoader, RejectsZeroAxisAndBadLimits) {
  const std::string base = link("b") + link("c");
  EXPECT_TRUE(has_error(rejected(robot(base + joint("still", "revolute", "b", "c",
                                                    "<axis xyz=\"0 0 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>"))),
                        "joint 'still'", "axis is zero"));
  EXPECT_TRUE(has_error(rejected(robot(base + joint("inverted", "revolute", "b", "c",
                                                    "<axis xyz=\"0 0 1\"/><limit lower=\"1\" upper=\"-1\" velocity=\"1\" effort=\"1\"/>"))),
                        "joint 'inverted'", "lower > upper"));
  EXPECT_TRUE(has_error(rejected(robot(base + joint("neg_v", "prismatic", "b", "c",
                                                    "<axis xyz=\"1 0 0\"/><limit lower=\"0\" upper=\"1\" velocity=\"-1\" effort=\"1\"/>"))),
                        "joint 'neg_v'", "velocity < 0"));
  // A non-unit axis is normalised.
  const SpatialModel m = loaded(robot(base + joint("slanted", "revolute", "b", "c",
                                                   "<axis xyz=\"3 0 4\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>")));
  EXPECT_NEAR((m.axis[1] - Vector3d(0.6, 0, 0.8)).norm(), 0.0, 1e-16);
}

TEST(UrdfLoader, RejectsLoopsAndSeveralRoots) {
  // Two joints with the same child: a closed loop.
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("l") + link("r") + link("tip") + joint("jl", "revolute", "b", "l") +
                                       joint("jr", "revolute", "b", "r") + joint("close_l", "fixed", "l", "tip", "") +
                                       joint("close_r", "fixed", "r", "tip", ""))),
                        "link 'tip'", "several joints"));
  // A loop disconnected from the root (checked before urdfdom, which would leak the cycle's links).
  const std::vector<UrdfError> off = rejected(robot(link("b") + link("p") + link("q") + link("s") +
                                                    joint("pq", "revolute", "p", "q") + joint("qs", "revolute", "q", "s") +
                                                    joint("sp", "revolute", "s", "p")));
  EXPECT_EQ(off.size(), 1u) << all(off);  // one error per loop
  EXPECT_TRUE(has_error(off, "link 'p'", "closed loop") || has_error(off, "link 'q'", "closed loop") ||
              has_error(off, "link 's'", "closed loop"))
      << all(off);
  // Every link a child (no root), and a joint from a link to itself.
  EXPECT_TRUE(has_error(rejected(robot(link("p") + link("q") + joint("pq", "revolute", "p", "q") + joint("qp", "revolute", "q", "p"))),
                        "link 'p'", "closed loop"));
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("p") + joint("pp", "revolute", "p", "p"))), "link 'p'", "closed loop"));
  // A chain and a branch are not loops.
  EXPECT_EQ(loaded(robot(link("b") + link("c") + link("d") + link("e") + joint("bc", "revolute", "b", "c") +
                         joint("cd", "revolute", "c", "d") + joint("be", "revolute", "b", "e")))
                .n,
            3);
  EXPECT_TRUE(has_error(rejected(robot(link("b") + link("c") + link("lonely"))), "robot", "one root link"));
}

// One fault, one error: a link whose <inertial> is rejected (negative mass, a
// broken inertia) is not reported a second time as a massless moving body.
TEST(UrdfLoader, OneErrorPerBadInertial) {
  const std::vector<UrdfError> e = rejected(robot(
      link("b") +
      link("neg", "<inertial><mass value=\"-2\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>") +
      link("flat", "<inertial><mass value=\"2\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"5\"/></inertial>") +
      joint("j1", "revolute", "b", "neg") + joint("j2", "revolute", "neg", "flat")));
  ASSERT_EQ(e.size(), 2u) << all(e);
  EXPECT_TRUE(has_error(e, "link 'neg'", "mass < 0")) << all(e);
  EXPECT_TRUE(has_error(e, "link 'flat'", "triangle inequality")) << all(e);
}

TEST(UrdfLoader, RejectsMoreThanMaxJoints) {
  EXPECT_TRUE(has_error(rejected(test::random_tree_urdf(7, spatial::kMaxJoints + 1)), "robot", "more than the 64"));
  EXPECT_EQ(loaded(test::random_tree_urdf(7, spatial::kMaxJoints)).n, spatial::kMaxJoints);
}

TEST(UrdfLoader, CollectsAllErrorsUpToACap) {
  const std::string lim = "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"10\"/>";
  const std::vector<UrdfError> e = rejected(
      robot(link("b") + link("c", "") + link("d") + link("e") + joint("j1", "revolute", "b", "c") +
            joint("j2", "revolute", "b", "d", lim + "<dynamics damping=\"-1\"/>") + joint("j3", "floating", "b", "e", "")));
  EXPECT_TRUE(has_error(e, "joint 'j2'", "damping < 0")) << all(e);
  EXPECT_TRUE(has_error(e, "joint 'j3'", "floating")) << all(e);
  EXPECT_TRUE(has_error(e, "link 'c'", "mass > 0")) << all(e);
  // many errors: capped at 100 and a last line saying so
  std::string body = link("b");
  for (int k = 0; k < 150; ++k) {
    body += link("l" + std::to_string(k)) + joint("m" + std::to_string(k), "revolute", "b", "l" + std::to_string(k), lim + "<dynamics damping=\"-1\"/>");
  }
  const std::vector<UrdfError> many = rejected(robot(body));
  ASSERT_EQ(many.size(), 101u);
  EXPECT_NE(many.back().rule.find("more errors"), std::string::npos);
}

// ---------------------------------------------------------------------------
// Hostile input and silence.

TEST(UrdfLoader, NothingOnStderrWhileRejecting) {
  const std::vector<std::string> bad = {
      "not xml at all", "<robot>", robot(""), robot(link("b") + link("b")),
      robot(link("b", "<inertial><mass value=\"x\"/></inertial>")), robot(link("b") + joint("j", "revolute", "b", "nowhere")),
      "<robot name=\"t\" version=\"2.0\"><link name=\"b\"/></robot>", robot(link("b") + link("c") + link("d")),
      robot(link("b") + link("c") +
            "<joint name=\"j\" type=\"revolute\"><parent link=\"b\"/><child link=\"c\"/>"
            "<limit lower=\"a\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>")};
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  for (const std::string& text : bad) {
    SpatialModel m;
    std::vector<UrdfError> errors;
    EXPECT_FALSE(load_urdf(text, m, errors)) << text;
    EXPECT_FALSE(errors.empty()) << text;
  }
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "");
  EXPECT_EQ(out, "");
}

TEST(UrdfLoader, SizeLimitAndNul) {
  const std::string ok = robot(link("b"));
  const std::string pad_open = "<!--", pad_close = "-->";
  // exactly kMaxUrdfBytes: accepted
  std::string at_limit = ok + pad_open + std::string(urdf_io::kMaxUrdfBytes - ok.size() - 7, 'x') + pad_close;
  ASSERT_EQ(at_limit.size(), urdf_io::kMaxUrdfBytes);
  EXPECT_EQ(loaded(at_limit).n, 0);
  const std::vector<UrdfError> e = rejected(at_limit + " ");
  EXPECT_TRUE(has_error(e, "robot", "more than the 1048576")) << all(e);
  // An embedded NUL would cut the text short for the C-string parser.
  std::string nul = robot(link("b") + std::string(1, '\0') + link("hidden"));
  EXPECT_TRUE(has_error(rejected(nul), "robot", "NUL"));
}

TEST(UrdfLoader, DeepNestingIsRefusedWithoutRecursion) {
  // 300000 nested elements (900 KB): TinyXML 1 would recurse 300000 deep.
  std::string bomb = "<robot name=\"t\"><link name=\"b\">";
  const int depth = 300000;
  bomb.reserve(bomb.size() + 3 * depth + 16);
  for (int k = 0; k < depth; ++k) bomb += "<a>";
  EXPECT_TRUE(has_error(rejected(bomb), "robot", "nested deeper than 100"));
  // Tags hidden in a comment, a CDATA section and attribute values do not count.
  std::string hidden;
  for (int k = 0; k < 1000; ++k) hidden += "<a>";
  loaded(robot("<!--" + hidden + "-->" + "<extra note=\"" + hidden + "/>\"><![CDATA[" + hidden + "]]></extra>" + link("b")));
  // 99 levels inside a link (an extension element; urdfdom ignores it): accepted.
  std::string deep, close;
  for (int k = 0; k < 97; ++k) {
    deep += "<gazebo_x>";
    close = "</gazebo_x>" + close;
  }
  loaded(robot("<link name=\"b\">" + std::string(kBoxInertial) + deep + close + "</link>"));
  // Many attributes on one element (TinyXML's duplicate check is quadratic): refused at 65.
  std::string attrs;
  for (int k = 0; k < 20000; ++k) attrs += " a" + std::to_string(k) + "=\"\"";
  EXPECT_TRUE(has_error(rejected("<robot name=\"t\"" + attrs + "><link name=\"b\"/></robot>"), "robot", "more than 64 attributes"));
  // Malformed inputs the pre-scan refuses: unquoted attribute, DOCTYPE, stray '<', mismatched end tag.
  EXPECT_TRUE(has_error(rejected("<robot name=t></robot>"), "robot", "quoted"));
  EXPECT_TRUE(has_error(rejected("<!DOCTYPE robot><robot name=\"t\"/>"), "robot", "DOCTYPE"));
  EXPECT_TRUE(has_error(rejected(robot("< link name=\"b\"/>")), "robot", "does not start a tag"));
  EXPECT_TRUE(has_error(rejected("<robot name=\"t\"><link name=\"b\"></robot></link>"), "robot", "does not close"));
}

TEST(UrdfLoader, LongFixedChainIsBoundedAndIterative) {
  // A chain of welded links: accepted up to kMaxUrdfJoints joints (no
  // recursion in our walk or merge; urdfdom's own recursion is bounded by
  // the cap), refused beyond it before urdfdom sees it.
  auto chain = [](std::size_t joints) {
    std::string body = link("l0");
    for (std::size_t k = 1; k <= joints; ++k) {
      body += "<link name=\"l" + std::to_string(k) + "\"/><joint name=\"f" + std::to_string(k) +
              "\" type=\"fixed\"><parent link=\"l" + std::to_string(k - 1) + "\"/><child link=\"l" + std::to_string(k) +
              "\"/><origin xyz=\"0 0 0.001\"/></joint>";
    }
    return robot(body);
  };
  const SpatialModel m = loaded(chain(urdf_io::kMaxUrdfJoints));
  EXPECT_EQ(m.n, 0);
  EXPECT_EQ(m.frames.size(), urdf_io::kMaxUrdfJoints + 1);
  const std::string last = "l" + std::to_string(urdf_io::kMaxUrdfJoints);
  EXPECT_NEAR(m.frames[m.find_frame(last)].X_body.p.z(), 0.001 * urdf_io::kMaxUrdfJoints, 1e-9);
  const std::string text = chain(6000);  // about 0.9 MB, under the byte limit
  ASSERT_LT(text.size(), urdf_io::kMaxUrdfBytes);
  EXPECT_TRUE(has_error(rejected(text), "robot", "6000 joints (fixed ones included), more than the 1024"));
}

}  // namespace
}  // namespace capture

// ---------------------------------------------------------------- names are UTF-8 text, meaning what was written

namespace capture {
namespace {

/// A two-body robot whose moving joint is named `jname` (as written in the XML), with `head` before <robot>.
std::string named_joint_robot(const std::string& head, const std::string& jname) {
  return head + "<robot name=\"t\">\n" + link("b") + link("c") + joint(jname, "revolute", "b", "c") + "</robot>\n";
}

// Names are repeated in every summary, JointState and TF frame: one 340 KB joint name made a
// run whose summary (5 MB) no reply could carry. At most urdf_io::kMaxUrdfNameBytes, counted after
// character references are decoded; the error echoes a prefix, not the name.
TEST(UrdfText, NamesHaveALengthBound) {
  const std::string at_bound(urdf_io::kMaxUrdfNameBytes, 'j');
  spatial::SpatialModel m;
  std::vector<UrdfError> errors;
  ASSERT_TRUE(load_urdf(named_joint_robot("", at_bound), m, errors)) << all(errors);
  EXPECT_EQ(m.joint_names[1], at_bound);
  // One byte over, as ASCII, as a two-byte character, and as references that decode past it.
  std::string decoded_over;
  for (std::size_t i = 0; i < urdf_io::kMaxUrdfNameBytes / 2 + 1; ++i) decoded_over += "&#x141;";  // 2 bytes each
  for (const std::string& name : {at_bound + "j", std::string(urdf_io::kMaxUrdfNameBytes - 1, 'j') + "\xC5\x81", decoded_over,
                                  std::string(340000, 'j')}) {
    EXPECT_FALSE(load_urdf(named_joint_robot("", name), m, errors)) << name.size();
    EXPECT_NE(all(errors).find("bytes: at most " + std::to_string(urdf_io::kMaxUrdfNameBytes)), std::string::npos) << all(errors);
    EXPECT_LT(all(errors).size(), 1024u) << "the error echoes the whole name";
  }
  // Links and the robot too.
  EXPECT_FALSE(load_urdf("<robot name=\"" + std::string(200, 'r') + "\">" + link(std::string(200, 'b')) + "</robot>", m, errors));
  EXPECT_NE(all(errors).find("robot '"), std::string::npos) << all(errors);
  EXPECT_NE(all(errors).find("link '"), std::string::npos) << all(errors);
}

TEST(UrdfText, CharacterReferencesAreDecodedAsUtf8WhateverTheDeclaration) {
  // Without a declaration TinyXML reads "legacy": &#xFF; was the lone byte
  // 0xFF, &#x141; was 'A'. Both parses must now read the characters.
  for (const std::string& head : {std::string(""), std::string("<?xml version=\"1.0\"?>\n"),
                                 std::string("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"),
                                 std::string("<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n")}) {
    for (const auto& [written, meant] : std::vector<std::pair<std::string, std::string>>{
             {"j&#xFF;x", "j\xC3\xBFx"}, {"j&#x141;x", "j\xC5\x81x"}, {"j&#321;x", "j\xC5\x81x"},
             {"j&#x1F680;x", "j\xF0\x9F\x9A\x80x"}, {"j&#65;x", "jAx"}, {"j\xC5\x81x", "j\xC5\x81x"}}) {
      spatial::SpatialModel m;
      std::vector<UrdfError> errors;
      ASSERT_TRUE(load_urdf(named_joint_robot(head, written), m, errors)) << head << written << ": " << all(errors);
      ASSERT_EQ(m.joint_names.size(), 2u);
      EXPECT_EQ(m.joint_names[1], meant) << "declaration '" << head << "', name written " << written;
      EXPECT_EQ(text::invalid_utf8_at(m.joint_names[1]), std::string::npos);
    }
  }
}

TEST(UrdfText, ReferencesToNoCharacterAndControlsInNamesAreRefusedNamingTheElement) {
  for (const std::string& head : {std::string(""), std::string("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n")}) {
    for (const std::string ref : {"&#xD800;", "&#xDFFF;", "&#x110000;", "&#0;", "&#x0;", "&#99999999999;"}) {
      spatial::SpatialModel m;
      std::vector<UrdfError> errors;
      EXPECT_FALSE(load_urdf(named_joint_robot(head, "j" + ref + "x"), m, errors)) << ref;
      EXPECT_NE(all(errors).find("element <joint>"), std::string::npos) << ref << ": " << all(errors);
      EXPECT_EQ(text::invalid_utf8_at(all(errors)), std::string::npos) << ref;
    }
    for (const std::string ref : {"&#1;", "&#x1b;", "&#127;", "&#x85;", "&#x9B;", "\xC2\x85", "\x7F"}) {
      spatial::SpatialModel m;
      std::vector<UrdfError> errors;
      EXPECT_FALSE(load_urdf(named_joint_robot(head, "j" + ref + "x"), m, errors)) << ref;
      EXPECT_NE(all(errors).find("control character"), std::string::npos) << ref << ": " << all(errors);
      bool names_joint = false;
      for (const auto& e : errors) names_joint |= e.element.rfind("joint 'j", 0) == 0;
      EXPECT_TRUE(names_joint) << all(errors);
      for (const auto& e : errors)
        EXPECT_EQ(text::control_at(e.to_string()), std::string::npos) << "the message itself holds the control: " << ref;
    }
  }
  // A link and the robot are names too.
  spatial::SpatialModel m;
  std::vector<UrdfError> errors;
  EXPECT_FALSE(load_urdf("<robot name=\"t&#x9b;\">" + link("b&#7;") + "</robot>", m, errors));
  EXPECT_NE(all(errors).find("link 'b\\x07'"), std::string::npos) << all(errors);
  EXPECT_NE(all(errors).find("robot 't\\u009b'"), std::string::npos) << all(errors);
  // Bytes that are not UTF-8 are refused before any parse.
  EXPECT_FALSE(load_urdf(named_joint_robot("", "j\xFFx"), m, errors));
  EXPECT_NE(all(errors).find("not UTF-8"), std::string::npos) << all(errors);
  // ASCII references that XML needs stay references: '&#60;' is '<' in a name, not a tag.
  ASSERT_TRUE(load_urdf(named_joint_robot("", "a&#60;b&#38;c"), m, errors)) << all(errors);
  EXPECT_EQ(m.joint_names[1], "a<b&c");
  // Comments and CDATA are not decoded (nor refused).
  ASSERT_TRUE(load_urdf("<robot name=\"t\"><!-- &#xD800; -->" + link("b") + "</robot>", m, errors)) << all(errors);
}


// A name no reader can see, or one that shows other than it is: empty, only white space, or holding a
// bidirectional formatting control (U+202E shows "abc\u202Efed" as "abcdef"). Each refused naming the
// element; the message escapes the control. ".." and "/" are data (names are never paths): accepted.
TEST(UrdfText, EmptyBlankAndBidiNamesAreRefusedNamingTheElement) {
  const auto refused_joint = [](const std::string& written, const std::string& rule) {
    spatial::SpatialModel m;
    std::vector<UrdfError> errors;
    EXPECT_FALSE(load_urdf(named_joint_robot("", written), m, errors)) << written;
    bool named = false;
    for (const auto& e : errors) named |= e.element.rfind("joint '", 0) == 0 && e.rule.find(rule) != std::string::npos;
    EXPECT_TRUE(named) << written << ": " << all(errors);
    for (const auto& e : errors) {
      EXPECT_EQ(text::control_at(e.to_string()), std::string::npos) << written;
      EXPECT_EQ(text::bidi_control_at(e.to_string()), std::string::npos) << "the message holds the control: " << written;
    }
  };
  refused_joint("", "empty");
  for (const std::string blank : {" ", "   ", "&#xA0;", "&#x3000; ", "&#x2003;&#x2009;"}) refused_joint(blank, "white space");
  for (const std::string bidi : {"&#x202A;", "&#x202B;", "&#x202C;", "&#x202D;", "&#x202E;", "&#x2066;", "&#x2067;",
                                 "&#x2068;", "&#x2069;", "&#x200E;", "&#x200F;", "&#x61C;", "\xE2\x80\xAE"})
    refused_joint("j" + bidi + "x", "bidirectional");
  // The link and the robot are names too.
  EXPECT_TRUE(has_error(rejected("<robot name=\"t\">" + link("") + "</robot>"), "link ''", "empty"));
  EXPECT_TRUE(has_error(rejected("<robot name=\"t\">" + link(" ") + "</robot>"), "link ' '", "white space"));
  EXPECT_TRUE(has_error(rejected("<robot name=\"t\">" + link("b&#x202E;c") + "</robot>"), "link 'b\\u202ec'",
                        "bidirectional"));
  EXPECT_TRUE(has_error(rejected("<robot name=\"\">" + link("b") + "</robot>"), "robot ''", "empty"));
  EXPECT_TRUE(has_error(rejected("<robot name=\" \">" + link("b") + "</robot>"), "robot ' '", "white space"));
  EXPECT_TRUE(has_error(rejected("<robot name=\"&#x2067;t\">" + link("b") + "</robot>"), "robot '\\u2067t'",
                        "bidirectional"));
  // Printable names with spaces inside, other scripts, "..", "/": accepted as they are.
  for (const std::string ok : {"a b", " j", "j\xC5\x81", "\xD8\xB9\xD8\xB1\xD8\xA8", "..", "../../etc/passwd", "/", "a/b"}) {
    spatial::SpatialModel m;
    std::vector<UrdfError> errors;
    ASSERT_TRUE(load_urdf(named_joint_robot("", ok), m, errors)) << ok << ": " << all(errors);
    EXPECT_EQ(m.joint_names[1], ok);
  }
}

// urdfdom 3.0.1 logs a bad value with the value inside console_bridge's printf format: a URDF with
// "%n" in an origin crashed every process that loaded it (found by fuzz_scenario_json). No name,
// value or text may hold '%', however written (a character reference too); comments may.
TEST(UrdfText, PercentSignsNeverReachUrdfdomsFormatStrings) {
  const std::string good = named_joint_robot("", "j1");
  ASSERT_NE(good.find("xyz=\""), std::string::npos);  // the joint's axis
  for (const std::string& bad : {std::string("0 %n 0"), std::string("0 %s%s%s%s 0"), std::string("&#37;n"),
                                std::string("&#x25;x"), std::string("0op%n 0")}) {
    std::string text = good;
    const std::size_t at = text.find("xyz=\"") + 5;
    text.insert(at, bad + " ");
    spatial::SpatialModel m;
    std::vector<UrdfError> errors;
    EXPECT_FALSE(load_urdf(text, m, errors)) << bad;
    EXPECT_NE(all(errors).find("'%' is not accepted"), std::string::npos) << bad << ": " << all(errors);
    EXPECT_NE(all(errors).find("attribute 'xyz'"), std::string::npos) << bad << ": " << all(errors);
  }
  {  // in a name, and in an element's text
    spatial::SpatialModel m;
    std::vector<UrdfError> errors;
    EXPECT_FALSE(load_urdf(named_joint_robot("", "j%nx"), m, errors));
    EXPECT_NE(all(errors).find("element <joint> attribute 'name'"), std::string::npos) << all(errors);
    std::string text = good;
    text.insert(text.find("</robot>"), "<note>50%n</note>");
    errors.clear();
    EXPECT_FALSE(load_urdf(text, m, errors));
    EXPECT_NE(all(errors).find("the text of element <note>"), std::string::npos) << all(errors);
  }
  {  // a comment may say 50 %
    std::string text = good;
    text.insert(text.find("</robot>"), "<!-- 50 %n of the mass -->");
    spatial::SpatialModel m;
    std::vector<UrdfError> errors;
    EXPECT_TRUE(load_urdf(text, m, errors)) << all(errors);
  }
}
}  // namespace
}  // namespace capture
