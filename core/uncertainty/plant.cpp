// applying one body's deviations and the consistency check (plant.h).
#include "core/uncertainty/plant.h"

#include <Eigen/Eigenvalues>

namespace capture::uncertainty {

double deviated_mass(double mass, const InertiaDeviation& d) { return mass * (1.0 + d.mass_relative) + d.mass_offset; }

Eigen::Matrix3d deviated_inertia(const Eigen::Matrix3d& I_com, const InertiaDeviation& d) {
  const Eigen::Matrix3d off = 0.5 * (d.inertia_offset + d.inertia_offset.transpose());
  return I_com * (1.0 + d.inertia_relative) + off;
}

spatial::BodyInertia apply_deviation(const spatial::BodyInertia& nominal, const InertiaDeviation& d) {
  spatial::BodyInertia p;
  p.mass = deviated_mass(nominal.mass, d);
  p.com = nominal.com + d.com_offset;
  p.I_com = deviated_inertia(nominal.I_com, d);
  return p;
}

PlanarBody apply_deviation(const PlanarBody& nominal, const InertiaDeviation& d) {
  PlanarBody p;
  p.mass = deviated_mass(nominal.mass, d);
  p.com_x = nominal.com_x + d.com_offset.x();
  p.inertia = nominal.inertia * (1.0 + d.inertia_relative) + d.inertia_offset(2, 2);
  return p;
}

InertiaConsistency check_inertia(const Eigen::Matrix3d& I) {
  InertiaConsistency r;
  if (!I.allFinite()) {
    r.check = InertiaCheck::kNotFinite;
    return r;
  }
  const Eigen::Matrix3d S = 0.5 * (I + I.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S, Eigen::EigenvaluesOnly);
  r.moments = es.eigenvalues();  // ascending
  if (!(r.moments[0] > 0.0)) {
    r.check = InertiaCheck::kNotPositiveDefinite;
    return r;
  }
  const double tol = kTriangleTolerance * r.moments.sum();
  if (r.moments[0] + r.moments[1] < r.moments[2] - tol) r.check = InertiaCheck::kTriangle;
  return r;
}

}  // namespace capture::uncertainty
