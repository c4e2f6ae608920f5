# core: physics and control only. Eigen, nothing else.
add_library(capture_core STATIC
  model.cpp workspace.cpp kinematics.cpp dynamics.cpp solvers.cpp planners.cpp
  spatial/model.cpp spatial/dynamics.cpp
  scenario.cpp summary.cpp simulator.cpp)
target_include_directories(capture_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_core PUBLIC Eigen3::Eigen)
set_target_properties(capture_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The spatial simulator (integration engineer, issue 14) joins the library when present.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/spatial/simulator.cpp)
  target_sources(capture_core PRIVATE spatial/simulator.cpp)
endif()
