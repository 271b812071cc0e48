# Engine-independent simulator for DICH teach-and-repeat experiments (see README.md).
add_library(sim_core STATIC
  core/src/world.cpp
  core/src/texture.cpp
  core/src/renderer.cpp
  core/src/drive.cpp
  core/src/route.cpp)
target_include_directories(sim_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/core/src)
target_link_libraries(sim_core PUBLIC opencv_core PRIVATE opencv_imgproc yaml-cpp)
target_compile_options(sim_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(sim_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_definitions(sim_core INTERFACE DICHFLOW_SIM_WORLDS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/worlds")

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(sim_core_tests
    SOURCES tests/test_world.cpp tests/test_renderer.cpp tests/test_drive.cpp tests/test_route.cpp
    LIBS sim_core opencv_imgproc opencv_imgcodecs
    LABELS sim)
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(sim_render_bench bench/bench_render.cpp)
  target_link_libraries(sim_render_bench PRIVATE sim_core opencv_imgproc opencv_imgcodecs)
  target_compile_options(sim_render_bench PRIVATE ${DICHFLOW_WARNINGS})
endif()
