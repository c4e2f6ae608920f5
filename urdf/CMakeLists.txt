# URDF -> spatial model (Debian's urdfdom 3.0.1: TinyXML 1 and console_bridge).
find_package(urdfdom REQUIRED)
add_library(capture_urdf STATIC urdf_loader.cpp)
target_link_libraries(capture_urdf PUBLIC capture_core PRIVATE urdfdom::urdfdom_model)
set_target_properties(capture_urdf PROPERTIES POSITION_INDEPENDENT_CODE ON)
