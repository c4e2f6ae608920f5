# core: physics and control only. Eigen, nothing else.
add_library(capture_core STATIC
  model.cpp workspace.cpp kinematics.cpp dynamics.cpp solvers.cpp planners.cpp
  spatial/model.cpp spatial/dynamics.cpp spatial/simulator.cpp
  scenario.cpp summary.cpp simulator.cpp)
target_include_directories(capture_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_core PUBLIC Eigen3::Eigen)
set_target_properties(capture_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
