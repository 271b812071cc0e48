# dich_algo and its tests alone, for a cross build (scripts/arm64-test.sh: arm64 under qemu-user). A project of
# its own because the whole tree needs arm64 packages Debian 12 cannot install beside the amd64 ones this
# machine builds with (libopencv-imgcodecs-dev:arm64 and the videoio/highgui stack would remove 24 packages);
# dich_algo needs only OpenCV core + imgproc, TBB and GoogleTest, which are co-installable. Left out: the image
# folder reader (evaluation.cpp, OpenCV imgcodecs) and the corridor test that uses it (real JPEG data).
cmake_minimum_required(VERSION 3.22)
project(dich_algo_cross LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(TBB REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
# libopencv-*-dev:arm64 ship the libraries and headers but not OpenCVConfig.cmake (that is in libopencv-dev,
# which pulls in the whole stack).
find_path(DICH_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(DICH_OPENCV_CORE opencv_core REQUIRED)
find_library(DICH_OPENCV_IMGPROC opencv_imgproc REQUIRED)
add_library(dich_opencv INTERFACE)
target_include_directories(dich_opencv SYSTEM INTERFACE ${DICH_OPENCV_INCLUDE_DIR})
target_link_libraries(dich_opencv INTERFACE ${DICH_OPENCV_IMGPROC} ${DICH_OPENCV_CORE})

include(../lib/sources.cmake)
list(FILTER dich_algo_sources EXCLUDE REGEX "/(evaluation|image_file)\\.cpp$")  # image_file.cpp: its JPEG/PNG reader
list(FILTER dich_algo_test_sources EXCLUDE REGEX "/test_corridor\\.cpp$")

set(warnings -Wall -Wextra -Wpedantic -Wno-unused-parameter)
add_library(dich_algo STATIC ${dich_algo_sources})
target_include_directories(dich_algo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../lib/include)
target_link_libraries(dich_algo PUBLIC dich_opencv PRIVATE TBB::tbb)
target_compile_options(dich_algo PRIVATE ${warnings} -ffp-contract=fast)  # as in ../CMakeLists.txt

add_executable(dich_algo_tests ${dich_algo_test_sources})
target_link_libraries(dich_algo_tests PRIVATE dich_algo TBB::tbb GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_options(dich_algo_tests PRIVATE ${warnings})
