# net/: listen addresses, parsed once for the server and the dashboard.
add_library(capture_net STATIC address.cpp)
target_include_directories(capture_net PUBLIC ${PROJECT_SOURCE_DIR})
