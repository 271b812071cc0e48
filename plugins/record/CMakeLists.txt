# Teach records (record_core): storage format, writer, reader, video/image importers and exporter.
find_package(zstd CONFIG QUIET)
if(TARGET zstd::libzstd_shared)
  set(DICHFLOW_ZSTD_TARGET zstd::libzstd_shared)
else()
  find_library(DICHFLOW_ZSTD_LIBRARY zstd)
  find_path(DICHFLOW_ZSTD_INCLUDE zstd.h)
  if(NOT DICHFLOW_ZSTD_LIBRARY OR NOT DICHFLOW_ZSTD_INCLUDE)
    message(FATAL_ERROR "record_core needs libzstd (Debian/Ubuntu: apt-get install libzstd-dev)")
  endif()
  add_library(dichflow_zstd INTERFACE)
  target_link_libraries(dichflow_zstd INTERFACE ${DICHFLOW_ZSTD_LIBRARY})
  target_include_directories(dichflow_zstd INTERFACE ${DICHFLOW_ZSTD_INCLUDE})
  set(DICHFLOW_ZSTD_TARGET dichflow_zstd)
endif()
find_package(ZLIB REQUIRED)  # crc32 only

add_library(record_core STATIC
  record_core/src/format.cpp
  record_core/src/metadata.cpp
  record_core/src/writer.cpp
  record_core/src/reader.cpp
  record_core/src/convert.cpp)
target_include_directories(record_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/record_core/include)
target_link_libraries(record_core
  PUBLIC opencv_core
  PRIVATE opencv_imgcodecs opencv_videoio yaml-cpp ${DICHFLOW_ZSTD_TARGET} ZLIB::ZLIB)
target_compile_options(record_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(record_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(record_core_tests
    SOURCES tests/record_roundtrip_test.cpp tests/record_errors_test.cpp tests/record_convert_test.cpp
    LIBS record_core opencv_imgcodecs opencv_videoio
    LABELS record
    TIMEOUT 120)
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(record_decode_bench bench/record_decode_bench.cpp)
  target_link_libraries(record_decode_bench PRIVATE record_core opencv_imgcodecs opencv_imgproc)
  target_compile_options(record_decode_bench PRIVATE ${DICHFLOW_WARNINGS})
  target_compile_definitions(record_decode_bench PRIVATE DICHFLOW_SHARED_DATA_DIR="${DICHFLOW_SHARED_DATA_DIR}")
endif()
