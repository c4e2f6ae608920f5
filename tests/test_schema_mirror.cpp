// One definition of a sample: the core's field list (core/planar/simulator.h), the
// protobuf messages and the DDS IDL all carry the same fields.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "capture/v1/service.pb.h"
#include "core/planar/simulator.h"

namespace capture {
namespace {

std::vector<std::string> proto_fields(const google::protobuf::Descriptor* d, bool flatten_messages) {
  std::vector<std::string> out;
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    // A spatial run's 3-D block (StateSample.spatial) is not one of the planar sample's fields.
    if (f->message_type() && f->message_type()->name() == "SpatialState") continue;
    if (flatten_messages && f->message_type()) {
      for (const auto& sub : proto_fields(f->message_type(), false)) out.push_back(sub);
    } else {
      out.push_back(f->name());
    }
  }
  return out;
}

/// Member names of `struct name { ... };` in the IDL file, in order.
std::vector<std::string> idl_fields(const std::string& name) {
  std::ifstream f(std::string(CAPTURE_SOURCE_DIR) + "/proto/capture/v1/run_state.idl");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string idl = ss.str();
  const auto start = idl.find("struct " + name + " {");
  EXPECT_NE(start, std::string::npos) << name;
  const auto end = idl.find("};", start);
  std::string body = idl.substr(start, end - start);
  body = std::regex_replace(body, std::regex("//[^\n]*"), "");
  std::vector<std::string> out;
  const std::regex member(R"(([A-Za-z_][A-Za-z0-9_]*)\s*(\[[0-9]+\])?\s*;)");
  for (std::sregex_iterator it(body.begin(), body.end(), member), e; it != e; ++it) out.push_back((*it)[1]);
  return out;
}

std::vector<std::string> core_sample_fields() {
  std::vector<std::string> v{"run_id"};
  for (const char* f : kSampleFields) v.push_back(f);
  return v;
}

TEST(SchemaMirror, StateSampleProtoAndIdlCarryTheCoreFields) {
  EXPECT_EQ(proto_fields(v1::StateSample::descriptor(), false), core_sample_fields());
  // The IDL's v1.0 members mirror the planar core sample; the spatial
  // members appended after them (run_state.idl, evolution rule) do not.
  const auto idl = idl_fields("RunState");
  const auto core = core_sample_fields();
  ASSERT_GE(idl.size(), core.size());
  EXPECT_EQ(std::vector<std::string>(idl.begin(), idl.begin() + static_cast<std::ptrdiff_t>(core.size())), core);
}

TEST(SchemaMirror, EventProtoAndIdlCarryTheCoreFields) {
  std::vector<std::string> core(kEventFields.begin(), kEventFields.end());
  EXPECT_EQ(proto_fields(v1::RunEvent::descriptor(), false), core);
  // RunUpdate (proto) with its event flattened == RunEvent (IDL), as sets.
  const auto p = proto_fields(v1::RunUpdate::descriptor(), true);
  const auto d = idl_fields("RunEvent");
  EXPECT_EQ(std::set<std::string>(p.begin(), p.end()), std::set<std::string>(d.begin(), d.end()));
  for (const auto& f : core) EXPECT_NE(std::find(d.begin(), d.end(), f), d.end()) << f;
}

TEST(SchemaMirror, TheParserSeesEveryMember) {
  // Guard against a parser that finds nothing: RunState has 21 members, 17 appended for spatial runs, 1 for the attempt.
  EXPECT_EQ(idl_fields("RunState").size(), 21u + 17u + 1u);
}

}  // namespace
}  // namespace capture
