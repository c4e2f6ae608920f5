find_package(benchmark REQUIRED)
find_package(mujoco REQUIRED)
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE capture_core mujoco::mujoco benchmark::benchmark)
