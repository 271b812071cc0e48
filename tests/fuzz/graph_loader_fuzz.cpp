// libFuzzer entry: any bytes as a graph file. Loading must either succeed or throw GraphError with
// diagnostics; it must never crash, hang, leak or trip a sanitizer.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "dichflow/engine.hpp"
#include "dichflow/msgs/robot.hpp"

namespace {

struct Nothing : dichflow::Stage {};

dichflow::Engine& engine() {
  static dichflow::Engine* e = [] {
    // The loader is what is fuzzed: no plugin types cache file is read or written per input.
    ::setenv("DICHFLOW_PLUGIN_CACHE", "off", 1);
    auto* en = new dichflow::Engine(false);
    using dichflow::msgs::Scalar;
    dichflow::StageSpec src("f.src", "source");
    src.source().output<Scalar>("out", "x").factory<Nothing>();
    src.param<std::int64_t>("count", 3, "n").range(0, 10);
    src.param<std::string>("mode", "a", "m").choices({"a", "b"});
    dichflow::StageSpec mid("f.mid", "transform");
    mid.transform().input<Scalar>("a", "a").optional_input<Scalar>("b", "b").sampled_input<Scalar>("c", "c").output<Scalar>("out", "x").factory<Nothing>();
    mid.param<double>("gain", 1.0, "g").range(-5, 5);
    mid.resource("mem", "f.res", "resource");
    mid.required<std::string>("file", "f").path();
    dichflow::StageSpec snk("f.sink", "sink");
    snk.sink().any_input("in", "x").factory<Nothing>();
    dichflow::ResourceSpec res("f.res", "resource");
    res.param<bool>("flag", false, "b");
    en->add_stage(src);
    en->add_stage(mid);
    en->add_stage(snk);
    en->add_resource(res);
    return en;
  }();
  return *e;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  try {
    dichflow::Graph g = engine().load_string(text, {{"x", "1"}, {"a.gain", "2"}}, "fuzz.yaml", "/nonexistent");
    (void)g.expanded_yaml();
    (void)g.dot();
  } catch (const dichflow::GraphError& e) {
    (void)e.diagnostics().str();
  }
  return 0;
}
