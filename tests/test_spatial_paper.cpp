// The spatial engine reproduces the planar one, at the file level: the paper's planar scenario files
// (scenarios/paper_*.json) and their spatial twins (scenarios/spatial/, the
// same robot as robots/paper_planar.urdf, task POSITION_XY, reaction axes Z)
// run through the path capture-sim takes (load_scenario_file,
// resolve_urdf_file, validate, to_core / to_spatial, the simulators, the CSV
// sinks), and their trajectory.csv files agree column by column, by name:
// the same rows, the same capture step, every in-plane column within 1e-9
// relative (of max(1, max_t |planar column|)), every out-of-plane column
// below 1e-12. Two engines written apart (2-D closed forms against the
// spatial tree algebra, the planar IK glue against the spatial Generalized
// Jacobian) meet only in the files.
#include <gtest/gtest.h>

#include <limits>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <filesystem>

#include "core/spatial/simulator.h"
#include "run_binary.h"
#include "scenario/scenario_io.h"

namespace capture {
namespace {

const std::string kScenarios = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";

/// A trajectory.csv read back: columns by name.
struct Table {
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> col;
  std::size_t rows = 0;
  const std::vector<double>& at(const std::string& name) const {
    static const std::vector<double> none;
    const auto it = col.find(name);
    EXPECT_NE(it, col.end()) << "no column " << name;
    return it == col.end() ? none : it->second;
  }
};

Table parse_csv(const std::string& text) {
  Table t;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  {
    std::istringstream h(line);
    for (std::string name; std::getline(h, name, ',');) t.names.push_back(name);
  }
  while (std::getline(in, line)) {
    std::istringstream r(line);
    std::size_t i = 0;
    for (std::string cell; std::getline(r, cell, ','); ++i) {
      EXPECT_LT(i, t.names.size()) << "row " << t.rows << " has too many cells";
      if (i < t.names.size()) t.col[t.names[i]].push_back(std::stod(cell));
    }
    EXPECT_EQ(i, t.names.size()) << "row " << t.rows;
    ++t.rows;
  }
  return t;
}

/// A FILE* into memory (the sinks write to a FILE, as capture-sim's do).
struct MemFile {
  char* buf = nullptr;
  std::size_t size = 0;
  std::FILE* f = open_memstream(&buf, &size);
  std::string close() {
    std::fclose(f);
    std::string s(buf, size);
    std::free(buf);
    return s;
  }
};

v1::Scenario load(const std::string& path) {
  v1::Scenario sc;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(path, sc, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(sc, path.substr(0, path.rfind('/')), io::robots_dir(), fe)) << fe.to_string();
  for (const auto& e : io::validate(sc)) ADD_FAILURE() << path << ": " << e.to_string();
  return sc;
}

struct RunResult {
  Table csv;
  v1::RunSummary summary;
};

RunResult run_planar(const std::string& path) {
  const v1::Scenario msg = load(path);
  const Scenario sc = io::to_core(msg);
  MemFile m;
  Simulator sim(sc);
  io::CsvSink sink(m.f, sc.model.n());
  const Summary& s = sim.run(sink);
  RunResult r;
  r.summary = io::to_proto(s, sc);
  r.csv = parse_csv(m.close());
  return r;
}

RunResult run_spatial(const std::string& path) {
  const v1::Scenario msg = load(path);
  MemFile m;
  spatial::SpatialSimulator sim(io::to_spatial(msg));
  io::SpatialCsvSink sink(m.f, sim.scenario().model.n);
  const spatial::SpatialSummary& s = sim.run(sink);
  RunResult r;
  r.summary = io::to_proto(s, sim.scenario());
  r.csv = parse_csv(m.close());
  return r;
}

/// 2 atan2(qz, qw), unwrapped along the rows (the yaw of a rotation about z).
std::vector<double> yaw_unwrapped(const Table& t) {
  const auto& qw = t.at("base_qw");
  const auto& qz = t.at("base_qz");
  std::vector<double> out(qw.size());
  for (std::size_t i = 0; i < qw.size(); ++i) {
    double a = 2.0 * std::atan2(qz[i], qw[i]);
    if (i > 0) a += 2.0 * M_PI * std::round((out[i - 1] - a) / (2.0 * M_PI));
    out[i] = a;
  }
  return out;
}

class SpatialPaper : public ::testing::TestWithParam<const char*> {};

TEST_P(SpatialPaper, TrajectoryCsvReproducesThePlanarFile) {
  const std::string name = GetParam();
  const RunResult planar = run_planar(kScenarios + name + ".json");
  const RunResult spatial = run_spatial(kScenarios + "spatial/" + name + ".json");
  ASSERT_EQ(planar.summary.outcome(), "COMPLETED") << planar.summary.failure();
  ASSERT_EQ(spatial.summary.outcome(), "COMPLETED") << spatial.summary.failure();
  EXPECT_EQ(spatial.summary.trajectory_format(), "spatial/1");
  EXPECT_EQ(spatial.summary.method(), planar.summary.method());
  EXPECT_EQ(spatial.summary.solver(), planar.summary.solver());
  EXPECT_EQ(spatial.summary.task(), "POSITION_XY");
  // LS does not use the reaction: no axes in its file, none in its summary.
  EXPECT_EQ(spatial.summary.reaction_axes(), spatial.summary.solver() == "LS" ? "" : "Z");

  // The same rows and the same capture step.
  ASSERT_GT(planar.csv.rows, 100u);
  ASSERT_EQ(spatial.csv.rows, planar.csv.rows);
  ASSERT_TRUE(planar.summary.captured());
  EXPECT_TRUE(spatial.summary.captured());
  const double dt = 1e-3;  // the files' sim.dt
  EXPECT_LT(std::abs(spatial.summary.capture_time() - planar.summary.capture_time()), 0.5 * dt)
      << "planar " << planar.summary.capture_time() << " s, spatial " << spatial.summary.capture_time() << " s";
  EXPECT_EQ(spatial.summary.held(), planar.summary.held());

  // In-plane columns: by name, or by the mapping of the planar quantities.
  const std::map<std::string, std::string> renamed = {
      {"base_omega", "base_wz"}, {"base_alpha", "base_alphaz"}, {"reaction_torque", "reaction_tz"}};
  const std::vector<double> theta = yaw_unwrapped(spatial.csv);
  double worst = 0.0;
  std::string worst_col;
  int compared = 0;
  for (const std::string& pc : planar.csv.names) {
    if (pc == "reaction_torque_peak") continue;  // planar only: the peak |T| over a step's stages
    const std::vector<double>* sp = nullptr;
    if (pc == "base_theta") sp = &theta;
    else if (renamed.count(pc)) sp = &spatial.csv.at(renamed.at(pc));
    else sp = &spatial.csv.at(pc);
    const std::vector<double>& pl = planar.csv.at(pc);
    ASSERT_EQ(sp->size(), pl.size()) << pc;
    double diff = 0.0, scale = 1.0;
    for (std::size_t i = 0; i < pl.size(); ++i) {
      diff = std::max(diff, std::abs((*sp)[i] - pl[i]));
      scale = std::max(scale, std::abs(pl[i]));
    }
    EXPECT_LE(diff, 1e-9 * scale) << name << ": column " << pc << " max |spatial - planar| = " << diff
                                  << " (scale " << scale << ")";
    if (diff / scale > worst) {
      worst = diff / scale;
      worst_col = pc;
    }
    ++compared;
  }
  EXPECT_EQ(compared, 1 + 9 + 4 * 3 + 16);  // t, 9 base, 4 x 3 joint, 16 end-effector / target / reaction / path / error
  // Out of the plane: nothing moves.
  double worst_out = 0.0;
  std::string worst_out_col;
  for (const char* c : {"base_z", "base_qx", "base_qy", "base_vz", "base_wx", "base_wy", "reaction_tx", "reaction_ty",
                        "reaction_fz", "base_az", "base_alphax", "base_alphay", "ee_z", "ee_vz"}) {
    double m = 0.0;
    for (double v : spatial.csv.at(c)) m = std::max(m, std::abs(v));
    EXPECT_LT(m, 1e-12) << name << ": out-of-plane column " << c;
    if (m > worst_out || worst_out_col.empty()) {
      worst_out = m;
      worst_out_col = c;
    }
  }
  const std::string out_of_plane = worst_out == 0.0 ? std::string("every out-of-plane column exactly 0")
                                                     : "worst out-of-plane " + std::to_string(worst_out) + " (" +
                                                           worst_out_col + ")";
  std::printf("[ spatial ] %-32s %zu rows, capture at %.3f s; worst relative column difference %.3g (%s); %s\n",
              name.c_str(), planar.csv.rows, planar.summary.capture_time(), worst, worst_col.c_str(),
              out_of_plane.c_str());
}

INSTANTIATE_TEST_SUITE_P(PaperCases, SpatialPaper,
                         ::testing::Values("paper_t1_45deg_parametric_lse", "paper_t1_45deg_free_shape_lse",
                                           "paper_t2_0deg_parametric_lse", "paper_t2_0deg_free_shape_lse",
                                           "paper_t1_45deg_parametric_ls", "paper_t1_45deg_free_shape_ls",
                                           "paper_t2_0deg_parametric_ls", "paper_t2_0deg_free_shape_ls"),
                         [](const auto& info) { return std::string(info.param); });

// The twins are the planar files in the spatial vocabulary: base pose,
// joint angles, target line, gains and solver carried over field by field
// (a stale twin would reproduce another case).
TEST(SpatialPaperFiles, TwinsCarryThePlanarFields) {
  for (const char* name : {"paper_t1_45deg_parametric_lse", "paper_t1_45deg_free_shape_lse", "paper_t2_0deg_parametric_lse",
                           "paper_t2_0deg_free_shape_lse", "paper_t1_45deg_parametric_ls", "paper_t1_45deg_free_shape_ls",
                           "paper_t2_0deg_parametric_ls", "paper_t2_0deg_free_shape_ls"}) {
    SCOPED_TRACE(name);
    const v1::Scenario p = load(kScenarios + name + ".json");
    const v1::Scenario s = load(kScenarios + "spatial/" + name + ".json");
    const Scenario pc = io::to_core(p);
    const spatial::SpatialScenario sc = io::to_spatial(s);
    EXPECT_EQ(sc.q0[0], pc.initial.base_pose[0]);
    EXPECT_EQ(sc.q0[1], pc.initial.base_pose[1]);
    EXPECT_EQ(sc.q0[2], 0.0);
    EXPECT_NEAR(2.0 * std::atan2(sc.q0[6], sc.q0[3]), pc.initial.base_pose[2], 1e-15);
    ASSERT_EQ(sc.model.n, pc.model.n());
    for (int i = 0; i < sc.model.n; ++i) EXPECT_EQ(sc.q0[7 + i], pc.initial.q[i]);
    EXPECT_EQ(sc.target.position0_world.head<2>(), pc.target.position0_world);
    EXPECT_EQ(sc.target.position0_world.z(), 0.0);
    // speed (cos h, sin h): the twin's JSON holds the decimals, the planar side calls cos and sin at run
  // time, so a libm that rounds cos(pi/4) the other way is 1 ulp off: equal to 4 ulp of the speed.
  EXPECT_LE((sc.target.velocity_world.head<2>() - pc.target.velocity()).cwiseAbs().maxCoeff(),
            4 * std::numeric_limits<double>::epsilon() * pc.target.velocity().norm());
    EXPECT_EQ(sc.target.velocity_world.z(), 0.0);
    EXPECT_EQ(sc.method == spatial::SpatialMethod::kParametric, pc.capture.method == CaptureMethod::kParametric);
    EXPECT_EQ(sc.task, spatial::TaskKind::kPositionXY);
    if (pc.solver.kind != SolverKind::kLS) EXPECT_EQ(sc.reaction_axes, spatial::ReactionAxes::kZ);
    EXPECT_EQ(sc.solver.kind, pc.solver.kind);
    // The planar default (0.1), stated in the file: a URDF robot's default is kSpatialReactionSigmaThreshold.
    if (pc.solver.kind != SolverKind::kLS)
      EXPECT_EQ(sc.solver.reaction_sigma_threshold, pc.solver.reaction_sigma_threshold);
    EXPECT_EQ(sc.capture.kp, pc.capture.kp);
    EXPECT_EQ(sc.capture.kd, pc.capture.kd);
    EXPECT_EQ(sc.capture.position_tolerance, pc.capture.position_tolerance);
    EXPECT_EQ(sc.capture.velocity_tolerance, pc.capture.velocity_tolerance);
    EXPECT_EQ(sc.capture.hold, pc.capture.hold);
    EXPECT_EQ(sc.sim.dt, pc.sim.dt);
    EXPECT_EQ(sc.sim.duration, pc.sim.duration);
    EXPECT_EQ(sc.sim.output_rate, pc.sim.output_rate);
  }
}

// The shipped 3-D capture: the servicer's gripper catches a slowly drifting
// target with LSE on the whole reaction moment (k = 3, r = 3, n = 7): the
// capture happens and holds, and the reaction moment and the base's rotation
// stay at round-off, nine orders below a run that ignores the reaction (LS
// on the same file).
TEST(SpatialPaperFiles, ServicerCapturesInThreeDimensions) {
  const std::string path = kScenarios + "spatial/servicer_7dof_free_shape_lse_position.json";
  const RunResult lse = run_spatial(path);
  ASSERT_EQ(lse.summary.outcome(), "COMPLETED") << lse.summary.failure();
  EXPECT_TRUE(lse.summary.captured());
  EXPECT_TRUE(lse.summary.held());
  EXPECT_EQ(lse.summary.task(), "POSITION");
  EXPECT_EQ(lse.summary.reaction_axes(), "XYZ");
  EXPECT_LE(lse.summary.capture_position_error(), 1e-3);
  // The end-effector met the target in 3-D at the capture row.
  const auto& t = lse.csv.at("t");
  double e_min = 1e9;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double dx = lse.csv.at("ee_x")[i] - lse.csv.at("target_x")[i];
    const double dy = lse.csv.at("ee_y")[i] - lse.csv.at("target_y")[i];
    const double dz = lse.csv.at("ee_z")[i] - lse.csv.at("target_z")[i];
    e_min = std::min(e_min, std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  EXPECT_LE(e_min, 2e-3);
  v1::Scenario ls_msg = load(path);
  ls_msg.mutable_solver()->set_kind(v1::Solver::LS);
  ls_msg.mutable_solver()->clear_reaction_axes();  // LS does not use the reaction
  for (const auto& e : io::validate(ls_msg)) ADD_FAILURE() << e.to_string();
  MemFile m;
  spatial::SpatialSimulator ls_sim(io::to_spatial(ls_msg));
  io::SpatialCsvSink sink(m.f, 7);
  const spatial::SpatialSummary& ls = ls_sim.run(sink);
  (void)m.close();
  ASSERT_EQ(ls.outcome, Outcome::kCompleted);
  std::printf("[ spatial ] servicer 3-D capture at %.3f s: max|T| LSE %.3g N m vs LS %.3g N m; attitude drift LSE %.3g "
              "rad vs LS %.3g rad\n",
              lse.summary.capture_time(), lse.summary.max_abs_reaction_torque(), ls.max_abs_reaction_torque,
              lse.summary.base_attitude_drift(), ls.base_attitude_drift);
  // LSE keeps the whole reaction moment at round-off (the configuration stays above a URDF
  // robot's default reaction_sigma_threshold, so the solution is never damped); LS turns the base.
  EXPECT_FALSE(load(path).solver().has_reaction_sigma_threshold());  // the file uses the default
  EXPECT_GT(lse.summary.min_reaction_sigma(), io::kSpatialReactionSigmaThreshold) << lse.summary.min_reaction_sigma();
  EXPECT_LT(lse.summary.max_abs_reaction_torque(), 1e-9 * ls.max_abs_reaction_torque);
  EXPECT_LT(lse.summary.base_attitude_drift(), 1e-9 * ls.base_attitude_drift);
  EXPECT_GT(ls.base_attitude_drift, 0.01);
  // The planar default 0.1 lies above this arm's relative sigma, so it damps from t = 0 and the
  // reaction moment grows: why a URDF robot's default is kSpatialReactionSigmaThreshold.
  v1::Scenario damped_msg = load(path);
  damped_msg.mutable_solver()->set_reaction_sigma_threshold(SolverOptions{}.reaction_sigma_threshold);
  MemFile md;
  spatial::SpatialSimulator damped_sim(io::to_spatial(damped_msg));
  io::SpatialCsvSink damped_sink(md.f, 7);
  const spatial::SpatialSummary& damped = damped_sim.run(damped_sink);
  (void)md.close();
  std::printf("[ spatial ] servicer with reaction_sigma_threshold 0.1: max|T| %.3g N m, attitude drift %.3g rad\n",
              damped.max_abs_reaction_torque, damped.base_attitude_drift);
  EXPECT_LT(lse.summary.min_reaction_sigma(), SolverOptions{}.reaction_sigma_threshold);
  EXPECT_GT(damped.max_abs_reaction_torque, 1e6 * lse.summary.max_abs_reaction_torque());
}


// capture-sim itself: `run` of a spatial twin writes the trajectory.csv the
// in-process path above compares (byte for byte), and a summary.json with the
// closed-loop fields; `validate` accepts every shipped closed-loop file.
TEST(SpatialPaperFiles, CaptureSimWritesTheSameFiles) {
  namespace fs = std::filesystem;
  const fs::path work = fs::temp_directory_path() / ("capture_test_spatial_paper_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const std::string file = kScenarios + "spatial/paper_t1_45deg_free_shape_lse.json";
  const test::Ran ran = test::run_binary({CAPTURE_SIM_BIN, "run", file, "--out", "out"}, work, 120);
  ASSERT_EQ(ran.rc, 0) << ran.err;
  EXPECT_NE(ran.out.find("task POSITION_XY, reaction Z"), std::string::npos) << ran.out;
  const v1::Scenario msg = load(file);
  MemFile m;
  spatial::SpatialSimulator sim(io::to_spatial(msg));
  io::SpatialCsvSink sink(m.f, sim.scenario().model.n);
  sim.run(sink);
  EXPECT_EQ(test::slurp(work / "out" / "trajectory.csv"), m.close());
  v1::RunSummary summary;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work / "out" / "summary.json"), summary, err)) << err;
  EXPECT_EQ(summary.method(), "FREE_SHAPE");
  EXPECT_EQ(summary.solver(), "LSE");
  EXPECT_EQ(summary.task(), "POSITION_XY");
  EXPECT_EQ(summary.reaction_axes(), "Z");
  EXPECT_TRUE(summary.captured());
  EXPECT_TRUE(summary.held());
  EXPECT_GT(summary.min_task_sigma(), 0.0);
  EXPECT_GT(summary.min_reaction_sigma(), 0.0);
  EXPECT_EQ(summary.capture_time(), sim.summary().capture_time);
  bool captured_event = false;
  for (const auto& e : summary.events()) captured_event = captured_event || e.kind() == "captured";
  EXPECT_TRUE(captured_event);
  for (const auto& entry : fs::directory_iterator(kScenarios + "spatial")) {
    const test::Ran val = test::run_binary({CAPTURE_SIM_BIN, "validate", entry.path().string()}, work, 60);
    EXPECT_EQ(val.rc, 0) << entry.path() << ": " << val.err;
  }
  // The PARAMETRIC plan is checked by validate too: a twin whose target line is out of reach fails there.
  v1::Scenario far = load(kScenarios + "spatial/paper_t2_0deg_parametric_lse.json");
  far.mutable_target()->mutable_position()->set_y(40.0);
  ASSERT_TRUE(io::validate(far).empty());
  const std::string far_file = (work / "far.json").string();
  std::ofstream(far_file) << io::message_json(far);
  const test::Ran bad = test::run_binary({CAPTURE_SIM_BIN, "validate", far_file}, work, 60);
  EXPECT_EQ(bad.rc, 1) << bad.out;
  EXPECT_NE(bad.err.find("plan: "), std::string::npos) << bad.err;
  fs::remove_all(work);
}

}  // namespace
}  // namespace capture
