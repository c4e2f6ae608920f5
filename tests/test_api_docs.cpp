// The API documentation is true: every status code the
// server and its auth layer return is documented in service.proto's status
// block, and a reused request_id is documented with the code the server
// returns for it (ALREADY_EXISTS; the proto said FAILED_PRECONDITION).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// The codes in service.proto's "Status codes:" comment block, each with its description.
std::map<std::string, std::string> documented_codes() {
  std::istringstream in(slurp(fs::path(CAPTURE_SOURCE_DIR) / "proto/capture/v1/service.proto"));
  std::map<std::string, std::string> codes;
  std::string line, current;
  bool in_block = false;
  const std::regex entry(R"(^//   ([A-Z_]+)\s+(.*)$)"), continuation(R"(^//\s{10,}(.*)$)");
  while (std::getline(in, line)) {
    if (line == "// Status codes:") {
      in_block = true;
      continue;
    }
    if (!in_block) continue;
    std::smatch m;
    if (std::regex_match(line, m, entry)) {
      current = m[1];
      codes[current] = m[2];
    } else if (!current.empty() && std::regex_match(line, m, continuation)) {
      codes[current] += ' ';
      codes[current] += m[1].str();
    } else {
      break;
    }
  }
  return codes;
}

TEST(ApiDocs, EveryStatusCodeTheServerReturnsIsDocumented) {
  const auto docs = documented_codes();
  ASSERT_GE(docs.size(), 5u) << "the status block of service.proto was not found";
  const std::regex code(R"(StatusCode::([A-Z_]+))");
  std::set<std::string> returned;
  for (const char* dir : {"server", "auth"})
    for (const auto& e : fs::recursive_directory_iterator(fs::path(CAPTURE_SOURCE_DIR) / dir)) {
      if (e.path().extension() != ".cpp" && e.path().extension() != ".h") continue;
      const std::string text = slurp(e.path());
      for (std::sregex_iterator it(text.begin(), text.end(), code), end; it != end; ++it) returned.insert((*it)[1]);
    }
  ASSERT_FALSE(returned.empty());
  for (const std::string& c : returned) EXPECT_TRUE(docs.count(c)) << c << " is returned but not in service.proto's status codes";
}

TEST(ApiDocs, AReusedRequestIdIsDocumentedAsAlreadyExists) {
  const auto docs = documented_codes();
  ASSERT_TRUE(docs.count("ALREADY_EXISTS"));
  EXPECT_NE(docs.at("ALREADY_EXISTS").find("request_id"), std::string::npos);
  for (const auto& [c, text] : docs) {
    if (c != "ALREADY_EXISTS") {
      EXPECT_EQ(text.find("request_id"), std::string::npos) << c << ": " << text;
    }
  }
  // The server returns exactly that code for it.
  const std::string rm = slurp(fs::path(CAPTURE_SOURCE_DIR) / "server/run_manager.cpp");
  EXPECT_NE(rm.find("StatusCode::ALREADY_EXISTS, \"request_id"), std::string::npos);
}

}  // namespace
