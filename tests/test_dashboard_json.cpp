// client/dashboard/view_json: what pages receive is JSON whose strings are
// text: nothing in it can close a <script> or start markup.
#include <gtest/gtest.h>

#include <limits>

#include "client/dashboard/view_json.h"

namespace capture::dashboard {
namespace {

TEST(DashboardJson, StringsAreEscapedForJsonAndHtml) {
  EXPECT_EQ(json_string("plain"), "\"plain\"");
  EXPECT_EQ(json_string("<img src=x onerror=\"a()\">"), "\"\\u003cimg src=x onerror=\\\"a()\\\"\\u003e\"");
  EXPECT_EQ(json_string("a&b\\"), "\"a\\u0026b\\\\\"");
  EXPECT_EQ(json_string(std::string("\n\x01\x7f", 3)), "\"\\u000a\\u0001\\u007f\"");
  EXPECT_EQ(json_string("\xe2\x80\xa8"), "\"\\u2028\"");          // ends a JS string literal
  EXPECT_EQ(json_string("caf\xc3\xa9"), "\"caf\xc3\xa9\"");       // UTF-8 kept
  EXPECT_EQ(json_string("\xff\xc3"), "\"\\ufffd\\ufffd\"");       // not UTF-8: replaced
  EXPECT_EQ(json_string("\xc0\xaf"), "\"\\ufffd\\ufffd\"");       // overlong '/'
  EXPECT_EQ(json_string("\xed\xa0\x80"), "\"\\ufffd\\ufffd\\ufffd\"");  // a surrogate
}

TEST(DashboardJson, EveryStringFieldIsEscaped) {
  // update_json once gave state and kind, and esc() turned control characters into spaces but left '<' raw.
  RunSummary r;
  r.id = "</script><script>x()</script>";
  r.scenario = r.state = r.failure = r.id;
  const std::string u = update_json(r, r.id);
  EXPECT_EQ(u.find('<'), std::string::npos) << u;
  Sample s;
  s.id = s.phase = r.id;
  s.t_s = std::numeric_limits<double>::infinity();
  const std::string j = sample_json(s);
  EXPECT_EQ(j.find('<'), std::string::npos) << j;
  EXPECT_NE(j.find("\"t\":null"), std::string::npos) << j;
  const std::string all = run_json(r.id, geometry_json(1, 2, {0.5}), u, j, {{1, 2, 3, 4, 5}});
  EXPECT_EQ(all.find('<'), std::string::npos) << all;
  EXPECT_NE(all.find("\"history\":[[1,2,3,4,5]]"), std::string::npos) << all;
}

TEST(DashboardJson, UpdateSaysHeldOrLost) {  // issue 13 item 1
  RunSummary r;
  r.captured = true;
  r.capture_lost_time_s = 3.251;
  const std::string u = update_json(r, "done");
  EXPECT_NE(u.find("\"held\":false,\"capture_lost_time\":3.251"), std::string::npos) << u;
  r.held = true;
  r.capture_lost_time_s = 0;
  EXPECT_NE(update_json(r, "done").find("\"held\":true"), std::string::npos);
}

}  // namespace
}  // namespace capture::dashboard
