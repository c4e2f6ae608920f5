// Monte Carlo campaigns: distributions (moments, truncation,
// independence of the draws), splitmix64 against its reference outputs, the
// per-sample sensing seed, the statistics (Wilson interval and the type-7
// percentile against independent computations, failure reasons, order
// independence) and the validation of bad distributions and solvers.
#include <gtest/gtest.h>

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "scenario/statistics.h"
#include "scenario/sweep.h"

namespace capture {
namespace {

v1::Scenario paper_base() {
  v1::Scenario sc;
  io::FieldError fe;
  std::string err;
  EXPECT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", sc, err))
      << err;
  return sc;
}

/// A new parameter of `sw` on `field` with distribution `d`.
v1::SweepParameter* add(v1::Sweep& sw, const std::string& field, v1::SweepParameter::Distribution d) {
  v1::SweepParameter* p = sw.add_parameters();
  p->set_field(field);
  p->set_distribution(d);
  return p;
}

/// A UNIFORM parameter on [lo, hi).
v1::SweepParameter* add_uniform(v1::Sweep& sw, const std::string& field, double lo, double hi) {
  v1::SweepParameter* p = add(sw, field, v1::SweepParameter::UNIFORM);
  p->set_min(lo);
  p->set_max(hi);
  return p;
}

v1::Sweep monte_carlo(int samples) {
  v1::Sweep sw;
  *sw.mutable_base() = paper_base();
  sw.set_design(v1::Sweep::MONTE_CARLO);
  sw.set_seed(20261217);
  sw.set_samples(samples);
  return sw;
}

std::vector<io::FieldError> prepare(v1::Sweep& sw) { return io::prepare_sweep(sw, std::string(CAPTURE_SOURCE_DIR) + "/scenarios"); }

bool has_error(const std::vector<io::FieldError>& errors, const std::string& field, const std::string& rule_part) {
  for (const auto& e : errors)
    if (e.field == field && e.rule.find(rule_part) != std::string::npos) return true;
  return false;
}

std::string dump(const std::vector<io::FieldError>& errors) {
  std::string s;
  for (const auto& e : errors) s += e.to_string() + "\n";
  return s;
}

TEST(Campaign, Splitmix64MatchesTheReferenceOutputs) {
  // Vigna's splitmix64.c seeded with 1234567: its first three outputs.
  EXPECT_EQ(io::derive_seed(1234567, 0), 6457827717110365317ULL);
  EXPECT_EQ(io::derive_seed(1234567, 1), 3203168211198807973ULL);
  EXPECT_EQ(io::derive_seed(1234567, 2), 9817491932198370423ULL);
}

TEST(Campaign, DistributionsHaveTheirMomentsAndTruncation) {
  constexpr int n = 20000;
  v1::Sweep sw = monte_carlo(n);
  auto* a = add(sw, "target.speed", v1::SweepParameter::NORMAL);  // N(0.1, 0.01^2) truncated at 2 sigma
  a->set_mean(0.1);
  a->set_sigma(0.01);
  a->set_truncation(2.0);
  auto* b = add(sw, "capture.kd", v1::SweepParameter::NORMAL);  // N(5, 0.5^2)
  b->set_mean(5.0);
  b->set_sigma(0.5);
  add_uniform(sw, "capture.kp", 6.0, 9.0);
  auto* d = add(sw, "initial_state.base_velocity.omega", v1::SweepParameter::CHOICE);
  for (double v : {-0.01, 0.0, 0.01}) d->add_values(v);
  for (double w : {1.0, 0.0, 3.0}) d->add_weights(w);
  ASSERT_TRUE(prepare(sw).empty()) << dump(prepare(sw));
  ASSERT_EQ(io::sweep_size(sw), n);
  double s[4] = {}, s2[4] = {};
  long beyond2 = 0, choice[3] = {};
  for (long k = 0; k < n; ++k) {
    const auto v = io::sweep_point(sw, k);
    ASSERT_EQ(v.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      s[i] += v[i];
      s2[i] += v[i] * v[i];
    }
    ASSERT_LE(std::fabs(v[0] - 0.1), 2.0 * 0.01) << "truncation, sample " << k;
    beyond2 += std::fabs(v[1] - 5.0) > 2.0 * 0.5;
    ASSERT_GE(v[2], 6.0);
    ASSERT_LT(v[2], 9.0);
    ASSERT_TRUE(v[3] == -0.01 || v[3] == 0.0 || v[3] == 0.01);
    ++choice[v[3] == -0.01 ? 0 : v[3] == 0.0 ? 1 : 2];
  }
  const auto mean = [&](int i) { return s[i] / n; };
  const auto var = [&](int i) { return s2[i] / n - mean(i) * mean(i); };
  // Truncated normal at +-2 sigma: variance sigma^2 (1 - 2 a phi(a) / (2 Phi(a) - 1)), a = 2.
  const double phi2 = std::exp(-2.0) / std::sqrt(2.0 * M_PI), mass = std::erf(2.0 / std::sqrt(2.0));
  const double tvar = 1e-4 * (1.0 - 2.0 * 2.0 * phi2 / mass);  // 0.7737 sigma^2
  EXPECT_NEAR(mean(0), 0.1, 4.0 * std::sqrt(tvar / n));
  EXPECT_NEAR(var(0) / tvar, 1.0, 0.04);  // relative SE of a variance ~ sqrt(2/n) ~ 1%
  EXPECT_NEAR(mean(1), 5.0, 4.0 * 0.5 / std::sqrt(n));
  EXPECT_NEAR(var(1) / 0.25, 1.0, 0.05);
  const double p2 = 1.0 - std::erf(2.0 / std::sqrt(2.0));  // 4.55%
  EXPECT_NEAR(static_cast<double>(beyond2) / n, p2, 4.0 * std::sqrt(p2 * (1 - p2) / n));
  EXPECT_NEAR(mean(2), 7.5, 4.0 * std::sqrt(0.75 / n));
  EXPECT_NEAR(var(2), 0.75, 0.03);
  EXPECT_EQ(choice[1], 0);  // weight 0: never drawn
  EXPECT_NEAR(static_cast<double>(choice[2]) / n, 0.75, 4.0 * std::sqrt(0.75 * 0.25 / n));
}

TEST(Campaign, DrawsDependOnlyOnSeedIndexAndParameter) {
  v1::Sweep sw = monte_carlo(100);
  auto* a = add(sw, "target.speed", v1::SweepParameter::NORMAL);
  a->set_mean(0.1);
  a->set_sigma(0.005);
  a->set_truncation(3.0);
  ASSERT_TRUE(prepare(sw).empty());
  const auto p42 = io::sweep_point(sw, 42);
  for (long k = 0; k < 100; ++k) io::sweep_point(sw, k);
  EXPECT_EQ(io::sweep_point(sw, 42), p42);
  EXPECT_NE(io::sweep_point(sw, 43), p42);
  // A parameter added after it does not change its draws (each has its own stream).
  v1::Sweep more = sw;
  add_uniform(more, "capture.kp", 6, 9);
  ASSERT_TRUE(prepare(more).empty());
  EXPECT_EQ(io::sweep_point(more, 42)[0], p42[0]);
  v1::Sweep other = sw;
  other.set_seed(sw.seed() + 1);
  EXPECT_NE(io::sweep_point(other, 42), p42);
  // Two solvers on the same draws; the scenario names them.
  sw.add_solvers()->set_kind(v1::Solver::LSE);
  sw.add_solvers()->set_kind(v1::Solver::LS);
  ASSERT_TRUE(prepare(sw).empty()) << dump(prepare(sw));
  v1::Scenario lse, ls;
  std::string err;
  ASSERT_TRUE(io::point_scenario(sw, 42, 0, lse, err)) << err;
  ASSERT_TRUE(io::point_scenario(sw, 42, 1, ls, err)) << err;
  EXPECT_EQ(lse.target().speed(), p42[0]);
  EXPECT_EQ(ls.target().speed(), p42[0]);
  EXPECT_EQ(lse.solver().kind(), v1::Solver::LSE);
  EXPECT_EQ(ls.solver().kind(), v1::Solver::LS);
  EXPECT_EQ(ls.name(), sw.base().name() + "#42/LS");
  EXPECT_EQ(io::sweep_solver_count(sw), 2);
  EXPECT_EQ(io::sweep_csv_header(sw).rfind("index,solver,target.speed,outcome", 0), 0u);
  EXPECT_EQ(io::sweep_csv_row(sw, 42, 1, p42, v1::RunSummary()).rfind("42,LS,", 0), 0u);
  EXPECT_FALSE(io::point_scenario(sw, 42, 2, ls, err));
}

TEST(Campaign, EachSampleHasItsOwnSensingSeedSharedBySolvers) {
  v1::Sweep sw = monte_carlo(10);
  auto* sensing = sw.mutable_base()->mutable_sensing();
  sensing->set_rate(20);
  sensing->set_position_noise(0.001);
  sensing->set_seed(5);
  auto* a = add_uniform(sw, "capture.kp", 6, 9);
  sw.add_solvers()->set_kind(v1::Solver::LSE);
  sw.add_solvers()->set_kind(v1::Solver::LS);
  v1::Scenario s3a, s3b, s4;
  std::string err;
  ASSERT_TRUE(io::point_scenario(sw, 3, 0, s3a, err)) << err;
  ASSERT_TRUE(io::point_scenario(sw, 3, 1, s3b, err)) << err;
  ASSERT_TRUE(io::point_scenario(sw, 4, 0, s4, err)) << err;
  EXPECT_EQ(s3a.sensing().seed(), io::derive_seed(io::derive_seed(20261217, 3), 0));
  EXPECT_EQ(s3a.sensing().seed(), s3b.sensing().seed());
  EXPECT_NE(s3a.sensing().seed(), s4.sensing().seed());
  // A parameter on sensing.seed wins (integer field: CHOICE of whole numbers).
  auto* seed = add(sw, "sensing.seed", v1::SweepParameter::CHOICE);
  seed->add_values(7);
  ASSERT_TRUE(io::point_scenario(sw, 3, 0, s3a, err)) << err;
  EXPECT_EQ(s3a.sensing().seed(), 7u);
  // No sensing section: none is added.
  v1::Sweep plain = monte_carlo(10);
  *plain.add_parameters() = *a;
  ASSERT_TRUE(io::point_scenario(plain, 3, 0, s3a, err)) << err;
  EXPECT_FALSE(s3a.has_sensing());
}

/// The Wilson bounds by bisection on the score test |p_hat - p| <= z sqrt(p (1 - p) / n),
/// independent of the closed form.
std::pair<double, double> score_bounds(long x, long n, double z) {
  const double ph = static_cast<double>(x) / n;
  const auto inside = [&](double p) { return std::fabs(ph - p) <= z * std::sqrt(p * (1 - p) / n); };
  const auto edge = [&](double out, double in) {
    for (int i = 0; i < 200; ++i) {
      const double m = 0.5 * (out + in);
      (inside(m) ? in : out) = m;
    }
    return in;
  };
  return {ph == 0 ? 0.0 : edge(0.0, ph), ph == 1 ? 1.0 : edge(1.0, ph)};
}

TEST(Campaign, WilsonIntervalAgreesWithTheScoreTest) {
  const double z = 1.959963984540054;
  for (auto [x, n] : {std::pair<long, long>{7, 20}, {37, 50}, {1, 200}, {199, 200}, {0, 10}, {200, 200}, {100, 200}}) {
    const auto r = io::wilson_interval(x, n);
    const auto [lo, hi] = score_bounds(x, n, z);
    EXPECT_NEAR(r.lower(), lo, 1e-12) << x << "/" << n;
    EXPECT_NEAR(r.upper(), hi, 1e-12) << x << "/" << n;
    EXPECT_DOUBLE_EQ(r.rate(), static_cast<double>(x) / n);
    EXPECT_EQ(r.successes(), x);
    EXPECT_EQ(r.trials(), n);
  }
  // 0 of n: the upper bound is z^2 / (n + z^2) by hand.
  EXPECT_NEAR(io::wilson_interval(0, 10).upper(), z * z / (10 + z * z), 1e-15);
  EXPECT_EQ(io::wilson_interval(0, 0).upper(), 0.0);
}

TEST(Campaign, PercentilesAreHyndmanFanType7) {
  // 1..10: h = 9 p; p5 = 1 + 0.45, p50 = 5.5, p95 = 9 + 0.55 (numpy.percentile's defaults).
  std::vector<double> v;
  for (int i = 10; i >= 1; --i) v.push_back(i);  // unsorted on purpose
  const auto p = io::percentiles(v);
  EXPECT_EQ(p.count(), 10);
  EXPECT_DOUBLE_EQ(p.p5(), 1.45);
  EXPECT_DOUBLE_EQ(p.p50(), 5.5);
  EXPECT_DOUBLE_EQ(p.p95(), 9.55);
  EXPECT_EQ(p.max(), 10.0);
  EXPECT_DOUBLE_EQ(p.mean(), 5.5);
  const auto one = io::percentiles({3.0});
  EXPECT_EQ(one.p5(), 3.0);
  EXPECT_EQ(one.p95(), 3.0);
  EXPECT_EQ(io::percentiles({}).count(), 0);
  EXPECT_DOUBLE_EQ(io::percentile_sorted({0.0, 10.0}, 0.3), 3.0);
}

v1::RunSummary run(bool captured, bool held, double lost, double torque, double ddq) {
  v1::RunSummary s;
  s.set_outcome("COMPLETED");
  s.set_captured(captured);
  s.set_held(held);
  s.set_capture_lost_time(lost);
  s.set_capture_time(captured ? 2.0 + torque : 0.0);
  s.set_max_abs_reaction_torque(torque);
  s.set_base_attitude_drift(torque / 10);
  s.add_max_abs_ddq(ddq / 2);
  s.add_max_abs_ddq(ddq);
  return s;
}

// attitude_control's figures: the at-rest rate with its Wilson interval over the runs that had the wheels and
// made a grasp, the time to rest over those at rest; runs without the section leave them out (and the table's rows).
TEST(Campaign, StatisticsCountTheStacksBroughtToRest) {
  v1::Sweep sw = monte_carlo(5);
  std::vector<io::PointResult> results;
  for (long k = 0; k < 5; ++k) {
    v1::RunSummary s = run(true, true, 0, 1.0, 1.0);
    s.set_contact_energy_lost(0.1);
    if (k < 4) {  // with the wheels
      s.set_peak_wheel_momentum(1.0 + k);
      s.set_peak_attitude_error(0.01 * k);
      if (k < 3) s.set_time_to_rest(10.0 * (k + 1));
    }
    results.push_back({k, 0, s});
  }
  const v1::SweepStatistics st = io::sweep_statistics(sw, results);
  const auto& w = st.solvers(0);
  EXPECT_EQ(w.at_rest().successes(), 3);
  EXPECT_EQ(w.at_rest().trials(), 4);
  EXPECT_EQ(w.at_rest().lower(), io::wilson_interval(3, 4).lower());
  EXPECT_EQ(w.time_to_rest().count(), 3);
  EXPECT_EQ(w.time_to_rest().p50(), 20.0);
  EXPECT_EQ(w.peak_wheel_momentum().max(), 4.0);
  EXPECT_NE(io::statistics_table(st).find("at rest [95% Wilson]"), std::string::npos);
  results.resize(1);
  results[0].summary.clear_peak_wheel_momentum();
  results[0].summary.clear_time_to_rest();
  const v1::SweepStatistics none = io::sweep_statistics(sw, results);
  EXPECT_EQ(none.solvers(0).at_rest().trials(), 0);
  EXPECT_EQ(io::statistics_table(none).find("at rest"), std::string::npos);
}

TEST(Campaign, StatisticsCountEveryRunOnceWhateverTheOrder) {
  v1::Sweep sw = monte_carlo(12);
  add_uniform(sw, "capture.kp", 6, 9);
  sw.add_solvers()->set_kind(v1::Solver::LSE);
  sw.add_solvers()->set_kind(v1::Solver::LS);
  std::vector<io::PointResult> results;
  for (long k = 0; k < 10; ++k) {  // LSE: 0..9 (10, 11 missing)
    v1::RunSummary s = run(k < 7, k < 5, k == 5 ? 3.0 : 0.0, 0.1 * (k + 1), 1.0 + k);
    if (k == 8 || k == 9) {
      s.set_outcome("FAILED");
      s.set_failure("reaction singular at t=" + std::to_string(1.25 * k) + " s (sigma 1e-9)");
    }
    results.push_back({k, 0, s});
  }
  for (long k = 0; k < 12; ++k) results.push_back({k, 1, run(true, true, 0, 5.0 + k, 2.0)});
  const v1::SweepStatistics st = io::sweep_statistics(sw, results);
  ASSERT_EQ(st.solvers_size(), 2);
  EXPECT_EQ(st.percentile_estimator(), "hyndman-fan-7");
  const auto& lse = st.solvers(0);
  EXPECT_EQ(lse.solver(), "LSE");
  EXPECT_EQ(lse.runs(), 10);
  EXPECT_EQ(lse.missing(), 2);
  EXPECT_EQ(lse.completed(), 8);
  EXPECT_EQ(lse.capture().successes(), 7);  // 0..6
  EXPECT_EQ(lse.capture().trials(), 10);
  EXPECT_EQ(lse.held().successes(), 5);
  EXPECT_EQ(lse.max_abs_reaction_torque().count(), 8);
  EXPECT_DOUBLE_EQ(lse.max_abs_reaction_torque().max(), 0.8);
  EXPECT_DOUBLE_EQ(lse.max_abs_reaction_torque().p50(), 0.45);  // 0.1..0.8: (0.4 + 0.5) / 2
  EXPECT_DOUBLE_EQ(lse.max_abs_ddq().max(), 8.0);               // max over joints
  EXPECT_EQ(lse.capture_time().count(), 7);
  EXPECT_EQ(lse.estimation_position_error_at_capture().count(), 0);  // no sensing
  std::map<std::string, long> reasons;
  for (const auto& f : lse.failures()) reasons[f.reason()] = f.count();
  EXPECT_EQ(reasons["failed: reaction singular at t=# s (sigma #)"], 2);
  EXPECT_EQ(reasons["not_captured"], 1);     // k = 7
  EXPECT_EQ(reasons["capture_lost"], 1);     // k = 5
  EXPECT_EQ(reasons["hold_incomplete"], 1);  // k = 6
  EXPECT_EQ(lse.failures(0).reason(), "failed: reaction singular at t=# s (sigma #)");  // count descending
  EXPECT_EQ(st.solvers(1).capture().successes(), 12);
  EXPECT_EQ(st.solvers(1).failures_size(), 0);
  // Any order, and a duplicate, give the same bytes.
  std::vector<io::PointResult> shuffled = results;
  std::mt19937 g(3);
  std::shuffle(shuffled.begin(), shuffled.end(), g);
  std::sort(shuffled.begin(), shuffled.end(), [](const auto& x, const auto& y) {
    return std::tie(x.solver, x.index) < std::tie(y.solver, y.index);
  });
  std::shuffle(shuffled.begin(), shuffled.end(), g);
  shuffled.push_back(shuffled.front());
  std::string a_bytes, b_bytes;
  ASSERT_TRUE(st.SerializeToString(&a_bytes));
  ASSERT_TRUE(io::sweep_statistics(sw, shuffled).SerializeToString(&b_bytes));
  EXPECT_EQ(a_bytes, b_bytes);
  const std::string table = io::statistics_table(st);
  EXPECT_NE(table.find("LSE"), std::string::npos);
  EXPECT_NE(table.find("0.700 ["), std::string::npos);
}

TEST(Campaign, BadDistributionsAreNamedWithTheirRule) {
  v1::Sweep sw = monte_carlo(0);
  add(sw, "target.speed", v1::SweepParameter::DISTRIBUTION_UNSPECIFIED);
  auto* n = add(sw, "capture.kp", v1::SweepParameter::NORMAL);
  n->set_sigma(-1);
  n->set_truncation(0.01);
  add_uniform(sw, "capture.kd", 3, 3);
  auto* c = add(sw, "initial_state.base_velocity.omega", v1::SweepParameter::CHOICE);
  c->add_values(0);
  c->add_values(1);
  c->add_weights(1);
  auto* seed = add(sw, "sensing.seed", v1::SweepParameter::NORMAL);
  seed->set_sigma(1);
  add(sw, "target.heading", v1::SweepParameter::CHOICE);
  auto* mixed = add(sw, "capture.hold", v1::SweepParameter::NORMAL);
  mixed->set_sigma(0.1);
  mixed->set_min(0);
  sw.add_solvers();  // no kind
  auto* ls = sw.add_solvers();
  ls->set_kind(v1::Solver::LS);
  ls->mutable_attitude_recovery();  // LS takes no attitude recovery
  const auto e = prepare(sw);
  EXPECT_TRUE(has_error(e, "samples", "> 0")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[0].distribution", "required with MONTE_CARLO")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[1].sigma", "sigma > 0")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[1].truncation", "[0.1, 100]")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[2]", "min < max")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[3].weights", "one finite weight >= 0 per value")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[4].distribution", "integer field")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[5].values", "at least one value")) << dump(e);
  EXPECT_TRUE(has_error(e, "parameters[6]", "NORMAL takes mean, sigma and truncation only")) << dump(e);
  EXPECT_TRUE(has_error(e, "solvers[0].kind", "required")) << dump(e);
  bool ls_named = false;
  for (const auto& x : e) ls_named |= x.field.rfind("solvers[1]", 0) == 0;
  EXPECT_TRUE(ls_named) << dump(e);
  // A distribution outside MONTE_CARLO, and RANDOM on an integer field.
  v1::Sweep grid;
  *grid.mutable_base() = paper_base();
  grid.set_design(v1::Sweep::RANDOM);
  grid.set_samples(4);
  auto* g = grid.add_parameters();
  g->set_field("target.speed");
  g->set_min(0.05);
  g->set_max(0.1);
  g->set_distribution(v1::SweepParameter::NORMAL);
  auto* gs = grid.add_parameters();
  gs->set_field("sensing.seed");
  gs->set_min(0);
  gs->set_max(10);
  const auto ge = prepare(grid);
  EXPECT_TRUE(has_error(ge, "parameters[0].distribution", "MONTE_CARLO only")) << dump(ge);
  EXPECT_TRUE(has_error(ge, "parameters[1].field", "integer field")) << dump(ge);
  // set_field refuses a fractional integer.
  v1::Scenario sc = paper_base();
  std::string err;
  EXPECT_FALSE(io::set_field(sc, "sensing.seed", 1.5, err));
  EXPECT_NE(err.find("whole number"), std::string::npos) << err;
  EXPECT_TRUE(io::set_field(sc, "sensing.seed", 42, err)) << err;
  EXPECT_EQ(sc.sensing().seed(), 42u);
}

TEST(Campaign, TheShippedCampaignIsWhatTheReadmeSays) {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/campaigns";
  std::string text, err;
  ASSERT_TRUE(io::read_file(dir + "/paper_45deg_free_shape_uncertain.json", text, err)) << err;
  v1::Sweep sw;
  io::FieldError fe;
  ASSERT_TRUE(io::parse_json_strict(text, sw, fe)) << fe.to_string();
  ASSERT_TRUE(io::prepare_sweep(sw, dir).empty()) << dump(io::prepare_sweep(sw, dir));
  EXPECT_EQ(sw.design(), v1::Sweep::MONTE_CARLO);
  EXPECT_EQ(io::sweep_size(sw), 200);
  ASSERT_EQ(sw.solvers_size(), 2);
  EXPECT_EQ(io::sweep_solver_label(sw, 0), "LSE");
  EXPECT_EQ(io::sweep_solver_label(sw, 1), "LS");
  const v1::Scenario& b = sw.base();
  EXPECT_EQ(b.sensing().rate(), 20.0);
  EXPECT_EQ(b.sensing().position_noise(), 0.001);
  EXPECT_EQ(b.sensing().latency(), 0.05);
  EXPECT_EQ(b.capture().position_tolerance(), 0.005);
  EXPECT_EQ(b.capture().velocity_tolerance(), 0.005);
  EXPECT_EQ(b.actuators().joints_size(), 3);
  // Mass and inertia of every body: N(0, 5%) truncated at 3 sigma.
  ASSERT_EQ(b.plant().bodies_size(), 1 + b.robot().links_size());
  ASSERT_EQ(sw.parameters_size(), 2 * b.plant().bodies_size());
  for (const auto& p : sw.parameters()) {
    EXPECT_EQ(p.distribution(), v1::SweepParameter::NORMAL) << p.field();
    EXPECT_EQ(p.mean(), 0.0);
    EXPECT_EQ(p.sigma(), 0.05);
    EXPECT_EQ(p.truncation(), 3.0);
  }
}

// The grasp's figures (RunSummary contact_* / grasp_* / base_*_contact) enter the statistics as norms, over
// the COMPLETED runs whose grasp was made (contact_energy_lost present); the impulses over RIGID runs only.
// Expected values: the type-7 percentiles by hand on the sorted norms.
TEST(Campaign, StatisticsOfTheGraspFigures) {
  v1::Sweep sw = monte_carlo(5);
  add_uniform(sw, "capture.kp", 6, 9);
  std::vector<io::PointResult> results;
  const auto vec = [](v1::Vec3* v, double x, double y, double z) {
    v->set_x(x);
    v->set_y(y);
    v->set_z(z);
  };
  for (long k = 0; k < 5; ++k) {
    v1::RunSummary s = run(true, true, 0.0, 1.0, 1.0);
    if (k < 4) {  // grasps made in points 0..3 (norms 5 (k + 1) from the 3-4-5 triangle); point 4 made none
      const double a = k + 1.0;
      vec(s.mutable_contact_relative_velocity(), 3e-4 * a, 4e-4 * a, 0);
      vec(s.mutable_contact_relative_angular_velocity(), 0, 3e-3 * a, 4e-3 * a);
      if (k != 3) vec(s.mutable_grasp_linear_impulse(), 0.03 * a, 0, 0.04 * a);  // point 3: COMPLIANT (no impulse)
      if (k != 3) vec(s.mutable_grasp_angular_impulse(), 0.3 * a, 0.4 * a, 0);
      s.set_contact_energy_lost(1e-5 * a);
      vec(s.mutable_base_angular_velocity_before_contact(), 0, 0, -0.1 * a);
      vec(s.mutable_base_angular_velocity_after_contact(), 0, 0, 0.2 * a);
    }
    results.push_back({k, 0, s});
  }
  const v1::SweepStatistics st = io::sweep_statistics(sw, results);
  ASSERT_EQ(st.solvers_size(), 1);
  const auto& g = st.solvers(0);
  // four grasps: sorted norms x_j = c (j + 1); type 7: p95 at h = 3 * 0.95 = 2.85 -> c (3 + 0.85)
  EXPECT_EQ(g.contact_relative_velocity().count(), 4);
  EXPECT_NEAR(g.contact_relative_velocity().p95(), 5e-4 * 3.85, 1e-15);
  EXPECT_NEAR(g.contact_relative_angular_velocity().p50(), 5e-3 * 2.5, 1e-15);
  EXPECT_NEAR(g.contact_energy_lost().max(), 4e-5, 1e-18);
  EXPECT_NEAR(g.base_angular_velocity_before_contact().mean(), 0.1 * 2.5, 1e-15);
  EXPECT_NEAR(g.base_angular_velocity_after_contact().p5(), 0.2 * (1 + 0.15), 1e-15);
  // three RIGID impulses: h = 2 * 0.95 = 1.9 -> c (2 + 0.9)
  EXPECT_EQ(g.grasp_linear_impulse().count(), 3);
  EXPECT_NEAR(g.grasp_linear_impulse().p95(), 0.05 * 2.9, 1e-15);
  EXPECT_NEAR(g.grasp_angular_impulse().max(), 0.5 * 3, 1e-15);
  EXPECT_NE(io::statistics_table(st).find("base |w| after contact [rad/s]"), std::string::npos);
  // A campaign without grasps prints none of those rows.
  results.pop_back();
  for (auto& r : results) r.summary.clear_contact_energy_lost();
  EXPECT_EQ(io::statistics_table(io::sweep_statistics(sw, results)).find("contact"), std::string::npos);
}

// The campaigns over the target's tumbling rate after the COMPLIANT dual-arm grasp (docs/capture.md "Bringing
// the stack to rest"), one per post-capture method: 4 rates x 36 directions, the wheels on. Not run here.
TEST(Campaign, TheRestCampaignsAreWhatTheDocsSay) {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/campaigns";
  for (const char* m : {"hold", "reactionless", "distributed"}) {
    std::string text, err;
    ASSERT_TRUE(io::read_file(dir + "/dual_arm_rest_" + m + "_lse.json", text, err)) << err;
    v1::Sweep sw;
    io::FieldError fe;
    ASSERT_TRUE(io::parse_json_strict(text, sw, fe)) << fe.to_string();
    ASSERT_TRUE(io::prepare_sweep(sw, dir).empty()) << dump(io::prepare_sweep(sw, dir));
    EXPECT_EQ(sw.design(), v1::Sweep::GRID);
    EXPECT_EQ(io::sweep_size(sw), 4 * 36) << m;
    EXPECT_TRUE(sw.base().has_attitude_control()) << m;
    EXPECT_EQ(v1::PostCapture::Method_Name(sw.base().post_capture().method()), std::string(m) == "hold" ? "HOLD"
              : std::string(m) == "reactionless" ? "REACTIONLESS" : "DISTRIBUTED");
  }
}

// The sensed RIGID grasp campaign (docs/capture.md "The grasp"): a GRID of 3 noise levels x 50 sensing seeds,
// LSE and LS, on the shipped sensed RIGID paper case. The campaign itself is not run here (test_grasp runs a few
// of its seeds).
TEST(Campaign, TheSensedGraspCampaignIsWhatTheDocsSay) {
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/campaigns";
  std::string text, err;
  ASSERT_TRUE(io::read_file(dir + "/paper_45deg_sensed_rigid_grasp.json", text, err)) << err;
  v1::Sweep sw;
  io::FieldError fe;
  ASSERT_TRUE(io::parse_json_strict(text, sw, fe)) << fe.to_string();
  ASSERT_TRUE(io::prepare_sweep(sw, dir).empty()) << dump(io::prepare_sweep(sw, dir));
  EXPECT_EQ(sw.design(), v1::Sweep::GRID);
  EXPECT_EQ(io::sweep_size(sw), 150);
  ASSERT_EQ(sw.solvers_size(), 2);
  EXPECT_EQ(io::sweep_solver_label(sw, 0), "LSE");
  EXPECT_EQ(io::sweep_solver_label(sw, 1), "LS");
  ASSERT_EQ(sw.parameters_size(), 2);
  EXPECT_EQ(sw.parameters(0).field(), "sensing.position_noise");
  EXPECT_EQ(sw.parameters(0).values_size(), 3);
  EXPECT_EQ(sw.parameters(1).field(), "sensing.seed");
  EXPECT_EQ(sw.parameters(1).values_size(), 50);
  const v1::Scenario& b = sw.base();
  EXPECT_EQ(b.capture().grasp_model(), v1::Capture::RIGID);
  EXPECT_TRUE(b.target().has_inertial());
  EXPECT_TRUE(b.has_sensing());
}

}  // namespace
}  // namespace capture
