// ros2/messages.h (CDR, schemas), ros2/mcap_writer.h (MCAP records, CRCs)
// and ros2/run_mcap.h (a run's files as MCAP):
// - the CDR of small messages against bytes computed by hand (alignment from
//   the byte after the encapsulation header, NUL-terminated strings, 8-byte
//   padding before a float64 only when an element follows);
// - the ros2msg schemas: dependencies once each, with the MCAP separators;
// - CRC32 against zlib's; the record layout walked by a parser written here
//   from the specification: magic, Header, Metadata, Chunks with their
//   Message Indexes (offsets pointing at the messages), Data End with the data
//   section's CRC, the summary groups and Summary Offsets, the Footer's
//   summary CRC; Statistics; the same calls give the same bytes;
// - run_mcap refuses a CSV that is not the scenario's (naming the file and the
//   line) and gives the same bytes twice.
// The npm reader (tests/mcap/check.mjs) judges whole runs' files independently.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>
#include <map>
#include <random>

#include "ros2/mcap_writer.h"
#include "ros2/messages.h"
#include "ros2/run_mcap.h"
#include "scenario/scenario_io.h"

namespace capture::ros2 {
namespace {

using Bytes = std::vector<std::uint8_t>;

TEST(Cdr, JointStateBytesComputedByHand) {
  JointState js;
  js.header.stamp = {1, 2};
  js.header.frame_id = "w";
  js.name = {"abcde"};
  js.position = {0.5};
  js.velocity = {-2.0};
  Bytes b;
  encode(js, b);
  const Bytes expected = {
      0x00, 0x01, 0x00, 0x00,                          // encapsulation: CDR_LE
      0x01, 0x00, 0x00, 0x00,                          // 0  stamp.sec
      0x02, 0x00, 0x00, 0x00,                          // 4  stamp.nanosec
      0x02, 0x00, 0x00, 0x00, 'w', 0x00,               // 8  frame_id "w" (length with NUL)
      0x00, 0x00,                                      // 14 pad to 4
      0x01, 0x00, 0x00, 0x00,                          // 16 name: 1 element
      0x06, 0x00, 0x00, 0x00, 'a', 'b', 'c', 'd', 'e', 0x00,  // 20 "abcde"
      0x00, 0x00,                                      // 30 pad to 4
      0x01, 0x00, 0x00, 0x00,                          // 32 position: 1 element
      0x00, 0x00, 0x00, 0x00,                          // 36 pad to 8
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE0, 0x3F,  // 40 0.5
      0x01, 0x00, 0x00, 0x00,                          // 48 velocity: 1 element
      0x00, 0x00, 0x00, 0x00,                          // 52 pad to 8
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xC0,  // 56 -2.0
      0x00, 0x00, 0x00, 0x00,                          // 64 effort: empty, no padding
  };
  EXPECT_EQ(b, expected);
}

TEST(Cdr, StringPoseAndTfBytes) {
  Bytes b;
  encode(String{"hi"}, b);
  EXPECT_EQ(b, (Bytes{0, 1, 0, 0, 3, 0, 0, 0, 'h', 'i', 0}));

  PoseStamped p;
  p.header.stamp = {0, 5};
  p.header.frame_id = "";  // length 1 (the NUL): ends at 9, padded to 16 for the first float64
  p.pose.position = {1.0, 0, 0};
  encode(p, b);
  ASSERT_EQ(b.size(), 4u + 16u + 7 * 8u);
  EXPECT_EQ(b[4 + 8], 1);  // frame_id length
  EXPECT_EQ(b[4 + 12], 0);  // its NUL
  double x, w;
  std::memcpy(&x, &b[4 + 16], 8);
  std::memcpy(&w, &b[4 + 16 + 6 * 8], 8);
  EXPECT_EQ(x, 1.0);
  EXPECT_EQ(w, 1.0);  // Quaternion defaults to the identity

  TFMessage tf;
  tf.transforms.resize(2);
  tf.transforms[0].child_frame_id = "a";
  tf.transforms[1].child_frame_id = "bb";
  encode(tf, b);
  // count -> 4 | stamp -> 12 | frame_id "" (length, NUL) -> 17 | child "a": pad 20, length 24, "a\0" 26
  // | pad to 32, 7 float64 -> 88 | stamp -> 96 | frame_id -> 101 | child "bb": pad 104, length 108, "bb\0" 111
  // | pad to 112, 7 float64 -> 168
  ASSERT_EQ(b.size(), 4u + 168u);
  EXPECT_EQ(b[4 + 20], 2);    // "a": length 2
  EXPECT_EQ(b[4 + 104], 3);   // "bb": length 3
  double first_w, second_x;
  std::memcpy(&first_w, &b[4 + 32 + 6 * 8], 8);
  std::memcpy(&second_x, &b[4 + 112], 8);
  EXPECT_EQ(first_w, 1.0);
  EXPECT_EQ(second_x, 0.0);
}

TEST(Cdr, TimeFromNanoseconds) {
  EXPECT_EQ(time_from_ns(1'500'000'000).sec, 1);
  EXPECT_EQ(time_from_ns(1'500'000'000).nanosec, 500'000'000u);
  EXPECT_EQ(ns_from_seconds(0.005), 5'000'000);
  EXPECT_EQ(ns_from_seconds(6.985), 6'985'000'000);
}

TEST(Schemas, Ros2msgTextsWithEveryDependencyOnce) {
  const std::string sep = std::string(80, '=') + "\n";
  const MessageType& tf = message_type<TFMessage>();
  EXPECT_EQ(tf.name, "tf2_msgs/msg/TFMessage");
  EXPECT_EQ(tf.dds_name, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_EQ(tf.schema,
            "geometry_msgs/TransformStamped[] transforms\n" + sep + "MSG: geometry_msgs/TransformStamped\n" +
                "std_msgs/Header header\nstring child_frame_id\nTransform transform\n" + sep + "MSG: std_msgs/Header\n" +
                "builtin_interfaces/Time stamp\nstring frame_id\n" + sep + "MSG: builtin_interfaces/Time\n" +
                "int32 sec\nuint32 nanosec\n" + sep + "MSG: geometry_msgs/Transform\n" +
                "Vector3 translation\nQuaternion rotation\n" + sep + "MSG: geometry_msgs/Vector3\n" +
                "float64 x\nfloat64 y\nfloat64 z\n" + sep + "MSG: geometry_msgs/Quaternion\n" +
                "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n");
  const std::string& js = message_type<JointState>().schema;
  EXPECT_EQ(js.find("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"), 0u);
  EXPECT_EQ(js.find("seq"), std::string::npos);  // ROS 2's Header has no seq
  // WrenchStamped: Vector3 appears once although Wrench uses it twice.
  const std::string& ws = message_type<WrenchStamped>().schema;
  std::size_t count = 0;
  for (std::size_t p = ws.find("MSG: geometry_msgs/Vector3"); p != std::string::npos; p = ws.find("MSG: geometry_msgs/Vector3", p + 1)) ++count;
  EXPECT_EQ(count, 1u);
  EXPECT_EQ(message_type<String>().schema, "string data\n");
  EXPECT_EQ(message_type<PoseStamped>().dds_name, "geometry_msgs::msg::dds_::PoseStamped_");
}

TEST(Crc32, MatchesZlib) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
  std::mt19937 rng(1);
  std::string data(10000, '\0');
  for (char& c : data) c = static_cast<char>(rng());
  const auto* p = reinterpret_cast<const Bytef*>(data.data());
  EXPECT_EQ(crc32(data.data(), data.size()), ::crc32(0L, p, static_cast<uInt>(data.size())));
  EXPECT_EQ(crc32(data.data() + 3000, 7000, crc32(data.data(), 3000)), ::crc32(0L, p, static_cast<uInt>(data.size())));
}

// ---- an MCAP parser written from the specification, for the layout test

std::uint64_t le(const std::string& b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(b[at + static_cast<std::size_t>(i)]);
  return v;
}
std::uint32_t zcrc(const std::string& b, std::size_t from, std::size_t to) {
  return static_cast<std::uint32_t>(::crc32(0L, reinterpret_cast<const Bytef*>(b.data() + from), static_cast<uInt>(to - from)));
}
std::string lstr(const std::string& b, std::size_t& at) {
  const std::size_t n = le(b, at, 4);
  std::string s = b.substr(at + 4, n);
  at += 4 + n;
  return s;
}

struct Record {
  std::uint8_t op;
  std::size_t start;    // opcode byte
  std::size_t content;  // first content byte
  std::size_t length;   // content length
};

std::vector<Record> records(const std::string& b, std::size_t from, std::size_t to) {
  std::vector<Record> r;
  for (std::size_t at = from; at < to;) {
    Record x{static_cast<std::uint8_t>(b[at]), at, at + 9, le(b, at + 1, 8)};
    r.push_back(x);
    at = x.content + x.length;
  }
  return r;
}

std::string sample_file(std::size_t chunk_size) {
  McapWriter::Options o;
  o.chunk_size = chunk_size;
  McapWriter w(o);
  w.add_metadata("capture.summary", {{"outcome", "COMPLETED"}, {"held", "true"}});
  const auto s = w.add_schema("std_msgs/msg/String", "ros2msg", "string data\n");
  const auto a = w.add_channel(s, "/a", "cdr", {{"offered_qos_profiles", "- depth: 1\n"}});
  const auto c = w.add_channel(s, "/c", "cdr");
  Bytes m;
  for (std::uint32_t i = 0; i < 50; ++i) {
    encode(String{std::string(i, 'x')}, m);
    w.add_message(a, i, 1000u * i, m);
    if (i % 2 == 0) w.add_message(c, i, 1000u * i + 1, m);
  }
  return w.finish();
}

TEST(McapWriter, RecordLayoutIndexesAndCrcsFollowTheSpecification) {
  const std::string b = sample_file(512);  // small chunks: several of them
  ASSERT_GT(b.size(), 16u);
  EXPECT_EQ(b.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
  EXPECT_EQ(b.substr(b.size() - 8), std::string("\x89MCAP0\r\n", 8));
  // Footer: the last record before the magic, 20 bytes of content.
  const std::size_t footer = b.size() - 8 - 29;
  ASSERT_EQ(static_cast<std::uint8_t>(b[footer]), 0x02);
  ASSERT_EQ(le(b, footer + 1, 8), 20u);
  const std::size_t summary_start = le(b, footer + 9, 8), summary_offset_start = le(b, footer + 17, 8);
  EXPECT_EQ(le(b, footer + 25, 4), zcrc(b, summary_start, footer + 25));

  const auto all = records(b, 8, footer);
  ASSERT_EQ(all.front().op, 0x01);  // Header: profile, library
  std::size_t at = all.front().content;
  EXPECT_EQ(lstr(b, at), "ros2");
  EXPECT_FALSE(lstr(b, at).empty());
  // Data End: the CRC of every byte before it.
  std::size_t data_end = 0;
  for (const auto& r : all)
    if (r.op == 0x0F) data_end = r.start;
  ASSERT_GT(data_end, 0u);
  EXPECT_EQ(le(b, data_end + 9, 4), zcrc(b, 0, data_end));
  EXPECT_EQ(summary_start, data_end + 13);

  // Data section: Metadata, then Chunks, each followed by its Message Indexes.
  std::map<std::uint64_t, Record> by_start;
  for (const auto& r : all) by_start[r.start] = r;
  int chunks = 0, metadata = 0;
  std::map<std::uint16_t, int> messages_seen;
  for (const auto& r : all) {
    if (r.start >= data_end) break;
    if (r.op == 0x0C) ++metadata;
    if (r.op != 0x06) continue;
    ++chunks;
    std::size_t c = r.content;
    const std::uint64_t t0 = le(b, c, 8), t1 = le(b, c + 8, 8), size = le(b, c + 16, 8);
    const std::uint32_t crc = static_cast<std::uint32_t>(le(b, c + 24, 4));
    c += 28;
    EXPECT_EQ(lstr(b, c), "");  // uncompressed
    ASSERT_EQ(le(b, c, 8), size);
    const std::size_t recs = c + 8;
    EXPECT_EQ(crc, zcrc(b, recs, recs + size));
    std::uint64_t lo = ~0ull, hi = 0;
    for (const auto& m : records(b, recs, recs + size)) {
      EXPECT_TRUE(m.op == 0x03 || m.op == 0x04 || m.op == 0x05) << int(m.op);
      if (m.op != 0x05) continue;
      const std::uint64_t t = le(b, m.content + 6, 8);
      lo = std::min(lo, t), hi = std::max(hi, t);
      EXPECT_EQ(le(b, m.content + 14, 8), t);  // publish_time = log_time
      ++messages_seen[static_cast<std::uint16_t>(le(b, m.content, 2))];
    }
    EXPECT_EQ(t0, lo);
    EXPECT_EQ(t1, hi);
    // The Message Indexes after the chunk point at its messages.
    for (std::size_t k = r.content + r.length; k < data_end && static_cast<std::uint8_t>(b[k]) == 0x07;) {
      const Record mi = by_start.at(k);
      const std::uint16_t ch = static_cast<std::uint16_t>(le(b, mi.content, 2));
      const std::size_t n = le(b, mi.content + 2, 4) / 16;
      for (std::size_t e = 0; e < n; ++e) {
        const std::uint64_t t = le(b, mi.content + 6 + 16 * e, 8), off = le(b, mi.content + 14 + 16 * e, 8);
        ASSERT_EQ(static_cast<std::uint8_t>(b[recs + off]), 0x05);
        EXPECT_EQ(le(b, recs + off + 9, 2), ch);
        EXPECT_EQ(le(b, recs + off + 9 + 6, 8), t);
      }
      k = mi.content + mi.length;
    }
  }
  EXPECT_GE(chunks, 3);
  EXPECT_EQ(metadata, 1);
  EXPECT_EQ(messages_seen[0], 50);
  EXPECT_EQ(messages_seen[1], 25);

  // Summary: groups by opcode, each named by a Summary Offset; Statistics; Chunk Indexes at the chunks.
  std::map<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>> groups;
  for (const auto& r : records(b, summary_offset_start, footer)) {
    ASSERT_EQ(r.op, 0x0E);
    groups[static_cast<std::uint8_t>(b[r.content])] = {le(b, r.content + 1, 8), le(b, r.content + 9, 8)};
  }
  for (const std::uint8_t op : {0x03, 0x04, 0x0B, 0x0D, 0x08}) {
    ASSERT_TRUE(groups.count(op)) << int(op);
    for (const auto& r : records(b, groups[op].first, groups[op].first + groups[op].second)) EXPECT_EQ(r.op, op);
  }
  EXPECT_EQ(groups[0x03].first, summary_start);
  const Record stats = by_start.at(groups[0x0B].first);
  EXPECT_EQ(le(b, stats.content, 8), 75u);      // messages
  EXPECT_EQ(le(b, stats.content + 8, 2), 1u);   // schemas
  EXPECT_EQ(le(b, stats.content + 10, 4), 2u);  // channels
  EXPECT_EQ(le(b, stats.content + 18, 4), 1u);  // metadata
  EXPECT_EQ(le(b, stats.content + 22, 4), static_cast<std::uint64_t>(chunks));
  EXPECT_EQ(le(b, stats.content + 26, 8), 0u);       // first log_time
  EXPECT_EQ(le(b, stats.content + 34, 8), 49000u);   // last
  int indexed = 0;
  for (const auto& r : records(b, groups[0x08].first, groups[0x08].first + groups[0x08].second)) {
    const std::uint64_t offset = le(b, r.content + 16, 8), length = le(b, r.content + 24, 8);
    ASSERT_EQ(static_cast<std::uint8_t>(b[offset]), 0x06);
    EXPECT_EQ(length, 9 + le(b, offset + 1, 8));
    ++indexed;
  }
  EXPECT_EQ(indexed, chunks);
  const Record mdi = by_start.at(groups[0x0D].first);
  EXPECT_EQ(static_cast<std::uint8_t>(b[le(b, mdi.content, 8)]), 0x0C);
}

TEST(McapWriter, SameCallsSameBytes) {
  EXPECT_EQ(sample_file(1 << 20), sample_file(1 << 20));
  EXPECT_NE(sample_file(512), sample_file(1 << 20));  // the chunking shows in the bytes, so the test can tell
}

TEST(RunMcap, RefusesACsvThatIsNotTheScenariosAndIsDeterministic) {
  v1::Scenario sc;
  std::string err;
  ASSERT_TRUE(io::load_scenario_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", sc, err)) << err;
  std::string row = "0";
  for (int i = 1; i < 27 + 4 * 3; ++i) row += ",0.25";
  const std::string csv = io::csv_header(3) + "\n" + row + "\n" + row + "\n";
  const std::string summary = "{\n \"outcome\": \"COMPLETED\",\n \"max_abs_dq\": [\n  1,\n  2\n ],\n \"held\": true\n}\n";
  std::string a, b;
  McapStats st;
  ASSERT_TRUE(run_mcap(sc, csv, summary, a, err, &st)) << err;
  EXPECT_EQ(st.rows, 2u);
  EXPECT_EQ(st.messages, 11u);
  EXPECT_EQ(st.bytes, a.size());
  ASSERT_TRUE(run_mcap(sc, csv, summary, b, err));
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find("max_abs_dq"), std::string::npos);
  EXPECT_NE(a.find("[1,2]"), std::string::npos);  // arrays kept as compact JSON

  EXPECT_FALSE(run_mcap(sc, io::csv_header(2) + "\n", summary, a, err));
  EXPECT_NE(err.find("trajectory.csv: the header"), std::string::npos) << err;
  EXPECT_FALSE(run_mcap(sc, io::csv_header(3) + "\n" + row + "\n0,x\n", summary, a, err));
  EXPECT_NE(err.find("trajectory.csv line 3, column 2: not a number"), std::string::npos) << err;
  EXPECT_FALSE(run_mcap(sc, csv, "[1]", a, err));
  EXPECT_NE(err.find("summary.json"), std::string::npos) << err;
  EXPECT_FALSE(check_mcap_path("/nonexistent-folder/run.mcap", err));
  EXPECT_NE(err.find("--mcap /nonexistent-folder/run.mcap: the folder /nonexistent-folder does not exist"), std::string::npos) << err;
  EXPECT_FALSE(check_mcap_path(CAPTURE_SOURCE_DIR, err));
  EXPECT_NE(err.find("is a folder"), std::string::npos) << err;
}

}  // namespace
}  // namespace capture::ros2
