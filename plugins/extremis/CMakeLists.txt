# Extremis degradations (extremis_core): contrast reduction (thesis Eq. 5.1) and centred occlusion (5.3.2).
add_library(extremis_core STATIC extremis_core/src/extremis.cpp)
target_include_directories(extremis_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/extremis_core/include)
target_link_libraries(extremis_core PUBLIC opencv_core PRIVATE opencv_imgproc)
target_compile_options(extremis_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(extremis_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(extremis_core_tests
    SOURCES tests/extremis_test.cpp
    LIBS extremis_core opencv_imgproc
    LABELS extremis)
endif()

# ---- Engine stage adapters: the `extremis` plugin (dichflow_extremis.so) ----------------------------------
dichflow_add_plugin(extremis SOURCES stages/extremis_stages.cpp LIBS extremis_core dichflow::msgs)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(extremis_stage_tests
    SOURCES stages/tests/extremis_stage_tests.cpp
    LIBS dichflow_testing dichflow::msgs opencv_imgproc
    LABELS extremis engine)
  add_dependencies(extremis_stage_tests dichflow_plugin_extremis)
endif()
