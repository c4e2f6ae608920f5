# auth/: bearer tokens and roles. capture_auth has no transport (the dashboard
# links it); capture_auth_grpc adds gRPC metadata and status codes (the server).
add_library(capture_auth STATIC tokens.cpp)
target_include_directories(capture_auth PUBLIC ${PROJECT_SOURCE_DIR})
add_library(capture_auth_grpc STATIC grpc_auth.cpp)
target_link_libraries(capture_auth_grpc PUBLIC capture_auth gRPC::grpc++)
