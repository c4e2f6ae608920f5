# proto/: the one definition of every message. Generated here (protobuf_generate
# must run from this folder so generated headers are named capture/v1/...).
add_library(capture_proto STATIC capture/v1/scenario.proto capture/v1/sweep.proto)
protobuf_generate(TARGET capture_proto LANGUAGE cpp)
target_include_directories(capture_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(capture_proto PUBLIC protobuf::libprotobuf)
set_target_properties(capture_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(CAPTURE_BUILD_SERVICE)
  # gRPC service.
  add_library(capture_grpc STATIC capture/v1/service.proto)
  protobuf_generate(TARGET capture_grpc LANGUAGE cpp)
  protobuf_generate(TARGET capture_grpc LANGUAGE grpc GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
    PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
  target_include_directories(capture_grpc PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(capture_grpc PUBLIC capture_proto gRPC::grpc++)

  # grpc.health.v1 client stubs (capturectl health, tests). The server uses gRPC's built-in service.
  set(HEALTH_DIR /usr/share/grpc-proto)
  set(HEALTH_OUT ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1)
  add_custom_command(
    OUTPUT ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.pb.h ${HEALTH_OUT}/health.grpc.pb.cc ${HEALTH_OUT}/health.grpc.pb.h
    COMMAND protobuf::protoc -I ${HEALTH_DIR} --cpp_out=${CMAKE_CURRENT_BINARY_DIR} --grpc_out=${CMAKE_CURRENT_BINARY_DIR}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${HEALTH_DIR}/grpc/health/v1/health.proto
    DEPENDS ${HEALTH_DIR}/grpc/health/v1/health.proto
    COMMENT "grpc.health.v1 client stubs")
  add_library(capture_health_proto STATIC ${HEALTH_OUT}/health.pb.cc ${HEALTH_OUT}/health.grpc.pb.cc)
  target_include_directories(capture_health_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(capture_health_proto PUBLIC gRPC::grpc++)

  # DDS types from IDL (idlc, C).
  idlc_generate(TARGET capture_dds_types FILES capture/v1/run_state.idl)
endif()
