# Keyboard teleoperation (raw terminal, key decoding, key scripts): engine-independent library.
add_library(teleop_core STATIC
  lib/src/keys.cpp
  lib/src/terminal.cpp
  lib/src/script.cpp)
target_include_directories(teleop_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>)
target_compile_options(teleop_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(teleop_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The engine adapter: source teleop.keyboard (see README.md).
dichflow_add_plugin(teleop SOURCES stages/keyboard_source.cpp LIBS teleop_core dichflow::msgs)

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
  dichflow_add_gtest(teleop_stage_tests
    SOURCES tests/teleop_stage_tests.cpp
    LIBS dichflow_testing ${_teleop_test_libs}
    LABELS teleop)
  add_dependencies(teleop_stage_tests dichflow_plugin_teleop dichflow_plugin_testing dichflow)
  target_compile_definitions(teleop_stage_tests PRIVATE DICHFLOW_CLI="$<TARGET_FILE:dichflow>")
endif()
