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
# crc32 (format.cpp): libdeflate's, the same CRC-32 as zlib's, several times faster.
find_library(DICHFLOW_DEFLATE_LIBRARY deflate)
find_path(DICHFLOW_DEFLATE_INCLUDE libdeflate.h)
if(NOT DICHFLOW_DEFLATE_LIBRARY OR NOT DICHFLOW_DEFLATE_INCLUDE)
  message(FATAL_ERROR "record_core needs libdeflate (Debian/Ubuntu: apt-get install libdeflate-dev)")
endif()
# Videos read in place of records (lib/src/video.cpp): FFmpeg's demuxer and decoders (what OpenCV's
# videoio uses too) and libjpeg-turbo for MJPEG straight to luminance.
find_package(PkgConfig REQUIRED)
pkg_check_modules(DICHFLOW_FFMPEG REQUIRED libavformat libavcodec libavutil libswscale)
find_package(JPEG REQUIRED)

add_library(record_core STATIC
  lib/src/format.cpp
  lib/src/metadata.cpp
  lib/src/writer.cpp
  lib/src/reader.cpp
  lib/src/convert.cpp
  lib/src/luminance.cpp
  lib/src/video.cpp)
target_include_directories(record_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_link_libraries(record_core
  PUBLIC opencv_core
  PRIVATE opencv_imgcodecs opencv_videoio yaml-cpp ${DICHFLOW_ZSTD_TARGET} ${DICHFLOW_DEFLATE_LIBRARY} JPEG::JPEG ${CMAKE_DL_LIBS})
# FFmpeg's headers only: its libraries are loaded with dlopen when the first video is opened (video.cpp).
target_include_directories(record_core PRIVATE ${DICHFLOW_FFMPEG_INCLUDE_DIRS} ${DICHFLOW_DEFLATE_INCLUDE})
target_compile_options(record_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(record_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(record_core_tests
    SOURCES tests/record_roundtrip_test.cpp tests/record_errors_test.cpp tests/record_convert_test.cpp tests/record_video_test.cpp
    LIBS record_core opencv_imgcodecs opencv_imgproc opencv_videoio
    LABELS record
    TIMEOUT 120)
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(record_decode_bench bench/record_decode_bench.cpp)
  target_link_libraries(record_decode_bench PRIVATE record_core opencv_imgcodecs opencv_imgproc opencv_videoio)
  target_compile_options(record_decode_bench PRIVATE ${DICHFLOW_WARNINGS})
  target_compile_definitions(record_decode_bench PRIVATE DICHFLOW_SHARED_DATA_DIR="${DICHFLOW_SHARED_DATA_DIR}")
endif()

# ---- Engine stage adapters: the `record` plugin (dichflow_record.so) --------------------------------------
# record.RecordRow (stages/include/record/messages.hpp) for plugins consuming record.reader's rows.
add_library(record_messages INTERFACE)
target_include_directories(record_messages INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/stages/include)
target_link_libraries(record_messages INTERFACE dichflow_core)

dichflow_add_plugin(record SOURCES stages/record_stages.cpp LIBS record_core record_messages dichflow::msgs)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(record_stage_tests
    SOURCES tests/record_stage_tests.cpp
    LIBS record_core record_messages dichflow_testing dichflow::msgs yaml-cpp opencv_imgcodecs opencv_videoio
    LABELS record engine
    TIMEOUT 300)
  add_dependencies(record_stage_tests dichflow_plugin_record dichflow)
  # The tests drive record.writer with io.test_pattern and io.video/io.images (skipped when io is not built).
  foreach(dep dichflow_plugin_io dichflow_plugin_testing)
    if(TARGET ${dep})
      add_dependencies(record_stage_tests ${dep})
    endif()
  endforeach()
  if(TARGET io_headers)
    target_link_libraries(record_stage_tests PRIVATE io_headers)
    target_compile_definitions(record_stage_tests PRIVATE DICHFLOW_HAVE_IO_PLUGIN=1)
  endif()
endif()
