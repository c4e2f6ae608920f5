// Spatial (URDF) scenarios: urdf_file resolution, conversion for the core,
// the spatial trajectory.csv and summary. Validation is in
// validate.cpp.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "scenario/scenario_io.h"
#include "scenario/uncertainty_io.h"
#include "urdf/urdf_loader.h"

namespace capture::io {
namespace fs = std::filesystem;

bool is_spatial(const v1::Scenario& s) {
  return s.robot().kind_case() == v1::Robot::kUrdf || s.robot().kind_case() == v1::Robot::kUrdfFile;
}

std::string robots_dir(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("CAPTURE_ROBOTS"); env && *env) return env;
#ifdef CAPTURE_ROBOTS_DIR
  std::error_code ec;
  if (fs::is_directory(CAPTURE_ROBOTS_DIR, ec)) return CAPTURE_ROBOTS_DIR;
#endif
  return "/usr/share/capture/robots";
}

namespace {

/// Looks `rel` up in `root`. 0: found (text filled); 1: absent; 2: present but breaks a rule (error filled).
int try_root(const fs::path& root, const fs::path& rel, std::string& text, std::string& why) {
  std::error_code ec;
  const fs::path candidate = root / rel;
  if (!fs::exists(fs::symlink_status(candidate, ec))) return 1;
  const fs::path real_root = fs::canonical(root, ec);
  if (ec) return 1;
  const fs::path real = fs::canonical(candidate, ec);
  if (ec) {
    why = "'" + candidate.string() + "' cannot be resolved: " + ec.message();
    return 2;
  }
  // Inside the root after resolving symlinks: the relative path from the root has no "..".
  const fs::path inside = real.lexically_relative(real_root);
  if (inside.empty() || *inside.begin() == "..") {
    why = "'" + candidate.string() + "' resolves to '" + real.string() + "', outside the folder '" + real_root.string() +
          "' (links out of it are not followed)";
    return 2;
  }
  if (!fs::is_regular_file(real, ec)) {
    why = "'" + candidate.string() + "' is not a regular file";
    return 2;
  }
  const auto size = fs::file_size(real, ec);
  if (ec || size > urdf_io::kMaxUrdfBytes) {
    why = "'" + candidate.string() + "' holds " + std::to_string(size) + " bytes, over the limit of " +
          std::to_string(urdf_io::kMaxUrdfBytes) + " (1 MiB)";
    return 2;
  }
  std::string err;
  if (!read_file(real.string(), text, err)) {
    why = err;
    return 2;
  }
  if (text.size() > urdf_io::kMaxUrdfBytes) {  // the file grew meanwhile
    why = "'" + candidate.string() + "' is over the limit of 1 MiB";
    return 2;
  }
  // robot.urdf is a protobuf string: UTF-8 only (XML's own default). Another
  // encoding would be rewritten on the way into scenario.json or refused by
  // the server's parser, so the recorded scenario would not be what ran.
  if (const std::size_t at = invalid_utf8_at(text); at != std::string_view::npos) {
    why = "'" + candidate.string() + "' is not UTF-8 text (byte " + std::to_string(at) +
          " starts no UTF-8 sequence; save the file as UTF-8)";
    return 2;
  }
  return 0;
}

}  // namespace

bool resolve_urdf_file(v1::Scenario& s, const std::string& scenario_dir, const std::string& library_dir, FieldError& error) {
  if (s.robot().kind_case() != v1::Robot::kUrdfFile) return true;
  const std::string name = s.robot().urdf_file();
  error.field = "robot.urdf_file";
  const fs::path rel(name);
  if (name.empty()) {
    error.rule = "must name a .urdf file";
    return false;
  }
  if (name.find('\0') != std::string::npos) {
    error.rule = "must not contain a NUL byte";
    return false;
  }
  if (rel.is_absolute() || rel.has_root_name() || rel.has_root_directory()) {
    error.rule = "must be a relative path (the scenario's folder or the robot library), got the absolute path '" + name + "'";
    return false;
  }
  for (const auto& part : rel)
    if (part == "..") {
      error.rule = "must not contain a '..' component, got '" + name + "'";
      return false;
    }
  std::string text, why;
  std::vector<std::string> tried;
  for (const std::string& root : {scenario_dir.empty() ? std::string(".") : scenario_dir, library_dir}) {
    if (root.empty()) continue;
    tried.push_back(root);
    const int r = try_root(root, rel, text, why);
    if (r == 2) {
      error.rule = why;
      return false;
    }
    if (r == 0) {
      s.mutable_robot()->set_urdf(std::move(text));  // replaces urdf_file (oneof)
      return true;
    }
  }
  error.rule = "'" + name + "' not found in";
  for (std::size_t i = 0; i < tried.size(); ++i) error.rule += (i ? ", '" : " '") + tried[i] + "'";
  error.rule += " (the scenario's folder, then the robot library: --robots, CAPTURE_ROBOTS)";
  return false;
}

namespace {

/// A validated quaternion field: absent (all 0) is the identity, else normalised (unit within 1e-6).
Eigen::Quaterniond unit_quaternion(const v1::Quaternion& q) {
  Eigen::Quaterniond e(q.w(), q.x(), q.y(), q.z());
  if (e.coeffs().squaredNorm() == 0.0) return Eigen::Quaterniond::Identity();
  return e.normalized();
}

bool pose_run(const spatial::SpatialScenario& sc) {
  return sc.method != spatial::SpatialMethod::kOpenLoop && sc.task == spatial::TaskKind::kPose;
}

bool grasp_run(const spatial::SpatialScenario& sc) {
  return sc.method != spatial::SpatialMethod::kOpenLoop && sc.grasp.model != spatial::GraspModel::kNone;
}

void set_vec3(v1::Vec3* p, const Eigen::Vector3d& v) {
  p->set_x(v.x());
  p->set_y(v.y());
  p->set_z(v.z());
}

}  // namespace

bool spatial_pose_columns(const v1::Scenario& s) {
  return is_spatial(s) && s.capture().method() != v1::Capture::OPEN_LOOP && s.capture().task() == v1::Capture::POSE;
}

int spatial_wheel_columns(const v1::Scenario& s) {
  if (!is_spatial(s) || !s.has_attitude_control()) return 0;
  const int w = s.attitude_control().wheels_size();
  return w == 0 ? static_cast<int>(spatial::default_wheels().size()) : std::min(w, spatial::kMaxWheels);
}

int spatial_wheel_columns(const spatial::SpatialScenario& sc) {
  return sc.attitude.enabled ? static_cast<int>(sc.attitude.wheels.size()) : 0;
}

bool spatial_grasp_columns(const spatial::SpatialScenario& sc) { return grasp_run(sc); }

bool spatial_grasp_columns(const v1::Scenario& s) {
  return is_spatial(s) && s.capture().method() != v1::Capture::OPEN_LOOP &&
         s.capture().grasp_model() != v1::Capture::NONE;
}

bool load_robot(const v1::Robot& robot, spatial::SpatialModel& model, std::vector<FieldError>& errors,
                std::vector<FieldError>* warnings) {
  urdf_io::BaseMount mount;
  urdf_io::LoadOptions options;
  if (robot.has_mount()) {
    const v1::BaseMount& b = robot.mount();
    if (!b.name().empty()) mount.name = b.name();
    mount.mass = b.mass();
    mount.com << b.com().x(), b.com().y(), b.com().z();
    const v1::SymmetricInertia& I = b.inertia();
    mount.I_com << I.ixx(), I.ixy(), I.ixz(), I.ixy(), I.iyy(), I.iyz(), I.ixz(), I.iyz(), I.izz();
    mount.X_base_root.R = unit_quaternion(b.root_pose().orientation()).toRotationMatrix();
    mount.X_base_root.p << b.root_pose().position().x(), b.root_pose().position().y(), b.root_pose().position().z();
    options.mount = &mount;
  }
  std::vector<urdf_io::UrdfError> errs;
  std::vector<urdf_io::UrdfWarning> warns;
  const bool ok = urdf_io::load_urdf(robot.urdf(), model, errs, &warns, options);
  errors.clear();
  for (const auto& e : errs) errors.push_back({"robot.urdf", e.to_string()});
  if (warnings != nullptr) {
    warnings->clear();
    const bool off = robot.joint_losses().off();
    for (const auto& w : warns)
      if (!(off && w.rule.starts_with("<dynamics>"))) warnings->push_back({"robot.urdf", w.to_string()});
    if (ok && off && model.has_losses())
      warnings->push_back({"robot.joint_losses.off", "the URDF's <dynamics> damping and friction are ignored"});
  }
  if (!ok) return false;
  if (robot.joint_losses().off()) {
    model.damping.clear();
    model.friction.clear();
  }
  if (robot.joint_losses().friction_smoothing_velocity() > 0.0)
    model.friction_smoothing_velocity = robot.joint_losses().friction_smoothing_velocity();
  return true;
}

spatial::SpatialScenario to_spatial(const v1::Scenario& s) {
  spatial::SpatialScenario c;
  c.name = s.name();
  if (s.robot().kind_case() != v1::Robot::kUrdf)
    throw std::invalid_argument("to_spatial: robot.urdf: no URDF text (resolve robot.urdf_file and validate first)");
  std::vector<FieldError> errors, warnings;
  if (!load_robot(s.robot(), c.model, errors, &warnings)) {
    std::string why = "to_spatial: robot.urdf: the URDF does not load (validate first)";
    if (!errors.empty()) why += ": " + errors.front().to_string();
    throw std::invalid_argument(why);
  }
  for (const FieldError& w : warnings) c.load_warnings.push_back(w.to_string());
  const int n = c.model.n;
  const auto& in = s.initial_state();
  c.q0.setZero(c.model.nq());
  c.v0.setZero(c.model.nv());
  c.q0.head<3>() << in.base_position().x(), in.base_position().y(), in.base_position().z();
  Eigen::Vector4d quat(in.base_orientation().w(), in.base_orientation().x(), in.base_orientation().y(),
                       in.base_orientation().z());
  if (quat.squaredNorm() == 0.0) quat << 1, 0, 0, 0;  // absent: identity
  c.q0.segment<4>(3) = quat.normalized();              // validated within 1e-6 of unit
  for (int i = 0; i < n && i < in.q_size(); ++i) c.q0[7 + i] = in.q(i);
  c.v0.head<3>() << in.base_linear_velocity().x(), in.base_linear_velocity().y(), in.base_linear_velocity().z();
  c.v0.segment<3>(3) << in.base_angular_velocity().x(), in.base_angular_velocity().y(), in.base_angular_velocity().z();
  for (int i = 0; i < n && i < in.qd_size(); ++i) c.v0[6 + i] = in.qd(i);
  const auto& ee = s.robot().end_effector();
  c.ee_frame = c.model.find_frame(ee.link());
  if (c.ee_frame < 0)
    throw std::invalid_argument("to_spatial: robot.end_effector.link: '" + ee.link() + "' is not a link of the URDF (validate first)");
  c.ee_offset << ee.offset().position().x(), ee.offset().position().y(), ee.offset().position().z();
  c.ee_rotation = unit_quaternion(ee.offset().orientation()).toRotationMatrix();
  c.torques.resize(n);
  for (int i = 0; i < n && i < s.open_loop().joints_size(); ++i) {
    const auto& j = s.open_loop().joints(i);
    c.torques[i] = {j.offset(), j.amplitude(), j.frequency(), j.phase()};
  }
  // Closed loop: method, task, reaction axes, target, capture, solver, limits.
  const auto& cap = s.capture();
  c.method = cap.method() == v1::Capture::FREE_SHAPE   ? spatial::SpatialMethod::kFreeShape
             : cap.method() == v1::Capture::PARAMETRIC ? spatial::SpatialMethod::kParametric
                                                       : spatial::SpatialMethod::kOpenLoop;
  c.task = cap.task() == v1::Capture::TASK_UNSPECIFIED ? spatial::TaskKind::kPosition
                                                       : static_cast<spatial::TaskKind>(cap.task() - 1);
  const auto& t = s.target();
  c.target.position0_world << t.position().x(), t.position().y(), t.position().z();
  c.target.velocity_world << t.velocity().x(), t.velocity().y(), t.velocity().z();
  // The body's orientation and spin, the grasp frame in its body (absent quaternions: identity).
  c.target.orientation0 = unit_quaternion(t.orientation());
  c.target.omega_world << t.angular_velocity().x(), t.angular_velocity().y(), t.angular_velocity().z();
  c.target.grasp_position_body << t.grasp().position().x(), t.grasp().position().y(), t.grasp().position().z();
  c.target.grasp_orientation_body = unit_quaternion(t.grasp().orientation());
  if (t.has_inertial()) {
    const v1::TargetInertial& in = t.inertial();
    spatial::TargetInertia ti;
    ti.mass = in.mass();
    ti.com_body << in.com().x(), in.com().y(), in.com().z();
    const v1::SymmetricInertia& I = in.inertia();
    ti.I_com_body << I.ixx(), I.ixy(), I.ixz(), I.ixy(), I.iyy(), I.iyz(), I.ixz(), I.iyz(), I.izz();
    c.target.set_inertia(ti);
  }
  c.capture = to_capture_options(cap);
  switch (cap.grasp_model()) {
    case v1::Capture::RIGID: c.grasp.model = spatial::GraspModel::kRigid; break;
    case v1::Capture::COMPLIANT: c.grasp.model = spatial::GraspModel::kCompliant; break;
    default: c.grasp.model = spatial::GraspModel::kNone; break;
  }
  if (cap.has_post_contact_damping()) c.grasp.post_contact_damping = cap.post_contact_damping();
  if (cap.has_grasp_max_force()) c.grasp.max_force = cap.grasp_max_force();
  if (cap.has_grasp_max_torque()) c.grasp.max_torque = cap.grasp_max_torque();
  auto vec = [](const v1::Vec3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); };
  c.grasp.stiffness = vec(cap.compliance().stiffness());
  c.grasp.damping = vec(cap.compliance().damping());
  c.grasp.angular_stiffness = vec(cap.compliance().angular_stiffness());
  c.grasp.angular_damping = vec(cap.compliance().angular_damping());
  const auto& sol = s.solver();
  c.reaction_axes = sol.reaction_axes() == v1::Solver::REACTION_AXES_UNSPECIFIED
                        ? spatial::ReactionAxes::kXYZ
                        : static_cast<spatial::ReactionAxes>(sol.reaction_axes() - 1);
  c.solver = to_solver_options(sol);
  if (!sol.has_reaction_sigma_threshold()) c.solver.reaction_sigma_threshold = kSpatialReactionSigmaThreshold;
  if (!sol.has_reaction_acceleration_ratio()) c.solver.reaction_acceleration_ratio = kSpatialReactionAccelerationRatio;
  // Per moving joint: the URDF's lower/upper (continuous joints: none) and
  // velocity (a URDF velocity of 0, urdfdom's value when the attribute is
  // missing, counts as no bound), with solver.joint_bounds' accelerations.
  c.limits.assign(n, JointLimits{});
  for (int i = 0; i < n; ++i) {
    const auto& u = c.model.limits[i + 1];
    c.limits[i].q_min = u.lower;
    c.limits[i].q_max = u.upper;
    if (u.velocity > 0) c.limits[i].qd_max = u.velocity;
  }
  for (const auto& b : sol.joint_bounds())
    for (int i = 0; i < n; ++i)
      if (c.model.joint_names[i + 1] == b.joint()) {
        if (b.has_qdd_min()) c.limits[i].qdd_min = b.qdd_min();
        if (b.has_qdd_max()) c.limits[i].qdd_max = b.qdd_max();
      }
  // LSEI's braking horizon: the time to stop from the velocity limit at the smaller acceleration bound, else
  // kDefaultBrakingTime (docs/solvers.md "LSEI").
  for (auto& L : c.limits) {
    const double a_brake = std::min(-L.qdd_min, L.qdd_max);
    L.braking_time = std::isfinite(L.qd_max) && std::isfinite(a_brake) && a_brake > 0.0 ? L.qd_max / a_brake
                                                                                          : kDefaultBrakingTime;
  }
  switch (s.robot().limit_policy()) {
    case v1::Robot::FAIL: c.limit_policy = spatial::LimitPolicy::kFail; break;
    case v1::Robot::OFF: c.limit_policy = spatial::LimitPolicy::kOff; break;
    default: c.limit_policy = spatial::LimitPolicy::kMonitor; break;
  }
  const auto& sim = s.sim();
  if (sim.has_dt()) c.sim.dt = sim.dt();
  c.sim.duration = sim.duration();
  c.sim.output_rate = sim.has_output_rate() ? sim.output_rate() : default_output_rate(c.sim.dt);
  if (sim.has_realtime_factor()) c.sim.realtime_factor = sim.realtime_factor();
  if (sim.has_control_rate()) c.sim.control_rate = sim.control_rate();  // closed loop; OPEN_LOOP: validated 0
  // Plant, sensing, actuators (scenario/uncertainty_io.h).
  c.plant_differs = to_plant(s, c.model, c.plant);
  c.sensing = to_sensing(s);
  c.actuators = to_actuators(s, &c.model, n);
  c.attitude = to_attitude_control(s);
  const v1::PostCapture& pc = s.post_capture();
  c.post_capture.method = pc.method() == v1::PostCapture::REACTIONLESS  ? spatial::PostCaptureMethod::kReactionless
                          : pc.method() == v1::PostCapture::DISTRIBUTED ? spatial::PostCaptureMethod::kDistributed
                                                                        : spatial::PostCaptureMethod::kHold;
  c.post_capture.joint_damping = pc.has_joint_damping() ? pc.joint_damping() : c.grasp.post_contact_damping;
  if (pc.has_joint_limit_margin()) c.post_capture.joint_limit_margin = pc.joint_limit_margin();
  return c;
}

spatial::AttitudeControlOptions to_attitude_control(const v1::Scenario& s) {
  spatial::AttitudeControlOptions a;
  if (!s.has_attitude_control()) return a;
  const v1::AttitudeControl& p = s.attitude_control();
  a.enabled = true;
  if (p.wheels_size() == 0) a.wheels = spatial::default_wheels();
  for (const v1::ReactionWheel& w : p.wheels()) {
    spatial::ReactionWheel r;
    r.axis = Eigen::Vector3d(w.axis().x(), w.axis().y(), w.axis().z()).normalized();  // unit within 1e-6 (validated)
    if (w.has_inertia()) r.inertia = w.inertia();
    if (w.has_max_torque()) r.max_torque = w.max_torque();
    if (w.has_max_speed()) r.max_speed = w.max_speed();
    r.initial_speed = w.initial_speed();
    a.wheels.push_back(r);
  }
  if (p.has_kp()) a.kp = p.kp();
  if (p.has_kd()) a.kd = p.kd();
  if (p.has_delay()) a.delay = p.delay();
  if (p.has_off_time()) a.off_time = p.off_time();
  return a;
}

std::string spatial_csv_header(int n, bool pose, bool grasp, int wheels) {
  std::string h =
      "t,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz,base_vx,base_vy,base_vz,base_wx,base_wy,base_wz,"
      "base_ax,base_ay,base_az,base_alphax,base_alphay,base_alphaz";
  for (const char* p : {"q", "dq", "ddq", "tau"})
    for (int i = 1; i <= n; ++i) h += "," + std::string(p) + std::to_string(i);
  h += ",ee_x,ee_y,ee_z,ee_vx,ee_vy,ee_vz,target_x,target_y,target_z,target_vx,target_vy,target_vz,"
       "reaction_fx,reaction_fy,reaction_fz,reaction_tx,reaction_ty,reaction_tz,s,ds,dds,err_pos,err_vel";
  if (pose)  // appended, so that the columns before keep their places
    h += ",ee_qw,ee_qx,ee_qy,ee_qz,ee_wx,ee_wy,ee_wz,target_qw,target_qx,target_qy,target_qz,target_wx,target_wy,"
         "target_wz,err_rot,err_wrot";
  if (grasp)  // appended after everything else: the grasp's constraint wrench and the target body's own state
    h += ",grasp_fx,grasp_fy,grasp_fz,grasp_tx,grasp_ty,grasp_tz,body_x,body_y,body_z,body_qw,body_qx,body_qy,"
         "body_qz,body_vx,body_vy,body_vz,body_wx,body_wy,body_wz";
  // attitude_control: each wheel's speed relative to the base [rad/s] and motor torque [N m], last.
  for (int i = 1; i <= wheels; ++i) h += ",wheel" + std::to_string(i) + "_speed";
  for (int i = 1; i <= wheels; ++i) h += ",wheel" + std::to_string(i) + "_torque";
  return h;
}

void append_spatial_csv_row(std::string& line, const spatial::SpatialSample& s, bool pose, bool grasp, int wheels) {
  auto put = [&](double v) {
    if (!line.empty()) line.push_back(',');
    append_double(line, v);
  };
  auto put_vec = [&](const auto& v) {
    for (int i = 0; i < v.size(); ++i) put(v[i]);
  };
  put(s.t);
  put_vec(s.base_position);
  put_vec(s.base_quat);
  put_vec(s.base_velocity);
  put_vec(s.base_omega);
  put_vec(s.base_acceleration);
  put_vec(s.base_alpha);
  put_vec(s.q);
  put_vec(s.dq);
  put_vec(s.ddq);
  put_vec(s.tau);
  put_vec(s.ee_position);
  put_vec(s.ee_velocity);
  put_vec(s.target_position);
  put_vec(s.target_velocity);
  put_vec(s.reaction_force);
  put_vec(s.reaction_moment);
  put(s.s);
  put(s.ds);
  put(s.dds);
  put(s.err_pos);
  put(s.err_vel);
  if (pose) {
    put_vec(s.ee_quat);
    put_vec(s.ee_omega);
    put_vec(s.target_quat);
    put_vec(s.target_omega);
    put(s.err_rot);
    put(s.err_wrot);
  }
  if (grasp) {
    put_vec(s.grasp_force);
    put_vec(s.grasp_torque);
    put_vec(s.body_position);
    put_vec(s.body_quat);
    put_vec(s.body_velocity);
    put_vec(s.body_omega);
  }
  for (int i = 0; i < wheels; ++i) put(i < s.wheel_speed.size() ? s.wheel_speed[i] : 0.0);
  for (int i = 0; i < wheels; ++i) put(i < s.wheel_torque.size() ? s.wheel_torque[i] : 0.0);
}

SpatialCsvSink::SpatialCsvSink(std::FILE* f, int n, bool pose, bool grasp, int wheels)
    : f_(f), pose_(pose), grasp_(grasp), wheels_(wheels) {
  const std::string h = spatial_csv_header(n, pose, grasp, wheels) + "\n";
  std::fwrite(h.data(), 1, h.size(), f_);
  line_.reserve(8192);
}

SpatialCsvSink::SpatialCsvSink(std::FILE* f, const spatial::SpatialScenario& sc)
    : SpatialCsvSink(f, sc.model.n, pose_run(sc), grasp_run(sc), spatial_wheel_columns(sc)) {}

void SpatialCsvSink::on_sample(const spatial::SpatialSample& s) {
  line_.clear();
  append_spatial_csv_row(line_, s, pose_, grasp_, wheels_);
  line_.push_back('\n');
  std::fwrite(line_.data(), 1, line_.size(), f_);
}

v1::RunSummary to_proto(const spatial::SpatialSummary& s, const spatial::SpatialScenario& sc) {
  v1::RunSummary p;
  p.set_outcome(to_string(s.outcome));
  p.set_failure(s.failure.data());
  p.set_max_abs_reaction_torque(s.max_abs_reaction_torque);
  p.set_rms_reaction_torque(s.rms_reaction_torque);
  p.set_max_abs_reaction_force(s.max_abs_reaction_force);
  p.set_base_attitude_drift(s.base_attitude_drift);
  for (int i = 0; i < s.max_abs_dq.size(); ++i) p.add_max_abs_dq(s.max_abs_dq[i]);
  for (int i = 0; i < s.max_abs_ddq.size(); ++i) p.add_max_abs_ddq(s.max_abs_ddq[i]);
  p.set_ee_path_length(s.ee_path_length);
  p.set_linear_momentum_drift(s.linear_momentum_drift);
  p.set_angular_momentum_drift(s.angular_momentum_drift);
  p.set_steps(s.steps);
  p.set_final_time(s.final_time);
  for (const Event& e : s.events) {
    auto* pe = p.add_events();
    pe->set_t(e.t);
    pe->set_kind(to_string(e.kind));
    pe->set_value(e.value);
    pe->set_detail(e.detail.data());
  }
  p.set_events_dropped(s.events_dropped);
  p.set_final_base_rate(s.final_base_rate);
  p.set_final_attitude_error(s.final_attitude_error);
  p.set_joint_travel(s.joint_travel);
  for (const std::string& w : sc.load_warnings) p.add_warnings(w);
  p.set_limit_policy(spatial::to_string(sc.limit_policy));
  const spatial::JointLimitPeaks& pk = s.limit_peaks;
  for (int j = 0; j < sc.model.n && j < pk.q_min.size(); ++j) {
    const spatial::SpatialJointLimits& L = sc.model.limits[j + 1];
    auto* jl = p.add_joint_limits();
    jl->set_joint(sc.model.joint_names[j + 1]);
    const bool seen = std::isfinite(pk.q_min[j]);  // no row at all: a run that failed before its first step
    jl->set_q_min(seen ? pk.q_min[j] : 0.0);
    jl->set_q_max(seen ? pk.q_max[j] : 0.0);
    const double qd = j < s.max_abs_dq.size() ? s.max_abs_dq[j] : 0.0;
    jl->set_max_abs_qd(qd);
    jl->set_max_abs_tau(pk.max_abs_tau[j]);
    bool within = true;
    if (std::isfinite(L.lower)) {
      jl->set_lower(L.lower);
      within = within && !(seen && pk.q_min[j] < L.lower);
    }
    if (std::isfinite(L.upper)) {
      jl->set_upper(L.upper);
      within = within && !(seen && pk.q_max[j] > L.upper);
    }
    if (std::isfinite(L.velocity)) {
      jl->set_velocity(L.velocity);
      within = within && qd <= L.velocity;
    }
    if (std::isfinite(L.effort)) {
      jl->set_effort(L.effort);
      within = within && pk.max_abs_tau[j] <= L.effort;
    }
    jl->set_within(within);
  }
  switch (sc.method) {
    case spatial::SpatialMethod::kOpenLoop:
      p.set_method("OPEN_LOOP");
      break;
    case spatial::SpatialMethod::kFreeShape:
    case spatial::SpatialMethod::kParametric:
      p.set_method(sc.method == spatial::SpatialMethod::kFreeShape ? "FREE_SHAPE" : "PARAMETRIC");
      p.set_solver(s.solver.empty() ? to_string(sc.solver.kind) : s.solver);
      p.set_task(spatial::to_string(sc.task));
      if (sc.solver.kind != SolverKind::kLS) p.set_reaction_axes(spatial::to_string(sc.reaction_axes));  // LS: unused
      p.set_captured(s.captured);
      p.set_capture_time(s.capture_time);
      p.set_capture_position_error(s.capture_position_error);
      p.set_capture_velocity_error(s.capture_velocity_error);
      p.set_held(s.held);
      p.set_capture_lost_time(s.capture_lost_time);
      p.set_capture_lost_position_error(s.capture_lost_position_error);
      p.set_capture_lost_velocity_error(s.capture_lost_velocity_error);
      p.set_hold_max_position_error(s.hold_max_position_error);
      p.set_hold_max_velocity_error(s.hold_max_velocity_error);
      // Never met (a run that ended before its first solve): 0, as JSON has no infinity.
      p.set_min_task_sigma(std::isfinite(s.min_task_sigma) ? s.min_task_sigma : 0.0);
      p.set_min_reaction_sigma(std::isfinite(s.min_reaction_sigma) ? s.min_reaction_sigma : 0.0);
      if (sc.task == spatial::TaskKind::kPose) {  // else 0
        p.set_capture_orientation_error(s.capture_orientation_error);
        p.set_capture_angular_velocity_error(s.capture_angular_velocity_error);
        p.set_hold_max_orientation_error(s.hold_max_orientation_error);
        p.set_hold_max_angular_velocity_error(s.hold_max_angular_velocity_error);
      }
      break;
  }
  if (grasp_run(sc)) {
    const spatial::GraspFigures& g = s.grasp;
    p.set_grasp_model(spatial::to_string(sc.grasp.model));
    if (g.made) {
      set_vec3(p.mutable_contact_relative_velocity(), g.relative_velocity);
      set_vec3(p.mutable_contact_relative_angular_velocity(), g.relative_omega);
      if (sc.grasp.model == spatial::GraspModel::kRigid) {
        set_vec3(p.mutable_grasp_linear_impulse(), g.linear_impulse);
        set_vec3(p.mutable_grasp_angular_impulse(), g.angular_impulse);
      }
      p.set_contact_energy_lost(g.energy_lost);
      set_vec3(p.mutable_base_velocity_before_contact(), g.base_velocity_before);
      set_vec3(p.mutable_base_angular_velocity_before_contact(), g.base_omega_before);
      set_vec3(p.mutable_base_velocity_after_contact(), g.base_velocity_after);
      set_vec3(p.mutable_base_angular_velocity_after_contact(), g.base_omega_after);
      p.set_grasp_peak_force(g.peak_force);
      p.set_grasp_peak_torque(g.peak_torque);
      p.set_grasp_held(!g.lost);
      p.set_grasp_lost_time(g.lost_time);
    }
  }
  if (sc.attitude.enabled && grasp_run(sc) && s.grasp.made) {
    const spatial::WheelFigures& w = s.wheels;
    if (w.at_rest) p.set_time_to_rest(w.time_to_rest);
    p.set_peak_attitude_error(w.peak_attitude_error);
    p.set_peak_wheel_momentum(w.peak_wheel_momentum);
    p.set_wheel_momentum_capacity(w.wheel_momentum_capacity);
    p.set_peak_wheel_speed_fraction(w.peak_speed_fraction);
    p.set_peak_assembly_momentum(w.peak_assembly_momentum);
    p.set_peak_wheel_torque(w.peak_wheel_torque);
    p.set_wheel_torque_capacity(w.wheel_torque_capacity);
    p.set_peak_arm_moment(w.peak_arm_moment);
    p.set_peak_wheel_moment(w.peak_wheel_moment);
    p.set_peak_net_moment(w.peak_net_moment);
    p.set_wheel_saturation_events(w.saturation_events);
    p.set_energy_dissipated(w.energy_at_contact - w.energy_final);
  }
  for (int i = 1; i <= sc.model.n; ++i) p.add_joint_names(sc.model.joint_names[i]);
  p.set_trajectory_format("spatial/1");
  p.set_max_recovery_torque(s.max_recovery_torque);
  fill_uncertainty(s.uncertainty, p);
  return p;
}

}  // namespace capture::io
