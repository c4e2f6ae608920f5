// the plant is not the model. One body's deviations of the true
// robot (the plant, which RK4 integrates) from the nominal robot (the model
// the controller plans and solves on), and the physics of applying them
// (proto/capture/v1/scenario.proto: Plant, BodyDeviation; docs/uncertainty.md).
// Eigen only: scenario/plant_io.cpp fills InertiaDeviation from protobuf.
#pragma once

#include <Eigen/Core>

#include "core/spatial/model.h"

namespace capture::uncertainty {

/// One body's deviations, applied in this order: mass_relative, mass_offset;
/// com_offset; inertia_relative, inertia_offset. Absent fields are zero.
/// The plant's rotational inertia is about the plant's centre of mass: the
/// deviation describes that tensor directly (no parallel-axis term).
struct InertiaDeviation {
  double mass_relative = 0.0;                                   ///< [-] m_p = m (1 + mass_relative) ...
  double mass_offset = 0.0;                                     ///< [kg] ... + mass_offset
  Eigen::Vector3d com_offset = Eigen::Vector3d::Zero();         ///< [m] c_p = c + com_offset, body frame
  double inertia_relative = 0.0;                                ///< [-] I_p = I (1 + inertia_relative) ...
  Eigen::Matrix3d inertia_offset = Eigen::Matrix3d::Zero();     ///< [kg m^2] ... + inertia_offset (symmetric)
};

/// The plant mass [kg] of a body of nominal mass `mass`.
double deviated_mass(double mass, const InertiaDeviation& d);
/// The plant's rotational inertia [kg m^2] about its CoM from the nominal one.
Eigen::Matrix3d deviated_inertia(const Eigen::Matrix3d& I_com, const InertiaDeviation& d);
/// A spatial body's plant inertia (mass, CoM, rotational inertia about the CoM).
spatial::BodyInertia apply_deviation(const spatial::BodyInertia& nominal, const InertiaDeviation& d);

/// Planar bodies: mass, CoM along the link's x axis (com_x, links only) and
/// the inertia about the CoM normal to the plane (izz). Uses com_offset.x()
/// and inertia_offset(2, 2) only (validation refuses the other components).
struct PlanarBody {
  double mass = 0.0;     ///< [kg]
  double com_x = 0.0;    ///< [m] along the link from its joint (the base: unused, 0)
  double inertia = 0.0;  ///< [kg m^2] izz about the CoM
};
PlanarBody apply_deviation(const PlanarBody& nominal, const InertiaDeviation& d);

/// Physical consistency of a rigid body's rotational inertia about its CoM.
enum class InertiaCheck {
  kOk,
  kNotFinite,            ///< a non-finite entry
  kNotPositiveDefinite,  ///< the smallest principal moment <= 0
  kTriangle,             ///< a principal moment exceeds the sum of the other two
};
struct InertiaConsistency {
  InertiaCheck check = InertiaCheck::kOk;
  Eigen::Vector3d moments = Eigen::Vector3d::Zero();  ///< [kg m^2] principal moments, ascending
};
/// Checks I (symmetrised): positive definite, and I1 + I2 >= I3 for the
/// ascending principal moments up to a relative round-off of
/// kTriangleTolerance * trace (a thin rod's I1 = 0, I2 = I3 is the edge case,
/// but then the tensor is not positive definite anyway).
inline constexpr double kTriangleTolerance = 1e-12;
InertiaConsistency check_inertia(const Eigen::Matrix3d& I);

}  // namespace capture::uncertainty
