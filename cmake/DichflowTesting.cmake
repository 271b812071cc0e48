# Test helpers used inside this source tree.
#
#   dichflow_add_gtest(NAME SOURCES a.cpp b.cpp LIBS lib1 lib2 [LABELS l1 l2] [TIMEOUT seconds] [RUN_SERIAL])
#
# Builds one GoogleTest executable and registers each of its tests with CTest (discovered when the tests
# run, not at build time, so building stays fast). Tests get DICHFLOW_SHARED_DATA_DIR (the ../shared/data
# folder, which may be absent) and DICHFLOW_SOURCE_DIR as compile definitions, and run with the plugin types
# cache in the build tree (tests/support/test_environment.cpp).
set(DICHFLOW_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared real-data sets (tests that need it skip when it is absent)")

function(dichflow_add_gtest name)
  cmake_parse_arguments(ARG "RUN_SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} "${PROJECT_SOURCE_DIR}/tests/support/test_environment.cpp")
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_options(${name} PRIVATE ${DICHFLOW_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    DICHFLOW_SHARED_DATA_DIR="${DICHFLOW_SHARED_DATA_DIR}"
    DICHFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DICHFLOW_BINARY_DIR="${PROJECT_BINARY_DIR}"
    DICHFLOW_TEST_CACHE_DIR="${PROJECT_BINARY_DIR}/test-plugin-cache")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  # Properties go through discovery (tests are only known when they run), so RUN_SERIAL must be given here:
  # set_tests_properties on ${name}_TESTS would see an empty list. Discovery also drops the separators of a
  # list-valued property (CMake 3.25), so several labels become one label joined by commas: `ctest -L engine`
  # and `ctest -L record` both match the label "record,engine" (-L is a regular expression search).
  string(REPLACE ";" "," labels "${ARG_LABELS}")
  set(props TIMEOUT ${ARG_TIMEOUT} LABELS "${labels}")
  if(ARG_RUN_SERIAL)
    list(APPEND props RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES ${props})
endfunction()
