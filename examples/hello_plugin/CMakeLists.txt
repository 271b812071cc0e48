# An out-of-tree dichflow plugin: its own CMake project, built against an installed dichflow.
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/dichflow/prefix && cmake --build build
#   dichflow run hello.yaml --plugin-path build/plugins
cmake_minimum_required(VERSION 3.22)
project(hello_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)

find_package(dichflow 0.1 CONFIG REQUIRED)

dichflow_add_plugin(hello SOURCES hello_stages.cpp)

# A graph-level test of the plugin, run with ctest.
enable_testing()
dichflow_add_graph_test(hello_graph GRAPH "${CMAKE_CURRENT_SOURCE_DIR}/hello.yaml"
  PLUGIN_PATH "${CMAKE_BINARY_DIR}/plugins" SET greeting=hi)
