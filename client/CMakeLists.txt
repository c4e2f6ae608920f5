# The map's sweep and tables (map.cpp) without the plotter: the server expands map campaigns with it.
add_library(capture_map STATIC map.cpp)
target_link_libraries(capture_map PUBLIC capture_scenario)
add_library(capture_plot STATIC plot.cpp plot_script.cpp map_script.cpp)
target_link_libraries(capture_plot PUBLIC capture_scenario capture_map)
add_executable(capture-sim capture_sim.cpp)
target_link_libraries(capture-sim PRIVATE capture_scenario capture_plot)
install(TARGETS capture-sim)

if(CAPTURE_BUILD_SERVICE)
  add_executable(capturectl capturectl.cpp)
  target_link_libraries(capturectl PRIVATE capture_scenario capture_plot capture_grpc capture_health_proto capture_dds)
  install(TARGETS capturectl)
endif()

if(CAPTURE_BUILD_SERVICE)
  # The dashboard's page is embedded at build time from client/dashboard/.
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/index.html INDEX_HTML)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/app.js APP_JS)
  # three.js for the 3D view, from Debian's libjs-three (r111, scripts/deps.sh): embedded, never fetched.
  set(CAPTURE_THREE_JS_DIR /usr/share/javascript/three CACHE PATH "libjs-three's folder (build/three.min.js)")
  set(THREE_MIN_JS ${CAPTURE_THREE_JS_DIR}/build/three.min.js)
  set(THREE_ORBIT_JS ${CAPTURE_THREE_JS_DIR}/examples/js/controls/OrbitControls.js)
  if(NOT EXISTS ${THREE_MIN_JS} OR NOT EXISTS ${THREE_ORBIT_JS})
    message(FATAL_ERROR "capture-dashboard needs three.js: ${THREE_MIN_JS} and ${THREE_ORBIT_JS} "
                        "(apt-get install libjs-three, or scripts/deps.sh; or set CAPTURE_THREE_JS_DIR)")
  endif()
  file(READ ${THREE_MIN_JS} THREE_JS)
  file(READ ${THREE_ORBIT_JS} ORBIT_JS)
  configure_file(dashboard/assets.h.in ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.h @ONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS dashboard/index.html dashboard/app.js
               ${THREE_MIN_JS} ${THREE_ORBIT_JS})
  add_library(capture_dashboard_json STATIC dashboard/view_json.cpp)
  target_link_libraries(capture_dashboard_json PUBLIC capture_scenario)
  add_library(capture_dashboard_map STATIC dashboard/map_view.cpp)  # /api/sweeps/<id>/map
  target_link_libraries(capture_dashboard_map PUBLIC capture_dashboard_json capture_plot)  # capture_plot: map::reach_section
  add_executable(capture-dashboard dashboard/main.cpp dashboard/http_guard.cpp)
  target_include_directories(capture-dashboard PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
  find_library(CPP_HTTPLIB cpp-httplib REQUIRED)  # Debian builds cpp-httplib as a shared library
  target_link_libraries(capture-dashboard PRIVATE capture_dashboard_map capture_dashboard_json capture_grpc capture_dds capture_auth capture_net ${CPP_HTTPLIB})
  install(TARGETS capture-dashboard)
endif()

# capture-sim run --mcap, capturectl fetch --mcap (ros2/run_mcap.h).
target_link_libraries(capture-sim PRIVATE capture_ros2_run)
if(CAPTURE_BUILD_SERVICE)
  target_link_libraries(capturectl PRIVATE capture_ros2_run)
endif()
