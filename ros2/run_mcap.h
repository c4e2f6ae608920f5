// A finished run as an MCAP recording of ROS 2 messages, built
// from the files capture-sim writes and capturectl fetch gets back
// (scenario.json, trajectory.csv, summary.json): so both commands' --mcap
// give the same bytes for the same run.
//
// Profile "ros2"; schemas "ros2msg" (ros2/messages.h); messages "cdr".
// Channels (log_time = publish_time = the row's simulated time t [ns]):
//   /robot_description  std_msgs/msg/String         once, at t = 0: the URDF
//                       (planar robots: ros2::planar_urdf); QoS transient local
//   /joint_states       sensor_msgs/msg/JointState  per row: q, dq, tau
//   /base_pose          geometry_msgs/msg/PoseStamped  per row, frame "world"
//   /ee_pose            geometry_msgs/msg/PoseStamped  per row, frame "world":
//                       ee_* columns; orientation the end-effector frame's
//   /reaction           geometry_msgs/msg/WrenchStamped per row, frame
//                       "base_com": the arm's force and moment on the base
//                       (about its CoM, world axes)
//   /tf                 tf2_msgs/msg/TFMessage      per row: every frame of
//                       ros2::RobotFrames and base_com, parent "world"
// Header stamps: the same simulated time (sec, nanosec) from the run's start.
// Metadata records: "capture.summary" (every top-level field of summary.json:
// strings as they are, numbers and booleans as printed, arrays and objects as
// compact JSON) and "capture.scenario" (name, scenario.json text).
// Deterministic: no wall clock, no host name; the same files give the same bytes.
#pragma once

#include <string>

#include "capture/v1/scenario.pb.h"

namespace capture::ros2 {

struct McapStats {
  std::size_t bytes = 0;
  std::size_t rows = 0;
  std::size_t messages = 0;
};

/// The MCAP file of a run: `scenario` (validated here; robot.urdf inline),
/// the trajectory.csv and summary.json texts. False with `error` naming the
/// file and the rule (a CSV whose header is not the robot's, a bad number).
bool run_mcap(const v1::Scenario& scenario, const std::string& trajectory_csv, const std::string& summary_json,
              std::string& mcap, std::string& error, McapStats* stats = nullptr);

/// run_mcap on a result folder (scenario.json, trajectory.csv, summary.json),
/// written to `mcap_path` (replaced). False with `error`.
bool write_run_mcap(const std::string& result_dir, const std::string& mcap_path, std::string& error,
                    McapStats* stats = nullptr);

/// Checks that `mcap_path` can be written (its folder exists and is writable,
/// the path is not a folder), before a run or a fetch; creates nothing.
/// False with `error` naming --mcap and the reason.
bool check_mcap_path(const std::string& mcap_path, std::string& error);

}  // namespace capture::ros2
