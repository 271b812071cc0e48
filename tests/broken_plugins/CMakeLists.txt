# Deliberately broken plugins for the loader tests, each in a directory of its own so that a test can put
# exactly one of them in the search path.
foreach(kind abi_mismatch old_engine no_entry undefined_symbol crash_on_load)
  add_library(broken_${kind} MODULE ${kind}.cpp)
  target_link_libraries(broken_${kind} PRIVATE dichflow_core)
  set_target_properties(broken_${kind} PROPERTIES PREFIX "" OUTPUT_NAME dichflow_${kind}
    LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests/broken_plugins/${kind}")
endforeach()
