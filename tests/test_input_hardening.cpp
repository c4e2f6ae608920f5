// Input hardening: what the parser and the
// validation accept from JSON files and binary messages alike.
#include <gtest/gtest.h>
#include <google/protobuf/unknown_field_set.h>

#include <cmath>
#include <limits>

#include "capture/v1/sweep.pb.h"
#include "core/summary.h"
#include "scenario/scenario_io.h"
#include "scenario/statistics.h"
#include "scenario/sweep.h"
#include "text/utf8.h"
#include "run_binary.h"

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace capture {
namespace {

/// A message's unknown fields, to add some as a binary client would send them.
google::protobuf::UnknownFieldSet* unknown(google::protobuf::Message& m) { return m.GetReflection()->MutableUnknownFields(&m); }


std::string paper_json() {
  std::string text, err;
  EXPECT_TRUE(io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_parametric_lse.json", text, err))
      << err;
  return text;
}

v1::Scenario paper() {
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_TRUE(io::parse_scenario_json(paper_json(), sc, fe)) << fe.to_string();
  return sc;
}

/// The first error on `field` whose rule contains `rule`, or "" if none.
bool has_error(const std::vector<io::FieldError>& errors, const std::string& field, const std::string& rule) {
  for (const auto& e : errors)
    if (e.field == field && e.rule.find(rule) != std::string::npos) return true;
  return false;
}

std::string all(const std::vector<io::FieldError>& errors) {
  std::string s;
  for (const auto& e : errors) s += e.to_string() + "\n";
  return s;
}

/// JSON text with `key`'s first occurrence replaced by `with` (the rest of its member kept).
std::string edit(std::string json, const std::string& from, const std::string& to) {
  const auto at = json.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) json.replace(at, from.size(), to);
  return json;
}

// ---------------------------------------------------------------- item 17: lenient JSON

TEST(InputHardening, NestedArraysAreRejectedNamingTheElement) {
  ASSERT_EQ(paper().initial_state().q_size(), 3);
  const std::string json = paper_json();
  // Locate the q array by its canonical text, whatever the file's spacing.
  const auto qat = json.find("\"q\"");
  ASSERT_NE(qat, std::string::npos);
  const auto open = json.find('[', qat), close = json.find(']', qat);
  ASSERT_NE(close, std::string::npos);
  for (const std::string nested : {"[[0.1], [[0.2]], 0.3]", "[0.1, [0.2, 0.3]]", "[[0.1, 0.2, 0.3]]"}) {
    std::string bad = json;
    bad.replace(open, close - open + 1, nested);
    v1::Scenario sc;
    io::FieldError fe;
    EXPECT_FALSE(io::parse_scenario_json(bad, sc, fe)) << nested << " was accepted";
    EXPECT_EQ(fe.field.rfind("initial_state.q[", 0), 0u) << fe.to_string();
    EXPECT_NE(fe.rule.find("nested arrays"), std::string::npos) << fe.to_string();
  }
}

TEST(InputHardening, DuplicatedKeysAreRejectedAtEveryLevel) {
  const std::string json = paper_json();
  struct Case {
    std::string from, to, field;
  };
  const std::vector<Case> cases = {
      // top level
      {"{", "{\"name\": \"first\",", "name"},
      // nested: the second method would win today
      {"\"method\"", "\"method\": \"FREE_SHAPE\", \"method\"", "capture.method"},
      // a JSON name and its proto name are the same field
      {"\"duration\"", "\"duration\": 1, \"duration\"", "sim.duration"},
  };
  for (const auto& c : cases) {
    v1::Scenario sc;
    io::FieldError fe;
    EXPECT_FALSE(io::parse_scenario_json(edit(json, c.from, c.to), sc, fe)) << c.to;
    EXPECT_EQ(fe.field, c.field) << fe.to_string();
    EXPECT_NE(fe.rule.find("duplicated key"), std::string::npos) << fe.to_string();
  }
  // outputRate and output_rate: one field under two spellings.
  v1::Scenario sc;
  io::FieldError fe;
  EXPECT_FALSE(io::parse_scenario_json(edit(json, "\"duration\"", "\"outputRate\": 10, \"output_rate\": 20, \"duration\""),
                                       sc, fe));
  EXPECT_EQ(fe.field, "sim.output_rate") << fe.to_string();
  // Sweep files go through the same parser.
  v1::Sweep sw;
  EXPECT_FALSE(io::parse_json_strict(R"({"design": "GRID", "design": "RANDOM"})", sw, fe));
  EXPECT_EQ(fe.field, "design") << fe.to_string();
  // Deep nesting is refused, not recursed into.
  EXPECT_FALSE(io::parse_scenario_json(std::string(100000, '[') + std::string(100000, ']'), sc, fe));
  // And the files in scenarios/ still parse.
  EXPECT_TRUE(io::parse_scenario_json(json, sc, fe)) << fe.to_string();
}

// ---------------------------------------------------------------- item 8: unknown enum values

TEST(InputHardening, UnknownEnumNumbersAreErrorsFromJsonAndBinary) {
  const std::string json = paper_json();
  struct Case {
    std::string from, to, field, value;
  };
  const std::vector<Case> cases = {
      {"\"PARAMETRIC\"", "99", "capture.method", "unknown value 99"},
      {"\"LSE\"", "-5", "solver.kind", "unknown value -5"},
      {"\"LSE\"", "5", "solver.kind", "unknown value 5"},
  };
  for (const auto& c : cases) {
    v1::Scenario sc;
    io::FieldError fe;
    const std::string text = edit(json, c.from, c.to);
    // Parsed (protobuf keeps proto3 enum numbers) or refused: never accepted.
    if (!io::parse_scenario_json(text, sc, fe)) continue;
    const auto errors = io::validate(sc);
    EXPECT_TRUE(has_error(errors, c.field, c.value)) << c.to << "\n" << all(errors);
  }
  // Binary: proto3 open enums keep any number.
  v1::Scenario sc = paper();
  sc.mutable_capture()->set_method(static_cast<v1::Capture::Method>(99));
  sc.mutable_solver()->set_kind(static_cast<v1::Solver::Kind>(5));
  const auto errors = io::validate(sc);
  EXPECT_TRUE(has_error(errors, "capture.method", "unknown value 99")) << all(errors);
  EXPECT_TRUE(has_error(errors, "solver.kind", "unknown value 5")) << all(errors);
  // Sweep designs too.
  v1::Sweep sw;
  sw.set_design(static_cast<v1::Sweep::Design>(7));
  std::vector<io::FieldError> wire;
  io::check_wire(sw, wire);
  EXPECT_TRUE(has_error(wire, "design", "unknown value 7")) << all(wire);
}

// ---------------------------------------------------------------- item 9: unknown fields

TEST(InputHardening, UnknownFieldsAreErrorsAtEveryDepth) {
  v1::Scenario sc = paper();
  ASSERT_TRUE(io::validate(sc).empty());
  unknown(sc)->AddLengthDelimited(999, std::string(1000, 'x'));
  unknown(sc)->AddLengthDelimited(999, std::string(1000, 'y'));  // named once
  unknown(*sc.mutable_robot()->mutable_links(1))->AddVarint(77, 1);
  // Through the wire, as a binary request carries them.
  v1::Scenario parsed;
  ASSERT_TRUE(parsed.ParseFromString(sc.SerializeAsString()));
  const auto errors = io::validate(parsed);
  EXPECT_TRUE(has_error(errors, "999", "unknown field (number 999) of capture.v1.Scenario")) << all(errors);
  EXPECT_TRUE(has_error(errors, "robot.links[1].77", "unknown field (number 77) of capture.v1.Link")) << all(errors);
  EXPECT_EQ(errors.size(), 2u) << all(errors);
}

TEST(InputHardening, ScenarioSizeAndErrorCountAreBounded) {
  // A valid scenario is small; the serialized cap keeps any stored run under GetRun's 4 MiB.
  const v1::Scenario ok = paper();
  EXPECT_LT(ok.ByteSizeLong(), io::Limits::kMaxScenarioBytes / 8);
  // 200,000 non-finite angles: every one is an error, but the list (and the
  // gRPC status or ValidateScenario reply made of it) stays bounded.
  v1::Scenario sc = ok;
  for (int i = 0; i < 200000; ++i) sc.mutable_initial_state()->add_q(std::numeric_limits<double>::quiet_NaN());
  const auto errors = io::validate(sc);
  ASSERT_EQ(errors.size(), io::Limits::kMaxErrors + 1);
  EXPECT_NE(errors.back().rule.find("more errors not shown"), std::string::npos) << errors.back().to_string();
  EXPECT_TRUE(has_error(errors, "(scenario)", "serialized size")) << all(errors);
}

// ---------------------------------------------------------------- item 13: stored bytes per run

v1::Scenario links(int n) {
  v1::Scenario sc = paper();
  auto* robot = sc.mutable_robot();
  while (robot->links_size() < n) *robot->add_links() = robot->links(0);
  sc.mutable_initial_state()->clear_q();
  sc.mutable_initial_state()->clear_qd();
  for (int i = 0; i < n; ++i) sc.mutable_initial_state()->add_q(0.1);
  return sc;
}

TEST(InputHardening, StoredBytesPerRunAreCapped) {
  // The attack: 12 links, 10 kHz output, 10^6 rows (~1.5 GB of CSV); within
  // the step and row limits, so only a bytes rule stops it.
  v1::Scenario sc = links(12);
  sc.mutable_sim()->set_dt(1e-4);
  sc.mutable_sim()->set_duration(100);
  sc.mutable_sim()->set_output_rate(1e4);
  const auto errors = io::validate(sc);
  EXPECT_TRUE(has_error(errors, "sim.output_rate", "over the limit of 256 MiB per run")) << all(errors);
  EXPECT_GT(io::estimated_run_bytes(sc), 1e9);
  // The same through the default output rate (every step when 10 ms is not a whole number of steps).
  v1::Scenario d = links(1);
  d.mutable_solver()->set_kind(v1::Solver::LS);
  d.mutable_sim()->set_dt(1.5e-3);
  d.mutable_sim()->set_duration(3600);
  d.mutable_sim()->clear_output_rate();
  d.mutable_capture()->set_method(v1::Capture::FREE_SHAPE);
  const auto derr = io::validate(d);
  EXPECT_TRUE(has_error(derr, "sim.output_rate", "MiB")) << all(derr);
  // Every scenario shipped stays well within it.
  EXPECT_LT(io::estimated_run_bytes(paper()), io::Limits::kMaxRunBytes / 16);
}

/// The bytes of trajectory.csv a run writes (header and rows), counted row by row.
struct CsvBytes : SimulationSink {
  std::string line;
  double bytes = 0;
  void on_sample(const Sample& s) override {
    line.clear();
    io::append_csv_row(line, s);
    bytes += static_cast<double>(line.size() + 1);
  }
};

TEST(InputHardening, TheByteEstimateBoundsWhatARunWrites) {
  v1::Scenario sc = paper();
  sc.mutable_sim()->set_duration(2.0);
  for (const bool default_rate : {false, true}) {
    if (default_rate) sc.mutable_sim()->clear_output_rate();
    else sc.mutable_sim()->set_output_rate(500);
    ASSERT_TRUE(io::validate(sc).empty()) << all(io::validate(sc));
    const Scenario core = io::to_core(sc);
    Simulator sim(core);
    CsvBytes sink;
    sink.bytes = static_cast<double>(io::csv_header(core.model.n()).size() + 1);
    sim.run(sink);
    const double est = io::estimated_run_bytes(sc);
    EXPECT_GE(est, sink.bytes);
    EXPECT_LT(est, 3.0 * sink.bytes);  // an upper bound, not a wild one
  }
}

// ---------------------------------------------------------------- text is UTF-8, cut on character boundaries

TEST(TextRules, CutsAreOnCharacterBoundariesAndRepairKeepsWhatIsValid) {
  const std::string l3 = "\xE2\x82\xAC";  // U+20AC, 3 bytes
  const std::string s = "ab" + l3 + l3;   // 8 bytes
  for (std::size_t max = 0; max <= s.size(); ++max) {
    const std::string_view cut = text::utf8_prefix(s, max);
    EXPECT_LE(cut.size(), max);
    EXPECT_EQ(text::invalid_utf8_at(cut), std::string::npos) << max;
    EXPECT_GE(cut.size() + 2, max) << "never more than one character lost";  // 3-byte chars: lose at most 2 bytes
  }
  EXPECT_EQ(text::truncate_utf8(std::string(100, 'a') + l3, 60, " [cut]").size(), 60u);
  EXPECT_EQ(text::truncate_utf8("short", 60, " [cut]"), "short");
  EXPECT_EQ(text::repair_utf8("j\xFFx"), "j\xEF\xBF\xBDx");
  EXPECT_EQ(text::repair_utf8("\xED\xA0\x80"), "\xEF\xBF\xBD\xEF\xBF\xBD\xEF\xBF\xBD");  // an encoded surrogate
  EXPECT_EQ(text::repair_utf8("ok " + l3), "ok " + l3);
  // The core's fixed buffers (event details, failure texts) are cut alike.
  for (std::size_t len = 1; len < 12; ++len) {
    char buf[16];
    copy_text(buf, len + 1, ("a" + l3 + l3 + l3).c_str());  // 10 bytes into room for len
    EXPECT_EQ(text::invalid_utf8_at(buf), std::string::npos) << len;
    EXPECT_GE(std::strlen(buf) + 2, std::min<std::size_t>(len, 10)) << len;
  }
  std::vector<Event> events;
  events.reserve(kMaxEvents);
  std::int64_t dropped = 0;
  std::string long_name;
  for (int i = 0; i < 200; ++i) long_name += "\xC5\x81";
  append_event(events, dropped, EventKind::kFailed, 0.0, 0.0, long_name.c_str());
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(text::invalid_utf8_at(events[0].detail.data()), std::string::npos);
  EXPECT_GT(std::strlen(events[0].detail.data()), 0u);
}

// ---------------------------------------------------------------- sweep field paths: no recursion, no exception

v1::Sweep grid_sweep(const std::string& field) {
  v1::Sweep sw;
  *sw.mutable_base() = paper();
  sw.set_design(v1::Sweep::GRID);
  auto* p = sw.add_parameters();
  p->set_field(field);
  p->add_values(1.0);
  return sw;
}

TEST(SweepPaths, ALongFieldIsRefusedNamingTheParameterWithoutRecursion) {
  // 30,000 characters overflowed std::regex_match's stack (SIGSEGV).
  v1::Sweep sw = grid_sweep("capture.kp" + std::string(30000, 'x'));
  const auto e = io::prepare_sweep(sw, ".");
  EXPECT_TRUE(has_error(e, "parameters[0].field", "at most 256")) << all(e);
  for (const auto& fe : e) EXPECT_LT(fe.to_string().size(), 1024u) << "the message does not echo the field";
  // The same path 256 characters long is judged on its parts.
  v1::Sweep at_limit = grid_sweep("capture." + std::string(248, 'k'));
  const auto e2 = io::prepare_sweep(at_limit, ".");
  EXPECT_TRUE(has_error(e2, "parameters[0].field", "has no field")) << all(e2);
  // A long run of segments too.
  std::string dots;
  for (int i = 0; i < 20000; ++i) dots += "a.";
  v1::Sweep many = grid_sweep(dots + "kp");
  EXPECT_TRUE(has_error(io::prepare_sweep(many, "."), "parameters[0].field", "at most 256"));
}

TEST(SweepPaths, OversizedIndicesAreRefusedNotThrown) {
  for (const std::string idx : {"99999999999999999999", "2147483648", "1000000000", "-1", "", "1a", "01x"}) {
    v1::Sweep sw = grid_sweep("initial_state.q[" + idx + "]");
    std::vector<io::FieldError> e;
    ASSERT_NO_THROW(e = io::prepare_sweep(sw, ".")) << idx;
    EXPECT_FALSE(e.empty()) << idx;
    bool named = false;
    for (const auto& fe : e) named |= fe.field == "parameters[0].field";
    EXPECT_TRUE(named) << idx << ": " << all(e);
  }
  v1::Sweep ok = grid_sweep("initial_state.q[1]");
  EXPECT_TRUE(io::prepare_sweep(ok, ".").empty());
  v1::Sweep out_of_range = grid_sweep("initial_state.q[999999999]");
  EXPECT_TRUE(has_error(io::prepare_sweep(out_of_range, "."), "parameters[0].field", "out of range"));
}

TEST(SweepPaths, FailureTextsAreNormalisedWithoutRecursion) {
  EXPECT_EQ(io::normalise_numbers("at t = 1.25e-3 s, joint 2 (-0.5 rad) .5 and 7."), "at t = # s, joint # (# rad) # and #");
  EXPECT_EQ(io::normalise_numbers("e5 +x 1e 2e+ 3E-7x"), "e# +x #e #e+ #x");
  const std::string digits(200000, '7');
  EXPECT_EQ(io::normalise_numbers(digits), "#");
  std::string mixed;
  for (int i = 0; i < 50000; ++i) mixed += "a1";
  const std::string out = io::normalise_numbers(mixed);
  EXPECT_EQ(out.size(), mixed.size());
}

TEST(SweepPaths, ChoiceWeightsWhoseSumIsInfiniteAreRefused) {
  v1::Sweep sw;
  *sw.mutable_base() = paper();
  sw.set_design(v1::Sweep::MONTE_CARLO);
  sw.set_samples(4);
  auto* p = sw.add_parameters();
  p->set_field("capture.kp");
  p->set_distribution(v1::SweepParameter::CHOICE);
  p->add_values(1);
  p->add_values(2);
  p->add_weights(1.7e308);
  p->add_weights(1.7e308);
  EXPECT_TRUE(has_error(io::prepare_sweep(sw, "."), "parameters[0].weights", "finite sum")) << all(io::prepare_sweep(sw, "."));
  p->set_weights(0, 1.0);
  p->set_weights(1, 3.0);
  EXPECT_TRUE(io::prepare_sweep(sw, ".").empty());
}

// A field swept twice: the later parameter silently overrode the earlier at every point (GRID kp [2, 5] then
// kp [3] ran both points at kp = 3). Refused naming both, judged by what the paths resolve to.
TEST(SweepPaths, AFieldSweptTwiceIsRefusedNamingBothParameters) {
  v1::Sweep sw = grid_sweep("capture.kp");
  sw.mutable_parameters(0)->set_values(0, 2.0);
  sw.mutable_parameters(0)->add_values(5.0);
  auto* kd = sw.add_parameters();  // another field: fine
  kd->set_field("capture.kd");
  kd->add_values(1.0);
  EXPECT_TRUE(io::prepare_sweep(sw, ".").empty()) << all(io::prepare_sweep(sw, "."));
  auto* again = sw.add_parameters();
  again->set_field("capture.kp");
  again->add_values(3.0);
  auto e = io::prepare_sweep(sw, ".");
  EXPECT_TRUE(has_error(e, "parameters[2].field", "'capture.kp' is already swept by parameters[0]")) << all(e);
  EXPECT_EQ(e.size(), 1u) << all(e);
  // Spelled otherwise, the same leaf: an index with a leading zero.
  v1::Sweep q = grid_sweep("initial_state.q[1]");
  auto* q01 = q.add_parameters();
  q01->set_field("initial_state.q[01]");
  q01->add_values(2.0);
  e = io::prepare_sweep(q, ".");
  EXPECT_TRUE(has_error(e, "parameters[1].field", "already swept by parameters[0]")) << all(e);
  q.mutable_parameters(1)->set_field("initial_state.q[0]");  // another element of the list: fine
  EXPECT_TRUE(io::prepare_sweep(q, ".").empty()) << all(io::prepare_sweep(q, "."));
  // RANDOM and MONTE_CARLO too; and 10,000 copies (each refused, naming the first).
  v1::Sweep many = grid_sweep("capture.kp");
  for (int i = 1; i < 10000; ++i) *many.add_parameters() = many.parameters(0);
  e = io::prepare_sweep(many, ".");
  EXPECT_TRUE(has_error(e, "parameters[9999].field", "already swept by parameters[0]"));
  long dup = 0;
  for (const auto& fe : e) dup += fe.rule.find("already swept by parameters[0]") != std::string::npos;
  EXPECT_EQ(dup, 9999);
  v1::Sweep mc;
  *mc.mutable_base() = paper();
  mc.set_design(v1::Sweep::MONTE_CARLO);
  mc.set_samples(2);
  for (int i = 0; i < 2; ++i) {
    auto* p = mc.add_parameters();
    p->set_field("capture.kp");
    p->set_distribution(v1::SweepParameter::UNIFORM);
    p->set_min(1);
    p->set_max(2);
  }
  EXPECT_TRUE(has_error(io::prepare_sweep(mc, "."), "parameters[1].field", "already swept by parameters[0]"));
}

// ---------------------------------------------------------------- capture-sim: text from files reaches no terminal raw

/// The first line of `s` holding a C0 control (other than the line end), DEL, a C1 control, a bidirectional
/// control or a byte that is not UTF-8; "" if none.
std::string raw_control_line(const std::string& s) {
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t nl = s.find('\n', pos);
    const std::string line = s.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (text::control_at(line) != std::string::npos || text::bidi_control_at(line) != std::string::npos ||
        text::invalid_utf8_at(line) != std::string::npos)
      return line;
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  return "";
}

TEST(CaptureSimOutput, TextFromFilesIsEscapedOnTheTerminal) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("capture_sim_escapes_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto write = [](const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; };
  const auto sim = [&](std::vector<std::string> args) {
    args.insert(args.begin(), CAPTURE_SIM_BIN);
    return test::run_binary(args, dir, 120);
  };
  // ESC sequences (colour, window title ended by BEL), DEL, C1 CSI (U+009B) and U+202E in the name.
  const std::string hostile = "\\u001b[31mRED\\u001b]0;TITLE\\u0007\\u007f\\u009b2J\\u202eEND";
  std::string sc = edit(paper_json(), "\"name\": \"paper_t1_45deg_parametric_lse\"", "\"name\": \"" + hostile + "\"");
  sc = edit(sc, "\"duration\": 20", "\"duration\": 0.5");
  write(dir / "esc.json", sc);
  const test::Ran run = sim({"run", "esc.json", "--out", "o"});
  EXPECT_EQ(run.rc, 0) << run.err;
  EXPECT_NE(run.out.find("\\x1b[31mRED\\x1b]0;TITLE\\x07\\x7f\\u009b2J\\u202eEND: COMPLETED"), std::string::npos) << run.out;
  EXPECT_EQ(raw_control_line(run.out + run.err), "") << "raw control on the terminal (capture-sim run)";
  // A sweep whose field path holds an ESC: the error echoes it escaped.
  write(dir / "sweep.json", "{\"base_file\": \"esc.json\", \"design\": \"GRID\", \"parameters\": "
                            "[{\"field\": \"capture.kp\\u001b[2J\", \"values\": [1]}]}");
  const test::Ran sweep = sim({"sweep", "sweep.json", "--out", "s"});
  EXPECT_EQ(sweep.rc, 1);
  EXPECT_NE(sweep.err.find("parameters[0].field"), std::string::npos) << sweep.err;
  EXPECT_EQ(raw_control_line(sweep.out + sweep.err), "") << "raw control on the terminal (capture-sim sweep)";
  // compare: a folder named with an ESC whose summary.json holds controls in method, solver and outcome.
  const std::string folder = "r\x1b[2J\xe2\x80\xae";
  fs::create_directories(dir / folder);
  write(dir / folder / "summary.json",
        "{\"method\": \"\\u001b[31mFREE\", \"solver\": \"L\\u0007S\\u009b\", \"outcome\": \"\\u001b]0;X\\u0007\"}");
  const test::Ran cmp = sim({"compare", folder, "o"});
  EXPECT_EQ(cmp.rc, 0) << cmp.err;
  EXPECT_NE(cmp.out.find("r\\x1b[2J\\u202e"), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("\\x1b[31mFREE"), std::string::npos) << cmp.out;
  EXPECT_EQ(raw_control_line(cmp.out + cmp.err), "") << "raw control on the terminal (capture-sim compare)";
  // A folder with no summary, named with controls: the error names it escaped.
  const test::Ran missing = sim({"compare", "nothing\x1b[5m\x9b"});
  EXPECT_EQ(missing.rc, 1);
  EXPECT_EQ(raw_control_line(missing.out + missing.err), "") << "raw control on the terminal (compare, missing)";
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- input files: regular, bounded

TEST(InputFiles, DevicesPipesAndFoldersAreRefusedAndSizesBounded) {
  std::string text, err;
  EXPECT_FALSE(io::read_file("/dev/zero", text, err));
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  EXPECT_TRUE(text.empty());
  EXPECT_FALSE(io::read_file("/tmp", text, err));
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  const auto dir = std::filesystem::temp_directory_path() / ("capture_input_files_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string fifo = (dir / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_FALSE(io::read_file(fifo, text, err));  // never blocks: O_NONBLOCK, then refused
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  const std::string big = (dir / "big.json").string();
  {
    std::ofstream f(big, std::ios::binary);
    f << std::string(io::kMaxInputFileBytes + 1, ' ');
  }
  EXPECT_FALSE(io::read_file(big, text, err));
  EXPECT_NE(err.find("larger than the limit of 8388608 bytes"), std::string::npos) << err;
  EXPECT_TRUE(io::read_file(big, text, err, io::kMaxResultFileBytes)) << err;
  EXPECT_EQ(text.size(), io::kMaxInputFileBytes + 1);
  const std::string link = (dir / "zero_link").string();
  ASSERT_EQ(::symlink("/dev/zero", link.c_str()), 0);
  EXPECT_FALSE(io::read_file(link, text, err));
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  // The path is shown with its control bytes escaped.
  EXPECT_FALSE(io::read_file("/nonexistent/a\x1b[31mb\n", text, err));
  EXPECT_EQ(text::control_at(err), std::string::npos) << err;
  EXPECT_NE(err.find("\\x1b"), std::string::npos) << err;
  v1::Scenario sc;
  EXPECT_FALSE(io::load_scenario_file("/dev/zero", sc, err));
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace capture
