# The dichflow command-line tool.
add_executable(dichflow dichflow_main.cpp)
target_link_libraries(dichflow PRIVATE dichflow_core CLI11::CLI11 Threads::Threads)
target_compile_options(dichflow PRIVATE ${DICHFLOW_WARNINGS})
set_target_properties(dichflow PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS dichflow EXPORT dichflowTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
