# scenario/: capture.v1 <-> core conversion, validation, result files.
add_library(capture_scenario STATIC scenario_io.cpp validate.cpp sweep.cpp spatial_io.cpp
            plant_io.cpp sensing_io.cpp actuators_io.cpp)
target_link_libraries(capture_scenario PUBLIC capture_core capture_proto capture_urdf capture_text)
# robot.urdf_file: the source tree's robot library, after the scenario's folder (docs/spatial.md).
target_compile_definitions(capture_scenario PRIVATE CAPTURE_ROBOTS_DIR="${PROJECT_SOURCE_DIR}/robots")
set_target_properties(capture_scenario PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Monte Carlo statistics of sweeps (scenario/statistics.h).
target_sources(capture_scenario PRIVATE statistics.cpp)
