# server/: capture-server (gRPC service, the run path's parts, the SQLite and PostgreSQL stores,
# the DDS and ROS 2 publishers); docs/server.md draws the parts and their layers.
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
# The store (SQLite, and PostgreSQL through libpq when libpq-dev is
# installed: scripts/deps.sh installs it), lean: no gRPC, no Eigen.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ IMPORTED_TARGET GLOBAL libpq)
add_library(capture_store STATIC
  store.cpp open_store.cpp
  sqlite/schema.cpp sqlite/writer.cpp sqlite/runs.cpp sqlite/sweeps.cpp sqlite/leases.cpp)
target_include_directories(capture_store PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_store PUBLIC SQLite::SQLite3 capture_text)
if(LIBPQ_FOUND)
  target_sources(capture_store PRIVATE
    postgres/connection.cpp postgres/schema.cpp postgres/runs.cpp postgres/sweeps.cpp postgres/leases.cpp)
  target_compile_definitions(capture_store PUBLIC CAPTURE_HAVE_POSTGRES=1)
  target_link_libraries(capture_store PUBLIC PkgConfig::LIBPQ)
else()
  message(WARNING "libpq not found: capture-server is built without the PostgreSQL store")
endif()
add_library(capture_server_lib STATIC
  service.cpp run_manager.cpp          # the gRPC face and the coordinator
  admission.cpp                        # validation, budgets, idempotency, the store insert
  work/local_queue.cpp work/leased_claims.cpp  # the source of work: one server, or replicas
  runner/runner.cpp runner/sinks.cpp   # one run
  fanout/watcher.cpp fanout/fan_out.cpp fanout/remote_watch.cpp  # WatchRun subscribers, publishers
  dds_publisher.cpp ros2_publisher.cpp  # the DDS topics and their ROS 2-typed mirror (--ros2-topics)
  sweeps/sweeps.cpp sweeps/tracker.cpp # campaigns
  active_run.cpp convert.cpp log.cpp stored_text.cpp)
target_link_libraries(capture_server_lib PUBLIC capture_scenario capture_map capture_grpc capture_dds capture_auth_grpc capture_net
                                                capture_store spdlog::spdlog)
target_link_libraries(capture_server_lib PUBLIC capture_ros2_dds capture_ros2 capture_urdf)
# The parts share the heavy gRPC, protobuf and spdlog headers and their templates: compiled as three
# unity sources (six parts each) they are parsed and instantiated three times, not seventeen, and both
# cores stay busy (docs/ci.md).
set_target_properties(capture_server_lib PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
add_executable(capture-server main.cpp)
target_link_libraries(capture-server PRIVATE capture_server_lib gRPC::grpc++_reflection)
install(TARGETS capture-server)
