// The spatial Generalized Jacobian and reaction model (core/spatial/jacobian.h).
//
// One pass of kinematics, CRBA and Newton-Euler at vdot = 0 (ws.H, ws.c and
// the bias accelerations ws.a_body), then the free base is eliminated through
// its unactuated rows with a fixed-size 6 x 6 Cholesky factor of H_bb:
//   vdot_base = -(A qdd + a0),  A = H_bb^-1 H_bm (6 x n),  a0 = H_bb^-1 c_b (6),
// vdot_base = [classical acceleration of the base origin; angular
// acceleration], world (core/spatial/model.h). Everything is linear algebra
// on fixed-capacity storage: nothing allocates.
#include "core/spatial/jacobian.h"

#include <cmath>
#include <limits>

namespace capture::spatial {
namespace {

/// Rows of the 6-row [angular; point] stack that each task keeps, in order.
constexpr int kPositionRows[] = {3, 4, 5};
constexpr int kPoseRows[] = {3, 4, 5, 0, 1, 2};
constexpr int kPositionXYRows[] = {3, 4};

const int* task_row_map(TaskKind t) {
  switch (t) {
    case TaskKind::kPosition:
      return kPositionRows;
    case TaskKind::kPose:
      return kPoseRows;
    case TaskKind::kPositionXY:
      return kPositionXYRows;
  }
  return kPositionRows;
}

void fill_nan(IkProblem& p) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  p.J.setConstant(nan);
  p.b.setConstant(nan);
  p.R_moment.setConstant(nan);
  p.r_moment.setConstant(nan);
  p.R_force.setConstant(nan);
  p.r_force.setConstant(nan);
}

}  // namespace

int task_rows(TaskKind t) {
  switch (t) {
    case TaskKind::kPosition:
      return 3;
    case TaskKind::kPose:
      return 6;
    case TaskKind::kPositionXY:
      return 2;
  }
  return 3;
}

int reaction_rows(ReactionAxes a) { return a == ReactionAxes::kZ ? 1 : 3; }

const char* to_string(TaskKind t) {
  switch (t) {
    case TaskKind::kPosition:
      return "POSITION";
    case TaskKind::kPose:
      return "POSE";
    case TaskKind::kPositionXY:
      return "POSITION_XY";
  }
  return "?";
}

const char* to_string(ReactionAxes a) { return a == ReactionAxes::kZ ? "Z" : "XYZ"; }

void generalized_jacobian(const SpatialModel& m, const VecQ& q, const VecV& v, const EndEffectorFrame& ee_frame,
                          TaskKind task, ReactionAxes axes, double length_scale, SpatialWorkspace& ws, IkProblem& p,
                          EndEffectorState& ee, const Vector6d* ee_wrench) {
  const int n = m.n;
  const int k = task_rows(task);
  const int r = reaction_rows(axes);
  p.n = n;
  p.J.resize(k, n);
  p.b.resize(k);
  p.R_moment.resize(r, n);
  p.r_moment.resize(r);
  p.R_force.resize(3, n);
  p.r_force.resize(3);
  p.task_row_scale.resize(k);
  const int* rows = task_row_map(task);
  for (int i = 0; i < k; ++i) p.task_row_scale[i] = rows[i] < 3 ? length_scale : 1.0;

  // H, c and the bias accelerations (vdot = 0) in one pass.
  mass_matrix_and_bias(m, q, v, ws);

  // The end-effector: point x from the base origin p_b (world axes), its
  // velocity, the frame's orientation and angular velocity.
  const Frame& F = m.frames[ee_frame.frame];
  const Placement& Xb = ws.X_world[F.body];
  const Vector3d x = Xb.R * (F.X_body.R * ee_frame.offset + F.X_body.p) + ws.p_rel[F.body];
  const Vector6d& V = ws.v_body[F.body];  // [omega; velocity of the body point at p_b]
  const Vector6d& A = ws.a_body[F.body];  // its spatial acceleration at vdot = 0
  ee.position = x + ws.X_world[0].p;
  ee.omega = V.head<3>();
  ee.velocity = V.tail<3>() + ee.omega.cross(x);
  ee.orientation = Quaterniond(Xb.R * F.X_body.R * ee_frame.rotation);
  ee.orientation.normalize();

  // Jdot v = [angular; classical point] acceleration at vdot = 0: the spatial
  // acceleration moved to the point plus omega x (point velocity).
  Vector6d bias;
  bias.head<3>() = A.head<3>();
  bias.tail<3>() = A.tail<3>() + A.head<3>().cross(x) + ee.omega.cross(ee.velocity);

  frame_jacobian(m, ws, ee_frame.frame, ee_frame.offset, ws.jac_frame);

  // Base elimination: H_bb vdot_b + H_bm qdd + c_b = 0. The factor and its
  // inverse are kept (ws.hbb): inverse_dynamics_free_floating at the same q
  // reuses the factor.
  const SpatialWorkspace::BaseBlockFactor* bb = base_block_factor(m, q, ws);
  if (bb == nullptr) {  // a massless base: a model error
    fill_nan(p);
    return;
  }
  const Matrix6d& Hbb_inv = bb->inv;
  ws.jac_base.resize(6, n);
  ws.jac_base.noalias() = Hbb_inv * ws.H.topRightCorner(6, n);  // A
  // With the end-effector wrench W: the base rows H_bb vdot_b + H_bm qdd + c_b = J_b^T W.
  Vector6d a0;
  if (ee_wrench) {
    ws.gen_ext.noalias() = ws.jac_frame.transpose() * *ee_wrench;
    const Vector6d c_b = ws.c.head<6>() - ws.gen_ext.head<6>();
    a0.noalias() = Hbb_inv * c_b;
  } else {
    a0 = Hbb_inv * ws.c.head<6>();
  }

  // J* = J_m - J_b A, b = Jdot v - J_b a0 (all six rows, then the task's).
  const auto J_b = ws.jac_frame.leftCols<6>();
  ws.jac_star.resize(6, n);
  ws.jac_star = ws.jac_frame.rightCols(n);
  ws.jac_star.noalias() -= J_b * ws.jac_base;
  const Vector6d b_full = bias - J_b * a0;
  for (int i = 0; i < k; ++i) {
    p.J.row(i) = ws.jac_star.row(rows[i]);
    p.b[i] = b_full[rows[i]];
  }

  // The reaction (base_reaction): with r_c = R_b com_b (origin to CoM, world),
  //   alpha = -(A_ang qdd + a0_ang), a_origin = -(A_lin qdd + a0_lin),
  //   T = I_W alpha + omega x I_W omega,
  //   F = m_b (a_origin + alpha x r_c + omega x (omega x r_c)),  alpha x r_c = -[r_c] alpha.
  const BodyInertia& B = m.inertia[0];
  const Matrix3d& R = ws.X_world[0].R;
  const Vector3d r_c = R * B.com;
  const Vector3d omega = v.segment<3>(3);
  const Matrix3d I_W = R * B.I_com * R.transpose();
  const Vector3d gyro = omega.cross(I_W * omega);
  const auto A_lin = ws.jac_base.topRows<3>();
  const auto A_ang = ws.jac_base.bottomRows<3>();
  const Vector3d a0_lin = a0.head<3>(), a0_ang = a0.tail<3>();
  if (axes == ReactionAxes::kZ) {
    p.R_moment.row(0).noalias() = -I_W.row(2) * A_ang;
    p.r_moment[0] = -I_W.row(2).dot(a0_ang) + gyro.z();
  } else {
    p.R_moment.noalias() = -I_W * A_ang;
    p.r_moment = -I_W * a0_ang + gyro;
  }
  const Matrix3d Rc = skew(r_c);
  p.R_force = -A_lin;
  p.R_force.noalias() += Rc * A_ang;
  p.R_force *= B.mass;
  p.r_force = B.mass * (Rc * a0_ang - a0_lin + omega.cross(omega.cross(r_c)));
}

Vector3d orientation_error(const Quaterniond& q_ee, const Quaterniond& q_goal) {
  // q_ee (x) q_goal^-1: the rotation from the goal to the end-effector, world
  // (left) frame. conjugate() = inverse for unit quaternions; the formulas
  // below use only the ratio of the vector part to w, so a common scale of
  // the inputs does not matter.
  Quaterniond d = q_ee * q_goal.conjugate();
  if (d.w() < 0.0) d.coeffs() = -d.coeffs();  // the same rotation, angle <= pi
  const Vector3d u = d.vec();
  const double s = u.norm(), w = d.w();
  // 2 Log: angle 2 atan2(s, w) about u / s.
  if (s < 1e-8 * w) {
    // atan2(s, w) / s = (1 / w) (1 - (s/w)^2 / 3 + ...), exact to round-off here.
    const double t = s / w;
    return (2.0 / w) * (1.0 - t * t / 3.0) * u;
  }
  return (2.0 * std::atan2(s, w) / s) * u;
}

}  // namespace capture::spatial
