// capture._core.Model: a robot of either engine (planar, URDF) with the core's dynamics, the
// Generalized Jacobian and the solvers on NumPy arrays (docs/python.md "Core bindings").
//
// State layouts (the core's own):
//   planar (core/planar/workspace.h): q = [x_b, y_b, theta_b, q_1..q_n] (nq = nv = 3 + n) [m, m, rad, rad],
//     v = [vx_b, vy_b, omega_b, qd_1..qd_n]; base = its centre of mass, world.
//   urdf (core/spatial/model.h): q = [p_base (3) world; quat (w, x, y, z) base -> world; joints (n)]
//     (nq = 7 + n), v = [v_base (3) of the base frame's origin, world; omega_base (3) world; qd (n)]
//     (nv = 6 + n); vdot the same with classical accelerations.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <optional>

#include "common.h"
#include "core/planar/dynamics.h"
#include "core/planar/ik.h"
#include "core/planar/kinematics.h"
#include "core/spatial/jacobian.h"
#include "urdf/urdf_loader.h"

namespace capture::py {
namespace {

using Arr = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>;

std::string shape_str(const pyb::array& a) {
  std::string s = "(";
  for (pyb::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i) s += ", ";
    s += std::to_string(a.shape(i));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// A float64 vector of exactly `n` finite values from any array-like; ValueError naming the argument.
Eigen::VectorXd to_vec(const pyb::handle& h, const char* name, int n) {
  Arr a = Arr::ensure(h);
  if (!a) throw pyb::value_error(std::string(name) + ": expected an array of numbers of shape (" + std::to_string(n) + ",)");
  if (a.ndim() != 1 || a.shape(0) != n)
    throw pyb::value_error(std::string(name) + ": expected shape (" + std::to_string(n) + ",), got " + shape_str(a));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    v[i] = a.at(i);
    if (!std::isfinite(v[i]))
      throw pyb::value_error(std::string(name) + "[" + std::to_string(i) + "]: must be finite, got " + std::to_string(v[i]));
  }
  return v;
}

template <class V>
pyb::array_t<double> vec_np(const V& v) {
  pyb::array_t<double> out(static_cast<pyb::ssize_t>(v.size()));
  auto r = out.mutable_unchecked<1>();
  for (pyb::ssize_t i = 0; i < r.shape(0); ++i) r(i) = v[i];
  return out;
}

template <class M>
pyb::array_t<double> mat_np(const M& m) {
  pyb::array_t<double> out({static_cast<pyb::ssize_t>(m.rows()), static_cast<pyb::ssize_t>(m.cols())});
  auto r = out.mutable_unchecked<2>();
  for (pyb::ssize_t i = 0; i < r.shape(0); ++i)
    for (pyb::ssize_t j = 0; j < r.shape(1); ++j) r(i, j) = m(i, j);
  return out;
}

SolverKind solver_kind(const std::string& k) {
  if (k == "ls" || k == "LS") return SolverKind::kLS;
  if (k == "lse" || k == "LSE") return SolverKind::kLSE;
  if (k == "lsei" || k == "LSEI") return SolverKind::kLSEI;
  if (k == "weighted" || k == "WEIGHTED") return SolverKind::kWeighted;
  throw pyb::value_error("kind: must be one of 'ls', 'lse', 'lsei', 'weighted', got '" + k + "'");
}

spatial::TaskKind task_kind(const std::string& t) {
  if (t == "position" || t == "POSITION") return spatial::TaskKind::kPosition;
  if (t == "pose" || t == "POSE") return spatial::TaskKind::kPose;
  if (t == "position_xy" || t == "POSITION_XY") return spatial::TaskKind::kPositionXY;
  throw pyb::value_error("task: must be one of 'position', 'pose', 'position_xy', got '" + t + "'");
}

spatial::ReactionAxes reaction_axes(const std::string& a) {
  if (a == "xyz" || a == "XYZ") return spatial::ReactionAxes::kXYZ;
  if (a == "z" || a == "Z") return spatial::ReactionAxes::kZ;
  throw pyb::value_error("reaction_axes: must be 'xyz' or 'z', got '" + a + "'");
}

const char* status_name(SolveStatus s) {
  switch (s) {
    case SolveStatus::kOk: return "ok";
    case SolveStatus::kBoundsInconsistent: return "bounds_inconsistent";
    case SolveStatus::kTaskInfeasible: return "task_infeasible";
  }
  return "?";
}

pyb::dict report_dict(SolveStatus st, const SolverReport& r) {
  pyb::dict d;
  d["status"] = status_name(st);
  d["task_damped"] = r.task_damped;
  d["reaction_damped"] = r.reaction_damped;
  d["bounds_active"] = r.bounds_active;
  d["reaction_raised"] = r.reaction_raised;
  d["task_sigma"] = r.task_sigma;
  d["reaction_sigma"] = r.reaction_sigma;
  d["reaction_sigma_relative"] = r.reaction_sigma_relative;
  d["infeasible_joint"] = r.infeasible_joint;
  return d;
}

/// "joint3": the planar engine's names (it has none of its own).
std::string numbered(const char* stem, int i) {
  std::string s(stem);
  s.append(std::to_string(i));
  return s;
}

class PyModel {
 public:
  // ---- construction
  static std::unique_ptr<PyModel> planar(const Model& model, const SolverOptions& solver) {
    auto p = std::make_unique<PyModel>();
    p->urdf_ = false;
    p->pm_ = model;
    p->pws_ = std::make_unique<Workspace>(make_workspace(p->pm_));
    p->solver_ = solver;
    p->name_ = "planar";
    p->problem_ = std::make_unique<IkProblem>();
    return p;
  }

  static std::unique_ptr<PyModel> spatial_model(const spatial::SpatialModel& model, const SolverOptions& solver) {
    auto p = std::make_unique<PyModel>();
    p->urdf_ = true;
    p->sm_ = model;
    p->sws_ = std::make_unique<spatial::SpatialWorkspace>(p->sm_);
    p->solver_ = solver;
    p->name_ = model.name;
    p->problem_ = std::make_unique<IkProblem>();
    return p;
  }

  static std::unique_ptr<PyModel> from_scenario(const pyb::handle& source, const std::optional<std::string>& robots) {
    const v1::Scenario msg = load_scenario(scenario_source(source), robots_arg(robots), false);
    std::unique_ptr<PyModel> p;
    if (io::is_spatial(msg)) {
      const spatial::SpatialScenario sc = io::to_spatial(msg);
      p = spatial_model(sc.model, sc.solver);
      p->has_ee_ = true;
      p->ee_.frame = sc.ee_frame;
      p->ee_.offset = sc.ee_offset;
      p->ee_.rotation = sc.ee_rotation;
      p->task_ = sc.task;
      p->axes_ = sc.reaction_axes;
      p->q0_ = Eigen::VectorXd(sc.q0);
      p->v0_ = Eigen::VectorXd(sc.v0);
    } else {
      const Scenario sc = io::to_core(msg);
      p = planar(sc.model, sc.solver);
      const int n = sc.model.n();
      Eigen::VectorXd q(3 + n), v(3 + n);
      q << sc.initial.base_pose, sc.initial.q;
      v << sc.initial.base_velocity, sc.initial.qd;
      p->q0_ = q;
      p->v0_ = v;
    }
    p->name_ = msg.name();
    return p;
  }

  static std::unique_ptr<PyModel> from_urdf(const std::string& text, const std::optional<std::string>& end_effector,
                                            const pyb::object& offset, const std::string& task, const std::string& axes) {
    spatial::SpatialModel m;
    std::vector<urdf_io::UrdfError> errors;
    if (!urdf_io::load_urdf(text, m, errors)) {
      ScenarioInvalid e;
      for (const auto& u : errors) {
        e.violations.push_back({u.element, u.rule});
        if (!e.message.empty()) e.message += '\n';
        e.message += io::escape_control(u.to_string());
      }
      throw e;
    }
    SolverOptions opt;
    opt.reaction_sigma_threshold = io::kSpatialReactionSigmaThreshold;  // the scenario layer's URDF default
    auto p = spatial_model(m, opt);
    p->task_ = task_kind(task);
    p->axes_ = reaction_axes(axes);
    // offset is checked whether or not end_effector is given: an argument is never ignored.
    const Eigen::Vector3d ee_offset = offset.is_none() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(to_vec(offset, "offset", 3));
    if (!offset.is_none() && !end_effector)
      throw pyb::value_error("offset: given without end_effector (the offset is in the end-effector link's frame)");
    if (end_effector) {
      const int f = m.find_frame(*end_effector);
      if (f < 0) throw pyb::value_error("end_effector: no link named '" + io::escape_control(end_effector->substr(0, 80)) +
                                         "' in the URDF");
      p->has_ee_ = true;
      p->ee_.frame = f;
      if (!offset.is_none()) p->ee_.offset = ee_offset;
    }
    return p;
  }

  // ---- properties
  std::string kind() const { return urdf_ ? "urdf" : "planar"; }
  int n() const { return urdf_ ? sm_.n : pm_.n(); }
  int nq() const { return urdf_ ? sm_.nq() : pm_.nv(); }
  int nv() const { return urdf_ ? sm_.nv() : pm_.nv(); }
  int base_dof() const { return urdf_ ? spatial::kBaseDof : kBaseDof; }
  const std::string& name() const { return name_; }
  double total_mass() const { return urdf_ ? sm_.total_mass() : pm_.total_mass(); }
  std::vector<std::string> joint_names() const {
    std::vector<std::string> out;
    for (int i = 1; i <= n(); ++i) out.push_back(urdf_ ? sm_.joint_names[i] : numbered("joint", i));
    return out;
  }
  std::vector<std::string> body_names() const {
    if (urdf_) return sm_.body_names;
    std::vector<std::string> out{"base"};
    for (int i = 1; i <= n(); ++i) out.push_back(numbered("link", i));
    return out;
  }
  std::vector<std::string> frame_names() const {
    std::vector<std::string> out;
    if (urdf_)
      for (const auto& f : sm_.frames) out.push_back(f.name);
    return out;
  }
  pyb::object end_effector() const {
    if (!urdf_) return pyb::str("end_effector");
    if (!has_ee_) return pyb::none();
    return pyb::str(sm_.frames[ee_.frame].name);
  }
  pyb::object initial_state() const {
    if (!q0_) return pyb::none();
    return pyb::make_tuple(vec_np(*q0_), vec_np(*v0_));
  }
  int task_rows() const { return urdf_ ? spatial::task_rows(task_) : 2; }
  int reaction_rows() const { return urdf_ ? spatial::reaction_rows(axes_) : 1; }

  // ---- dynamics
  pyb::array_t<double> mass_matrix(const pyb::handle& q) {
    if (urdf_) {
      spatial::mass_matrix(sm_, squ(q), *sws_);
      return mat_np(sws_->H);
    }
    planar_eval(q, pyb::none(), true);
    return mat_np(pws_->H);
  }

  pyb::array_t<double> bias(const pyb::handle& q, const pyb::handle& v) {
    if (urdf_) {
      const spatial::VecQ qq = squ(q);
      spatial::bias_forces(sm_, qq, svu(v), *sws_);
      return vec_np(sws_->c);
    }
    planar_eval(q, v, false);
    return vec_np(pws_->c);
  }

  pyb::array_t<double> forward_dynamics(const pyb::handle& q, const pyb::handle& v, const pyb::handle& tau) {
    if (urdf_) {
      const spatial::VecQ qq = squ(q);
      const spatial::VecV vv = svu(v);
      const spatial::VecV t = to_vec(tau, "tau", n());
      spatial::forward_dynamics(sm_, qq, vv, t, *sws_);
      if (!sws_->vdot.allFinite()) throw std::runtime_error("forward_dynamics: H(q) is not positive definite (a model error)");
      return vec_np(sws_->vdot);
    }
    planar_eval(q, v, false);
    const VecX t = to_vec(tau, "tau", n());
    return vec_np(capture::forward_dynamics(pm_, *pws_, t));
  }

  pyb::tuple inverse_dynamics_free_floating(const pyb::handle& q, const pyb::handle& v, const pyb::handle& qdd) {
    if (urdf_) {
      const spatial::VecQ qq = squ(q);
      const spatial::VecV vv = svu(v);
      const spatial::VecV a = to_vec(qdd, "qdd", n());
      spatial::inverse_dynamics_free_floating(sm_, qq, vv, a, *sws_);
      return pyb::make_tuple(vec_np(sws_->vdot), vec_np(sws_->tau));
    }
    planar_eval(q, v, false);
    const VecX a = to_vec(qdd, "qdd", n());
    Vector3d a_base;
    VecX tau(n());
    capture::inverse_dynamics_free_floating(pm_, *pws_, a, a_base, tau);
    VecX vdot(nv());
    vdot << a_base, a;
    return pyb::make_tuple(vec_np(vdot), vec_np(tau));
  }

  pyb::tuple generalized_jacobian(const pyb::handle& q, const pyb::handle& v, const std::optional<std::string>& task) {
    if (urdf_) {
      spatial_problem(q, v, task);
      return pyb::make_tuple(mat_np(problem_->J), vec_np(problem_->b));
    }
    planar_task(task);
    planar_eval(q, v, false);
    capture::generalized_jacobian(pm_, *pws_);
    return pyb::make_tuple(mat_np(pws_->J_star), vec_np(pws_->b_star));
  }

  pyb::dict reaction_map(const pyb::handle& q, const pyb::handle& v, const std::optional<std::string>& task) {
    pyb::dict d;
    if (urdf_) {
      spatial_problem(q, v, task);
    } else {
      planar_task(task);
      planar_eval(q, v, false);
      capture::generalized_jacobian(pm_, *pws_);
      planar_ik_problem(*pws_, *problem_);
    }
    d["R_moment"] = mat_np(problem_->R_moment);
    d["r_moment"] = vec_np(problem_->r_moment);
    d["R_force"] = mat_np(problem_->R_force);
    d["r_force"] = vec_np(problem_->r_force);
    return d;
  }

  pyb::dict momentum(const pyb::handle& q, const pyb::handle& v) {
    pyb::dict d;
    if (urdf_) {
      const spatial::VecQ qq = squ(q);
      const spatial::Momentum m = spatial::momentum(sm_, qq, svu(v), *sws_);
      d["linear"] = vec_np(m.linear);
      d["angular"] = vec_np(m.angular);
      return d;
    }
    planar_eval(q, v, false);
    const Momentum m = capture::momentum(*pws_);
    d["linear"] = vec_np(m.linear);
    d["angular"] = m.angular_world;
    return d;
  }

  double kinetic_energy(const pyb::handle& q, const pyb::handle& v) {
    if (urdf_) {
      const spatial::VecQ qq = squ(q);
      return spatial::kinetic_energy(sm_, qq, svu(v), *sws_);
    }
    const VecX vv = planar_eval(q, v, false);
    return capture::kinetic_energy(*pws_, vv);
  }

  pyb::tuple end_effector_state(const pyb::handle& q, const pyb::handle& v) {
    if (urdf_) {
      need_ee();
      const spatial::VecQ qq = squ(q);
      const spatial::VecV vv = svu(v);
      spatial::forward_kinematics(sm_, qq, vv, *sws_);
      const spatial::PointState s = spatial::frame_point(sm_, *sws_, ee_.frame, ee_.offset);
      return pyb::make_tuple(vec_np(s.position), vec_np(s.velocity));
    }
    planar_eval(q, v, false);
    return pyb::make_tuple(vec_np(pws_->r_ee_world), vec_np(pws_->v_ee_world));
  }

  pyb::tuple solve(const std::string& kind, const pyb::object& state_arg, const pyb::handle& xdd_des, const pyb::object& bounds,
                   const pyb::object& T_des) {
    const pyb::sequence state = pair(state_arg, "state: expected a pair (q, v)");
    SolverOptions opt = solver_;
    opt.kind = solver_kind(kind);
    const int k = task_rows(), r = reaction_rows(), nj = n();
    IkVec lo = IkVec::Constant(nj, -kInf), hi = IkVec::Constant(nj, kInf), qdd(nj);
    if (!bounds.is_none()) {
      const pyb::sequence b =
          pair(bounds, "bounds: expected a pair (qdd_lo, qdd_hi) of shape (" + std::to_string(nj) + ",) each");
      lo = bounded(b[0], "bounds[0]", nj);
      hi = bounded(b[1], "bounds[1]", nj);
    }
    SolverReport report;
    SolveStatus st;
    IkRowVec T;
    if (!T_des.is_none()) T = to_vec(T_des, "T_des", r);
    if (urdf_) {
      spatial_problem(state[0], state[1], std::nullopt);
      const IkRowVec xdd = to_vec(xdd_des, "xdd_des", k);
      st = solve_ik(opt, *problem_, xdd, lo, hi, qdd, report, T_des.is_none() ? nullptr : &T);
    } else {
      planar_eval(state[0], state[1], false);
      capture::generalized_jacobian(pm_, *pws_);
      const Vector2d xdd = to_vec(xdd_des, "xdd_des", 2);
      VecX q_out(nj);
      st = capture::solve_ik(opt, *pws_, xdd, VecX(lo), VecX(hi), q_out, report, T_des.is_none() ? 0.0 : T[0]);
      qdd = q_out;
      planar_ik_problem(*pws_, *problem_);
    }
    const IkRowVec moment = problem_->R_moment * qdd + problem_->r_moment;
    // Finite inputs can still overflow (1e308 squared): a result that is not finite never says 'ok'.
    if (st == SolveStatus::kOk && !(qdd.allFinite() && moment.allFinite()))
      throw pyb::value_error("solve: the result is not finite (qdd or the reaction moment overflowed double "
                             "precision): the state, xdd_des, bounds or T_des are too large");
    pyb::dict d = report_dict(st, report);
    d["reaction_moment"] = vec_np(moment);
    return pyb::make_tuple(vec_np(qdd), d);
  }

  std::string repr() const {
    return "<capture.Model " + kind() + " '" + name_ + "': n=" + std::to_string(n()) + ", nq=" + std::to_string(nq()) +
           ", nv=" + std::to_string(nv()) + ">";
  }

 private:
  /// A 2-sequence (tuple, list), else ValueError(message).
  static pyb::sequence pair(const pyb::object& o, const std::string& message) {
    if (!pyb::isinstance<pyb::sequence>(o) || pyb::isinstance<pyb::str>(o) || pyb::len(o) != 2) throw pyb::value_error(message);
    return pyb::reinterpret_borrow<pyb::sequence>(o);
  }

  IkVec bounded(const pyb::handle& h, const char* name, int nj) {
    Arr a = Arr::ensure(h);
    if (!a || a.ndim() != 1 || a.shape(0) != nj)
      throw pyb::value_error(std::string(name) + ": expected shape (" + std::to_string(nj) + ",)" +
                             (a ? ", got " + shape_str(a) : std::string()));
    IkVec v(nj);
    for (int i = 0; i < nj; ++i) {
      v[i] = a.at(i);
      if (std::isnan(v[i])) throw pyb::value_error(std::string(name) + "[" + std::to_string(i) + "]: must not be NaN");
    }
    return v;
  }

  /// A planar model has one task, the end-effector's (x, y): `task` may only name it.
  static void planar_task(const std::optional<std::string>& task) {
    if (task && *task != "position_xy" && *task != "POSITION_XY")
      throw pyb::value_error("task: a planar model's task is the end-effector's (x, y): None or 'position_xy', got '" +
                             io::escape_control(task->substr(0, 40)) + "'");
  }

  void need_ee() const {
    if (!has_ee_)
      throw pyb::value_error("end_effector: this model has no end-effector (Model.from_urdf(text, end_effector='link'))");
  }

  /// Spatial q with the quaternion checked unit (to 1e-9): the core never renormalises an input.
  spatial::VecQ squ(const pyb::handle& q) const {
    const Eigen::VectorXd x = to_vec(q, "q", sm_.nq());
    const double norm = x.segment<4>(3).norm();
    if (std::abs(norm - 1.0) > 1e-9)
      throw pyb::value_error("q[3:7]: the base quaternion (w, x, y, z) must be unit, |quat| = " + std::to_string(norm));
    return x;
  }
  spatial::VecV svu(const pyb::handle& v) const { return to_vec(v, "v", sm_.nv()); }

  /// Planar forward_kinematics and compute_dynamics at (q, v) (v = 0 when `zero_v`); returns v.
  VecX planar_eval(const pyb::handle& q, const pyb::handle& v, bool zero_v) {
    const VecX pos = to_vec(q, "q", pm_.nv());
    const VecX vel = zero_v ? VecX(VecX::Zero(pm_.nv())) : VecX(to_vec(v, "v", pm_.nv()));
    capture::forward_kinematics(pm_, *pws_, pos, vel);
    capture::compute_dynamics(pm_, *pws_);
    return vel;
  }

  void spatial_problem(const pyb::handle& q, const pyb::handle& v, const std::optional<std::string>& task) {
    need_ee();
    const spatial::VecQ qq = squ(q);
    const spatial::VecV vv = svu(v);
    spatial::EndEffectorState ee;
    spatial::generalized_jacobian(sm_, qq, vv, ee_, task ? task_kind(*task) : task_, axes_, solver_.length_scale, *sws_,
                                  *problem_, ee);
  }

  bool urdf_ = false;
  std::string name_;
  Model pm_;
  std::unique_ptr<Workspace> pws_;
  spatial::SpatialModel sm_;
  std::unique_ptr<spatial::SpatialWorkspace> sws_;
  bool has_ee_ = false;
  spatial::EndEffectorFrame ee_;
  spatial::TaskKind task_ = spatial::TaskKind::kPosition;
  spatial::ReactionAxes axes_ = spatial::ReactionAxes::kXYZ;
  SolverOptions solver_;
  std::unique_ptr<IkProblem> problem_;
  std::optional<Eigen::VectorXd> q0_, v0_;
};

}  // namespace

void bind_model(pyb::module_& m) {
  using namespace pybind11::literals;
  pyb::class_<PyModel>(m, "Model", R"doc(A free-floating robot of the capture core: the planar engine's (kind 'planar')
or a URDF tree's (kind 'urdf'). All arrays are float64, SI units, world frame.

State layouts (the core's):
  planar: q = [x_b, y_b, theta_b, q_1..q_n] (nq = nv = 3 + n) [m, m, rad, rad], the base pose that of its
          centre of mass; v = [vx_b, vy_b, omega_b, qd_1..qd_n] [m/s, rad/s].
  urdf:   q = [p_base (3) [m]; quat (w, x, y, z) base -> world (unit); joints (n) [rad|m]] (nq = 7 + n);
          v = [v_base (3) [m/s] of the base frame's origin; omega_base (3) [rad/s]; qd (n)] (nv = 6 + n),
          all world frame. Accelerations vdot like v (classical).
Dynamics: H(q) vdot + c(q, v) = [0 (base); tau] (no gravity, no external force).
Bad shapes, non-finite values or a non-unit quaternion raise ValueError naming the argument.)doc")
      .def_static("from_scenario", &PyModel::from_scenario, "scenario"_a, "robots"_a = pyb::none(),
                  R"doc(The robot of a scenario (dict, JSON text or path; planar or URDF, robot.urdf_file resolved like
capture-sim: the scenario's folder, then `robots` or the default library). Validated like `capture-sim validate`
(capture.ScenarioError otherwise). The model keeps the scenario's end-effector, task, reaction axes, solver
thresholds and initial state. With a plant section it is the robot the controller plans on
(robot), not the perturbed plant the simulator integrates.)doc")
      .def_static("from_urdf", &PyModel::from_urdf, "text"_a, "end_effector"_a = pyb::none(), "offset"_a = pyb::none(),
                  "task"_a = "position", "reaction_axes"_a = "xyz",
                  R"doc(A URDF robot from its text (the root link is the free base). end_effector: the link whose frame
(plus `offset` [m], in that frame) is the end-effector point of generalized_jacobian and solve; task:
'position' (k = 3), 'pose' (k = 6: [x y z; rx ry rz]) or 'position_xy' (k = 2); reaction_axes: 'xyz' (r = 3) or 'z'.
Errors: capture.ScenarioError with one violation per problem (element, rule).)doc")
      .def_static("reference", [] { return PyModel::planar(reference_robot(), SolverOptions{}); },
                  "The planar reference robot (SPART's example, the paper's): base 100 kg, three 1 m, 10 kg links.")
      .def("__repr__", &PyModel::repr)
      .def_property_readonly("kind", &PyModel::kind, "'planar' or 'urdf'")
      .def_property_readonly("name", &PyModel::name, "the scenario's or the URDF robot's name")
      .def_property_readonly("n", &PyModel::n, "moving joints")
      .def_property_readonly("nq", &PyModel::nq, "size of q: 3 + n (planar), 7 + n (urdf)")
      .def_property_readonly("nv", &PyModel::nv, "size of v, vdot and H: 3 + n (planar), 6 + n (urdf)")
      .def_property_readonly("base_dof", &PyModel::base_dof, "3 (planar) or 6 (urdf): the leading entries of v")
      .def_property_readonly("total_mass", &PyModel::total_mass, "[kg]")
      .def_property_readonly("joint_names", &PyModel::joint_names, "n names (planar: joint1..jointn)")
      .def_property_readonly("body_names", &PyModel::body_names, "n + 1 names, the base first (planar: base, link1..)")
      .def_property_readonly("frame_names", &PyModel::frame_names, "urdf: every URDF link (end-effector candidates)")
      .def_property_readonly("end_effector", &PyModel::end_effector, "the end-effector link (urdf; None if not set)")
      .def_property_readonly("task_rows", &PyModel::task_rows, "k: rows of J*, b and xdd_des")
      .def_property_readonly("reaction_rows", &PyModel::reaction_rows, "r: rows of the reaction moment")
      .def_property_readonly("initial_state", &PyModel::initial_state, "(q, v) of the scenario; None otherwise")
      .def("mass_matrix", &PyModel::mass_matrix, "q"_a, "H(q) (nv x nv) [kg, kg m, kg m^2], composite-rigid-body algorithm")
      .def("bias", &PyModel::bias, "q"_a, "v"_a, "c(q, v) (nv): Coriolis, centrifugal, gyroscopic terms (RNEA at vdot = 0)")
      .def("forward_dynamics", &PyModel::forward_dynamics, "q"_a, "v"_a, "tau"_a,
           "vdot (nv) solving H vdot + c = [0; tau]; tau (n) [N m|N]")
      .def("inverse_dynamics_free_floating", &PyModel::inverse_dynamics_free_floating, "q"_a, "v"_a, "qdd"_a,
           "(vdot (nv), tau (n)): for joint accelerations qdd (n), the base acceleration the free base takes "
           "(vdot[:base_dof]; vdot[base_dof:] = qdd) and the joint torques that produce them")
      .def("generalized_jacobian", &PyModel::generalized_jacobian, "q"_a, "v"_a, "task"_a = pyb::none(),
           "(J_star (k x n), b (k)) with xdd_ee = J_star qdd + b under the free base (Umetani-Yoshida), "
           "exact at any momentum. Planar: k = 2 (x, y of the end-effector). urdf: the model's task or `task`.")
      .def("reaction_map", &PyModel::reaction_map, "q"_a, "v"_a, "task"_a = pyb::none(),
           "dict R_moment (r x n), r_moment (r), R_force, r_force: reaction on the base T = R_moment qdd + r_moment "
           "[N m] about the base CoM, F = R_force qdd + r_force [N], world")
      .def("momentum", &PyModel::momentum, "q"_a, "v"_a,
           "dict linear [kg m/s] (planar (2,), urdf (3,)) and angular [kg m^2/s] about the world origin "
           "(planar: float, urdf (3,))")
      .def("kinetic_energy", &PyModel::kinetic_energy, "q"_a, "v"_a, "1/2 v^T H v [J]")
      .def("end_effector_state", &PyModel::end_effector_state, "q"_a, "v"_a,
           "(position, velocity) of the end-effector point, world [m], [m/s] (planar (2,), urdf (3,))")
      .def("solve", &PyModel::solve, "kind"_a, "state"_a, "xdd_des"_a, "bounds"_a = pyb::none(), "T_des"_a = pyb::none(),
           R"doc((qdd (n), report dict): the core's solver (core/solvers.h) at state = (q, v) for the task acceleration
xdd_des (k) [m/s^2, rad/s^2]. kind: 'ls' (J*+ (xdd - b)), 'lse' (zero reaction moment with the task exact), 'lsei'
(lse within bounds = (qdd_lo, qdd_hi), each (n,) [rad/s^2], default +-inf), 'weighted'. T_des (r): desired reaction
moment [N m] (default 0). Thresholds: the scenario's solver section (from_scenario) or the defaults.
report: status ('ok', 'bounds_inconsistent', 'task_infeasible'), task_damped, reaction_damped, bounds_active,
reaction_raised, task_sigma, reaction_sigma, reaction_sigma_relative, infeasible_joint, reaction_moment (r).)doc");
}

}  // namespace capture::py
