# Shared plain C++ libraries: no engine types, no plugin of their own; plugins, tools and apps link them.
add_subdirectory(csv)
add_subdirectory(plot)
