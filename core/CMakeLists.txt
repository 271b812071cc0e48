# The engine library (libdichflow) and the SDK headers plugin authors compile against.
configure_file(include/dichflow/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/include/dichflow/version.hpp" @ONLY)

include(sources.cmake)  # DICHFLOW_CORE_SOURCES (the fuzz build compiles the same list)
add_library(dichflow_core SHARED ${DICHFLOW_CORE_SOURCES})
add_library(dichflow::core ALIAS dichflow_core)
set_target_properties(dichflow_core PROPERTIES
  OUTPUT_NAME dichflow
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  EXPORT_NAME core
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
target_include_directories(dichflow_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(dichflow_core PUBLIC cxx_std_20)
target_compile_options(dichflow_core PRIVATE ${DICHFLOW_WARNINGS})
# The shipped graphs (share/dichflow/graphs, found by include:) relative to the library, in the install tree.
file(RELATIVE_PATH libdir_to_datadir "/${CMAKE_INSTALL_LIBDIR}" "/${CMAKE_INSTALL_DATADIR}")
target_compile_definitions(dichflow_core PRIVATE DICHFLOW_LIBDIR_TO_DATADIR="${libdir_to_datadir}")
# yaml-cpp and TBB stay private: plugins see only the SDK headers.
target_link_libraries(dichflow_core PRIVATE yaml-cpp TBB::tbb spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})

# Learns the types of plugin files the types cache does not know, in a process of its own (plugin_scanner.hpp).
# The engine looks for it in dichflow/ next to its library, so the build tree mirrors the install tree:
# <build>/lib/dichflow/ and <prefix>/<libdir>/dichflow/ (beside the plugins directory, like GStreamer's
# gst-plugin-scanner; a libexec path relative to the library would depend on the libdir layout).
add_executable(dichflow-plugin-scanner src/plugin_scanner_main.cpp)
target_link_libraries(dichflow-plugin-scanner PRIVATE dichflow_core)
target_include_directories(dichflow-plugin-scanner PRIVATE src)
target_compile_options(dichflow-plugin-scanner PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(dichflow-plugin-scanner PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib/dichflow"
  INSTALL_RPATH "$ORIGIN/..")
install(TARGETS dichflow-plugin-scanner RUNTIME DESTINATION "${CMAKE_INSTALL_LIBDIR}/dichflow")

# Graph-level test harness for users' tests (GraphHarness).
add_library(dichflow_testing SHARED src/testing.cpp)
add_library(dichflow::testing ALIAS dichflow_testing)
set_target_properties(dichflow_testing PROPERTIES OUTPUT_NAME dichflow_testing EXPORT_NAME testing
  VERSION ${PROJECT_VERSION} LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
target_link_libraries(dichflow_testing PUBLIC dichflow_core)
target_compile_options(dichflow_testing PRIVATE ${DICHFLOW_WARNINGS})

# Standard messages that need OpenCV (images). Header-only; plugins that use them link dichflow::msgs.
add_library(dichflow_msgs INTERFACE)
add_library(dichflow::msgs ALIAS dichflow_msgs)
set_target_properties(dichflow_msgs PROPERTIES EXPORT_NAME msgs)
target_link_libraries(dichflow_msgs INTERFACE dichflow_core opencv_core)

install(TARGETS dichflow_core dichflow_testing dichflow_msgs EXPORT dichflowTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/dichflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/include/dichflow/version.hpp" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dichflow)

include(CMakePackageConfigHelpers)
set(DICHFLOW_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/dichflow")
install(EXPORT dichflowTargets NAMESPACE dichflow:: DESTINATION "${DICHFLOW_CMAKE_DIR}")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/dichflowConfig.cmake.in"
  "${CMAKE_CURRENT_BINARY_DIR}/dichflowConfig.cmake" INSTALL_DESTINATION "${DICHFLOW_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/dichflowConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/dichflowConfig.cmake" "${CMAKE_CURRENT_BINARY_DIR}/dichflowConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/DichflowPlugin.cmake" DESTINATION "${DICHFLOW_CMAKE_DIR}")
