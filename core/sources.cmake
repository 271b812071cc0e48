# The engine library's sources, as absolute paths: core/CMakeLists.txt builds them into libdichflow, and
# tests/fuzz/CMakeLists.txt (a project of its own, built with clang) compiles them into the graph-loader fuzzer.
set(DICHFLOW_CORE_SOURCES
  ${CMAKE_CURRENT_LIST_DIR}/src/diagnostics.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/graph_loader.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/resolve.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/registry.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/plugin_cache.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/plugin_scanner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/executor.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_setup.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_dataflow.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_sources.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_background.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_control_path.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/run_stats.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/graph.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/thread_priority.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/engine.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/describe.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/log.cpp
)
