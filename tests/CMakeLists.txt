find_package(GTest REQUIRED)

# The sanitizer build: the product's code (core, scenario, server, clients) keeps -O2 with ASan + UBSan;
# the test programs' own code is built with ASan only, at -O1. Their cost is the compiler's, not the
# tests': Eigen and GoogleTest template instantiation in large test files (test_solvers.cpp: 58 CPU-s of
# front end alone), and UBSan's instrumentation of every inlined Eigen expression doubled it (in
# a fresh-clone CI run, test objects were 1816 of the ASan build's 3667 CPU-seconds). What the tests call in the
# product is still checked by both sanitizers; UBSan no longer checks the tests' own arithmetic.
if(CAPTURE_SANITIZE)
  add_compile_options(-O1 -fno-sanitize=undefined)
endif()
find_package(mujoco REQUIRED)
include(GoogleTest)

# One test binary per algorithm area; one CTest label each selects what fits
# (ctest -L 'unit|integration'):
#   unit         fast, pure core
#   peer         compared against a peer engine (MuJoCo)
#   integration  whole runs, files, the CLI
#   slow         long campaigns (kept bounded)
#   nosan        (with another label) Release stage only: scripts/test.sh's ASan + UBSan stage skips it
#                (tests/heavy.h: CAPTURE_RELEASE_STAGE_ONLY() does the same for single GoogleTest cases)
# Precompiled headers, built once per stage and reused by every test program (GoogleTest, Eigen and
# the standard library in all of them; the generated protobuf and gRPC headers in those of the
# service): parsing them was about 2 CPU-s of each test object, 4 with gRPC. Only headers go in:
# nothing a test defines comes before them, and a test program's own includes stay as they are.
set(CAPTURE_TEST_PCH_HEADERS gtest/gtest.h Eigen/Core Eigen/Dense algorithm cmath functional map memory random
    string vector)
set(CAPTURE_TEST_PCH_SERVICE_HEADERS ${CAPTURE_TEST_PCH_HEADERS} capture/v1/service.grpc.pb.h capture/v1/sweep.pb.h
    grpcpp/grpcpp.h)
list(TRANSFORM CAPTURE_TEST_PCH_HEADERS REPLACE "(.+)" "<\\1>")
list(TRANSFORM CAPTURE_TEST_PCH_SERVICE_HEADERS REPLACE "(.+)" "<\\1>")
# C++ only: the C sources that the IDL types bring into every program linking the service take none.
set_source_files_properties(${PROJECT_BINARY_DIR}/proto/run_state.c ${PROJECT_BINARY_DIR}/dds/ros2_msgs.c
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
add_library(capture_test_pch OBJECT pch/pch.cpp)
target_link_libraries(capture_test_pch PRIVATE capture_core GTest::gtest)
target_compile_definitions(capture_test_pch PRIVATE CAPTURE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_precompile_headers(capture_test_pch PRIVATE ${CAPTURE_TEST_PCH_HEADERS})
if(CAPTURE_BUILD_SERVICE)
  add_library(capture_test_pch_service OBJECT pch/pch.cpp)
  target_link_libraries(capture_test_pch_service PRIVATE capture_server_lib GTest::gtest)
  target_compile_definitions(capture_test_pch_service PRIVATE CAPTURE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_precompile_headers(capture_test_pch_service PRIVATE ${CAPTURE_TEST_PCH_SERVICE_HEADERS})
endif()
function(capture_test name label)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE CAPTURE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # The service's tests reuse the service's headers; the others the core's (programs that see no Eigen
  # at all take none).
  if("capture_server_lib" IN_LIST ARGN AND TARGET capture_test_pch_service)
    target_precompile_headers(${name} REUSE_FROM capture_test_pch_service)
  elseif(ARGN MATCHES "capture_(core|scenario|urdf|ros2|ros2_run)")
    target_precompile_headers(${name} REUSE_FROM capture_test_pch)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

# The comparisons against MuJoCo (label "peer") check physics, not memory: the sanitizer build leaves
# them out (their three binaries took 166 s of the ASan build's 3700 CPU-seconds in a fresh-clone CI run);
# the code they drive runs under the sanitizers in test_dynamics, test_spatial_dynamics and test_plant.
function(capture_peer_test name)
  if(NOT CAPTURE_SANITIZE)
    capture_test(${name} "peer" ${ARGN})
  endif()
endfunction()

capture_test(test_dynamics "unit" capture_core)
capture_test(test_kinematics "unit" capture_core)
capture_test(test_solvers "unit" capture_core)
capture_test(test_planners "unit" capture_core)
capture_peer_test(test_mujoco capture_core mujoco::mujoco)
capture_test(test_no_alloc "unit" capture_core)
capture_test(test_validation "unit" capture_scenario)
capture_test(test_rigid_target "integration" capture_scenario)
capture_test(test_grasp "integration" capture_scenario)
capture_test(test_wheels "integration" capture_scenario)
capture_test(test_paper_cases "integration" capture_scenario)
capture_test(test_sweep "unit" capture_scenario)
capture_test(test_hostile "unit" capture_scenario)
capture_test(test_api_docs "unit")
capture_test(test_input_hardening "unit" capture_scenario)
# capture-sim run, sweep and compare on hostile names: no raw control byte reaches the terminal.
target_compile_definitions(test_input_hardening PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
add_dependencies(test_input_hardening capture-sim)

# The CLI as a user runs it.
set(SIM $<TARGET_FILE:capture-sim>)
set(SC ${PROJECT_SOURCE_DIR}/scenarios)
add_test(NAME cli.validate_ok COMMAND ${SIM} validate ${SC}/paper_t1_45deg_parametric_lse.json)
add_test(NAME cli.validate_bad COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_bad
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_validate_bad.cmake)
add_test(NAME cli.run_and_compare COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_run
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_run.cmake)
add_test(NAME cli.sweep_index_and_merge COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_sweep
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_sweep.cmake)
set_tests_properties(cli.validate_ok cli.validate_bad cli.run_and_compare PROPERTIES LABELS "integration")
# "nosan": run in the Release stage only (scripts/test.sh; tests/heavy.h says why, per test).
set_tests_properties(cli.sweep_index_and_merge PROPERTIES LABELS "integration;nosan")
capture_test(test_map "unit" capture_plot capture_scenario)
add_test(NAME cli.map COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_map
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_map.cmake)
set_tests_properties(cli.map PROPERTIES LABELS "integration;nosan" TIMEOUT 120)
add_test(NAME cli.plot COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_plot
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_plot.cmake)
set_tests_properties(cli.plot PROPERTIES LABELS "integration")
capture_test(test_plot_hostile "integration" capture_scenario)
target_compile_definitions(test_plot_hostile PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
add_dependencies(test_plot_hostile capture-sim)
add_test(NAME deploy.manifests COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_manifests.py ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.manifests PROPERTIES LABELS "unit")

if(CAPTURE_BUILD_SERVICE)
  capture_test(test_schema_mirror "unit" capture_server_lib)
  capture_test(test_address "unit" capture_net)
  capture_test(test_tokens "unit" capture_auth)
  capture_test(test_dashboard_json "unit" capture_dashboard_json)
  capture_test(test_store "unit" capture_server_lib)
  capture_test(test_service "integration" capture_server_lib capture_health_proto)
  target_compile_definitions(test_service PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>")
  add_dependencies(test_service capture-server)
  capture_test(test_security "integration" capture_server_lib ${CPP_HTTPLIB})
  target_compile_definitions(test_security PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
                                                   CAPTURE_DASHBOARD_BIN="$<TARGET_FILE:capture-dashboard>")
  add_dependencies(test_security capture-server capture-dashboard)
  capture_test(test_dashboard_map "integration" capture_server_lib)
  target_compile_definitions(test_dashboard_map PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
                                                       CAPTURE_DASHBOARD_BIN="$<TARGET_FILE:capture-dashboard>"
                                                       CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
  add_dependencies(test_dashboard_map capture-server capture-dashboard capture-sim)
  capture_test(test_hardening_client "integration" capture_server_lib capture_health_proto)
  target_compile_definitions(test_hardening_client PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
                                                            CAPTURECTL_BIN="$<TARGET_FILE:capturectl>")
  add_dependencies(test_hardening_client capture-server capturectl)
  capture_test(test_input_hardening_server "integration" capture_server_lib)
  target_compile_definitions(test_input_hardening_server PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>")
  add_dependencies(test_input_hardening_server capture-server)
  capture_test(test_faults "fault" capture_server_lib)
  target_compile_definitions(test_faults PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>")
  add_dependencies(test_faults capture-server)
  # Interruptible pacing, stream caps, non-blocking fan-out.
  capture_test(test_streams "integration" capture_server_lib)
  target_compile_definitions(test_streams PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
                                                  CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
  add_dependencies(test_streams capture-server capture-sim)
  # A client in another language: Debian's python3-grpcio with stubs generated from our proto.
  add_test(NAME python_client COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client.py
    --server-bin $<TARGET_FILE:capture-server> --proto-dir ${PROJECT_SOURCE_DIR}/proto
    --scenario ${PROJECT_SOURCE_DIR}/scenarios/paper_t1_45deg_free_shape_lse.json --work ${CMAKE_CURRENT_BINARY_DIR}/python_client)
  set_tests_properties(python_client PROPERTIES LABELS integration TIMEOUT 120)
  # The dashboard in a real browser (Debian's headless Chromium over the DevTools protocol).
  add_test(NAME dashboard_browser COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_dashboard_browser.py
    --server-bin $<TARGET_FILE:capture-server> --dashboard-bin $<TARGET_FILE:capture-dashboard>
    --ctl-bin $<TARGET_FILE:capturectl> --scenario ${PROJECT_SOURCE_DIR}/scenarios/paper_t1_45deg_free_shape_lse.json
    --sim-bin $<TARGET_FILE:capture-sim> --spatial-scenario ${PROJECT_SOURCE_DIR}/scenarios/spatial/servicer_7dof_free_shape_lse_position.json
    --work ${CMAKE_CURRENT_BINARY_DIR}/dashboard_browser)
  set_tests_properties(dashboard_browser PROPERTIES LABELS "browser;nosan" TIMEOUT 180
    ATTACHED_FILES ${CMAKE_CURRENT_BINARY_DIR}/dashboard_browser/dashboard.png)
  add_test(NAME dds_security COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_dds_security.py
    --server-bin $<TARGET_FILE:capture-server> --ctl-bin $<TARGET_FILE:capturectl> --source ${PROJECT_SOURCE_DIR}
    --scenario ${PROJECT_SOURCE_DIR}/scenarios/paper_t1_45deg_free_shape_lse.json --work ${CMAKE_CURRENT_BINARY_DIR}/dds_security)
  set_tests_properties(dds_security PROPERTIES LABELS integration TIMEOUT 120)
endif()
capture_test(test_spatial_dynamics "unit" capture_core)
# The spatial Generalized Jacobian, reaction rows and orientation error (shipped robots: URDF).
capture_test(test_spatial_jacobian "unit" capture_urdf)
capture_test(test_urdf_loader "unit" capture_urdf capture_text)
# Joint losses: Coulomb against its closed form, momentum and energy, inverse dynamics.
capture_test(test_joint_losses "unit" capture_urdf)
# The spatial dynamics against MuJoCo 2.2.2 loading the same URDF text.
capture_peer_test(test_spatial_mujoco capture_urdf mujoco::mujoco)

# Spatial open-loop runs end to end and the validation of URDF scenarios.
capture_test(test_spatial_run "integration" capture_scenario)
target_compile_definitions(test_spatial_run PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
add_dependencies(test_spatial_run capture-sim)
if(CAPTURE_BUILD_SERVICE)
  capture_test(test_spatial_service "integration" capture_server_lib)
  target_compile_definitions(test_spatial_service PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>")
  add_dependencies(test_spatial_service capture-server)
  # A spatial run end to end, fetched with capturectl against capture-sim run.
  target_compile_definitions(test_spatial_service PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>"
                                                          CAPTURECTL_BIN="$<TARGET_FILE:capturectl>")
  add_dependencies(test_spatial_service capture-sim capturectl)
endif()
# URDF text encoding, sweeps over oneof robots.
capture_test(test_spatial_inputs "unit" capture_scenario)
# The spatial closed loop; the paper's planar cases through the spatial engine reproduce the planar one.
capture_test(test_spatial_capture "unit" capture_urdf)
# Reactionless runs from start postures near an algorithmic singularity of servicer_7dof: LSE against LS.
capture_test(test_reactionless_singularity "unit" capture_urdf)
# The robot's limits in spatial runs: MONITOR events, FAIL, OFF, the LSEI braking horizon, the sanity bound.
capture_test(test_joint_limits "unit" capture_scenario)
# test_no_alloc's spatial closed-loop case loads the shipped URDF robots.
target_link_libraries(test_no_alloc PRIVATE capture_urdf)
# The reproduction at the file level: scenarios/paper_*.json against their spatial twins
# (scenarios/spatial/, robots/paper_planar.urdf), trajectory.csv column by column; the shipped 3-D capture.
capture_test(test_spatial_paper "integration" capture_scenario)
target_compile_definitions(test_spatial_paper PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
add_dependencies(test_spatial_paper capture-sim)
# The 3D target's closed-form motion against finite differences and an independent integration.
capture_test(test_spatial_target "unit" capture_core)
# The 3D parametric plan and the free-floating reach shell (shipped robots: URDF).
capture_test(test_spatial_plan3d "unit" capture_urdf)

# capture-sim plot of spatial runs (servicer_7dof LSE and LS, run and plotted once).
capture_test(test_plot_spatial "integration" capture_scenario)
target_compile_definitions(test_plot_spatial PRIVATE CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
add_dependencies(test_plot_spatial capture-sim)

# The live stream's type evolution. dds_legacy_reader is built on the
# v1.0 IDL only (tests/legacy/run_state_v1_0.idl, idlc into this peer alone);
# test_dds_evolution publishes through the server's DDS publisher (new IDL).
if(CAPTURE_BUILD_SERVICE)
  idlc_generate(TARGET capture_dds_legacy_types FILES legacy/run_state_v1_0.idl)
  add_executable(dds_legacy_reader legacy/legacy_reader.cpp)
  target_link_libraries(dds_legacy_reader PRIVATE capture_dds_legacy_types CycloneDDS::ddsc)
  capture_test(test_dds_evolution "integration" capture_server_lib)
  target_compile_definitions(test_dds_evolution PRIVATE LEGACY_READER_BIN="$<TARGET_FILE:dds_legacy_reader>"
                                                         CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>")
  add_dependencies(test_dds_evolution dds_legacy_reader capture-server)
endif()
# Random numbers, the target filters (NEES consistency), sensing in closed loop.
capture_test(test_estimation "unit" capture_core)
capture_test(test_estimation_loop "integration" capture_scenario)

# The plant is not the model. Zero deviations give the old bits, a perturbed
# plant's reaction (LSE) grows linearly with the error, its momentum is conserved, validation names each rule;
# MuJoCo given the plant's parameters agrees with the engines' accelerations and reaction.
capture_test(test_plant "unit" capture_scenario)
capture_peer_test(test_plant_mujoco capture_scenario mujoco::mujoco)
# The grasp after contact: the welded stack (RIGID) and the spring-damper wrench on both bodies (COMPLIANT)
# against MuJoCo given the run's logged states and torques.
capture_peer_test(test_grasp_mujoco capture_scenario mujoco::mujoco)
# SPART's files run open loop and every logged row replayed in MuJoCo (damping, Coulomb friction as applied torque).
capture_peer_test(test_field_mujoco_replay capture_scenario mujoco::mujoco)
# A reactionless capture with LSE on the mounted KUKA iiwa (and its LS twin).
capture_test(test_field_reactionless "integration" capture_scenario)

# Joint torque limits, 3-D attitude recovery.
capture_test(test_actuators "integration" capture_scenario)
capture_test(test_recovery3d "integration" capture_scenario)

# Monte Carlo campaigns (distributions, statistics, the CLI whole / by index / merged).
capture_test(test_campaign "unit" capture_scenario)
add_test(NAME cli.campaign COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_campaign
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_campaign.cmake)
set_tests_properties(cli.campaign PROPERTIES LABELS "integration;nosan")
# Campaigns through the server (SubmitSweep, WatchSweep, GetSweep, CancelSweep).
if(CAPTURE_BUILD_SERVICE)
  capture_test(test_sweep_service "integration" capture_server_lib)
  target_compile_definitions(test_sweep_service PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
    CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>" CAPTURECTL_BIN="$<TARGET_FILE:capturectl>")
  add_dependencies(test_sweep_service capture-server capture-sim capturectl)
endif()
# A second DDS vendor (Fast DDS 2.9) reads the server's ROS 2-typed topics
# (tests/fastdds). Release stage only, not even built under the sanitizers: interoperability, not memory.
if(CAPTURE_BUILD_SERVICE AND NOT CAPTURE_SANITIZE)
  add_subdirectory(fastdds)
endif()

# ROS 2 names and frames, the generated planar URDF (parsed by urdfdom, its
# kinematics against the planar model's).
find_package(urdfdom REQUIRED)
capture_test(test_ros2_frames "unit" capture_ros2 capture_urdf urdfdom::urdfdom_model)
# CDR bytes by hand, ros2msg schemas, the MCAP writer's records and CRCs (against zlib's CRC32 and a parser
# written from the specification), run_mcap's refusals and determinism.
find_package(ZLIB REQUIRED)
capture_test(test_ros2_mcap "unit" capture_ros2_run ZLIB::ZLIB)
# A paper case and a 3-D case recorded by capture-sim run --mcap, read back by the npm MCAP library
# (@mcap/core 2.2.2, with @foxglove/rosmsg2-serialization for the CDR: tests/mcap/package-lock.json) in
# tests/mcap/check.mjs: structure, CRCs, channels, schemas, counts, first and last values against the CSV.
# Release stage only (node and the npm install; not even registered under CAPTURE_SANITIZE). Label npm: they
# fetch packages from the npm registry at test time, which a container build stage leaves out (docs/deploy.md).
find_program(CAPTURE_NODE node)
find_program(CAPTURE_NPM npm)
if(NOT CAPTURE_SANITIZE AND CAPTURE_NODE AND CAPTURE_NPM)
  set(MCAP_CHECK_DIR ${CMAKE_CURRENT_BINARY_DIR}/mcap-check)
  foreach(f package.json package-lock.json check.mjs)
    configure_file(${CMAKE_CURRENT_SOURCE_DIR}/mcap/${f} ${MCAP_CHECK_DIR}/${f} COPYONLY)
  endforeach()
  add_test(NAME mcap.npm_ci COMMAND ${CAPTURE_NPM} ci --prefix ${MCAP_CHECK_DIR} --no-audit --no-fund)
  set_tests_properties(mcap.npm_ci PROPERTIES FIXTURES_SETUP mcap_npm LABELS "integration;nosan;npm" TIMEOUT 300)
  foreach(case paper_t1_45deg_free_shape_lse:planar spatial/servicer_7dof_free_shape_lse_position:spatial)
    string(REPLACE ":" ";" parts ${case})
    list(GET parts 0 scenario)
    list(GET parts 1 kind)
    get_filename_component(name ${scenario} NAME)
    add_test(NAME mcap.check_${name} COMMAND ${CMAKE_COMMAND} -DSIM=${SIM} -DNODE=${CAPTURE_NODE}
      -DCHECK=${MCAP_CHECK_DIR}/check.mjs -DSCENARIO=${SC}/${scenario}.json -DKIND=${kind}
      -DWORK=${CMAKE_CURRENT_BINARY_DIR}/mcap_${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/mcap/check_run.cmake)
    set_tests_properties(mcap.check_${name} PROPERTIES FIXTURES_REQUIRED mcap_npm LABELS "integration;nosan;npm" TIMEOUT 300)
  endforeach()
elseif(NOT CAPTURE_SANITIZE)
  message(FATAL_ERROR "the MCAP reader tests (mcap.*) need node and npm: not found (node: ${CAPTURE_NODE}, npm: "
    "${CAPTURE_NPM}); install the Debian packages nodejs and npm (scripts/deps.sh test)")
endif()
# capturectl fetch --mcap against a real capture-server: the same bytes as capture-sim run --mcap (Release
# stage only: run_mcap itself runs under the sanitizers in test_ros2_mcap).
if(CAPTURE_BUILD_SERVICE AND NOT CAPTURE_SANITIZE)
  capture_test(test_mcap_fetch "integration" capture_server_lib)
  target_compile_definitions(test_mcap_fetch PRIVATE CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>"
    CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>" CAPTURECTL_BIN="$<TARGET_FILE:capturectl>")
  add_dependencies(test_mcap_fetch capture-server capture-sim capturectl)
endif()
# The store contract on both backends (tests/test_store_backends.cpp). The SQLite
# instances are unit tests; the PostgreSQL ones start a throw-away cluster on 127.0.0.1
# (tests/pg_cluster.h) and carry the labels postgres and integration.
if(TARGET PkgConfig::LIBPQ)
add_library(capture_pg_cluster STATIC pg_cluster.cpp)
target_include_directories(capture_pg_cluster PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(capture_pg_cluster PUBLIC PkgConfig::LIBPQ)
add_executable(test_store_backends test_store_backends.cpp)
target_link_libraries(test_store_backends PRIVATE capture_store capture_pg_cluster GTest::gtest_main)
gtest_discover_tests(test_store_backends TEST_FILTER "*/sqlite:SqliteMigration.*:RedactUri.*"
                     PROPERTIES LABELS "unit" DISCOVERY_TIMEOUT 60)
# One process for all the PostgreSQL cases: one throw-away cluster (initdb once), not one per case.
add_test(NAME store_backends_postgres COMMAND test_store_backends "--gtest_filter=*/postgres:PostgresOnly.*:PostgresTls.*")
set_tests_properties(store_backends_postgres PROPERTIES LABELS "postgres;integration" TIMEOUT 120 RUN_SERIAL TRUE)
# The backends' figures (docs/replicas.md, "Store backends"): built on demand only.
add_executable(store_bench EXCLUDE_FROM_ALL store_bench.cpp)
target_link_libraries(store_bench PRIVATE capture_store capture_pg_cluster)
endif()

# Several capture-server replicas (real processes) on one throw-away PostgreSQL
# (tests/pg_cluster.h): kill -9 of a replica mid-run and a survivor paused past its lease, a database
# restart under load (label fault), every replica answering for every run and request_id races across owners
# and replicas (integration). Multi-process and heavy: Release stage only, not built under the
# sanitizers; label postgres selects them (ctest -L postgres).
if(CAPTURE_BUILD_SERVICE AND NOT CAPTURE_SANITIZE AND TARGET capture_pg_cluster)
  add_executable(test_replicas test_replicas.cpp)
  target_link_libraries(test_replicas PRIVATE capture_server_lib capture_pg_cluster capture_health_proto GTest::gtest_main)
  target_compile_definitions(test_replicas PRIVATE CAPTURE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAPTURE_SERVER_BIN="$<TARGET_FILE:capture-server>" CAPTURE_SIM_BIN="$<TARGET_FILE:capture-sim>")
  add_dependencies(test_replicas capture-server capture-sim)
  # One CTest test per case (gtest_discover_tests flattens a list of labels).
  foreach(case KillOneReplicaMidRunLosesAndDuplicatesNothing:fault
               DatabaseRestartFailsSubmitsUnavailableAndCompletesTheAcknowledged:fault
               AnyReplicaAnswersForEveryRun:integration
               RequestIdRacesAcrossOwnersAndReplicas:integration)
    string(REPLACE ":" ";" parts ${case})
    list(GET parts 0 name)
    list(GET parts 1 label)
    add_test(NAME Replicas.${name} COMMAND test_replicas --gtest_filter=Replicas.${name})
    set_tests_properties(Replicas.${name} PROPERTIES LABELS "postgres;nosan;${label}" TIMEOUT 120)
  endforeach()
endif()
# The ROS 2-typed mirror with a Cyclone reader in the process (both stages: the sanitizers see the
# mirror, its reaper thread and its entities; tests/fastdds is Release-only).
if(CAPTURE_BUILD_SERVICE)
  capture_test(test_ros2_mirror "integration" capture_server_lib)
  target_compile_options(test_ros2_mirror PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wno-mismatched-new-delete>)
endif()
