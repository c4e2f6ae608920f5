# libFuzzer targets (clang): scripts/fuzz.sh builds and runs them for a bounded time.
foreach(t fuzz_scenario_json fuzz_simulate)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE capture_scenario)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
