#include "core/planar/model.h"

namespace capture {

double Model::total_mass() const {
  double m = base_mass;
  for (const auto& l : links) m += l.mass;
  return m;
}

Model reference_robot() {
  Model m;
  m.base_mass = 100.0;
  m.base_inertia = 4.1667;
  m.mount_base = {0.25, 0.0};
  m.links.assign(3, LinkParams{1.0, 10.0, 0.5, 0.8354, {}});
  return m;
}

}  // namespace capture
