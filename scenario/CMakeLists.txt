# scenario/: capture.v1 <-> core conversion, validation, result files.
add_library(capture_scenario STATIC scenario_io.cpp validate.cpp sweep.cpp)
target_link_libraries(capture_scenario PUBLIC capture_core capture_proto)
set_target_properties(capture_scenario PROPERTIES POSITION_INDEPENDENT_CODE ON)
