#include "core/planar/scenario.h"

#include <cmath>
#include <numbers>

namespace capture {

Scenario paper_case(double heading_deg, CaptureMethod method, SolverKind solver) {
  Scenario s;
  s.name = "paper";
  s.model = reference_robot();
  s.initial.q.resize(3);
  s.initial.q << std::numbers::pi / 2, -std::numbers::pi / 2, -std::numbers::pi / 2;
  s.initial.qd = VecX::Zero(3);
  s.target.heading = heading_deg * std::numbers::pi / 180.0;
  s.target.speed = 0.1;
  s.target.position0_world = heading_deg == 0.0 ? Vector2d(0.65, 0.3) : Vector2d(0.613604, -0.212132);
  s.capture.method = method;
  s.solver.kind = solver;
  s.sim.duration = 20.0;
  return s;
}

}  // namespace capture
