# proto/: the one definition of every message. Generated here (see
# ../shared PLATFORM notes: protobuf_generate must run from this folder).
add_library(capture_proto STATIC capture/v1/scenario.proto)
protobuf_generate(TARGET capture_proto LANGUAGE cpp)
target_include_directories(capture_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(capture_proto PUBLIC protobuf::libprotobuf)
set_target_properties(capture_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
