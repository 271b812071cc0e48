# The dichflow command-line tool.
add_executable(dichflow dichflow_main.cpp)
target_link_libraries(dichflow PRIVATE dichflow_core CLI11::CLI11 Threads::Threads)
target_compile_options(dichflow PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(dichflow PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
# Graph loads use the plugin scanner when it is there: building the command line builds it too.
add_dependencies(dichflow dichflow-plugin-scanner)
install(TARGETS dichflow EXPORT dichflowTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Parameter sweeps over a graph (extremis experiments). Draws with plot_core (libs/plot).
if(TARGET plot_core)
  add_executable(dichflow-sweep dichflow_sweep.cpp)
  target_link_libraries(dichflow-sweep PRIVATE dichflow_core plot_core dichflow_csv yaml-cpp CLI11::CLI11)
  target_compile_options(dichflow-sweep PRIVATE ${DICHFLOW_WARNINGS})
  set_target_properties(dichflow-sweep PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  install(TARGETS dichflow-sweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
