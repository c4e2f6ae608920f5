// Reaction wheels on a free-floating base and the base's attitude controller
// (docs/capture.md "Bringing the stack to rest").
//
// The wheels are balanced axisymmetric rotors on the base: their mass and
// their inertia with the rotor locked are part of the base body (the URDF
// base's figures include them). Rotor i spins about the unit axis a_i (base
// frame) at Omega_i [rad/s] relative to the base, with axial inertia J_i; the
// spin relative to the base adds the momentum
//   h_r = R sum_i J_i Omega_i a_i            [kg m^2/s] world, a free vector,
// and the motor torque tau_i acts on rotor i (its opposite on the base):
//   J_i (a_i^W . omegadot_base + Omegadot_i) = tau_i,  a_i^W = R a_i.
// Eliminating Omegadot_i, the robot's equations H vdot + c = [0; tau_arm]
// (wheels locked) become, in the base's angular rows (3..5),
//   (H - E A_W J A_W^T E^T) vdot + c + E (omega x h_r + A_W tau_w) = [0; tau_arm]:
// the base loses the rotors' axial inertia, which the motors then drive. With
// the motors holding each wheel's relative speed (the controller off),
// Omegadot = 0 and tau_i = J_i a_i^W . omegadot: H vdot + c + E omega x h_r = [0; tau_arm].
// Without wheels none of this runs.
#pragma once

#include <Eigen/Cholesky>
#include <vector>

#include "core/spatial/model.h"

namespace capture::spatial {

inline constexpr int kMaxWheels = 8;

using VecW = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWheels, 1>;
using Mat3W = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxWheels>;
using MatW3 = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxWheels, 3>;

/// One wheel. The defaults: a small servicer's wheel, the order of magnitude of commercial
/// small-satellite wheels (a few 0.01 kg m^2, 0.1-0.3 N m, 5000-6000 rpm = 520-630 rad/s).
struct ReactionWheel {
  Vector3d axis = Vector3d::UnitZ();  ///< unit, base frame
  double inertia = 0.05;              ///< [kg m^2] axial
  double max_torque = 0.2;            ///< [N m] |motor torque|
  double max_speed = 600.0;           ///< [rad/s] |speed relative to the base|
  double initial_speed = 0.0;         ///< [rad/s] relative to the base at t = 0
};

/// The three default wheels along the base's x, y and z axes.
std::vector<ReactionWheel> default_wheels();

/// attitude_control: the wheels and the quaternion-feedback PD law
///   T = -I_b (kp e + kd omega_b) (base frame),  e = 2 sgn(w) vec(q_ref^-1 q_b),
/// on from `delay` after contact until `off_time` after contact.
struct AttitudeControlOptions {
  bool enabled = false;
  std::vector<ReactionWheel> wheels;  ///< 1..kMaxWheels, axes spanning 3D
  double kp = 0.25;                   ///< [1/s^2]
  double kd = 1.0;                    ///< [1/s]
  double delay = 0.1;                 ///< [s] after contact
  double off_time = kInf;             ///< [s] after contact
};

/// What the arm does after contact (post_capture.method).
enum class PostCaptureMethod {
  kHold,          ///< the task rows a_ee_rel = -k_d v_ee_rel through the scenario's solver
  kReactionless,  ///< the same rows, reaction moment held at zero (LSE), until the null space or a joint range ends
  kDistributed,   ///< every joint damped relative to the base, scaled to the wheels' torque; the wheels hold the base
};
const char* to_string(PostCaptureMethod m);

struct PostCaptureOptions {
  PostCaptureMethod method = PostCaptureMethod::kHold;
  double joint_damping = 1.0;        ///< [1/s] DISTRIBUTED: qdd = -k qd (scaled)
  double joint_limit_margin = 0.05;  ///< [rad or m] REACTIONLESS ends this close to a position limit
};

/// DISTRIBUTED's scale s in [0, 1] on the joint damping: the largest with |T0 + s (T1 - T0)| <= cap, T0 the
/// arm's predicted reaction moment at qdd = 0, T1 at the full damping (the reaction is affine in qdd); when
/// |T0| >= cap already, the s in [0, 1] that makes |T| smallest.
double reaction_scale(const Vector3d& T0, const Vector3d& T1, double cap);

/// After contact, "at rest": |omega_base|, |omega_target| and every |qd_i| under these (the stack keeps its
/// linear momentum, the wheels keep spinning).
inline constexpr double kRestAngularVelocity = 1e-3;  ///< [rad/s]
inline constexpr double kRestJointRate = 1e-3;        ///< [rad/s] or [m/s]

/// attitude_control's figures (summary.json), from contact to the run's end; world frame.
struct WheelFigures {
  double peak_attitude_error = 0.0;       ///< [rad] base attitude against its attitude at contact
  double peak_wheel_momentum = 0.0;       ///< [N m s] max over wheels and time of |J_i Omega_i|
  double wheel_momentum_capacity = 0.0;   ///< [N m s] max_i J_i max_speed_i
  double peak_speed_fraction = 0.0;       ///< max over wheels and time of |Omega_i| / max_speed_i
  double peak_assembly_momentum = 0.0;    ///< [N m s] max |h_r|, the assembly's relative momentum
  double peak_wheel_torque = 0.0;         ///< [N m] max |tau_i| of the motors (driven and holding)
  double wheel_torque_capacity = 0.0;     ///< [N m] max_i max_torque_i
  double peak_arm_moment = 0.0;           ///< [N m] |moment of the arm on the base| after contact
  double peak_wheel_moment = 0.0;         ///< [N m] |moment of the wheels on the base| after contact
  double peak_net_moment = 0.0;           ///< [N m] |their sum| after contact
  int saturation_events = 0;              ///< wheel_saturated events
  bool at_rest = false;                   ///< event at_rest happened
  double time_to_rest = 0.0;              ///< [s] from contact to at_rest
  double energy_at_contact = 0.0;         ///< [J] kinetic, robot (rotors locked) + target, just after contact
  double energy_final = 0.0;              ///< [J] at the run's end
};

/// The constant assembly, in fixed storage (no heap in the step loop).
struct WheelAssembly {
  int nw = 0;
  Mat3W A;                 ///< axes as columns, base frame
  VecW J, max_torque, max_speed;
  MatW3 A_pinv;            ///< A^T (A A^T)^-1: tau = -A_pinv T gives A (-tau)... = T on the base
  void init(const std::vector<ReactionWheel>& w);
  /// [kg m^2/s] h_r = R A (J .* Omega), world.
  Vector3d momentum(const Matrix3d& R, const VecW& Omega) const;
  /// [J] what the relative spin adds to the locked robot's kinetic energy: omega . h_r + sum J_i Omega_i^2 / 2.
  double energy(const Matrix3d& R, const Vector3d& omega, const VecW& Omega) const;
};

/// Scratch of wheel_dynamics, sized once.
struct WheelWorkspace {
  void init(int nv);
  MatV Hp;
  VecV rhs;
  Eigen::LLT<MatV> llt;
};

/// The wheels' correction of a robot acceleration vdot that solves H vdot = f (the locked-wheel equations
/// with every other force in f), at base rotation R and rate omega (world): vdot solves the equations with
/// the wheels afterwards. driven: tau holds the motor torques (input), Omegadot their result; else the motors
/// hold the relative speeds: Omegadot = 0 and tau receives the torques that takes. False if the reduced
/// inertia is not positive definite (vdot then NaN).
bool wheel_dynamics(const WheelAssembly& w, const Matrix3d& R, const Vector3d& omega, const VecW& Omega, bool driven,
                    const MatV& H, VecV& vdot, VecW& tau, VecW& Omegadot, WheelWorkspace& ws);

/// The attitude error e = 2 sgn(w) vec(q_ref^-1 q) [rad], base frame (the rotation vector for small errors).
Vector3d attitude_error_body(const Quaterniond& q, const Quaterniond& q_ref);

/// What the motors are asked for and what they give.
struct WheelCommand {
  VecW tau;                 ///< [N m] applied motor torques
  VecW tau_asked;           ///< [N m] before the limits
  Vector3d T_asked = Vector3d::Zero();  ///< [N m] the law's torque on the base, base frame
  double torque_scale = 1.0;            ///< < 1: scaled to the max_torque of the wheel at its bound
  int torque_wheel = -1;                ///< that wheel (0-based), -1: none
  int speed_wheel = -1;                 ///< a wheel at max_speed whose torque was cut (the first), -1: none
};

/// The PD law's base torque T = -I_b (kp e + kd omega_b) turned into motor torques tau = -A^+ T, all scaled
/// together by one factor onto the bound of the wheel that needs it most; a wheel at |Omega| >= max_speed
/// whose torque would speed it further gets 0 (its reported speed limit).
void wheel_command(const WheelAssembly& w, const AttitudeControlOptions& o, const Matrix3d& I_b,
                   const Vector3d& e_body, const Vector3d& omega_body, const VecW& Omega, WheelCommand& out);

}  // namespace capture::spatial
