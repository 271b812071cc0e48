# Engine and graph-level tests.
add_subdirectory(broken_plugins)

dichflow_add_gtest(engine_tests
  SOURCES engine/validation_test.cpp engine/executor_test.cpp engine/plugin_test.cpp engine/stop_test.cpp engine/log_test.cpp
    engine/control_path_test.cpp
  LIBS dichflow_core dichflow_testing TBB::tbb
  LABELS engine)
add_dependencies(engine_tests dichflow-plugin-scanner dichflow_plugin_testing broken_abi_mismatch broken_old_engine broken_no_entry
  broken_undefined_symbol broken_crash_on_load)

dichflow_add_gtest(cli_tests SOURCES cli/cli_test.cpp LIBS dichflow_core LABELS cli)
add_dependencies(cli_tests dichflow dichflow_plugin_testing broken_abi_mismatch broken_undefined_symbol)
# The shipped ROS graphs are checked only where plugins/ros is built (the ROS 1 packages are installed).
if(TARGET dichflow_plugin_ros)
  add_dependencies(cli_tests dichflow_plugin_ros)
  target_compile_definitions(cli_tests PRIVATE DICHFLOW_HAVE_ROS_PLUGIN=1)
endif()
# The sweep test runs graphs/extremis/contrast.yaml with dichflow-sweep, which every build with libs/plot
# has (the test fails when it is missing then).
if(TARGET plot_core AND TARGET dichflow_plugin_extremis AND TARGET dichflow_plugin_dich
   AND TARGET dichflow_plugin_record AND TARGET dichflow_plugin_io)
  add_dependencies(cli_tests dichflow_plugin_extremis dichflow_plugin_dich dichflow_plugin_record dichflow_plugin_io)
  if(TARGET dichflow-sweep)
    add_dependencies(cli_tests dichflow-sweep)
  endif()
  target_compile_definitions(cli_tests PRIVATE DICHFLOW_TEST_SWEEP=1)
endif()

# The CMake package: install, build the out-of-tree example plugin against the installed tree, run it.
add_test(NAME install_and_out_of_tree_plugin
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install/install_and_build_example.sh" "${CMAKE_BINARY_DIR}" "${PROJECT_SOURCE_DIR}")
set_tests_properties(install_and_out_of_tree_plugin PROPERTIES TIMEOUT 600 LABELS install RUN_SERIAL TRUE
  ENVIRONMENT "DICHFLOW_CACHE_DIR=${CMAKE_BINARY_DIR}/test-plugin-cache")

# libFuzzer (clang) on the graph loader: a short bounded run here; scripts/fuzz-graph-loader.sh for a long one.
find_program(CLANGXX_FOR_FUZZ clang++)
if(CLANGXX_FOR_FUZZ)
  add_test(NAME fuzz_graph_loader_short
    COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/fuzz-graph-loader.sh" 30 "${CMAKE_BINARY_DIR}/fuzz")
  set_tests_properties(fuzz_graph_loader_short PROPERTIES TIMEOUT 900 LABELS fuzz)
  add_test(NAME fuzz_record_reader_short
    COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/fuzz-record-reader.sh" 30 "${CMAKE_BINARY_DIR}/fuzz-record")
  set_tests_properties(fuzz_record_reader_short PROPERTIES TIMEOUT 900 LABELS fuzz)
endif()

# ASan + UBSan build of the engine and the plugins the shipped graphs use, with the engine, record and dich tests
# and those graphs on small inputs (scripts/sanitize.sh), in a build tree of its own. Not inside a sanitized
# build itself (it would only repeat itself).
if(NOT DICHFLOW_SANITIZE AND "record" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$" AND "dich" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$"
   AND "sim" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  add_test(NAME sanitize_subset COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/sanitize.sh" "${CMAKE_BINARY_DIR}/sanitize")
  set_tests_properties(sanitize_subset PROPERTIES TIMEOUT 2400 LABELS sanitize)
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(engine_bench bench/engine_bench.cpp)
  target_link_libraries(engine_bench PRIVATE dichflow_core)
  add_dependencies(engine_bench dichflow_plugin_testing)
endif()

# The offline repeat graph end to end on small simulated records with known ground truth.
if("sim" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$" AND "dich" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  dichflow_add_gtest(offline_repeat_tests SOURCES offline/offline_repeat_test.cpp LIBS dichflow_core dichflow_csv yaml-cpp LABELS dich TIMEOUT 600 RUN_SERIAL)
  add_dependencies(offline_repeat_tests dichflow_plugin_sim dichflow_plugin_dich dichflow_plugin_record dichflow_plugin_io)
endif()
add_subdirectory(sim_navigation)

# The one plugin layout (docs/architecture.md "Source layout"): every plugin folder and libs/ folder keeps it.
add_test(NAME plugin_layout COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layout/check_layout.cmake)
set_tests_properties(plugin_layout PROPERTIES LABELS layout)
