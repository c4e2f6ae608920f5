add_executable(capture-sim capture_sim.cpp)
target_link_libraries(capture-sim PRIVATE capture_scenario)
install(TARGETS capture-sim)

if(CAPTURE_BUILD_SERVICE)
  add_executable(capturectl capturectl.cpp)
  target_link_libraries(capturectl PRIVATE capture_scenario capture_grpc capture_health_proto capture_dds)
  install(TARGETS capturectl)
endif()
