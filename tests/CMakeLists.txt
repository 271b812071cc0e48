# Engine and graph-level tests.
add_subdirectory(broken_plugins)

dichflow_add_gtest(engine_tests
  SOURCES engine/validation_test.cpp engine/executor_test.cpp engine/plugin_test.cpp
  LIBS dichflow_core dichflow_testing
  LABELS engine)
add_dependencies(engine_tests dichflow_plugin_testing broken_abi_mismatch broken_old_engine broken_no_entry broken_undefined_symbol)

dichflow_add_gtest(cli_tests SOURCES cli/cli_test.cpp LIBS dichflow_core LABELS cli)
add_dependencies(cli_tests dichflow dichflow_plugin_testing broken_abi_mismatch broken_undefined_symbol)
