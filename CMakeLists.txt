cmake_minimum_required(VERSION 3.22)
project(dichflow VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Dataflow graphs for robot vision, and DICH visual teach-and-repeat on them")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DICHFLOW_BUILD_TESTS "Build the test suite" ON)
option(DICHFLOW_BUILD_BENCHMARKS "Build the benchmarks" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer over everything built here (engine, plugins, tests), for a
# build tree of its own (scripts/sanitize.sh; the test suite runs it on a subset). UBSan checks stay
# recoverable only so that tests/sanitize/ubsan.supp can silence third-party findings: the script runs with
# halt_on_error=1, so every other report aborts the process and fails the test that triggered it.
option(DICHFLOW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(DICHFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)

# Where plugins are built and installed; the engine searches the install directory last.
set(DICHFLOW_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/dichflow/plugins")
set(DICHFLOW_PLUGIN_BUILD_DIR "${CMAKE_BINARY_DIR}/plugins")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

set(DICHFLOW_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)

if(DICHFLOW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  include(DichflowTesting)
endif()

include(DichflowPlugin)   # dichflow_add_plugin(), shared with out-of-tree plugin authors

add_subdirectory(core)
# The shipped graphs: installed to <datadir>/dichflow/graphs, where `include:` finds them from any graph (an
# out-of-tree plugin's test including dich/perception.yaml); the build tree mirrors it with a link.
file(MAKE_DIRECTORY "${CMAKE_BINARY_DIR}/share/dichflow")
file(CREATE_LINK "${CMAKE_CURRENT_SOURCE_DIR}/graphs" "${CMAKE_BINARY_DIR}/share/dichflow/graphs" SYMBOLIC)
install(DIRECTORY graphs/ DESTINATION "${CMAKE_INSTALL_DATADIR}/dichflow/graphs" FILES_MATCHING PATTERN "*.yaml")
add_subdirectory(libs)   # shared libraries that are no plugin (csv, plot): before apps/ and plugins/
# Before apps/: the sweep tool is built only with the plot plugin it draws with.
set(DICHFLOW_PLUGIN_FILTER ".*" CACHE STRING "Regular expression: build only the plugin folders whose name matches")
add_subdirectory(apps)

# Each plugin is a folder of its own with a CMakeLists.txt; new ones are picked up without editing this file.
file(GLOB DICHFLOW_PLUGIN_DIRS LIST_DIRECTORIES true "${CMAKE_CURRENT_SOURCE_DIR}/plugins/*")
list(SORT DICHFLOW_PLUGIN_DIRS)
foreach(dir IN LISTS DICHFLOW_PLUGIN_DIRS)
  get_filename_component(plugin_name "${dir}" NAME)
  if(EXISTS "${dir}/CMakeLists.txt" AND plugin_name MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
    add_subdirectory("${dir}")
  endif()
endforeach()

if(DICHFLOW_BUILD_TESTS)
  add_subdirectory(tests)
endif()
