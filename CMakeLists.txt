cmake_minimum_required(VERSION 3.25)
project(capture VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(CAPTURE_BUILD_TESTS "Build the tests (needs GoogleTest, MuJoCo)" ON)
option(CAPTURE_BUILD_BENCH "Build the benchmarks (needs Google Benchmark, MuJoCo)" ON)
option(CAPTURE_SANITIZE "Build with -fsanitize=address,undefined" OFF)

# Same bits on every x86-64 machine: no FMA contraction, no -march=native.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(CAPTURE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(scenario)
add_subdirectory(client)

if(CAPTURE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAPTURE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
