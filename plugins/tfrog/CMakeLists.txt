# YP-Spur client for T-Frog motor boards. libypspur is loaded at run time (dlopen), so neither building
# nor testing needs YP-Spur installed; the tests use a stand-in libypspur.so built below.
add_library(tfrog_client STATIC
  lib/src/client.cpp
  lib/src/client_commands.cpp
  lib/src/client_threads.cpp
  lib/src/supervisor_link.cpp
  lib/src/ypspur_api.cpp)
target_include_directories(tfrog_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>)
target_link_libraries(tfrog_client PUBLIC Threads::Threads PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(tfrog_client PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(tfrog_client PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The engine adapters: resource tfrog.robot, sink tfrog.drive, source tfrog.odometry (see README.md).
dichflow_add_plugin(tfrog
  SOURCES stages/plugin.cpp stages/connection.cpp stages/drive_sink.cpp stages/odometry_source.cpp
  LIBS tfrog_client dichflow::msgs)

# The dead-man supervisor (docs/safety.md): a process of its own with its own libypspur connection. The client
# looks for it beside the module it is linked into, so it lands beside the plugin, built and installed.
add_executable(dichflow-tfrog-supervisor supervisor/supervisor_main.cpp)
target_link_libraries(dichflow-tfrog-supervisor PRIVATE tfrog_client)
target_include_directories(dichflow-tfrog-supervisor PRIVATE lib/src)
target_compile_options(dichflow-tfrog-supervisor PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(dichflow-tfrog-supervisor PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/plugins")
add_dependencies(dichflow_plugin_tfrog dichflow-tfrog-supervisor)
if(NOT DEFINED DICHFLOW_PLUGIN_INSTALL_DIR)
  set(DICHFLOW_PLUGIN_INSTALL_DIR "lib/dichflow/plugins")
endif()
install(TARGETS dichflow-tfrog-supervisor RUNTIME DESTINATION "${DICHFLOW_PLUGIN_INSTALL_DIR}")

if(DICHFLOW_BUILD_TESTS)
  # The stand-in: a shared library named exactly libypspur.so in a directory of its own, so the client
  # loads it through the same dlopen path it uses for the real library (library_path = that directory).
  set(DICHFLOW_YPSPUR_STANDIN_DIR "${CMAKE_BINARY_DIR}/ypspur-standin")
  add_library(ypspur_standin SHARED standin/ypspur_standin.cpp)
  set_target_properties(ypspur_standin PROPERTIES
    OUTPUT_NAME ypspur
    LIBRARY_OUTPUT_DIRECTORY "${DICHFLOW_YPSPUR_STANDIN_DIR}"
    CXX_VISIBILITY_PRESET hidden)
  target_link_libraries(ypspur_standin PRIVATE Threads::Threads)
  target_compile_options(ypspur_standin PRIVATE ${DICHFLOW_WARNINGS})

  dichflow_add_gtest(tfrog_client_tests
    SOURCES tests/tfrog_client_tests.cpp
    LIBS tfrog_client ${CMAKE_DL_LIBS}
    LABELS tfrog
    TIMEOUT 60)
  add_dependencies(tfrog_client_tests ypspur_standin dichflow-tfrog-supervisor)
  target_compile_definitions(tfrog_client_tests PRIVATE
    DICHFLOW_YPSPUR_STANDIN_DIR="${DICHFLOW_YPSPUR_STANDIN_DIR}"
    DICHFLOW_TFROG_SUPERVISOR="$<TARGET_FILE:dichflow-tfrog-supervisor>")

  # Graph-level tests through the engine (and one through the `dichflow` CLI with a real SIGINT).
  dichflow_add_gtest(tfrog_stage_tests
    SOURCES tests/tfrog_stage_tests.cpp
    LIBS dichflow_testing ${CMAKE_DL_LIBS}
    LABELS tfrog
    TIMEOUT 120)
  add_dependencies(tfrog_stage_tests ypspur_standin dichflow_plugin_tfrog dichflow_plugin_testing dichflow)
  target_compile_definitions(tfrog_stage_tests PRIVATE
    DICHFLOW_YPSPUR_STANDIN_DIR="${DICHFLOW_YPSPUR_STANDIN_DIR}"
    DICHFLOW_CLI="$<TARGET_FILE:dichflow>")
  # The CLI test drives the robot from a teleop key script (the teach set-up); skipped without teleop.
  if(TARGET dichflow_plugin_teleop)
    add_dependencies(tfrog_stage_tests dichflow_plugin_teleop)
    target_compile_definitions(tfrog_stage_tests PRIVATE DICHFLOW_HAVE_TELEOP_PLUGIN=1)
  endif()
  # End of route: steering.dich's stop reaches the drive; skipped without the steering plugin.
  if(TARGET dichflow_plugin_steering AND TARGET steering_msgs)
    add_dependencies(tfrog_stage_tests dichflow_plugin_steering)
    target_link_libraries(tfrog_stage_tests PRIVATE steering_msgs)
    target_compile_definitions(tfrog_stage_tests PRIVATE DICHFLOW_HAVE_STEERING_PLUGIN=1)
  endif()
endif()

if(DICHFLOW_BUILD_TESTS)
  # Against the real YP-Spur 1.23.4 (tests/real/tfrog_real_tests.cpp): the unchanged release archive is built
  # once into a cache folder shared by build trees (never into the repository); without the archive the tests
  # skip with a message.
  if(DEFINED ENV{DICHFLOW_CACHE_DIR})
    set(_ypspur_cache_root "$ENV{DICHFLOW_CACHE_DIR}")
  elseif(DEFINED ENV{XDG_CACHE_HOME})
    set(_ypspur_cache_root "$ENV{XDG_CACHE_HOME}/dichflow")
  else()
    set(_ypspur_cache_root "$ENV{HOME}/.cache/dichflow")
  endif()
  set(DICHFLOW_YPSPUR_TARBALL "${PROJECT_SOURCE_DIR}/../shared/vendor/yp-spur-1.23.4.tar.gz" CACHE FILEPATH
      "YP-Spur 1.23.4 release archive for the tests against the real ypspur-coordinator (skipped when absent)")
  set(DICHFLOW_YPSPUR_CACHE_DIR "${_ypspur_cache_root}/ypspur-1.23.4" CACHE PATH
      "Where the tests build YP-Spur once and reuse it")
  dichflow_add_gtest(tfrog_real_tests
    SOURCES tests/real/tfrog_real_tests.cpp
    LABELS tfrog real
    TIMEOUT 600
    RUN_SERIAL)
  add_dependencies(tfrog_real_tests dichflow dichflow_plugin_tfrog dichflow_plugin_testing dichflow-tfrog-supervisor)
  target_compile_definitions(tfrog_real_tests PRIVATE
    DICHFLOW_CLI="$<TARGET_FILE:dichflow>"
    DICHFLOW_YPSPUR_BUILD_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/tests/real/build_ypspur.sh"
    DICHFLOW_YPSPUR_PROBE_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}/tests/real/ypspur_probe.c"
    DICHFLOW_YPSPUR_TARBALL="${DICHFLOW_YPSPUR_TARBALL}"
    DICHFLOW_YPSPUR_CACHE_DIR="${DICHFLOW_YPSPUR_CACHE_DIR}")
endif()
