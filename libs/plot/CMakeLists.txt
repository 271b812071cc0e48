# Thesis-style figures (plot_core): similarity / shift maps, x-y paths, line plots — OpenCV drawing only.
# A library, not a plugin: dich.report, sim.route_report, dichflow-sweep and the accuracy report draw with it.
add_library(plot_core STATIC src/plot.cpp src/raster_canvas.cpp src/svg_canvas.cpp src/png.cpp)
target_include_directories(plot_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(PNG REQUIRED)  # save_png (libpng: imgcodecs' dependencies cost ~35 MB of RSS in every graph that plots)
target_link_libraries(plot_core PUBLIC opencv_core PRIVATE opencv_imgproc PNG::PNG)
target_compile_options(plot_core PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(plot_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(DICHFLOW_BUILD_TESTS)
  find_package(EXPAT REQUIRED)  # the SVG tests parse what they check (libexpat1-dev)
  dichflow_add_gtest(plot_core_tests
    SOURCES tests/plot_test.cpp tests/plot_figure_test.cpp
    LIBS plot_core opencv_imgcodecs opencv_imgproc EXPAT::EXPAT
    LABELS plot)
endif()
