# YP-Spur client for T-Frog motor boards. libypspur is loaded at run time (dlopen), so neither building
# nor testing needs YP-Spur installed; the tests use a stand-in libypspur.so built below.
add_library(tfrog_client STATIC
  tfrog_client/src/client.cpp
  tfrog_client/src/ypspur_api.cpp)
target_include_directories(tfrog_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/tfrog_client/include>)
target_link_libraries(tfrog_client PUBLIC Threads::Threads PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(tfrog_client PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(tfrog_client PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  # The stand-in: a shared library named exactly libypspur.so in a directory of its own, so the client
  # loads it through the same dlopen path it uses for the real library (library_path = that directory).
  set(DICHFLOW_YPSPUR_STANDIN_DIR "${CMAKE_BINARY_DIR}/ypspur-standin")
  add_library(ypspur_standin SHARED standin/ypspur_standin.cpp)
  set_target_properties(ypspur_standin PROPERTIES
    OUTPUT_NAME ypspur
    LIBRARY_OUTPUT_DIRECTORY "${DICHFLOW_YPSPUR_STANDIN_DIR}"
    CXX_VISIBILITY_PRESET hidden)
  target_link_libraries(ypspur_standin PRIVATE Threads::Threads)
  target_compile_options(ypspur_standin PRIVATE ${DICHFLOW_WARNINGS})

  dichflow_add_gtest(tfrog_client_tests
    SOURCES tests/tfrog_client_tests.cpp
    LIBS tfrog_client ${CMAKE_DL_LIBS}
    LABELS tfrog
    TIMEOUT 60)
  add_dependencies(tfrog_client_tests ypspur_standin)
  target_compile_definitions(tfrog_client_tests PRIVATE
    DICHFLOW_YPSPUR_STANDIN_DIR="${DICHFLOW_YPSPUR_STANDIN_DIR}")
endif()
