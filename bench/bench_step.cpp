// One full simulation step of the reference robot in the default continuous
// mode (controller + inverse dynamics + forward dynamics at each of the four
// RK4 stages), through Simulator::step itself, beside MuJoCo's mj_step with
// RK4 on the same model.
//
//   build/bench/bench_step --benchmark_repetitions=15 \
//     --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>

#include "core/planar/simulator.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/jacobian.h"
#include "tests/spatial_tree_util.h"
#include "tests/mujoco_util.h"
#include "tests/mujoco_spatial_util.h"
#include "urdf/urdf_loader.h"

namespace {
using namespace capture;

/// Steps the paper case; when a run ends (capture + hold), a fresh one starts
/// with the timer paused, so only steps are timed.
void run_steps(benchmark::State& state, CaptureMethod method, SolverKind kind) {
  const Scenario sc = paper_case(45, method, kind);
  auto sim = std::make_unique<Simulator>(sc);
  SimulationSink sink;  // no output: the step itself
  std::int64_t steps = 0, stages = 0;
  for (auto _ : state) {
    const std::int64_t before = sim->summary().stages;
    if (!sim->step(sink)) {  // the final step only observes: restart
      state.PauseTiming();
      sim = std::make_unique<Simulator>(sc);
      state.ResumeTiming();
      continue;
    }
    stages += sim->summary().stages - before;
    ++steps;
  }
  state.counters["stages_per_step"] = static_cast<double>(stages) / static_cast<double>(steps);
  state.SetItemsProcessed(steps);
}

void BM_CaptureStep_FreeShape_LSE(benchmark::State& s) { run_steps(s, CaptureMethod::kFreeShape, SolverKind::kLSE); }
void BM_CaptureStep_Parametric_LSE(benchmark::State& s) { run_steps(s, CaptureMethod::kParametric, SolverKind::kLSE); }
void BM_CaptureStep_FreeShape_LSEI(benchmark::State& s) { run_steps(s, CaptureMethod::kFreeShape, SolverKind::kLSEI); }

/// A chain of n links of total length 3 m (the reference robot's), folded
/// so it starts away from singularities, chasing the 45-degree target.
Scenario chain(int n) {
  Scenario sc = paper_case(45, CaptureMethod::kFreeShape, SolverKind::kLSE);
  sc.model.links.clear();
  for (int i = 0; i < n; ++i) {
    const double L = 3.0 / n, m = 30.0 / n;
    sc.model.links.push_back(LinkParams{L, m, L / 2, m * L * L / 12, {}});
  }
  sc.initial.q = VecX::Constant(n, -1.2 * 3.14159 / n);
  sc.initial.q[0] = 1.5707963;
  sc.initial.qd = VecX::Zero(n);
  return sc;
}

/// Simulated seconds per wall second of one unpaced run against n.
void BM_ScaleWithLinks(benchmark::State& state) {
  const Scenario sc = chain(static_cast<int>(state.range(0)));
  auto sim = std::make_unique<Simulator>(sc);
  SimulationSink sink;
  std::int64_t steps = 0;
  for (auto _ : state) {
    if (!sim->step(sink)) {
      state.PauseTiming();
      sim = std::make_unique<Simulator>(sc);
      state.ResumeTiming();
      continue;
    }
    ++steps;
  }
  state.counters["sim_s_per_wall_s"] =
      benchmark::Counter(static_cast<double>(steps) * sc.sim.dt, benchmark::Counter::kIsRate);
  state.counters["n"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_ScaleWithLinks)->Arg(3)->Arg(6)->Arg(12);

void BM_MujocoStep_RK4(benchmark::State& state) {
  const Model m = reference_robot();
  mjModel* mm = test::load_mujoco(m, 1e-3);
  mjData* d = mj_makeData(mm);
  d->qpos[3] = 1.5707963267948966;
  d->qpos[4] = -1.5707963267948966;
  d->qpos[5] = -1.5707963267948966;
  for (int i = 0; i < 3; ++i) d->qfrc_applied[3 + i] = 0.1 * (i + 1);
  for (auto _ : state) mj_step(mm, d);
  state.SetItemsProcessed(state.iterations());
  mj_deleteData(d);
  mj_deleteModel(mm);
}

/// Spatial forward dynamics (CRBA + RNEA + Cholesky) of a random n-joint tree
/// (tests/spatial_tree_util.h), one call per iteration.
void BM_SpatialForwardDynamics(benchmark::State& state) {
  namespace sp = capture::spatial;
  std::mt19937 rng(7);
  sp::test::TreeOptions o;
  o.n = static_cast<int>(state.range(0));
  const sp::SpatialModel m = sp::test::random_tree(o, rng);
  sp::SpatialWorkspace ws(m);
  const sp::test::State s = sp::test::random_state(m, rng);
  const sp::VecV tau = sp::VecV::Constant(m.n, 0.5);
  for (auto _ : state) {
    sp::forward_dynamics(m, s.q, s.v, tau, ws);
    benchmark::DoNotOptimize(ws.vdot.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["n"] = static_cast<double>(o.n);
}
BENCHMARK(BM_SpatialForwardDynamics)->Arg(7)->Arg(20);

/// A shipped robot, loaded by us and by MuJoCo from the same URDF text
/// (robots/, tests/mujoco_spatial_util.h): our forward dynamics (kinematics,
/// CRBA, RNEA, Cholesky) against mj_forward with contacts and limits off (the
/// same work: kinematics, composite inertia, factorisation, bias, solve).
std::string shipped_urdf(int which) {
  static const char* kNames[] = {"servicer_7dof.urdf", "dual_arm_servicer.urdf"};
  return capture::test::mjs_detail::read_file(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + kNames[which]);
}
void BM_SpatialForwardDynamics_Shipped(benchmark::State& state) {
  namespace sp = capture::spatial;
  sp::SpatialModel m;
  std::vector<capture::urdf_io::UrdfError> errors;
  if (!capture::urdf_io::load_urdf(shipped_urdf(static_cast<int>(state.range(0))), m, errors)) {
    state.SkipWithError("robot did not load");
    return;
  }
  sp::SpatialWorkspace ws(m);
  std::mt19937 rng(7);
  const sp::test::State s = sp::test::random_state(m, rng);
  const sp::VecV tau = sp::VecV::Constant(m.n, 0.5);
  for (auto _ : state) {
    sp::forward_dynamics(m, s.q, s.v, tau, ws);
    benchmark::DoNotOptimize(ws.vdot.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["n"] = static_cast<double>(m.n);
}
void BM_MujocoForward_Shipped(benchmark::State& state) {
  mjModel* mm = capture::test::load_mujoco_free_base(shipped_urdf(static_cast<int>(state.range(0))));
  if (mm == nullptr) {
    state.SkipWithError("MuJoCo did not load the robot");
    return;
  }
  mjData* d = mj_makeData(mm);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 7; i < mm->nq; ++i) d->qpos[i] = u(rng);
  for (int i = 0; i < mm->nv; ++i) d->qvel[i] = u(rng);
  for (int i = 6; i < mm->nv; ++i) d->qfrc_applied[i] = 0.5;
  for (auto _ : state) {
    mj_forward(mm, d);
    benchmark::DoNotOptimize(d->qacc);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["n"] = static_cast<double>(mm->nv - 6);
  mj_deleteData(d);
  mj_deleteModel(mm);
}
BENCHMARK(BM_SpatialForwardDynamics_Shipped)->Arg(0)->Arg(1);
BENCHMARK(BM_MujocoForward_Shipped)->Arg(0)->Arg(1);

/// The spatial Generalized Jacobian (core/spatial/jacobian.h: kinematics,
/// CRBA, bias, base elimination, J*, b, reaction rows) of a shipped robot,
/// POSE task and XYZ reaction (the largest k and r), one call per iteration.
void BM_GeneralizedJacobian_Shipped(benchmark::State& state) {
  namespace sp = capture::spatial;
  sp::SpatialModel m;
  std::vector<capture::urdf_io::UrdfError> errors;
  if (!capture::urdf_io::load_urdf(shipped_urdf(static_cast<int>(state.range(0))), m, errors)) {
    state.SkipWithError("robot did not load");
    return;
  }
  sp::SpatialWorkspace ws(m);
  std::mt19937 rng(7);
  const sp::test::State s = sp::test::random_state(m, rng);
  sp::EndEffectorFrame ee_frame;
  ee_frame.frame = m.find_frame(state.range(0) == 0 ? "gripper_tip" : "left_tool_tip");
  capture::IkProblem p;
  sp::EndEffectorState ee;
  for (auto _ : state) {
    sp::generalized_jacobian(m, s.q, s.v, ee_frame, sp::TaskKind::kPose, sp::ReactionAxes::kXYZ, 1.0, ws, p, ee);
    benchmark::DoNotOptimize(p.J.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["n"] = static_cast<double>(m.n);
}
BENCHMARK(BM_GeneralizedJacobian_Shipped)->Arg(0)->Arg(1);

BENCHMARK(BM_CaptureStep_FreeShape_LSE);
BENCHMARK(BM_CaptureStep_Parametric_LSE);
BENCHMARK(BM_CaptureStep_FreeShape_LSEI);
BENCHMARK(BM_MujocoStep_RK4);

/// One shared solve_ik (core/solvers.h) on a random problem of k task rows,
/// r moment rows, f force rows and n joints: the solver's cost at the
/// spatial sizes (k = 2, r = 1, n = 3 is the planar size). range: kind
/// (0 LS, 1 LSE, 2 LSEI with bounds active, 3 WEIGHTED), k, r, f, n.
void BM_SolveIk(benchmark::State& state) {
  const auto kind = static_cast<SolverKind>(state.range(0));
  const int k = static_cast<int>(state.range(1)), r = static_cast<int>(state.range(2)),
            f = static_cast<int>(state.range(3)), n = static_cast<int>(state.range(4));
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  IkProblem p;
  p.n = n;
  p.J.resize(k, n);
  p.R_moment.resize(r, n);
  p.R_force.resize(f, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < k; ++i) p.J(i, j) = U(rng);
    for (int i = 0; i < r; ++i) p.R_moment(i, j) = 5.0 * U(rng);
    for (int i = 0; i < f; ++i) p.R_force(i, j) = 20.0 * U(rng);
  }
  p.b = IkRowVec::Constant(k, 0.1);
  p.r_moment = IkRowVec::Constant(r, 0.5);
  p.r_force = IkRowVec::Constant(f, 2.0);
  const IkRowVec xdd = IkRowVec::Constant(k, 0.3);
  SolverOptions opt;
  opt.kind = kind;
  IkVec lo = IkVec::Constant(n, -1e9), hi = IkVec::Constant(n, 1e9), qdd;
  SolverReport rep;
  if (kind == SolverKind::kLSEI) {  // cut every third joint to 70 % of its LSE value: bounds active
    opt.kind = SolverKind::kLSE;
    solve_ik(opt, p, xdd, lo, hi, qdd, rep);
    for (int i = 0; i < n; i += 3) (qdd[i] > 0 ? hi[i] : lo[i]) = 0.7 * qdd[i];
    opt.kind = kind;
  }
  for (auto _ : state) {
    solve_ik(opt, p, xdd, lo, hi, qdd, rep);
    benchmark::DoNotOptimize(qdd.data());
  }
  state.counters["bounds_active"] = rep.bounds_active;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SolveIk)
    ->ArgNames({"kind", "k", "r", "f", "n"})
    ->Args({1, 2, 1, 0, 3})
    ->Args({1, 3, 3, 0, 7})
    ->Args({1, 6, 3, 0, 9})
    ->Args({1, 6, 3, 0, 20})
    ->Args({1, 6, 3, 0, 64})
    ->Args({0, 6, 3, 0, 20})
    ->Args({2, 6, 3, 0, 20})
    ->Args({3, 2, 1, 2, 3})
    ->Args({3, 6, 3, 3, 20});

}  // namespace

BENCHMARK_MAIN();
