# ROS 2 vocabulary without ROS 2: the robot's joint names and TF frames, the generated URDF of a
# planar robot, plain structs of the ROS 2 messages we publish with their CDR encoding and ros2msg schemas,
# and an MCAP writer. Plain C++ on the core (Eigen): no DDS, no protobuf.
add_library(capture_ros2 STATIC robot_frames.cpp messages.cpp mcap_writer.cpp)
target_link_libraries(capture_ros2 PUBLIC capture_core)
set_target_properties(capture_ros2 PROPERTIES POSITION_INDEPENDENT_CODE ON)
# A finished run (scenario.json, trajectory.csv, summary.json) as an MCAP file: capture-sim run --mcap,
# capturectl fetch --mcap.
add_library(capture_ros2_run STATIC run_mcap.cpp)
target_link_libraries(capture_ros2_run PUBLIC capture_ros2 capture_scenario)
