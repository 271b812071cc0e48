# Keyboard teleoperation (raw terminal, key decoding, key scripts): engine-independent library.
add_library(teleop_core STATIC
  teleop_core/src/keys.cpp
  teleop_core/src/terminal.cpp
  teleop_core/src/script.cpp)
target_include_directories(teleop_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/teleop_core/include>)
target_compile_options(teleop_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(teleop_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  # openpty() lives in libutil on older glibc (merged into libc from 2.34; linking util is harmless).
  find_library(DICHFLOW_LIBUTIL util)
  set(_teleop_test_libs teleop_core)
  if(DICHFLOW_LIBUTIL)
    list(APPEND _teleop_test_libs ${DICHFLOW_LIBUTIL})
  endif()
  dichflow_add_gtest(teleop_core_tests
    SOURCES tests/keys_tests.cpp tests/terminal_tests.cpp tests/script_tests.cpp
    LIBS ${_teleop_test_libs}
    LABELS teleop)
endif()
