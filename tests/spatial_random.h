// Deterministic random kinematic trees as URDF text, for tests that compare
// the spatial dynamics with a peer engine (MuJoCo) or check invariants.
// Header-only; standard library only (no project header), so any test can
// include it.
//
// random_tree_urdf(seed, n_moving, max_mass_ratio) gives a URDF robot with
// exactly n_moving moving joints (revolute, continuous, prismatic) and about
// n_moving / 4 fixed joints, on a branching tree rooted at link_0 (the free
// base). Every link has an <inertial>: mass log-uniform in
// [1, max_mass_ratio] kg (so no two masses differ by more than the ratio),
// centre of mass and inertial frame at a random pose, and a rotational
// inertia that is a solid box's (random sides 0.05..1 m: positive definite,
// principal moments obeying the triangle inequality) turned by a random
// rotation (so the tensor has off-diagonal terms on top of the rpy). Joint
// origins are random (xyz in [-0.5, 0.5] m, rpy in [-pi, pi]); axes random
// unit vectors. Link k's parent joint is "joint_k"; the document lists the
// links, then the joints in the order k = 1, 2, ... (the alphabetical order
// of the names differs: joint_10 < joint_2). Numbers printed with %.17g, so a
// second reader parses the same doubles.
//
// Same seed, same text, on every platform: std::mt19937's output is fixed by
// the standard and the conversion to doubles is done here (not by
// std::uniform_real_distribution, whose algorithm is implementation-defined).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace capture::test {

namespace random_tree_detail {

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : g_(seed) {}
  /// Uniform in [0, 1), 53 random bits.
  double uniform() {
    const std::uint64_t a = g_() >> 5, b = g_() >> 6;
    return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0;
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  int below(int n) { return static_cast<int>(uniform() * n) % n; }

 private:
  std::mt19937 g_;
};

inline std::string num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}
inline std::string vec3(const double v[3]) { return num(v[0]) + " " + num(v[1]) + " " + num(v[2]); }

/// A uniformly distributed rotation matrix (Shoemake's unit quaternion).
inline void random_rotation(Rng& r, double R[3][3]) {
  const double kPi = 3.14159265358979323846;
  const double u1 = r.uniform(), u2 = r.uniform(), u3 = r.uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const double w = a * std::sin(2 * kPi * u2), x = a * std::cos(2 * kPi * u2);
  const double y = b * std::sin(2 * kPi * u3), z = b * std::cos(2 * kPi * u3);
  R[0][0] = 1 - 2 * (y * y + z * z);
  R[0][1] = 2 * (x * y - z * w);
  R[0][2] = 2 * (x * z + y * w);
  R[1][0] = 2 * (x * y + z * w);
  R[1][1] = 1 - 2 * (x * x + z * z);
  R[1][2] = 2 * (y * z - x * w);
  R[2][0] = 2 * (x * z - y * w);
  R[2][1] = 2 * (y * z + x * w);
  R[2][2] = 1 - 2 * (x * x + y * y);
}

inline std::string random_inertial(Rng& r, double max_mass_ratio) {
  const double kPi = 3.14159265358979323846;
  const double mass = std::exp(r.uniform() * std::log(max_mass_ratio));  // [kg] in [1, ratio]
  const double a = r.uniform(0.05, 1.0), b = r.uniform(0.05, 1.0), c = r.uniform(0.05, 1.0);  // [m] box sides
  const double d[3] = {mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12};
  double R[3][3];
  random_rotation(r, R);
  double I[3][3];  // R diag(d) R^T
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) I[i][j] = R[i][0] * d[0] * R[j][0] + R[i][1] * d[1] * R[j][1] + R[i][2] * d[2] * R[j][2];
  const double xyz[3] = {r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3)};
  const double rpy[3] = {r.uniform(-kPi, kPi), r.uniform(-kPi, kPi), r.uniform(-kPi, kPi)};
  return "    <inertial>\n      <origin xyz=\"" + vec3(xyz) + "\" rpy=\"" + vec3(rpy) + "\"/>\n      <mass value=\"" +
         num(mass) + "\"/>\n      <inertia ixx=\"" + num(I[0][0]) + "\" ixy=\"" + num(I[0][1]) + "\" ixz=\"" +
         num(I[0][2]) + "\" iyy=\"" + num(I[1][1]) + "\" iyz=\"" + num(I[1][2]) + "\" izz=\"" + num(I[2][2]) +
         "\"/>\n    </inertial>\n";
}

}  // namespace random_tree_detail

/// See the file comment. n_moving >= 0; max_mass_ratio >= 1.
inline std::string random_tree_urdf(std::uint32_t seed, int n_moving, double max_mass_ratio = 1000.0) {
  using namespace random_tree_detail;
  const double kPi = 3.14159265358979323846;
  Rng r(seed);
  if (n_moving < 0) n_moving = 0;
  if (!(max_mass_ratio >= 1.0)) max_mass_ratio = 1.0;
  const int n_fixed = n_moving / 4 + (n_moving > 0 && r.uniform() < 0.5 ? 1 : 0);
  // Joint kinds, shuffled (Fisher-Yates): 0 revolute, 1 continuous, 2 prismatic, 3 fixed.
  std::vector<int> kind;
  for (int k = 0; k < n_moving; ++k) {
    const double u = r.uniform();
    kind.push_back(u < 0.5 ? 0 : (u < 0.75 ? 1 : 2));
  }
  for (int k = 0; k < n_fixed; ++k) kind.push_back(3);
  for (int k = static_cast<int>(kind.size()) - 1; k > 0; --k) std::swap(kind[k], kind[r.below(k + 1)]);

  const int links = static_cast<int>(kind.size()) + 1;
  std::string links_xml, joints_xml;
  for (int k = 0; k < links; ++k) {
    links_xml += "  <link name=\"link_" + std::to_string(k) + "\">\n" + random_inertial(r, max_mass_ratio) + "  </link>\n";
  }
  for (int k = 1; k < links; ++k) {
    // Half the time the previous link (long chains), else any earlier one (branching).
    const int parent = r.uniform() < 0.5 ? k - 1 : r.below(k);
    static const char* const kTypes[] = {"revolute", "continuous", "prismatic", "fixed"};
    const int t = kind[k - 1];
    const double xyz[3] = {r.uniform(-0.5, 0.5), r.uniform(-0.5, 0.5), r.uniform(-0.5, 0.5)};
    const double rpy[3] = {r.uniform(-kPi, kPi), r.uniform(-kPi, kPi), r.uniform(-kPi, kPi)};
    const double cz = r.uniform(-1.0, 1.0), phi = r.uniform(0.0, 2 * kPi), s = std::sqrt(1 - cz * cz);
    const double axis[3] = {s * std::cos(phi), s * std::sin(phi), cz};
    std::string j = "  <joint name=\"joint_" + std::to_string(k) + "\" type=\"" + kTypes[t] + "\">\n";
    j += "    <parent link=\"link_" + std::to_string(parent) + "\"/>\n";
    j += "    <child link=\"link_" + std::to_string(k) + "\"/>\n";
    j += "    <origin xyz=\"" + vec3(xyz) + "\" rpy=\"" + vec3(rpy) + "\"/>\n";
    if (t != 3) j += "    <axis xyz=\"" + vec3(axis) + "\"/>\n";
    if (t == 0) {
      j += "    <limit lower=\"" + num(-r.uniform(0.5, 3.0)) + "\" upper=\"" + num(r.uniform(0.5, 3.0)) +
           "\" velocity=\"" + num(r.uniform(0.5, 5.0)) + "\" effort=\"" + num(r.uniform(10.0, 500.0)) + "\"/>\n";
    } else if (t == 2) {
      j += "    <limit lower=\"" + num(-r.uniform(0.1, 1.0)) + "\" upper=\"" + num(r.uniform(0.1, 1.0)) +
           "\" velocity=\"" + num(r.uniform(0.1, 1.0)) + "\" effort=\"" + num(r.uniform(10.0, 500.0)) + "\"/>\n";
    }
    j += "  </joint>\n";
    joints_xml += j;
  }
  return "<?xml version=\"1.0\"?>\n<robot name=\"random_tree_" + std::to_string(seed) + "_" + std::to_string(n_moving) +
         "\">\n" + links_xml + joints_xml + "</robot>\n";
}

}  // namespace capture::test
