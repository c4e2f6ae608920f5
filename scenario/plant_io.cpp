// Scenario section `plant`. The rules are those of
// message Plant / BodyDeviation (proto/capture/v1/scenario.proto); the physics
// of applying a deviation and the consistency check live in
// core/uncertainty/plant.h.
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <set>
#include <tuple>
#include <string>

#include "core/uncertainty/plant.h"
#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"

namespace capture::io {
namespace {

using uncertainty::InertiaDeviation;

/// Upper caps of a deviation: mass_relative and inertia_relative at most kMaxRelative, |com_offset| per
/// axis at most kMaxOffset [m], the plant's mass at most kMaxMass [kg] and its principal moments at most
/// kMaxInertia [kg m^2]. Beyond them the plant is not a model error (and 1e308 would overflow to inf).
constexpr double kMaxRelative = 1000.0;
constexpr double kMaxOffset = 100.0;
constexpr double kMaxMass = 1e6;
constexpr double kMaxInertia = 1e6;

std::string g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

InertiaDeviation deviation(const v1::BodyDeviation& b) {
  InertiaDeviation d;
  if (b.has_mass_relative()) d.mass_relative = b.mass_relative();
  if (b.has_mass_offset()) d.mass_offset = b.mass_offset();
  if (b.has_com_offset()) d.com_offset = Eigen::Vector3d(b.com_offset().x(), b.com_offset().y(), b.com_offset().z());
  if (b.has_inertia_relative()) d.inertia_relative = b.inertia_relative();
  if (b.has_inertia_offset()) {
    const auto& o = b.inertia_offset();
    d.inertia_offset << o.ixx(), o.ixy(), o.ixz(), o.ixy(), o.iyy(), o.iyz(), o.ixz(), o.iyz(), o.izz();
  }
  return d;
}

/// Planar body index: 0 the base, i the link i (1..n); -1 if not a body name.
int planar_body(const std::string& name, int n) {
  if (name == "base") return 0;
  const std::string prefix = "link_";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  int i = 0;
  for (std::size_t k = prefix.size(); k < name.size(); ++k) {
    const char ch = name[k];
    if (ch < '0' || ch > '9' || (k == prefix.size() && ch == '0') || i > 10000) return -1;
    i = 10 * i + (ch - '0');
  }
  return i >= 1 && i <= n ? i : -1;
}

/// URDF body index of a link name: the body whose own link it is; -1 if none.
int spatial_body(const spatial::SpatialModel& m, const std::string& name) {
  for (int i = 0; i <= m.n; ++i)
    if (m.body_names[i] == name) return i;
  return -1;
}

spatial::BodyInertia nominal_spatial(const spatial::SpatialModel& m, int body) { return m.inertia[body]; }

uncertainty::PlanarBody nominal_planar(const Model& m, int body) {
  if (body == 0) return {m.base_mass, 0.0, m.base_inertia};
  const LinkParams& L = m.links[body - 1];
  return {L.mass, L.com, L.inertia};
}

void set_planar(Model& m, int body, const uncertainty::PlanarBody& p) {
  if (body == 0) {
    m.base_mass = p.mass;
    m.base_inertia = p.inertia;
    return;
  }
  LinkParams& L = m.links[body - 1];
  L.mass = p.mass;
  L.com = p.com_x;
  L.inertia = p.inertia;
}

}  // namespace

void validate_plant(const v1::Scenario& s, const RobotView& robot, std::vector<FieldError>& out) {
  if (!s.has_plant()) return;
  {
    std::set<std::string> joints;
    const auto& losses = s.plant().joint_losses();
    for (int k = 0; k < losses.size(); ++k) {
      const v1::JointLossDeviation& j = losses[k];
      const std::string f = "plant.joint_losses[" + std::to_string(k) + "]";
      if (!robot.spatial) {
        out.push_back({f, "URDF robots only (a planar robot has no joint losses)"});
        continue;
      }
      if (j.joint().empty()) {
        out.push_back({f + ".joint", "required: a moving joint of the URDF"});
      } else if (!joints.insert(j.joint()).second) {
        out.push_back({f + ".joint", "'" + j.joint() + "' is listed more than once (each joint at most once)"});
      } else if (robot.model) {
        const auto& names = robot.model->joint_names;
        if (std::find(names.begin() + 1, names.end(), j.joint()) == names.end())
          out.push_back({f + ".joint", "'" + j.joint() + "' is not a moving joint of the URDF robot '" + robot.model->name + "'"});
      }
      for (const auto& [has, v, name] : {std::tuple{j.has_damping(), j.damping(), ".damping"},
                                         std::tuple{j.has_friction(), j.friction(), ".friction"}})
        if (has && !(std::isfinite(v) && v >= 0.0))
          out.push_back({f + name, "must be a finite number >= 0 (a loss takes energy out), got " + g(v)});
    }
  }
  const auto& bodies = s.plant().bodies();
  std::set<std::string> seen;
  for (int k = 0; k < bodies.size(); ++k) {
    const v1::BodyDeviation& b = bodies[k];
    const std::string f = "plant.bodies[" + std::to_string(k) + "]";
    auto add = [&](const std::string& field, const std::string& rule) { out.push_back({f + field, rule}); };
    // Which body.
    int body = -1;
    bool known = false;  // the robot is known enough to check the deviation against it
    if (b.body().empty()) {
      add(".body", "required: \"base\" or \"link_1\"..\"link_n\" (planar), a URDF link name (URDF robots)");
    } else if (!seen.insert(b.body()).second) {
      add(".body", "'" + b.body() + "' is listed more than once (each body at most once)");
    } else if (!robot.spatial) {
      body = planar_body(b.body(), robot.n);
      if (body < 0)
        add(".body", "'" + b.body() + "' is not a body of the planar robot: \"base\" or \"link_1\"..\"link_" +
                         std::to_string(robot.n) + "\"");
      else
        known = robot.n >= 1;
    } else if (robot.model) {
      const spatial::SpatialModel& m = *robot.model;
      body = spatial_body(m, b.body());
      if (body < 0) {
        const int f_index = m.find_frame(b.body());
        if (f_index >= 0)
          add(".body", "link '" + b.body() + "' is fixed to body '" + m.body_names[m.frames[f_index].body] +
                           "' (merged by a fixed joint): give the deviation of '" +
                           m.body_names[m.frames[f_index].body] + "', the merged body");
        else
          add(".body", "'" + b.body() + "' is not a link of the URDF robot '" + m.name + "' (the root link '" +
                           m.body_names[0] + "' is the base)");
      } else {
        known = true;
      }
    }
    // The fields by themselves.
    bool fields_ok = true;
    auto finite = [&](bool has, double v, const char* field) {
      if (has && !std::isfinite(v)) {
        add(field, "must be finite, got " + g(v));
        fields_ok = false;
      }
    };
    finite(b.has_mass_relative(), b.mass_relative(), ".mass_relative");
    finite(b.has_mass_offset(), b.mass_offset(), ".mass_offset");
    finite(b.has_inertia_relative(), b.inertia_relative(), ".inertia_relative");
    if (b.has_mass_relative() && std::isfinite(b.mass_relative()) && !(b.mass_relative() > -1.0)) {
      add(".mass_relative", "must be > -1 (plant mass = nominal (1 + mass_relative)), got " + g(b.mass_relative()));
      fields_ok = false;
    }
    // Caps: a plant 1000 times the model, or 100 m off, is no longer a model error (and 1e308 would overflow).
    if (b.has_mass_relative() && std::isfinite(b.mass_relative()) && b.mass_relative() > kMaxRelative) {
      add(".mass_relative", "must be <= " + g(kMaxRelative) + " (a plant " + g(kMaxRelative + 1) +
                                " times the model is not a model error), got " + g(b.mass_relative()));
      fields_ok = false;
    }
    if (b.has_inertia_relative() && std::isfinite(b.inertia_relative()) && b.inertia_relative() > kMaxRelative) {
      add(".inertia_relative", "must be <= " + g(kMaxRelative) + " (a plant " + g(kMaxRelative + 1) +
                                   " times the model is not a model error), got " + g(b.inertia_relative()));
      fields_ok = false;
    }
    if (b.has_inertia_relative() && std::isfinite(b.inertia_relative()) && !(b.inertia_relative() > -1.0)) {
      add(".inertia_relative",
          "must be > -1 (plant inertia = nominal (1 + inertia_relative)), got " + g(b.inertia_relative()));
      fields_ok = false;
    }
    if (b.has_com_offset()) {
      const auto& c = b.com_offset();
      const double v[3] = {c.x(), c.y(), c.z()};
      const char* axis[3] = {".com_offset.x", ".com_offset.y", ".com_offset.z"};
      for (int i = 0; i < 3; ++i) finite(true, v[i], axis[i]);
      for (int i = 0; i < 3; ++i)
        if (std::isfinite(v[i]) && std::abs(v[i]) > kMaxOffset) {
          add(axis[i], "must be within +-" + g(kMaxOffset) + " m, got " + g(v[i]));
          fields_ok = false;
        }
      if (!robot.spatial && body == 0) {
        add(".com_offset", "not allowed on the planar base (its pose is its centre of mass)");
        fields_ok = false;
      } else if (!robot.spatial && (c.y() != 0.0 || c.z() != 0.0)) {
        add(".com_offset", "planar links: x along the link only (y = z = 0), got y = " + g(c.y()) + ", z = " + g(c.z()));
        fields_ok = false;
      }
    }
    if (b.has_inertia_offset()) {
      const auto& o = b.inertia_offset();
      const double v[6] = {o.ixx(), o.iyy(), o.izz(), o.ixy(), o.ixz(), o.iyz()};
      const char* name[6] = {".ixx", ".iyy", ".izz", ".ixy", ".ixz", ".iyz"};
      for (int i = 0; i < 6; ++i) finite(true, v[i], (".inertia_offset" + std::string(name[i])).c_str());
      if (!robot.spatial && (o.ixx() != 0.0 || o.iyy() != 0.0 || o.ixy() != 0.0 || o.ixz() != 0.0 || o.iyz() != 0.0)) {
        add(".inertia_offset", "planar robots: izz only (ixx, iyy, ixy, ixz, iyz must be 0)");
        fields_ok = false;
      }
    }
    if (!known || !fields_ok) continue;
    // The plant body that results.
    const InertiaDeviation d = deviation(b);
    if (!robot.spatial) {
      // validate() only calls with a planar robot of n links; the nominal values are the scenario's.
      const auto& r = s.robot();
      uncertainty::PlanarBody nom;
      if (body == 0) {
        nom = {r.base().mass(), 0.0, r.base().inertia()};
      } else {
        const auto& L = r.links(body - 1);
        nom = {L.mass(), L.com(), L.inertia()};
      }
      const uncertainty::PlanarBody p = uncertainty::apply_deviation(nom, d);
      if (!(p.mass > 0.0 && p.mass <= kMaxMass))
        add(".mass_offset", "the plant mass must stay > 0 and at most " + g(kMaxMass) + " kg: nominal " + g(nom.mass) +
                                " kg gives " + g(p.mass) + " kg");
      if (!(p.inertia > 0.0 && p.inertia <= kMaxInertia))
        add(".inertia_offset.izz", "the plant inertia must stay > 0 and at most " + g(kMaxInertia) + " kg m^2: nominal " +
                                       g(nom.inertia) + " kg m^2 gives " + g(p.inertia) + " kg m^2");
    } else {
      const spatial::BodyInertia p = uncertainty::apply_deviation(nominal_spatial(*robot.model, body), d);
      if (!(p.mass > 0.0 && p.mass <= kMaxMass))
        add(".mass_offset", "the plant mass of body '" + b.body() + "' must stay > 0 and at most " + g(kMaxMass) +
                                " kg: nominal " +
                                g(robot.model->inertia[body].mass) + " kg gives " + g(p.mass) + " kg");
      const uncertainty::InertiaConsistency c = uncertainty::check_inertia(p.I_com);
      const std::string moments = "principal moments " + g(c.moments[0]) + ", " + g(c.moments[1]) + ", " +
                                  g(c.moments[2]) + " kg m^2";
      if (c.check == uncertainty::InertiaCheck::kNotPositiveDefinite)
        add(".inertia_offset", "the plant inertia of body '" + b.body() + "' is not positive definite (" + moments + ")");
      else if (c.check == uncertainty::InertiaCheck::kTriangle)
        add(".inertia_offset", "the plant inertia of body '" + b.body() +
                                   "' breaks the triangle inequality I1 + I2 >= I3 (" + moments + ")");
      else if (c.check == uncertainty::InertiaCheck::kNotFinite)
        add(".inertia_offset", "the plant inertia of body '" + b.body() + "' is not finite");
      else if (!(c.moments.maxCoeff() <= kMaxInertia))
        add(".inertia_offset", "the plant inertia of body '" + b.body() + "' must stay within " + g(kMaxInertia) +
                                   " kg m^2 (" + moments + ")");
    }
  }
}

bool to_plant(const v1::Scenario& s, const Model& nominal, Model& plant) {
  plant = nominal;
  if (!s.has_plant() || s.plant().bodies_size() == 0) return false;
  for (const v1::BodyDeviation& b : s.plant().bodies()) {
    const int body = planar_body(b.body(), nominal.n());
    if (body < 0) continue;  // validated
    set_planar(plant, body, uncertainty::apply_deviation(nominal_planar(nominal, body), deviation(b)));
  }
  return true;
}

bool to_plant(const v1::Scenario& s, const spatial::SpatialModel& nominal, spatial::SpatialModel& plant) {
  plant = nominal;
  if (!s.has_plant() || (s.plant().bodies_size() == 0 && s.plant().joint_losses_size() == 0)) return false;
  for (const v1::BodyDeviation& b : s.plant().bodies()) {
    const int body = spatial_body(nominal, b.body());
    if (body < 0) continue;  // validated
    plant.inertia[body] = uncertainty::apply_deviation(nominal.inertia[body], deviation(b));
  }
  if (s.plant().joint_losses_size() > 0) {
    const std::size_t size = static_cast<std::size_t>(nominal.n) + 1;
    if (plant.damping.empty()) plant.damping.assign(size, 0.0);
    if (plant.friction.empty()) plant.friction.assign(size, 0.0);
    for (const v1::JointLossDeviation& j : s.plant().joint_losses()) {
      for (int i = 1; i <= nominal.n; ++i) {
        if (nominal.joint_names[static_cast<std::size_t>(i)] != j.joint()) continue;
        if (j.has_damping()) plant.damping[static_cast<std::size_t>(i)] = j.damping();
        if (j.has_friction()) plant.friction[static_cast<std::size_t>(i)] = j.friction();
      }
    }
    if (!plant.has_losses()) {  // a lossless plant runs the lossless code path
      plant.damping.clear();
      plant.friction.clear();
    }
  }
  return true;
}

}  // namespace capture::io
