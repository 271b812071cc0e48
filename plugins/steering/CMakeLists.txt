# Steering rules of DICH (thesis section 3.4) and the teach-replay variant: engine-independent library.
add_library(steering_core STATIC
  lib/src/steering.cpp)
target_include_directories(steering_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib/include>)
target_compile_options(steering_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(steering_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The message type the DICH localiser emits and steering.dich consumes (header only, shared with the
# plugins that produce it: link steering_msgs, include "steering/estimate_msg.hpp").
add_library(steering_msgs INTERFACE)
target_include_directories(steering_msgs INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/stages/include>)
target_link_libraries(steering_msgs INTERFACE dichflow_core)

# The engine adapter: transform steering.dich (see README.md).
dichflow_add_plugin(steering SOURCES stages/steering_stage.cpp LIBS steering_core steering_msgs dichflow_csv)
# steering.shift_peak reads dich.shift's likelihood vector (dich.Shift): only with the dich plugin's messages.
if(TARGET dich_messages)
  target_sources(dichflow_plugin_steering PRIVATE stages/shift_peak_stage.cpp)
  target_link_libraries(dichflow_plugin_steering PRIVATE dich_messages)
  target_compile_definitions(dichflow_plugin_steering PRIVATE DICHFLOW_STEERING_SHIFT_PEAK)
endif()

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(steering_core_tests
    SOURCES tests/steering_tests.cpp
    LIBS steering_core
    LABELS steering)
  dichflow_add_gtest(steering_stage_tests
    SOURCES tests/steering_stage_tests.cpp
    LIBS dichflow_testing steering_msgs
    LABELS steering)
  add_dependencies(steering_stage_tests dichflow_plugin_steering)
endif()
