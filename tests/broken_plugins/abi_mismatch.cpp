// A plugin built for another plugin ABI: the engine must refuse it, naming both versions.
#include <dichflow/plugin.hpp>
extern "C" __attribute__((visibility("default"))) const dichflow_plugin_descriptor* dichflow_plugin_descriptor_v1() {
  static const dichflow_plugin_descriptor d{DICHFLOW_PLUGIN_ABI_VERSION + 41, DICHFLOW_VERSION_STRING, "abi_mismatch", "1.0", "wrong ABI",
                                            [](void*) {}};
  return &d;
}
