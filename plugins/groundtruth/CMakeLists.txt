# Ground-truth tool logic (groundtruth_core), window-free: key handling, overlay, match file I/O.
add_library(groundtruth_core STATIC lib/src/groundtruth.cpp)
target_include_directories(groundtruth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_link_libraries(groundtruth_core PUBLIC opencv_core PRIVATE opencv_imgproc dichflow_csv)
target_compile_options(groundtruth_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(groundtruth_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(groundtruth_core_tests
    SOURCES tests/groundtruth_test.cpp
    LIBS groundtruth_core opencv_imgproc
    LABELS groundtruth)
endif()

# ---- Engine stage adapter: the `groundtruth` plugin (dichflow_groundtruth.so) -------------------------------
# Reads records with record_core (plugins/record), shows the window with OpenCV HighGUI.
add_library(groundtruth_messages INTERFACE)
target_include_directories(groundtruth_messages INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/stages/include)
target_link_libraries(groundtruth_messages INTERFACE dichflow_core)

# plugins/record is configured after this folder (alphabetical order); targets are resolved at generate time,
# so it is enough that it is built at all.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/../record/CMakeLists.txt" AND "record" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  dichflow_add_plugin(groundtruth SOURCES stages/groundtruth_stage.cpp
    LIBS groundtruth_core record_core groundtruth_messages opencv_highgui opencv_imgcodecs opencv_imgproc Threads::Threads)
  if(DICHFLOW_BUILD_TESTS)
    dichflow_add_gtest(groundtruth_stage_tests
      SOURCES tests/groundtruth_stage_tests.cpp
      LIBS groundtruth_core record_core groundtruth_messages dichflow_testing opencv_imgcodecs opencv_imgproc
      LABELS groundtruth engine
      TIMEOUT 120)
    add_dependencies(groundtruth_stage_tests dichflow_plugin_groundtruth)
  endif()
else()
  message(STATUS "groundtruth: plugin not built (it needs plugins/record, excluded by DICHFLOW_PLUGIN_FILTER)")
endif()
