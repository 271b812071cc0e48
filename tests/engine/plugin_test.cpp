// Plugin loading: real dlopen of real shared libraries, good and deliberately broken.
#include <gtest/gtest.h>

#include <cstdlib>

#include "dichflow/engine.hpp"
#include "dichflow/version.hpp"

namespace {

const std::string kBroken = std::string(DICHFLOW_BINARY_DIR) + "/tests/broken_plugins/";

std::string failure_for(const std::string& kind) {
  dichflow::Engine e(false);
  e.add_plugin_dir(kBroken + kind);
  e.load_search_path();
  std::string all;
  for (auto& f : e.plugin_failures()) all += f.file + ": " + f.message + "\n";
  return all;
}

TEST(Plugins, AbiMismatchNamesFileAndBothVersions) {
  std::string f = failure_for("abi_mismatch");
  EXPECT_NE(f.find("dichflow_abi_mismatch.so: version mismatch"), std::string::npos) << f;
  EXPECT_NE(f.find("(plugin ABI " + std::to_string(DICHFLOW_PLUGIN_ABI_VERSION + 41) + ")"), std::string::npos) << f;
  EXPECT_NE(f.find("this engine is dichflow " DICHFLOW_VERSION_STRING " (plugin ABI " + std::to_string(DICHFLOW_PLUGIN_ABI_VERSION) + ")"),
            std::string::npos) << f;
  EXPECT_NE(f.find("rebuild the plugin"), std::string::npos) << f;
}

TEST(Plugins, OlderEngineVersionRefused) {
  std::string f = failure_for("old_engine");
  EXPECT_NE(f.find("was built against dichflow 0.0.7"), std::string::npos) << f;
}

TEST(Plugins, MissingEntryPoint) {
  std::string f = failure_for("no_entry");
  EXPECT_NE(f.find("dichflow_no_entry.so: not a dichflow plugin: it has no entry point 'dichflow_plugin_descriptor_v1'"), std::string::npos) << f;
}

TEST(Plugins, UndefinedSymbolIsNamedAndDemangled) {
  std::string f = failure_for("undefined_symbol");
  EXPECT_NE(f.find("dichflow_undefined_symbol.so: cannot load: undefined symbol _ZN8vanished6helperEi (vanished::helper(int))"),
            std::string::npos) << f;
}

TEST(Plugins, UnknownTypeErrorMentionsThePluginThatFailed) {
  dichflow::Engine e(false);
  e.add_plugin_dir(kBroken + "abi_mismatch");
  try {
    e.load_string("stages:\n  x: {type: abi.thing}\n");
    FAIL() << "should not load";
  } catch (const dichflow::GraphError& err) {
    std::string s = err.diagnostics().str();
    EXPECT_NE(s.find("unknown stage type 'abi.thing'"), std::string::npos) << s;
    EXPECT_NE(s.find("could not load"), std::string::npos) << s;
    EXPECT_NE(s.find("dichflow_abi_mismatch.so"), std::string::npos) << s;
  }
}

TEST(Plugins, SearchOrderCommandLineThenEnvThenInstall) {
  ::setenv("DICHFLOW_PLUGIN_PATH", (kBroken + "old_engine").c_str(), 1);
  dichflow::Engine e;
  e.add_plugin_dir(kBroken + "no_entry");
  auto path = e.search_path();
  ::unsetenv("DICHFLOW_PLUGIN_PATH");
  ASSERT_GE(path.size(), 3u);
  EXPECT_EQ(path[0].second, "--plugin-path" == path[0].second ? path[0].second : "command line");
  EXPECT_NE(path[0].first.find("no_entry"), std::string::npos);
  EXPECT_EQ(path[1].second, "DICHFLOW_PLUGIN_PATH");
  EXPECT_EQ(path.back().second, "install directory");
}

TEST(Plugins, TestingPluginLoadsFromTheBuildTree) {
  dichflow::Engine e;
  e.load_search_path();
  ASSERT_NE(e.find_stage("test.counter"), nullptr);
  EXPECT_NE(e.find_stage("test.counter")->plugin.find("dichflow_testing.so"), std::string::npos);
  std::string text = dichflow::describe_stage(*e.find_stage("test.counter"), false);
  EXPECT_NE(text.find("count (int)  default: 10  range: [0, inf]"), std::string::npos) << text;
  std::string json = dichflow::describe_stage(*e.find_stage("test.counter"), true);
  EXPECT_NE(json.find("\"name\": \"period\", \"type\": \"double\", \"required\": false, \"default\": 0, \"min\": 0, \"unit\": \"s\""),
            std::string::npos) << json;
}

}  // namespace
