// A plugin built against an older engine release.
#include <dichflow/plugin.hpp>
extern "C" __attribute__((visibility("default"))) const dichflow_plugin_descriptor* dichflow_plugin_descriptor_v1() {
  static const dichflow_plugin_descriptor d{DICHFLOW_PLUGIN_ABI_VERSION, "0.0.7", "old_engine", "1.0", "built for dichflow 0.0.7", [](void*) {}};
  return &d;
}
