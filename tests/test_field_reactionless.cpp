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

}  // namespace
}  // namespace capture
