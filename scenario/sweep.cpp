#include "scenario/sweep.h"

#include "core/uncertainty/rng.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <tuple>

namespace capture::io {
namespace {
namespace pb = google::protobuf;

std::vector<double> grid_values(const v1::SweepParameter& p) {
  if (p.values_size() > 0) return {p.values().begin(), p.values().end()};
  std::vector<double> v;
  const int n = p.count();
  for (int i = 0; i < n; ++i) v.push_back(n == 1 ? p.min() : p.min() + (p.max() - p.min()) * i / (n - 1));
  return v;
}

}  // namespace

namespace {

/// Where a path leads: the message holding the leaf, the leaf, its index.
struct Leaf {
  pb::Message* msg = nullptr;
  const pb::FieldDescriptor* field = nullptr;
  int idx = 0;
  bool indexed = false;
};

/// One segment of a field path, `name` or `name[index]`, parsed by hand (no
/// regex: std::regex recurses once per character and a long input overflows
/// the stack). The index is at most 9 digits, so it always fits an int.
struct Segment {
  std::string name;
  bool indexed = false;
  int idx = 0;
};

bool parse_segment(const std::string& seg, Segment& out) {
  const auto lower = [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; };
  const auto digit = [](char c) { return c >= '0' && c <= '9'; };
  std::size_t i = 0;
  if (seg.empty() || !lower(seg[0])) return false;
  while (i < seg.size() && (lower(seg[i]) || digit(seg[i]))) ++i;
  out.name = seg.substr(0, i);
  out.indexed = false;
  out.idx = 0;
  if (i == seg.size()) return true;
  if (seg[i] != '[' || seg.back() != ']') return false;
  const std::size_t first = i + 1, last = seg.size() - 1;  // digits in [first, last)
  if (last <= first || last - first > 9) return false;
  int v = 0;
  for (std::size_t k = first; k < last; ++k) {
    if (!digit(seg[k])) return false;
    v = v * 10 + (seg[k] - '0');
  }
  out.indexed = true;
  out.idx = v;
  return true;
}

bool resolve(v1::Scenario& sc, const std::string& path, Leaf& leaf, std::string& error) {
  if (path.size() > kMaxFieldPath) {
    error = "the field path has " + std::to_string(path.size()) + " characters: at most " +
            std::to_string(kMaxFieldPath) + " are allowed";
    return false;
  }
  pb::Message* msg = &sc;
  std::size_t pos = 0;
  while (pos <= path.size()) {
    const std::size_t dot = path.find('.', pos);
    const std::string seg = path.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    Segment m;
    if (!parse_segment(seg, m)) {
      error = path + ": '" + seg + "' is not a field name (name or name[index], lower case, index at most 9 digits)";
      return false;
    }
    const pb::Descriptor* d = msg->GetDescriptor();
    const pb::FieldDescriptor* f = d->FindFieldByName(m.name);
    if (!f) {
      error = path + ": " + d->full_name() + " has no field '" + m.name + "'";
      return false;
    }
    const pb::Reflection* r = msg->GetReflection();
    const bool last = dot == std::string::npos;
    const bool indexed = m.indexed;
    if (f->is_repeated() != indexed) {
      error = path + ": '" + m.name + (indexed ? "' is not a list" : "' is a list: give an index, e.g. [0]");
      return false;
    }
    // A member of a oneof that holds another member (robot.base.mass on a URDF
    // robot): setting it would switch the oneof and drop what the base holds.
    if (const pb::OneofDescriptor* o = f->containing_oneof()) {
      const pb::FieldDescriptor* held = r->GetOneofFieldDescriptor(*msg, o);
      if (held != nullptr && held != f) {
        error = path + ": '" + m.name + "' is not set in the base scenario, whose '" + o->name() + "' is '" +
                held->name() + "' (a sweep changes values, not the kind of robot)";
        return false;
      }
    }
    const int idx = m.idx;
    if (indexed && idx >= r->FieldSize(*msg, f)) {
      error = path + ": index " + std::to_string(idx) + " is out of range (" + std::to_string(r->FieldSize(*msg, f)) +
              " elements in the base scenario)";
      return false;
    }
    if (!last) {
      if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        error = path + ": '" + m.name + "' is a number, not a message";
        return false;
      }
      msg = indexed ? r->MutableRepeatedMessage(msg, f, idx) : r->MutableMessage(msg, f);
      pos = dot + 1;
      continue;
    }
    leaf = {msg, f, idx, indexed};
    return true;
  }
  error = path + ": empty path";
  return false;
}

bool is_integer_field(const pb::FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return true;
    default:
      return false;
  }
}

/// An integral double within [lo, hi] (both exactly representable, |x| <= 2^53 is integral-exact).
bool integral_in(double v, double lo, double hi) { return std::isfinite(v) && v == std::floor(v) && v >= lo && v <= hi; }

}  // namespace

bool set_field(v1::Scenario& sc, const std::string& path, double value, std::string& error) {
  Leaf l;
  if (!resolve(sc, path, l, error)) return false;
  const pb::Reflection* r = l.msg->GetReflection();
  const auto* f = l.field;
  const auto integral = [&](double lo, double hi) {
    if (integral_in(value, lo, hi)) return true;
    error = path + ": an integer field: the value must be a whole number in [" + std::to_string(static_cast<long long>(lo)) +
            ", " + std::to_string(static_cast<unsigned long long>(hi)) + "]";
    return false;
  };
  constexpr double k2p53 = 9007199254740992.0;  // integers beyond 2^53 are not all doubles
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      l.indexed ? r->SetRepeatedDouble(l.msg, f, l.idx, value) : r->SetDouble(l.msg, f, value);
      return true;
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      l.indexed ? r->SetRepeatedFloat(l.msg, f, l.idx, static_cast<float>(value))
                : r->SetFloat(l.msg, f, static_cast<float>(value));
      return true;
    case pb::FieldDescriptor::CPPTYPE_INT32:
      if (!integral(-2147483648.0, 2147483647.0)) return false;
      l.indexed ? r->SetRepeatedInt32(l.msg, f, l.idx, static_cast<std::int32_t>(value))
                : r->SetInt32(l.msg, f, static_cast<std::int32_t>(value));
      return true;
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      if (!integral(0.0, 4294967295.0)) return false;
      l.indexed ? r->SetRepeatedUInt32(l.msg, f, l.idx, static_cast<std::uint32_t>(value))
                : r->SetUInt32(l.msg, f, static_cast<std::uint32_t>(value));
      return true;
    case pb::FieldDescriptor::CPPTYPE_INT64:
      if (!integral(-k2p53, k2p53)) return false;
      l.indexed ? r->SetRepeatedInt64(l.msg, f, l.idx, static_cast<std::int64_t>(value))
                : r->SetInt64(l.msg, f, static_cast<std::int64_t>(value));
      return true;
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      if (!integral(0.0, k2p53)) return false;
      l.indexed ? r->SetRepeatedUInt64(l.msg, f, l.idx, static_cast<std::uint64_t>(value))
                : r->SetUInt64(l.msg, f, static_cast<std::uint64_t>(value));
      return true;
    default:
      error = path + ": only numeric fields can be swept";
      return false;
  }
}

namespace {

constexpr int kMaxSolvers = 8;

/// The distribution fields of parameter i: required and well formed with
/// MONTE_CARLO, absent otherwise.
void check_distribution(const v1::Sweep& sweep, int i, std::vector<FieldError>& e) {
  const auto& p = sweep.parameters(i);
  const std::string path = "parameters[" + std::to_string(i) + "]";
  const bool mc = sweep.design() == v1::Sweep::MONTE_CARLO;
  const bool normal_fields = p.mean() != 0 || p.sigma() != 0 || p.has_truncation();
  v1::Scenario probe = sweep.base();
  Leaf leaf;
  std::string err;
  const bool integer = resolve(probe, p.field(), leaf, err) && is_integer_field(leaf.field);
  if (!mc) {
    if (p.distribution() != v1::SweepParameter::DISTRIBUTION_UNSPECIFIED)
      e.push_back({path + ".distribution", "is for design MONTE_CARLO only"});
    if (normal_fields || p.weights_size() > 0)
      e.push_back({path, "mean, sigma, truncation and weights are for design MONTE_CARLO only"});
    if (integer && sweep.design() == v1::Sweep::RANDOM)
      e.push_back({path + ".field", p.field() + " is an integer field: RANDOM draws reals (use GRID values or a MONTE_CARLO CHOICE)"});
    if (integer)
      for (double v : p.values())
        if (v != std::floor(v)) e.push_back({path + ".values", p.field() + " is an integer field: the values must be whole numbers"});
    // GRID min/max/count over an integer field: every grid value must be whole too (count bounded first).
    if (integer && p.values_size() == 0 && p.count() >= 1 && p.count() <= kMaxSweepPoints && p.has_min() && p.has_max())
      for (double v : grid_values(p))
        if (v != std::floor(v)) {
          e.push_back({path + ".count", p.field() + " is an integer field: min, max and count give " + std::to_string(v) +
                                            ", not a whole number"});
          break;
        }
    return;
  }
  const bool range = p.has_min() || p.has_max();
  switch (p.distribution()) {
    case v1::SweepParameter::NORMAL:
      if (!std::isfinite(p.mean())) e.push_back({path + ".mean", "must be finite"});
      if (!(std::isfinite(p.sigma()) && p.sigma() > 0)) e.push_back({path + ".sigma", "NORMAL needs a finite sigma > 0"});
      if (p.has_truncation() && !(p.truncation() >= 0.1 && p.truncation() <= 100))
        e.push_back({path + ".truncation", "must be within [0.1, 100] sigmas"});
      if (range || p.values_size() > 0 || p.weights_size() > 0 || p.count() != 0)
        e.push_back({path, "NORMAL takes mean, sigma and truncation only (not min, max, values, weights, count)"});
      break;
    case v1::SweepParameter::UNIFORM:
      if (!(p.has_min() && p.has_max() && std::isfinite(p.min()) && std::isfinite(p.max()) && p.min() < p.max()))
        e.push_back({path, "UNIFORM needs finite min and max with min < max"});
      if (normal_fields || p.values_size() > 0 || p.weights_size() > 0 || p.count() != 0)
        e.push_back({path, "UNIFORM takes min and max only (not mean, sigma, truncation, values, weights, count)"});
      break;
    case v1::SweepParameter::CHOICE: {
      if (p.values_size() == 0) e.push_back({path + ".values", "CHOICE needs at least one value"});
      for (double v : p.values()) {
        if (!std::isfinite(v)) e.push_back({path + ".values", "must be finite"});
        else if (integer && v != std::floor(v))
          e.push_back({path + ".values", p.field() + " is an integer field: the values must be whole numbers"});
      }
      if (p.weights_size() > 0) {
        double sum = 0;
        bool ok = p.weights_size() == p.values_size();
        for (double w : p.weights()) {
          ok = ok && std::isfinite(w) && w >= 0;
          sum += w;
        }
        if (!ok || !(sum > 0) || !std::isfinite(sum))
          e.push_back({path + ".weights", "one finite weight >= 0 per value, with a finite sum > 0 (or none: equal weights)"});
      }
      if (normal_fields || range || p.count() != 0)
        e.push_back({path, "CHOICE takes values and weights only (not mean, sigma, truncation, min, max, count)"});
      break;
    }
    default:
      e.push_back({path + ".distribution", "is required with MONTE_CARLO: NORMAL, UNIFORM or CHOICE"});
  }
  if (integer && p.distribution() != v1::SweepParameter::CHOICE &&
      p.distribution() != v1::SweepParameter::DISTRIBUTION_UNSPECIFIED)
    e.push_back({path + ".distribution", p.field() + " is an integer field: only CHOICE draws whole numbers"});
}

/// Each entry of Sweep.solvers must make a valid scenario of the base.
void check_solvers(const v1::Sweep& sweep, std::vector<FieldError>& e) {
  if (sweep.solvers_size() > kMaxSolvers)
    e.push_back({"solvers", "at most " + std::to_string(kMaxSolvers) + " solvers are compared"});
  const auto base_errors = validate(sweep.base());
  for (int j = 0; j < sweep.solvers_size() && j < kMaxSolvers; ++j) {
    const std::string path = "solvers[" + std::to_string(j) + "]";
    if (sweep.solvers(j).kind() == v1::Solver::KIND_UNSPECIFIED) {
      e.push_back({path + ".kind", "is required"});
      continue;
    }
    v1::Scenario probe = sweep.base();
    *probe.mutable_solver() = sweep.solvers(j);
    for (const auto& ve : validate(probe)) {
      if (ve.field.rfind("solver", 0) == 0 && (ve.field.size() == 6 || ve.field[6] == '.' || ve.field[6] == '['))
        e.push_back({path + ve.field.substr(6), ve.rule});
      else if (std::none_of(base_errors.begin(), base_errors.end(),
                            [&](const FieldError& b) { return b.field == ve.field && b.rule == ve.rule; }))
        e.push_back({path, "with this solver, base." + ve.field + ": " + ve.rule});
    }
  }
}

}  // namespace

std::vector<FieldError> prepare_sweep(v1::Sweep& sweep, const std::string& sweep_dir, const std::string& robots_library) {
  std::vector<FieldError> e;
  std::string base_dir = sweep_dir;  // robot.urdf_file: relative to the file that holds it
  if (!sweep.base_file().empty()) {
    base_dir = (std::filesystem::path(sweep_dir) / sweep.base_file()).parent_path().string();
    if (sweep.has_base()) e.push_back({"base_file", "give either base or base_file, not both"});
    std::string text, err;
    const auto path = (std::filesystem::path(sweep_dir) / sweep.base_file()).string();
    FieldError fe;
    if (!read_file(path, text, err)) e.push_back({"base_file", err});
    else if (!parse_scenario_json(text, *sweep.mutable_base(), fe)) e.push_back({"base_file", path + ": " + fe.to_string()});
    if (e.empty()) sweep.clear_base_file();  // inlined: the recorded sweep stands alone
  } else if (!sweep.has_base()) {
    e.push_back({"base", "is required (or base_file)"});
  }
  if (FieldError fe; e.empty() && !resolve_urdf_file(*sweep.mutable_base(), base_dir, robots_library, fe))
    e.push_back({"base." + fe.field, fe.rule});
  for (const auto& ve : validate(sweep.base())) e.push_back({"base." + ve.field, ve.rule});
  check_wire(sweep, e, "", v1::Sweep::descriptor()->FindFieldByName("base"));  // design: a known value
  if (sweep.has_map() && sweep.design() == v1::Sweep::DESIGN_UNSPECIFIED)
    e.push_back({"map", "a map campaign is expanded by the server (capturectl sweep submit) or run by capture-sim map "
                        "with the same options; capture-sim sweep runs GRID, RANDOM and MONTE_CARLO sweeps"});
  if (sweep.design() == v1::Sweep::DESIGN_UNSPECIFIED) e.push_back({"design", "is required: GRID, RANDOM or MONTE_CARLO"});
  if (sweep.parameters_size() == 0) e.push_back({"parameters", "must list at least one parameter"});
  const bool sampled = sweep.design() == v1::Sweep::RANDOM || sweep.design() == v1::Sweep::MONTE_CARLO;
  double points = sampled ? sweep.samples() : 1.0;
  if (sweep.design() == v1::Sweep::RANDOM && sweep.samples() <= 0) e.push_back({"samples", "must be > 0 for RANDOM"});
  if (sweep.design() == v1::Sweep::MONTE_CARLO && sweep.samples() <= 0)
    e.push_back({"samples", "must be > 0 for MONTE_CARLO"});
  check_solvers(sweep, e);
  // A field swept twice: the later parameter would silently override the earlier one at every point. Compared by
  // what the paths resolve to in one copy of the base (the leaf's message, field and index), not by their text.
  v1::Scenario swept = sweep.base();
  std::map<std::tuple<const void*, const void*, int>, int> first_sweeper;
  for (int i = 0; i < sweep.parameters_size(); ++i) {
    const auto& p = sweep.parameters(i);
    const std::string path = "parameters[" + std::to_string(i) + "]";
    v1::Scenario probe = sweep.base();
    std::string err;
    if (!set_field(probe, p.field(), 0.0, err)) e.push_back({path + ".field", err});
    if (Leaf leaf; err.empty() && resolve(swept, p.field(), leaf, err)) {
      const auto [at, fresh] = first_sweeper.try_emplace({leaf.msg, leaf.field, leaf.indexed ? leaf.idx : -1}, i);
      if (!fresh)
        e.push_back({path + ".field", "'" + p.field() + "' is already swept by parameters[" + std::to_string(at->second) +
                                          "] (each field once: give all its values in one parameter)"});
    }
    const bool range = p.has_min() && p.has_max();
    if (range && !(std::isfinite(p.min()) && std::isfinite(p.max()) && p.min() <= p.max()))
      e.push_back({path, "min and max must be finite with min <= max"});
    if (sweep.design() == v1::Sweep::RANDOM && !range) e.push_back({path, "RANDOM needs min and max"});
    check_distribution(sweep, i, e);
    if (sweep.design() == v1::Sweep::GRID) {
      if (p.values_size() == 0 && !(range && p.count() >= 1))
        e.push_back({path, "GRID needs values, or min, max and count >= 1"});
      if (p.values_size() > 0 && (range || p.count() != 0)) e.push_back({path, "give values or min/max/count, not both"});
      for (double v : p.values())
        if (!std::isfinite(v)) e.push_back({path + ".values", "must be finite"});
      // The count itself, not grid_values(p).size(): a count of 2^31 - 1 would build a 16 GB vector first.
      points *= std::max(1.0, static_cast<double>(p.values_size() > 0 ? p.values_size() : p.count()));
    }
  }
  points *= sweep_solver_count(sweep);
  if (points > kMaxSweepPoints)
    e.push_back({sampled ? "samples" : "parameters",
                 "the sweep has " + std::to_string(static_cast<long long>(points)) + " runs (points x solvers); the limit is " +
                     std::to_string(kMaxSweepPoints)});
  return e;
}

namespace {

/// One draw of a MONTE_CARLO parameter from the stream seeded by `seed`.
double draw(const v1::SweepParameter& p, std::uint64_t seed) {
  Rng st(seed);
  switch (p.distribution()) {
    case v1::SweepParameter::NORMAL: {
      double z = st.normal();
      if (p.has_truncation())
        while (std::fabs(z) > p.truncation()) z = st.normal();  // rejection: the truncated normal
      return p.mean() + p.sigma() * z;
    }
    case v1::SweepParameter::UNIFORM:
      return p.min() + (p.max() - p.min()) * st.uniform();
    case v1::SweepParameter::CHOICE: {
      if (p.weights_size() == 0)
        return p.values(static_cast<int>(std::min<double>(p.values_size() - 1, std::floor(st.uniform() * p.values_size()))));
      double total = 0;
      for (double w : p.weights()) total += w;
      const double r = st.uniform() * total;
      double cum = 0;
      int last = 0;
      for (int i = 0; i < p.values_size(); ++i) {
        if (p.weights(i) <= 0) continue;
        last = i;
        cum += p.weights(i);
        if (r < cum) return p.values(i);
      }
      return p.values(last);  // r within round-off of the total
    }
    default:
      return 0.0;  // prepare_sweep refuses it
  }
}

}  // namespace

std::uint64_t sweep_sensing_seed(const v1::Sweep& sweep, long k) {
  return derive_seed(derive_seed(sweep.seed(), static_cast<std::uint64_t>(k)), 0);
}

int sweep_solver_count(const v1::Sweep& sweep) { return std::max(1, sweep.solvers_size()); }

std::string sweep_solver_label(const v1::Sweep& sweep, int j) {
  if (sweep.solvers_size() == 0) return v1::Solver::Kind_Name(sweep.base().solver().kind());
  const auto kind = sweep.solvers(j).kind();
  int same = 0;
  for (int i = 0; i <= j; ++i) same += sweep.solvers(i).kind() == kind;
  const std::string name = v1::Solver::Kind_Name(kind);
  return same == 1 ? name : name + "_" + std::to_string(same);
}

long sweep_size(const v1::Sweep& sweep) {
  if (sweep.design() == v1::Sweep::RANDOM || sweep.design() == v1::Sweep::MONTE_CARLO) return sweep.samples();
  long n = 1;
  for (const auto& p : sweep.parameters()) n *= static_cast<long>(grid_values(p).size());
  return n;
}

std::vector<double> sweep_point(const v1::Sweep& sweep, long k) {
  std::vector<double> v(sweep.parameters_size());
  if (sweep.design() == v1::Sweep::MONTE_CARLO) {
    // Parameter i of point k from its own stream: derive_seed(derive_seed(seed, k), i + 1).
    const std::uint64_t point_seed = derive_seed(sweep.seed(), static_cast<std::uint64_t>(k));
    for (int i = 0; i < sweep.parameters_size(); ++i)
      v[i] = draw(sweep.parameters(i), derive_seed(point_seed, static_cast<std::uint64_t>(i) + 1));
    return v;
  }
  if (sweep.design() == v1::Sweep::RANDOM) {
    // Each point from (seed, k) alone: re-running point k needs nothing else.
    std::seed_seq seq{static_cast<std::uint32_t>(sweep.seed()), static_cast<std::uint32_t>(sweep.seed() >> 32),
                      static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(static_cast<unsigned long>(k) >> 32)};
    std::mt19937_64 rng(seq);
    for (int i = 0; i < sweep.parameters_size(); ++i) {
      const auto& p = sweep.parameters(i);
      const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1), portable
      v[i] = p.min() + (p.max() - p.min()) * u;
    }
    return v;
  }
  for (int i = sweep.parameters_size() - 1; i >= 0; --i) {  // mixed radix, last fastest
    const auto vals = grid_values(sweep.parameters(i));
    const long n = static_cast<long>(vals.size());
    v[i] = vals[k % n];
    k /= n;
  }
  return v;
}

bool point_scenario(const v1::Sweep& sweep, long k, v1::Scenario& out, std::string& error) {
  return point_scenario(sweep, k, 0, out, error);
}

bool point_scenario(const v1::Sweep& sweep, long k, int solver, v1::Scenario& out, std::string& error) {
  out = sweep.base();
  if (sweep.solvers_size() > 0) {
    if (solver < 0 || solver >= sweep.solvers_size()) {
      error = "solver " + std::to_string(solver) + " is out of range (" + std::to_string(sweep.solvers_size()) + " solvers)";
      return false;
    }
    *out.mutable_solver() = sweep.solvers(solver);
  }
  bool seed_swept = false;
  for (const auto& p : sweep.parameters()) seed_swept |= p.field() == "sensing.seed";
  if (out.has_sensing() && !seed_swept) out.mutable_sensing()->set_seed(sweep_sensing_seed(sweep, k));
  const auto v = sweep_point(sweep, k);
  for (int i = 0; i < sweep.parameters_size(); ++i)
    if (!set_field(out, sweep.parameters(i).field(), v[i], error)) return false;
  out.set_name(sweep.base().name() + "#" + std::to_string(k) +
               (sweep.solvers_size() > 0 ? "/" + sweep_solver_label(sweep, solver) : ""));
  return true;
}

std::string sweep_csv_header(const v1::Sweep& sweep) {
  std::string h = sweep.solvers_size() > 0 ? "index,solver" : "index";
  for (const auto& p : sweep.parameters()) h += "," + p.field();
  h += ",outcome,captured,capture_time,max_abs_reaction_torque,max_abs_ddq,base_attitude_drift,failure";
  h += ",held,final_base_rate";  // new columns at the end (readers select by name)
  return h;
}

std::string sweep_csv_row(long k, const std::vector<double>& values, const v1::RunSummary& s) {
  std::string r = std::to_string(k);
  for (double v : values) {
    r += ',';
    append_double(r, v);
  }
  double ddq = 0;
  for (double d : s.max_abs_ddq()) ddq = std::max(ddq, d);
  r += "," + s.outcome() + "," + (s.captured() ? "true" : "false") + ",";
  append_double(r, s.capture_time());
  r += ',';
  append_double(r, s.max_abs_reaction_torque());
  r += ',';
  append_double(r, ddq);
  r += ',';
  append_double(r, s.base_attitude_drift());
  std::string failure = s.failure();
  std::replace(failure.begin(), failure.end(), '"', '\'');
  r += ",\"" + failure + "\"";
  r += s.held() ? ",true," : ",false,";
  append_double(r, s.final_base_rate());
  return r;
}

}  // namespace capture::io

namespace capture::io {

std::string sweep_csv_row(const v1::Sweep& sweep, long k, int solver, const std::vector<double>& values,
                          const v1::RunSummary& s) {
  std::string r = sweep_csv_row(k, values, s);
  if (sweep.solvers_size() == 0) return r;
  return r.insert(r.find(','), "," + sweep_solver_label(sweep, solver));
}

bool valid_point_scenario(const v1::Sweep& sweep, long k, int solver, v1::Scenario& out, v1::RunSummary& invalid) {
  std::string err;
  if (!point_scenario(sweep, k, solver, out, err)) {
    invalid.set_outcome("INVALID");
    invalid.set_failure(err);
    return false;
  }
  const auto errors = validate(out);
  if (errors.empty()) return true;
  invalid.set_outcome("INVALID");
  std::string m;
  for (const auto& e : errors) m += (m.empty() ? "" : "; ") + e.to_string();
  invalid.set_failure(m);
  return false;
}

}  // namespace capture::io
