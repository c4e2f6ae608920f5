// capture._core.simulate / validate: scenarios through the same code path as `capture-sim run`
// (client/capture_sim.cpp): the same loading, validation, simulators and CSV writer, into memory.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <atomic>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>

#include "common.h"
#include "scenario/statistics.h"
#include "scenario/sweep.h"

namespace capture::py {

namespace fs = std::filesystem;

ScenarioSource scenario_source(const pyb::handle& source) {
  ScenarioSource src;
  if (pyb::isinstance<pyb::dict>(source)) {
    src.text = pyb::module_::import("json").attr("dumps")(source).cast<std::string>();
    return src;
  }
  std::string s;
  if (pyb::isinstance<pyb::str>(source)) {
    s = source.cast<std::string>();
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && s[first] == '{') {
      src.text = std::move(s);
      return src;
    }
  } else if (pyb::hasattr(source, "__fspath__")) {
    s = pyb::module_::import("os").attr("fspath")(source).cast<std::string>();
  } else {
    throw pyb::type_error("scenario: expected a dict, JSON text or a path");
  }
  src.path = s;
  std::string err;
  if (!io::read_file(s, src.text, err)) {
    PyErr_SetString(PyExc_OSError, err.c_str());
    throw pyb::error_already_set();
  }
  return src;
}

namespace {

ScenarioInvalid invalid(const std::vector<io::FieldError>& errors, const std::string& prefix) {
  ScenarioInvalid e;
  e.violations = errors;
  for (const auto& v : errors) {
    if (!e.message.empty()) e.message += '\n';
    e.message += prefix + io::escape_control(v.to_string());
  }
  return e;
}

/// Unreadable JSON: capture-sim's message ("FILE: invalid scenario JSON: field: rule", which it prints
/// after "capture-sim: " for a scenario), one violation.
ScenarioInvalid invalid_json(const ScenarioSource& src, const char* what, const io::FieldError& fe) {
  ScenarioInvalid e = invalid({fe}, "");
  e.message = (src.path.empty() ? "" : src.path + ": ") + "invalid " + what + " JSON: " + io::escape_control(fe.to_string());
  return e;
}

}  // namespace

v1::Scenario load_scenario(const ScenarioSource& src, const std::string& robots, bool name_from_path) {
  v1::Scenario msg;
  io::FieldError fe;
  if (!io::parse_scenario_json(src.text, msg, fe)) throw invalid_json(src, "scenario", fe);
  const std::string prefix = src.path.empty() ? "" : src.path + ": ";
  const std::string dir = src.path.empty() ? "." : fs::path(src.path).parent_path().string();
  if (!io::resolve_urdf_file(msg, dir, io::robots_dir(robots), fe)) throw invalid({fe}, prefix);
  if (const auto errors = io::validate(msg); !errors.empty()) throw invalid(errors, prefix);
  if (name_from_path && msg.name().empty()) msg.set_name(src.path);
  return msg;
}

namespace {

/// The CLI's sinks with a check for Ctrl-C every few thousand steps (the GIL is released meanwhile).
template <class Base>
class InterruptibleSink : public Base {
 public:
  using Base::Base;
  bool on_step(double t) override {
    if (!Base::on_step(t)) return false;
    if (++steps_ % 4096 == 0) {
      pyb::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) {
        interrupted = true;
        return false;
      }
    }
    return true;
  }
  bool interrupted = false;

 private:
  long steps_ = 0;
};

struct RunOutput {
  std::string csv;
  v1::RunSummary summary;
  bool interrupted = false;
};

/// The run of capture-sim's run_to_dir, the CSV into memory (open_memstream: the same bytes).
RunOutput run(const v1::Scenario& msg, double rtf) {
  RunOutput out;
  char* buf = nullptr;
  std::size_t size = 0;
  std::FILE* f = open_memstream(&buf, &size);
  if (!f) throw std::runtime_error("simulate: cannot open a memory stream");
  try {
    if (io::is_spatial(msg)) {
      spatial::SpatialScenario sc = io::to_spatial(msg);
      if (rtf >= 0) sc.sim.realtime_factor = rtf;
      spatial::SpatialSimulator sim(std::move(sc));
      InterruptibleSink<io::SpatialCsvSink> sink(f, sim.scenario());
      sink.set_realtime_factor(sim.scenario().sim.realtime_factor);
      const spatial::SpatialSummary& s = sim.run(sink);
      out.interrupted = sink.interrupted;
      out.summary = io::to_proto(s, sim.scenario());
    } else {
      Scenario sc = io::to_core(msg);
      if (rtf >= 0) sc.sim.realtime_factor = rtf;
      Simulator sim(sc);
      InterruptibleSink<io::CsvSink> sink(f, sc.model.n());
      sink.set_realtime_factor(sc.sim.realtime_factor);
      const Summary& s = sim.run(sink);
      out.interrupted = sink.interrupted;
      out.summary = io::to_proto(s, sc);
    }
  } catch (...) {
    std::fclose(f);
    std::free(buf);
    throw;
  }
  const bool ok = std::fclose(f) == 0;
  if (buf) out.csv.assign(buf, size);
  std::free(buf);
  if (!ok) throw std::runtime_error("simulate: error writing the trajectory into memory");
  return out;
}

/// trajectory.csv text -> {column: float64 array}, in the header's order (every value round-trips exactly).
pyb::dict parse_csv(const std::string& csv) {
  const std::size_t eol = csv.find('\n');
  if (eol == std::string::npos) throw std::runtime_error("simulate: empty trajectory");
  std::vector<std::string> names;
  for (std::size_t a = 0; a <= eol;) {
    std::size_t b = csv.find(',', a);
    if (b == std::string::npos || b > eol) b = eol;
    names.push_back(csv.substr(a, b - a));
    a = b + 1;
  }
  const std::size_t cols = names.size();
  std::vector<double> values;
  values.reserve(cols * 2048);
  const char* p = csv.data() + eol + 1;
  const char* end = csv.data() + csv.size();
  while (p < end) {
    double v;
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc()) throw std::runtime_error("simulate: unreadable trajectory value");
    values.push_back(v);
    p = r.ptr;
    if (p < end) ++p;  // ',' or '\n'
  }
  if (values.size() % cols != 0) throw std::runtime_error("simulate: ragged trajectory rows");
  const std::size_t rows = values.size() / cols;
  pyb::dict d;
  for (std::size_t j = 0; j < cols; ++j) {
    pyb::array_t<double> a(static_cast<pyb::ssize_t>(rows));
    auto w = a.mutable_unchecked<1>();
    for (std::size_t i = 0; i < rows; ++i) w(static_cast<pyb::ssize_t>(i)) = values[i * cols + j];
    d[pyb::str(names[j])] = a;
  }
  return d;
}

pyb::tuple simulate(const pyb::handle& scenario, const std::optional<double>& realtime_factor,
                    const std::optional<std::string>& robots, bool csv_text) {
  v1::Scenario msg = load_scenario(scenario_source(scenario), robots_arg(robots), true);
  if (realtime_factor) {  // given: the override obeys the scenario's rule (capture-sim's --realtime-factor)
    v1::Scenario paced = msg;
    paced.mutable_sim()->set_realtime_factor(*realtime_factor);
    if (const auto errors = io::validate(paced); !errors.empty()) throw invalid(errors, "realtime_factor: ");
  }
  RunOutput out;
  {
    pyb::gil_scoped_release nogil;
    out = run(msg, realtime_factor.value_or(std::nan("")));
  }
  if (out.interrupted) throw pyb::error_already_set();
  pyb::object summary = pyb::module_::import("json").attr("loads")(io::summary_json(out.summary));
  if (csv_text) return pyb::make_tuple(pyb::bytes(out.csv), summary);
  return pyb::make_tuple(parse_csv(out.csv), summary);
}

/// The warnings of capture-sim validate (what loading the URDF assumed), as Violation(field, rule); the
/// scenario's own JSON and URDF file must be readable (else: none, the violations say why).
pyb::list load_warnings(const ScenarioSource& src, const std::string& robots) {
  pyb::list out;
  auto violation = pyb::module_::import("capture._errors").attr("Violation");
  v1::Scenario msg;
  io::FieldError fe;
  if (!io::parse_scenario_json(src.text, msg, fe)) return out;
  const std::string dir = src.path.empty() ? "." : fs::path(src.path).parent_path().string();
  if (!io::resolve_urdf_file(msg, dir, io::robots_dir(robots), fe)) return out;
  std::vector<io::FieldError> warnings;
  (void)io::validate(msg, warnings);
  for (const auto& w : warnings) out.append(violation(w.field, w.rule));
  return out;
}

pyb::object validate(const pyb::handle& scenario, const std::optional<std::string>& robots, bool return_warnings) {
  pyb::list out;
  auto violation = pyb::module_::import("capture._errors").attr("Violation");
  if (return_warnings) {
    pyb::object violations = validate(scenario, robots, false);
    pyb::list warnings;
    try {
      warnings = load_warnings(scenario_source(scenario), robots_arg(robots));
    } catch (const ScenarioInvalid&) {  // unreadable: the violations say so
    }
    return pyb::make_tuple(violations, warnings);
  }
  try {
    const ScenarioSource src = scenario_source(scenario);
    const v1::Scenario sc = load_scenario(src, robots_arg(robots), false);
    // capture-sim validate: the checks the run makes before its first step (plans, the LSEI plan search).
    std::string failure;
    if (io::is_spatial(sc)) {
      if (sc.capture().method() != v1::Capture::OPEN_LOOP) {
        pyb::gil_scoped_release nogil;
        const spatial::SpatialSimulator sim(io::to_spatial(sc));
        if (sim.finished()) failure = sim.summary().failure.data();
      }
    } else {
      pyb::gil_scoped_release nogil;
      const Simulator sim(io::to_core(sc));
      if (sim.finished()) failure = sim.summary().failure.data();
    }
    if (!failure.empty()) out.append(violation("plan", failure));
  } catch (const ScenarioInvalid& e) {
    for (const auto& v : e.violations) out.append(violation(v.field, v.rule));
  }
  return out;
}

/// capture-sim sweep's run of point k with solver j (run_point): the summary as summary.json holds it.
v1::RunSummary sweep_run(const v1::Sweep& sw, long k, int j) {
  v1::Scenario sc;
  std::string err;
  v1::RunSummary s;
  if (io::valid_point_scenario(sw, k, j, sc, s)) s = run(sc, 0.0).summary;  // sweeps run unpaced
  // capture-sim merges the summaries it wrote: the same JSON round trip, the same bits.
  v1::RunSummary back;
  if (!io::parse_summary_json(io::summary_json(s), back, err)) throw std::runtime_error("sweep: summary JSON: " + err);
  return back;
}

/// capture-sim sweep --jobs accepts [1, kMaxJobs].
constexpr int kMaxJobs = 1024;

/// (sweep.csv text, statistics.json text) as `capture-sim sweep SWEEP --out DIR` writes them.
pyb::tuple sweep_files(const pyb::handle& source, const std::optional<int>& jobs, const std::optional<std::string>& robots) {
  const ScenarioSource src = scenario_source(source);
  v1::Sweep sw;
  io::FieldError fe;
  if (!io::parse_json_strict(src.text, sw, fe)) throw invalid_json(src, "sweep", fe);
  const std::string dir = src.path.empty() ? "." : fs::path(src.path).parent_path().string();
  if (const auto errors = io::prepare_sweep(sw, dir, io::robots_dir(robots_arg(robots))); !errors.empty())
    throw invalid(errors, src.path.empty() ? "" : src.path + ": ");
  const long n = io::sweep_size(sw);
  const int ns = io::sweep_solver_count(sw);
  // capture-sim's rule for --jobs: [1, 1024] (a thread each; more than the
  // process can start would abort the interpreter).
  if (jobs && (*jobs < 1 || *jobs > kMaxJobs))
    throw pyb::value_error("jobs: must be within [1, " + std::to_string(kMaxJobs) + "], got " + std::to_string(*jobs));
  const int threads = static_cast<int>(std::min<long>(
      std::max(1L, n), jobs.value_or(static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u)))));
  std::vector<v1::RunSummary> results(static_cast<std::size_t>(n) * ns);
  std::string csv, stats;
  {
    pyb::gil_scoped_release nogil;
    std::atomic<long> next{0};
    std::exception_ptr error;
    std::mutex mu;
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      try {
        pool.emplace_back([&] {
        try {
          for (long k; (k = next++) < n;)
            for (int j = 0; j < ns; ++j) results[static_cast<std::size_t>(k) * ns + j] = sweep_run(sw, k, j);
        } catch (...) {
          std::lock_guard<std::mutex> lock(mu);
          if (!error) error = std::current_exception();
          next = n;
        }
      });
      } catch (const std::system_error& e) {  // the system refused a thread: run on those started
        if (pool.empty()) {
          std::lock_guard<std::mutex> lock(mu);
          error = std::make_exception_ptr(std::runtime_error(std::string("jobs: no thread could be started: ") + e.what()));
        }
        break;
      }
    }
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
    csv = io::sweep_csv_header(sw) + "\n";
    std::vector<io::PointResult> points;
    for (long k = 0; k < n; ++k) {
      const auto values = io::sweep_point(sw, k);
      for (int j = 0; j < ns; ++j) {
        const v1::RunSummary& s = results[static_cast<std::size_t>(k) * ns + j];
        csv += io::sweep_csv_row(sw, k, j, values, s) + "\n";
        points.push_back({k, j, s});
      }
    }
    stats = io::statistics_json(io::sweep_statistics(sw, points));
  }
  return pyb::make_tuple(csv, stats);
}

/// capture.Client's robot.urdf_file inlining: io::resolve_urdf_file on a serialized capture.v1.Scenario
/// (the client's protobuf message), so the client resolves exactly as capturectl and capture-sim do.
pyb::bytes resolve_urdf_file(const pyb::bytes& scenario, const std::string& scenario_dir,
                             const std::optional<std::string>& robots) {
  v1::Scenario msg;
  if (!msg.ParseFromString(std::string(scenario))) throw pyb::value_error("scenario: not a serialized capture.v1.Scenario");
  if (io::FieldError fe; !io::resolve_urdf_file(msg, scenario_dir, io::robots_dir(robots_arg(robots)), fe))
    throw invalid({fe}, "");
  return pyb::bytes(msg.SerializeAsString());
}

}  // namespace

void bind_simulate(pyb::module_& m) {
  using namespace pybind11::literals;
  m.def("simulate", &simulate, "scenario"_a, "realtime_factor"_a = pyb::none(), "robots"_a = pyb::none(),
        "csv_text"_a = false,
        R"doc(Runs a scenario (dict, JSON text or path) like `capture-sim run` and returns (trajectory, summary).

trajectory: dict {column name: float64 array (rows,)} in trajectory.csv's column order (docs/scenarios.md: planar
"t, base_x, ..." or spatial/1 "t, base_x, base_y, base_z, ..."): the values the CSV holds, bit for bit (the CSV is written
by the same writer, shortest round-trip decimals; -0 is written as 0). csv_text=True: the CSV's bytes instead.
summary: summary.json parsed (json.loads), the same keys and values, events included; int64 fields are
strings and non-finite doubles "Infinity"/"NaN", as protobuf's JSON prints them.
realtime_factor: override sim.realtime_factor (None: the scenario's; 0 unpaced). An unnamed scenario from a
path is named after the path, as capture-sim run does. The GIL is released while the simulation runs;
Ctrl-C interrupts it (KeyboardInterrupt). Invalid scenarios raise capture.ScenarioError.)doc");
  m.def("validate", &validate, "scenario"_a, "robots"_a = pyb::none(), "return_warnings"_a = false,
        "Every violation of a scenario (list of capture.Violation(field, rule); empty when valid), with "
        "capture-sim validate's plan check (field 'plan'). return_warnings=True: (violations, warnings), the "
        "warnings what loading the URDF assumed (capture-sim validate's 'warning:' lines; field 'robot.urdf', "
        "'robot.joint_losses.off', ...), as Violation(field, rule) too.");
  m.def("sweep_files", &sweep_files, "sweep"_a, "jobs"_a = pyb::none(), "robots"_a = pyb::none(),
        "(sweep.csv text, statistics.json text) of a sweep (dict, JSON text or path), as `capture-sim sweep` "
        "writes them; points run on `jobs` threads (default: every core), the GIL released. capture.sweep parses them.");
  m.def("robots_dir", [](const std::optional<std::string>& robots) { return io::robots_dir(robots_arg(robots)); },
        "robots"_a = pyb::none(),
        "The robot library robot.urdf_file is looked up in (io::robots_dir, as capture-sim): `robots` if given, else "
        "env CAPTURE_ROBOTS, else the source tree's robots/ compiled in if it exists, else /usr/share/capture/robots.");
  m.def("_resolve_urdf_file", &resolve_urdf_file, "scenario"_a, "scenario_dir"_a, "robots"_a = pyb::none(),
        "A serialized capture.v1.Scenario with robot.urdf_file inlined (io::resolve_urdf_file: the scenario's folder, "
        "'' meaning '.', then the robot library); capture.ScenarioError naming robot.urdf_file if it breaks a rule.");
}

}  // namespace capture::py
