// Writing a plugin: one shared library, one C-linkage entry point.
//
//   #include <dichflow/plugin.hpp>
//   DICHFLOW_PLUGIN(registry, "hello", "1.0.0", "Greets frames") {
//     registry.stage<HelloStage>();          // HelloStage::spec() returns its StageSpec
//     registry.resource<GreetingTable>();    // GreetingTable::spec() returns its ResourceSpec
//   }
//
// Build it with dichflow_add_plugin() from find_package(dichflow CONFIG). The engine loads it with
// RTLD_NOW | RTLD_LOCAL, reads the descriptor first (plain C, no C++ objects) and refuses a plugin built for
// another plugin ABI or another engine major.minor, naming both versions.
#pragma once

#include <cstdint>

#include "dichflow/stage.hpp"
#include "dichflow/version.hpp"

extern "C" {
// Layout fixed for ever: only fields may be appended, so that old and new engines can read each other's.
struct dichflow_plugin_descriptor {
  std::uint32_t abi_version;   // DICHFLOW_PLUGIN_ABI_VERSION the plugin was compiled with
  const char* engine_version;  // DICHFLOW_VERSION_STRING the plugin was compiled against
  const char* name;
  const char* version;
  const char* description;
  void (*register_types)(void* registrar);  // called with a dichflow::PluginRegistrar*
};
}

#define DICHFLOW_PLUGIN_ENTRY_SYMBOL "dichflow_plugin_descriptor_v1"

namespace dichflow {

class PluginRegistrar {
 public:
  virtual ~PluginRegistrar() = default;
  virtual void add_stage(StageSpec spec) = 0;
  virtual void add_resource(ResourceSpec spec) = 0;

  template <class S>
  void stage() {
    StageSpec s = S::spec();
    s.template factory<S>();
    add_stage(std::move(s));
  }
  template <class R>
  void resource() {
    ResourceSpec r = R::spec();
    r.template factory<R>();
    add_resource(std::move(r));
  }
};

}  // namespace dichflow

#define DICHFLOW_PLUGIN(REGISTRAR, NAME, VERSION, DESCRIPTION)                                          \
  static void dichflow_plugin_register_types_(::dichflow::PluginRegistrar& REGISTRAR);                 \
  extern "C" __attribute__((visibility("default"))) const dichflow_plugin_descriptor*                  \
  dichflow_plugin_descriptor_v1() {                                                                    \
    static const dichflow_plugin_descriptor descriptor{                                                \
        DICHFLOW_PLUGIN_ABI_VERSION, DICHFLOW_VERSION_STRING, NAME, VERSION, DESCRIPTION,              \
        [](void* r) { dichflow_plugin_register_types_(*static_cast<::dichflow::PluginRegistrar*>(r)); }}; \
    return &descriptor;                                                                                \
  }                                                                                                    \
  static void dichflow_plugin_register_types_(::dichflow::PluginRegistrar& REGISTRAR)
