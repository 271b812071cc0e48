# libFuzzer targets, built with clang as a project of its own (the main build uses g++): the graph-file loader
# (scripts/fuzz-graph-loader.sh) and the teach record reader (scripts/fuzz-record-reader.sh). The test suite
# runs each briefly; the scripts run them for longer.
cmake_minimum_required(VERSION 3.22)
project(dichflow_fuzz VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(yaml-cpp REQUIRED)
find_package(TBB REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
set(core "${CMAKE_CURRENT_SOURCE_DIR}/../../core")
configure_file("${core}/include/dichflow/version.hpp.in" "${CMAKE_BINARY_DIR}/include/dichflow/version.hpp" @ONLY)

include("${core}/sources.cmake")
add_executable(graph_loader_fuzz graph_loader_fuzz.cpp ${DICHFLOW_CORE_SOURCES})
target_include_directories(graph_loader_fuzz PRIVATE ${core}/include ${core}/src ${CMAKE_BINARY_DIR}/include)
target_compile_options(graph_loader_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(graph_loader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(graph_loader_fuzz PRIVATE yaml-cpp TBB::tbb spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})

# The record reader and metadata parser (plugins/record, record_core without the video/image converters).
find_package(OpenCV REQUIRED COMPONENTS core)
find_library(FUZZ_ZSTD_LIBRARY zstd REQUIRED)
find_library(FUZZ_DEFLATE_LIBRARY deflate REQUIRED)  # format.cpp's CRC-32
set(record "${CMAKE_CURRENT_SOURCE_DIR}/../../plugins/record/lib")
add_executable(record_reader_fuzz record_reader_fuzz.cpp
  ${record}/src/format.cpp ${record}/src/metadata.cpp ${record}/src/reader.cpp ${record}/src/writer.cpp)
target_include_directories(record_reader_fuzz PRIVATE ${record}/include ${OpenCV_INCLUDE_DIRS})
target_compile_options(record_reader_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(record_reader_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(record_reader_fuzz PRIVATE opencv_core yaml-cpp ${FUZZ_DEFLATE_LIBRARY} ${FUZZ_ZSTD_LIBRARY})
