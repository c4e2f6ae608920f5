// The live stream's type evolution (proto/capture/v1/run_state.idl,
// "Evolution rule"). The server's DDS publisher (capture_server_lib, built on
// the new IDL) writes; readers are
//   - dds_legacy_reader (tests/legacy/legacy_reader.cpp), a separate process
//     built on the v1.0 IDL only (tests/legacy/run_state_v1_0.idl): it still
//     reads planar samples field for field, and spatial samples as their xy
//     projection with no joints;
//   - a reader in this process on the new IDL: a spatial sample's v1.1 members
//     and its RunFrames arrive intact, and a v1.0 writer's sample reads as
//     planar (spatial false, the appended members empty).
// Expected values come from the sample the test builds, never from to_dds.
// Loopback only (dds/live.cpp default_config, deploy/cyclonedds-loopback.xml);
// every wait is bounded.
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dds/live.h"
#include "scenario/scenario_io.h"
#include "server/publisher.h"
#include "tests/csv_rows.h"
#include "tests/run_binary.h"
#include "tests/server_process.h"
#include "urdf/urdf_loader.h"

namespace capture {
namespace {

constexpr int kDomain = 197;  // not used by the other DDS tests (41..90)
const std::string kConfig = std::string(CAPTURE_SOURCE_DIR) + "/deploy/cyclonedds-loopback.xml";

using Fields = std::map<std::string, std::vector<double>>;

/// One line of dds_legacy_reader: "run_id=X key=a,b,c ...".
std::map<std::string, Fields> parse(const std::string& out) {
  std::map<std::string, Fields> by_run;
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string w, run;
    Fields f;
    while (words >> w) {
      const auto eq = w.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = w.substr(0, eq), val = w.substr(eq + 1);
      if (key == "run_id") {
        run = val;
        continue;
      }
      std::vector<double>& v = f[key];
      std::istringstream vs(val);
      std::string item;
      while (std::getline(vs, item, ',')) v.push_back(std::strtod(item.c_str(), nullptr));
    }
    if (!run.empty()) by_run[run] = f;
  }
  return by_run;
}

/// A planar sample with a distinct value in every field.
Sample planar_sample() {
  Sample s;
  s.t = 2.125;
  s.q.resize(3);
  s.dq.resize(3);
  s.ddq.resize(3);
  s.tau.resize(3);
  for (int i = 0; i < 3; ++i) {
    s.base_pose[i] = 0.11 + i;
    s.base_velocity[i] = -0.21 - i;
    s.base_acceleration[i] = 0.31 + i;
    s.reaction[i] = -0.41 * (i + 1);
    s.q[i] = 0.5 + 0.1 * i;
    s.dq[i] = -0.6 - 0.1 * i;
    s.ddq[i] = 0.7 + 0.1 * i;
    s.tau[i] = -0.8 - 0.1 * i;
  }
  s.ee_position = {1.01, 1.02};
  s.ee_velocity = {-1.03, 1.04};
  s.target_position = {1.05, -1.06};
  s.target_velocity = {1.07, 1.08};
  s.s = 0.333;
  s.ds = 0.444;
  s.dds = -0.555;
  s.err_pos = 0.0123;
  s.err_vel = 0.0456;
  s.phase = Phase::kHold;
  s.reaction_torque_peak = 0.987;
  return s;
}

constexpr double kYaw = 0.7, kPitch = -0.3, kRoll = 0.2;  // [rad] the spatial sample's base attitude (ZYX)

/// A spatial sample of a 64-joint robot (core's cap, beyond the v1.0 bound of 12).
spatial::SpatialSample spatial_sample() {
  spatial::SpatialSample s;
  s.t = 3.75;
  s.base_position = {0.1, -0.2, 0.3};
  const Eigen::Quaterniond qb = Eigen::AngleAxisd(kYaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(kPitch, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(kRoll, Eigen::Vector3d::UnitX());
  s.base_quat = {qb.w(), qb.x(), qb.y(), qb.z()};
  s.base_velocity = {0.01, 0.02, -0.03};
  s.base_omega = {-0.04, 0.05, 0.06};
  s.base_acceleration = {0.07, -0.08, 0.09};
  s.base_alpha = {0.10, 0.11, -0.12};
  const int n = spatial::kMaxJoints;
  s.q.resize(n);
  s.dq.resize(n);
  s.ddq.resize(n);
  s.tau.resize(n);
  for (int i = 0; i < n; ++i) {
    s.q[i] = 0.01 * i;
    s.dq[i] = -0.02 * i;
    s.ddq[i] = 0.03 * i + 1;
    s.tau[i] = -0.04 * i - 1;
  }
  s.ee_position = {1.1, 1.2, 1.3};
  s.ee_velocity = {-1.4, 1.5, 1.6};
  s.target_position = {2.1, 2.2, -2.3};
  s.target_velocity = {2.4, -2.5, 2.6};
  s.reaction_force = {3.1, -3.2, 3.3};
  s.reaction_moment = {-4.1, 4.2, 4.3};
  s.s = 0.25;
  s.ds = 0.5;
  s.dds = -0.75;
  s.err_pos = 0.031;
  s.err_vel = 0.042;
  s.err_rot = 0.053;
  s.err_wrot = 0.064;
  return s;
}

constexpr double kPeak = 6.5;  // [N m] the reaction_torque_peak passed with the spatial sample

/// A chain of 65 bodies (the base and 64 joints).
server::LinkFrames chain_frames() {
  server::LinkFrames f;
  f.count = server::LinkFrames::kMax;
  for (int i = 0; i < f.count; ++i) {
    f.position[i] = {0.1 * i, -0.05 * i, 0.02 * i + 1};
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.03 * i, Eigen::Vector3d(1, 2, 3).normalized()));
    f.quat[i] = {q.w(), q.x(), q.y(), q.z()};
    f.parent[i] = static_cast<std::int16_t>(i - 1);
  }
  return f;
}

std::unique_ptr<server::LivePublisher> publisher() {
  server::DdsOptions o;  // as capture-server: best-effort RunState, the loopback default config
  o.domain = kDomain;
  std::string err;
  auto p = server::make_dds_publisher(o, err);
  EXPECT_TRUE(p) << err;
  return p;
}

void expect_seq(const std::vector<double>& got, const std::vector<double>& want, const char* name) {
  ASSERT_EQ(got.size(), want.size()) << name;
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(got[i], want[i]) << name << "[" << i << "]";
}

TEST(DdsEvolution, LegacyReaderReadsPlanarFieldsIntactAndSpatialAsProjection) {
  auto pub = publisher();
  ASSERT_TRUE(pub);
  const Sample ps = planar_sample();
  const spatial::SpatialSample ss = spatial_sample();
  const server::LinkFrames frames = chain_frames();

  const auto work = std::filesystem::temp_directory_path() / ("dds_evolution_" + std::to_string(getpid()));
  std::filesystem::create_directories(work);
  std::atomic<bool> done{false};
  test::Ran ran;
  std::thread reader([&] {
    ran = test::run_binary(
        {LEGACY_READER_BIN, "read", std::to_string(kDomain), kConfig, "20", "evo-planar", "evo-spatial"}, work, 30);
    done = true;
  });
  // Discovery takes a moment and RunState is best-effort: publish until the old reader has both.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!done && std::chrono::steady_clock::now() < until) {
    pub->publish_state("evo-planar", ps);
    pub->publish_spatial_state("evo-spatial", ss, Phase::kApproach, kPeak, frames);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  reader.join();
  std::filesystem::remove_all(work);
  ASSERT_EQ(ran.rc, 0) << "the v1.0 reader did not receive both runs: " << ran.err;
  const auto got = parse(ran.out);
  ASSERT_EQ(got.count("evo-planar"), 1u) << ran.out;
  ASSERT_EQ(got.count("evo-spatial"), 1u) << ran.out;

  // Planar: every v1.0 field as published.
  const Fields& p = got.at("evo-planar");
  expect_seq(p.at("t"), {ps.t}, "t");
  expect_seq(p.at("base_pose"), {ps.base_pose[0], ps.base_pose[1], ps.base_pose[2]}, "base_pose");
  expect_seq(p.at("base_velocity"), {ps.base_velocity[0], ps.base_velocity[1], ps.base_velocity[2]}, "base_velocity");
  expect_seq(p.at("base_acceleration"), {ps.base_acceleration[0], ps.base_acceleration[1], ps.base_acceleration[2]},
             "base_acceleration");
  expect_seq(p.at("q"), {ps.q[0], ps.q[1], ps.q[2]}, "q");
  expect_seq(p.at("dq"), {ps.dq[0], ps.dq[1], ps.dq[2]}, "dq");
  expect_seq(p.at("ddq"), {ps.ddq[0], ps.ddq[1], ps.ddq[2]}, "ddq");
  expect_seq(p.at("tau"), {ps.tau[0], ps.tau[1], ps.tau[2]}, "tau");
  expect_seq(p.at("ee_position"), {ps.ee_position[0], ps.ee_position[1]}, "ee_position");
  expect_seq(p.at("ee_velocity"), {ps.ee_velocity[0], ps.ee_velocity[1]}, "ee_velocity");
  expect_seq(p.at("target_position"), {ps.target_position[0], ps.target_position[1]}, "target_position");
  expect_seq(p.at("target_velocity"), {ps.target_velocity[0], ps.target_velocity[1]}, "target_velocity");
  expect_seq(p.at("reaction"), {ps.reaction[0], ps.reaction[1], ps.reaction[2]}, "reaction");
  expect_seq(p.at("s"), {ps.s}, "s");
  expect_seq(p.at("ds"), {ps.ds}, "ds");
  expect_seq(p.at("dds"), {ps.dds}, "dds");
  expect_seq(p.at("err_pos"), {ps.err_pos}, "err_pos");
  expect_seq(p.at("err_vel"), {ps.err_vel}, "err_vel");
  expect_seq(p.at("phase"), {2.0}, "phase");  // v1.0 enum: PHASE_UNSPECIFIED, APPROACH, HOLD, CAPTURED
  expect_seq(p.at("reaction_torque_peak"), {ps.reaction_torque_peak}, "reaction_torque_peak");

  // Spatial, as the IDL says the v1.0 members hold it: the xy projection, no joints.
  const Fields& s = got.at("evo-spatial");
  expect_seq(s.at("t"), {ss.t}, "t");
  ASSERT_EQ(s.at("base_pose").size(), 3u);
  EXPECT_EQ(s.at("base_pose")[0], ss.base_position.x());
  EXPECT_EQ(s.at("base_pose")[1], ss.base_position.y());
  EXPECT_NEAR(s.at("base_pose")[2], kYaw, 1e-12);  // the ZYX yaw the quaternion was built from
  expect_seq(s.at("base_velocity"), {ss.base_velocity.x(), ss.base_velocity.y(), ss.base_omega.z()}, "base_velocity");
  expect_seq(s.at("base_acceleration"), {ss.base_acceleration.x(), ss.base_acceleration.y(), ss.base_alpha.z()},
             "base_acceleration");
  for (const char* k : {"q", "dq", "ddq", "tau"}) EXPECT_TRUE(s.at(k).empty()) << k;
  expect_seq(s.at("ee_position"), {ss.ee_position.x(), ss.ee_position.y()}, "ee_position");
  expect_seq(s.at("ee_velocity"), {ss.ee_velocity.x(), ss.ee_velocity.y()}, "ee_velocity");
  expect_seq(s.at("target_position"), {ss.target_position.x(), ss.target_position.y()}, "target_position");
  expect_seq(s.at("target_velocity"), {ss.target_velocity.x(), ss.target_velocity.y()}, "target_velocity");
  expect_seq(s.at("reaction"), {ss.reaction_moment.z(), ss.reaction_force.x(), ss.reaction_force.y()}, "reaction");
  expect_seq(s.at("err_pos"), {ss.err_pos}, "err_pos");
  expect_seq(s.at("err_vel"), {ss.err_vel}, "err_vel");
  expect_seq(s.at("phase"), {1.0}, "phase");  // APPROACH
  expect_seq(s.at("reaction_torque_peak"), {kPeak}, "reaction_torque_peak");
}

/// A reader in this process on the new IDL, on the domain the publisher opened.
struct NewReader {
  explicit NewReader(bool reliable) {
    pp = dds_create_participant(kDomain, nullptr, nullptr);
    state_topic = dds_create_topic(pp, &capture_v1_RunState_desc, dds::kStateTopic, nullptr, nullptr);
    frames_topic = dds_create_topic(pp, &capture_v1_RunFrames_desc, dds::kFramesTopic, nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    if (reliable)
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    else
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 4);
    states = dds_create_reader(pp, state_topic, qos, nullptr);
    frames = dds_create_reader(pp, frames_topic, qos, nullptr);
    dds_delete_qos(qos);
  }
  ~NewReader() { dds_delete(pp); }
  bool ok() const { return pp > 0 && states > 0 && frames > 0; }
  /// Calls f(sample) for each valid sample of `run_id` on reader r; true if any.
  template <class T, class F>
  bool take(dds_entity_t r, const char* run_id, F&& f) {
    void* buf[8] = {};
    dds_sample_info_t info[8];
    const int n = dds_take(r, buf, info, 8, 8);
    bool any = false;
    for (int i = 0; i < n; ++i) {
      const auto* s = static_cast<const T*>(buf[i]);
      if (info[i].valid_data && std::string(s->run_id) == run_id) {
        f(*s);
        any = true;
      }
    }
    if (n > 0) dds_return_loan(r, buf, n);
    return any;
  }
  dds_entity_t pp = 0, state_topic = 0, frames_topic = 0, states = 0, frames = 0;
};

void expect_arr(const double* got, std::initializer_list<double> want, const char* name) {
  int i = 0;
  for (double w : want) {
    EXPECT_EQ(got[i], w) << name << "[" << i << "]";
    ++i;
  }
}

TEST(DdsEvolution, NewReaderReceivesTheSpatialMembersAndTheBodyFrames) {
  auto pub = publisher();
  ASSERT_TRUE(pub);
  NewReader r(false);
  ASSERT_TRUE(r.ok());
  const spatial::SpatialSample ss = spatial_sample();
  const server::LinkFrames lf = chain_frames();
  bool got_state = false, got_frames = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!(got_state && got_frames) && std::chrono::steady_clock::now() < until) {
    pub->publish_spatial_state("evo-new", ss, Phase::kCaptured, kPeak, lf);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    got_state |= r.take<capture_v1_RunState>(r.states, "evo-new", [&](const capture_v1_RunState& m) {
      EXPECT_TRUE(m.spatial);
      EXPECT_EQ(m.t, ss.t);
      expect_arr(m.base_position, {0.1, -0.2, 0.3}, "base_position");
      expect_arr(m.base_quat, {ss.base_quat[0], ss.base_quat[1], ss.base_quat[2], ss.base_quat[3]}, "base_quat");
      expect_arr(m.base_linear_velocity, {0.01, 0.02, -0.03}, "base_linear_velocity");
      expect_arr(m.base_angular_velocity, {-0.04, 0.05, 0.06}, "base_angular_velocity");
      const dds_sequence_double* seqs[] = {&m.q_spatial, &m.dq_spatial, &m.ddq_spatial, &m.tau_spatial};
      for (int k = 0; k < 4; ++k) {
        ASSERT_EQ(seqs[k]->_length, static_cast<uint32_t>(spatial::kMaxJoints)) << "joint sequence " << k;
        for (int i = 0; i < spatial::kMaxJoints; ++i) {
          const double want = k == 0 ? 0.01 * i : k == 1 ? -0.02 * i : k == 2 ? 0.03 * i + 1 : -0.04 * i - 1;
          EXPECT_EQ(seqs[k]->_buffer[i], want) << "joint sequence " << k << " [" << i << "]";
        }
      }
      EXPECT_EQ(m.q._length + m.dq._length + m.ddq._length + m.tau._length, 0u);  // v1.0 joints empty for spatial runs
      expect_arr(m.ee_position_spatial, {1.1, 1.2, 1.3}, "ee_position_spatial");
      expect_arr(m.ee_velocity_spatial, {-1.4, 1.5, 1.6}, "ee_velocity_spatial");
      expect_arr(m.grasp_position, {2.1, 2.2, -2.3}, "grasp_position");
      expect_arr(m.grasp_velocity, {2.4, -2.5, 2.6}, "grasp_velocity");
      expect_arr(m.reaction_force, {3.1, -3.2, 3.3}, "reaction_force");
      expect_arr(m.reaction_moment, {-4.1, 4.2, 4.3}, "reaction_moment");
      EXPECT_EQ(m.err_pos, 0.031);
      EXPECT_EQ(m.err_vel, 0.042);
      EXPECT_EQ(m.err_rot, 0.053);
      EXPECT_EQ(m.err_wrot, 0.064);
      EXPECT_EQ(m.phase, capture_v1_CAPTURED);
      EXPECT_EQ(m.reaction_torque_peak, kPeak);
      EXPECT_EQ(m.s, 0.25);
      EXPECT_EQ(m.ds, 0.5);
      EXPECT_EQ(m.dds, -0.75);
    });
    got_frames |= r.take<capture_v1_RunFrames>(r.frames, "evo-new", [&](const capture_v1_RunFrames& f) {
      EXPECT_EQ(f.t, ss.t);
      ASSERT_EQ(f.bodies._length, static_cast<uint32_t>(spatial::kMaxBodies));
      ASSERT_EQ(f.parent._length, static_cast<uint32_t>(spatial::kMaxBodies));
      for (int i = 0; i < spatial::kMaxBodies; ++i) {
        const capture_v1_BodyPose& b = f.bodies._buffer[i];
        expect_arr(b.position, {0.1 * i, -0.05 * i, 0.02 * i + 1}, "position");
        const Eigen::Quaterniond q(Eigen::AngleAxisd(0.03 * i, Eigen::Vector3d(1, 2, 3).normalized()));
        expect_arr(b.quat, {q.w(), q.x(), q.y(), q.z()}, "quat");
        EXPECT_EQ(f.parent._buffer[i], i - 1) << "parent of body " << i;
      }
    });
  }
  EXPECT_TRUE(got_state) << "no spatial RunState within 20 s";
  EXPECT_TRUE(got_frames) << "no RunFrames within 20 s";
}

TEST(DdsEvolution, NewReaderReadsALegacyWritersSampleAsPlanar) {
  std::string err;
  auto p = dds::Participant::create(kDomain, "", err);  // opens the domain (loopback default) for NewReader
  ASSERT_TRUE(p) << err;
  NewReader r(true);
  ASSERT_TRUE(r.ok());
  const auto work = std::filesystem::temp_directory_path() / ("dds_evolution_w_" + std::to_string(getpid()));
  std::filesystem::create_directories(work);
  std::atomic<bool> done{false};
  test::Ran ran;
  std::thread writer([&] {
    ran = test::run_binary({LEGACY_READER_BIN, "write", std::to_string(kDomain), kConfig, "20", "evo-legacy-writer"},
                           work, 30);
    done = true;
  });
  bool got = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!got && !done && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    got = r.take<capture_v1_RunState>(r.states, "evo-legacy-writer", [&](const capture_v1_RunState& m) {
      // The v1.0 members as tests/legacy/legacy_reader.cpp wrote them ...
      EXPECT_EQ(m.t, 1.5);
      expect_arr(m.base_pose, {0.1, 1.1, 2.1}, "base_pose");
      expect_arr(m.reaction, {0.4, 1.4, 2.4}, "reaction");
      ASSERT_EQ(m.q._length, 2u);
      EXPECT_EQ(m.q._buffer[1], -0.5);
      ASSERT_EQ(m.tau._length, 2u);
      EXPECT_EQ(m.tau._buffer[0], 3.25);
      expect_arr(m.target_velocity, {0.8, 1.8}, "target_velocity");
      EXPECT_EQ(m.phase, capture_v1_HOLD);
      EXPECT_EQ(m.reaction_torque_peak, 1.6);
      // ... and the appended ones absent: a planar run.
      EXPECT_FALSE(m.spatial);
      EXPECT_EQ(m.q_spatial._length + m.dq_spatial._length + m.ddq_spatial._length + m.tau_spatial._length, 0u);
      expect_arr(m.base_quat, {0, 0, 0, 0}, "base_quat");
      expect_arr(m.reaction_moment, {0, 0, 0}, "reaction_moment");
      EXPECT_EQ(m.err_wrot, 0.0);
    });
  }
  writer.join();
  std::filesystem::remove_all(work);
  EXPECT_TRUE(got) << "no sample from the v1.0 writer; its rc " << ran.rc << ": " << ran.err;
  EXPECT_EQ(ran.rc, 0) << ran.err;
}

/// Serialized size [bytes] (XCDR2, with its 4-byte encapsulation header) of
/// the first sample reader r gets, taken as CDR; 0 if none within 20 s.
template <class Publish>
uint32_t wire_size(dds_entity_t r, Publish&& publish) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until) {
    publish();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(r, &sd, 1, &info, 0) == 1) {
      const uint32_t n = info.valid_data ? ddsi_serdata_size(sd) : 0;
      ddsi_serdata_unref(sd);
      if (n > 0) return n;
    }
  }
  return 0;
}

TEST(DdsEvolution, WireSizes) {
  auto pub = publisher();
  ASSERT_TRUE(pub);
  NewReader r(false);
  ASSERT_TRUE(r.ok());
  const Sample ps = planar_sample();
  const spatial::SpatialSample ss = spatial_sample();
  const server::LinkFrames lf = chain_frames();
  const uint32_t planar = wire_size(r.states, [&] { pub->publish_state("evo-size-p", ps); });
  const uint32_t spatial64 =
      wire_size(r.states, [&] { pub->publish_spatial_state("evo-size-s", ss, Phase::kApproach, kPeak, lf); });
  dds_take(r.frames, nullptr, nullptr, 0, 0);
  const uint32_t frames65 =
      wire_size(r.frames, [&] { pub->publish_spatial_state("evo-size-s", ss, Phase::kApproach, kPeak, lf); });
  std::printf(
      "wire sizes [bytes]: planar RunState (3 joints) %u, spatial RunState (64 joints) %u, RunFrames (65 bodies) %u\n",
      planar, spatial64, frames65);
  RecordProperty("planar_runstate_bytes", static_cast<int>(planar));
  RecordProperty("spatial_runstate_bytes", static_cast<int>(spatial64));
  RecordProperty("frames_bytes", static_cast<int>(frames65));
  // Independent sums: 65 poses of 7 doubles and 65 int16 parents, plus the key, t and the headers.
  EXPECT_GT(frames65, 65u * 7u * 8u + 65u * 2u);
  EXPECT_LT(frames65, 65u * 7u * 8u + 65u * 2u + 128u);
  // Every sample carries every member (appendable: the v1.1 ones as zeros in a planar sample), and
  // XCDR2 aligns doubles to 4: the two differ by their joint values only (planar: 4 x 3 in q.., spatial:
  // 4 x 64 in q_spatial..) and the keys are as long.
  EXPECT_EQ(spatial64 + 4u * 3u * 8u, planar + 4u * 64u * 8u);
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// The member declarations of `struct name { ... };` (comments dropped,
/// whitespace collapsed), in order; `annotation` gets what precedes "struct".
std::vector<std::string> declarations(const std::string& idl_path, const std::string& name, std::string& annotation) {
  std::string idl = std::regex_replace(read_text(idl_path), std::regex("//[^\n]*"), "");
  const auto start = idl.find("struct " + name + " {");
  if (start == std::string::npos) return {};
  const auto line = idl.rfind(';', start);  // the previous declaration's end
  const auto brace = idl.rfind('}', start);
  const auto from = std::max(line == std::string::npos ? 0 : line, brace == std::string::npos ? 0 : brace) + 1;
  annotation = std::regex_replace(idl.substr(from, start - from), std::regex("\\s+"), " ");
  const auto open = idl.find('{', start), end = idl.find("};", start);
  std::vector<std::string> out;
  std::istringstream body(idl.substr(open + 1, end - open - 1));
  std::string d;
  while (std::getline(body, d, ';')) {
    d = std::regex_replace(d, std::regex("\\s+"), " ");
    d = std::regex_replace(d, std::regex("^ | $"), "");
    if (!d.empty()) out.push_back(d);
  }
  return out;
}

TEST(DdsEvolution, TheNewIdlAppendsToTheLegacyTypesOnly) {
  const std::string now = std::string(CAPTURE_SOURCE_DIR) + "/proto/capture/v1/run_state.idl";
  const std::string v1_0 = std::string(CAPTURE_SOURCE_DIR) + "/tests/legacy/run_state_v1_0.idl";
  for (const char* type : {"RunState", "RunEvent"}) {
    std::string ann_now, ann_old;
    const auto cur = declarations(now, type, ann_now), old = declarations(v1_0, type, ann_old);
    ASSERT_GE(old.size(), 13u) << type;  // RunEvent has 13 members, RunState 21: the parser found them
    ASSERT_GE(cur.size(), old.size()) << type << ": members were removed";
    for (std::size_t i = 0; i < old.size(); ++i) EXPECT_EQ(cur[i], old[i]) << type << " member " << i << " changed";
    EXPECT_NE(ann_now.find("@appendable"), std::string::npos) << type << " is no longer @appendable";
  }
  std::string ann;
  EXPECT_EQ(declarations(now, "RunState", ann).size(), 21u + 17u + 1u);  // attempt appended
  EXPECT_NE(ann.find("@appendable"), std::string::npos);
  declarations(now, "RunFrames", ann);
  EXPECT_NE(ann.find("@appendable"), std::string::npos);
}

// A spatial run end to end through capture-server over DDS: every
// RunState sample is one of the stored trajectory rows (GetRunResult, which
// test_spatial_service shows byte-identical to capture-sim run) with the
// spatial members set and the v1.0 members its xy projection, and every
// RunFrames sample goes with a RunState of the same t and has the URDF's
// tree and rigid links.
TEST(DdsSpatialRun, ServerStreamsTheSpatialStateAndTheFrames) {
  constexpr int kServerDomain = 198;
  const std::string dir = std::string(CAPTURE_SOURCE_DIR) + "/scenarios/";
  v1::Scenario sc;
  std::string err;
  ASSERT_TRUE(io::load_scenario_file(dir + "spatial/servicer_7dof_free_shape_lse_position.json", sc, err)) << err;
  io::FieldError fe;
  ASSERT_TRUE(io::resolve_urdf_file(sc, dir, io::robots_dir(), fe)) << fe.to_string();
  sc.mutable_sim()->set_realtime_factor(4.0);  // ~3.4 s simulated in ~0.85 s: live, at the 50 Hz publish rate
  spatial::SpatialModel model;
  std::vector<urdf_io::UrdfError> uerr;
  ASSERT_TRUE(urdf_io::load_urdf(sc.robot().urdf(), model, uerr));
  ASSERT_EQ(model.n, 7);

  test::ServerProcess srv(test::temp_dir("dds_spatial"), kServerDomain);
  ASSERT_TRUE(srv.start());
  auto p = dds::Participant::create(kServerDomain, "", err);
  ASSERT_TRUE(p) << err;
  const dds_entity_t states = p->make_state_reader({}, 1024);
  const dds_entity_t frames = p->make_frames_reader({}, 1024);
  const dds_entity_t events = p->make_event_reader();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // discovery

  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  v1::Run run;
  auto ctx = test::deadline_ctx();
  ASSERT_TRUE(srv.stub().SubmitScenario(ctx.get(), req, &run).ok());
  const std::string id = run.name().substr(5);

  struct State {
    double t;
    std::vector<double> base_pose, base_position, base_quat, reaction, reaction_moment, reaction_force, ee, grasp, q;
    std::uint32_t legacy_joints;
    bool spatial;
    double err_pos, peak;
    int phase;
  };
  struct Frames {
    double t;
    std::vector<double> position, quat;
    std::vector<int> parent;
  };
  std::vector<State> got;
  std::vector<Frames> got_frames;
  bool done = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  void* buf[64];
  dds_sample_info_t info[64];
  while (!done && std::chrono::steady_clock::now() < until) {
    std::fill(std::begin(buf), std::end(buf), nullptr);
    int n = dds_take(states, buf, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* m = static_cast<const capture_v1_RunState*>(buf[i]);
      if (!info[i].valid_data || id != m->run_id) continue;
      State x;
      x.t = m->t;
      x.base_pose.assign(m->base_pose, m->base_pose + 3);
      x.base_position.assign(m->base_position, m->base_position + 3);
      x.base_quat.assign(m->base_quat, m->base_quat + 4);
      x.reaction.assign(m->reaction, m->reaction + 3);
      x.reaction_moment.assign(m->reaction_moment, m->reaction_moment + 3);
      x.reaction_force.assign(m->reaction_force, m->reaction_force + 3);
      x.ee.assign(m->ee_position_spatial, m->ee_position_spatial + 3);
      x.grasp.assign(m->grasp_position, m->grasp_position + 3);
      x.q.assign(m->q_spatial._buffer, m->q_spatial._buffer + m->q_spatial._length);
      x.legacy_joints = m->q._length + m->dq._length + m->ddq._length + m->tau._length;
      x.spatial = m->spatial;
      x.err_pos = m->err_pos;
      x.peak = m->reaction_torque_peak;
      x.phase = static_cast<int>(m->phase);
      got.push_back(std::move(x));
    }
    if (n > 0) dds_return_loan(states, buf, n);
    std::fill(std::begin(buf), std::end(buf), nullptr);
    n = dds_take(frames, buf, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* f = static_cast<const capture_v1_RunFrames*>(buf[i]);
      if (!info[i].valid_data || id != f->run_id) continue;
      Frames x;
      x.t = f->t;
      for (uint32_t b = 0; b < f->bodies._length; ++b) {
        x.position.insert(x.position.end(), f->bodies._buffer[b].position, f->bodies._buffer[b].position + 3);
        x.quat.insert(x.quat.end(), f->bodies._buffer[b].quat, f->bodies._buffer[b].quat + 4);
      }
      x.parent.assign(f->parent._buffer, f->parent._buffer + f->parent._length);
      got_frames.push_back(std::move(x));
    }
    if (n > 0) dds_return_loan(frames, buf, n);
    std::fill(std::begin(buf), std::end(buf), nullptr);
    n = dds_take(events, buf, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      const auto* e = static_cast<const capture_v1_RunEvent*>(buf[i]);
      if (info[i].valid_data && id == e->run_id && e->state == capture_v1_DONE) done = true;
    }
    if (n > 0) dds_return_loan(events, buf, n);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(done) << "no DONE event within 60 s";
  // Late samples written just before the DONE event.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  // The stored trajectory.
  v1::GetRunResultRequest rr;
  rr.set_name(run.name());
  auto rctx = test::deadline_ctx(30);
  auto reader = srv.stub().GetRunResult(rctx.get(), rr);
  std::string csv;
  v1::RunSummary summary;
  for (v1::GetRunResultResponse msg; reader->Read(&msg);) {
    if (msg.has_summary())
      summary = msg.summary();
    else
      csv += msg.csv();
  }
  ASSERT_TRUE(reader->Finish().ok());
  ASSERT_TRUE(summary.captured());
  std::vector<std::string> header;
  const auto rows = test::rows_by_t(csv, header);
  const int c_base = test::column(header, "base_x"), c_quat = test::column(header, "base_qw"),
            c_q = test::column(header, "q1"), c_f = test::column(header, "reaction_fx"),
            c_t = test::column(header, "reaction_tx"), c_ee = test::column(header, "ee_x"),
            c_g = test::column(header, "target_x"), c_err = test::column(header, "err_pos");

  std::printf("run %s: %zu RunState and %zu RunFrames samples over DDS, %zu stored rows\n", id.c_str(), got.size(),
              got_frames.size(), rows.size());
  ASSERT_GT(got.size(), 20u);  // ~0.85 s at 50 Hz: ~40, best-effort on loopback
  std::set<double> state_times;
  double prev_t = -1.0;
  for (const State& x : got) {
    SCOPED_TRACE("t = " + std::to_string(x.t));
    EXPECT_GT(x.t, prev_t);
    prev_t = x.t;
    state_times.insert(x.t);
    std::string key;
    io::append_double(key, x.t);
    const auto it = rows.find(key);
    ASSERT_NE(it, rows.end()) << "no stored row at t = " << key;
    const std::vector<double>& row = it->second;
    EXPECT_TRUE(x.spatial);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(x.base_position[k], row[c_base + k]);
      EXPECT_EQ(x.reaction_force[k], row[c_f + k]);
      EXPECT_EQ(x.reaction_moment[k], row[c_t + k]);
      EXPECT_EQ(x.ee[k], row[c_ee + k]);
      EXPECT_EQ(x.grasp[k], row[c_g + k]);
    }
    for (int k = 0; k < 4; ++k) EXPECT_EQ(x.base_quat[k], row[c_quat + k]);
    ASSERT_EQ(x.q.size(), 7u);
    for (int k = 0; k < 7; ++k) EXPECT_EQ(x.q[k], row[c_q + k]);
    EXPECT_EQ(x.err_pos, row[c_err]);
    EXPECT_GE(x.peak, std::hypot(row[c_t], row[c_t + 1], row[c_t + 2]) - 1e-15);
    // v1.0 members: the xy projection (yaw from the rotation matrix), no joints.
    const Eigen::Quaterniond qb(row[c_quat], row[c_quat + 1], row[c_quat + 2], row[c_quat + 3]);
    const Eigen::Matrix3d R = qb.normalized().toRotationMatrix();
    EXPECT_EQ(x.base_pose[0], row[c_base]);
    EXPECT_EQ(x.base_pose[1], row[c_base + 1]);
    EXPECT_NEAR(x.base_pose[2], std::atan2(R(1, 0), R(0, 0)), 1e-12);
    EXPECT_EQ(x.reaction[0], row[c_t + 2]);
    EXPECT_EQ(x.reaction[1], row[c_f]);
    EXPECT_EQ(x.reaction[2], row[c_f + 1]);
    EXPECT_EQ(x.legacy_joints, 0u);
    if (x.t < summary.capture_time()) {
      EXPECT_EQ(x.phase, capture_v1_APPROACH);
    }
  }
  EXPECT_NE(got.back().phase, capture_v1_APPROACH);
  EXPECT_EQ(got.back().t, summary.final_time());  // the final row is always published

  ASSERT_GT(got_frames.size(), 20u);
  for (const Frames& f : got_frames) {
    SCOPED_TRACE("frames t = " + std::to_string(f.t));
    EXPECT_EQ(state_times.count(f.t), 1u) << "frames without a RunState of the same t";
    ASSERT_EQ(f.parent.size(), 8u);
    ASSERT_EQ(f.position.size(), 3u * 8u);
    EXPECT_EQ(f.parent[0], -1);
    std::string key;
    io::append_double(key, f.t);
    const auto it = rows.find(key);
    ASSERT_NE(it, rows.end());
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(f.position[k], it->second[c_base + k], 1e-12);  // body 0: the base
    for (int i = 1; i <= 7; ++i) {
      const int par = f.parent[i];
      ASSERT_EQ(par, model.parent[static_cast<std::size_t>(i)]);
      double d2 = 0.0, qn = 0.0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(f.position[3 * i + k] - f.position[3 * par + k], 2);
      for (int k = 0; k < 4; ++k) qn += std::pow(f.quat[4 * i + k], 2);
      EXPECT_NEAR(std::sqrt(d2), model.X_tree[static_cast<std::size_t>(i)].p.norm(), 1e-9) << "body " << i;
      EXPECT_NEAR(qn, 1.0, 1e-12);
    }
  }
}

}  // namespace
}  // namespace capture
