# Steering rules of DICH (thesis section 3.4) and the teach-replay variant: engine-independent library.
add_library(steering_core STATIC
  steering_core/src/steering.cpp)
target_include_directories(steering_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/steering_core/include>)
target_compile_options(steering_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(steering_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(steering_core_tests
    SOURCES tests/steering_tests.cpp
    LIBS steering_core
    LABELS steering)
endif()
