# dichflow_csv: the one CSV reader (and the quoting io.csv writes with), shared by plugins and tools.
add_library(dichflow_csv STATIC src/csv.cpp)
target_include_directories(dichflow_csv PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(dichflow_csv PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(dichflow_csv PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(csv_tests SOURCES tests/csv_test.cpp LIBS dichflow_csv LABELS csv)
endif()
