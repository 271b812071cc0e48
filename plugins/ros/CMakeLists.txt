# ROS 1 (Debian 12's packages): live topics (images, odometry, commands in; /cmd_vel, the difference image and
# the DICH localisation out) and bags. Built only when the ROS 1 development packages are there.
#
# lib/    the ROS 1 side behind plain types (C++17: ROS 1's generated message headers do not compile as C++20),
#         include "ros1/bridge.hpp"; a ROS 2 twin would implement the same interface in a library beside it.
# stages/ the engine adapters (C++20, no ROS header).
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(DICHFLOW_ROSCPP QUIET IMPORTED_TARGET roscpp roscpp_serialization rostime)
endif()
find_path(DICHFLOW_ROS_MSGS_INCLUDE NAMES sensor_msgs/CompressedImage.h geometry_msgs/TwistStamped.h)
find_path(DICHFLOW_ROS_NAV_INCLUDE NAMES nav_msgs/Odometry.h)
find_path(DICHFLOW_ROS_STD_INCLUDE NAMES std_msgs/Float64.h)
find_path(DICHFLOW_ROSBAG_INCLUDE NAMES rosbag/bag.h)
find_library(DICHFLOW_ROSBAG_STORAGE_LIB rosbag_storage)
find_library(DICHFLOW_ROSLZ4_LIB roslz4)
find_library(DICHFLOW_CONSOLE_BRIDGE_LIB console_bridge)
# rosbag/bag.h includes pluginlib, which Debian ships in ROS 2's layout (/usr/include/<package>/<package>/...).
set(_ros_extra_includes)
foreach(pkg_header IN ITEMS "pluginlib:pluginlib/class_loader.hpp" "class_loader:class_loader/class_loader.hpp"
                            "rcpputils:rcpputils/shared_library.hpp" "rcutils:rcutils/types.h"
                            "ament_index_cpp:ament_index_cpp/get_package_prefix.hpp")
  string(REPLACE ":" ";" parts "${pkg_header}")
  list(GET parts 0 pkg)
  list(GET parts 1 header)
  find_path(DICHFLOW_ROS_${pkg}_INCLUDE NAMES "${header}" PATH_SUFFIXES "${pkg}")
  list(APPEND _ros_extra_includes DICHFLOW_ROS_${pkg}_INCLUDE)
endforeach()

set(_ros_missing)
if(NOT DICHFLOW_ROSCPP_FOUND)
  list(APPEND _ros_missing "roscpp (libroscpp-dev)")
endif()
foreach(v IN ITEMS DICHFLOW_ROS_MSGS_INCLUDE DICHFLOW_ROS_NAV_INCLUDE DICHFLOW_ROS_STD_INCLUDE DICHFLOW_ROSBAG_INCLUDE
                   DICHFLOW_ROSBAG_STORAGE_LIB DICHFLOW_ROSLZ4_LIB DICHFLOW_CONSOLE_BRIDGE_LIB ${_ros_extra_includes})
  if(NOT ${v})
    list(APPEND _ros_missing "${v}")
  endif()
endforeach()
if(_ros_missing)
  string(REPLACE ";" ", " _ros_missing "${_ros_missing}")
  message(STATUS "plugins/ros: not built, the ROS 1 development packages are missing (${_ros_missing}); scripts/quickstart.sh installs them")
  return()
endif()

add_library(dichflow_ros1 STATIC lib/src/convert.cpp lib/src/ros_types.cpp lib/src/node.cpp lib/src/bag.cpp)
set_target_properties(dichflow_ros1 PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE ON)
target_include_directories(dichflow_ros1 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
set(_ros_private_includes ${DICHFLOW_ROS_MSGS_INCLUDE} ${DICHFLOW_ROSBAG_INCLUDE})
foreach(v IN LISTS _ros_extra_includes)
  list(APPEND _ros_private_includes ${${v}})
endforeach()
target_include_directories(dichflow_ros1 SYSTEM PRIVATE ${_ros_private_includes})
target_link_libraries(dichflow_ros1
  PUBLIC opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs PkgConfig::DICHFLOW_ROSCPP
          ${DICHFLOW_ROSBAG_STORAGE_LIB} ${DICHFLOW_ROSLZ4_LIB} ${DICHFLOW_CONSOLE_BRIDGE_LIB} ${CMAKE_DL_LIBS})
# Deprecation warnings of the ROS headers (boost bind placeholders) are theirs, not ours.
target_compile_options(dichflow_ros1 PRIVATE ${DICHFLOW_WARNINGS} -Wno-deprecated-declarations)
target_compile_definitions(dichflow_ros1 PRIVATE BOOST_BIND_GLOBAL_PLACEHOLDERS)

set(_ros_stage_sources stages/plugin.cpp stages/live_sources.cpp stages/publishers.cpp)
set(_ros_stage_libs dichflow_ros1 dichflow::msgs)
# The bag stages read and write teach records' rows: with the record plugin's message types.
if(TARGET record_messages)
  list(APPEND _ros_stage_sources stages/bags.cpp)
  list(APPEND _ros_stage_libs record_messages)
endif()
dichflow_add_plugin(ros SOURCES ${_ros_stage_sources} LIBS ${_ros_stage_libs})
if(TARGET record_messages)
  target_compile_definitions(dichflow_plugin_ros PRIVATE DICHFLOW_ROS_BAGS=1)
endif()

if(DICHFLOW_BUILD_TESTS)
  # The ROS peer of the tests and of the latency benchmark is the test process itself (a roscpp node,
  # hence C++17 like the library); the dichflow side runs as the real `dichflow` command.
  add_library(ros_test_support STATIC tests/ros_test_support.cpp)
  set_target_properties(ros_test_support PROPERTIES CXX_STANDARD 17)
  target_include_directories(ros_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_include_directories(ros_test_support SYSTEM PRIVATE ${_ros_private_includes})
  target_link_libraries(ros_test_support PUBLIC opencv_core PRIVATE dichflow_ros1 opencv_imgproc opencv_imgcodecs PkgConfig::DICHFLOW_ROSCPP)
  target_compile_options(ros_test_support PRIVATE ${DICHFLOW_WARNINGS} -Wno-deprecated-declarations)
  target_compile_definitions(ros_test_support PRIVATE BOOST_BIND_GLOBAL_PLACEHOLDERS)

  dichflow_add_gtest(ros_convert_tests SOURCES tests/ros_convert_tests.cpp LIBS dichflow_ros1 opencv_imgproc LABELS ros)
  set_target_properties(ros_convert_tests PROPERTIES CXX_STANDARD 17)

  if(TARGET record_core)  # the tests read the records the graphs write
  # One CTest test for the whole executable, not one per test case as dichflow_add_gtest registers them: every
  # process starts its own roscore (2 s idle, 9 s on a loaded 2-core machine) and makes the teach record the
  # repeat cases share, so one process for all of them is what keeps this suite cheap.
  add_executable(ros_live_tests tests/ros_live_tests.cpp "${PROJECT_SOURCE_DIR}/tests/support/test_environment.cpp")
  target_link_libraries(ros_live_tests PRIVATE ros_test_support dichflow_csv opencv_imgcodecs GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_options(ros_live_tests PRIVATE ${DICHFLOW_WARNINGS})
  target_compile_definitions(ros_live_tests PRIVATE DICHFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DICHFLOW_BINARY_DIR="${PROJECT_BINARY_DIR}"
    DICHFLOW_TEST_CACHE_DIR="${PROJECT_BINARY_DIR}/test-plugin-cache" DICHFLOW_SHARED_DATA_DIR="${DICHFLOW_SHARED_DATA_DIR}")
  set_target_properties(ros_live_tests PROPERTIES CXX_STANDARD 17)
  add_test(NAME ros_live_tests COMMAND ros_live_tests)
  set_tests_properties(ros_live_tests PROPERTIES LABELS ros TIMEOUT 300)
  add_dependencies(ros_live_tests dichflow dichflow_plugin_ros dichflow_plugin_testing)
  target_compile_definitions(ros_live_tests PRIVATE DICHFLOW_CLI="$<TARGET_FILE:dichflow>")
  target_link_libraries(ros_live_tests PRIVATE record_core)
  # The graphs' other plugins; some folders come after this one, so ask the filter rather than if(TARGET).
  foreach(p IN ITEMS dich steering record io teleop)
    if(EXISTS "${PROJECT_SOURCE_DIR}/plugins/${p}/CMakeLists.txt" AND "${p}" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
      add_dependencies(ros_live_tests dichflow_plugin_${p})
    else()
      set(_ros_graph_plugins_missing TRUE)
    endif()
  endforeach()
  if(NOT _ros_graph_plugins_missing)
    target_compile_definitions(ros_live_tests PRIVATE DICHFLOW_ROS_GRAPH_PLUGINS=1)
  endif()
  endif()
  if(DICHFLOW_BUILD_BENCHMARKS)
    # Image topic -> /cmd_vel latency through a private roscore (prints its figures; docs/ros.md).
    add_executable(ros_latency_bench bench/ros_latency_bench.cpp)
    set_target_properties(ros_latency_bench PROPERTIES CXX_STANDARD 17)
    target_link_libraries(ros_latency_bench PRIVATE ros_test_support dichflow_ros1 opencv_imgcodecs)
    target_compile_options(ros_latency_bench PRIVATE ${DICHFLOW_WARNINGS})
    target_compile_definitions(ros_latency_bench PRIVATE DICHFLOW_CLI="$<TARGET_FILE:dichflow>" DICHFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(ros_latency_bench dichflow dichflow_plugin_ros)
  endif()
endif()
