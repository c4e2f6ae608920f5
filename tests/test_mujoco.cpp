// H, c and the forward dynamics agree with MuJoCo on the same model, at
// random states, for n = 1, 3, 7 and 12.
#include <gtest/gtest.h>

#include "core/planar/dynamics.h"
#include "core/planar/kinematics.h"
#include "tests/mujoco_util.h"

namespace capture {
namespace {

class MujocoAgreement : public ::testing::TestWithParam<int> {};

TEST_P(MujocoAgreement, InertiaBiasAndForwardDynamics) {
  const int n = GetParam();
  std::mt19937 rng(1000 + n);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  for (int trial = 0; trial < 10; ++trial) {
    const Model m = test::random_model(n, rng);
    mjModel* mm = test::load_mujoco(m);
    ASSERT_EQ(mm->nv, m.nv());
    mjData* d = mj_makeData(mm);
    Workspace ws = make_workspace(m);
    VecX pos, vel;
    test::random_state(m, rng, pos, vel, 2.0);
    VecX tau(n);
    for (int i = 0; i < n; ++i) tau[i] = U(rng);
    for (int i = 0; i < m.nv(); ++i) {
      d->qpos[i] = pos[i];
      d->qvel[i] = vel[i];
      d->qfrc_applied[i] = i < 3 ? 0.0 : tau[i - 3];
    }
    mj_forward(mm, d);
    forward_kinematics(m, ws, pos, vel);
    compute_dynamics(m, ws);
    const int nv = m.nv();
    MatX Hmj(nv, nv);
    std::vector<mjtNum> dense(nv * nv);
    mj_fullM(mm, dense.data(), d->qM);
    for (int r = 0; r < nv; ++r)
      for (int c = 0; c < nv; ++c) Hmj(r, c) = dense[r * nv + c];
    EXPECT_LT((ws.H - Hmj).norm(), 1e-9 * Hmj.norm()) << "n=" << n << "\nours\n" << ws.H << "\nmujoco\n" << Hmj;
    VecX cmj(nv);
    for (int i = 0; i < nv; ++i) cmj[i] = d->qfrc_bias[i];
    EXPECT_LT((ws.c - cmj).norm(), 1e-9 * (1 + cmj.norm())) << "ours " << ws.c.transpose() << "\nmujoco " << cmj.transpose();
    const VecX vd = forward_dynamics(m, ws, tau);
    VecX amj(nv);
    for (int i = 0; i < nv; ++i) amj[i] = d->qacc[i];
    EXPECT_LT((vd - amj).norm(), 1e-8 * (1 + amj.norm())) << "ours " << vd.transpose() << "\nmujoco " << amj.transpose();
    // And the end-effector position agrees with MuJoCo's body frames.
    const int last = mm->nbody - 1;
    const double c = d->xmat[9 * last + 0], s = d->xmat[9 * last + 3];
    const Vector2d ee(d->xpos[3 * last] + c * m.links.back().length, d->xpos[3 * last + 1] + s * m.links.back().length);
    EXPECT_LT((ee - ws.r_ee_world).norm(), 1e-12);
    mj_deleteData(d);
    mj_deleteModel(mm);
  }
}

INSTANTIATE_TEST_SUITE_P(LinkCounts, MujocoAgreement, ::testing::Values(1, 3, 7, 12));

}  // namespace
}  // namespace capture
