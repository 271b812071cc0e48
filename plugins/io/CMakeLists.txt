# io: video files, image folders, V4L2 cameras; video/image/CSV writers; a display window; test patterns.
# Plain OpenCV inside engine stage adapters (see README.md). lib/: the helpers without engine types (file
# patterns, natural order, number text, display check) and io/test_pattern.hpp; stages/: the plugin.
add_library(io_util STATIC lib/src/io_util.cpp)
target_include_directories(io_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_compile_options(io_util PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(io_util PROPERTIES POSITION_INDEPENDENT_CODE ON)

# io/test_pattern.hpp: the exact pixels of io.test_pattern, for tests in other plugins.
add_library(io_headers INTERFACE)
target_include_directories(io_headers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_link_libraries(io_headers INTERFACE opencv_core)

dichflow_add_plugin(io
  SOURCES stages/plugin.cpp stages/video.cpp stages/images.cpp stages/camera.cpp stages/csv.cpp stages/display.cpp stages/test_pattern.cpp
  LIBS io_util io_headers dichflow_csv opencv_imgproc opencv_imgcodecs opencv_videoio opencv_highgui Threads::Threads dichflow::msgs)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(io_stage_tests
    SOURCES tests/io_stage_tests.cpp
    LIBS io_util io_headers dichflow_csv dichflow_testing dichflow::msgs opencv_imgcodecs opencv_videoio opencv_imgproc
    LABELS io engine
    TIMEOUT 180)
  add_dependencies(io_stage_tests dichflow_plugin_io)
  if(TARGET dichflow_plugin_testing)
    add_dependencies(io_stage_tests dichflow_plugin_testing)
  endif()
endif()
