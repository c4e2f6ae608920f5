# gRPC Python stubs of proto/ for capture.Client: capture/v1/*_pb2.py and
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

# The client's tests (Release stage only, like the package: label nosan):
#   python_client_service  capture.Client against a real capture-server on loopback (tests/python/test_client.py)
#   python_notebook        notebooks/paper.ipynb executed headless by jupyter nbconvert (tests/python/test_notebook.py)
if(CAPTURE_BUILD_SERVICE AND CAPTURE_BUILD_TESTS AND CAPTURE_BUILD_CLIENTS)
  set(_capture_py_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "PYTHONDONTWRITEBYTECODE=1" "CAPTURE_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "CAPTURE_SERVER_BIN=$<TARGET_FILE:capture-server>" "CAPTURE_SIM_BIN=$<TARGET_FILE:capture-sim>")
  add_test(NAME python_client_service
           COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_BINARY_DIR}/tests/python_tmp/test_client ${PROJECT_SOURCE_DIR}/tests/python/test_client.py)
  set_tests_properties(python_client_service PROPERTIES LABELS "python;nosan" TIMEOUT 120 ENVIRONMENT "${_capture_py_env}")
  add_test(NAME python_notebook
           COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_BINARY_DIR}/tests/python_tmp/test_notebook ${PROJECT_SOURCE_DIR}/tests/python/test_notebook.py)
  set_tests_properties(python_notebook PROPERTIES LABELS "python;nosan" TIMEOUT 180
    ENVIRONMENT "${_capture_py_env};CAPTURE_NOTEBOOK_OUT=${CMAKE_BINARY_DIR}/tests/python_tmp/notebook"
    ATTACHED_FILES ${CMAKE_BINARY_DIR}/tests/python_tmp/notebook/paper.ipynb)
endif()
