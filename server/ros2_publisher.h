// The ROS 2-typed mirror of the live stream (capture-server
// --ros2-topics), and the fan-out that feeds it next to the native
// capture_v1_* publisher. docs/ros2.md "Live topics" documents the topics,
// frames, stamps and QoS.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/publisher.h"

namespace capture::server {

struct Ros2Options {
  /// The DDS domain, already created with its config by make_dds_publisher
  /// (the mirror opens a second participant in it, so it shares the native
  /// publisher's loopback configuration).
  int domain = 0;
};

/// Writers of rt/tf and, per running run, rt/capture/run_<id>/{joint_states,
/// base_pose, ee_pose, reaction, robot_description, clock} (ROS 2 types,
/// XCDR1). Topics of a run are created in run_started and deleted in
/// run_finished.
std::unique_ptr<LivePublisher> make_ros2_publisher(const Ros2Options& opt, std::string& error);

/// Forwards every call to each publisher, in order (the native one first).
class FanoutPublisher : public LivePublisher {
 public:
  explicit FanoutPublisher(std::vector<std::unique_ptr<LivePublisher>> pubs) : pubs_(std::move(pubs)) {}
  /// Destroys the publishers in reverse order (the mirror before the native
  /// publisher, whose participant owns the DDS domain).
  ~FanoutPublisher() override {
    while (!pubs_.empty()) pubs_.pop_back();
  }
  void publish_state(const std::string& run_id, const Sample& s) override {
    for (auto& p : pubs_) p->publish_state(run_id, s);
  }
  void publish_spatial_state(const std::string& run_id, const spatial::SpatialSample& s, Phase phase,
                             double reaction_torque_peak, const LinkFrames& frames) override {
    for (auto& p : pubs_) p->publish_spatial_state(run_id, s, phase, reaction_torque_peak, frames);
  }
  void publish_update(const v1::RunUpdate& u) override {
    for (auto& p : pubs_) p->publish_update(u);
  }
  void run_started(const std::string& run_id, const v1::Scenario& scenario, int attempt) override {
    for (auto& p : pubs_) p->run_started(run_id, scenario, attempt);
  }
  void run_finished(const std::string& run_id) override {
    for (auto& p : pubs_) p->run_finished(run_id);
  }

 private:
  std::vector<std::unique_ptr<LivePublisher>> pubs_;
};

}  // namespace capture::server
