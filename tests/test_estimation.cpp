// The random numbers, the target filters and the sensed
// target (core/uncertainty/{rng,filter,sensor}.h), each against an
// independent computation: published test vectors, sample moments, a batch
// weighted least-squares fit, the chi-square band of the NEES.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "core/spatial/jacobian.h"
#include "core/uncertainty/filter.h"
#include "core/uncertainty/rng.h"
#include "core/uncertainty/sensor.h"

namespace capture {
namespace {

// --- Random numbers -----------------------------------------------------------------------------------------

TEST(Rng, Splitmix64MatchesThePublishedTestVector) {
  // Vigna's splitmix64.c seeded with 1234567 (the Rosetta Code "Splitmix64" task's published sequence).
  std::uint64_t state = 1234567;
  const std::uint64_t expected[5] = {6457827717110365317ULL, 3203168211198807973ULL, 9817491932198370423ULL,
                                     4593380528125082431ULL, 16408922859458223821ULL};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(splitmix64(state), expected[i]) << i;
    EXPECT_EQ(derive_seed(1234567, i), expected[i]) << "derive_seed is splitmix64's output number i, in O(1)";
  }
}

TEST(Rng, Xoshiro256StarStarMatchesTheReferenceAlgorithm) {
  // Reference: xoshiro256starstar.c (Blackman, Vigna), its state the first four splitmix64 outputs of 42,
  // run by a separate Python transcription of both reference files (not by this code).
  Rng r(42);
  const std::uint64_t expected[4] = {1546998764402558742ULL, 6990951692964543102ULL, 12544586762248559009ULL,
                                     17057574109182124193ULL};
  for (std::uint64_t e : expected) EXPECT_EQ(r.next(), e);
}

TEST(Rng, NormalSamplerHasTheMomentsOfAStandardNormal) {
  Rng r(7);
  const int N = 400000;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  int within1 = 0;
  for (int i = 0; i < N; ++i) {
    const double x = r.normal();
    s1 += x, s2 += x * x, s3 += x * x * x, s4 += x * x * x * x;
    within1 += std::abs(x) <= 1.0;
  }
  const double mean = s1 / N, var = s2 / N - mean * mean;
  // 5-sigma bounds of the sample statistics of N(0, 1): sd(mean) = 1/sqrt(N), sd(var) = sqrt(2/N),
  // sd(m3) = sqrt(15/N), sd(m4) = sqrt(96/N), sd(fraction within 1) = sqrt(p (1 - p) / N).
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(N));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / N));
  EXPECT_NEAR(s3 / N, 0.0, 5.0 * std::sqrt(15.0 / N));
  EXPECT_NEAR(s4 / N, 3.0, 5.0 * std::sqrt(96.0 / N));
  const double p1 = std::erf(1.0 / std::sqrt(2.0));  // 0.6827
  EXPECT_NEAR(static_cast<double>(within1) / N, p1, 5.0 * std::sqrt(p1 * (1 - p1) / N));
  // Same seed, same bits.
  Rng a(99), b(99);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.normal(), b.normal());
}

// --- The constant-velocity filter against batch least squares ------------------------------------------------

TEST(ConstantVelocityFilter, ZeroProcessNoiseEqualsTheBatchWeightedLeastSquaresFitWithThePrior) {
  // Prior N(m0, diag(sp^2 I, sv^2 I)) at t0 = 0.3 s; measurements at irregular times with two sigmas.
  constexpr int D = 3;
  const double t0 = 0.3, sp = 0.02, sv = 0.01;
  Eigen::Matrix<double, 6, 1> m0;
  m0 << 1.0, -0.5, 2.0, 0.05, 0.01, -0.02;
  ConstantVelocityFilter<D> f;
  f.init(t0, m0.head<3>(), m0.tail<3>(), sp, sv, 0.0);
  Rng r(5);
  struct Meas {
    double t, sigma;
    Eigen::Vector3d z;
  };
  std::vector<Meas> ms;
  double t = t0;
  for (int k = 0; k < 40; ++k) {
    t += 0.01 + 0.09 * r.uniform();
    const double sigma = k % 3 == 0 ? 2e-3 : 1e-3;
    const Eigen::Vector3d truth(1.0 + 0.04 * t, -0.5 + 0.02 * t, 2.0 - 0.01 * t);
    ms.push_back({t, sigma, truth + sigma * Eigen::Vector3d(r.normal(), r.normal(), r.normal())});
    f.predict(t);
    f.update(ms.back().z, sigma);
  }
  // Batch: unknown x0 = [p; v] at t0; whitened rows of the prior and of z_k = p0 + (t_k - t0) v0 + n_k; QR.
  const int rows = 6 + 3 * static_cast<int>(ms.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, 6);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
  for (int i = 0; i < 6; ++i) {
    const double s = i < 3 ? sp : sv;
    A(i, i) = 1.0 / s;
    b[i] = m0[i] / s;
  }
  for (std::size_t k = 0; k < ms.size(); ++k)
    for (int a = 0; a < 3; ++a) {
      const int row = 6 + 3 * static_cast<int>(k) + a;
      A(row, a) = 1.0 / ms[k].sigma;
      A(row, 3 + a) = (ms[k].t - t0) / ms[k].sigma;
      b[row] = ms[k].z[a] / ms[k].sigma;
    }
  const Eigen::VectorXd x0 = A.householderQr().solve(b);
  const Eigen::MatrixXd P0 = (A.transpose() * A).inverse();
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(6, 6);
  Phi.topRightCorner(3, 3) = (t - t0) * Eigen::Matrix3d::Identity();
  const Eigen::VectorXd xN = Phi * x0;
  const Eigen::MatrixXd PN = Phi * P0 * Phi.transpose();
  ASSERT_DOUBLE_EQ(f.time(), t);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(f.mean()[i], xN[i], 1e-12 * (1.0 + std::abs(xN[i]))) << i;
  const double scale = PN.cwiseAbs().maxCoeff();
  EXPECT_LE((f.covariance() - PN).cwiseAbs().maxCoeff(), 1e-9 * scale);
  // A predict without a measurement changes nothing but the time (F x, F P F^T).
  EXPECT_EQ(f.position(t), f.mean().head<3>());
}

// --- NEES consistency -------------------------------------------------------------------------------------------

/// Wilson-Hilferty: the p-quantile of chi-square with k degrees of freedom, z the standard normal p-quantile.
double chi2_quantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}
constexpr double kZ975 = 1.959963984540054;  // Phi^-1(0.975)

void expect_in_band(double mean_nees, int runs, int d, const char* what) {
  const double lo = chi2_quantile(runs * d, -kZ975) / runs, hi = chi2_quantile(runs * d, kZ975) / runs;
  EXPECT_GE(mean_nees, lo) << what << ": mean NEES below the 95% band (the filter is too pessimistic)";
  EXPECT_LE(mean_nees, hi) << what << ": mean NEES above the 95% band (the filter is overconfident)";
  ::testing::Test::RecordProperty(what, std::to_string(mean_nees) + " in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

// The prior of every NEES run (the proto's defaults): position sigma 0.01 m, velocity sigma 0.01 m/s,
// orientation sigma 0.02 rad, angular velocity sigma 0.01 rad/s; mean = truth + a draw from that
// N(0, diag(sigma^2)) (sensing.seed); no process noise (the target is in free flight); 20 Hz,
// position noise 1 mm, orientation noise 2 mrad; 50 runs, seeds derive_seed(2026, i); NEES at t = 3 s.
constexpr int kRuns = 50;
SensingOptions nees_options(FilterKind f) {
  SensingOptions o;
  o.enabled = true;
  o.rate = 20.0;
  o.position_noise = 1e-3;
  o.orientation_noise = f == FilterKind::kRigidBody ? 2e-3 : 0.0;
  o.filter = f;
  return o;
}

/// The mean over kRuns seeded runs (seeds derive_seed(2026, i)) of a sensor of type S fed to t = 3 s, whose
/// NEES e^T P^-1 e at its filter's time nees(sensor) gives.
template <class S, class Truth, class Nees>
double mean_nees(FilterKind kind, const Truth& truth, Nees nees) {
  SensingOptions o = nees_options(kind);
  double sum = 0.0;
  for (int i = 0; i < kRuns; ++i) {
    o.seed = derive_seed(2026, i);
    S s;
    s.init(o, truth, 1e-3);
    s.at_step(3.0);
    sum += nees(s);
  }
  return sum / kRuns;
}

template <class Vec, class Cov>
double nees_of(const Vec& e, const Cov& P) {
  return e.dot(P.ldlt().solve(e));
}

TEST(FilterConsistency, PlanarConstantVelocityMeanNeesIsInsideTheChiSquareBand) {
  TargetMotion truth;
  truth.position0_world = Vector2d(0.613604, -0.212132);
  truth.heading = 0.7853981633974483;
  truth.speed = 0.1;
  const double m = mean_nees<PlanarTargetSensor>(FilterKind::kConstantVelocity, truth, [&](const PlanarTargetSensor& s) {
    const ConstantVelocityFilter<2>& f = s.filter();
    Eigen::Vector4d e;
    e << truth.position(f.time()) - f.mean().head<2>(), truth.velocity() - f.mean().tail<2>();
    return nees_of(e, f.covariance());
  });
  expect_in_band(m, kRuns, 4, "planar CV mean NEES (d = 4)");
}

spatial::SpatialTarget tumbling_target() {
  spatial::SpatialTarget t;
  t.position0_world = Eigen::Vector3d(0.57, 0.19, 3.38);
  t.velocity_world = Eigen::Vector3d(0.005, -0.003, 0.002);
  t.orientation0 = Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1.0, 0.3, -0.2).normalized()));
  t.omega_world = Eigen::Vector3d(0.021, -0.035, 0.057);
  t.grasp_position_body = Eigen::Vector3d(0.117, 0.164, -0.148);
  t.grasp_orientation_body = Eigen::Quaterniond(Eigen::AngleAxisd(-0.5, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()));
  return t;
}

RigidBodyState truth_state(const spatial::SpatialTarget& t, double time) {
  RigidBodyState x;
  x.c = t.position(time);
  x.v = t.velocity_world;
  x.R = t.orientation(time);
  x.omega = t.omega_world;
  return x;
}

TEST(FilterConsistency, SpatialConstantVelocityMeanNeesIsInsideTheChiSquareBand) {
  spatial::SpatialTarget truth = tumbling_target();
  truth.omega_world.setZero();  // a target that does not turn: the CV filter's model
  const double m = mean_nees<SpatialTargetSensor>(FilterKind::kConstantVelocity, truth, [&](const SpatialTargetSensor& s) {
    const ConstantVelocityFilter<3>& f = s.cv_filter();
    const spatial::GraspState g = truth.grasp(f.time());
    Eigen::Matrix<double, 6, 1> e;
    e << g.position - f.mean().head<3>(), g.velocity - f.mean().tail<3>();
    return nees_of(e, f.covariance());
  });
  expect_in_band(m, kRuns, 6, "spatial CV mean NEES (d = 6)");
}

TEST(FilterConsistency, RigidBodyEkfMeanNeesIsInsideTheChiSquareBandOnATumblingTarget) {
  const spatial::SpatialTarget truth = tumbling_target();
  const double m = mean_nees<SpatialTargetSensor>(FilterKind::kRigidBody, truth, [&](const SpatialTargetSensor& s) {
    const RigidBodyFilter& f = s.rigid_filter();
    return nees_of(rigid_body_error(truth_state(truth, f.time()), f.mean()), f.covariance());
  });
  expect_in_band(m, kRuns, 12, "rigid-body EKF mean NEES (d = 12)");
}

// --- The EKF converges on a tumbling target; a CV filter on the grasp point is biased there ---------------------

TEST(RigidBodyFilter, ConvergesOnATumblingTargetWhereAConstantVelocityFilterIsBiased) {
  const spatial::SpatialTarget truth = tumbling_target();
  SensingOptions o = nees_options(FilterKind::kRigidBody);
  o.seed = 11;
  SpatialTargetSensor rb, cv;
  rb.init(o, truth, 1e-3);
  SensingOptions ocv = nees_options(FilterKind::kConstantVelocity);
  ocv.seed = 11;
  cv.init(ocv, truth, 1e-3);
  UncertaintyFigures f0;
  rb.record(0.0, false, f0);
  const double T = 20.0;
  rb.at_step(T);
  cv.at_step(T);
  const RigidBodyFilter& f = rb.rigid_filter();
  const RigidBodyFilter::Err e = rigid_body_error(truth_state(truth, f.time()), f.mean());
  const RigidBodyFilter::Cov& P = f.covariance();
  for (int b = 0; b < 4; ++b) {
    const double sd = std::sqrt(P.block<3, 3>(3 * b, 3 * b).trace());
    EXPECT_LE(e.segment<3>(3 * b).norm(), 4.0 * sd) << "block " << b;
  }
  // The posterior shrank far below the prior (0.01 m, 0.01 m/s, 0.02 rad, 0.01 rad/s per axis).
  EXPECT_LT(std::sqrt(P.block<3, 3>(0, 0).trace()), 1e-3);
  EXPECT_LT(std::sqrt(P.block<3, 3>(6, 6).trace()), 1e-3);
  EXPECT_LT(std::sqrt(P.block<3, 3>(9, 9).trace()), 1e-4);
  UncertaintyFigures frb, fcv;
  rb.record(T, true, frb);
  cv.record(T, true, fcv);
  EXPECT_EQ(frb.measurements, 401);
  EXPECT_LT(frb.estimation_position_error_at_capture, 0.5e-3);
  EXPECT_LT(frb.estimation_orientation_error_at_capture, 1e-3);
  EXPECT_LT(frb.estimation_position_error_at_capture, f0.max_estimation_position_error);
  // The grasp point turns with the body (|omega x R r_g| ~ 0.02 m/s, centripetal ~ 1e-3 m/s^2): a
  // straight-line model of it lags by centimetres-scale errors.
  EXPECT_GT(fcv.estimation_position_error_at_capture, 10.0 * frb.estimation_position_error_at_capture);
}

// --- Latency ------------------------------------------------------------------------------------------------------

TEST(Sensor, LatencyDelaysArrivalAndThePredictionIsTheNoLatencyFiltersExtrapolation) {
  TargetMotion truth;
  truth.position0_world = Vector2d(0.6, -0.2);
  truth.heading = 0.7;
  truth.speed = 0.1;
  SensingOptions o = nees_options(FilterKind::kConstantVelocity);
  o.seed = 3;
  SensingOptions late = o;
  late.latency = 0.05;  // one measurement period
  PlanarTargetSensor a, b;
  a.init(o, truth, 1e-3);
  b.init(late, truth, 1e-3);
  // Arrival: measurement k (taken at 0.05 k) at the first step boundary >= 0.05 k + 0.05.
  const struct {
    double t;
    std::int64_t used;
  } arrivals[] = {{0.0, 0}, {0.049, 0}, {0.050, 1}, {0.099, 1}, {0.100, 2}};
  for (const auto& a : arrivals) {
    UncertaintyFigures fb;
    b.at_step(a.t);
    b.record(a.t, false, fb);
    EXPECT_EQ(fb.measurements, a.used) << "t = " << a.t;
  }
  // At t = 2.0 the late filter holds the measurements taken up to 1.95 s: the no-latency filter at 1.95 s,
  // predicted over the latency to now. Same noise draws (drawn in measurement order): same numbers.
  for (int j = 101; j <= 2000; ++j) b.at_step(j * 1e-3);
  a.at_step(1.95);
  EXPECT_DOUBLE_EQ(b.filter().time(), 1.95);
  EXPECT_EQ(b.filter().time(), a.filter().time());
  const double t = 2.0;
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(b.position(t)[i], a.filter().position(t)[i], 1e-15);
    EXPECT_NEAR(b.velocity()[i], a.velocity()[i], 1e-15);
  }
  // And its error at t is the extrapolation's: the error at 1.95 s plus latency times the velocity error.
  const Vector2d e_then = a.position(1.95) - truth.position(1.95);
  const Vector2d e_now = b.position(t) - truth.position(t);
  const Vector2d ev = a.velocity() - truth.velocity();
  EXPECT_NEAR((e_now - (e_then + 0.05 * ev)).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace capture
