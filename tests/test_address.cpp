// net/address: one parser for every listen flag (--listen, --health-listen).
#include <gtest/gtest.h>

#include "net/address.h"

namespace capture::net {
namespace {

Address ok(const std::string& text) {
  Address a;
  std::string err;
  EXPECT_TRUE(parse_address(text, "--listen", a, err)) << text << ": " << err;
  return a;
}

std::string bad(const std::string& text) {
  Address a;
  std::string err;
  EXPECT_FALSE(parse_address(text, "--listen", a, err)) << text << " was accepted as " << a.str();
  EXPECT_NE(err.find("--listen"), std::string::npos) << err;
  return err;
}

TEST(Address, HostPortAndBracketedV6) {
  Address a = ok("127.0.0.1:8080");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 8080);
  EXPECT_TRUE(a.loopback);
  EXPECT_FALSE(a.v6);
  a = ok("[::1]:0");  // the dashboard refused this as not loopback
  EXPECT_EQ(a.host, "::1");
  EXPECT_EQ(a.port, 0);
  EXPECT_TRUE(a.v6 && a.loopback);
  EXPECT_EQ(a.str(4242), "[::1]:4242");
  EXPECT_TRUE(ok("127.8.9.10:1").loopback);
  EXPECT_TRUE(ok("localhost:65535").loopback);
  EXPECT_TRUE(ok("[::ffff:127.0.0.1]:1").loopback);
  EXPECT_FALSE(ok("10.0.0.1:1").loopback);
  EXPECT_FALSE(ok("128.0.0.1:1").loopback);
  EXPECT_FALSE(ok("example.org:1").loopback);
  EXPECT_FALSE(ok("[::2]:1").loopback);
  EXPECT_TRUE(ok("0.0.0.0:0").wildcard);
  EXPECT_TRUE(ok("[::]:0").wildcard);
  EXPECT_FALSE(ok("localhost:0").wildcard);
}

TEST(Address, ThePortIsRequiredAndGarbageIsNamed) {
  // `--listen 127.0.0.1` bound port 443 on the server and 127 on the dashboard.
  EXPECT_NE(bad("127.0.0.1").find("host:port"), std::string::npos);
  EXPECT_NE(bad("127.0.0.1:").find("port"), std::string::npos);
  EXPECT_NE(bad("[::1]").find("port"), std::string::npos);
  EXPECT_NE(bad("::1:8080").find("brackets"), std::string::npos);
  bad("[::1:8080");
  bad("[zz]:1");
  bad("127.0.0.1:65536");
  bad("127.0.0.1:-1");
  bad("127.0.0.1:80x");
  bad("127.0.0.1: 80");
  bad("127.1:80");
  bad("1.2.3.999:80");
  bad(":80");
  bad("exa mple:80");
  bad("");
}

}  // namespace
}  // namespace capture::net
