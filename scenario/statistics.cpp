#include "scenario/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "scenario/sweep.h"

#include <google/protobuf/util/json_util.h>

namespace capture::io {

v1::RateInterval wilson_interval(long successes, long trials, double z) {
  v1::RateInterval r;
  r.set_successes(successes);
  r.set_trials(trials);
  if (trials <= 0) return r;
  const double n = static_cast<double>(trials), p = successes / n, z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n));
  r.set_rate(p);
  r.set_lower(std::max(0.0, centre - half));
  r.set_upper(std::min(1.0, centre + half));
  return r;
}

double percentile_sorted(const std::vector<double>& x, double p) {
  if (x.empty()) return 0.0;
  const double h = (static_cast<double>(x.size()) - 1.0) * p;
  const auto j = static_cast<std::size_t>(std::floor(h));
  if (j + 1 >= x.size()) return x.back();
  return x[j] + (h - static_cast<double>(j)) * (x[j + 1] - x[j]);
}

v1::Percentiles percentiles(std::vector<double> v) {
  v1::Percentiles out;
  out.set_count(static_cast<std::int64_t>(v.size()));
  if (v.empty()) return out;
  std::sort(v.begin(), v.end());
  out.set_p5(percentile_sorted(v, 0.05));
  out.set_p50(percentile_sorted(v, 0.50));
  out.set_p95(percentile_sorted(v, 0.95));
  out.set_max(v.back());
  double sum = 0;  // in sorted order: the same bits whatever order the runs came in
  for (double x : v) sum += x;
  out.set_mean(sum / static_cast<double>(v.size()));
  return out;
}

std::string normalise_numbers(const std::string& text) {
  // Each number ([-+]?(digits[.digits]|.digits)([eE][-+]?digits)?) becomes '#'.
  // A hand-written scan: std::regex recurses per character and a long text
  // would overflow the stack.
  const auto digit = [&](std::size_t k) { return k < text.size() && text[k] >= '0' && text[k] <= '9'; };
  const auto sign = [&](std::size_t k) { return k < text.size() && (text[k] == '-' || text[k] == '+'); };
  std::string out;
  out.reserve(text.size());
  std::size_t i = 0;
  while (i < text.size()) {
    std::size_t j = i;
    if (sign(j)) ++j;
    if (digit(j)) {
      while (digit(j)) ++j;
      if (j < text.size() && text[j] == '.') ++j;
      while (digit(j)) ++j;
    } else if (j < text.size() && text[j] == '.' && digit(j + 1)) {
      ++j;
      while (digit(j)) ++j;
    } else {
      out += text[i++];
      continue;
    }
    if (j < text.size() && (text[j] == 'e' || text[j] == 'E')) {
      std::size_t k = j + 1;
      if (sign(k)) ++k;
      if (digit(k)) {
        while (digit(k)) ++k;
        j = k;
      }
    }
    out += '#';
    i = j;
  }
  return out;
}

std::string failure_reason(const v1::RunSummary& s) {
  const auto normalised = normalise_numbers;
  if (s.outcome() == "FAILED") return "failed: " + normalised(s.failure());
  if (s.outcome() == "INVALID") return "invalid: " + normalised(s.failure());
  if (s.outcome() == "IO_ERROR") return "io_error";
  if (s.outcome() != "COMPLETED") return "outcome: " + s.outcome();
  if (!s.captured()) return "not_captured";
  if (s.held()) return "";
  if (s.capture_lost_time() > 0) return "capture_lost";
  return "hold_incomplete";
}

v1::SweepStatistics sweep_statistics(const v1::Sweep& sweep, const std::vector<PointResult>& results) {
  v1::SweepStatistics st;
  st.set_percentile_estimator("hyndman-fan-7");
  st.set_confidence(0.95);
  const long points = sweep_size(sweep);
  st.set_points(points);
  const int nsolvers = sweep_solver_count(sweep);
  // (solver, index) -> the first result given: any order, duplicates once.
  std::map<std::pair<int, long>, const v1::RunSummary*> by_point;
  for (const auto& r : results)
    if (r.solver >= 0 && r.solver < nsolvers && r.index >= 0 && r.index < points)
      by_point.emplace(std::make_pair(r.solver, r.index), &r.summary);
  for (int j = 0; j < nsolvers; ++j) {
    auto* out = st.add_solvers();
    out->set_solver(sweep_solver_label(sweep, j));
    long runs = 0, completed = 0, captured = 0, held = 0;
    std::vector<double> reaction, drift, ddq, saturated, tcap, est_pos, est_vel;
    std::vector<double> rel_v, rel_w, imp_lin, imp_ang, e_lost, w_before, w_after;  // the grasp's, norms
    std::vector<double> t_rest, att_err, h_peak;  // attitude_control's
    long wheel_runs = 0, at_rest = 0;
    std::map<std::string, long> reasons;
    for (auto it = by_point.lower_bound({j, 0}); it != by_point.end() && it->first.first == j; ++it) {
      const v1::RunSummary& s = *it->second;
      ++runs;
      if (const std::string why = failure_reason(s); !why.empty()) ++reasons[why];
      if (s.outcome() != "COMPLETED") continue;
      ++completed;
      reaction.push_back(s.max_abs_reaction_torque());
      drift.push_back(s.base_attitude_drift());
      double peak = 0;
      for (double d : s.max_abs_ddq()) peak = std::max(peak, d);
      ddq.push_back(peak);
      saturated.push_back(s.time_saturated());
      if (s.has_contact_energy_lost()) {  // a grasp was made
        const auto norm = [](const v1::Vec3& v) { return std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z()); };
        rel_v.push_back(norm(s.contact_relative_velocity()));
        rel_w.push_back(norm(s.contact_relative_angular_velocity()));
        if (s.has_grasp_linear_impulse()) imp_lin.push_back(norm(s.grasp_linear_impulse()));
        if (s.has_grasp_angular_impulse()) imp_ang.push_back(norm(s.grasp_angular_impulse()));
        e_lost.push_back(s.contact_energy_lost());
        w_before.push_back(norm(s.base_angular_velocity_before_contact()));
        w_after.push_back(norm(s.base_angular_velocity_after_contact()));
      }
      if (s.has_peak_wheel_momentum()) {  // attitude_control, a grasp made
        ++wheel_runs;
        if (s.has_time_to_rest()) {
          ++at_rest;
          t_rest.push_back(s.time_to_rest());
        }
        att_err.push_back(s.peak_attitude_error());
        h_peak.push_back(s.peak_wheel_momentum());
      }
      if (!s.captured()) continue;
      ++captured;
      held += s.held();
      tcap.push_back(s.capture_time());
      if (s.measurements() > 0) {
        est_pos.push_back(s.estimation_position_error_at_capture());
        est_vel.push_back(s.estimation_velocity_error_at_capture());
      }
    }
    out->set_runs(runs);
    out->set_missing(points - runs);
    out->set_completed(completed);
    *out->mutable_capture() = wilson_interval(captured, runs);
    *out->mutable_held() = wilson_interval(held, runs);
    *out->mutable_max_abs_reaction_torque() = percentiles(std::move(reaction));
    *out->mutable_base_attitude_drift() = percentiles(std::move(drift));
    *out->mutable_max_abs_ddq() = percentiles(std::move(ddq));
    *out->mutable_time_saturated() = percentiles(std::move(saturated));
    *out->mutable_capture_time() = percentiles(std::move(tcap));
    *out->mutable_estimation_position_error_at_capture() = percentiles(std::move(est_pos));
    *out->mutable_estimation_velocity_error_at_capture() = percentiles(std::move(est_vel));
    *out->mutable_contact_relative_velocity() = percentiles(std::move(rel_v));
    *out->mutable_contact_relative_angular_velocity() = percentiles(std::move(rel_w));
    *out->mutable_grasp_linear_impulse() = percentiles(std::move(imp_lin));
    *out->mutable_grasp_angular_impulse() = percentiles(std::move(imp_ang));
    *out->mutable_contact_energy_lost() = percentiles(std::move(e_lost));
    *out->mutable_base_angular_velocity_before_contact() = percentiles(std::move(w_before));
    *out->mutable_base_angular_velocity_after_contact() = percentiles(std::move(w_after));
    if (wheel_runs > 0) {
      *out->mutable_at_rest() = wilson_interval(at_rest, wheel_runs);
      *out->mutable_time_to_rest() = percentiles(std::move(t_rest));
      *out->mutable_peak_attitude_error() = percentiles(std::move(att_err));
      *out->mutable_peak_wheel_momentum() = percentiles(std::move(h_peak));
    }
    std::vector<std::pair<std::string, long>> sorted(reasons.begin(), reasons.end());
    std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    for (const auto& [why, n] : sorted) {
      auto* f = out->add_failures();
      f->set_reason(why);
      f->set_count(n);
    }
  }
  return st;
}

std::string statistics_json(const v1::SweepStatistics& st) {
  google::protobuf::util::JsonPrintOptions opt;
  opt.add_whitespace = true;
  opt.always_print_primitive_fields = true;
  opt.preserve_proto_field_names = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(st, &out, opt);
  return out;
}

namespace {

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[96];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

}  // namespace

std::string statistics_table(const v1::SweepStatistics& st) {
  const int n = st.solvers_size();
  std::vector<std::vector<std::string>> rows;  // label, then one cell per solver
  const auto row = [&](const std::string& label, auto cell) {
    std::vector<std::string> r{label};
    for (const auto& s : st.solvers()) r.push_back(cell(s));
    rows.push_back(std::move(r));
  };
  const auto rate = [](const v1::RateInterval& r) {
    return fmt("%.3f [%.3f, %.3f]", r.rate(), r.lower(), r.upper()) + " (" + std::to_string(r.successes()) + "/" +
           std::to_string(r.trials()) + ")";
  };
  const auto pct = [](const v1::Percentiles& p) {
    if (p.count() == 0) return std::string("-");
    return fmt("%.3g / %.3g / %.3g", p.p5(), p.p50(), p.p95()) + fmt(" / %.3g", p.max()) + " (n=" +
           std::to_string(p.count()) + ")";
  };
  row("solver", [](const v1::SolverStatistics& s) { return s.solver(); });
  row("runs (missing)", [](const v1::SolverStatistics& s) {
    return std::to_string(s.runs()) + " (" + std::to_string(s.missing()) + ")";
  });
  row("capture rate [95% Wilson]", [&](const v1::SolverStatistics& s) { return rate(s.capture()); });
  row("held rate [95% Wilson]", [&](const v1::SolverStatistics& s) { return rate(s.held()); });
  rows.push_back({"percentiles p5 / p50 / p95 / max"});
  rows.back().resize(n + 1);
  row("  max|T| [N m]", [&](const v1::SolverStatistics& s) { return pct(s.max_abs_reaction_torque()); });
  row("  attitude drift [rad]", [&](const v1::SolverStatistics& s) { return pct(s.base_attitude_drift()); });
  row("  capture time [s]", [&](const v1::SolverStatistics& s) { return pct(s.capture_time()); });
  row("  max|ddq| [rad/s^2]", [&](const v1::SolverStatistics& s) { return pct(s.max_abs_ddq()); });
  row("  time saturated [s]", [&](const v1::SolverStatistics& s) { return pct(s.time_saturated()); });
  row("  est. error at capture [m]",
      [&](const v1::SolverStatistics& s) { return pct(s.estimation_position_error_at_capture()); });
  // The grasp's rows only when some run made one (the other campaigns print as before).
  bool grasps = false;
  for (const auto& s : st.solvers()) grasps = grasps || s.contact_energy_lost().count() > 0;
  if (grasps) {
    row("  contact |v_rel| [m/s]", [&](const v1::SolverStatistics& s) { return pct(s.contact_relative_velocity()); });
    row("  contact |w_rel| [rad/s]",
        [&](const v1::SolverStatistics& s) { return pct(s.contact_relative_angular_velocity()); });
    row("  |linear impulse| [N s]", [&](const v1::SolverStatistics& s) { return pct(s.grasp_linear_impulse()); });
    row("  |angular impulse| [N m s]", [&](const v1::SolverStatistics& s) { return pct(s.grasp_angular_impulse()); });
    row("  contact energy lost [J]", [&](const v1::SolverStatistics& s) { return pct(s.contact_energy_lost()); });
    row("  base |w| before contact [rad/s]",
        [&](const v1::SolverStatistics& s) { return pct(s.base_angular_velocity_before_contact()); });
    row("  base |w| after contact [rad/s]",
        [&](const v1::SolverStatistics& s) { return pct(s.base_angular_velocity_after_contact()); });
  }
  // The wheels' rows only when some run had attitude_control.
  bool wheels = false;
  for (const auto& s : st.solvers()) wheels = wheels || s.at_rest().trials() > 0;
  if (wheels) {
    row("  at rest [95% Wilson]", [&](const v1::SolverStatistics& s) { return rate(s.at_rest()); });
    row("  time to rest [s]", [&](const v1::SolverStatistics& s) { return pct(s.time_to_rest()); });
    row("  peak attitude error [rad]", [&](const v1::SolverStatistics& s) { return pct(s.peak_attitude_error()); });
    row("  peak wheel momentum [N m s]", [&](const v1::SolverStatistics& s) { return pct(s.peak_wheel_momentum()); });
  }
  std::set<std::string> reasons;
  for (const auto& s : st.solvers())
    for (const auto& f : s.failures()) reasons.insert(f.reason());
  for (const auto& why : reasons)
    row("  " + why, [&](const v1::SolverStatistics& s) {
      for (const auto& f : s.failures())
        if (f.reason() == why) return std::to_string(f.count());
      return std::string("0");
    });
  if (!reasons.empty()) rows.insert(rows.end() - static_cast<long>(reasons.size()), {"failure reasons"});
  for (auto& r : rows) r.resize(n + 1);
  std::vector<std::size_t> width(n + 1, 0);
  for (const auto& r : rows)
    for (int c = 0; c <= n; ++c) width[c] = std::max(width[c], r[c].size());
  std::string out;
  for (const auto& r : rows) {
    std::string line;
    for (int c = 0; c <= n; ++c) {
      line += r[c];
      if (c < n) line += std::string(width[c] - r[c].size() + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  out += "(percentiles: " + st.percentile_estimator() + ", interpolated order statistics)\n";
  return out;
}

}  // namespace capture::io
