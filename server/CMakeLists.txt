# server/: capture-server (gRPC service, run queue + workers, SQLite store, DDS publisher).
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
# Issue 22: the store (SQLite, and PostgreSQL through libpq when libpq-dev is
# installed: scripts/deps.sh installs it), lean: no gRPC, no Eigen.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ IMPORTED_TARGET GLOBAL libpq)
add_library(capture_store STATIC store.cpp store_sqlite.cpp)
target_include_directories(capture_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_store PUBLIC SQLite::SQLite3 capture_text)
if(LIBPQ_FOUND)
  target_sources(capture_store PRIVATE store_postgres.cpp)
  target_compile_definitions(capture_store PUBLIC CAPTURE_HAVE_POSTGRES=1)
  target_link_libraries(capture_store PUBLIC PkgConfig::LIBPQ)
else()
  message(WARNING "libpq not found: capture-server is built without the PostgreSQL store")
endif()
add_library(capture_server_lib STATIC run_manager.cpp service.cpp dds_publisher.cpp log.cpp stored_text.cpp)
target_sources(capture_server_lib PRIVATE sweeps.cpp)  # issue 19: campaigns
target_link_libraries(capture_server_lib PUBLIC capture_scenario capture_grpc capture_dds capture_auth_grpc capture_net capture_store spdlog::spdlog)
add_executable(capture-server main.cpp)
target_link_libraries(capture-server PRIVATE capture_server_lib gRPC::grpc++_reflection)
install(TARGETS capture-server)
# Issue 21: the ROS 2-typed mirror of the live stream (--ros2-topics).
target_sources(capture_server_lib PRIVATE ros2_publisher.cpp)
target_link_libraries(capture_server_lib PUBLIC capture_ros2_dds capture_ros2 capture_urdf)
target_sources(capture_server_lib PRIVATE replica.cpp)  # issue 22: replica mode on a shared store
