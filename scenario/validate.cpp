// Validation of capture.v1.Scenario: every field, path-named errors.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>

#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"
#include "core/planar/ik.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/plan3d.h"
#include "core/spatial/reach.h"
#include "core/uncertainty/plant.h"
#include "urdf/urdf_loader.h"

namespace capture::io {
namespace {

/// [-] PARAMETRIC: |qx|, |qy| of the (normalised) initial base quaternion above this is not a rotation about z
/// (the simulator's kPlanarBaseTolerance, core/spatial/simulator.cpp).
constexpr double kPlanarBaseTolerance = 1e-9;
/// [rad/s] cap on |target.angular_velocity| (docs/spatial.md, "The caps"): below the
/// natural frequency sqrt(kp_rot) = 2.8 rad/s of the default rotation gains, so
/// the capture law can follow the grasp frame; tumbling debris and failed
/// satellites turn at a few degrees per second (0.05 rad/s), far under it.
constexpr double kMaxTargetAngularVelocity = 1.0;
/// [m] cap on |target.grasp.position|: with |omega| <= 1 rad/s the grasp
/// point's speed from the spin, |omega x R r_g|, stays within the 100 m/s that
/// target.velocity allows.
constexpr double kMaxGraspOffset = 100.0;

std::string num(double v) {
  std::string s;
  append_double(s, v);
  return s;
}

/// RK4 is stable on qd' = -rate qd for dt * rate < 2.785; the margin keeps the losses' transient accurate too.
constexpr double kMaxLossRateSteps = 2.0;

class Checker {
 public:
  std::vector<FieldError> errors;
  std::vector<FieldError> warnings;  ///< what loading assumed (the scenario stays valid)
  void add(const std::string& field, const std::string& rule) { errors.push_back({field, rule}); }
  bool finite(const std::string& f, double v) {
    if (std::isfinite(v)) return true;
    add(f, "must be a finite number, got " + num(v));
    return false;
  }
  void positive(const std::string& f, double v) {
    if (finite(f, v) && !(v > 0)) add(f, "must be > 0, got " + num(v));
  }
  void non_negative(const std::string& f, double v) {
    if (finite(f, v) && !(v >= 0)) add(f, "must be >= 0, got " + num(v));
  }
  void range(const std::string& f, double v, double lo, double hi, const char* unit) {
    if (finite(f, v) && !(v >= lo && v <= hi))
      add(f, "must be within [" + num(lo) + ", " + num(hi) + "] " + unit + ", got " + num(v));
  }
};

/// True if period (1/rate) is a whole multiple of dt, within rounding.
bool whole_multiple(double rate, double dt) {
  const double k = 1.0 / (rate * dt);
  return k >= 1.0 - 1e-9 && std::abs(k - std::round(k)) <= 1e-6 * k;
}


void vec3(Checker& c, const std::string& f, const v1::Vec3& v) {
  c.finite(f + ".x", v.x());
  c.finite(f + ".y", v.y());
  c.finite(f + ".z", v.z());
}

/// Absent (all 0): the identity. Else unit within 1e-6 (then normalised by to_spatial).
void quaternion(Checker& c, const std::string& f, const v1::Quaternion& q) {
  // Every component is checked (each error named), not only up to the first bad one.
  bool ok = c.finite(f + ".w", q.w());
  ok = c.finite(f + ".x", q.x()) && ok;
  ok = c.finite(f + ".y", q.y()) && ok;
  ok = c.finite(f + ".z", q.z()) && ok;
  if (!ok) return;
  const double norm = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (norm != 0.0 && std::abs(norm - 1.0) > 1e-6)
    c.add(f, "must be a unit quaternion (w, x, y, z) within 1e-6, got |q| = " + num(norm));
}

/// target.inertial: a rigid body's mass properties.
void target_inertial(Checker& c, const v1::TargetInertial& in) {
  constexpr double kMaxTargetMass = 1e6;  // [kg]
  const std::string f = "target.inertial";
  if (c.finite(f + ".mass", in.mass()) && !(in.mass() > 0.0 && in.mass() <= kMaxTargetMass))
    c.add(f + ".mass", "must be > 0 and at most " + num(kMaxTargetMass) + " kg, got " + num(in.mass()));
  vec3(c, f + ".com", in.com());
  const Vector3d com(in.com().x(), in.com().y(), in.com().z());
  if (com.allFinite() && com.norm() > kMaxGraspOffset)
    c.add(f + ".com", "|com| must be at most " + num(kMaxGraspOffset) + " m (from the target's body origin), got " +
                          num(com.norm()));
  const v1::SymmetricInertia& J = in.inertia();
  bool ok = true;
  for (const auto& [name, v] : {std::pair{".inertia.ixx", J.ixx()}, {".inertia.iyy", J.iyy()}, {".inertia.izz", J.izz()},
                                {".inertia.ixy", J.ixy()}, {".inertia.ixz", J.ixz()}, {".inertia.iyz", J.iyz()}})
    ok = c.finite(f + name, v) && ok;
  if (!ok) return;
  Eigen::Matrix3d I;
  I << J.ixx(), J.ixy(), J.ixz(), J.ixy(), J.iyy(), J.iyz(), J.ixz(), J.iyz(), J.izz();
  const uncertainty::InertiaConsistency k = uncertainty::check_inertia(I);
  const std::string moments =
      "principal moments " + num(k.moments[0]) + ", " + num(k.moments[1]) + ", " + num(k.moments[2]) + " kg m^2";
  if (k.check == uncertainty::InertiaCheck::kNotPositiveDefinite)
    c.add(f + ".inertia", "must be positive definite, got " + moments);
  else if (k.check == uncertainty::InertiaCheck::kTriangle)
    c.add(f + ".inertia", "its principal moments must meet the triangle inequality I1 + I2 >= I3, got " + moments);
  else if (k.check == uncertainty::InertiaCheck::kNotFinite)
    c.add(f + ".inertia", "must be finite");
}

/// The capture gains, tolerances, hold, start blend, |xdd| bound and hold
/// bands: the same rules for both engines.
void capture_options(const v1::Scenario& s, Checker& c) {
  const auto& cap = s.capture();
  if (cap.has_kp()) c.positive("capture.kp", cap.kp());
  if (cap.has_kd()) c.positive("capture.kd", cap.kd());
  if (cap.has_position_tolerance()) c.positive("capture.position_tolerance", cap.position_tolerance());
  if (cap.has_velocity_tolerance()) c.positive("capture.velocity_tolerance", cap.velocity_tolerance());
  if (cap.has_hold()) c.non_negative("capture.hold", cap.hold());
  if (cap.has_path_kp()) c.non_negative("capture.path_kp", cap.path_kp());
  if (cap.has_path_kd()) c.non_negative("capture.path_kd", cap.path_kd());
  // >= 0, and a non-zero value only for FREE_SHAPE. True if the value passed.
  auto free_shape_option = [&](const std::string& f, double v, const char* why) {
    const std::size_t before = c.errors.size();
    c.non_negative(f, v);
    if (c.errors.size() == before && v > 0 && cap.method() == v1::Capture::PARAMETRIC)
      c.add(f, std::string("applies to FREE_SHAPE only (") + why + "), got " + num(v));
    return c.errors.size() == before;
  };
  if (cap.has_start_blend() &&
      free_shape_option("capture.start_blend", cap.start_blend(), "the PARAMETRIC profile already starts at sdd = 0")) {
    const double blend_dt = s.sim().has_dt() ? s.sim().dt() : SimOptions{}.dt;
    if (std::isfinite(s.sim().duration()) && cap.start_blend() > s.sim().duration())
      c.add("capture.start_blend", "must be <= sim.duration (" + num(s.sim().duration()) + " s), got " + num(cap.start_blend()));
    else if (cap.start_blend() > 0 && std::isfinite(blend_dt) && cap.start_blend() < blend_dt)
      c.add("capture.start_blend", "must be 0 (off) or >= sim.dt (" + num(blend_dt) + " s), got " + num(cap.start_blend()));
  }
  if (cap.has_max_ee_acceleration())
    free_shape_option("capture.max_ee_acceleration", cap.max_ee_acceleration(), "the PARAMETRIC planner checks the reach");
  // Hold band: > 0 and no tighter than the tolerance that captured (else the
  // capture state itself would count as lost). Default: twice the tolerance.
  auto band = [&](const char* f, bool has, double v, const char* tol_f, double tol, const char* unit) {
    if (!has || !c.finite(f, v)) return;
    if (!(v > 0)) c.add(f, "must be > 0, got " + num(v));
    else if (std::isfinite(tol) && tol > 0 && v < tol)
      c.add(f, std::string("must be >= ") + tol_f + " (" + num(tol) + " " + unit + "), got " + num(v));
  };
  band("capture.hold_position_band", cap.has_hold_position_band(), cap.hold_position_band(), "capture.position_tolerance",
       cap.has_position_tolerance() ? cap.position_tolerance() : CaptureOptions{}.position_tolerance, "m");
  band("capture.hold_velocity_band", cap.has_hold_velocity_band(), cap.hold_velocity_band(), "capture.velocity_tolerance",
       cap.has_velocity_tolerance() ? cap.velocity_tolerance() : CaptureOptions{}.velocity_tolerance, "m/s");
  // The orientation part (POSE tasks of URDF robots; whether the
  // field applies is checked by the caller: rotation_fields).
  if (cap.has_kp_rot()) c.positive("capture.kp_rot", cap.kp_rot());
  if (cap.has_kd_rot()) c.positive("capture.kd_rot", cap.kd_rot());
  if (cap.has_orientation_tolerance()) c.positive("capture.orientation_tolerance", cap.orientation_tolerance());
  if (cap.has_angular_velocity_tolerance())
    c.positive("capture.angular_velocity_tolerance", cap.angular_velocity_tolerance());
  band("capture.hold_orientation_band", cap.has_hold_orientation_band(), cap.hold_orientation_band(),
       "capture.orientation_tolerance",
       cap.has_orientation_tolerance() ? cap.orientation_tolerance() : CaptureOptions{}.orientation_tolerance, "rad");
  band("capture.hold_angular_velocity_band", cap.has_hold_angular_velocity_band(), cap.hold_angular_velocity_band(),
       "capture.angular_velocity_tolerance",
       cap.has_angular_velocity_tolerance() ? cap.angular_velocity_tolerance() : CaptureOptions{}.angular_velocity_tolerance,
       "rad/s");
}

/// The names of the capture.* fields of the grasp that are set.
std::vector<const char*> grasp_fields(const v1::Capture& cap) {
  std::vector<const char*> set;
  for (const auto& [has, f] : {std::pair{cap.grasp_model() != v1::Capture::NONE, "capture.grasp_model"},
                               {cap.has_post_contact_damping(), "capture.post_contact_damping"},
                               {cap.has_grasp_max_force(), "capture.grasp_max_force"},
                               {cap.has_grasp_max_torque(), "capture.grasp_max_torque"},
                               {cap.has_compliance(), "capture.compliance"}})
    if (has) set.push_back(f);
  return set;
}

/// The names of the capture.* fields of the orientation part that are set.
std::vector<const char*> rotation_fields(const v1::Capture& cap) {
  std::vector<const char*> out;
  for (const auto& [has, f] : {std::pair{cap.has_kp_rot(), "capture.kp_rot"},
                               {cap.has_kd_rot(), "capture.kd_rot"},
                               {cap.has_orientation_tolerance(), "capture.orientation_tolerance"},
                               {cap.has_angular_velocity_tolerance(), "capture.angular_velocity_tolerance"},
                               {cap.has_hold_orientation_band(), "capture.hold_orientation_band"},
                               {cap.has_hold_angular_velocity_band(), "capture.hold_angular_velocity_band"}})
    if (has) out.push_back(f);
  return out;
}

/// The solver's weights and damping thresholds: the same rules for both engines.
void solver_options(const v1::Scenario& s, Checker& c) {
  const auto& sol = s.solver();
  if (sol.has_torque_weight()) c.non_negative("solver.torque_weight", sol.torque_weight());
  if (sol.has_force_weight()) c.non_negative("solver.force_weight", sol.force_weight());
  if (sol.kind() == v1::Solver::WEIGHTED && sol.has_torque_weight() && sol.has_force_weight() &&
      sol.torque_weight() == 0 && sol.force_weight() == 0)
    c.add("solver", "WEIGHTED needs a non-zero torque_weight or force_weight");
  if (sol.has_task_sigma_threshold()) c.positive("solver.task_sigma_threshold", sol.task_sigma_threshold());
  if (sol.has_task_damping()) c.positive("solver.task_damping", sol.task_damping());
  if (sol.has_reaction_sigma_threshold()) c.positive("solver.reaction_sigma_threshold", sol.reaction_sigma_threshold());
  if (sol.has_reaction_damping()) c.positive("solver.reaction_damping", sol.reaction_damping());
  if (sol.has_reaction_acceleration_ratio())
    c.non_negative("solver.reaction_acceleration_ratio", sol.reaction_acceleration_ratio());
}

/// solver.attitude_recovery, both engines (docs/solvers.md, docs/uncertainty.md "Attitude recovery in 3D").
void attitude_recovery_rules(const v1::Scenario& s, Checker& c) {
  const auto& sol = s.solver();
  if (!sol.has_attitude_recovery()) return;
  const auto& rec = sol.attitude_recovery();
  if (sol.kind() == v1::Solver::LS)
    c.add("solver.attitude_recovery", "not applicable to LS (it has no null-space term to steer the reaction): "
                                      "use LSE, LSEI or WEIGHTED");
  if (sol.kind() == v1::Solver::WEIGHTED && sol.has_torque_weight() && sol.torque_weight() == 0)
    c.add("solver.attitude_recovery", "needs a non-zero solver.torque_weight with WEIGHTED (the torque row carries T_d)");
  if (rec.has_k_omega()) c.positive("solver.attitude_recovery.k_omega", rec.k_omega());
  if (rec.has_k_theta()) c.non_negative("solver.attitude_recovery.k_theta", rec.k_theta());
  if (rec.has_max_torque()) c.positive("solver.attitude_recovery.max_torque", rec.max_torque());
}

/// The fields of a URDF robot's scenario that a planar one must not carry.
void planar_only_fields(const v1::Scenario& s, Checker& c) {
  if (s.robot().has_end_effector()) c.add("robot.end_effector", "applies to URDF robots only (robot.urdf)");
  if (s.robot().has_mount()) c.add("robot.mount", "applies to URDF robots only (robot.urdf)");
  if (s.robot().has_joint_losses()) c.add("robot.joint_losses", "applies to URDF robots only (robot.urdf)");
  const auto& in = s.initial_state();
  for (const auto& [has, f] : {std::pair{in.has_base_position(), "initial_state.base_position"},
                               {in.has_base_orientation(), "initial_state.base_orientation"},
                               {in.has_base_linear_velocity(), "initial_state.base_linear_velocity"},
                               {in.has_base_angular_velocity(), "initial_state.base_angular_velocity"}})
    if (has) c.add(f, "applies to URDF robots only (a planar robot uses initial_state.base and base_velocity)");
  if (s.has_open_loop()) c.add("open_loop", "applies to capture.method OPEN_LOOP of a URDF robot only");
  if (s.capture().method() == v1::Capture::OPEN_LOOP) c.add("capture.method", "OPEN_LOOP runs a URDF robot (robot.urdf)");
  // The spatial fields of the target, capture and solver.
  const auto& t = s.target();
  if (std::isfinite(t.position().z()) && t.position().z() != 0.0)
    c.add("target.position.z", "must be 0 for a planar robot (it moves in the x-y plane), got " + num(t.position().z()));
  else
    c.finite("target.position.z", t.position().z());
  if (t.has_velocity())
    c.add("target.velocity", "applies to URDF robots only (a planar robot's target uses target.heading and target.speed)");
  // The target as a rigid body, and the orientation part of capture.
  for (const auto& [has, f] : {std::pair{t.has_orientation(), "target.orientation"},
                               {t.has_angular_velocity(), "target.angular_velocity"},
                               {t.has_grasp(), "target.grasp"}})
    if (has) c.add(f, "applies to URDF robots only (a planar robot's target is a point on a straight line)");
  if (t.has_inertial())
    c.add("target.inertial", "applies to URDF robots only (a planar robot's target is a point on a straight line)");
  for (const char* f : rotation_fields(s.capture()))
    c.add(f, "applies to URDF robots only (capture.task POSE; a planar robot's task is the 2-D end-effector position)");
  if (s.capture().task() != v1::Capture::TASK_UNSPECIFIED)
    c.add("capture.task", "applies to URDF robots only (a planar robot's task is the 2-D end-effector position)");
  for (const char* f : grasp_fields(s.capture()))
    c.add(f, "applies to URDF robots only (the grasp welds a rigid target, target.inertial, to the end-effector link)");
  const auto& sol = s.solver();
  if (sol.reaction_axes() != v1::Solver::REACTION_AXES_UNSPECIFIED)
    c.add("solver.reaction_axes", "applies to URDF robots only (a planar robot's reaction is the z moment)");
  if (sol.has_length_scale())
    c.add("solver.length_scale", "applies to URDF robots only (it scales the rotation rows of a POSE task)");
  if (sol.joint_bounds_size() > 0)
    c.add("solver.joint_bounds", "applies to URDF robots only (a planar robot uses robot.links[i].limits)");
}

std::string method_name(v1::Capture::Method m) {
  return v1::Capture::Method_IsValid(m) ? v1::Capture::Method_Name(m) : std::to_string(static_cast<int>(m));
}

/// capture.grasp_model and its fields (URDF robots, closed loop; docs/capture.md "The grasp").
void grasp_rules(const v1::Scenario& s, Checker& c) {
  const auto& cap = s.capture();
  const int g = cap.grasp_model();
  if (!v1::Capture::GraspModel_IsValid(g)) {
    c.add("capture.grasp_model", "must be NONE, RIGID or COMPLIANT, got " + std::to_string(g));
    return;
  }
  if (g == v1::Capture::NONE) {
    for (const char* f : grasp_fields(cap))
      c.add(f, "applies to capture.grasp_model RIGID or COMPLIANT only, the grasp model is NONE (the default)");
    return;
  }
  const std::string name = v1::Capture::GraspModel_Name(static_cast<v1::Capture::GraspModel>(g));
  if (!s.target().has_inertial())
    c.add("capture.grasp_model", name + " needs target.inertial (the target's mass, centre of mass and inertia: the "
                                        "grasp's impulse or spring acts on them)");
  const auto& k = cap.compliance();
  if (g == v1::Capture::RIGID && cap.has_compliance())
    c.add("capture.compliance", "applies to capture.grasp_model COMPLIANT only, the grasp model is RIGID");
  if (g == v1::Capture::COMPLIANT) {
    if (!cap.has_compliance())
      c.add("capture.compliance", "is required with capture.grasp_model COMPLIANT (stiffness and damping per axis)");
    for (const auto& [f, v, strict] : {std::tuple{"capture.compliance.stiffness", &k.stiffness(), true},
                                       {"capture.compliance.damping", &k.damping(), false},
                                       {"capture.compliance.angular_stiffness", &k.angular_stiffness(), true},
                                       {"capture.compliance.angular_damping", &k.angular_damping(), false}}) {
      const std::string fs(f);
      for (const auto& [axis, x] : {std::pair{".x", v->x()}, {".y", v->y()}, {".z", v->z()}}) {
        if (strict)
          c.positive(fs + axis, x);
        else
          c.non_negative(fs + axis, x);
      }
    }
  }
  const double dt = s.sim().has_dt() ? s.sim().dt() : SimOptions{}.dt;
  if (cap.has_post_contact_damping()) {
    const double kd = cap.post_contact_damping();
    if (c.finite("capture.post_contact_damping", kd) && !(kd > 0.0 && kd * dt <= 1.0))
      c.add("capture.post_contact_damping", "must be > 0 and at most 1 / sim.dt (" + num(1.0 / dt) +
                                                " 1/s: RK4 on v' = -k_d v stays accurate), got " + num(kd));
  }
  if (cap.has_grasp_max_force()) c.positive("capture.grasp_max_force", cap.grasp_max_force());
  if (cap.has_grasp_max_torque()) c.positive("capture.grasp_max_torque", cap.grasp_max_torque());
}

/// COMPLIANT: omega dt and rate dt of the spring-damper at the initial configuration, each block named.
void compliant_stability(const v1::Scenario& s, Checker& c) {
  spatial::SpatialScenario sc;
  try {
    sc = to_spatial(s);
  } catch (const std::exception&) {
    return;  // the other rules name what is wrong
  }
  spatial::SpatialWorkspace ws(sc.model);
  const spatial::SpatialTarget& T = sc.target;
  spatial::RigidBodyState b;
  b.mass = T.inertial.mass;
  const Eigen::Matrix3d R0 = T.orientation0.toRotationMatrix();
  b.I_world = R0 * T.inertial.I_com_body * R0.transpose();
  b.com = T.line_point0();
  const Vector3d p_g = T.position0_world + R0 * T.grasp_position_body;
  const spatial::Matrix6d G = spatial::robot_inverse_inertia_at(sc.model, sc.q0, sc.ee_frame, sc.ee_offset, ws) +
                              spatial::body_inverse_inertia_at(b, p_g);
  const double dt = sc.sim.dt;
  const Eigen::Matrix3d R_g = R0 * T.grasp_orientation_body.toRotationMatrix();
  for (int which : {1, 2}) {
    double w = 0.0, d = 0.0;
    spatial::spring_rates(sc.grasp, R_g, G, which, w, d);
    const std::string lin = which == 1 ? "" : "angular_";
    if (!(w * dt <= 2.0))
      c.add("capture.compliance." + lin + "stiffness",
            "too stiff for RK4 at sim.dt " + num(dt) + " s with the effective mass at the initial configuration: "
            "omega dt = " + num(w * dt) + " > 2 (omega = " + num(w) + " rad/s): lower it or sim.dt");
    if (!(d * dt <= 2.0))
      c.add("capture.compliance." + lin + "damping",
            "too strong for RK4 at sim.dt " + num(dt) + " s with the effective mass at the initial configuration: "
            "rate dt = " + num(d * dt) + " > 2 (rate = " + num(d) + " 1/s): lower it or sim.dt");
  }
}

/// The closed-loop fields of a URDF robot (FREE_SHAPE, PARAMETRIC):
/// target, capture, solver. n: moving joints (model_ok: the URDF loaded).
void validate_spatial_closed_loop(const v1::Scenario& s, Checker& c, const spatial::SpatialModel& model, int n,
                                  bool model_ok) {
  const auto& cap = s.capture();
  if (s.has_open_loop()) c.add("open_loop", "applies to capture.method OPEN_LOOP only, got " + method_name(cap.method()));

  // target
  const auto& t = s.target();
  if (!s.has_target()) c.add("target", "is required with capture.method " + method_name(cap.method()));
  vec3(c, "target.position", t.position());
  vec3(c, "target.velocity", t.velocity());
  if (t.heading() != 0.0)
    c.add("target.heading", "is planar only: must be 0 for a URDF robot (use target.velocity), got " + num(t.heading()));
  if (t.speed() != 0.0)
    c.add("target.speed", "is planar only: must be 0 for a URDF robot (use target.velocity), got " + num(t.speed()));
  const Vector3d vel(t.velocity().x(), t.velocity().y(), t.velocity().z());
  if (vel.allFinite() && vel.norm() > 100.0)
    c.add("target.velocity", "|velocity| must be at most 100 m/s, got " + num(vel.norm()));
  // The body's orientation and spin, the grasp frame.
  quaternion(c, "target.orientation", t.orientation());
  vec3(c, "target.angular_velocity", t.angular_velocity());
  const Vector3d omega(t.angular_velocity().x(), t.angular_velocity().y(), t.angular_velocity().z());
  if (omega.allFinite() && omega.norm() > kMaxTargetAngularVelocity)
    c.add("target.angular_velocity", "|angular_velocity| must be at most " + num(kMaxTargetAngularVelocity) +
                                         " rad/s (docs/spatial.md: the capture law's bandwidth), got " +
                                         num(omega.norm()));
  const bool tumbling = omega.allFinite() && omega.squaredNorm() > 0.0;
  vec3(c, "target.grasp.position", t.grasp().position());
  const Vector3d r_g(t.grasp().position().x(), t.grasp().position().y(), t.grasp().position().z());
  if (r_g.allFinite() && r_g.norm() > kMaxGraspOffset)
    c.add("target.grasp.position", "|position| must be at most " + num(kMaxGraspOffset) + " m (from the target's body "
                                   "origin), got " + num(r_g.norm()));
  quaternion(c, "target.grasp.orientation", t.grasp().orientation());
  if (t.has_inertial()) target_inertial(c, t.inertial());

  // capture
  const bool task_known = v1::Capture::Task_IsValid(cap.task());
  const v1::Capture::Task task_msg = cap.task() == v1::Capture::TASK_UNSPECIFIED ? v1::Capture::POSITION : cap.task();
  const spatial::TaskKind task = task_known ? static_cast<spatial::TaskKind>(task_msg - 1) : spatial::TaskKind::kPosition;
  const bool planar_plan = task_known && task_msg == v1::Capture::POSITION_XY;
  if (cap.method() == v1::Capture::PARAMETRIC) {
    if (planar_plan && vel.allFinite() && std::hypot(vel.x(), vel.y()) <= 0.0)
      c.add("target.velocity", "must have a non-zero x-y component for the PARAMETRIC method (the half circle ends "
                               "at the target's velocity)");
    else if (!planar_plan && vel.allFinite() && vel.norm() <= 0.0)
      c.add("target.velocity", "must be non-zero for the PARAMETRIC method (the half circle ends at the target's "
                               "velocity)");
    if (tumbling)
      c.add("capture.method", "PARAMETRIC plans for a target on a straight line without rotation: "
                              "target.angular_velocity must be 0 (use FREE_SHAPE for a tumbling target), got |omega| = " +
                                  num(omega.norm()) + " rad/s");
  }
  if (task_known && task_msg != v1::Capture::POSE) {
    for (const char* f : rotation_fields(cap))
      c.add(f, "applies to capture.task POSE only (the orientation part of capture), the task is " +
                   v1::Capture::Task_Name(task_msg) + (cap.task() == 0 ? " (the default)" : ""));
    if (t.grasp().has_orientation())
      c.add("target.grasp.orientation", "applies to capture.task POSE only (capture.task " +
                                            v1::Capture::Task_Name(task_msg) + (cap.task() == 0 ? ", the default," : "") +
                                            " follows the grasp point and would ignore it)");
  }
  capture_options(s, c);
  grasp_rules(s, c);
  const auto& sol = s.solver();
  if (cap.method() == v1::Capture::PARAMETRIC && task_known) {
    // The simulator's own checks (core/spatial/simulator.cpp). POSITION_XY: a
    // serial chain turning about z, a base turned about z (the planar plan).
    // POSITION, POSE: the 3D plan's reach shell, a tree of revolute joints
    // (core/spatial/plan3d.h).
    const int frame = model_ok ? model.find_frame(s.robot().end_effector().link()) : -1;
    if (frame >= 0) {
      spatial::EndEffectorFrame eef;
      eef.frame = frame;
      const auto& op = s.robot().end_effector().offset().position();
      eef.offset = Vector3d(op.x(), op.y(), op.z());
      std::array<char, 200> why{};
      if (planar_plan) {
        VirtualWorkspace vw;
        if (!spatial::planar_virtual_workspace(model, eef, vw, why)) c.add("capture.method", why.data());
      } else {
        spatial::ReachShell shell;
        if (!spatial::free_floating_shell(model, eef, shell, why))
          c.add("capture.method", std::string("PARAMETRIC (capture.task ") + v1::Capture::Task_Name(task_msg) +
                                      ") needs the 3D plan's reach shell: " + why.data());
      }
    }
  }
  if (cap.method() == v1::Capture::PARAMETRIC && planar_plan) {
    const auto& qb = s.initial_state().base_orientation();
    const double qn = std::sqrt(qb.w() * qb.w() + qb.x() * qb.x() + qb.y() * qb.y() + qb.z() * qb.z());
    if (std::isfinite(qn) && qn > 0 &&
        (std::abs(qb.x() / qn) > kPlanarBaseTolerance || std::abs(qb.y() / qn) > kPlanarBaseTolerance))
      c.add("capture.method", "PARAMETRIC needs a planar serial chain (all joint axes along z): "
                              "initial_state.base_orientation must be a rotation about the world z axis "
                              "(|qx|, |qy| <= 1e-9), got qx = " + num(qb.x() / qn) + ", qy = " + num(qb.y() / qn));
  }
  if (cap.method() == v1::Capture::PARAMETRIC && sol.kind() == v1::Solver::LSEI)
    c.add("capture.method", "PARAMETRIC with solver.kind LSEI needs the plan-fit search, which is planar only for now");

  // solver
  const bool axes_known = v1::Solver::ReactionAxes_IsValid(sol.reaction_axes());
  const v1::Solver::ReactionAxes axes_msg =
      sol.reaction_axes() == v1::Solver::REACTION_AXES_UNSPECIFIED ? v1::Solver::XYZ : sol.reaction_axes();
  const spatial::ReactionAxes axes = axes_known ? static_cast<spatial::ReactionAxes>(axes_msg - 1) : spatial::ReactionAxes::kXYZ;
  if (sol.kind() == v1::Solver::KIND_UNSPECIFIED) {
    c.add("solver.kind", "is required: LS, LSE, LSEI or WEIGHTED");
  } else if (model_ok && task_known && axes_known && v1::Solver::Kind_IsValid(sol.kind())) {
    const SolverKind kind = static_cast<SolverKind>(sol.kind() - 1);
    const int k = spatial::task_rows(task), r = spatial::reaction_rows(axes), need = min_joints(kind, k, r);
    if (n < need) {
      const std::string ks = std::to_string(k), rs = std::to_string(r), needs = std::to_string(need);
      std::string rule = std::string(to_string(kind)) + " needs at least ";
      switch (kind) {
        case SolverKind::kLS:
          rule += "k = " + ks + " moving joints for capture.task " + v1::Capture::Task_Name(task_msg);
          break;
        case SolverKind::kWeighted:
          rule += "k + 1 = " + ks + " + 1 = " + needs + " moving joints for capture.task " +
                  v1::Capture::Task_Name(task_msg) + " (one redundant joint to minimise the reaction)";
          break;
        default:
          rule += "k + r = " + ks + " + " + rs + " = " + needs + " moving joints for capture.task " +
                  v1::Capture::Task_Name(task_msg) + " with solver.reaction_axes " + v1::Solver::ReactionAxes_Name(axes_msg) +
                  " (exact reactionless motion)";
      }
      const std::string need_expr = kind == SolverKind::kLS         ? ks
                                    : kind == SolverKind::kWeighted ? ks + " + 1"
                                                                    : ks + " + " + rs;
      c.add("solver.kind", rule + "; the robot has " + std::to_string(n) + " (" + std::to_string(n) + " < " + need_expr + ")");
    }
  }
  solver_options(s, c);
  if (sol.has_length_scale()) {
    c.range("solver.length_scale", sol.length_scale(), Limits::kMinLengthScale, Limits::kMaxLengthScale, "m");
    if (task_known && task_msg != v1::Capture::POSE)
      c.add("solver.length_scale", "applies to capture.task POSE only (it scales the rotation rows), the task is " +
                                       v1::Capture::Task_Name(task_msg));
  }
  if (sol.reaction_axes() != v1::Solver::REACTION_AXES_UNSPECIFIED && sol.kind() == v1::Solver::LS)
    c.add("solver.reaction_axes", "LS does not use the reaction (it is the plain pseudoinverse of the task): must be "
                                  "unspecified, got " + (axes_known ? v1::Solver::ReactionAxes_Name(axes_msg)
                                                                    : std::to_string(static_cast<int>(sol.reaction_axes()))));
  if (sol.joint_bounds_size() > 0 && sol.kind() != v1::Solver::LSEI && sol.kind() != v1::Solver::KIND_UNSPECIFIED)
    c.add("solver.joint_bounds", "applies to LSEI only (the other solvers take no joint bounds), solver.kind is " +
                                     (v1::Solver::Kind_IsValid(sol.kind()) ? v1::Solver::Kind_Name(sol.kind())
                                                                           : std::to_string(static_cast<int>(sol.kind()))));
  attitude_recovery_rules(s, c);  // the 3-D law
  if (sol.has_attitude_recovery() && axes_known && axes_msg == v1::Solver::Z)
    c.add("solver.reaction_axes", "must be XYZ (or unspecified) with solver.attitude_recovery: the 3-D law steers all "
                                  "three moment components of the reaction, got Z");
  if (sol.has_attitude_recovery() && s.capture().method() == v1::Capture::PARAMETRIC)
    c.add("solver.attitude_recovery", "with a URDF robot needs capture.method FREE_SHAPE (the parametric plans predict "
                                      "the base at its initial rate, not the recovering one), got PARAMETRIC");
  std::vector<std::string> seen;
  for (int i = 0; i < sol.joint_bounds_size(); ++i) {
    const auto& b = sol.joint_bounds(i);
    const std::string p = "solver.joint_bounds[" + std::to_string(i) + "]";
    if (b.joint().empty()) {
      c.add(p + ".joint", "must name a moving joint of the URDF");
    } else if (model_ok) {
      bool moving = false;
      for (int j = 1; j <= n; ++j) moving = moving || model.joint_names[j] == b.joint();
      if (!moving) {
        std::string names;
        for (int j = 1; j <= n && j <= 8; ++j) names += (j > 1 ? ", '" : "'") + model.joint_names[j] + "'";
        if (n > 8) names += ", ... (" + std::to_string(n) + " joints)";
        c.add(p + ".joint", "'" + b.joint() + "' is not a moving joint of the URDF; its moving joints: " + names);
      }
    }
    if (!b.joint().empty()) {
      for (const auto& name : seen)
        if (name == b.joint()) c.add(p + ".joint", "'" + b.joint() + "' is listed twice (one entry per joint)");
      seen.push_back(b.joint());
    }
    const bool lo_ok = !b.has_qdd_min() || c.finite(p + ".qdd_min", b.qdd_min());
    const bool hi_ok = !b.has_qdd_max() || c.finite(p + ".qdd_max", b.qdd_max());
    if (lo_ok && hi_ok && b.has_qdd_min() && b.has_qdd_max() && !(b.qdd_min() <= b.qdd_max()))
      c.add(p, "qdd_min must be <= qdd_max, got " + num(b.qdd_min()) + " > " + num(b.qdd_max()));
    if (lo_ok && b.has_qdd_min() && b.qdd_min() > 0)
      c.add(p + ".qdd_min", "must be <= 0 (a joint must be able to stop), got " + num(b.qdd_min()));
    if (hi_ok && b.has_qdd_max() && b.qdd_max() < 0)
      c.add(p + ".qdd_max", "must be >= 0 (a joint must be able to stop), got " + num(b.qdd_max()));
  }
  // LSEI keeps q within the URDF's lower/upper: the start must be inside.
  // (urdfdom's lower = upper = 0 placeholder is read as "no limit" by the loader.)
  if (model_ok && sol.kind() == v1::Solver::LSEI) {
    const auto& in = s.initial_state();
    for (int i = 0; i < n && i < in.q_size(); ++i) {
      const auto& lim = model.limits[i + 1];
      if (std::isfinite(in.q(i)) && (in.q(i) < lim.lower || in.q(i) > lim.upper))
        c.add("initial_state.q[" + std::to_string(i) + "]",
              "must lie within the URDF limits of joint '" + model.joint_names[i + 1] + "' [" + num(lim.lower) + ", " +
                  num(lim.upper) + "] for LSEI, got " + num(in.q(i)));
    }
  }
}

/// Robot, initial state, method, target, solver and open_loop of a URDF robot. n: its moving joints.
/// attitude_control: URDF grasp runs only; every wheel's figures, the axes spanning 3D, the gains and the window.
void attitude_control_rules(const v1::Scenario& s, Checker& c, bool spatial, bool model_ok,
                            const spatial::SpatialModel& model) {
  if (!s.has_attitude_control()) return;
  const v1::AttitudeControl& a = s.attitude_control();
  const std::string p = "attitude_control";
  if (!spatial) {
    c.add(p, "applies to URDF robots only (the reaction wheels sit on the spatial free-floating base)");
    return;
  }
  if (s.capture().method() == v1::Capture::OPEN_LOOP || s.capture().grasp_model() == v1::Capture::NONE)
    c.add(p, "needs capture.grasp_model RIGID or COMPLIANT (the controller holds the base at its attitude at contact)");
  if (a.wheels_size() > spatial::kMaxWheels)
    c.add(p + ".wheels", "must hold at most " + std::to_string(spatial::kMaxWheels) + " wheels (empty: the three "
                         "default wheels), got " + std::to_string(a.wheels_size()));
  const std::size_t before = c.errors.size();
  std::vector<spatial::ReactionWheel> wheels;
  for (int i = 0; i < a.wheels_size() && i < spatial::kMaxWheels; ++i) {
    const v1::ReactionWheel& w = a.wheels(i);
    const std::string f = p + ".wheels[" + std::to_string(i) + "]";
    vec3(c, f + ".axis", w.axis());
    const Vector3d axis(w.axis().x(), w.axis().y(), w.axis().z());
    if (axis.allFinite() && !(std::abs(axis.norm() - 1.0) <= 1e-6))
      c.add(f + ".axis", "must be a unit vector in the base frame (within 1e-6), got |axis| = " + num(axis.norm()));
    if (w.has_inertia()) c.positive(f + ".inertia", w.inertia());
    if (w.has_max_torque()) c.positive(f + ".max_torque", w.max_torque());
    if (w.has_max_speed()) c.positive(f + ".max_speed", w.max_speed());
    spatial::ReactionWheel r;
    if (w.has_max_speed()) r.max_speed = w.max_speed();
    if (w.has_inertia()) r.inertia = w.inertia();
    if (c.finite(f + ".initial_speed", w.initial_speed()) && std::abs(w.initial_speed()) > r.max_speed)
      c.add(f + ".initial_speed", "must be within +-max_speed (" + num(r.max_speed) + " rad/s), got " +
                                      num(w.initial_speed()));
    r.axis = axis.allFinite() && axis.norm() > 0.0 ? Vector3d(axis.normalized()) : Vector3d::Zero();
    wheels.push_back(r);
  }
  if (a.wheels_size() == 0) wheels = spatial::default_wheels();
  if (c.errors.size() == before && a.wheels_size() <= spatial::kMaxWheels) {
    Eigen::Matrix3d AAt = Eigen::Matrix3d::Zero(), Jw = Eigen::Matrix3d::Zero();
    for (const auto& w : wheels) {
      AAt += w.axis * w.axis.transpose();
      Jw += w.inertia * w.axis * w.axis.transpose();
    }
    const Eigen::Vector3d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(AAt, Eigen::EigenvaluesOnly).eigenvalues();
    if (!(l(0) > 1e-6))
      c.add(p + ".wheels", "the wheel axes must span 3D (the base's three torque axes); the smallest eigenvalue of "
                           "sum a_i a_i^T is " + num(l(0)) + ", " + std::to_string(wheels.size()) + " wheel(s)");
    else if (model_ok) {
      const Eigen::Matrix3d Ib = model.inertia[0].I_com - Jw;
      const Eigen::Vector3d lb = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Ib, Eigen::EigenvaluesOnly).eigenvalues();
      if (!(lb(0) > 0.0))
        c.add(p + ".wheels", "the wheels' axial inertia sum J_i a_i a_i^T exceeds the base's ('" + model.body_names[0] +
                                 "' includes its wheels): the base less the rotors' axial inertia has principal moment " +
                                 num(lb(0)) + " kg m^2");
    }
  }
  if (a.has_kp()) c.positive(p + ".kp", a.kp());
  if (a.has_kd()) c.non_negative(p + ".kd", a.kd());
  if (a.has_delay()) c.non_negative(p + ".delay", a.delay());
  const double delay = a.has_delay() ? a.delay() : spatial::AttitudeControlOptions{}.delay;
  if (a.has_off_time() && c.finite(p + ".off_time", a.off_time()) && !(a.off_time() > delay))
    c.add(p + ".off_time", "must be after attitude_control.delay (" + num(delay) + " s after contact), got " +
                               num(a.off_time()));
}

/// post_capture: URDF grasp runs only; DISTRIBUTED needs the wheels, REACTIONLESS the joints for LSE.
void post_capture_rules(const v1::Scenario& s, Checker& c, bool spatial, bool model_ok, int n) {
  if (!s.has_post_capture()) return;
  const v1::PostCapture& p = s.post_capture();
  if (!spatial) {
    c.add("post_capture", "applies to URDF robots only (after a grasp)");
    return;
  }
  if (s.capture().method() == v1::Capture::OPEN_LOOP || s.capture().grasp_model() == v1::Capture::NONE)
    c.add("post_capture", "needs capture.grasp_model RIGID or COMPLIANT (it says what the arm does after contact)");
  if (!v1::PostCapture::Method_IsValid(p.method())) {
    c.add("post_capture.method", "must be HOLD, REACTIONLESS or DISTRIBUTED, got " + std::to_string(p.method()));
    return;
  }
  if (p.method() == v1::PostCapture::DISTRIBUTED && !s.has_attitude_control())
    c.add("post_capture.method", "DISTRIBUTED needs attitude_control (the wheels take the momentum the arm hands the base)");
  if (p.method() == v1::PostCapture::REACTIONLESS && model_ok) {
    const int k = s.capture().task() == v1::Capture::POSE ? 6 : s.capture().task() == v1::Capture::POSITION_XY ? 2 : 3;
    const int r = s.solver().reaction_axes() == v1::Solver::Z ? 1 : 3;
    if (n < k + r)
      c.add("post_capture.method", "REACTIONLESS needs at least " + std::to_string(k + r) + " joints (" +
                                       std::to_string(k) + " task rows and " + std::to_string(r) +
                                       " reaction rows under LSE); the model has " + std::to_string(n));
  }
  const double dt = s.sim().has_dt() ? s.sim().dt() : SimOptions{}.dt;
  if (p.has_joint_damping()) {
    const double k = p.joint_damping();
    if (c.finite("post_capture.joint_damping", k) && !(k > 0.0 && k * dt <= 1.0))
      c.add("post_capture.joint_damping", "must be > 0 and at most 1 / sim.dt (" + num(1.0 / dt) + " 1/s), got " + num(k));
  }
  if (p.has_joint_limit_margin()) c.non_negative("post_capture.joint_limit_margin", p.joint_limit_margin());
}

void validate_spatial(const v1::Scenario& s, Checker& c, int& n, bool& model_ok, spatial::SpatialModel& model) {
  const auto& robot = s.robot();
  if (robot.kind_case() == v1::Robot::kUrdfFile) {
    c.add("robot.urdf_file", "a path is resolved by the client; send the URDF text in robot.urdf");
  } else if (robot.urdf().size() > urdf_io::kMaxUrdfBytes) {
    c.add("robot.urdf", "URDF text of " + std::to_string(robot.urdf().size()) + " bytes exceeds the limit of " +
                            std::to_string(urdf_io::kMaxUrdfBytes) + " (1 MiB)");
  } else if (const std::size_t at = invalid_utf8_at(robot.urdf()); at != std::string_view::npos) {
    c.add("robot.urdf", "not UTF-8 text (byte " + std::to_string(at) + " starts no UTF-8 sequence)");
  } else {
    bool mount_ok = true;
    if (robot.has_mount()) {
      const std::size_t before = c.errors.size();
      const auto& b = robot.mount();
      c.positive("robot.mount.mass", b.mass());
      vec3(c, "robot.mount.com", b.com());
      const auto& I = b.inertia();
      for (const auto& [v, f] : {std::pair{I.ixx(), "ixx"}, {I.iyy(), "iyy"}, {I.izz(), "izz"}, {I.ixy(), "ixy"},
                                 {I.ixz(), "ixz"}, {I.iyz(), "iyz"}})
        c.finite(std::string("robot.mount.inertia.") + f, v);
      vec3(c, "robot.mount.root_pose.position", b.root_pose().position());
      quaternion(c, "robot.mount.root_pose.orientation", b.root_pose().orientation());
      if (c.errors.size() == before) {
        Eigen::Matrix3d M;
        M << I.ixx(), I.ixy(), I.ixz(), I.ixy(), I.iyy(), I.iyz(), I.ixz(), I.iyz(), I.izz();
        const Eigen::Vector3d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M, Eigen::EigenvaluesOnly).eigenvalues();
        if (!(l(0) > 1e-12 * std::abs(l(2))))
          c.add("robot.mount.inertia", "must be positive definite (principal moments " + num(l(0)) + ", " + num(l(1)) +
                                           ", " + num(l(2)) + " kg m^2)");
        else if (!(l(0) + l(1) >= l(2) * (1.0 - 1e-9)))
          c.add("robot.mount.inertia", "principal moments break the triangle inequality (" + num(l(0)) + " + " +
                                           num(l(1)) + " < " + num(l(2)) + " kg m^2)");
      }
      mount_ok = c.errors.size() == before;
    }
    const auto& losses = robot.joint_losses();
    if (c.finite("robot.joint_losses.friction_smoothing_velocity", losses.friction_smoothing_velocity()) &&
        losses.friction_smoothing_velocity() < 0.0)
      c.add("robot.joint_losses.friction_smoothing_velocity",
            "must be > 0 (0 or absent: 0.01 rad/s), got " + num(losses.friction_smoothing_velocity()));
    if (mount_ok) {
      std::vector<FieldError> errors;
      model_ok = load_robot(robot, model, errors, &c.warnings);
      for (const auto& e : errors) c.add(e.field, e.rule);
      if (!model_ok && errors.empty()) c.add("robot.urdf", "not a valid URDF robot");
      if (model_ok && robot.has_mount() &&
          std::count_if(model.frames.begin(), model.frames.end(),
                        [&](const spatial::Frame& f) { return f.name == model.body_names[0]; }) > 1)
        c.add("robot.mount.name", "'" + model.body_names[0] + "' is also a link of the URDF: give the base another name");
      if (model_ok) n = model.n;
    }
  }
  if (robot.links_size() > 0) c.add("robot.links", "must be empty with a URDF robot (the URDF describes the links)");
  const auto& ee = robot.end_effector();
  if (ee.link().empty()) {
    c.add("robot.end_effector.link", "is required for a URDF robot (it defines the ee_* columns)");
  } else if (model_ok && model.find_frame(ee.link()) < 0) {
    std::string links;
    for (std::size_t i = 0; i < model.frames.size() && i < 8; ++i) links += (i ? ", '" : "'") + model.frames[i].name + "'";
    if (model.frames.size() > 8) links += ", ... (" + std::to_string(model.frames.size()) + " links)";
    c.add("robot.end_effector.link", "unknown link '" + ee.link() + "'; the URDF's links: " + links);
  }
  vec3(c, "robot.end_effector.offset.position", ee.offset().position());
  quaternion(c, "robot.end_effector.offset.orientation", ee.offset().orientation());

  const auto& in = s.initial_state();
  if (in.has_base()) c.add("initial_state.base", "planar only: a URDF robot uses initial_state.base_position and base_orientation");
  if (in.has_base_velocity())
    c.add("initial_state.base_velocity",
          "planar only: a URDF robot uses initial_state.base_linear_velocity and base_angular_velocity");
  vec3(c, "initial_state.base_position", in.base_position());
  quaternion(c, "initial_state.base_orientation", in.base_orientation());
  vec3(c, "initial_state.base_linear_velocity", in.base_linear_velocity());
  vec3(c, "initial_state.base_angular_velocity", in.base_angular_velocity());
  if (model_ok && in.q_size() != n)
    c.add("initial_state.q", "must hold one position per moving joint in CSV order (" + std::to_string(n) + "), got " +
                                 std::to_string(in.q_size()));
  for (int i = 0; i < in.q_size(); ++i) c.finite("initial_state.q[" + std::to_string(i) + "]", in.q(i));
  if (model_ok && in.qd_size() != 0 && in.qd_size() != n)
    c.add("initial_state.qd", "must be empty (at rest) or hold one rate per moving joint (" + std::to_string(n) +
                                  "), got " + std::to_string(in.qd_size()));
  for (int i = 0; i < in.qd_size(); ++i) c.finite("initial_state.qd[" + std::to_string(i) + "]", in.qd(i));

  const auto& cap = s.capture();
  if (cap.method() == v1::Capture::METHOD_UNSPECIFIED) {
    c.add("capture.method", "is required: OPEN_LOOP, FREE_SHAPE or PARAMETRIC for a URDF robot");
    return;
  }
  if (cap.method() != v1::Capture::OPEN_LOOP) {
    if (v1::Capture::Method_IsValid(cap.method())) validate_spatial_closed_loop(s, c, model, n, model_ok);
    return;
  }
  v1::Capture rest = cap;
  rest.clear_method();
  if (rest.ByteSizeLong() > 0) c.add("capture", "only capture.method applies to OPEN_LOOP (no capture law runs)");
  if (s.has_target()) c.add("target", "is not used by OPEN_LOOP: must be absent");
  if (s.has_solver()) c.add("solver", "is not used by OPEN_LOOP: must be absent");
  if (cap.method() == v1::Capture::OPEN_LOOP && !s.has_open_loop())
    c.add("open_loop", "is required with capture.method OPEN_LOOP (one torque per moving joint)");
  const auto& ol = s.open_loop();
  if (s.has_open_loop() && model_ok && ol.joints_size() != n)
    c.add("open_loop.joints", "must hold one entry per moving joint in CSV order (" + std::to_string(n) + "), got " +
                                  std::to_string(ol.joints_size()));
  for (int i = 0; i < ol.joints_size(); ++i) {
    const std::string p = "open_loop.joints[" + std::to_string(i) + "]";
    const auto& j = ol.joints(i);
    c.finite(p + ".offset", j.offset());
    c.finite(p + ".amplitude", j.amplitude());
    c.non_negative(p + ".frequency", j.frequency());
    c.finite(p + ".phase", j.phase());
  }
}

}  // namespace

std::vector<FieldError> validate(const v1::Scenario& s) {
  std::vector<FieldError> warnings;
  return validate(s, warnings);
}

std::vector<FieldError> validate(const v1::Scenario& s, std::vector<FieldError>& warnings) {
  Checker c;
  // Unknown fields and enum numbers first: binary requests and JSON numbers carry them past the parser.
  check_wire(s, c.errors);
  // The URDF text has its own limit (urdf_io::kMaxUrdfBytes); the rest of the scenario keeps this one.
  const std::size_t urdf_bytes = s.robot().kind_case() == v1::Robot::kUrdf ? s.robot().urdf().size() : 0;
  if (const std::size_t bytes = s.ByteSizeLong() - urdf_bytes; bytes > Limits::kMaxScenarioBytes)
    c.add("(scenario)", "serialized size " + std::to_string(bytes) + " bytes" + (urdf_bytes ? " (without robot.urdf)" : "") +
                            " exceeds the limit of " + std::to_string(Limits::kMaxScenarioBytes));
  if (s.name().size() > Limits::kMaxNameLength)
    c.add("name", "must be at most " + std::to_string(Limits::kMaxNameLength) + " characters");

  // robot
  if (!s.has_robot()) c.add("robot", "is required");
  const bool spatial = is_spatial(s);
  int n = 0;
  bool model_ok = false;  // spatial: the URDF loaded
  spatial::SpatialModel spatial_model;
  if (spatial) {
    if (!v1::Robot::LimitPolicy_IsValid(s.robot().limit_policy()))
      c.add("robot.limit_policy", "must be MONITOR, FAIL or OFF, got " + std::to_string(s.robot().limit_policy()));
    validate_spatial(s, c, n, model_ok, spatial_model);
  } else {
  const auto& base = s.robot().base();
  c.positive("robot.base.mass", base.mass());
  c.positive("robot.base.inertia", base.inertia());
  c.finite("robot.base.mount.x", base.mount().x());
  c.finite("robot.base.mount.y", base.mount().y());
  planar_only_fields(s, c);
  if (s.robot().limit_policy() != v1::Robot::LIMIT_POLICY_UNSPECIFIED)
    c.add("robot.limit_policy", "applies to URDF robots only (planar robots: leave it unspecified; their limits are "
                                "robot.links[i].limits, enforced by LSEI)");
  n = s.robot().links_size();
  if (n < 1 || n > Limits::kMaxLinks)
    c.add("robot.links", "must hold 1 to " + std::to_string(Limits::kMaxLinks) + " links, got " + std::to_string(n));
  for (int i = 0; i < n; ++i) {
    const auto& L = s.robot().links(i);
    const std::string p = "robot.links[" + std::to_string(i) + "]";
    c.positive(p + ".length", L.length());
    c.positive(p + ".mass", L.mass());
    c.finite(p + ".com", L.com());
    c.positive(p + ".inertia", L.inertia());
    if (L.has_limits()) {
      const auto& lim = L.limits();
      const std::string lp = p + ".limits";
      if (lim.has_q_min()) c.finite(lp + ".q_min", lim.q_min());
      if (lim.has_q_max()) c.finite(lp + ".q_max", lim.q_max());
      if (lim.has_qd_max()) c.positive(lp + ".qd_max", lim.qd_max());
      if (lim.has_qdd_min()) c.finite(lp + ".qdd_min", lim.qdd_min());
      if (lim.has_qdd_max()) c.finite(lp + ".qdd_max", lim.qdd_max());
      if (lim.has_q_min() && lim.has_q_max() && !(lim.q_min() < lim.q_max()))
        c.add(lp, "q_min must be < q_max, got " + num(lim.q_min()) + " >= " + num(lim.q_max()));
      if (lim.has_qdd_min() && lim.has_qdd_max() && !(lim.qdd_min() < lim.qdd_max()))
        c.add(lp, "qdd_min must be < qdd_max, got " + num(lim.qdd_min()) + " >= " + num(lim.qdd_max()));
      if (lim.has_qdd_min() && std::isfinite(lim.qdd_min()) && lim.qdd_min() > 0)
        c.add(lp + ".qdd_min", "must be <= 0 (a joint must be able to stop), got " + num(lim.qdd_min()));
      if (lim.has_qdd_max() && std::isfinite(lim.qdd_max()) && lim.qdd_max() < 0)
        c.add(lp + ".qdd_max", "must be >= 0 (a joint must be able to stop), got " + num(lim.qdd_max()));
    }
  }

  // initial state
  const auto& in = s.initial_state();
  c.finite("initial_state.base.x", in.base().x());
  c.finite("initial_state.base.y", in.base().y());
  c.finite("initial_state.base.theta", in.base().theta());
  c.finite("initial_state.base_velocity.vx", in.base_velocity().vx());
  c.finite("initial_state.base_velocity.vy", in.base_velocity().vy());
  c.finite("initial_state.base_velocity.omega", in.base_velocity().omega());
  if (in.q_size() != n)
    c.add("initial_state.q", "must hold one angle per link (" + std::to_string(n) + "), got " + std::to_string(in.q_size()));
  for (int i = 0; i < in.q_size(); ++i) {
    const std::string p = "initial_state.q[" + std::to_string(i) + "]";
    if (c.finite(p, in.q(i)) && i < n && s.robot().links(i).has_limits()) {
      const auto& lim = s.robot().links(i).limits();
      if ((lim.has_q_min() && in.q(i) < lim.q_min()) || (lim.has_q_max() && in.q(i) > lim.q_max()))
        c.add(p, "must lie within robot.links[" + std::to_string(i) + "].limits [q_min, q_max]");
    }
  }
  if (in.qd_size() != 0 && in.qd_size() != n)
    c.add("initial_state.qd", "must be empty (at rest) or hold one rate per link (" + std::to_string(n) + "), got " +
                                  std::to_string(in.qd_size()));
  for (int i = 0; i < in.qd_size(); ++i) c.finite("initial_state.qd[" + std::to_string(i) + "]", in.qd(i));

  // target
  if (!s.has_target()) c.add("target", "is required");
  c.finite("target.position.x", s.target().position().x());
  c.finite("target.position.y", s.target().position().y());
  c.finite("target.heading", s.target().heading());
  c.range("target.speed", s.target().speed(), 0.0, 100.0, "m/s");

  // capture
  const auto& cap = s.capture();
  if (cap.method() == v1::Capture::METHOD_UNSPECIFIED) c.add("capture.method", "is required: PARAMETRIC or FREE_SHAPE");
  if (cap.method() == v1::Capture::PARAMETRIC && std::isfinite(s.target().speed()) && s.target().speed() <= 0)
    c.add("target.speed", "must be > 0 for the PARAMETRIC method (the half circle ends at the target's speed)");
  capture_options(s, c);

  // solver
  const auto& sol = s.solver();
  if (sol.kind() == v1::Solver::KIND_UNSPECIFIED) {
    c.add("solver.kind", "is required: LS, LSE, LSEI or WEIGHTED");
  } else if (n >= 1 && n <= Limits::kMaxLinks && v1::Solver::Kind_IsValid(sol.kind())) {
    const SolverKind k = static_cast<SolverKind>(sol.kind() - 1);
    if (n < min_links(k))
      c.add("solver.kind", std::string(to_string(k)) + " needs at least " + std::to_string(min_links(k)) +
                               " links (2-D position task" + (k == SolverKind::kLS ? "" : " plus one redundant DOF against the base torque") +
                               "), the robot has " + std::to_string(n));
  }
  solver_options(s, c);
  attitude_recovery_rules(s, c);

  }  // planar

  // sim
  const std::size_t before_sim = c.errors.size();
  const auto& sim = s.sim();
  const double dt = sim.has_dt() ? sim.dt() : SimOptions{}.dt;
  bool dt_ok = true;
  if (sim.has_dt()) {
    const std::size_t before = c.errors.size();
    c.range("sim.dt", sim.dt(), Limits::kMinDt, Limits::kMaxDt, "s");
    if (!(sim.dt() > 0) && std::isfinite(sim.dt()) && c.errors.size() > before)
      c.errors.back().rule = "must be > 0 (and within [" + num(Limits::kMinDt) + ", " + num(Limits::kMaxDt) + "] s), got " + num(sim.dt());
    dt_ok = c.errors.size() == before;
  }
  const std::size_t before_duration = c.errors.size();
  c.positive("sim.duration", sim.duration());
  if (c.errors.size() == before_duration) {
    if (sim.duration() > Limits::kMaxDuration)
      c.add("sim.duration", "must be at most " + num(Limits::kMaxDuration) + " s, got " + num(sim.duration()));
    else if (dt_ok && sim.duration() / dt > Limits::kMaxSteps)
      c.add("sim.duration", "duration / dt = " + num(std::ceil(sim.duration() / dt)) + " steps exceeds the limit of " +
                                num(Limits::kMaxSteps));
  }
  if (spatial && s.capture().method() == v1::Capture::OPEN_LOOP && sim.has_control_rate() && sim.control_rate() != 0.0)
    c.add("sim.control_rate", "no controller runs in OPEN_LOOP: must be absent or 0");
  else if (sim.has_control_rate() && c.finite("sim.control_rate", sim.control_rate())) {
    if (sim.control_rate() < 0) c.add("sim.control_rate", "must be >= 0 (0: continuous), got " + num(sim.control_rate()));
    else if (sim.control_rate() > 0 && dt_ok && !whole_multiple(sim.control_rate(), dt))
      c.add("sim.control_rate", "the control period 1/control_rate must be a whole multiple of sim.dt (" + num(dt) + " s)");
  }
  if (sim.has_output_rate()) {
    const std::size_t before = c.errors.size();
    c.positive("sim.output_rate", sim.output_rate());
    if (c.errors.size() == before && dt_ok && !whole_multiple(sim.output_rate(), dt))
      c.add("sim.output_rate", "the output period 1/output_rate must be a whole multiple of sim.dt (" + num(dt) + " s)");
    else if (c.errors.size() == before && std::isfinite(sim.duration()) &&
             sim.duration() * sim.output_rate() > Limits::kMaxOutputRows)
      c.add("sim.output_rate", "duration * output_rate exceeds the limit of " + num(Limits::kMaxOutputRows) + " rows");
  }
  // Pacing: 0 (unpaced) or [kMinRealtimeFactor, kMaxRealtimeFactor]. Slower
  // factors would make one step's wait last hours (1e-9: years).
  if (sim.has_realtime_factor() && c.finite("sim.realtime_factor", sim.realtime_factor()) && sim.realtime_factor() != 0.0 &&
      !(sim.realtime_factor() >= Limits::kMinRealtimeFactor && sim.realtime_factor() <= Limits::kMaxRealtimeFactor))
    c.add("sim.realtime_factor", "must be 0 (as fast as possible) or within [" + num(Limits::kMinRealtimeFactor) + ", " +
                                     num(Limits::kMaxRealtimeFactor) + "] (1: wall clock), got " + num(sim.realtime_factor()));
  // Stored bytes: checked once the fields they come from are valid.
  const bool sim_ok = c.errors.size() == before_sim;
  const bool shape_ok = spatial ? model_ok && s.initial_state().q_size() == n : n >= 1 && n <= Limits::kMaxLinks;
  if (sim_ok && shape_ok) {
    if (const double bytes = estimated_run_bytes(s); bytes > Limits::kMaxRunBytes)
      c.add("sim.output_rate", "the trajectory would take up to " + num(std::ceil(bytes / (1024 * 1024))) +
                                   " MiB (sim.duration / output period rows, " +
                                   std::to_string(spatial ? spatial_columns(n) : 27 + 4 * n) + " columns for " +
                                   std::to_string(n) + (spatial ? " joints, " : " links, ") +
                                   std::to_string(Limits::kCsvValueBytes) + " bytes per value), over the limit of " +
                                   num(Limits::kMaxRunBytes / (1024 * 1024)) +
                                   " MiB per run: lower sim.duration or sim.output_rate");
  }
  // Plant, sensing, actuators (scenario/uncertainty_io.h).
  const RobotView robot{spatial, n, spatial && model_ok ? &spatial_model : nullptr};
  validate_plant(s, robot, c.errors);
  validate_sensing(s, robot, c.errors);
  validate_actuators(s, robot, c.errors);
  attitude_control_rules(s, c, spatial, model_ok, spatial_model);
  post_capture_rules(s, c, spatial, model_ok, n);
  // Joint losses under explicit RK4: their fastest decay must be resolved by dt (at the initial
  // configuration), the model's and, when the plant section changes them, the plant's.
  spatial::SpatialModel plant_model;
  const bool plant_losses = spatial && model_ok && s.plant().joint_losses_size() > 0 &&
                            to_plant(s, spatial_model, plant_model);
  for (const spatial::SpatialModel* lm : {&spatial_model, plant_losses ? &plant_model : nullptr}) {
    if (lm == nullptr || !(spatial && model_ok && dt_ok && lm->has_losses() && s.initial_state().q_size() == n)) continue;
    const bool is_plant = lm == &plant_model;
    spatial::VecQ q0 = spatial::VecQ::Zero(lm->nq());
    q0[3] = 1.0;
    for (int i = 0; i < n; ++i) q0[7 + i] = s.initial_state().q(i);
    if (q0.allFinite()) {
      spatial::SpatialWorkspace ws(*lm);
      const double rate = spatial::joint_loss_rate(*lm, q0, ws);
      if (!(dt * rate <= kMaxLossRateSteps)) {
        bool friction = false;
        for (double f : lm->friction) friction = friction || f != 0.0;
        c.add(is_plant ? "plant.joint_losses" : friction ? "robot.joint_losses.friction_smoothing_velocity" : "sim.dt",
              "the joint losses decay at up to " + num(rate) + " 1/s at the initial configuration, too fast for sim.dt " +
                  num(dt) + " s under RK4 (dt * rate = " + num(dt * rate) + " > " + num(kMaxLossRateSteps) + "): " +
                  (friction ? "raise friction_smoothing_velocity (the Coulomb law's tanh scale) or lower sim.dt"
                            : "lower sim.dt (the URDF's <dynamics> damping against the lightest joint's inertia)"));
      }
    }
  }
  // COMPLIANT: RK4 on the spring-damper with the effective mass at the initial configuration (the run checks
  // again at contact): (G_robot + G_target) at the end-effector point, the target at t = 0.
  if (spatial && model_ok && c.errors.empty() && s.capture().grasp_model() == v1::Capture::COMPLIANT &&
      s.robot().kind_case() == v1::Robot::kUrdf)
    compliant_stability(s, c);
  warnings = c.warnings;
  if (c.errors.size() > Limits::kMaxErrors) {
    const std::size_t more = c.errors.size() - Limits::kMaxErrors;
    c.errors.resize(Limits::kMaxErrors);
    c.add("(scenario)", std::to_string(more) + " more errors not shown");
  }
  return c.errors;
}

}  // namespace capture::io
