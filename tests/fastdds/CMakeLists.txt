# The second DDS vendor. A Fast DDS 2.9 reader (Debian's libfastrtps-dev, Fast CDR 1.0) of the
# ROS 2-typed topics, its types generated at build time by fastddsgen from the server's own
# dds/ros2/ros2_msgs.idl. Release stage only (tests/CMakeLists.txt does not add this folder under
# CAPTURE_SANITIZE): it checks interoperability, not memory.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_gen_src ${_gen}/ros2_msgs.cxx ${_gen}/ros2_msgsPubSubTypes.cxx)
add_custom_command(OUTPUT ${_gen_src} ${_gen}/ros2_msgs.h ${_gen}/ros2_msgsPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND sh -c [["$0" -replace -d "$1" "$2" > "$3" 2>&1 || { cat "$3"; exit 1; }]]
          ${FASTDDSGEN} ${_gen} ${PROJECT_SOURCE_DIR}/dds/ros2/ros2_msgs.idl ${_gen}/fastddsgen.log
  DEPENDS ${PROJECT_SOURCE_DIR}/dds/ros2/ros2_msgs.idl
  COMMENT "fastddsgen dds/ros2/ros2_msgs.idl (its log printed if it fails)" VERBATIM)
# The native RunState too, from proto/capture/v1/run_state.idl: the reader subscribes to it to show (and keep
# checking) that Fast DDS 2.9 gets none of its samples (docs/ros2.md "Second DDS vendor").
set(_gen_native ${_gen}/run_state.cxx ${_gen}/run_statePubSubTypes.cxx)
add_custom_command(OUTPUT ${_gen_native} ${_gen}/run_state.h ${_gen}/run_statePubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND sh -c [["$0" -replace -d "$1" "$2" > "$3" 2>&1 || { cat "$3"; exit 1; }]]
          ${FASTDDSGEN} ${_gen} ${PROJECT_SOURCE_DIR}/proto/capture/v1/run_state.idl ${_gen}/fastddsgen_native.log
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/capture/v1/run_state.idl
  COMMENT "fastddsgen proto/capture/v1/run_state.idl (its log printed if it fails)" VERBATIM)
list(APPEND _gen_src ${_gen_native})
add_executable(capture_fastdds_reader reader.cpp ${_gen_src})
set_source_files_properties(${_gen_src} PROPERTIES COMPILE_OPTIONS "-w")
target_include_directories(capture_fastdds_reader PRIVATE ${_gen})
target_link_libraries(capture_fastdds_reader PRIVATE fastrtps fastcdr)

# The test: capture-server --ros2-topics (Cyclone) and the Fast DDS reader on loopback, one planar paper run.
# One CTest entry for the binary (its three cases), so it carries both labels: integration and nosan.
# fastdds_bytes.cpp: Fast CDR's bytes of the generated types against ros2/messages.h's encoder (the IDL checked
# independently); only that file sees the generated headers (their ros2_msgs.h would shadow Cyclone's).
add_executable(test_ros2_fastdds test_ros2_fastdds.cpp fastdds_bytes.cpp ${_gen}/ros2_msgs.cxx ${_gen}/ros2_msgsPubSubTypes.cxx)
set_source_files_properties(fastdds_bytes.cpp PROPERTIES INCLUDE_DIRECTORIES ${_gen})
target_link_libraries(test_ros2_fastdds PRIVATE capture_server_lib capture_ros2 fastrtps fastcdr GTest::gtest_main)
target_compile_definitions(test_ros2_fastdds PRIVATE CAPTURE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME ros2.fastdds COMMAND test_ros2_fastdds)
set_tests_properties(ros2.fastdds PROPERTIES LABELS "integration;nosan" TIMEOUT 120)
target_compile_definitions(test_ros2_fastdds PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
  FASTDDS_READER_BIN="$<TARGET_FILE:capture_fastdds_reader>" FASTDDS_PROFILE="${CMAKE_CURRENT_SOURCE_DIR}/fastdds_loopback.xml")
add_dependencies(test_ros2_fastdds capture-server capture_fastdds_reader)
# counting_new.h pairs its malloc-based operator new with free; GCC flags the inlined pairs it cannot see.
target_compile_options(test_ros2_fastdds PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wno-mismatched-new-delete>)
