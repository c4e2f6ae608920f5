// Spatial open-loop runs end to end: each shipped robot's
// scenario through the library (and one through the capture-sim binary).
// The CSV keeps the contract; its rows, read back, conserve linear and
// angular momentum (computed here from the rows with our own body-velocity
// recursion, not with core/spatial's momentum()); the reaction force column
// equals the base mass times the finite difference of the base COM velocity
// of the rows; the quaternion stays unit; runs are deterministic; the planar
// robot stays in its plane; step() allocates nothing; halving a coarse dt
// divides the momentum drift and the energy-balance error (E - E0 - work of
// the torques) by about 16 (RK4); the base quaternion's sign is continuous
// (a spin past pi, a step too coarse for the spin); to_spatial throws on an
// invalid scenario. Then the validation
// rules of URDF scenarios (urdf_file confinement, URDF errors by element,
// lengths, methods, the end-effector link).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <new>
#include <sstream>
#include <stdexcept>

#include "run_binary.h"
#include "scenario/scenario_io.h"
#include "urdf/urdf_loader.h"

#include "counting_new.h"

namespace fs = std::filesystem;
using namespace capture;
using spatial::Vector3d;

namespace {

const std::string kScenarios = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";
const std::vector<std::string> kCases = {"open_loop_paper_planar", "open_loop_servicer_7dof",
                                         "open_loop_dual_arm_servicer", "open_loop_arm6_on_base"};

/// The column contract, written out here (not taken from the code under test).
std::string contract_header(int n) {
  std::string h = "t, base_x,base_y,base_z, base_qw,base_qx,base_qy,base_qz, base_vx,base_vy,base_vz, "
                  "base_wx,base_wy,base_wz, base_ax,base_ay,base_az, base_alphax,base_alphay,base_alphaz";
  for (const char* p : {"q", "dq", "ddq", "tau"})
    for (int i = 1; i <= n; ++i) h += std::string(", ") + p + std::to_string(i);
  h += ", ee_x,ee_y,ee_z, ee_vx,ee_vy,ee_vz, target_x,target_y,target_z, target_vx,target_vy,target_vz, "
       "reaction_fx,reaction_fy,reaction_fz, reaction_tx,reaction_ty,reaction_tz, s,ds,dds, err_pos,err_vel";
  std::string out;
  for (char c : h)
    if (c != ' ') out += c;
  return out;
}

v1::Scenario load_case(const std::string& name) {
  v1::Scenario msg;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(kScenarios + name + ".json", msg, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(msg, kScenarios, io::robots_dir(), fe)) << fe.to_string();
  for (const auto& e : io::validate(msg)) ADD_FAILURE() << name << ": " << e.to_string();
  return msg;
}

struct StringSink : spatial::SpatialSink {
  std::string text;
  explicit StringSink(int n) { text = io::spatial_csv_header(n) + "\n"; }
  void on_sample(const spatial::SpatialSample& s) override {
    std::string line;
    io::append_spatial_csv_row(line, s);
    text += line + "\n";
  }
};

struct RunResult {
  spatial::SpatialScenario sc;
  spatial::SpatialSummary summary;
  std::string csv;
};

RunResult run_case(const v1::Scenario& msg) {
  RunResult r;
  r.sc = io::to_spatial(msg);
  spatial::SpatialSimulator sim(r.sc);
  StringSink sink(r.sc.model.n);
  r.summary = sim.run(sink);
  r.csv = sink.text;
  return r;
}

struct Table {
  std::vector<std::string> names;
  std::map<std::string, int> col;
  std::vector<std::vector<double>> rows;
  spatial::SpatialSummary summary;  ///< of the run (run_table)
  double at(std::size_t r, const std::string& c) const { return rows[r][col.at(c)]; }
  Vector3d vec(std::size_t r, const std::string& a, const std::string& b, const std::string& c) const {
    return {at(r, a), at(r, b), at(r, c)};
  }
};

Table parse_csv(const std::string& text, std::string& header) {
  Table t;
  std::istringstream in(text);
  std::getline(in, header);
  std::istringstream hs(header);
  for (std::string name; std::getline(hs, name, ',');) {
    t.col[name] = static_cast<int>(t.names.size());
    t.names.push_back(name);
  }
  for (std::string line; std::getline(in, line);) {
    std::vector<double> row;
    std::istringstream ls(line);
    for (std::string v; std::getline(ls, v, ',');) {
      char* end = nullptr;
      row.push_back(std::strtod(v.c_str(), &end));
      EXPECT_TRUE(end && *end == '\0' && !v.empty()) << "not a number: '" << v << "'";
    }
    EXPECT_EQ(row.size(), t.names.size());
    t.rows.push_back(row);
  }
  return t;
}

/// Linear and angular momentum (about the world origin) of the state of row r,
/// from the body placements and our own velocity recursion.
void row_momentum(const spatial::SpatialModel& m, const Table& t, std::size_t r, Vector3d& p, Vector3d& L,
                  double& scale, double* energy = nullptr) {
  const int n = m.n;
  spatial::VecQ q(m.nq());
  spatial::VecV v(m.nv());
  q.head<3>() = t.vec(r, "base_x", "base_y", "base_z");
  q.segment<4>(3) << t.at(r, "base_qw"), t.at(r, "base_qx"), t.at(r, "base_qy"), t.at(r, "base_qz");
  v.head<3>() = t.vec(r, "base_vx", "base_vy", "base_vz");
  v.segment<3>(3) = t.vec(r, "base_wx", "base_wy", "base_wz");
  for (int i = 1; i <= n; ++i) {
    q[6 + i] = t.at(r, "q" + std::to_string(i));
    v[5 + i] = t.at(r, "dq" + std::to_string(i));
  }
  spatial::SpatialWorkspace ws(m);
  spatial::forward_kinematics(m, q, ws);
  std::vector<Vector3d> w(n + 1), vo(n + 1);  // angular velocity; velocity of the body point at the world origin
  w[0] = v.segment<3>(3);
  vo[0] = v.head<3>() - w[0].cross(q.head<3>());
  p.setZero();
  L.setZero();
  scale = 0.0;
  if (energy) *energy = 0.0;  // kinetic [J]: sum 1/2 m |v_c|^2 + 1/2 w . I_W w
  for (int i = 0; i <= n; ++i) {
    const auto& X = ws.X_world[i];
    if (i > 0) {
      const Vector3d a = X.R * m.axis[i];
      const double qd = v[5 + i];
      w[i] = w[m.parent[i]];
      vo[i] = vo[m.parent[i]];
      if (m.joint_type[i] == spatial::JointType::kRevolute) {
        w[i] += a * qd;
        vo[i] += X.p.cross(a) * qd;
      } else {
        vo[i] += a * qd;
      }
    }
    const auto& I = m.inertia[i];
    const Vector3d c = X.R * I.com + X.p;
    const Vector3d vc = vo[i] + w[i].cross(c);
    p += I.mass * vc;
    L += c.cross(I.mass * vc) + X.R * I.I_com * X.R.transpose() * w[i];
    scale += I.mass * vc.norm() * (1.0 + c.norm()) + (I.I_com * X.R.transpose() * w[i]).norm();
    if (energy) *energy += 0.5 * I.mass * vc.squaredNorm() + 0.5 * w[i].dot(X.R * I.I_com * X.R.transpose() * w[i]);
  }
}

class SpatialRun : public ::testing::TestWithParam<std::string> {};

TEST_P(SpatialRun, CsvContractConservationAndDeterminism) {
  const v1::Scenario msg = load_case(GetParam());
  const RunResult r = run_case(msg);
  const auto& m = r.sc.model;
  const int n = m.n;
  ASSERT_GT(n, 0);
  EXPECT_EQ(r.summary.outcome, Outcome::kCompleted) << r.summary.failure.data();
  std::string header;
  const Table t = parse_csv(r.csv, header);
  EXPECT_EQ(header, contract_header(n));
  // One row per output period and the final state.
  const double duration = msg.sim().duration(), rate = msg.sim().output_rate();
  ASSERT_EQ(t.rows.size(), static_cast<std::size_t>(std::llround(duration * rate)) + 1);
  EXPECT_DOUBLE_EQ(t.rows.back()[0], duration);

  // Unit quaternion, open-loop zeros, torques as the profile says.
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const double qn = std::sqrt(std::pow(t.at(k, "base_qw"), 2) + std::pow(t.at(k, "base_qx"), 2) +
                                std::pow(t.at(k, "base_qy"), 2) + std::pow(t.at(k, "base_qz"), 2));
    EXPECT_NEAR(qn, 1.0, 1e-12) << "row " << k;
    for (const char* c : {"target_x", "target_y", "target_z", "target_vx", "target_vy", "target_vz", "err_pos", "err_vel"})
      EXPECT_EQ(t.at(k, c), 0.0);
    for (int j = 0; j < n; ++j) {
      const auto& jt = msg.open_loop().joints(j);
      const double tau = jt.offset() + jt.amplitude() * std::sin(2 * M_PI * jt.frequency() * t.at(k, "t") + jt.phase());
      EXPECT_NEAR(t.at(k, "tau" + std::to_string(j + 1)), tau, 1e-12 * (1 + std::abs(tau)));
    }
  }

  // Momentum from the rows: conserved (no external force) to RK4 order.
  Vector3d p0, L0;
  double scale0 = 0.0, max_dp = 0.0, max_dL = 0.0, scale = 0.0;
  row_momentum(m, t, 0, p0, L0, scale0);
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    Vector3d p, L;
    double s = 0.0;
    row_momentum(m, t, k, p, L, s);
    scale = std::max(scale, s);
    max_dp = std::max(max_dp, (p - p0).norm());
    max_dL = std::max(max_dL, (L - L0).norm());
  }
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(max_dp, 1e-9 * scale) << "linear momentum drift from the rows";
  EXPECT_LT(max_dL, 1e-9 * scale) << "angular momentum drift from the rows";
  EXPECT_LT(r.summary.linear_momentum_drift, 1e-9 * scale);
  EXPECT_LT(r.summary.angular_momentum_drift, 1e-9 * scale);
  // And the drift the summary reports is the one the rows show (at most: it is over every step).
  EXPECT_GE(r.summary.linear_momentum_drift + 1e-12 * scale, max_dp);

  // Reaction force = base mass x acceleration of the base COM, by central differences of the rows' COM velocity.
  const double mb = m.inertia[0].mass;
  const Vector3d cb = m.inertia[0].com;
  auto com_velocity = [&](std::size_t k) {
    const Eigen::Quaterniond qb(t.at(k, "base_qw"), t.at(k, "base_qx"), t.at(k, "base_qy"), t.at(k, "base_qz"));
    return Vector3d(t.vec(k, "base_vx", "base_vy", "base_vz") + t.vec(k, "base_wx", "base_wy", "base_wz").cross(qb * cb));
  };
  double max_err = 0.0, max_F = 0.0;
  for (std::size_t k = 1; k + 1 < t.rows.size(); ++k) {
    const double h = t.at(k + 1, "t") - t.at(k - 1, "t");
    const Vector3d F_fd = mb * (com_velocity(k + 1) - com_velocity(k - 1)) / h;
    const Vector3d F = t.vec(k, "reaction_fx", "reaction_fy", "reaction_fz");
    max_err = std::max(max_err, (F - F_fd).norm());
    max_F = std::max(max_F, F.norm());
  }
  ASSERT_GT(max_F, 0.0);
  EXPECT_LT(max_err, 2e-3 * max_F) << "reaction force vs m_b d/dt v_com (central differences, h = 0.02 s)";
  EXPECT_NEAR(r.summary.max_abs_reaction_force, max_F, 0.05 * max_F);  // over every stage >= over the rows
  EXPECT_GE(r.summary.max_abs_reaction_force, max_F * (1 - 1e-12));

  // Base acceleration columns = finite differences of the base velocity columns.
  double acc_err = 0.0, acc_max = 0.0;
  for (std::size_t k = 1; k + 1 < t.rows.size(); ++k) {
    const double h = t.at(k + 1, "t") - t.at(k - 1, "t");
    const Vector3d a_fd = (t.vec(k + 1, "base_vx", "base_vy", "base_vz") - t.vec(k - 1, "base_vx", "base_vy", "base_vz")) / h;
    const Vector3d a = t.vec(k, "base_ax", "base_ay", "base_az");
    acc_err = std::max(acc_err, (a - a_fd).norm());
    acc_max = std::max(acc_max, a.norm());
  }
  EXPECT_LT(acc_err, 2e-3 * acc_max);

  // Path length s = integral of ds; ds = |v_ee|.
  for (std::size_t k = 0; k < t.rows.size(); ++k)
    EXPECT_NEAR(t.at(k, "ds"), t.vec(k, "ee_vx", "ee_vy", "ee_vz").norm(), 1e-12);
  double s_trap = 0.0;
  for (std::size_t k = 1; k < t.rows.size(); ++k)
    s_trap += 0.5 * (t.at(k, "t") - t.at(k - 1, "t")) * (t.at(k, "ds") + t.at(k - 1, "ds"));
  EXPECT_NEAR(t.rows.back()[t.col.at("s")], s_trap, 1e-3 * s_trap + 1e-12);

  // Determinism: the same scenario again, the same bytes.
  EXPECT_EQ(run_case(msg).csv, r.csv);

  // Summary: names in column order, format.
  const v1::RunSummary ps = io::to_proto(r.summary, r.sc);
  EXPECT_EQ(ps.trajectory_format(), "spatial/1");
  ASSERT_EQ(ps.joint_names_size(), n);
  for (int i = 0; i < n; ++i) EXPECT_EQ(ps.joint_names(i), m.joint_names[i + 1]);
  EXPECT_EQ(ps.method(), "OPEN_LOOP");
  EXPECT_GT(ps.base_attitude_drift(), 0.0);
  EXPECT_GE(ps.base_attitude_drift(), ps.final_attitude_error());
}

INSTANTIATE_TEST_SUITE_P(ShippedRobots, SpatialRun, ::testing::ValuesIn(kCases));

TEST(SpatialRunPlanar, PaperRobotStaysInItsPlane) {
  const RunResult r = run_case(load_case("open_loop_paper_planar"));
  std::string header;
  const Table t = parse_csv(r.csv, header);
  double moved = 0.0;
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    for (const char* c : {"base_z", "base_qx", "base_qy", "base_vz", "base_wx", "base_wy", "base_az", "base_alphax",
                          "base_alphay", "ee_z", "ee_vz", "reaction_fz", "reaction_tx", "reaction_ty"})
      EXPECT_LE(std::abs(t.at(k, c)), 1e-12) << c << " row " << k;
    moved = std::max(moved, std::abs(t.at(k, "base_qz")));
  }
  EXPECT_GT(moved, 1e-4);  // it did turn, about z
}

/// Runs sc through SpatialSimulator (completion required) and parses its CSV.
Table run_table(const spatial::SpatialScenario& sc) {
  spatial::SpatialSimulator sim(sc);
  StringSink sink(sc.model.n);
  const spatial::SpatialSummary& sum = sim.run(sink);
  EXPECT_EQ(sum.outcome, Outcome::kCompleted) << sum.failure.data();
  std::string header;
  Table t = parse_csv(sink.text, header);
  t.summary = sum;
  return t;
}

Eigen::Vector4d row_quat(const Table& t, std::size_t k) {
  return {t.at(k, "base_qw"), t.at(k, "base_qx"), t.at(k, "base_qy"), t.at(k, "base_qz")};
}

/// Drifts of one run with every step a row: max over the rows of |p - p0|,
/// |L - L0| (own recursion on the rows) and of the energy balance
/// |E - E0 - W|, W = integral of tau . dq (Simpson on the rows, at even rows).
struct Drifts {
  double dp = 0.0, dL = 0.0, dE = 0.0, scale = 0.0, work = 0.0;
  double summary_dp = 0.0, summary_dL = 0.0;
};

Drifts run_drifts(spatial::SpatialScenario sc, double dt) {
  sc.sim.dt = dt;
  sc.sim.output_rate = 1.0 / dt;
  const Table t = run_table(sc);
  const spatial::SpatialSummary& sum = t.summary;
  const std::size_t rows = t.rows.size();
  EXPECT_EQ(rows, static_cast<std::size_t>(std::llround(sc.sim.duration / dt)) + 1);
  EXPECT_EQ(rows % 2, 1u) << "Simpson needs an even number of intervals";
  const int n = sc.model.n;
  auto power = [&](std::size_t k) {  // tau . dq [W]
    double P = 0.0;
    for (int j = 1; j <= n; ++j) P += t.at(k, "tau" + std::to_string(j)) * t.at(k, "dq" + std::to_string(j));
    return P;
  };
  Drifts d;
  Vector3d p0, L0;
  double E0 = 0.0, s0 = 0.0, W = 0.0;
  row_momentum(sc.model, t, 0, p0, L0, s0, &E0);
  for (std::size_t k = 0; k < rows; ++k) {
    Vector3d p, L;
    double s = 0.0, E = 0.0;
    row_momentum(sc.model, t, k, p, L, s, &E);
    d.scale = std::max({d.scale, s, E});
    d.dp = std::max(d.dp, (p - p0).norm());
    d.dL = std::max(d.dL, (L - L0).norm());
    if (k >= 2 && k % 2 == 0) {
      W += dt / 3.0 * (power(k - 2) + 4.0 * power(k - 1) + power(k));
      d.dE = std::max(d.dE, std::abs(E - E0 - W));
      d.work = std::max(d.work, std::abs(W));
    }
  }
  d.summary_dp = sum.linear_momentum_drift;
  d.summary_dL = sum.angular_momentum_drift;
  return d;
}

// "Momentum is conserved to RK4 order in open-loop runs": the run loop itself
// (SpatialSimulator), at a step where truncation beats round-off, halving dt
// divides the momentum drift and the energy-balance error by about 2^4.
TEST(SpatialRunOrder, MomentumAndEnergyBalanceDriftAtFourthOrder) {
  spatial::SpatialScenario sc = io::to_spatial(load_case("open_loop_arm6_on_base"));
  // Vigorous: larger and faster torques than the shipped scenario, and a spinning base.
  for (auto& tq : sc.torques) {
    tq.amplitude *= 3.0;
    tq.frequency *= 2.0;
  }
  sc.v0.segment<3>(3) << 0.2, -0.1, 0.3;
  sc.sim.duration = 2.0;
  const Drifts a = run_drifts(sc, 0.02), b = run_drifts(sc, 0.01);
  ASSERT_GT(a.work, 1.0) << "the torques must do real work";
  const double eps = 1e-16 * a.scale;
  // truncation, not round-off, at both steps
  for (double e : {b.dp, b.dL, b.dE}) EXPECT_GT(e, 1e3 * eps);
  const std::pair<const char*, double> ratios[] = {
      {"linear momentum", a.dp / b.dp},           {"angular momentum", a.dL / b.dL},
      {"energy balance E - E0 - W", a.dE / b.dE}, {"summary linear momentum drift", a.summary_dp / b.summary_dp},
      {"summary angular momentum drift", a.summary_dL / b.summary_dL}};
  for (const auto& [what, r] : ratios) {
    std::printf("drift ratio dt 0.02 / 0.01, %s: %.2f\n", what, r);
    EXPECT_GT(r, 10.0) << what;
    EXPECT_LT(r, 22.0) << what;
  }
  // And the balance holds: the error is small next to the work done.
  EXPECT_LT(b.dE, 1e-4 * b.work);
}

// The base quaternion's sign is continuous in time: over a run that turns the
// base by more than pi, consecutive rows' quaternions stay close (no jump
// q -> -q) and w goes negative (no w >= 0 canonicalisation).
TEST(SpatialRunQuaternion, SignContinuousOverAFastSpin) {
  spatial::SpatialScenario sc = io::to_spatial(load_case("open_loop_servicer_7dof"));
  sc.q0.segment<4>(3) << 1, 0, 0, 0;
  sc.v0.segment<3>(3) << 0.4, -0.3, 2.5;  // [rad/s]: about 7.6 rad in 3 s
  sc.sim.duration = 3.0;
  sc.sim.output_rate = 100;
  const Table t = run_table(sc);
  ASSERT_EQ(t.summary.outcome, Outcome::kCompleted);
  auto quat = [&](std::size_t k) { return row_quat(t, k); };
  double min_w = 1.0, min_dot = 1.0;
  for (std::size_t k = 1; k < t.rows.size(); ++k) {
    min_dot = std::min(min_dot, quat(k).dot(quat(k - 1)));
    min_w = std::min(min_w, quat(k)[0]);
    // 0.01 s between rows at |omega| < ~5 rad/s: the quaternion moves by < ~0.03
    EXPECT_LT((quat(k) - quat(k - 1)).norm(), 0.05) << "row " << k;
  }
  EXPECT_GT(min_dot, 0.99);
  EXPECT_LT(min_w, -0.5) << "the base turned by more than pi and w followed continuously";
}

// The sign fix-up is live, not dead code: RK4's quaternion update has a
// negative scalar part for |omega| dt in about (3.2, 6.2) rad (1 - x^2/2 +
// x^4/24, x = |omega| dt / 2), so at |omega| dt = 4 rad an unfixed step would
// jump to the far hemisphere. Rows stay in the near one.
TEST(SpatialRunQuaternion, SignFixedOnAStepTooCoarseForTheSpin) {
  // A lone rigid body (no joints: an arm would not survive such a step), spinning about a principal axis.
  spatial::SpatialScenario sc;
  std::vector<urdf_io::UrdfError> errors;
  ASSERT_TRUE(urdf_io::load_urdf("<robot name='b'><link name='b'><inertial><mass value='10'/>"
                                 "<inertia ixx='1' ixy='0' ixz='0' iyy='2' iyz='0' izz='3'/></inertial></link></robot>",
                                 sc.model, errors));
  ASSERT_EQ(sc.model.n, 0);
  sc.q0.setZero(sc.model.nq());
  sc.q0[3] = 1.0;
  sc.v0.setZero(sc.model.nv());
  sc.v0.segment<3>(3) << 0.0, 0.0, 400.0;  // [rad/s]
  sc.sim.dt = 0.01;                        // |omega| dt = 4 rad
  sc.sim.duration = 0.03;
  sc.sim.output_rate = 100;
  const Table t = run_table(sc);
  ASSERT_EQ(t.summary.outcome, Outcome::kCompleted);
  ASSERT_EQ(t.rows.size(), 4u);
  for (std::size_t k = 1; k < t.rows.size(); ++k) {
    const Eigen::Vector4d a = row_quat(t, k - 1), b = row_quat(t, k);
    EXPECT_GT(a.dot(b), 0.0) << "row " << k;
    EXPECT_GT(spatial::rotation_angle(a, b), 0.5) << "row " << k << ": the step did turn the base a lot";
  }
}

TEST(SpatialConversion, ToSpatialThrowsOnAnInvalidScenario) {
  const v1::Scenario good = load_case("open_loop_servicer_7dof");
  EXPECT_NO_THROW((void)io::to_spatial(good));
  auto message = [](const v1::Scenario& sc) -> std::string {
    try {
      (void)io::to_spatial(sc);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no throw)";
  };
  v1::Scenario bad_link = good;
  bad_link.mutable_robot()->mutable_end_effector()->set_link("no_such_link");
  EXPECT_NE(message(bad_link).find("robot.end_effector.link"), std::string::npos) << message(bad_link);
  EXPECT_NE(message(bad_link).find("no_such_link"), std::string::npos);
  v1::Scenario bad_urdf = good;
  bad_urdf.mutable_robot()->set_urdf("<robot name='x'><link name='a'/>");
  EXPECT_NE(message(bad_urdf).find("robot.urdf"), std::string::npos) << message(bad_urdf);
  v1::Scenario by_file = good;
  by_file.mutable_robot()->set_urdf_file("servicer_7dof.urdf");  // not resolved
  EXPECT_NE(message(by_file).find("robot.urdf"), std::string::npos) << message(by_file);
}

TEST(SpatialRunNoAlloc, StepAllocatesNothing) {
  for (const auto& name : kCases) {
    spatial::SpatialSimulator sim(io::to_spatial(load_case(name)));
    spatial::SpatialSink sink;
    for (int i = 0; i < 5; ++i) sim.step(sink);
    g_allocs = 0;
    g_counting = true;
    for (int i = 0; i < 300 && sim.step(sink); ++i) {
    }
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << name;
  }
}

TEST(SpatialRunCli, CaptureSimWritesTheSameFiles) {
  const fs::path work = fs::temp_directory_path() / ("capture_test_spatial_run_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const test::Ran ran = test::run_binary({CAPTURE_SIM_BIN, "run", kScenarios + "open_loop_servicer_7dof.json", "--out", "out"}, work, 120);
  ASSERT_EQ(ran.rc, 0) << ran.err;
  const RunResult r = run_case(load_case("open_loop_servicer_7dof"));
  EXPECT_EQ(test::slurp(work / "out" / "trajectory.csv"), r.csv);
  v1::RunSummary s;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work / "out" / "summary.json"), s, err)) << err;
  EXPECT_EQ(s.trajectory_format(), "spatial/1");
  EXPECT_EQ(s.joint_names_size(), 7);
  EXPECT_EQ(s.outcome(), "COMPLETED");
  const test::Ran val = test::run_binary({CAPTURE_SIM_BIN, "validate", kScenarios + "open_loop_servicer_7dof.json"}, work, 60);
  EXPECT_EQ(val.rc, 0) << val.err;
  fs::remove_all(work);
}

// ------------------------------------------------------------------ validation

std::string servicer_urdf() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(io::robots_dir() + "/servicer_7dof.urdf", text, err)) << err;
  return text;
}

/// The errors of `sc`, one "field: rule" per line.
std::string errors_of(const v1::Scenario& sc) {
  std::string all;
  for (const auto& e : io::validate(sc)) all += e.to_string() + "\n";
  return all;
}

bool has_error(const v1::Scenario& sc, const std::string& field, const std::string& part) {
  for (const auto& e : io::validate(sc))
    if (e.field == field && e.rule.find(part) != std::string::npos) return true;
  return false;
}

v1::Scenario servicer_inline() {
  v1::Scenario sc = load_case("open_loop_servicer_7dof");
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdf);
  return sc;
}

class UrdfFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("capture_test_urdf_file_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "scn");
    fs::create_directories(dir_ / "outside");
    std::ofstream(dir_ / "outside" / "robot.urdf") << servicer_urdf();
  }
  void TearDown() override { fs::remove_all(dir_); }
  /// resolve_urdf_file on a scenario naming `file`, from the folder scn/ (library: none).
  bool resolve(const std::string& file, io::FieldError& fe, const std::string& library = "") {
    v1::Scenario sc = servicer_inline();
    sc.mutable_robot()->set_urdf_file(file);
    return io::resolve_urdf_file(sc, (dir_ / "scn").string(), library, fe);
  }
  fs::path dir_;
};

TEST_F(UrdfFile, RulesAreEnforcedAndNamed) {
  io::FieldError fe;
  EXPECT_FALSE(resolve("../outside/robot.urdf", fe));
  EXPECT_EQ(fe.field, "robot.urdf_file");
  EXPECT_NE(fe.rule.find("'..'"), std::string::npos) << fe.rule;
  EXPECT_FALSE(resolve((dir_ / "outside" / "robot.urdf").string(), fe));
  EXPECT_EQ(fe.field, "robot.urdf_file");
  EXPECT_NE(fe.rule.find("absolute"), std::string::npos) << fe.rule;
  EXPECT_FALSE(resolve("missing.urdf", fe));
  EXPECT_NE(fe.rule.find("not found"), std::string::npos) << fe.rule;
  // A symlink out of the folder.
  fs::create_symlink(dir_ / "outside" / "robot.urdf", dir_ / "scn" / "link.urdf");
  EXPECT_FALSE(resolve("link.urdf", fe));
  EXPECT_NE(fe.rule.find("outside the folder"), std::string::npos) << fe.rule;
  // A symlinked folder out of it, too.
  fs::create_directory_symlink(dir_ / "outside", dir_ / "scn" / "sub");
  EXPECT_FALSE(resolve("sub/robot.urdf", fe));
  EXPECT_NE(fe.rule.find("outside the folder"), std::string::npos) << fe.rule;
  // Over 1 MiB.
  std::ofstream(dir_ / "scn" / "big.urdf") << std::string(1024 * 1024 + 1, ' ');
  EXPECT_FALSE(resolve("big.urdf", fe));
  EXPECT_NE(fe.rule.find("1 MiB"), std::string::npos) << fe.rule;
  // Not a regular file.
  fs::create_directories(dir_ / "scn" / "folder.urdf");
  EXPECT_FALSE(resolve("folder.urdf", fe));
  EXPECT_NE(fe.rule.find("regular file"), std::string::npos) << fe.rule;
  // A good one in the folder, and one in a library; the folder comes first.
  fs::copy_file(dir_ / "outside" / "robot.urdf", dir_ / "scn" / "robot.urdf");
  EXPECT_TRUE(resolve("robot.urdf", fe)) << fe.to_string();
  EXPECT_TRUE(resolve("servicer_7dof.urdf", fe, io::robots_dir())) << fe.to_string();
  v1::Scenario sc = servicer_inline();
  sc.mutable_robot()->set_urdf_file("robot.urdf");
  ASSERT_TRUE(io::resolve_urdf_file(sc, (dir_ / "scn").string(), io::robots_dir(), fe));
  EXPECT_EQ(sc.robot().kind_case(), v1::Robot::kUrdf);
  EXPECT_EQ(sc.robot().urdf(), servicer_urdf());
  EXPECT_TRUE(io::validate(sc).empty()) << errors_of(sc);
  // The server side never reads paths.
  sc.mutable_robot()->set_urdf_file("robot.urdf");
  EXPECT_TRUE(has_error(sc, "robot.urdf_file", "resolved by the client")) << errors_of(sc);
}

TEST(SpatialValidation, UrdfErrorsNameTheElement) {
  v1::Scenario sc = servicer_inline();
  std::string urdf = sc.robot().urdf();
  // A zero axis on the elbow.
  const auto at = urdf.find("<joint name=\"elbow_pitch\"");
  ASSERT_NE(at, std::string::npos);
  const auto axis = urdf.find("<axis xyz=\"", at);
  const auto close = urdf.find("\"", axis + 11);
  urdf.replace(axis + 11, close - (axis + 11), "0 0 0");
  sc.mutable_robot()->set_urdf(urdf);
  EXPECT_TRUE(has_error(sc, "robot.urdf", "elbow_pitch")) << errors_of(sc);
  // Not XML at all: an error on robot.urdf, no crash.
  sc.mutable_robot()->set_urdf("<robot");
  EXPECT_FALSE(io::validate(sc).empty());
  // Over 1 MiB.
  sc.mutable_robot()->set_urdf(std::string(1024 * 1024 + 10, ' '));
  EXPECT_TRUE(has_error(sc, "robot.urdf", "1 MiB")) << errors_of(sc);
}

TEST(SpatialValidation, LengthsMethodsAndLinks) {
  v1::Scenario sc = servicer_inline();
  sc.mutable_initial_state()->add_q(0.0);
  EXPECT_TRUE(has_error(sc, "initial_state.q", "(7), got 8")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_initial_state()->add_qd(0.0);
  EXPECT_TRUE(has_error(sc, "initial_state.qd", "(7), got 1")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_open_loop()->mutable_joints()->RemoveLast();
  EXPECT_TRUE(has_error(sc, "open_loop.joints", "(7), got 6")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_open_loop()->mutable_joints(2)->set_frequency(-1.0);
  EXPECT_TRUE(has_error(sc, "open_loop.joints[2].frequency", ">= 0")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_robot()->mutable_end_effector()->set_link("no_such_link");
  EXPECT_TRUE(has_error(sc, "robot.end_effector.link", "unknown link 'no_such_link'")) << errors_of(sc);
  EXPECT_TRUE(has_error(sc, "robot.end_effector.link", "'base'")) << errors_of(sc);  // lists valid links
  sc = servicer_inline();
  sc.mutable_robot()->clear_end_effector();
  EXPECT_TRUE(has_error(sc, "robot.end_effector.link", "is required")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);
  // A closed-loop method on this open-loop file: open_loop refused, target and solver required.
  EXPECT_TRUE(has_error(sc, "open_loop", "OPEN_LOOP only")) << errors_of(sc);
  EXPECT_TRUE(has_error(sc, "target", "is required")) << errors_of(sc);
  EXPECT_TRUE(has_error(sc, "solver.kind", "is required")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_target()->set_speed(0.1);
  EXPECT_TRUE(has_error(sc, "target", "not used by OPEN_LOOP")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_solver()->set_kind(v1::Solver::LSE);
  EXPECT_TRUE(has_error(sc, "solver", "not used by OPEN_LOOP")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_initial_state()->mutable_base()->set_x(1.0);
  EXPECT_TRUE(has_error(sc, "initial_state.base", "planar only")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_initial_state()->mutable_base_orientation()->set_w(1.01);
  EXPECT_TRUE(has_error(sc, "initial_state.base_orientation", "unit quaternion")) << errors_of(sc);
  sc = servicer_inline();
  sc.mutable_initial_state()->mutable_base_orientation()->set_w(1.0 + 5e-7);  // round-off: normalised
  EXPECT_TRUE(io::validate(sc).empty()) << errors_of(sc);
  EXPECT_DOUBLE_EQ(io::to_spatial(sc).q0.segment<4>(3).norm(), 1.0);
  sc = servicer_inline();
  sc.mutable_robot()->add_links()->set_mass(1.0);
  EXPECT_TRUE(has_error(sc, "robot.links", "must be empty")) << errors_of(sc);
  // Several sections at once: all reported.
  sc = servicer_inline();
  sc.mutable_initial_state()->add_q(0.0);
  sc.mutable_open_loop()->mutable_joints()->RemoveLast();
  sc.mutable_robot()->mutable_end_effector()->set_link("nope");
  EXPECT_EQ(io::validate(sc).size(), 3u) << errors_of(sc);
}

TEST(SpatialValidation, PlanarScenariosRejectSpatialFields) {
  std::string text, err;
  ASSERT_TRUE(io::read_file(kScenarios + "paper_t1_45deg_parametric_lse.json", text, err));
  v1::Scenario sc;
  io::FieldError fe;
  ASSERT_TRUE(io::parse_scenario_json(text, sc, fe));
  ASSERT_TRUE(io::validate(sc).empty());
  v1::Scenario bad = sc;
  bad.mutable_capture()->set_method(v1::Capture::OPEN_LOOP);
  EXPECT_TRUE(has_error(bad, "capture.method", "OPEN_LOOP runs a URDF robot")) << errors_of(bad);
  bad = sc;
  bad.mutable_open_loop()->add_joints();
  EXPECT_TRUE(has_error(bad, "open_loop", "URDF robot only")) << errors_of(bad);
  bad = sc;
  bad.mutable_initial_state()->mutable_base_position()->set_z(1.0);
  EXPECT_TRUE(has_error(bad, "initial_state.base_position", "URDF robots only")) << errors_of(bad);
  bad = sc;
  bad.mutable_robot()->mutable_end_effector()->set_link("x");
  EXPECT_TRUE(has_error(bad, "robot.end_effector", "URDF robots only")) << errors_of(bad);
  // The planar summary says its format.
  EXPECT_EQ(io::to_proto(Summary{}, io::to_core(sc)).trajectory_format(), "planar/1");
}

TEST(SpatialValidation, ScenarioSizeLimitExcludesTheUrdf) {
  v1::Scenario sc = servicer_inline();
  // ~900 KiB of URDF (a comment): valid, though the scenario's own limit is 64 KiB.
  std::string urdf = sc.robot().urdf();
  urdf.insert(urdf.find("<robot"), "<!--" + std::string(900 * 1024, 'x') + "-->\n");
  sc.mutable_robot()->set_urdf(urdf);
  EXPECT_TRUE(io::validate(sc).empty()) << errors_of(sc).substr(0, 500);
  // Estimated bytes count the spatial columns: 43 + 4 n values a row.
  const double rows = 3.0 * 100 + 2;
  EXPECT_NEAR(io::estimated_run_bytes(sc), io::spatial_csv_header(7).size() + 1 + rows * (43 + 28) * io::Limits::kCsvValueBytes, 1.0);
}

// ------------------------------------------------------------------ the POSE columns

/// The POSE columns, written out here: appended at the end of a POSE run's row.
const char* const kPoseColumns =
    ",ee_qw,ee_qx,ee_qy,ee_qz,ee_wx,ee_wy,ee_wz,target_qw,target_qx,target_qy,target_qz,target_wx,target_wy,"
    "target_wz,err_rot,err_wrot";

Eigen::Quaterniond quat_cols(const Table& t, std::size_t r, const std::string& p) {
  return Eigen::Quaterniond(t.at(r, p + "qw"), t.at(r, p + "qx"), t.at(r, p + "qy"), t.at(r, p + "qz"));
}

/// The shipped servicer capture as a POSE run (reaction Z: 7 >= 6 + 1) of a tumbling target with a grasp
/// frame off its body, a row at every step.
v1::Scenario servicer_pose_tumbling_run() {
  v1::Scenario msg;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(kScenarios + "spatial/servicer_7dof_free_shape_lse_position.json", msg, err)) << err;
  io::FieldError fe;
  EXPECT_TRUE(io::resolve_urdf_file(msg, kScenarios + "spatial/", io::robots_dir(), fe)) << fe.to_string();
  msg.set_name("servicer_pose_tumbling");
  msg.mutable_capture()->set_kp(7.7);  // the gains this check was written with (the shipped file's are gentler)
  msg.mutable_capture()->set_kd(5.0);
  msg.mutable_capture()->set_task(v1::Capture::POSE);
  msg.mutable_solver()->set_reaction_axes(v1::Solver::Z);
  auto* t = msg.mutable_target();
  auto* q = t->mutable_orientation();  // 0.04 rad about x
  q->set_w(std::cos(0.02));
  q->set_x(std::sin(0.02));
  t->mutable_angular_velocity()->set_x(0.01);
  t->mutable_angular_velocity()->set_y(-0.02);
  t->mutable_angular_velocity()->set_z(0.05);
  t->mutable_grasp()->mutable_position()->set_z(-0.03);
  auto* g = t->mutable_grasp()->mutable_orientation();  // 0.03 rad about y
  g->set_w(std::cos(0.015));
  g->set_y(std::sin(0.015));
  msg.mutable_sim()->set_duration(4.0);
  msg.mutable_sim()->set_output_rate(1000.0);  // every step: the capture step is a row
  for (const auto& e : io::validate(msg)) ADD_FAILURE() << e.to_string();
  return msg;
}

// The POSE run's trajectory.csv through capture-sim: the header is the
// contract's with the POSE columns appended, every row has 43 + 4 n + 16
// values; the target columns are the closed form of the grasp frame computed
// here (exp([omega] t) R0 R_g, c0 + v t + R(t) r_g); err_rot and err_wrot are
// the angle and rate difference of the columns; the end-effector rate column
// is the finite difference of its quaternion column (world frame); the
// capture row is the first with all four errors within their tolerances, and
// its errors are the summary's. A non-POSE run keeps its columns.
TEST(SpatialRunPose, CsvColumnsAgreeWithTheClosedFormAndTheSummary) {
  const fs::path work = fs::temp_directory_path() / ("capture_test_spatial_pose_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  const v1::Scenario msg = servicer_pose_tumbling_run();
  std::ofstream(work / "pose.json") << io::message_json(msg);
  const test::Ran ran = test::run_binary({CAPTURE_SIM_BIN, "run", "pose.json", "--out", "out"}, work, 120);
  ASSERT_EQ(ran.rc, 0) << ran.err;
  std::string header;
  const Table t = parse_csv(test::slurp(work / "out" / "trajectory.csv"), header);
  EXPECT_EQ(header, contract_header(7) + kPoseColumns);
  ASSERT_EQ(t.names.size(), 43u + 28u + 16u);
  EXPECT_EQ(static_cast<int>(t.names.size()), io::spatial_columns(7, true));
  v1::RunSummary s;
  std::string err;
  ASSERT_TRUE(io::parse_summary_json(test::slurp(work / "out" / "summary.json"), s, err)) << err;
  ASSERT_EQ(s.outcome(), "COMPLETED") << s.failure();
  EXPECT_EQ(s.task(), "POSE");
  ASSERT_TRUE(s.captured());
  ASSERT_GT(t.rows.size(), 3000u);

  // The closed form of the grasp frame, from the scenario's numbers.
  const Vector3d c0(msg.target().position().x(), msg.target().position().y(), msg.target().position().z());
  const Vector3d v(msg.target().velocity().x(), msg.target().velocity().y(), msg.target().velocity().z());
  const Vector3d w(0.01, -0.02, 0.05), r_g(0.0, 0.0, -0.03);
  const Eigen::Quaterniond R0(Eigen::AngleAxisd(0.04, Vector3d::UnitX())), Rg(Eigen::AngleAxisd(0.03, Vector3d::UnitY()));
  const double tol_rot = 1e-3, tol_wrot = 1e-3, tol_pos = 1e-3, tol_vel = 1e-3;  // the documented defaults
  double worst_target_q = 0.0, worst_target_p = 0.0, worst_err_rot = 0.0, worst_err_wrot = 0.0, worst_fd = 0.0;
  double hold_rot = 0.0, hold_wrot = 0.0;
  std::size_t capture_row = t.rows.size();
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const double time = t.at(r, "t");
    const Eigen::Quaterniond qe = quat_cols(t, r, "ee_"), qt = quat_cols(t, r, "target_");
    EXPECT_NEAR(qe.norm(), 1.0, 1e-12);
    EXPECT_NEAR(qt.norm(), 1.0, 1e-12);
    if (r > 0) {  // continuous sign
      EXPECT_GT(qe.coeffs().dot(quat_cols(t, r - 1, "ee_").coeffs()), 0.0) << time;
      EXPECT_GT(qt.coeffs().dot(quat_cols(t, r - 1, "target_").coeffs()), 0.0) << time;
    }
    const Eigen::Quaterniond R = Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * time, w.normalized())) * R0;
    worst_target_q = std::max(worst_target_q, qt.angularDistance(R * Rg));
    worst_target_p = std::max(worst_target_p, (t.vec(r, "target_x", "target_y", "target_z") - (c0 + v * time + R * r_g)).norm());
    EXPECT_EQ(t.vec(r, "target_wx", "target_wy", "target_wz"), w);
    // err_rot: the rotation angle between the two quaternion columns (Eigen's, not the code's).
    worst_err_rot = std::max(worst_err_rot, std::abs(t.at(r, "err_rot") - qe.angularDistance(qt)));
    const Vector3d we = t.vec(r, "ee_wx", "ee_wy", "ee_wz");
    worst_err_wrot = std::max(worst_err_wrot, std::abs(t.at(r, "err_wrot") - (we - w).norm()));
    if (r > 0 && r + 1 < t.rows.size()) {  // omega_world = 2 vec(q' q^-1), q' by central difference
      const double h = t.at(r + 1, "t") - t.at(r - 1, "t");
      Eigen::Quaterniond dq;
      dq.coeffs() = (quat_cols(t, r + 1, "ee_").coeffs() - quat_cols(t, r - 1, "ee_").coeffs()) / h;
      worst_fd = std::max(worst_fd, (2.0 * (dq * qe.conjugate()).vec() - we).norm());
    }
    const bool within = t.at(r, "err_pos") <= tol_pos && t.at(r, "err_vel") <= tol_vel && t.at(r, "err_rot") <= tol_rot &&
                        t.at(r, "err_wrot") <= tol_wrot;
    if (capture_row == t.rows.size() && within) capture_row = r;
    if (capture_row < t.rows.size()) {
      hold_rot = std::max(hold_rot, t.at(r, "err_rot"));
      hold_wrot = std::max(hold_wrot, t.at(r, "err_wrot"));
    }
  }
  EXPECT_LE(worst_target_q, 1e-12);   // [rad]
  EXPECT_LE(worst_target_p, 1e-12);   // [m]
  EXPECT_LE(worst_err_rot, 1e-12);    // [rad]
  EXPECT_LE(worst_err_wrot, 1e-15);   // [rad/s]
  EXPECT_LE(worst_fd, 1e-5);          // [rad/s] O(h^2) of the central difference
  // The capture: the first row within all four tolerances, the summary's time and errors.
  ASSERT_LT(capture_row, t.rows.size());
  EXPECT_GT(t.at(0, "err_rot"), tol_rot);  // the run starts off the grasp orientation
  EXPECT_DOUBLE_EQ(t.at(capture_row, "t"), s.capture_time());
  EXPECT_EQ(t.at(capture_row, "err_rot"), s.capture_orientation_error());
  EXPECT_EQ(t.at(capture_row, "err_wrot"), s.capture_angular_velocity_error());
  EXPECT_LE(s.capture_orientation_error(), tol_rot);
  EXPECT_LE(s.capture_angular_velocity_error(), tol_wrot);
  EXPECT_EQ(s.hold_max_orientation_error(), hold_rot);  // a row at every step: the same maximum
  EXPECT_EQ(s.hold_max_angular_velocity_error(), hold_wrot);
  std::printf("[ POSE csv ] capture t = %.3f s  err_rot %.3e rad  err_wrot %.3e rad/s  hold max %.3e rad %.3e rad/s\n",
              s.capture_time(), s.capture_orientation_error(), s.capture_angular_velocity_error(), hold_rot, hold_wrot);

  // The same run as POSITION: no POSE columns, the orientation errors absent from the summary.
  v1::Scenario position = msg;
  position.mutable_capture()->set_task(v1::Capture::POSITION);
  position.mutable_solver()->set_reaction_axes(v1::Solver::XYZ);
  position.mutable_target()->mutable_grasp()->clear_orientation();
  position.mutable_sim()->set_duration(0.1);
  std::ofstream(work / "position.json") << io::message_json(position);
  ASSERT_EQ(test::run_binary({CAPTURE_SIM_BIN, "run", "position.json", "--out", "pos"}, work, 120).rc, 0);
  const Table tp = parse_csv(test::slurp(work / "pos" / "trajectory.csv"), header);
  EXPECT_EQ(header, contract_header(7));
  // Estimated bytes count the POSE columns: 43 + 4 n + 16 values a row for POSE.
  const double rows = 4.0 * 1000 + 2;
  EXPECT_NEAR(io::estimated_run_bytes(msg),
              io::spatial_csv_header(7, true).size() + 1 + rows * (43 + 28 + 16) * io::Limits::kCsvValueBytes, 1.0);
  fs::remove_all(work);
}

// The shipped tumbling-target capture through capture-sim, as docs/spatial.md's
// table runs it: the dual-arm servicer (14 joints), POSE, free-shape LSE with
// reaction XYZ (14 >= 6 + 3) captures and holds with the reaction at
// round-off; the LS twin captures at the same time but turns the base. The
// base's rotation is measured here from the rows' quaternion columns
// (Eigen's angle, not the summary's), the reaction from the rows' moment
// columns. The non-redundant arm6 POSE LSE file is refused by validate with
// the counts.
TEST(SpatialRunShipped, TumblingTargetDualArmPoseLseIsReactionlessAndItsLsTwinIsNot) {
  const fs::path work = fs::temp_directory_path() / ("capture_test_spatial_tumbling_" + std::to_string(getpid()));
  fs::remove_all(work);
  fs::create_directories(work);
  struct Result {
    v1::RunSummary summary;
    double max_base_angle = 0.0, max_T_rows = 0.0, last_err_rot = 0.0, last_err_pos = 0.0;
  };
  auto run = [&](const std::string& name) {
    Result r;
    const test::Ran ran =
        test::run_binary({CAPTURE_SIM_BIN, "run", kScenarios + "spatial/" + name + ".json", "--out", name}, work, 120);
    EXPECT_EQ(ran.rc, 0) << ran.err;
    std::string err, header;
    EXPECT_TRUE(io::parse_summary_json(test::slurp(work / name / "summary.json"), r.summary, err)) << err;
    const Table t = parse_csv(test::slurp(work / name / "trajectory.csv"), header);
    EXPECT_EQ(header, contract_header(14) + kPoseColumns);
    const Eigen::Quaterniond q0 = quat_cols(t, 0, "base_");
    for (std::size_t k = 0; k < t.rows.size(); ++k) {
      r.max_base_angle = std::max(r.max_base_angle, q0.angularDistance(quat_cols(t, k, "base_")));
      r.max_T_rows = std::max(r.max_T_rows, t.vec(k, "reaction_tx", "reaction_ty", "reaction_tz").norm());
    }
    r.last_err_rot = t.at(t.rows.size() - 1, "err_rot");
    r.last_err_pos = t.at(t.rows.size() - 1, "err_pos");
    return r;
  };
  const Result lse = run("dual_arm_servicer_tumbling_free_shape_lse_pose");
  const Result ls = run("dual_arm_servicer_tumbling_free_shape_ls_pose");
  for (const Result* r : {&lse, &ls}) {
    const v1::RunSummary& s = r->summary;
    SCOPED_TRACE(s.solver());
    EXPECT_EQ(s.outcome(), "COMPLETED") << s.failure();
    EXPECT_EQ(s.task(), "POSE");
    EXPECT_TRUE(s.captured());
    EXPECT_TRUE(s.held());
    EXPECT_LE(s.capture_orientation_error(), 1e-3);  // [rad] the default tolerance
    EXPECT_LE(s.capture_angular_velocity_error(), 1e-3);
    EXPECT_LE(r->last_err_rot, 2e-3);  // [rad] still within the hold band at the end
    EXPECT_LE(r->last_err_pos, 2e-3);  // [m]
  }
  EXPECT_LT(lse.summary.max_abs_reaction_torque(), 1e-9);  // [N m] every stage
  EXPECT_LT(lse.summary.base_attitude_drift(), 1e-9);      // [rad]
  EXPECT_LT(lse.max_T_rows, 1e-9);
  EXPECT_LT(lse.max_base_angle, 1e-9);
  EXPECT_GT(ls.summary.max_abs_reaction_torque(), 1.0);  // [N m]
  EXPECT_GT(ls.max_base_angle, 1e-3);                    // [rad]
  std::printf("[ dual-arm tumbling POSE ] LSE: t %.3f s max|T| %.2e N m base angle %.2e rad; LS: t %.3f s max|T| %.3g N m "
              "base angle %.3g rad\n", lse.summary.capture_time(), lse.summary.max_abs_reaction_torque(),
              lse.max_base_angle, ls.summary.capture_time(), ls.summary.max_abs_reaction_torque(), ls.max_base_angle);
  // 6 < 6 + 3: the 6-joint arm has no redundancy left for the reaction.
  const test::Ran bad =
      test::run_binary({CAPTURE_SIM_BIN, "validate", kScenarios + "invalid/arm6_on_base_pose_lse.json"}, work, 60);
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("solver.kind: LSE needs at least k + r = 6 + 3 = 9 moving joints for capture.task POSE"),
            std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("the robot has 6 (6 < 6 + 3)"), std::string::npos) << bad.err;
  fs::remove_all(work);
}

}  // namespace
