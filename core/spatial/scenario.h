// A validated spatial scenario, as the core runs it: the model of a URDF
// robot, its initial state, the end-effector point, the open-loop joint
// torques and the integration options. Built by scenario/ (to_spatial);
// the core never sees protobuf or URDF.
#pragma once

#include <string>
#include <vector>

#include "core/planar/scenario.h"
#include "core/spatial/model.h"

namespace capture::spatial {

/// tau = offset + amplitude sin(2 pi frequency t + phase), per moving joint.
struct JointTorqueProfile {
  double offset = 0.0;     ///< [N m] or [N]
  double amplitude = 0.0;  ///< [N m] or [N]
  double frequency = 0.0;  ///< [Hz]
  double phase = 0.0;      ///< [rad]
  double at(double t) const;
};

struct SpatialScenario {
  std::string name;
  SpatialModel model;
  VecQ q0;                       ///< nq = 7 + n (model.h conventions; quaternion unit)
  VecV v0;                       ///< nv = 6 + n
  int ee_frame = 0;              ///< index into model.frames
  Vector3d ee_offset = Vector3d::Zero();      ///< [m] in that frame
  Matrix3d ee_rotation = Matrix3d::Identity(); ///< end-effector frame in that frame (kept for POSE tasks)
  std::vector<JointTorqueProfile> torques;    ///< n: the OPEN_LOOP torques
  SimOptions sim;                ///< dt, duration, output_rate, realtime_factor (control_rate unused)
};

}  // namespace capture::spatial
