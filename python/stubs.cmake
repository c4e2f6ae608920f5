# gRPC Python stubs of proto/ (issue 20) for capture.Client: capture/v1/*_pb2.py and
# *_pb2_grpc.py in the package root ${CMAKE_BINARY_DIR}/python, generated at build time
# with Debian's protoc and gRPC Python plugin (protobuf-compiler-grpc). Not grpc_tools'
# bundled protoc: too old for proto3 `optional`. Run from -I proto/, so the generated
# imports read `from capture.v1 import scenario_pb2` and resolve inside the package.
if(CAPTURE_BUILD_SERVICE)
  find_program(CAPTURE_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
  set(CAPTURE_PY_STUB_DIR ${CMAKE_BINARY_DIR}/python/capture/v1)
  set(_capture_stub_protos scenario sweep service)
  set(_capture_stub_sources)
  set(_capture_stub_outputs ${CAPTURE_PY_STUB_DIR}/__init__.py)
  foreach(p IN LISTS _capture_stub_protos)
    list(APPEND _capture_stub_sources ${PROJECT_SOURCE_DIR}/proto/capture/v1/${p}.proto)
    list(APPEND _capture_stub_outputs ${CAPTURE_PY_STUB_DIR}/${p}_pb2.py ${CAPTURE_PY_STUB_DIR}/${p}_pb2_grpc.py)
  endforeach()
  add_custom_command(
    OUTPUT ${_capture_stub_outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CAPTURE_PY_STUB_DIR}
    COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto
            --python_out=${CMAKE_BINARY_DIR}/python --grpc_out=${CMAKE_BINARY_DIR}/python
            --plugin=protoc-gen-grpc=${CAPTURE_GRPC_PYTHON_PLUGIN}
            capture/v1/scenario.proto capture/v1/sweep.proto capture/v1/service.proto
    COMMAND ${CMAKE_COMMAND} -E touch ${CAPTURE_PY_STUB_DIR}/__init__.py
    DEPENDS ${_capture_stub_sources}
    COMMENT "gRPC Python stubs (capture.v1)")
  add_custom_target(capture_python_stubs ALL DEPENDS ${_capture_stub_outputs})
endif()
