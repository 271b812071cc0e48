# Extremis degradations (extremis_core): contrast reduction (thesis Eq. 5.1), centred occlusion (5.3.2),
# brightness, and derived teach/repeat pairs with exact ground truth (derive.hpp).
add_library(extremis_core STATIC lib/src/extremis.cpp lib/src/derive.cpp)
target_include_directories(extremis_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib/include)
target_link_libraries(extremis_core PUBLIC opencv_core PRIVATE opencv_imgproc)
target_compile_options(extremis_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(extremis_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(extremis_core_tests
    SOURCES tests/extremis_test.cpp tests/derive_test.cpp
    LIBS extremis_core opencv_imgproc
    LABELS extremis)
endif()

# ---- Engine stage adapters: the `extremis` plugin (dichflow_extremis.so) ----------------------------------
# It reads records (plugins/record's record_core) and videos (OpenCV videoio) for extremis.derive.
dichflow_add_plugin(extremis SOURCES stages/extremis_stages.cpp LIBS extremis_core record_core opencv_videoio dichflow::msgs)

if(DICHFLOW_BUILD_TESTS)
  dichflow_add_gtest(extremis_stage_tests
    SOURCES tests/extremis_stage_tests.cpp
    LIBS dichflow_testing dichflow::msgs opencv_imgproc
    LABELS extremis engine)
  add_dependencies(extremis_stage_tests dichflow_plugin_extremis)
endif()

# ---- scripts/accuracy.sh's table and plot writer (docs/accuracy.md) ------------------------------------------
if(TARGET plot_core)
  add_executable(dichflow-accuracy-report tools/accuracy_report.cpp)
  target_link_libraries(dichflow-accuracy-report PRIVATE plot_core dichflow_csv CLI11::CLI11)
  target_compile_options(dichflow-accuracy-report PRIVATE ${DICHFLOW_WARNINGS})
endif()

# The derived-repeat graph end to end on the real dashcam drive (skips without ../shared/data).
if(DICHFLOW_BUILD_TESTS AND "record" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  dichflow_add_gtest(extremis_derive_tests
    SOURCES tests/derive_graph_test.cpp
    LIBS dichflow_testing record_core dichflow_csv opencv_imgproc opencv_videoio
    LABELS accuracy extremis engine
    TIMEOUT 300)
  add_dependencies(extremis_derive_tests dichflow_plugin_extremis dichflow_plugin_record dichflow_plugin_dich)
endif()

# The tracking metrics scripts/accuracy.sh reports (dich_algo's evaluation.cpp): no data needed, quick.
if(DICHFLOW_BUILD_TESTS AND "dich" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  dichflow_add_gtest(accuracy_metrics_tests SOURCES tests/tracking_metrics_test.cpp LIBS dich_algo LABELS accuracy dich)
endif()
