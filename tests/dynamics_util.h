// Test helpers on top of the core dynamics: a random robot at a random
// state with kinematics and dynamics computed, and an open-loop RK4 step.
#pragma once

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "tests/test_util.h"

namespace capture::test {

struct RandomCase {
  Model m;
  Workspace ws;
  VecX pos, vel;
};

/// Random n-link robot at a random state; forward_kinematics and
/// compute_dynamics already run.
inline RandomCase random_case(int n, std::mt19937& rng, double vscale = 1.0) {
  RandomCase c{random_model(n, rng), {}, {}, {}};
  c.ws = make_workspace(c.m);
  random_state(c.m, rng, c.pos, c.vel, vscale);
  forward_kinematics(c.m, c.ws, c.pos, c.vel);
  compute_dynamics(c.m, c.ws);
  return c;
}

/// One classical RK4 step of the free-floating system under constant joint
/// torques tau (dim n), independent of the simulator's loop.
inline void rk4_step(const Model& m, Workspace& ws, const VecX& tau, double dt, VecX& p, VecX& v) {
  auto f = [&](const VecX& pp, const VecX& vv, VecX& op, VecX& ov) {
    forward_kinematics(m, ws, pp, vv);
    compute_dynamics(m, ws);
    op = vv;
    ov = forward_dynamics(m, ws, tau);
  };
  VecX k1p, k1v, k2p, k2v, k3p, k3v, k4p, k4v;
  f(p, v, k1p, k1v);
  f(p + 0.5 * dt * k1p, v + 0.5 * dt * k1v, k2p, k2v);
  f(p + 0.5 * dt * k2p, v + 0.5 * dt * k2v, k3p, k3v);
  f(p + dt * k3p, v + dt * k3v, k4p, k4v);
  p += dt / 6 * (k1p + 2 * k2p + 2 * k3p + k4p);
  v += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
}

}  // namespace capture::test
