#include "core/spatial/model.h"

namespace capture::spatial {

double SpatialModel::total_mass() const {
  double m = 0.0;
  for (const auto& b : inertia) m += b.mass;
  return m;
}

bool SpatialModel::has_losses() const {
  for (double d : damping)
    if (d != 0.0) return true;
  for (double f : friction)
    if (f != 0.0) return true;
  return false;
}

int SpatialModel::find_frame(const std::string& link) const {
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].name == link) return static_cast<int>(i);
  return -1;
}

}  // namespace capture::spatial
