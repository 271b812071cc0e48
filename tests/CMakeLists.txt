# Engine and graph-level tests.
add_subdirectory(broken_plugins)

dichflow_add_gtest(engine_tests
  SOURCES engine/validation_test.cpp engine/executor_test.cpp engine/plugin_test.cpp
  LIBS dichflow_core dichflow_testing
  LABELS engine)
add_dependencies(engine_tests dichflow_plugin_testing broken_abi_mismatch broken_old_engine broken_no_entry broken_undefined_symbol)

dichflow_add_gtest(cli_tests SOURCES cli/cli_test.cpp LIBS dichflow_core LABELS cli)
add_dependencies(cli_tests dichflow dichflow_plugin_testing broken_abi_mismatch broken_undefined_symbol)

# The CMake package: install, build the out-of-tree example plugin against the installed tree, run it.
add_test(NAME install_and_out_of_tree_plugin
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install/install_and_build_example.sh" "${CMAKE_BINARY_DIR}" "${PROJECT_SOURCE_DIR}")
set_tests_properties(install_and_out_of_tree_plugin PROPERTIES TIMEOUT 600 LABELS install RUN_SERIAL TRUE)
