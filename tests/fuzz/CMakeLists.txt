# libFuzzer target for the graph-file loader, built with clang as a project of its own (the main build uses
# g++). scripts/fuzz-graph-loader.sh builds and runs it; the test suite runs it briefly.
cmake_minimum_required(VERSION 3.22)
project(dichflow_fuzz VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(yaml-cpp REQUIRED)
find_package(TBB REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
set(core "${CMAKE_CURRENT_SOURCE_DIR}/../../core")
configure_file("${core}/include/dichflow/version.hpp.in" "${CMAKE_BINARY_DIR}/include/dichflow/version.hpp" @ONLY)

add_executable(graph_loader_fuzz graph_loader_fuzz.cpp
  ${core}/src/diagnostics.cpp ${core}/src/graph_loader.cpp ${core}/src/resolve.cpp ${core}/src/registry.cpp
  ${core}/src/executor.cpp ${core}/src/engine.cpp ${core}/src/describe.cpp ${core}/src/log.cpp
  ${core}/src/plugin_cache.cpp ${core}/src/plugin_scanner.cpp)
target_include_directories(graph_loader_fuzz PRIVATE ${core}/include ${core}/src ${CMAKE_BINARY_DIR}/include)
target_compile_options(graph_loader_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(graph_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(graph_loader_fuzz PRIVATE yaml-cpp TBB::tbb spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})
