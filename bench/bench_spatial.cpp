// The full spatial closed-loop step against MuJoCo's mj_step
// (RK4) on the same free-floating URDF robots, in one run, interleaved.
//
//   build/dev/bench/bench_spatial --benchmark_repetitions=9
//     --benchmark_enable_random_interleaving=true --benchmark_min_time=0.2
//
// Robots: robots/servicer_7dof.urdf (7 joints), dual_arm_servicer.urdf (14),
// four_arm_servicer.urdf (28).
// - Ours/<robot>: SpatialSimulator::step of a free-shape LSE capture, POSITION
//   task, reaction XYZ, the controller in every RK4 stage (sim.control_rate =
//   0; rows at the default 100 Hz, so one step in ten also fills a row). The
//   target starts 0.14 m from the end-effector and drifts at 12 mm/s; when the
//   run ends (capture + 1 s hold, ~3 s) a fresh simulator starts with the
//   timer paused.
// - Mujoco/<robot>: MuJoCo 2.2.2's mj_step with integrator RK4, dt 1 ms, on
//   the model tests/mujoco_spatial_util.h builds from the same URDF text (free
//   joint on the root, contacts, limits and gravity off), constant applied
//   joint forces, no controller; reset to the initial state every 3000 steps
//   with the timer paused (the same as ours).
// - Part/<robot>/<k>: the first k parts of one closed-loop stage, in the
//   simulator's order (1 generalized_jacobian, 2 + solve_ik, 3 +
//   inverse_dynamics_free_floating, 4 + forward_dynamics, 5 + frame_point and
//   base_reaction), alternating between two states one stage apart so that
//   nothing is reused from the previous iteration: the difference between
//   consecutive k is what that part costs inside a stage.
// After the run a table prints the median of the repetitions of each, the
// ratio ours / MuJoCo per robot, the parts per stage, and the power law
// t = a n^p fitted (least squares on logs) over the three joint counts.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/capture_laws.h"
#include "core/solvers.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/jacobian.h"
#include "core/spatial/simulator.h"
#include "tests/mujoco_spatial_util.h"
#include "urdf/urdf_loader.h"

namespace {
using namespace capture;
namespace sp = capture::spatial;

struct Robot {
  const char* key;   ///< benchmark name part
  const char* file;  ///< robots/
  const char* ee;    ///< end-effector link
};
constexpr Robot kRobots[] = {
    {"servicer_7dof", "servicer_7dof.urdf", "gripper_tip"},
    {"dual_arm_14", "dual_arm_servicer.urdf", "left_tool_tip"},
    {"four_arm_28", "four_arm_servicer.urdf", "arm_a_tool_tip"},
};
constexpr int kResetSteps = 3000;

std::string urdf_text(const Robot& r) {
  return capture::test::mjs_detail::read_file(std::string(CAPTURE_SOURCE_DIR) + "/robots/" + r.file);
}

/// Every arm at (0, 0.5, 0, -1, 0, 0.5, 0) rad (bent, away from singularities).
sp::VecQ initial_q(const sp::SpatialModel& m) {
  sp::VecQ q = sp::VecQ::Zero(m.nq());
  q[3] = 1.0;
  const double arm[7] = {0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0};
  for (int i = 0; i < m.n; ++i) q[7 + i] = arm[i % 7];
  return q;
}

/// The closed-loop scenario of the benchmark (the file comment), built in
/// code as tests/test_no_alloc.cpp does.
sp::SpatialScenario scenario(const Robot& r) {
  sp::SpatialScenario sc;
  std::vector<urdf_io::UrdfError> errors;
  if (!urdf_io::load_urdf(urdf_text(r), sc.model, errors)) throw std::runtime_error(std::string("URDF: ") + r.file);
  const int n = sc.model.n;
  sc.name = r.key;
  sc.q0 = initial_q(sc.model);
  sc.v0 = sp::VecV::Zero(6 + n);
  sc.ee_frame = sc.model.find_frame(r.ee);
  sp::SpatialWorkspace ws(sc.model);
  sp::forward_kinematics(sc.model, sc.q0, sc.v0, ws);
  sc.target.position0_world =
      sp::frame_point(sc.model, ws, sc.ee_frame, sp::Vector3d::Zero()).position + sp::Vector3d(0.1, -0.05, 0.08);
  sc.target.velocity_world = sp::Vector3d(0.01, 0.005, -0.005);
  sc.method = sp::SpatialMethod::kFreeShape;
  sc.task = sp::TaskKind::kPosition;
  sc.reaction_axes = sp::ReactionAxes::kXYZ;
  sc.solver.kind = SolverKind::kLSE;
  sc.limits.assign(n, JointLimits{});
  return sc;
}

void BM_Ours(benchmark::State& state, const Robot* r) {
  const sp::SpatialScenario sc = scenario(*r);
  auto sim = std::make_unique<sp::SpatialSimulator>(sc);
  sp::SpatialSink sink;
  std::int64_t steps = 0, stages = 0;
  for (auto _ : state) {
    const std::int64_t before = sim->summary().stages;
    if (!sim->step(sink)) {  // the final step only observes: restart
      state.PauseTiming();
      if (sim->summary().outcome == Outcome::kFailed) {
        state.SkipWithError(sim->summary().failure.data());
        break;
      }
      sim = std::make_unique<sp::SpatialSimulator>(sc);
      state.ResumeTiming();
      continue;
    }
    stages += sim->summary().stages - before;
    ++steps;
  }
  state.counters["stages_per_step"] = steps > 0 ? static_cast<double>(stages) / static_cast<double>(steps) : 0.0;
  state.counters["n"] = sc.model.n;
  state.SetItemsProcessed(steps);
}

void BM_Mujoco(benchmark::State& state, const Robot* r) {
  const std::string text = urdf_text(*r);
  sp::SpatialModel m;
  std::vector<urdf_io::UrdfError> errors;
  urdf_io::load_urdf(text, m, errors);
  mjModel* mm = capture::test::load_mujoco_free_base(text);
  mm->opt.integrator = mjINT_RK4;
  mm->opt.timestep = 1e-3;
  mjData* d = mj_makeData(mm);
  const sp::VecQ q0 = initial_q(m);
  auto reset = [&] {
    mj_resetData(mm, d);
    for (int i = 1; i <= m.n; ++i) {
      const int j = mj_name2id(mm, mjOBJ_JOINT, m.joint_names[i].c_str());
      d->qpos[mm->jnt_qposadr[j]] = q0[7 + i - 1];
      d->qfrc_applied[mm->jnt_dofadr[j]] = 0.5;  // [N m]
    }
  };
  reset();
  std::int64_t steps = 0;
  for (auto _ : state) {
    mj_step(mm, d);
    if (++steps % kResetSteps == 0) {
      state.PauseTiming();
      reset();
      state.ResumeTiming();
    }
  }
  benchmark::DoNotOptimize(d->qpos[0]);
  state.counters["n"] = m.n;
  state.SetItemsProcessed(steps);
  mj_deleteData(d);
  mj_deleteModel(mm);
}

/// Two states of a running capture, one RK4 step apart (t = 0.5 s), from the
/// simulator's own rows.
struct StageInputs {
  sp::VecQ q[2];
  sp::VecV v[2];
};
StageInputs stage_inputs(const sp::SpatialScenario& sc) {
  struct Grab : sp::SpatialSink {
    std::vector<sp::SpatialSample> rows;
    void on_sample(const sp::SpatialSample& s) override { rows.push_back(s); }
  } sink;
  sp::SpatialScenario s = sc;
  s.sim.output_rate = 1000.0;  // every step a row
  s.sim.duration = 0.502;
  sp::SpatialSimulator sim(s);
  sim.run(sink);
  StageInputs in;
  for (int k = 0; k < 2; ++k) {
    const sp::SpatialSample& r = sink.rows.at(500 + k);
    const int n = sc.model.n;
    in.q[k].resize(7 + n);
    in.q[k] << r.base_position, r.base_quat, r.q;
    in.v[k].resize(6 + n);
    in.v[k] << r.base_velocity, r.base_omega, r.dq;
  }
  return in;
}

void BM_Part(benchmark::State& state, const Robot* r, int parts) {
  const sp::SpatialScenario sc = scenario(*r);
  const sp::SpatialModel& m = sc.model;
  const StageInputs in = stage_inputs(sc);
  sp::SpatialWorkspace ws(m);
  sp::EndEffectorFrame eef;
  eef.frame = sc.ee_frame;
  IkProblem p;
  sp::EndEffectorState ee;
  IkRowVec xdd = IkRowVec::Zero(3);
  IkVec lo = IkVec::Constant(m.n, -sp::kInf), hi = IkVec::Constant(m.n, sp::kInf), qdd = IkVec::Zero(m.n);
  sp::VecV qdd_v = sp::VecV::Zero(m.n), tau = sp::VecV::Zero(m.n);
  SolverReport rep;
  double sink = 0.0;
  int k = 0;
  for (auto _ : state) {
    const sp::VecQ& q = in.q[k];
    const sp::VecV& v = in.v[k];
    k ^= 1;
    sp::generalized_jacobian(m, q, v, eef, sc.task, sc.reaction_axes, sc.solver.length_scale, ws, p, ee);
    if (parts >= 2) {
      xdd = free_shape_command<sp::Vector3d>(sc.capture.kp, sc.capture.kd, ee.position, ee.velocity,
                                         sc.target.position0_world, sc.target.velocity_world);
      solve_ik(sc.solver, p, xdd, lo, hi, qdd, rep);
    }
    if (parts >= 3) {
      qdd_v = qdd;
      sp::inverse_dynamics_free_floating(m, q, v, qdd_v, ws);
      tau = ws.tau;
    }
    if (parts >= 4) sp::forward_dynamics(m, q, v, tau, ws);
    if (parts >= 5) {
      sink += sp::frame_point(m, ws, sc.ee_frame, sc.ee_offset).velocity.x();
      sink += sp::base_reaction(m, q, v, ws.vdot).moment.z();
    }
    benchmark::DoNotOptimize(sink);
    benchmark::DoNotOptimize(p.J.data());
    benchmark::DoNotOptimize(ws.vdot.data());
  }
  state.counters["n"] = m.n;
  state.SetItemsProcessed(state.iterations());
}

const char* const kPartNames[] = {"", "generalized_jacobian", "solve_ik", "inverse_dynamics_free_floating",
                                  "forward_dynamics", "frame_point + base_reaction"};

/// Collects every repetition's real time per iteration [ns] by name.
class Collector : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, std::vector<double>> times, cpu_times;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && !r.error_occurred) {
        double unit = 1.0;  // r.time_unit -> ns
        switch (r.time_unit) {
          case benchmark::kSecond: unit = 1e9; break;
          case benchmark::kMillisecond: unit = 1e6; break;
          case benchmark::kMicrosecond: unit = 1e3; break;
          case benchmark::kNanosecond: break;
        }
        times[r.run_name.function_name].push_back(r.GetAdjustedRealTime() * unit);
        cpu_times[r.run_name.function_name].push_back(r.GetAdjustedCPUTime() * unit);
      }
    ConsoleReporter::ReportRuns(runs);
  }
  /// Median [ns] of the repetitions: CPU time of the benchmark's thread (cpu) or wall time.
  double median(const std::string& name, bool cpu) const {
    const auto& src = cpu ? cpu_times : times;
    auto it = src.find(name);
    if (it == src.end() || it->second.empty()) return NAN;
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    const std::size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
  }
  std::size_t count(const std::string& name) const {
    auto it = times.find(name);
    return it == times.end() ? 0 : it->second.size();
  }
};

/// Least squares on log t = log a + p log n.
void fit_power(const char* what, const double n[3], const double t[3]) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int k = 0;
  for (int i = 0; i < 3; ++i)
    if (std::isfinite(t[i]) && t[i] > 0) {
      const double x = std::log(n[i]), y = std::log(t[i]);
      sx += x, sy += y, sxx += x * x, sxy += x * y, ++k;
    }
  if (k < 2) return;
  const double p = (k * sxy - sx * sy) / (k * sxx - sx * sx);
  const double a = std::exp((sy - p * sx) / k);
  std::printf("  %-8s t = %.3g us * n^%.2f   (per joint at n = 7 / 14 / 28: %.3f / %.3f / %.3f us)\n", what,
              a * 1e-3, p, t[0] / n[0] * 1e-3, t[1] / n[1] * 1e-3, t[2] / n[2] * 1e-3);
}

}  // namespace

int main(int argc, char** argv) {
  // Registered robot by robot, ours then MuJoCo's then the parts: with
  // --benchmark_enable_random_interleaving=true every repetition of every
  // benchmark runs in a shuffled order.
  for (const Robot& r : kRobots) {
    benchmark::RegisterBenchmark((std::string("Ours/") + r.key).c_str(), BM_Ours, &r);
    benchmark::RegisterBenchmark((std::string("Mujoco/") + r.key).c_str(), BM_Mujoco, &r);
    for (int k = 1; k <= 5; ++k)
      benchmark::RegisterBenchmark((std::string("Part/") + r.key + "/" + std::to_string(k)).c_str(), BM_Part, &r, k);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  Collector rep;
  benchmark::RunSpecifiedBenchmarks(&rep);

  for (const bool cpu : {true, false}) {
    std::printf("\nMedians over the repetitions, %s per step / per call:\n",
                cpu ? "CPU time of the benchmark thread" : "wall time");
    std::printf("  %-14s %4s %12s %12s %8s %10s\n", "robot", "n", "ours [us]", "MuJoCo [us]", "ratio", "reps");
    double n[3], ours[3], mj[3];
    for (int i = 0; i < 3; ++i) {
      const Robot& r = kRobots[i];
      n[i] = 7.0 * (1 << i);
      ours[i] = rep.median(std::string("Ours/") + r.key, cpu);
      mj[i] = rep.median(std::string("Mujoco/") + r.key, cpu);
      std::printf("  %-14s %4.0f %12.2f %12.2f %8.2f %6zu/%zu\n", r.key, n[i], ours[i] * 1e-3, mj[i] * 1e-3,
                  ours[i] / mj[i], rep.count(std::string("Ours/") + r.key), rep.count(std::string("Mujoco/") + r.key));
    }
    std::printf("Growth with the joint count n (fit over n = 7, 14, 28):\n");
    fit_power("ours", n, ours);
    fit_power("MuJoCo", n, mj);
    std::printf("One closed-loop stage, part by part (increments of the Part/<robot>/k medians) [us]:\n");
    for (const Robot& r : kRobots) {
      std::printf("  %s:", r.key);
      double prev = 0.0;
      for (int k = 1; k <= 5; ++k) {
        const double t = rep.median(std::string("Part/") + r.key + "/" + std::to_string(k), cpu);
        std::printf(" %s %.2f;", kPartNames[k], (t - prev) * 1e-3);
        prev = t;
      }
      std::printf(" stage %.2f (x4 = %.2f)\n", prev * 1e-3, 4 * prev * 1e-3);
    }
  }
  benchmark::Shutdown();
  return 0;
}
