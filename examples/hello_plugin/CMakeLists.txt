# An out-of-tree dichflow plugin: its own CMake project, built against an installed dichflow.
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/dichflow/prefix && cmake --build build && ctest --test-dir build
#   dichflow run hello.yaml --plugin-path build/plugins
cmake_minimum_required(VERSION 3.22)
project(hello_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)

find_package(dichflow 0.1 CONFIG REQUIRED)

dichflow_add_plugin(hello SOURCES hello_stages.cpp)

enable_testing()
# A graph-level test of the plugin: `dichflow run hello.yaml`, passing when it exits 0.
dichflow_add_graph_test(hello_graph GRAPH "${CMAKE_CURRENT_SOURCE_DIR}/hello.yaml"
  PLUGIN_PATH "${CMAKE_BINARY_DIR}/plugins" SET greeting=hi)

# A GoogleTest test with dichflow::testing::GraphHarness. The harness searches the default plugin path, so the
# test is given this project's plugin directory through DICHFLOW_PLUGIN_PATH (the installed plugins, test.golden
# among them, are found in dichflow's install directory).
find_package(GTest)
if(GTest_FOUND)
  include(GoogleTest)
  add_executable(hello_tests hello_test.cpp)
  target_link_libraries(hello_tests PRIVATE dichflow::testing GTest::gtest_main)
  add_dependencies(hello_tests dichflow_plugin_hello)  # the tests load the plugin: build it first
  gtest_discover_tests(hello_tests DISCOVERY_MODE PRE_TEST PROPERTIES
    ENVIRONMENT "DICHFLOW_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
endif()

# A stage that reads the DICH plugin's messages, in a graph that includes the shipped DICH perception subgraph
# (dich/perception.yaml, found in dichflow's share/dichflow/graphs). The teach and repeat images are made first,
# by the hello_dich_frames test.
if(TARGET dichflow::dich)
  dichflow_add_plugin(hello_dich SOURCES hello_dich_stages.cpp LIBS dichflow::dich)
  dichflow_add_graph_test(hello_dich_frames GRAPH "${CMAKE_CURRENT_SOURCE_DIR}/make_frames.yaml"
    SET "directory=${CMAKE_BINARY_DIR}/frames")
  set_tests_properties(hello_dich_frames PROPERTIES FIXTURES_SETUP dich_frames)
  dichflow_add_graph_test(hello_dich_graph GRAPH "${CMAKE_CURRENT_SOURCE_DIR}/hello_dich.yaml"
    PLUGIN_PATH "${CMAKE_BINARY_DIR}/plugins" SET "frames=${CMAKE_BINARY_DIR}/frames")
  set_tests_properties(hello_dich_graph PROPERTIES FIXTURES_REQUIRED dich_frames)
endif()
