// A reactionless capture with LSE on a real 7-DOF arm mounted on a
// spacecraft base: SPART's kuka_iiwa.urdf on the 200 kg bus of the field
// scenarios, the capture point a tool point 0.3 m off joint 7's axis
// (robot.end_effector.offset), FREE_SHAPE POSITION with the three reaction
// moments zeroed (docs/robots.md "A reactionless capture on the KUKA iiwa"); kuka_lwr the same way.
// LSE transfers no reaction (peak |T| at round-off) and the base does not
// turn; LS on the same capture does both. With the capture point at link 7's
// origin (on joint 7's axis, 0.081 m from the wrist centre) the same start is
// near the algorithmic singularity of the reaction rows and LSE is bounded
// toward LS.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <random>
#include <sstream>
#include <vector>

#include "core/spatial/jacobian.h"
#include "core/spatial/simulator.h"
#include "scenario/scenario_io.h"
#include "tests/shipped_scenario.h"

namespace capture {
namespace {

struct Figs {
  spatial::SpatialSummary s;
  double max_base_omega = 0.0;  // [rad/s] largest |omega_b| over the logged rows (the integrated state)
  double max_qd_over_limit = 0.0;  // largest |qd_i| / velocity limit_i over the logged rows
};

Figs run(const v1::Scenario& sc) {
  struct Sink : spatial::SpatialSink {
    Figs* r;
    const spatial::SpatialModel* m;
    void on_sample(const spatial::SpatialSample& x) override {
      r->max_base_omega = std::max(r->max_base_omega, x.base_omega.norm());
      for (int i = 0; i < m->n; ++i)
        if (std::isfinite(m->limits[i + 1].velocity) && m->limits[i + 1].velocity > 0)
          r->max_qd_over_limit = std::max(r->max_qd_over_limit, std::abs(x.dq[i]) / m->limits[i + 1].velocity);
    }
  };
  const spatial::SpatialScenario ss = io::to_spatial(sc);
  Figs r;
  Sink sink;
  sink.r = &r;
  sink.m = &ss.model;
  spatial::SpatialSimulator sim(ss);
  r.s = sim.run(sink);
  return r;
}

/// The LSE scenario and its LS twin: LSE reactionless, LS not, both captured and held within the velocity limits.
void lse_reactionless_ls_not(const v1::Scenario& lse_sc, const v1::Scenario& ls_sc) {
  EXPECT_TRUE(io::validate(lse_sc).empty());
  EXPECT_TRUE(io::validate(ls_sc).empty());
  // the twins differ in the solver only
  v1::Scenario same = ls_sc;
  *same.mutable_solver() = lse_sc.solver();
  same.set_name(lse_sc.name());
  EXPECT_EQ(same.SerializeAsString(), lse_sc.SerializeAsString());

  const Figs lse = run(lse_sc), ls = run(ls_sc);
  for (const Figs* r : {&lse, &ls}) {
    EXPECT_EQ(r->s.outcome, Outcome::kCompleted) << r->s.failure.data();
    EXPECT_TRUE(r->s.captured);
    EXPECT_TRUE(r->s.held);
    EXPECT_LT(r->max_qd_over_limit, 1.0);  // inside the URDF's velocity limits
  }
  std::printf("[ field ] peak |T| LSE %.3g N m, LS %.3g N m; peak |omega_base| LSE %.3g rad/s, LS %.3g rad/s; "
              "min sigma(R P)/|R| LSE %.3g; capture at %.3f s\n",
              lse.s.max_abs_reaction_torque, ls.s.max_abs_reaction_torque, lse.max_base_omega, ls.max_base_omega,
              lse.s.min_reaction_sigma, lse.s.capture_time);
  EXPECT_LT(lse.s.max_abs_reaction_torque, 1e-9);  // [N m] reactionless
  EXPECT_GT(ls.s.max_abs_reaction_torque, 1e-3);   // [N m] LS does transfer a reaction
  // Independently of the solver's reaction figure: the integrated base attitude rate (zero at the start).
  EXPECT_LT(lse.max_base_omega, 1e-12);
  EXPECT_GT(ls.max_base_omega, 1e-4);
  // Far from the algorithmic singularity all along (the bound band is sigma < 0.02).
  EXPECT_GT(lse.s.min_reaction_sigma, 0.05);
}

TEST(FieldReactionless, MountedKukaLwrCapturesWithoutReactionUnderLse) {
  lse_reactionless_ls_not(test::load_scenario("field/spart_kuka_lwr_mounted_reactionless_lse.json"),
                          test::load_scenario("field/spart_kuka_lwr_mounted_reactionless_ls.json"));
}

TEST(FieldReactionless, MountedKukaIiwaCapturesWithoutReactionUnderLse) {
  const v1::Scenario lse_sc = test::load_scenario("field/spart_kuka_iiwa_mounted_reactionless_lse.json");
  const v1::Scenario ls_sc = test::load_scenario("field/spart_kuka_iiwa_mounted_reactionless_ls.json");
  lse_reactionless_ls_not(lse_sc, ls_sc);

  // The capture point moved back to link 7's origin (on joint 7's axis): the same start, the same target
  // relative to the point, nearly singular reaction rows, LSE bounded toward LS and not reactionless.
  v1::Scenario on_axis = lse_sc;
  on_axis.mutable_robot()->mutable_end_effector()->clear_offset();
  {
    const spatial::SpatialScenario ss = io::to_spatial(on_axis);
    spatial::SpatialWorkspace ws(ss.model);
    spatial::forward_kinematics(ss.model, ss.q0, ss.v0, ws);
    const spatial::Vector3d p0 = spatial::frame_point(ss.model, ws, ss.ee_frame, ss.ee_offset).position;
    const spatial::SpatialScenario s1 = io::to_spatial(lse_sc);
    spatial::SpatialWorkspace w1(s1.model);
    spatial::forward_kinematics(s1.model, s1.q0, s1.v0, w1);
    const spatial::Vector3d p1 = spatial::frame_point(s1.model, w1, s1.ee_frame, s1.ee_offset).position;
    auto* tp = on_axis.mutable_target()->mutable_position();
    tp->set_x(tp->x() + p0.x() - p1.x());
    tp->set_y(tp->y() + p0.y() - p1.y());
    tp->set_z(tp->z() + p0.z() - p1.z());
  }
  const Figs on = run(on_axis);
  std::printf("[ field ] capture point on joint 7's axis: peak |T| %.3g N m, min sigma(R P)/|R| %.3g\n",
              on.s.max_abs_reaction_torque, on.s.min_reaction_sigma);
  EXPECT_TRUE(on.s.captured);
  EXPECT_LT(on.s.min_reaction_sigma, 0.02);
  EXPECT_GT(on.s.max_abs_reaction_torque, 1e-3);

  // On the axis, a start posture alone can do it too, from the few postures where sigma(R P)/|R| > 0.03
  // (1.3 % of 20000 uniform draws; docs/robots.md): this one, the target 3.6 cm from the point, the same drift.
  v1::Scenario posture = on_axis;
  const double q[7] = {0.82312, 0.388495, -0.859574, 1.33765, -0.0836324, 1.642, -2.04098};  // [rad]
  for (int i = 0; i < 7; ++i) posture.mutable_initial_state()->set_q(i, q[i]);
  {
    const spatial::SpatialScenario ss = io::to_spatial(posture);
    spatial::SpatialWorkspace ws(ss.model);
    spatial::forward_kinematics(ss.model, ss.q0, ss.v0, ws);
    const spatial::Vector3d p0 = spatial::frame_point(ss.model, ws, ss.ee_frame, ss.ee_offset).position;
    auto* tp = posture.mutable_target()->mutable_position();
    tp->set_x(p0.x() + 0.03);
    tp->set_y(p0.y() - 0.02);
    tp->set_z(p0.z() + 0.02);
  }
  const Figs pos = run(posture);
  std::printf("[ field ] on the axis, from a posture far from the singularity: peak |T| %.3g N m, min sigma %.3g, "
              "peak |qd| / limit %.3g\n",
              pos.s.max_abs_reaction_torque, pos.s.min_reaction_sigma, pos.max_qd_over_limit);
  EXPECT_TRUE(pos.s.captured);
  EXPECT_TRUE(pos.s.held);
  EXPECT_LT(pos.s.max_abs_reaction_torque, 1e-9);
  EXPECT_GT(pos.s.min_reaction_sigma, 0.02);
  EXPECT_LT(pos.max_qd_over_limit, 1.0);
}

/// sigma(R P) / |R| (the solver's figure: POSITION, XYZ, at rest) at `draws` postures uniform within the joint
/// limits clipped to +-3 rad (std::mt19937 seed 1), sorted.
std::vector<double> sigma_sample(const spatial::SpatialScenario& s, int draws) {
  const spatial::SpatialModel& m = s.model;
  std::mt19937 rng(1);
  spatial::SpatialWorkspace ws(m);
  IkProblem p;
  spatial::EndEffectorState es;
  const spatial::VecV v = spatial::VecV::Zero(6 + m.n);
  std::vector<double> out;
  for (int t = 0; t < draws; ++t) {
    spatial::VecQ q = s.q0;
    for (int j = 0; j < m.n; ++j)
      q[7 + j] = std::uniform_real_distribution<double>(std::max(m.limits[j + 1].lower, -3.0),
                                                        std::min(m.limits[j + 1].upper, 3.0))(rng);
    spatial::generalized_jacobian(m, q, v, spatial::EndEffectorFrame{s.ee_frame, s.ee_offset, Eigen::Matrix3d::Identity()},
                                  spatial::TaskKind::kPosition, spatial::ReactionAxes::kXYZ, 1.0, ws, p, es);
    SolverOptions o;
    o.kind = SolverKind::kLSE;
    const IkRowVec xdd = IkRowVec::Zero(3);
    const IkVec lo = IkVec::Constant(m.n, -kInf), hi = IkVec::Constant(m.n, kInf);
    IkVec qdd;
    SolverReport rep;
    solve_ik(o, p, xdd, lo, hi, qdd, rep);
    out.push_back(rep.reaction_sigma_relative);
  }
  std::sort(out.begin(), out.end());
  return out;
}

double above(const std::vector<double>& x, double level) {
  return static_cast<double>(x.end() - std::upper_bound(x.begin(), x.end(), level)) / static_cast<double>(x.size());
}

// At the shipped start (q = 0, 0.6, 0, -1.2, 0, 0.6, 0 rad, capture point at link 7's origin): the singular
// directions of R P (docs/robots.md): its kernel is joint 7, its weakest direction joint 5.
TEST(FieldReactionless, AtTheShippedStartJoint7IsTheKernelAndJoint5TheWeakestDirection) {
  const spatial::SpatialScenario s =
      io::to_spatial(test::load_scenario("field/spart_kuka_iiwa_mounted_free_shape_lse.json"));
  const spatial::SpatialModel& m = s.model;
  spatial::SpatialWorkspace ws(m);
  IkProblem p;
  spatial::EndEffectorState es;
  const spatial::VecV v = spatial::VecV::Zero(6 + m.n);
  auto sigma = [&](spatial::ReactionAxes axes) {
    spatial::generalized_jacobian(m, s.q0, v, spatial::EndEffectorFrame{s.ee_frame, s.ee_offset, Eigen::Matrix3d::Identity()},
                                  spatial::TaskKind::kPosition, axes, 1.0, ws, p, es);
    SolverOptions o;
    o.kind = SolverKind::kLSE;
    const IkVec lo = IkVec::Constant(m.n, -kInf), hi = IkVec::Constant(m.n, kInf);
    IkVec qdd;
    SolverReport rep;
    solve_ik(o, p, IkRowVec::Zero(3), lo, hi, qdd, rep);
    return rep.reaction_sigma_relative;
  };
  EXPECT_GT(sigma(spatial::ReactionAxes::kZ), 0.15);  // the z moment alone is easy to reach
  const double solver_sigma = sigma(spatial::ReactionAxes::kXYZ);
  // An independent SVD: R restricted to an orthonormal basis N of J*'s null space.
  const Eigen::MatrixXd J = p.J, R = p.R_moment;
  const Eigen::JacobiSVD<Eigen::MatrixXd> sj(J, Eigen::ComputeFullV);
  const Eigen::MatrixXd N = sj.matrixV().rightCols(m.n - 3);
  const Eigen::JacobiSVD<Eigen::MatrixXd> sr(R * N, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = sr.singularValues() / R.norm();
  std::printf("[ start ] sigma(R P)/|R|: %.3g %.3g %.3g (solver %.3g); |R e_i|:", sv[0], sv[1], sv[2], solver_sigma);
  for (int i = 0; i < m.n; ++i) std::printf(" %.2g", R.col(i).norm());
  const Eigen::VectorXd weakest = N * sr.matrixV().col(2), kernel = N * sr.matrixV().col(3);
  std::printf("\n[ start ] weakest direction %s\n[ start ] kernel %s\n",
              (std::ostringstream() << weakest.transpose()).str().c_str(),
              (std::ostringstream() << kernel.transpose()).str().c_str());
  EXPECT_NEAR(sv[2], solver_sigma, 1e-9);
  EXPECT_NEAR(sv[2], 8.70e-3, 0.01e-3);
  EXPECT_GT(std::abs(kernel[6]), 0.9998);   // joint 7
  EXPECT_GT(std::abs(weakest[4]), 0.96);    // joint 5
  EXPECT_LT(R.col(6).norm(), 1e-3 * R.col(0).norm());  // joint 7 makes almost no moment
}

// The figures of docs/robots.md "A reactionless capture on the KUKA iiwa": over 20000 postures, the capture
// point decides how far the reaction rows are from their algorithmic singularity; where the arm sits on the
// base does not.
TEST(FieldReactionless, TheCapturePointNotTheMountPlacementDecidesTheSingularity) {
  const v1::Scenario shipped = test::load_scenario("field/spart_kuka_iiwa_mounted_free_shape_lse.json");
  constexpr int kDraws = 20000;
  auto stats = [&](const v1::Scenario& sc, const char* what) {
    const std::vector<double> x = sigma_sample(io::to_spatial(sc), kDraws);
    std::printf("[ sigma ] %-44s median %.3g  90%% %.3g  max %.3g  > 0.02: %.1f %%  > 0.03: %.1f %%\n", what,
                x[x.size() / 2], x[x.size() * 9 / 10], x.back(), 100 * above(x, 0.02), 100 * above(x, 0.03));
    return x;
  };
  auto at_point = [&](double x, double y, double z) {  // [m] end_effector.offset in lbr_iiwa_link_7
    v1::Scenario sc = shipped;
    auto* o = sc.mutable_robot()->mutable_end_effector()->mutable_offset()->mutable_position();
    o->set_x(x);
    o->set_y(y);
    o->set_z(z);
    return sc;
  };
  const auto wrist = stats(at_point(0, 0, -0.081), "point: the wrist centre");
  const auto link7 = stats(shipped, "point: link 7's origin (on joint 7's axis)");
  const auto tool_on = stats(at_point(0, 0, 0.3), "point: a tool on the axis (0, 0, 0.3) m");
  const auto tool_off = stats(at_point(0.3, 0, 0.1), "point: a tool off the axis (0.3, 0, 0.1) m");
  EXPECT_LT(wrist.back(), 0.02);               // no posture leaves the bound's band
  EXPECT_LT(link7[link7.size() / 2], 0.01);
  EXPECT_LT(above(link7, 0.02), 0.1);
  EXPECT_GT(above(tool_off, 0.02), 0.4);        // off the axis: 44 % of postures
  EXPECT_GT(tool_off[tool_off.size() / 2], 2.5 * link7[link7.size() / 2]);
  EXPECT_GT(tool_on[tool_on.size() / 2], 1.5 * link7[link7.size() / 2]);

  v1::Scenario side = shipped;  // joint 1's axis 0.5 m off the base's centre of mass
  side.mutable_robot()->mutable_mount()->mutable_root_pose()->mutable_position()->set_x(0.5);
  v1::Scenario face = shipped;  // on a side face, joint 1's axis along x
  auto* rp = face.mutable_robot()->mutable_mount()->mutable_root_pose();
  rp->mutable_position()->set_x(0.6);
  rp->mutable_position()->set_z(0.0);
  rp->mutable_orientation()->set_w(std::sqrt(0.5));
  rp->mutable_orientation()->set_y(std::sqrt(0.5));
  const double m0 = link7[link7.size() / 2];
  for (const auto& [sc, what] : {std::pair{side, "mount: root 0.5 m sideways"}, std::pair{face, "mount: root on a side face"}}) {
    const auto x = stats(sc, what);
    EXPECT_LT(std::abs(x[x.size() / 2] / m0 - 1.0), 0.04) << what;
  }
  // The base's mass and inertia do matter, less than the point: a lighter base raises sigma.
  auto base = [&](double mass, double I) {  // [kg], [kg m^2] about each axis
    v1::Scenario sc = shipped;
    sc.mutable_robot()->mutable_mount()->set_mass(mass);
    auto* in = sc.mutable_robot()->mutable_mount()->mutable_inertia();
    in->set_ixx(I);
    in->set_iyy(I);
    in->set_izz(I);
    return sc;
  };
  const auto heavy = stats(base(1000, 500), "base: 1000 kg, 500 kg m^2");
  const auto light = stats(base(50, 5), "base: 50 kg, 5 kg m^2");
  const auto tiny = stats(base(20, 1), "base: 20 kg, 1 kg m^2");
  EXPECT_LT(heavy[kDraws / 2], m0);
  EXPECT_GT(light[kDraws / 2], m0);
  EXPECT_GT(tiny[kDraws / 2], light[kDraws / 2]);

  // kuka_lwr (the same bus), link 7's origin against the tool off the axis.
  v1::Scenario lwr = test::load_scenario("field/spart_kuka_lwr_mounted_free_shape_lse.json");
  const auto lwr7 = stats(lwr, "kuka_lwr, point: link 7's origin");
  auto* o = lwr.mutable_robot()->mutable_end_effector()->mutable_offset()->mutable_position();
  o->set_x(0.3);
  o->set_z(0.1);
  const auto lwr_tool = stats(lwr, "kuka_lwr, point: a tool off the axis");
  EXPECT_GT(above(lwr_tool, 0.02), 3.0 * above(lwr7, 0.02));
}

}  // namespace
}  // namespace capture
