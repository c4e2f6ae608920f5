# text/: UTF-8 rules shared by every layer that hands text to a protobuf string (no dependencies).
add_library(capture_text STATIC utf8.cpp)
target_include_directories(capture_text PUBLIC ${PROJECT_SOURCE_DIR})
set_target_properties(capture_text PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CAPTURE_FUZZ)
  target_compile_options(capture_text PRIVATE -fsanitize=fuzzer-no-link)
endif()
