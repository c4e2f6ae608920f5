# server/: capture-server (gRPC service, run queue + workers, SQLite store, DDS publisher).
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
add_library(capture_server_lib STATIC store.cpp run_manager.cpp service.cpp dds_publisher.cpp log.cpp)
target_sources(capture_server_lib PRIVATE sweeps.cpp)  # issue 19: campaigns
target_link_libraries(capture_server_lib PUBLIC capture_scenario capture_grpc capture_dds capture_auth_grpc capture_net SQLite::SQLite3 spdlog::spdlog)
add_executable(capture-server main.cpp)
target_link_libraries(capture-server PRIVATE capture_server_lib gRPC::grpc++_reflection)
install(TARGETS capture-server)
target_sources(capture_server_lib PRIVATE replica.cpp)  # issue 22: replica mode on a shared store
