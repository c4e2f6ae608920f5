#include "scenario/sweep.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <regex>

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

bool set_field(v1::Scenario& sc, const std::string& path, double value, std::string& error) {
  static const std::regex part(R"(([a-z_][a-z0-9_]*)(\[([0-9]+)\])?)");
  pb::Message* msg = &sc;
  std::size_t pos = 0;
  while (pos <= path.size()) {
    const std::size_t dot = path.find('.', pos);
    const std::string seg = path.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    std::smatch m;
    if (!std::regex_match(seg, m, part)) {
      error = path + ": '" + seg + "' is not a field name";
      return false;
    }
    const pb::Descriptor* d = msg->GetDescriptor();
    const pb::FieldDescriptor* f = d->FindFieldByName(m[1].str());
    if (!f) {
      error = path + ": " + d->full_name() + " has no field '" + m[1].str() + "'";
      return false;
    }
    const pb::Reflection* r = msg->GetReflection();
    const bool last = dot == std::string::npos;
    const bool indexed = m[2].matched;
    if (f->is_repeated() != indexed) {
      error = path + ": '" + m[1].str() + (indexed ? "' is not a list" : "' is a list: give an index, e.g. [0]");
      return false;
    }
    // A member of a oneof that holds another member (robot.base.mass on a URDF
    // robot): setting it would switch the oneof and drop what the base holds.
    if (const pb::OneofDescriptor* o = f->containing_oneof()) {
      const pb::FieldDescriptor* held = r->GetOneofFieldDescriptor(*msg, o);
      if (held != nullptr && held != f) {
        error = path + ": '" + m[1].str() + "' is not set in the base scenario, whose '" + o->name() + "' is '" +
                held->name() + "' (a sweep changes values, not the kind of robot)";
        return false;
      }
    }
    const int idx = indexed ? std::stoi(m[3].str()) : 0;
    if (indexed && idx >= r->FieldSize(*msg, f)) {
      error = path + ": index " + std::to_string(idx) + " is out of range (" + std::to_string(r->FieldSize(*msg, f)) +
              " elements in the base scenario)";
      return false;
    }
    if (!last) {
      if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        error = path + ": '" + m[1].str() + "' is a number, not a message";
        return false;
      }
      msg = indexed ? r->MutableRepeatedMessage(msg, f, idx) : r->MutableMessage(msg, f);
      pos = dot + 1;
      continue;
    }
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_DOUBLE:
        indexed ? r->SetRepeatedDouble(msg, f, idx, value) : r->SetDouble(msg, f, value);
        return true;
      case pb::FieldDescriptor::CPPTYPE_FLOAT:
        indexed ? r->SetRepeatedFloat(msg, f, idx, static_cast<float>(value)) : r->SetFloat(msg, f, static_cast<float>(value));
        return true;
      default:
        error = path + ": only numeric (double) fields can be swept";
        return false;
    }
  }
  error = path + ": empty path";
  return false;
}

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
  if (sweep.design() == v1::Sweep::DESIGN_UNSPECIFIED) e.push_back({"design", "is required: GRID or RANDOM"});
  if (sweep.parameters_size() == 0) e.push_back({"parameters", "must list at least one parameter"});
  double points = sweep.design() == v1::Sweep::RANDOM ? sweep.samples() : 1.0;
  if (sweep.design() == v1::Sweep::RANDOM && sweep.samples() <= 0) e.push_back({"samples", "must be > 0 for RANDOM"});
  for (int i = 0; i < sweep.parameters_size(); ++i) {
    const auto& p = sweep.parameters(i);
    const std::string path = "parameters[" + std::to_string(i) + "]";
    v1::Scenario probe = sweep.base();
    std::string err;
    if (!set_field(probe, p.field(), 0.0, err)) e.push_back({path + ".field", err});
    const bool range = p.has_min() && p.has_max();
    if (range && !(std::isfinite(p.min()) && std::isfinite(p.max()) && p.min() <= p.max()))
      e.push_back({path, "min and max must be finite with min <= max"});
    if (sweep.design() == v1::Sweep::RANDOM && !range) e.push_back({path, "RANDOM needs min and max"});
    if (sweep.design() == v1::Sweep::GRID) {
      if (p.values_size() == 0 && !(range && p.count() >= 1))
        e.push_back({path, "GRID needs values, or min, max and count >= 1"});
      if (p.values_size() > 0 && (range || p.count() != 0)) e.push_back({path, "give values or min/max/count, not both"});
      for (double v : p.values())
        if (!std::isfinite(v)) e.push_back({path + ".values", "must be finite"});
      points *= std::max<std::size_t>(1, grid_values(p).size());
    }
  }
  if (points > kMaxSweepPoints)
    e.push_back({sweep.design() == v1::Sweep::RANDOM ? "samples" : "parameters",
                 "the sweep has " + std::to_string(static_cast<long long>(points)) + " points; the limit is " +
                     std::to_string(kMaxSweepPoints)});
  return e;
}

long sweep_size(const v1::Sweep& sweep) {
  if (sweep.design() == v1::Sweep::RANDOM) return sweep.samples();
  long n = 1;
  for (const auto& p : sweep.parameters()) n *= static_cast<long>(grid_values(p).size());
  return n;
}

std::vector<double> sweep_point(const v1::Sweep& sweep, long k) {
  std::vector<double> v(sweep.parameters_size());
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
  out = sweep.base();
  const auto v = sweep_point(sweep, k);
  for (int i = 0; i < sweep.parameters_size(); ++i)
    if (!set_field(out, sweep.parameters(i).field(), v[i], error)) return false;
  out.set_name(sweep.base().name() + "#" + std::to_string(k));
  return true;
}

std::string sweep_csv_header(const v1::Sweep& sweep) {
  std::string h = "index";
  for (const auto& p : sweep.parameters()) h += "," + p.field();
  h += ",outcome,captured,capture_time,max_abs_reaction_torque,max_abs_ddq,base_attitude_drift,failure";
  h += ",held,final_base_rate";  // issue 13: new columns at the end (readers select by name)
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
