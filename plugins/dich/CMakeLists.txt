# DICH localization algorithms (thesis chapter 3 + appendix B) as a plain C++ library, independent of the
# dichflow engine. Engine stage adapters live in stages/ and link dich_algo.
include(lib/sources.cmake)  # dich_algo_sources, dich_algo_test_sources (shared with the arm64 cross build, cross/)
add_library(dich_algo STATIC ${dich_algo_sources})
target_include_directories(dich_algo PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Image-folder teaches are read with libjpeg/libpng (lib/src/image_file.cpp), not OpenCV's imgcodecs, whose
# dependencies cost ~35 MB of RSS in every process that loads the dich plugin.
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
target_link_libraries(dich_algo PUBLIC opencv_core opencv_imgproc PRIVATE JPEG::JPEG PNG::PNG TBB::tbb)
# -ffp-contract=fast: -std=c++20 (no GNU extensions) disables FMA contraction, which the NCC kernels rely on.
target_compile_options(dich_algo PRIVATE ${DICHFLOW_WARNINGS} -ffp-contract=fast)
set_target_properties(dich_algo PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(dich_algo_tests
    SOURCES ${dich_algo_test_sources}
    LIBS dich_algo opencv_imgcodecs TBB::tbb
    LABELS dich
    TIMEOUT 300)
  # The same library and tests cross-built for arm64 and run under qemu-user, with and without the dot product
  # (scripts/arm64-test.sh; skipped with a message when the cross packages are absent). Cross build included.
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    add_test(NAME dich_arm64_qemu COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/arm64-test.sh" "${CMAKE_BINARY_DIR}/arm64")
    set_tests_properties(dich_arm64_qemu PROPERTIES LABELS arm64 TIMEOUT 900 SKIP_RETURN_CODE 77)
  endif()
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(dich_algo_bench bench/bench_dich.cpp)
  target_link_libraries(dich_algo_bench PRIVATE dich_algo opencv_imgproc TBB::tbb)
  target_compile_options(dich_algo_bench PRIVATE ${DICHFLOW_WARNINGS})
  # Corridor exploration: similarity matrix / J montage PNGs and accuracies for any parameter set (key=value).
  add_executable(dich_corridor_explore bench/corridor_explore.cpp)
  target_link_libraries(dich_corridor_explore PRIVATE dich_algo opencv_imgcodecs opencv_imgproc)
  target_compile_options(dich_corridor_explore PRIVATE ${DICHFLOW_WARNINGS})
  # Derived repeats of a real video (speed, heading drift, start, degradations) through the Localizer in-process.
  add_executable(dich_derived_explore bench/derived_explore.cpp)
  target_link_libraries(dich_derived_explore PRIVATE dich_algo opencv_videoio opencv_imgproc)
  target_compile_options(dich_derived_explore PRIVATE ${DICHFLOW_WARNINGS})
endif()

# The engine plugin (thin stage adapters over dich_algo). It reads teach records (plugins/record) and draws
# the report figures (libs/plot, always built), so it is built when the record folder is part of the build.
if("record" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  dichflow_add_plugin(dich
    SOURCES stages/plugin.cpp stages/dich_params.cpp stages/teach_memory_resource.cpp
            stages/localization_stages.cpp stages/report_sink.cpp stages/teach_cache_sink.cpp
    LIBS dich_algo record_core plot_core dichflow_csv yaml-cpp dichflow::msgs)
  target_include_directories(dichflow_plugin_dich PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/stages
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stages/include)
  # Other plugins (steering, reports) include dich/messages.hpp through this interface target.
  add_library(dich_messages INTERFACE)
  target_include_directories(dich_messages INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/stages/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(dich_messages INTERFACE dich_algo dichflow_core)
  # In the SDK as dichflow::dich (the messages and the algorithms they carry), so that a new localizer or steering
  # stage can be written out of tree against the DICH plugin's messages. find_package(dichflow) defines it when
  # the libraries dich_algo links (OpenCV imgproc, TBB, libjpeg, libpng) are found (cmake/dichflowConfig.cmake.in).
  set_target_properties(dich_messages PROPERTIES EXPORT_NAME dich)
  set_target_properties(dich_algo PROPERTIES EXPORT_NAME dich_algo)
  install(TARGETS dich_algo dich_messages EXPORT dichflowDichTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY lib/include/dich stages/include/dich DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
  install(EXPORT dichflowDichTargets NAMESPACE dichflow:: DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/dichflow")
  if(DICHFLOW_BUILD_TESTS)
    dichflow_add_gtest(dich_stage_tests SOURCES tests/dich_stage_tests.cpp
      LIBS dich_messages dichflow_testing dichflow::msgs record_core yaml-cpp opencv_imgcodecs opencv_videoio LABELS dich TIMEOUT 300)
    add_dependencies(dich_stage_tests dichflow_plugin_dich dichflow_plugin_testing dichflow_plugin_record)
    target_include_directories(dich_stage_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/stages)  # map_columns.hpp
    # The offline repeat from videos renders its footage with the simulator (plugins/sim, added after this folder:
    # tested by name, not by target); without it that test skips.
    if("sim" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
      add_dependencies(dich_stage_tests dichflow_plugin_sim)
      target_compile_definitions(dich_stage_tests PRIVATE DICHFLOW_HAVE_SIM_PLUGIN=1)
    endif()
  endif()
endif()
