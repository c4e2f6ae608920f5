# core: physics and control only. Eigen, nothing else.
#   core/planar/   the planar engine (the paper's model): dynamics, kinematics, its run loop
#   core/spatial/  the spatial engine (URDF trees): dynamics, kinematics, its run loop
#   core/          what both engines share: the IK solvers, the capture laws and
#                  planners, events and summaries, the fixed-capacity types
add_library(capture_core STATIC
  planar/model.cpp planar/workspace.cpp planar/kinematics.cpp planar/dynamics.cpp
  planar/scenario.cpp planar/simulator.cpp
  planar/ik.cpp
  spatial/model.cpp spatial/dynamics.cpp spatial/jacobian.cpp spatial/simulator.cpp
  spatial/reach.cpp spatial/target.cpp spatial/plan3d.cpp spatial/grasp.cpp spatial/wheels.cpp
  solvers.cpp planners.cpp summary.cpp)
target_include_directories(capture_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_core PUBLIC Eigen3::Eigen)
set_target_properties(capture_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Random numbers, the target filters and the sensed target.
target_sources(capture_core PRIVATE uncertainty/rng.cpp uncertainty/filter.cpp uncertainty/sensor.cpp)
# Joint torque saturation; 3-D attitude recovery.
target_sources(capture_core PRIVATE uncertainty/actuators.cpp uncertainty/recovery3d.cpp)
# The plant's deviations from the model.
target_sources(capture_core PRIVATE uncertainty/plant.cpp)
