// Shared helpers for the tests: random models and states, and a MuJoCo
// model of the same robot (MuJoCo is a test/benchmark dependency only).
#pragma once

#include <cstdio>
#include <random>
#include <string>

#include "core/planar/model.h"

namespace capture::test {

/// A random but well-conditioned robot with n links.
inline Model random_model(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Model m;
  m.base_mass = 50 + 100 * U(rng);
  m.base_inertia = 2 + 6 * U(rng);
  m.mount_base = {0.1 + 0.3 * U(rng), -0.2 + 0.4 * U(rng)};
  for (int i = 0; i < n; ++i) {
    LinkParams L;
    L.length = 0.3 + 0.9 * U(rng);
    L.mass = 2 + 10 * U(rng);
    L.com = L.length * (0.2 + 0.6 * U(rng));
    L.inertia = 0.05 + 0.8 * U(rng);
    m.links.push_back(L);
  }
  return m;
}

/// Random generalized position and velocity (dim nv).
inline void random_state(const Model& m, std::mt19937& rng, VecX& pos, VecX& vel, double vscale = 1.0) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  pos.resize(m.nv());
  vel.resize(m.nv());
  for (int i = 0; i < m.nv(); ++i) {
    pos[i] = (i < 2 ? 0.5 : 3.0) * U(rng);
    vel[i] = vscale * U(rng);
  }
}

/// MJCF of the same free-floating planar robot: two slide joints and a hinge
/// at the base CoM, then one hinge per link. Gravity off.
inline std::string mjcf(const Model& m, double dt = 1e-3) {
  auto f = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", v);
    return std::string(b);
  };
  std::string x = "<mujoco model=\"capture\"><compiler angle=\"radian\"/>"
                  "<option gravity=\"0 0 0\" integrator=\"RK4\" timestep=\"" + f(dt) + "\"/>"
                  "<worldbody><body name=\"base\" pos=\"0 0 0\">"
                  "<joint name=\"bx\" type=\"slide\" axis=\"1 0 0\"/><joint name=\"by\" type=\"slide\" axis=\"0 1 0\"/>"
                  "<joint name=\"bth\" type=\"hinge\" axis=\"0 0 1\"/>";
  x += "<inertial pos=\"0 0 0\" mass=\"" + f(m.base_mass) + "\" diaginertia=\"" + f(m.base_inertia) + " " +
       f(m.base_inertia) + " " + f(m.base_inertia) + "\"/>";
  std::string close;
  for (int i = 0; i < m.n(); ++i) {
    const LinkParams& L = m.links[i];
    const double px = i == 0 ? m.mount_base.x() : m.links[i - 1].length;
    const double py = i == 0 ? m.mount_base.y() : 0.0;
    x += "<body name=\"l" + std::to_string(i + 1) + "\" pos=\"" + f(px) + " " + f(py) + " 0\">";
    x += "<joint name=\"q" + std::to_string(i + 1) + "\" type=\"hinge\" axis=\"0 0 1\"/>";
    x += "<inertial pos=\"" + f(L.com) + " 0 0\" mass=\"" + f(L.mass) + "\" diaginertia=\"" + f(L.inertia) + " " +
         f(L.inertia) + " " + f(L.inertia) + "\"/>";
    close += "</body>";
  }
  x += close + "</body></worldbody></mujoco>";
  return x;
}

}  // namespace capture::test
