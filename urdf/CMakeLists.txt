# URDF -> spatial model (Debian's urdfdom 3.0.1: TinyXML 1 and console_bridge).
find_package(urdfdom REQUIRED)
add_library(capture_urdf STATIC urdf_loader.cpp)
target_link_libraries(capture_urdf PUBLIC capture_core PRIVATE capture_text urdfdom::urdfdom_model)
set_target_properties(capture_urdf PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CAPTURE_FUZZ)
  # Coverage feedback for libFuzzer from the loader itself (fuzz/fuzz_urdf).
  target_compile_options(capture_urdf PRIVATE -fsanitize=fuzzer-no-link)
endif()
