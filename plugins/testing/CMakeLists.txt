# Test stages for graph-level tests, written in YAML or C++ (see docs/testing.md):
# counters, workers, joins, failures, golden-file sinks.
dichflow_add_plugin(testing SOURCES stages/testing_stages.cpp)
