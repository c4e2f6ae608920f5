// auth/tokens: the tokens file shared by capture-server and capture-dashboard.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "auth/tokens.h"

namespace capture::auth {
namespace {

std::string file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("capture_tokens_" + name + "_" + std::to_string(getpid()));
  std::ofstream(p) << text;
  return p.string();
}

TEST(Tokens, RolesAndUnknownTokens) {
  std::string err;
  auto t = Tokens::load(file("ok", "# t r n\nviewer-token-0123456789 viewer vera\nadmin-token-0123456789 admin ada\n"), err);
  ASSERT_TRUE(t) << err;
  EXPECT_TRUE(t->enabled());
  Identity who;
  ASSERT_TRUE(t->check("viewer-token-0123456789", who));
  EXPECT_EQ(who.name, "vera");
  EXPECT_EQ(who.role, Role::kViewer);
  EXPECT_FALSE(allowed(who, Role::kOperator));
  EXPECT_FALSE(t->check("viewer-token-012345678", who));
  EXPECT_FALSE(t->check("", who));
  EXPECT_FALSE(Tokens().enabled());
}

TEST(Tokens, ATokenListedTwiceIsAnErrorNamingBothLines) {
  // It silently took the last role: a viewer line after an admin line demoted, the other way round promoted.
  const std::string path = file("dup", "same-token-0123456789 viewer vera\n# comment\nsame-token-0123456789 admin ada\n");
  std::string err;
  EXPECT_FALSE(Tokens::load(path, err));
  EXPECT_NE(err.find(path + ":3:"), std::string::npos) << err;
  EXPECT_NE(err.find("line 1"), std::string::npos) << err;
}

TEST(Tokens, MalformedLinesAreNamed) {
  std::string err;
  EXPECT_FALSE(Tokens::load(file("short", "short admin ada\n"), err));
  EXPECT_NE(err.find(":1: tokens must be at least 16"), std::string::npos) << err;
  EXPECT_FALSE(Tokens::load(file("role", "a-long-token-0123456789 root ada\n"), err));
  EXPECT_NE(err.find("role must be"), std::string::npos) << err;
  EXPECT_FALSE(Tokens::load(file("empty", "# nothing\n"), err));
  EXPECT_NE(err.find("no tokens"), std::string::npos) << err;
}

}  // namespace
}  // namespace capture::auth
