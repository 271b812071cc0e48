# Engine-independent simulator for DICH teach-and-repeat experiments (see README.md).
add_library(sim_core STATIC
  lib/src/world.cpp
  lib/src/texture.cpp
  lib/src/renderer.cpp
  lib/src/drive.cpp
  lib/src/route.cpp
  lib/src/route_io.cpp)
target_include_directories(sim_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/lib/src)
target_link_libraries(sim_core PUBLIC opencv_core PRIVATE opencv_imgproc yaml-cpp dichflow_csv)
target_compile_options(sim_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(sim_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_definitions(sim_core INTERFACE DICHFLOW_SIM_WORLDS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/worlds")

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(sim_core_tests
    SOURCES tests/test_world.cpp tests/test_renderer.cpp tests/test_drive.cpp tests/test_route.cpp tests/test_route_io.cpp
    LIBS sim_core opencv_imgproc opencv_imgcodecs
    LABELS sim)
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(sim_render_bench bench/bench_render.cpp)
  target_link_libraries(sim_render_bench PRIVATE sim_core opencv_imgproc opencv_imgcodecs)
  target_compile_options(sim_render_bench PRIVATE ${DICHFLOW_WARNINGS})
endif()

# ---- Engine stage adapters: the `sim` plugin (dichflow_sim.so) -----------------------------------------
# Message types other plugins may consume (sim.GroundTruth): header-only, needs only the SDK.
add_library(sim_messages INTERFACE)
target_include_directories(sim_messages INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/stages/include)
target_link_libraries(sim_messages INTERFACE dichflow_core)

dichflow_add_plugin(sim
  SOURCES stages/plugin.cpp stages/world_resource.cpp stages/camera_source.cpp stages/drive_sink.cpp
          stages/route_driver.cpp stages/ground_truth.cpp
  LIBS sim_core sim_messages dichflow::msgs)
# The route report draws with plot_core (libs/plot).
if(TARGET plot_core)
  target_sources(dichflow_plugin_sim PRIVATE stages/route_report.cpp)
  target_link_libraries(dichflow_plugin_sim PRIVATE plot_core yaml-cpp)
  target_compile_definitions(dichflow_plugin_sim PRIVATE DICHFLOW_SIM_HAVE_PLOT)
endif()

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(sim_stage_tests
    SOURCES tests/test_sim_stages.cpp
    LIBS sim_core sim_messages dichflow_testing dichflow::msgs
    LABELS sim
    TIMEOUT 300)
  add_dependencies(sim_stage_tests dichflow_plugin_sim)
  if(TARGET dichflow_plugin_testing)
    add_dependencies(sim_stage_tests dichflow_plugin_testing)
  endif()
endif()

if(DICHFLOW_BUILD_BENCHMARKS)
  add_executable(sim_stage_bench bench/bench_stages.cpp)
  target_link_libraries(sim_stage_bench PRIVATE sim_core dichflow_testing dichflow::msgs)
  target_compile_options(sim_stage_bench PRIVATE ${DICHFLOW_WARNINGS})
  add_dependencies(sim_stage_bench dichflow_plugin_sim)
endif()
