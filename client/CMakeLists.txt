add_executable(capture-sim capture_sim.cpp)
target_link_libraries(capture-sim PRIVATE capture_scenario)
install(TARGETS capture-sim)
