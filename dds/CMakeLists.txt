# dds/: the live stream (Cyclone DDS C API). Types come from proto/capture/v1/run_state.idl.
add_library(capture_dds STATIC live.cpp)
target_link_libraries(capture_dds PUBLIC capture_core capture_dds_types capture_text CycloneDDS::ddsc)
# The ROS 2 message types (dds/ros2/ros2_msgs.idl, rosidl's DDS mapping) and their topics' names,
# stamps and QoS (the ROS 2-typed mirror, server/ros2_publisher.cpp). No Eigen, no core.
idlc_generate(TARGET capture_ros2_types FILES ros2/ros2_msgs.idl)
add_library(capture_ros2_dds STATIC ros2_topics.cpp)
target_link_libraries(capture_ros2_dds PUBLIC capture_ros2_types CycloneDDS::ddsc)
target_include_directories(capture_ros2_dds PUBLIC ${PROJECT_SOURCE_DIR})
