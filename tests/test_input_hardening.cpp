// Input hardening (issue 12, items 8, 9, 13, 17): what the parser and the
// validation accept from JSON files and binary messages alike.
#include <gtest/gtest.h>
#include <google/protobuf/unknown_field_set.h>

#include <cmath>
#include <limits>

#include "capture/v1/sweep.pb.h"
#include "scenario/scenario_io.h"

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

}  // namespace
}  // namespace capture
