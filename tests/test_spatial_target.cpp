// SpatialTarget, the 3D target's closed-form motion (core/spatial/target.h),
// checked against independent computations: central finite differences of the
// grasp point and the grasp frame's quaternion (velocity, acceleration, angular
// velocity from q' q^-1), R(t) = exp([w] t) R0 against an RK4 integration of
// R' = [w] R and against Rodrigues' formula written out here, and the
// non-tumbling case without grasp offset equal to the straight line bit for bit.
#include <gtest/gtest.h>

#include <cmath>

#include "core/capture_laws.h"
#include "core/spatial/target.h"

namespace capture::spatial {
namespace {

Eigen::Matrix3d skew(const Vector3d& w) {
  Eigen::Matrix3d K;
  K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return K;
}

/// A tumbling target: |omega| = 0.08 rad/s about a tilted axis, grasp 0.25 m from the body origin, a tilted
/// grasp frame, drifting.
SpatialTarget tumbling_target() {
  SpatialTarget T;
  T.position0_world = Vector3d(1.2, -0.4, 2.1);
  T.velocity_world = Vector3d(0.01, -0.004, 0.003);
  T.orientation0 = Quaterniond(Eigen::AngleAxisd(0.7, Vector3d(0.2, 1.0, -0.3).normalized()));
  T.omega_world = 0.08 * Vector3d(0.3, -0.4, 1.0).normalized();
  T.grasp_position_body = Vector3d(0.15, 0.1, -0.17);
  T.grasp_orientation_body = Quaterniond(Eigen::AngleAxisd(-1.1, Vector3d(1.0, 0.5, 0.2).normalized()));
  return T;
}

TEST(SpatialTarget, GraspStateMatchesFiniteDifferences) {
  const SpatialTarget T = tumbling_target();
  ASSERT_TRUE(T.tumbling());
  const double h = 1e-3;  // [s] central differences: truncation ~ h^2 |w|^3 |r_g| ~ 1e-10
  for (double t : {0.0, 3.7, 21.0, 80.0}) {
    const GraspState g = T.grasp(t), gp = T.grasp(t + h), gm = T.grasp(t - h);
    const Vector3d v_fd = (gp.position - gm.position) / (2 * h);
    const Vector3d a_fd = (gp.position - 2 * g.position + gm.position) / (h * h);
    const Vector3d a_fd_v = (gp.velocity - gm.velocity) / (2 * h);
    EXPECT_LE((g.velocity - v_fd).norm(), 1e-9) << "t = " << t;
    EXPECT_LE((g.acceleration - a_fd).norm(), 1e-7) << "t = " << t;  // second difference: round-off 1e-16 / h^2
    EXPECT_LE((g.acceleration - a_fd_v).norm(), 1e-10) << "t = " << t;
    // The acceleration is centripetal: |a| = |w|^2 * (distance of the grasp point from the spin axis through c(t)).
    const Vector3d r = g.position - T.position(t), w = T.omega_world;
    const Vector3d r_perp = r - r.dot(w) / w.squaredNorm() * w;
    EXPECT_NEAR(g.acceleration.norm(), w.squaredNorm() * r_perp.norm(), 1e-15);
    EXPECT_LE((g.acceleration + w.squaredNorm() * r_perp).norm(), 1e-15);  // toward the axis
    // Angular velocity from the quaternion derivative: q' = 1/2 (0, w) q (world), so (0, w) = 2 q' q^-1.
    Eigen::Vector4d qp = gp.orientation.coeffs(), qm = gm.orientation.coeffs();
    if (qp.dot(g.orientation.coeffs()) < 0) qp = -qp;
    if (qm.dot(g.orientation.coeffs()) < 0) qm = -qm;
    Quaterniond qd;
    qd.coeffs() = (qp - qm) / (2 * h);
    const Quaterniond wq = qd * g.orientation.conjugate();
    EXPECT_LE((2.0 * wq.vec() - g.omega).norm(), 1e-9) << "t = " << t;
    EXPECT_LE(std::abs(wq.w()), 1e-9);  // unit quaternion: q' q^-1 is pure
    EXPECT_NEAR(g.orientation.norm(), 1.0, 1e-15);
    // The grasp frame is R(t) R_g, the grasp point c(t) + R(t) r_g (matrix products, not quaternion ones).
    const Eigen::Matrix3d R = T.orientation(t).toRotationMatrix();
    EXPECT_LE((g.orientation.toRotationMatrix() - R * T.grasp_orientation_body.toRotationMatrix()).norm(), 1e-14);
    EXPECT_LE((g.position - (T.position0_world + t * T.velocity_world + R * T.grasp_position_body)).norm(), 1e-14);
  }
}

TEST(SpatialTarget, OrientationIsTheExponentialOfTheConstantSpin) {
  const SpatialTarget T = tumbling_target();
  const Vector3d w = T.omega_world;
  const Eigen::Matrix3d R0 = T.orientation0.toRotationMatrix();
  // RK4 on the matrix ODE R' = [w] R from R0 (no exponential, no quaternion).
  const double tf = 40.0, dt = 0.01;  // [s] |w| dt = 8e-4: RK4 error ~ (|w| dt)^5 per step
  const Eigen::Matrix3d K = skew(w);
  Eigen::Matrix3d R = R0;
  double worst = 0.0;
  const int steps = static_cast<int>(std::lround(tf / dt));
  for (int i = 1; i <= steps; ++i) {
    const Eigen::Matrix3d k1 = K * R, k2 = K * (R + 0.5 * dt * k1), k3 = K * (R + 0.5 * dt * k2),
                          k4 = K * (R + dt * k3);
    R += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    if (i % 500 == 0) worst = std::max(worst, (T.orientation(i * dt).toRotationMatrix() - R).norm());
  }
  EXPECT_LE(worst, 1e-11);
  // Rodrigues' formula for exp([w] t), written out.
  for (double t : {0.5, 10.0, 39.3, 150.0}) {
    const double th = w.norm() * t;
    const Eigen::Matrix3d Kn = skew(w.normalized());
    const Eigen::Matrix3d E = Eigen::Matrix3d::Identity() + std::sin(th) * Kn + (1 - std::cos(th)) * Kn * Kn;
    EXPECT_LE((T.orientation(t).toRotationMatrix() - E * R0).norm(), 1e-14) << "t = " << t;
  }
}

TEST(SpatialTarget, NoSpinNoOffsetIsTheStraightLineBitForBit) {
  SpatialTarget T;
  T.position0_world = Vector3d(0.714, 0.1, 2.472);
  T.velocity_world = Vector3d(-0.01, 0.005, 0.004);
  T.orientation0 = Quaterniond(Eigen::AngleAxisd(0.3, Vector3d(0.0, 0.6, 0.8)));
  ASSERT_FALSE(T.tumbling());
  for (double t : {0.0, 0.001, 1.234, 7.0, 9.999}) {
    const GraspState g = T.grasp(t);
    const Vector3d line = T.position0_world + t * T.velocity_world;
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(g.position[i], line[i]) << "t = " << t;
      EXPECT_EQ(g.velocity[i], T.velocity_world[i]);
      EXPECT_EQ(g.acceleration[i], 0.0);
      EXPECT_EQ(g.omega[i], 0.0);
    }
    EXPECT_LE((g.orientation.coeffs() - T.orientation0.coeffs()).norm(), 4e-16);  // R0 R_g, R_g = identity (renormalised: an ulp)
  }
}


// The start blend toward the accelerating grasp point (core/capture_laws.h): on the reference itself
// (x = r(t), v = r'(t)) the command is r''(t). r is built here from its definition r = x0 + sigma(t/Tb) (p_g(t) - x0)
// and differentiated by central differences; the constant-velocity overload (a_T dropped) misses sigma a_T.
TEST(SpatialTarget, StartBlendFeedsTheReferenceAccelerationForward) {
  const SpatialTarget T = tumbling_target();
  const Vector3d x0(1.0, -0.1, 1.9);
  const double Tb = 2.0, kp = 7.7, kd = 5.0, h = 1e-4;
  auto r = [&](double t) {
    const double u = t / Tb, sig = u * u * u * (10 - 15 * u + 6 * u * u);
    return Vector3d(x0 + sig * (T.grasp(t).position - x0));
  };
  for (double t : {0.3, 1.0, 1.7}) {
    const Vector3d rd = (r(t + h) - r(t - h)) / (2 * h), rdd = (r(t + h) - 2 * r(t) + r(t - h)) / (h * h);
    const spatial::GraspState g = T.grasp(t);
    const Vector3d cmd = start_blend_command<Vector3d>(kp, kd, t, Tb, x0, r(t), rd, g.position, g.velocity, g.acceleration);
    EXPECT_LE((cmd - rdd).norm(), 2e-6) << "t = " << t;  // second difference round-off ~ 1e-16 / h^2
    const Vector3d cv = start_blend_command<Vector3d>(kp, kd, t, Tb, x0, r(t), rd, g.position, g.velocity);
    const double u = t / Tb, sig = u * u * u * (10 - 15 * u + 6 * u * u);
    EXPECT_NEAR((cv - rdd).norm(), sig * g.acceleration.norm(), 2e-6) << "t = " << t;
    EXPECT_GT(sig * g.acceleration.norm(), 1e-5);  // the missing term is well above the tolerance
  }
  // From u = 1 on: the feed-forward free-shape law.
  const spatial::GraspState g = T.grasp(Tb);
  const Vector3d x(1.1, 0.0, 2.0), v(0.01, 0.02, -0.03);
  EXPECT_LE((start_blend_command<Vector3d>(kp, kd, Tb, Tb, x0, x, v, g.position, g.velocity, g.acceleration) -
             free_shape_command<Vector3d>(kp, kd, x, v, g.position, g.velocity, g.acceleration))
                .norm(),
            1e-14);
}

}  // namespace
}  // namespace capture::spatial
