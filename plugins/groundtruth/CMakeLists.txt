# Ground-truth tool logic (groundtruth_core), window-free: key handling, overlay, match file I/O.
add_library(groundtruth_core STATIC groundtruth_core/src/groundtruth.cpp)
target_include_directories(groundtruth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/groundtruth_core/include)
target_link_libraries(groundtruth_core PUBLIC opencv_core PRIVATE opencv_imgproc)
target_compile_options(groundtruth_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(groundtruth_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(groundtruth_core_tests
    SOURCES tests/groundtruth_test.cpp
    LIBS groundtruth_core opencv_imgproc
    LABELS groundtruth)
endif()
