# Closed-loop navigation in the simulator (thesis section 5.2: "maintain", "converge", "evening"): one teach run,
# then three online repeats through graphs/sim/repeat_online.yaml, each judged from its navigation.yaml.
if("sim" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$" AND "dich" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$"
   AND "steering" MATCHES "^(${DICHFLOW_PLUGIN_FILTER})$")
  # RUN_SERIAL: the tests share one work directory and measure nothing in wall time.
  dichflow_add_gtest(sim_navigation_tests SOURCES sim_navigation_test.cpp LIBS dichflow_core yaml-cpp LABELS sim TIMEOUT 900 RUN_SERIAL)
  add_dependencies(sim_navigation_tests dichflow_plugin_sim dichflow_plugin_dich dichflow_plugin_steering
                   dichflow_plugin_record dichflow_plugin_io)
endif()
