// libFuzzer: URDF text -> SpatialModel (urdf/urdf_loader.h). Any input must
// give either a rejection listing at least one named error, or a model that
// keeps the SpatialModel invariants (core/spatial/model.h): n <= kMaxJoints,
// per-body arrays of n + 1, parent[i] < i, masses > 0, finite numbers, unit
// axes, frames on existing bodies. No crash, no sanitizer report, nothing
// unbounded (depth, size).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "urdf/urdf_loader.h"

namespace {

using namespace capture::spatial;

bool finite(const Placement& x) { return x.R.allFinite() && x.p.allFinite(); }

bool model_ok(const SpatialModel& m) {
  const std::size_t nb = static_cast<std::size_t>(m.n) + 1;
  if (m.n < 0 || m.n > kMaxJoints) return false;
  if (m.parent.size() != nb || m.inertia.size() != nb || m.body_names.size() != nb || m.joint_names.size() != nb ||
      m.joint_type.size() != nb || m.X_tree.size() != nb || m.axis.size() != nb || m.limits.size() != nb)
    return false;
  if (m.parent[0] != -1 || m.frames.size() < nb) return false;
  for (int i = 0; i <= m.n; ++i) {
    const BodyInertia& b = m.inertia[i];
    if (!(b.mass > 0.0) || !std::isfinite(b.mass) || !b.com.allFinite() || !b.I_com.allFinite()) return false;
    if (!(b.I_com - b.I_com.transpose()).isZero(0.0)) return false;
    if (i == 0) continue;
    if (m.parent[i] < 0 || m.parent[i] >= i) return false;
    if (!finite(m.X_tree[i]) || std::abs(m.axis[i].norm() - 1.0) > 1e-12) return false;
    if (m.limits[i].lower > m.limits[i].upper || m.limits[i].velocity < 0 || m.limits[i].effort < 0) return false;
  }
  for (const Frame& f : m.frames)
    if (f.body < 0 || f.body > m.n || !finite(f.X_body)) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  SpatialModel m;
  std::vector<capture::urdf_io::UrdfError> errors;
  if (!capture::urdf_io::load_urdf(text, m, errors)) {
    if (errors.empty()) __builtin_trap();  // a rejection must say why
    for (const auto& e : errors)
      if (e.element.empty() || e.rule.empty()) __builtin_trap();
    return 0;
  }
  if (!errors.empty() || !model_ok(m)) __builtin_trap();
  return 0;
}
