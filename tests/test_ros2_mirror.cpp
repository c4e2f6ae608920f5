// The ROS 2-typed mirror (server/ros2_publisher.cpp) with Cyclone DDS alone, so that it also runs
// under the sanitizers (tests/fastdds is Release-only). A Cyclone reader in the same process and domain (the
// loopback configuration make_dds_publisher applies) takes a JointState and a TFMessage of a planar paper
// scenario's run and checks them against the published sample; after run_finished the reaper thread deletes
// the run's writers and topics, and the participants' children are back to what they were before the run.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include "dds/ros2_topics.h"
#include "scenario/scenario_io.h"
#include "server/publisher.h"
#include "server/ros2_publisher.h"
#include "tests/counting_new.h"
#include "tests/test_plant_util.h"

namespace capture {
namespace {

namespace r2 = dds::ros2;
constexpr int kDomain = 193;  // not used by the other DDS tests (41..90, 197)

v1::Scenario load(const std::string& file) { return test::load_source_scenario("scenarios/" + file); }

/// The native publisher and the mirror, as capture-server --ros2-topics builds them.
std::unique_ptr<server::LivePublisher> both_publishers(int domain) {
  std::string err;
  server::DdsOptions o;
  o.domain = domain;
  auto native = server::make_dds_publisher(o, err);
  EXPECT_TRUE(native) << err;
  if (!native) return nullptr;
  server::Ros2Options ro;
  ro.domain = domain;
  auto ros2 = server::make_ros2_publisher(ro, err);
  EXPECT_TRUE(ros2) << err;
  if (!ros2) return nullptr;
  std::vector<std::unique_ptr<server::LivePublisher>> v;
  v.push_back(std::move(native));
  v.push_back(std::move(ros2));
  return std::make_unique<server::FanoutPublisher>(std::move(v));
}

/// The children (topics, publishers, subscribers, writers, ...) of every participant in `pps`.
int children(const std::vector<dds_entity_t>& pps) {
  int n = 0;
  for (dds_entity_t pp : pps) {
    const dds_return_t c = dds_get_children(pp, nullptr, 0);
    EXPECT_GE(c, 0) << dds_strretcode(c);
    n += c;
  }
  return n;
}

/// Takes one valid sample of `reader` (a loan, handed to `copy`), polling up to 10 s.
template <class T, class F>
bool take_one(dds_entity_t reader, F copy) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < until) {
    void* buf[1] = {nullptr};
    dds_sample_info_t info[1];
    const dds_return_t n = dds_take(reader, buf, info, 1, 1);
    if (n > 0) {
      const bool valid = info[0].valid_data;
      if (valid) copy(*static_cast<const T*>(buf[0]));
      dds_return_loan(reader, buf, n);
      if (valid) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(Ros2Mirror, CycloneReaderTakesJointStateAndTfAndTheRunLeavesNoEntity) {
  const v1::Scenario sc = load("paper_t1_45deg_free_shape_lse.json");
  auto pub = both_publishers(kDomain);
  ASSERT_TRUE(pub);
  std::vector<dds_entity_t> pps(8);
  const dds_return_t npp = dds_lookup_participant(kDomain, pps.data(), pps.size());
  ASSERT_EQ(npp, 2) << "the native and the mirror participants";
  pps.resize(2);
  const int baseline = children(pps);

  // The reader: its own participant in the same domain, ROS 2's default subscription QoS (reliable, volatile).
  const std::string id = "mirror-test";
  const dds_entity_t rp = dds_create_participant(kDomain, nullptr, nullptr);
  ASSERT_GT(rp, 0) << dds_strretcode(rp);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 100);
  const std::string js_name = r2::dds_topic_name(r2::run_namespace(id) + "/" + r2::kJointStates);
  const dds_entity_t js_topic =
      dds_create_topic(rp, &sensor_msgs_msg_dds__JointState__desc, js_name.c_str(), nullptr, nullptr);
  const dds_entity_t tf_topic = dds_create_topic(rp, &tf2_msgs_msg_dds__TFMessage__desc, r2::kTfTopic, nullptr, nullptr);
  ASSERT_GT(js_topic, 0);
  ASSERT_GT(tf_topic, 0);
  const dds_entity_t js_reader = dds_create_reader(rp, js_topic, qos, nullptr);
  const dds_entity_t tf_reader = dds_create_reader(rp, tf_topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(js_reader, 0);
  ASSERT_GT(tf_reader, 0);

  pub->run_started(id, sc, 1);
  EXPECT_GT(children(pps), baseline) << "run_started created the run's topics and writers";
  Sample s;
  s.q = (VecX(3) << 0.3, -0.2, 0.1).finished();
  s.dq = (VecX(3) << 0.01, 0.02, -0.03).finished();
  s.ddq = VecX::Zero(3);
  s.tau = (VecX(3) << 1.5, -2.5, 0.25).finished();
  s.base_pose = Vector3d(0.4, -0.1, 0.2);
  for (int i = 0; i < 5; ++i) {
    s.t = 0.02 * i;
    pub->publish_state(id, s);
  }

  std::vector<std::string> names;
  std::vector<double> pos, vel, eff;
  double js_t = -1;
  ASSERT_TRUE(take_one<sensor_msgs_msg_dds__JointState_>(js_reader, [&](const sensor_msgs_msg_dds__JointState_& m) {
    js_t = r2::from_stamp(m.header.stamp);
    for (uint32_t k = 0; k < m.name._length; ++k) names.emplace_back(m.name._buffer[k]);
    pos.assign(m.position._buffer, m.position._buffer + m.position._length);
    vel.assign(m.velocity._buffer, m.velocity._buffer + m.velocity._length);
    eff.assign(m.effort._buffer, m.effort._buffer + m.effort._length);
  })) << "no JointState within 10 s";
  EXPECT_EQ(js_t, 0.0);  // the reader existed before the run (local delivery): the first sample
  EXPECT_EQ(names, (std::vector<std::string>{"joint_1", "joint_2", "joint_3"}));
  EXPECT_EQ(pos, (std::vector<double>{0.3, -0.2, 0.1}));
  EXPECT_EQ(vel, (std::vector<double>{0.01, 0.02, -0.03}));
  EXPECT_EQ(eff, (std::vector<double>{1.5, -2.5, 0.25}));

  const std::string prefix = r2::frame_prefix(id);
  bool base_seen = false, com_seen = false;
  std::size_t nframes = 0;
  ASSERT_TRUE(take_one<tf2_msgs_msg_dds__TFMessage_>(tf_reader, [&](const tf2_msgs_msg_dds__TFMessage_& m) {
    nframes = m.transforms._length;
    for (uint32_t k = 0; k < m.transforms._length; ++k) {
      const auto& t = m.transforms._buffer[k];
      EXPECT_STREQ(t.header.frame_id, r2::kWorldFrame);
      const std::string child = t.child_frame_id;
      const auto& p = t.transform.translation;
      const auto& q = t.transform.rotation;
      if (child == prefix + "base") {  // the base CoM, x along theta_b = 0.2 rad (about +z)
        base_seen = true;
        EXPECT_EQ(p.x, 0.4);
        EXPECT_EQ(p.y, -0.1);
        EXPECT_EQ(p.z, 0.0);
        EXPECT_NEAR(q.z, std::sin(0.1), 1e-15);
        EXPECT_NEAR(q.w, std::cos(0.1), 1e-15);
      } else if (child == prefix + "base_com") {  // the base CoM with world axes
        com_seen = true;
        EXPECT_EQ(p.x, 0.4);
        EXPECT_EQ(p.y, -0.1);
        EXPECT_EQ(q.w, 1.0);
      }
    }
  })) << "no TFMessage within 10 s";
  EXPECT_TRUE(base_seen && com_seen) << prefix << "base and base_com on rt/tf";
  EXPECT_EQ(nframes, 3u + 4u) << "base, link_1..3, end_effector, target, base_com";

  const auto t0 = std::chrono::steady_clock::now();
  pub->run_finished(id);
  const double finish_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("run_finished returned in %.2f ms (the reaper deletes the writers)\n", finish_ms);
  // The reaper deletes the run's 6 writers and 6 topics: the children return to the baseline (no leak).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (children(pps) != baseline && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(children(pps), baseline) << "the run's entities are still there 10 s after run_finished";
  // A second run of the same id (a re-run) gets its topics again; the destructor joins the reaper after it
  // has drained its queue.
  pub->run_started(id, sc, 2);
  pub->publish_state(id, s);
  pub->run_finished(id);
  EXPECT_EQ(dds_delete(rp), DDS_RETCODE_OK);
  pub.reset();  // the native publisher's domain goes with it
}

/// The publish cost of the mirror: thread CPU time per publish_state / publish_spatial_state call, native
/// topics alone against native + ROS 2 (the fan-out capture-server --ros2-topics builds), with no reader
/// matched (what every run pays; a matched reader adds the sends). Prints the figures docs/ros2.md records.
TEST(Ros2Mirror, PublishCostPerSample) {
  const v1::Scenario planar = load("paper_t1_45deg_free_shape_lse.json"),
                     spatial_sc = load("spatial/servicer_7dof_free_shape_lse_position.json");
  std::string err;
  auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  Sample ps;
  ps.q = ps.dq = ps.ddq = ps.tau = VecX::Constant(3, 0.1);
  spatial::SpatialSample ss;
  ss.q = ss.dq = ss.ddq = ss.tau = spatial::VecV::Constant(7, 0.1);
  server::LinkFrames lf;
  lf.count = 8;
  constexpr int kCalls = 5000;
  double us[2][2] = {};  // [ros2 off/on][planar/spatial]
  long allocs[2] = {};    // C++ allocations in the publish calls (Cyclone's own C allocations are not counted)
  for (int on = 0; on < 2; ++on) {
    server::DdsOptions o;
    o.domain = kDomain;
    auto native = server::make_dds_publisher(o, err);
    ASSERT_TRUE(native) << err;
    std::unique_ptr<server::LivePublisher> pub = std::move(native);
    if (on) {
      server::Ros2Options ro;
      ro.domain = kDomain;
      auto ros2 = server::make_ros2_publisher(ro, err);
      ASSERT_TRUE(ros2) << err;
      std::vector<std::unique_ptr<server::LivePublisher>> both;
      both.push_back(std::move(pub));
      both.push_back(std::move(ros2));
      pub = std::make_unique<server::FanoutPublisher>(std::move(both));
    }
    pub->run_started("cost-planar", planar, 1);
    pub->run_started("cost-spatial", spatial_sc, 1);
    g_allocs = 0;
    g_counting = true;
    double t0 = cpu_now();
    for (int i = 0; i < kCalls; ++i) {
      ps.t = 1e-3 * i;
      pub->publish_state("cost-planar", ps);
    }
    us[on][0] = (cpu_now() - t0) / kCalls * 1e6;
    t0 = cpu_now();
    for (int i = 0; i < kCalls; ++i) {
      ss.t = 1e-3 * i;
      pub->publish_spatial_state("cost-spatial", ss, Phase::kApproach, 0.0, lf);
    }
    us[on][1] = (cpu_now() - t0) / kCalls * 1e6;
    g_counting = false;
    allocs[on] = g_allocs;
    pub->run_finished("cost-planar");
    pub->run_finished("cost-spatial");
  }
  std::printf("publish CPU per sample [us], no reader: planar (3 joints) native %.1f, native + ROS 2 %.1f; "
              "spatial (7 joints) native %.1f, native + ROS 2 %.1f\n",
              us[0][0], us[1][0], us[0][1], us[1][1]);
  RecordProperty("planar_native_us", std::to_string(us[0][0]));
  RecordProperty("planar_ros2_us", std::to_string(us[1][0]));
  RecordProperty("spatial_native_us", std::to_string(us[0][1]));
  RecordProperty("spatial_ros2_us", std::to_string(us[1][1]));
  EXPECT_GT(us[1][0], us[0][0]);  // the mirror writes: it costs something
  // Per sample the mirror allocates nothing of its own: fixed buffers per run, sequences into the sample.
  EXPECT_EQ(allocs[1], allocs[0]) << "C++ allocations in " << 2 * kCalls << " publish calls";
}


}  // namespace
}  // namespace capture
