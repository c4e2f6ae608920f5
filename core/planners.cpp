#include "core/planners.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <numbers>

namespace capture {
namespace {
constexpr double kPi = std::numbers::pi;

__attribute__((format(printf, 2, 3))) PlanOutcome fail(PlanError e, const char* fmt, ...) {
  PlanOutcome o;
  o.error = e;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(o.reason.data(), o.reason.size(), fmt, args);
  va_end(args);
  return o;
}

double compute_min_length_ratio() {
  // sdot / v = f(tau) + (3 pi/4)(kappa - 1/2) sin^3(pi tau), f = tau - sin(2 pi tau)/(2 pi)
  // (because sin x - sin 3x / 3 = (4/3) sin^3 x). sdot >= 0 for all tau iff
  // kappa >= max_tau [1/2 - f / ((3 pi/4) sin^3)].
  auto need = [](double tau) {
    const double f = tau - std::sin(2 * kPi * tau) / (2 * kPi);
    const double s3 = std::pow(std::sin(kPi * tau), 3);
    return 0.5 - f / (0.75 * kPi * s3);
  };
  double best = -kInf, best_tau = 0.0;
  for (int i = 1; i < 4000; ++i) {
    const double tau = i / 4000.0;
    const double v = need(tau);
    if (v > best) best = v, best_tau = tau;
  }
  double a = std::max(best_tau - 1.0 / 4000, 1e-9), b = std::min(best_tau + 1.0 / 4000, 1.0 - 1e-9);
  for (int i = 0; i < 200; ++i) {  // golden-section refinement
    const double m1 = a + (b - a) * 0.381966, m2 = a + (b - a) * 0.618034;
    if (need(m1) < need(m2)) a = m1; else b = m2;
  }
  return need(0.5 * (a + b)) + 1e-12;
}
}  // namespace

Vector2d TargetMotion::direction() const { return {std::cos(heading), std::sin(heading)}; }
Vector2d TargetMotion::position(double t) const { return position0_world + speed * t * direction(); }
Vector2d TargetMotion::velocity() const { return speed * direction(); }

VirtualWorkspace virtual_workspace(const Model& model) {
  VirtualWorkspace vw;
  const double M = model.total_mass();
  double cumulative = model.base_mass;
  vw.w0_base = model.mount_base * (cumulative / M);
  double sum = 0.0, longest = 0.0;
  for (const LinkParams& L : model.links) {
    cumulative += L.mass;
    const double w = std::abs(L.length * cumulative / M - L.com * L.mass / M);
    sum += w;
    longest = std::max(longest, w);
  }
  vw.r_max = sum;
  vw.r_min = std::max(0.0, 2.0 * longest - sum);
  return vw;
}

double min_length_ratio() {
  static const double kappa = compute_min_length_ratio();
  return kappa;
}

PlanOutcome plan_capture_arc(const TargetMotion& target, const Vector2d& x0, double t0, const VirtualWorkspace& vw,
                             const Vector2d& com_world, const Vector2d& com_velocity, const BaseAnglePrediction& base,
                             double later_travel, HalfCirclePlan& plan) {
  if (!(target.speed > 0.0)) return fail(PlanError::kNoSpeed, "the half circle needs a moving target (speed > 0)");
  const Vector2d u = target.direction();
  const Vector2d p_t0 = target.position(t0);
  const double along = (x0 - p_t0).dot(u);  // [m] target travel to the nearest point
  const double later = std::max(0.0, later_travel);
  const double t_capture = t0 + (along + later) / target.speed;
  if (along <= 0.0)
    return fail(PlanError::kTargetPassed,
                "the target has already passed the capture point (it was there %.6g s before the start)",
                -along / target.speed);
  plan.start_world = x0;
  plan.capture_world = p_t0 + (along + later) * u;
  const Vector2d diam = x0 - (p_t0 + along * u);  // from the nearest point of the line to x0
  const double D = diam.norm();
  if (D < 1e-9) return fail(PlanError::kOnTargetLine, "the end-effector starts on the target line: the half circle degenerates");
  plan.u = u;
  plan.speed = target.speed;
  plan.t_capture = t_capture;
  plan.later_travel = later;
  if (later == 0.0) {  // the paper's half circle, exactly as planned before the generalization
    plan.radius = 0.5 * D;
    plan.center_world = 0.5 * (x0 + plan.capture_world);
    plan.w = diam / D;
    plan.e2 = u;
    plan.angle = kPi;
    plan.length = kPi * plan.radius;
  } else {
    // Centre on the normal n through p_c at rho = |d|^2 / (2 n.d), n.d = D.
    const Vector2d n = diam / D;
    const Vector2d d = x0 - plan.capture_world;
    plan.radius = d.squaredNorm() / (2.0 * D);
    plan.center_world = plan.capture_world + plan.radius * n;
    plan.w = (x0 - plan.center_world) / plan.radius;
    // Sense of rotation: at p_c the radius direction is -n and the velocity u.
    const double sense = -(n.x() * u.y() - n.y() * u.x());  // cross(-n, u) = +-1
    const Vector2d start_tangent = sense * Vector2d(-plan.w.y(), plan.w.x());
    plan.e2 = -start_tangent;
    plan.angle = 2.0 * std::atan2(D, later);
    plan.length = plan.radius * plan.angle;
  }

  // Duration and the start delay that keeps sdot >= 0 (kappa = L / (v T)).
  double T = t_capture - t0;
  const double kappa = plan.length / (target.speed * T);
  const double kmin = min_length_ratio();
  plan.delay = 0.0;
  if (kappa < kmin) {
    const double T_new = plan.length / (target.speed * kmin);
    plan.delay = T - T_new;
    T = T_new;
  }
  plan.t_start = t0 + plan.delay;
  plan.A = target.speed / T;
  plan.B = 9.0 * kPi * kPi * (plan.length - target.speed * T / 2.0) / (16.0 * T * T);

  // Reachability in the free-floating workspace, at 65 instants of the motion
  // (t_start .. t_capture) and 16 of a start delay (the reference waits at x0
  // while the CoM drifts and the base turns): the system CoM moves at
  // com_velocity, the base virtual link w0 turns with the predicted base angle.
  const int delay_samples = plan.delay > 0.0 ? 16 : 0;
  for (int k = 0; k <= delay_samples + 64; ++k) {
    const double t = k < delay_samples ? t0 + plan.delay * k / delay_samples
                                       : plan.t_start + (t_capture - plan.t_start) * (k - delay_samples) / 64.0;
    const Vector2d q = evaluate(plan, t).x - (com_world + com_velocity * (t - t0));  // from the system CoM
    auto dist = [&](double th) {  // [m] from the annulus centre C + R(th) w0_base
      const double ct = std::cos(th), st = std::sin(th);
      const Vector2d w0(ct * vw.w0_base.x() - st * vw.w0_base.y(), st * vw.w0_base.x() + ct * vw.w0_base.y());
      return (q - w0).norm();
    };
    const double th_lo = base.envelope ? base.theta0 - std::abs(base.omega0) * (t - base.t0) : base.at(t);
    const double th_hi = base.envelope ? base.theta0 + std::abs(base.omega0) * (t - base.t0) : th_lo;
    double r_near = dist(th_lo), r_far = r_near, th_near = th_lo, th_far = th_lo;
    auto take = [&](double th) {
      const double r = dist(th);
      if (r < r_near) r_near = r, th_near = th;
      if (r > r_far) r_far = r, th_far = th;
    };
    if (th_hi > th_lo) {
      take(th_hi);
      // Inside the interval, the extremes are where R(th) w0_base is along +-q.
      const double along_q = std::atan2(q.y(), q.x()) - std::atan2(vw.w0_base.y(), vw.w0_base.x());
      for (double th0 : {along_q, along_q + kPi}) {
        const double th = th0 + 2 * kPi * std::ceil((th_lo - th0) / (2 * kPi));
        if (th <= th_hi) take(th);
      }
    }
    if (r_far >= vw.r_max || r_near <= vw.r_min) {
      const bool out = r_far >= vw.r_max;
      return fail(PlanError::kUnreachable,
                  "the capture arc leaves the free-floating workspace at t = %.4g s (base angle %.4g rad): %.4g m from "
                  "its centre, reach %.4g..%.4g m",
                  t, out ? th_far : th_near, out ? r_far : r_near, vw.r_min, vw.r_max);
    }
  }
  return {};
}

PlanOutcome plan_half_circle(const TargetMotion& target, const Vector2d& x0, double t0, const VirtualWorkspace& vw,
                             const Vector2d& com_world, const Vector2d& com_velocity, double theta_b,
                             HalfCirclePlan& plan) {
  BaseAnglePrediction base;
  base.theta0 = theta_b;
  base.t0 = t0;
  return plan_capture_arc(target, x0, t0, vw, com_world, com_velocity, base, 0.0, plan);
}

void profile(const HalfCirclePlan& plan, double tau, double& s, double& sd, double& sdd) {
  const double T = plan.t_capture - plan.t_start;
  const double w = kPi / T;
  // One sincos; the double and triple angles by identity (the hot path).
  const double c1 = std::cos(w * tau), s1 = std::sin(w * tau);
  const double c2 = 2 * c1 * c1 - 1, s2 = 2 * s1 * c1;
  const double c3 = c1 * (4 * c1 * c1 - 3), s3 = s1 * (3 - 4 * s1 * s1);
  sdd = plan.A * (1.0 - c2) + plan.B * (c1 - c3);
  sd = plan.A * (tau - s2 / (2 * w)) + plan.B * (s1 - s3 / 3.0) / w;
  s = plan.A * (tau * tau / 2.0 + (c2 - 1.0) / (4 * w * w)) + plan.B * ((1.0 - c1) - (1.0 - c3) / 9.0) / (w * w);
}

PathSample evaluate(const HalfCirclePlan& plan, double t) {
  PathSample p;
  const double tau = std::clamp(t - plan.t_start, 0.0, plan.t_capture - plan.t_start);
  profile(plan, tau, p.s, p.sd, p.sdd);
  const double sig = p.s / plan.radius;
  const double c = std::cos(sig), s = std::sin(sig);
  const Vector2d tangent = -s * plan.w - c * plan.e2;   // d(point)/d(sig), unit
  const Vector2d normal = -c * plan.w + s * plan.e2;    // toward the centre
  p.x = plan.center_world + plan.radius * (c * plan.w - s * plan.e2);
  p.v = p.sd * tangent;
  p.a = p.sdd * tangent + (p.sd * p.sd / plan.radius) * normal;
  return p;
}

}  // namespace capture
