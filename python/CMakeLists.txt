# python/: the Python package `capture` (docs/python.md). The importable package is assembled at
# ${CMAKE_BINARY_DIR}/python/capture: the extension module _core (pybind11, against /usr/bin/python3)
# plus the pure-Python files of python/capture/ (copied at configure time; the glob re-runs on edit).
set(CAPTURE_PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the package is built for (Debian's)")
set(CAPTURE_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)

execute_process(COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -c "import numpy"
                RESULT_VARIABLE _capture_numpy_rc OUTPUT_QUIET ERROR_QUIET)
# pybind11's FindPythonLibsNew (run by find_package): the interpreter is Debian's, never the pyenv python3 on PATH.
set(PYTHON_EXECUTABLE ${CAPTURE_PYTHON_EXECUTABLE} CACHE FILEPATH "" FORCE)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND OR NOT _capture_numpy_rc EQUAL 0)
  set(_capture_py_missing)
  if(NOT pybind11_FOUND)
    list(APPEND _capture_py_missing "pybind11-dev python3-dev")
  endif()
  if(NOT _capture_numpy_rc EQUAL 0)
    list(APPEND _capture_py_missing "python3-numpy (for ${CAPTURE_PYTHON_EXECUTABLE})")
  endif()
  list(JOIN _capture_py_missing ", " _capture_py_missing)
  # With tests on, a missing prerequisite must not make the Python tests vanish silently.
  if(CAPTURE_BUILD_TESTS)
    message(FATAL_ERROR "capture Python package: missing ${_capture_py_missing}: apt-get install them "
                        "(scripts/deps.sh does), or configure with -DCAPTURE_BUILD_PYTHON=OFF")
  endif()
  message(STATUS "capture Python package: skipped (missing ${_capture_py_missing}: scripts/deps.sh installs them)")
  return()
endif()

# NO_EXTRAS: no LTO (link time, and the core's code stays compiled exactly as capture-sim's: -ffp-contract=off per TU).
pybind11_add_module(capture_py_core MODULE NO_EXTRAS src/module.cpp src/model.cpp src/simulate.cpp)
target_link_libraries(capture_py_core PRIVATE capture_scenario)
set_target_properties(capture_py_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CAPTURE_PYTHON_DIR}/capture)

file(GLOB _capture_py_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/capture/*.py)
foreach(f ${_capture_py_files})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${CAPTURE_PYTHON_DIR}/capture/${name} COPYONLY)
endforeach()

# `cmake --install build/dev --component python`: the assembled package (the client's generated stubs
# included) into /usr/bin/python3's site folder under the prefix (/usr/local/lib/python3.11/dist-packages).
# Not part of a plain `cmake --install` (the service images carry no Python).
execute_process(COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -c
                "import sys; print('lib/python%d.%d/dist-packages' % sys.version_info[:2])"
                OUTPUT_VARIABLE _capture_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(CAPTURE_PYTHON_INSTALL_DIR ${_capture_site} CACHE PATH "where the python component installs capture/ (relative: to the prefix)")
install(DIRECTORY ${CAPTURE_PYTHON_DIR}/capture DESTINATION ${CAPTURE_PYTHON_INSTALL_DIR} COMPONENT python
        EXCLUDE_FROM_ALL FILES_MATCHING PATTERN "*.py" PATTERN "*.so" PATTERN "__pycache__" EXCLUDE)

if(CAPTURE_BUILD_TESTS AND CAPTURE_BUILD_CLIENTS)
  # The C++ side of the bit-for-bit checks: H, c, J*, momentum printed in hexfloat.
  add_executable(capture_py_dump ${PROJECT_SOURCE_DIR}/tests/python/dump.cpp)
  target_link_libraries(capture_py_dump PRIVATE capture_urdf)
  # pytest's --basetemp folders and the notebook's output: outside the package root ${CAPTURE_PYTHON_DIR}
  # (on PYTHONPATH), so that no test folder can shadow a module.
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/tests/python_tmp)
  add_test(NAME python_core
           COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_BINARY_DIR}/tests/python_tmp/test_core ${PROJECT_SOURCE_DIR}/tests/python/test_core.py)
  set_tests_properties(python_core PROPERTIES LABELS "python;nosan" TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${CAPTURE_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1;CAPTURE_SIM_BIN=$<TARGET_FILE:capture-sim>;CAPTURE_PY_DUMP=$<TARGET_FILE:capture_py_dump>;CAPTURE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  # capture.load_map against capture-sim map's files (tests/python/test_map.py: small grids, a few seconds).
  add_test(NAME python_map
           COMMAND ${CAPTURE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_BINARY_DIR}/tests/python_tmp/test_map ${PROJECT_SOURCE_DIR}/tests/python/test_map.py)
  set_tests_properties(python_map PROPERTIES LABELS "python;nosan" TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${CAPTURE_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1;CAPTURE_SIM_BIN=$<TARGET_FILE:capture-sim>;CAPTURE_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/stubs.cmake)  # the gRPC stubs of capture.Client
