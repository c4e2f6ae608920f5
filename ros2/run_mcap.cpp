#include "ros2/run_mcap.h"

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <unistd.h>
#include <vector>

#include "ros2/mcap_writer.h"
#include "ros2/messages.h"
#include "ros2/robot_frames.h"
#include "scenario/scenario_io.h"

namespace capture::ros2 {

namespace {

namespace fs = std::filesystem;

/// The QoS a ROS 2 subscriber needs to match the topic, in rosbag2's
/// offered_qos_profiles form (one profile; enum numbers of rmw: history 1 keep
/// last, reliability 1 reliable, durability 1 transient local / 2 volatile,
/// liveliness 1 automatic; durations infinite).
std::string qos_yaml(bool transient_local, int depth) {
  const char* inf = "\n    sec: 2147483647\n    nsec: 4294967295";
  return std::string("- history: 1\n  depth: ") + std::to_string(depth) + "\n  reliability: 1\n  durability: " +
         (transient_local ? "1" : "2") + "\n  deadline:" + inf + "\n  lifespan:" + inf +
         "\n  liveliness: 1\n  liveliness_lease_duration:" + inf + "\n  avoid_ros_namespace_conventions: false\n";
}

/// A CSV with a header line and numeric rows.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  std::map<std::string, int> index;
};

bool parse_csv(const std::string& text, const std::string& expected_header, Csv& csv, std::string& error) {
  std::size_t pos = 0, line_no = 0;
  auto next_line = [&](std::string_view& line) {
    if (pos >= text.size()) return false;
    const std::size_t end = text.find('\n', pos);
    line = std::string_view(text).substr(pos, (end == std::string::npos ? text.size() : end) - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = end == std::string::npos ? text.size() : end + 1;
    ++line_no;
    return true;
  };
  std::string_view line;
  if (!next_line(line)) {
    error = "trajectory.csv: empty (no header line)";
    return false;
  }
  if (line != expected_header) {
    error = "trajectory.csv: the header is not the one of this scenario's robot (scenario.json): expected \"" +
            expected_header.substr(0, 80) + "...\"";
    return false;
  }
  for (std::size_t a = 0; a <= line.size();) {
    const std::size_t b = std::min(line.find(',', a), line.size());
    csv.columns.emplace_back(line.substr(a, b - a));
    a = b + 1;
  }
  for (std::size_t i = 0; i < csv.columns.size(); ++i) csv.index[csv.columns[i]] = static_cast<int>(i);
  while (next_line(line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    row.reserve(csv.columns.size());
    const char* p = line.data();
    const char* end = line.data() + line.size();
    while (true) {
      double v = 0;
      const auto r = std::from_chars(p, end, v);
      if (r.ec != std::errc() || (r.ptr != end && *r.ptr != ',')) {
        error = "trajectory.csv line " + std::to_string(line_no) + ", column " + std::to_string(row.size() + 1) +
                ": not a number";
        return false;
      }
      row.push_back(v);
      if (r.ptr == end) break;
      p = r.ptr + 1;
    }
    if (row.size() != csv.columns.size()) {
      error = "trajectory.csv line " + std::to_string(line_no) + ": " + std::to_string(row.size()) + " values, the header has " +
              std::to_string(csv.columns.size());
      return false;
    }
    csv.rows.push_back(std::move(row));
  }
  return true;
}

/// The top-level fields of a JSON object, in order, as text: strings
/// unescaped (\", \\, \/, \n, \t, \r, \b, \f, \uXXXX as UTF-8), everything else
/// as it appears with the whitespace outside strings removed.
bool flatten_json_object(const std::string& json, KeyValues& out, std::string& error) {
  std::size_t i = 0;
  auto ws = [&] {
    while (i < json.size() && (json[i] == ' ' || json[i] == '\n' || json[i] == '\t' || json[i] == '\r')) ++i;
  };
  auto fail = [&](const std::string& what) {
    error = "summary.json: " + what + " at byte " + std::to_string(i);
    return false;
  };
  auto read_string = [&](std::string& s) {
    if (i >= json.size() || json[i] != '"') return false;
    for (++i; i < json.size() && json[i] != '"'; ++i) {
      if (json[i] != '\\') {
        s += json[i];
        continue;
      }
      if (++i >= json.size()) return false;
      switch (json[i]) {
        case 'n': s += '\n'; break;
        case 't': s += '\t'; break;
        case 'r': s += '\r'; break;
        case 'b': s += '\b'; break;
        case 'f': s += '\f'; break;
        case 'u': {
          if (i + 4 >= json.size()) return false;
          unsigned cp = 0;
          const auto r = std::from_chars(json.data() + i + 1, json.data() + i + 5, cp, 16);
          if (r.ptr != json.data() + i + 5) return false;
          i += 4;
          if (cp < 0x80) {
            s += static_cast<char>(cp);
          } else if (cp < 0x800) {
            s += static_cast<char>(0xC0 | (cp >> 6));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          } else {  // surrogate pairs are kept as two 3-byte sequences (summary.json has none)
            s += static_cast<char>(0xE0 | (cp >> 12));
            s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          }
          break;
        }
        default: s += json[i];  // \" \\ \/
      }
    }
    if (i >= json.size()) return false;
    ++i;
    return true;
  };
  ws();
  if (i >= json.size() || json[i] != '{') return fail("not a JSON object");
  ++i;
  ws();
  if (i < json.size() && json[i] == '}') return true;
  while (true) {
    ws();
    std::string key, value;
    if (!read_string(key)) return fail("expected a field name");
    ws();
    if (i >= json.size() || json[i] != ':') return fail("expected ':'");
    ++i;
    ws();
    if (i < json.size() && json[i] == '"') {
      if (!read_string(value)) return fail("unterminated string");
    } else {  // a number, true/false/null, or an array / object copied compactly
      int depth = 0;
      while (i < json.size()) {
        const char c = json[i];
        if (depth == 0 && (c == ',' || c == '}')) break;
        if (c == '"') {  // a string inside an array or object: copied with its escapes
          const std::size_t start = i;
          std::string ignored;
          if (!read_string(ignored)) return fail("unterminated string");
          value.append(json, start, i - start);
          continue;
        }
        if (c == '[' || c == '{') ++depth;
        if (c == ']' || c == '}') --depth;
        if (c != ' ' && c != '\n' && c != '\t' && c != '\r') value += c;
        ++i;
      }
      if (value.empty() || depth != 0) return fail("bad value of \"" + key + "\"");
    }
    out.emplace_back(std::move(key), std::move(value));
    ws();
    if (i < json.size() && json[i] == ',') {
      ++i;
      continue;
    }
    if (i < json.size() && json[i] == '}') return true;
    return fail("expected ',' or '}'");
  }
}

Time stamp_of(std::uint64_t ns) { return time_from_ns(static_cast<std::int64_t>(ns)); }

Pose pose_of(const FramePose& f) {
  Pose p;
  p.position = {f.position[0], f.position[1], f.position[2]};
  p.orientation = {f.quat[1], f.quat[2], f.quat[3], f.quat[0]};
  return p;
}

TransformStamped transform_of(const Header& h, const std::string& child, const FramePose& f) {
  TransformStamped t;
  t.header = h;
  t.child_frame_id = child;
  t.transform.translation = {f.position[0], f.position[1], f.position[2]};
  t.transform.rotation = {f.quat[1], f.quat[2], f.quat[3], f.quat[0]};
  return t;
}

}  // namespace

bool run_mcap(const v1::Scenario& scenario, const std::string& trajectory_csv, const std::string& summary_json,
              std::string& mcap, std::string& error, McapStats* stats) {
  if (const auto errors = io::validate(scenario); !errors.empty()) {
    error = "scenario.json: " + errors.front().to_string();
    return false;
  }
  KeyValues summary;
  if (!flatten_json_object(summary_json, summary, error)) return false;

  const bool spatial = io::is_spatial(scenario);
  const bool pose_task = spatial && io::spatial_pose_columns(scenario);
  std::optional<spatial::SpatialScenario> ssc;
  std::optional<Scenario> psc;
  std::string urdf;
  int n = 0;
  try {
    if (spatial) {
      ssc = io::to_spatial(scenario);
      n = ssc->model.n;
      urdf = scenario.robot().urdf();
    } else {
      psc = io::to_core(scenario);
      n = psc->model.n();
      urdf = planar_urdf(psc->model, scenario.name().empty() ? "capture_planar" : scenario.name());
    }
  } catch (const std::exception& e) {
    error = std::string("scenario.json: ") + e.what();
    return false;
  }
  Csv csv;
  const bool grasp_columns = spatial && io::spatial_grasp_columns(scenario);
  if (!parse_csv(trajectory_csv, spatial ? io::spatial_csv_header(n, pose_task, grasp_columns) : io::csv_header(n), csv,
                 error))
    return false;
  auto col = [&](const std::string& name) { return csv.index.at(name); };

  RobotFrames frames = spatial ? RobotFrames(ssc->model) : RobotFrames(psc->model);
  McapWriter::Options options;
  // The file is 1.4 to 1.7 times the CSV (paper case 1.68, 7-DOF servicer 1.43): reserved once, with room.
  options.reserve = trajectory_csv.size() * 5 / 2 + urdf.size() + summary_json.size() + 65536;
  McapWriter w(options);
  // Metadata first: a reader finds them by the summary's Metadata Index.
  w.add_metadata("capture.summary", summary);
  w.add_metadata("capture.scenario", {{"name", scenario.name()}, {"scenario.json", io::message_json(scenario)}});

  auto schema = [&](const MessageType& t) { return w.add_schema(std::string(t.name), "ros2msg", t.schema); };
  const std::uint16_t s_string = schema(message_type<String>()), s_joint = schema(message_type<JointState>()),
                      s_pose = schema(message_type<PoseStamped>()), s_wrench = schema(message_type<WrenchStamped>()),
                      s_tf = schema(message_type<TFMessage>());
  const KeyValues qos_latched{{"offered_qos_profiles", qos_yaml(true, 1)}};
  const KeyValues qos{{"offered_qos_profiles", qos_yaml(false, 10)}};
  const std::uint16_t c_desc = w.add_channel(s_string, "/robot_description", "cdr", qos_latched);
  const std::uint16_t c_joint = w.add_channel(s_joint, "/joint_states", "cdr", qos);
  const std::uint16_t c_base = w.add_channel(s_pose, "/base_pose", "cdr", qos);
  const std::uint16_t c_ee = w.add_channel(s_pose, "/ee_pose", "cdr", qos);
  const std::uint16_t c_reaction = w.add_channel(s_wrench, "/reaction", "cdr", qos);
  const std::uint16_t c_tf = w.add_channel(s_tf, "/tf", "cdr", qos);

  std::vector<std::uint8_t> buf;
  encode(String{urdf}, buf);
  w.add_message(c_desc, 0, 0, buf);
  std::size_t messages = 1;

  // Column indexes.
  const int it = col("t");
  std::vector<int> iq, idq, itau;
  for (int j = 1; j <= n; ++j) {
    iq.push_back(col("q" + std::to_string(j)));
    idq.push_back(col("dq" + std::to_string(j)));
    itau.push_back(col("tau" + std::to_string(j)));
  }
  JointState js;
  js.name = frames.joint_names();
  js.position.resize(static_cast<std::size_t>(n));
  js.velocity.resize(static_cast<std::size_t>(n));
  js.effort.resize(static_cast<std::size_t>(n));
  std::vector<FramePose> poses;
  TFMessage tf;
  VecX pos(3 + n);
  spatial::VecQ q(spatial ? 7 + n : 7);

  std::uint32_t seq = 0;
  for (const auto& row : csv.rows) {
    const double t = row[static_cast<std::size_t>(it)];
    if (!(t >= 0) || t > 2e9) {
      error = "trajectory.csv row " + std::to_string(seq + 1) + ": t = " + std::to_string(t) + " s is not in [0, 2e9]";
      return false;
    }
    const std::uint64_t ns = static_cast<std::uint64_t>(ns_from_seconds(t));
    const Header world{stamp_of(ns), frames.parent_frame()};
    auto v = [&](const char* name) { return row[static_cast<std::size_t>(col(name))]; };
    for (int j = 0; j < n; ++j) {
      js.position[static_cast<std::size_t>(j)] = row[static_cast<std::size_t>(iq[static_cast<std::size_t>(j)])];
      js.velocity[static_cast<std::size_t>(j)] = row[static_cast<std::size_t>(idq[static_cast<std::size_t>(j)])];
      js.effort[static_cast<std::size_t>(j)] = row[static_cast<std::size_t>(itau[static_cast<std::size_t>(j)])];
    }
    js.header = {stamp_of(ns), ""};

    PoseStamped base{world, {}}, ee{world, {}};
    WrenchStamped reaction{{stamp_of(ns), frames.base_com_frame()}, {}};
    if (!spatial) {
      pos[0] = v("base_x"), pos[1] = v("base_y"), pos[2] = v("base_theta");
      for (int j = 0; j < n; ++j) pos[3 + j] = js.position[static_cast<std::size_t>(j)];
      frames.planar_poses(pos, Vector2d(v("target_x"), v("target_y")), poses);
      base.pose = pose_of(poses[static_cast<std::size_t>(frames.base_index())]);
      ee.pose = pose_of(poses[static_cast<std::size_t>(frames.end_effector_index())]);
      ee.pose.position = {v("ee_x"), v("ee_y"), 0.0};
      reaction.wrench.force = {v("reaction_fx"), v("reaction_fy"), 0.0};
      reaction.wrench.torque = {0.0, 0.0, v("reaction_torque")};
    } else {
      q.head<3>() = Eigen::Vector3d(v("base_x"), v("base_y"), v("base_z"));
      q.segment<4>(3) = Eigen::Vector4d(v("base_qw"), v("base_qx"), v("base_qy"), v("base_qz"));
      for (int j = 0; j < n; ++j) q[7 + j] = js.position[static_cast<std::size_t>(j)];
      const Eigen::Vector4d target_quat =
          pose_task ? Eigen::Vector4d(v("target_qw"), v("target_qx"), v("target_qy"), v("target_qz"))
                    : Eigen::Vector4d(1, 0, 0, 0);
      frames.spatial_poses(q, Eigen::Vector3d(v("target_x"), v("target_y"), v("target_z")), target_quat, poses);
      base.pose.position = {q[0], q[1], q[2]};
      base.pose.orientation = {q[4], q[5], q[6], q[3]};
      if (pose_task) {
        ee.pose.orientation = {v("ee_qx"), v("ee_qy"), v("ee_qz"), v("ee_qw")};
      } else {
        const FramePose f = frames.frame_point_pose(ssc->ee_frame, ssc->ee_offset, ssc->ee_rotation);
        ee.pose.orientation = pose_of(f).orientation;
      }
      ee.pose.position = {v("ee_x"), v("ee_y"), v("ee_z")};
      reaction.wrench.force = {v("reaction_fx"), v("reaction_fy"), v("reaction_fz")};
      reaction.wrench.torque = {v("reaction_tx"), v("reaction_ty"), v("reaction_tz")};
    }
    tf.transforms.clear();
    for (std::size_t f = 0; f < poses.size(); ++f) tf.transforms.push_back(transform_of(world, frames.frame_ids()[f], poses[f]));
    tf.transforms.push_back(transform_of(world, frames.base_com_frame(), frames.base_com_pose()));

    encode(js, buf);
    w.add_message(c_joint, seq, ns, buf);
    encode(base, buf);
    w.add_message(c_base, seq, ns, buf);
    encode(ee, buf);
    w.add_message(c_ee, seq, ns, buf);
    encode(reaction, buf);
    w.add_message(c_reaction, seq, ns, buf);
    encode(tf, buf);
    w.add_message(c_tf, seq, ns, buf);
    messages += 5;
    ++seq;
  }
  w.finish();
  mcap = w.take();
  if (stats) *stats = {mcap.size(), csv.rows.size(), messages};
  return true;
}

bool check_mcap_path(const std::string& mcap_path, std::string& error) {
  if (mcap_path.empty()) {
    error = "--mcap: empty path";
    return false;
  }
  std::error_code ec;
  const fs::path p(mcap_path);
  if (fs::is_directory(p, ec)) {
    error = "--mcap " + mcap_path + ": is a folder, not a file";
    return false;
  }
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) {
    error = "--mcap " + mcap_path + ": the folder " + dir.string() + " does not exist";
    return false;
  }
  if (::access(dir.c_str(), W_OK) != 0 || (fs::exists(p, ec) && ::access(p.c_str(), W_OK) != 0)) {
    error = "--mcap " + mcap_path + ": not writable (permission denied)";
    return false;
  }
  return true;
}

bool write_run_mcap(const std::string& result_dir, const std::string& mcap_path, std::string& error, McapStats* stats) {
  const fs::path dir(result_dir);
  std::string scenario_text, csv, summary;
  if (!io::read_file((dir / "scenario.json").string(), scenario_text, error) ||
      !io::read_file((dir / "trajectory.csv").string(), csv, error, io::kMaxResultFileBytes) ||
      !io::read_file((dir / "summary.json").string(), summary, error))
    return false;
  v1::Scenario sc;
  if (io::FieldError fe; !io::parse_scenario_json(scenario_text, sc, fe)) {
    error = "scenario.json: " + fe.to_string();
    return false;
  }
  std::string bytes;
  if (!run_mcap(sc, csv, summary, bytes, error, stats)) return false;
  // Written beside the target and renamed over it: a failed write leaves no half file.
  const std::string tmp = mcap_path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    error = "--mcap " + mcap_path + ": cannot create " + tmp;
    return false;
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !written) {
    std::remove(tmp.c_str());
    error = "--mcap " + mcap_path + ": write failed (disk full?)";
    return false;
  }
  std::error_code ec;
  fs::rename(tmp, mcap_path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    error = "--mcap " + mcap_path + ": " + ec.message();
    return false;
  }
  return true;
}

}  // namespace capture::ros2
