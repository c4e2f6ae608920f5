# ROS 2 vocabulary without ROS 2 (issue 21): the robot's joint names and TF frames, the generated URDF of a
# planar robot, plain structs of the ROS 2 messages we publish with their CDR encoding and ros2msg schemas,
# and an MCAP writer. Plain C++ on the core (Eigen): no DDS, no protobuf.
add_library(capture_ros2 STATIC robot_frames.cpp messages.cpp mcap_writer.cpp)
target_link_libraries(capture_ros2 PUBLIC capture_core)
set_target_properties(capture_ros2 PROPERTIES POSITION_INDEPENDENT_CODE ON)
