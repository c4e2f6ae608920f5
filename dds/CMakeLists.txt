# dds/: the live stream (Cyclone DDS C API). Types come from proto/capture/v1/run_state.idl.
add_library(capture_dds STATIC live.cpp)
target_link_libraries(capture_dds PUBLIC capture_core capture_dds_types CycloneDDS::ddsc)
