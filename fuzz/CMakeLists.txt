# libFuzzer targets (clang): scripts/fuzz.sh builds and runs them for a bounded time.
foreach(t fuzz_scenario_json fuzz_simulate)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE capture_scenario)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
# The dashboard's JSON (client/dashboard/view_json.cpp has no DDS, HTTP or gRPC dependency).
add_executable(fuzz_dashboard_json fuzz_dashboard_json.cpp ${PROJECT_SOURCE_DIR}/client/dashboard/view_json.cpp)
target_link_libraries(fuzz_dashboard_json PRIVATE capture_scenario)
target_compile_options(fuzz_dashboard_json PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_dashboard_json PRIVATE -fsanitize=fuzzer)
# The gnuplot script generator: a pure function of client/, built here without the clients.
add_executable(fuzz_plot_script fuzz_plot_script.cpp ${PROJECT_SOURCE_DIR}/client/plot_script.cpp)
target_include_directories(fuzz_plot_script PRIVATE ${PROJECT_SOURCE_DIR}/client)
target_compile_options(fuzz_plot_script PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_plot_script PRIVATE -fsanitize=fuzzer)
# The URDF loader (urdfdom, TinyXML 1, console_bridge are not instrumented; our pre-scan and checks are).
add_executable(fuzz_urdf fuzz_urdf.cpp)
target_link_libraries(fuzz_urdf PRIVATE capture_urdf)
target_compile_options(fuzz_urdf PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_urdf PRIVATE -fsanitize=fuzzer)
