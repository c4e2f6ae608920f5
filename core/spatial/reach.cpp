// Planar virtual workspace of a spatial serial chain: see reach.h.
#include "core/spatial/reach.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace capture::spatial {
namespace {
/// A joint axis counts as along z when its x and y parts (unit axis, base frame) are below this.
constexpr double kAxisTolerance = 1e-9;

Vector3d project_normal(const Vector3d& v, const Vector3d& z) { return v - v.dot(z) * z; }
}  // namespace

bool planar_virtual_workspace(const SpatialModel& m, const EndEffectorFrame& ee, VirtualWorkspace& vw,
                              std::array<char, 200>& why) {
  auto fail = [&](const char* detail, int joint) {
    std::snprintf(why.data(), why.size(), "PARAMETRIC needs a planar serial chain (all joint axes along z): %s%s%s",
                  detail, joint > 0 ? " at joint " : "", joint > 0 ? m.joint_names[joint].c_str() : "");
    return false;
  };
  if (m.n < 1) return fail("the robot has no moving joint", 0);
  const Frame& f = m.frames[ee.frame];
  if (f.body != m.n) return fail("the end-effector is not on the last body of the chain", 0);
  const double M = m.total_mass();
  // Orientation of body i in the base frame at q = 0. A joint turning about the base z axis keeps every
  // later frame's z direction, so q = 0 decides for every q.
  Matrix3d R = Matrix3d::Identity();
  double cumulative = m.inertia[0].mass;
  const Vector3d ez = Vector3d::UnitZ();
  const Vector3d mount = project_normal(m.X_tree[1].p - m.inertia[0].com, ez) * (cumulative / M);
  double sum = 0.0, longest = 0.0;
  for (int i = 1; i <= m.n; ++i) {
    if (m.parent[i] != i - 1) return fail("the tree branches", i);
    if (m.joint_type[i] != JointType::kRevolute) return fail("a prismatic joint", i);
    R = R * m.X_tree[i].R;
    const Vector3d axis_base = R * m.axis[i];
    if (std::hypot(axis_base.x(), axis_base.y()) > kAxisTolerance) return fail("an axis not along the base z axis", i);
    const Vector3d z_body = R.transpose() * ez;  // the base z axis in body i's frame (= +- the joint axis)
    const Vector3d l = i < m.n ? m.X_tree[i + 1].p : Vector3d(f.X_body.R * ee.offset + f.X_body.p);
    const BodyInertia& in = m.inertia[i];
    cumulative += in.mass;
    const double w = project_normal(l * (cumulative / M) - in.com * (in.mass / M), z_body).norm();
    sum += w;
    longest = std::max(longest, w);
  }
  vw.w0_base = mount.head<2>();
  vw.r_max = sum;
  vw.r_min = std::max(0.0, 2.0 * longest - sum);
  return true;
}

}  // namespace capture::spatial
