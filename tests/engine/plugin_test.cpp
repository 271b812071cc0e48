// Plugin loading: real dlopen of real shared libraries, good and deliberately broken.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "dichflow/engine.hpp"
#include "dichflow/version.hpp"

namespace fs = std::filesystem;

namespace {

// Every test of this executable (validation and executor tests load graphs too) writes its plugin types cache
// into a directory of its own, never into the user's ~/.cache.
class TestCacheDirectory : public ::testing::Environment {
 public:
  void SetUp() override {
    fs::create_directories(dir_);
    ::setenv("DICHFLOW_CACHE_DIR", dir_.c_str(), 1);
    ::unsetenv("DICHFLOW_PLUGIN_CACHE");
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

 private:
  fs::path dir_ = fs::temp_directory_path() / ("dichflow_engine_tests_cache_" + std::to_string(::getpid()));
};
[[maybe_unused]] ::testing::Environment* const kTestCacheDirectory = ::testing::AddGlobalTestEnvironment(new TestCacheDirectory);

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

// The plugin types cache: a graph load opens only the plugins it needs. Each test has its own cache directory
// and its own copy of the testing plugin (found first, so that it can be touched and rebuilt).
class PluginCache : public ::testing::Test {
 protected:
  fs::path root = fs::temp_directory_path() /
                  ("dichflow_plugin_cache_" + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::path cache_dir = root / "cache";
  fs::path cache_file = cache_dir / "plugin-types.v1";
  fs::path plugin_dir = root / "plugins";
  fs::path copy = plugin_dir / "dichflow_testing.so";
  std::string saved_cache_dir;

  void SetUp() override {
    fs::create_directories(plugin_dir);
    fs::copy_file(std::string(DICHFLOW_BINARY_DIR) + "/plugins/dichflow_testing.so", copy);
    saved_cache_dir = std::getenv("DICHFLOW_CACHE_DIR") ? std::getenv("DICHFLOW_CACHE_DIR") : "";
    ::setenv("DICHFLOW_CACHE_DIR", cache_dir.c_str(), 1);
    ::unsetenv("DICHFLOW_PLUGIN_CACHE");
    // These tests are about the cache, so they count what is opened in this process: without the plugin
    // scanner, a file the cache does not know is opened here. PluginScanner below runs with it.
    ::setenv("DICHFLOW_PLUGIN_SCANNER", "off", 1);
  }
  void TearDown() override {
    ::setenv("DICHFLOW_CACHE_DIR", saved_cache_dir.c_str(), 1);
    ::unsetenv("DICHFLOW_PLUGIN_CACHE");
    ::unsetenv("DICHFLOW_PLUGIN_SCANNER");
    std::error_code ec;
    fs::remove_all(root, ec);
  }

  // Searches the copy first, then the install directory (the build tree's plugins/). `t.source` and `t.res`
  // are built in, so that a graph can need no plugin at all.
  std::unique_ptr<dichflow::Engine> engine(const std::vector<std::string>& more_dirs = {}) {
    auto e = std::make_unique<dichflow::Engine>(false);
    e->add_plugin_dir(plugin_dir);
    for (auto& d : more_dirs) e->add_plugin_dir(d);
    e->add_stage(dichflow::StageSpec("t.source", "built in").source());
    e->add_resource(dichflow::ResourceSpec("t.res", "built in"));
    return e;
  }
  std::string cache_text() const {
    std::ifstream in(cache_file);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::size_t all_plugins(const std::vector<std::string>& more_dirs = {}) {
    auto e = engine(more_dirs);
    e->load_search_path();
    return e->plugins().size();
  }
  static std::string failures(const dichflow::Engine& e) {
    std::string all;
    for (auto& f : e.plugin_failures()) all += f.file + ": " + f.message + "\n";
    return all;
  }
  static std::string error_of(dichflow::Engine& e, const std::string& yaml) {
    try {
      e.load_string(yaml, {}, "g.yaml");
    } catch (const dichflow::GraphError& err) {
      return err.diagnostics().str();
    }
    return "";
  }
};

const char* kNeedsTesting = "stages:\n  c: {type: test.counter}\n  p: {type: test.print}\nconnections: [c.value -> p.in]\n";
const char* kNeedsNoPlugin = "resources:\n  r: {type: t.res}\nstages:\n  s: {type: t.source}\n";

TEST_F(PluginCache, GraphLoadOpensOnlyThePluginsItNeeds) {
  const std::size_t all = all_plugins();  // also fills the cache
  ASSERT_GE(all, 1u);
  EXPECT_NE(cache_text().find(fs::canonical(copy).string()), std::string::npos) << cache_text();

  auto e = engine();
  e->load_string(kNeedsTesting);
  ASSERT_EQ(e->plugins().size(), 1u);
  EXPECT_EQ(e->plugins()[0].name, "testing");
  EXPECT_TRUE(fs::equivalent(e->plugins()[0].file, copy)) << e->plugins()[0].file;

  auto none = engine();
  none->load_string(kNeedsNoPlugin);
  EXPECT_TRUE(none->plugins().empty());
  // Asking for everything afterwards still finds everything, also in directories the graph load walked.
  none->load_search_path();
  EXPECT_EQ(none->plugins().size(), all);
}

TEST_F(PluginCache, ColdCacheLoadsEverythingOnceThenRecordsIt) {
  ASSERT_FALSE(fs::exists(cache_file));
  auto cold = engine();
  cold->load_string(kNeedsNoPlugin);
  EXPECT_EQ(cold->plugins().size(), all_plugins()) << "without an entry, a file must be opened to learn its types";
  ASSERT_TRUE(fs::exists(cache_file));
  auto warm = engine();
  warm->load_string(kNeedsNoPlugin);
  EXPECT_TRUE(warm->plugins().empty());
}

TEST_F(PluginCache, TouchedOrRebuiltPluginIsLoadedAgain) {
  engine()->load_string(kNeedsNoPlugin);
  ASSERT_TRUE(engine()->plugins().empty());
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    ASSERT_TRUE(e->plugins().empty());
  }
  fs::last_write_time(copy, fs::last_write_time(copy) + std::chrono::seconds(2));  // touched: mtime differs
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    ASSERT_EQ(e->plugins().size(), 1u);
    EXPECT_TRUE(fs::equivalent(e->plugins()[0].file, copy));
  }
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    EXPECT_TRUE(e->plugins().empty()) << "the new version is recorded";
  }
  const auto mtime = fs::last_write_time(copy);
  std::ofstream(copy, std::ios::app | std::ios::binary) << '\0';  // rebuilt: size differs (same mtime)
  fs::last_write_time(copy, mtime);
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    ASSERT_EQ(e->plugins().size(), 1u);
    EXPECT_TRUE(fs::equivalent(e->plugins()[0].file, copy));
  }
}

TEST_F(PluginCache, CorruptCacheIsIgnoredAndRebuilt) {
  const std::size_t all = all_plugins();
  const std::string good = cache_text();
  const std::string header = good.substr(0, good.find('\n', good.find('\n') + 1) + 1);
  for (const std::string& bad : {std::string("\x7f""ELF\x02\x01 not a cache at all\n"), header + "plugin\t123\t45",
                                 header + "plugin\tbig\tsmall\t/x\tx\t\t\n", std::string()}) {
    std::ofstream(cache_file, std::ios::trunc | std::ios::binary) << bad;
    auto e = engine();
    ASSERT_NO_THROW(e->load_string(kNeedsTesting));
    EXPECT_EQ(e->plugins().size(), all) << "corrupt cache: trust nothing, load everything";
    EXPECT_EQ(cache_text().rfind("dichflow plugin types cache v1\n", 0), 0u) << cache_text();
    auto next = engine();
    next->load_string(kNeedsTesting);
    EXPECT_EQ(next->plugins().size(), 1u) << "rebuilt";
  }
}

TEST_F(PluginCache, EachEngineBuildHasItsOwnEntries) {
  // Several build trees and an install share one cache. Another engine's entries are not trusted, and are
  // kept (not thrashed) until that engine's library changes.
  const std::size_t all = all_plugins();
  const std::string good = cache_text();
  const std::size_t engine_line = good.find('\n') + 1, plugins_start = good.find('\n', engine_line) + 1;
  const fs::path other_lib = root / "libdichflow-other.so";
  std::ofstream(other_lib) << "another engine";
  const auto stamp = [&] {
    struct stat st {};
    ::stat(other_lib.c_str(), &st);
    return std::to_string(st.st_size) + "\t" + std::to_string(st.st_mtim.tv_sec * 1'000'000'000LL + st.st_mtim.tv_nsec);
  };
  const std::string other = "engine\t9.9.9\t1\t" + fs::canonical(other_lib).string() + "\t" + stamp() + "\n";
  std::ofstream(cache_file, std::ios::trunc) << good.substr(0, engine_line) << other << good.substr(plugins_start);
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    EXPECT_EQ(e->plugins().size(), all) << "entries written by another engine build are not this engine's";
  }
  EXPECT_NE(cache_text().find("engine\t9.9.9\t"), std::string::npos) << cache_text();
  {
    auto e = engine();
    e->load_string(kNeedsNoPlugin);
    EXPECT_TRUE(e->plugins().empty());
  }
  std::ofstream(other_lib, std::ios::app) << ", rebuilt";
  fs::last_write_time(copy, fs::last_write_time(copy) + std::chrono::seconds(2));  // so that the cache is rewritten
  engine()->load_string(kNeedsNoPlugin);
  EXPECT_EQ(cache_text().find("engine\t9.9.9\t"), std::string::npos) << "a rebuilt engine's old entries go\n" << cache_text();
}

TEST_F(PluginCache, UnwritableCacheDirectoryIsNotAnError) {
  const std::size_t all = all_plugins();
  std::ofstream(root / "a-file") << "x";
  ::setenv("DICHFLOW_CACHE_DIR", (root / "a-file" / "cache").c_str(), 1);
  for (int i = 0; i < 2; ++i) {
    auto e = engine();
    ASSERT_NO_THROW(e->load_string(kNeedsTesting));
    EXPECT_EQ(e->plugins().size(), all);
  }
}

TEST_F(PluginCache, DisabledByEnvironment) {
  const std::size_t all = all_plugins();  // a warm cache, which must then be ignored
  ::setenv("DICHFLOW_PLUGIN_CACHE", "off", 1);
  auto e = engine();
  e->load_string(kNeedsNoPlugin);
  EXPECT_EQ(e->plugins().size(), all);
  ::setenv("DICHFLOW_CACHE_DIR", (root / "unused").c_str(), 1);
  engine()->load_string(kNeedsTesting);
  EXPECT_FALSE(fs::exists(root / "unused")) << "a disabled cache is not written either";
}

TEST_F(PluginCache, UnknownTypeGivesExactlyTheErrorOfAFullLoad) {
  const std::string broken = kBroken + "abi_mismatch";
  const std::string typo = "resources:\n  r: {type: t.rez}\nstages:\n  c: {type: test.countr}\n  p: {type: test.print}\n"
                           "connections: [c.value -> p.in]\n";
  ::setenv("DICHFLOW_PLUGIN_CACHE", "off", 1);
  auto full = engine({broken});
  const std::string expected = error_of(*full, typo);
  ASSERT_NE(expected.find("unknown stage type 'test.countr'"), std::string::npos) << expected;
  ASSERT_NE(expected.find("did you mean 'test.counter'"), std::string::npos) << expected;
  ASSERT_NE(expected.find("unknown resource type 't.rez'"), std::string::npos) << expected;
  ASSERT_NE(expected.find("could not load " + fs::weakly_canonical(broken).string() + "/dichflow_abi_mismatch.so"), std::string::npos) << expected;
  ::unsetenv("DICHFLOW_PLUGIN_CACHE");
  for (int i = 0; i < 2; ++i) {  // cold, then warm: the lazy pass opened only 'testing' and must be undone
    auto e = engine({broken});
    EXPECT_EQ(error_of(*e, typo), expected);
    EXPECT_EQ(e->plugins().size(), full->plugins().size());
    EXPECT_EQ(failures(*e), failures(*full));
  }
}

TEST_F(PluginCache, BrokenPluginIsTriedEveryTimeAndNeverCached) {
  const std::string broken = kBroken + "abi_mismatch";
  for (int i = 0; i < 2; ++i) {
    auto e = engine({broken});
    e->load_string(kNeedsNoPlugin);
    EXPECT_NE(failures(*e).find("dichflow_abi_mismatch.so: version mismatch"), std::string::npos) << failures(*e);
  }
  EXPECT_EQ(cache_text().find("abi_mismatch"), std::string::npos) << cache_text();
  EXPECT_NE(cache_text().find("\ttesting\t"), std::string::npos) << cache_text();
}

// The plugin scanner: the files the cache does not know are opened in a process of its own, so that a cold
// cache no longer maps every plugin (and its libraries) into this one.
class PluginScanner : public PluginCache {
 protected:
  void SetUp() override {
    PluginCache::SetUp();
    ::unsetenv("DICHFLOW_PLUGIN_SCANNER");  // the one next to the engine library, in the build tree
  }
  std::size_t cached_plugins() const {
    const std::string text = cache_text();
    std::size_t n = 0;
    for (std::size_t at = text.find("\nplugin\t"); at != std::string::npos; at = text.find("\nplugin\t", at + 1)) ++n;
    return n;
  }
  // What a cold load of `yaml` reports with the in-process loader (DICHFLOW_PLUGIN_SCANNER=off).
  std::string in_process_failures(const std::vector<std::string>& dirs, const char* yaml) {
    ::setenv("DICHFLOW_PLUGIN_SCANNER", "off", 1);
    fs::remove_all(cache_dir);
    auto e = engine(dirs);
    e->load_string(yaml);
    ::unsetenv("DICHFLOW_PLUGIN_SCANNER");
    fs::remove_all(cache_dir);
    return failures(*e);
  }
};

TEST_F(PluginScanner, ColdCacheOpensOnlyThePluginsTheGraphNeeds) {
  ASSERT_FALSE(fs::exists(cache_file));
  {
    auto e = engine();
    e->load_string(kNeedsTesting);
    ASSERT_EQ(e->plugins().size(), 1u) << "the others were scanned in another process";
    EXPECT_TRUE(fs::equivalent(e->plugins()[0].file, copy)) << e->plugins()[0].file;
  }
  const std::size_t all = all_plugins();
  ASSERT_GE(all, 2u);
  EXPECT_EQ(cached_plugins(), all) << "the scanner's results are in the cache\n" << cache_text();
  fs::remove_all(cache_dir);
  auto none = engine();
  none->load_string(kNeedsNoPlugin);
  EXPECT_TRUE(none->plugins().empty());
  EXPECT_EQ(cached_plugins(), all) << cache_text();
  none->load_search_path();  // everything is still there for who asks
  EXPECT_EQ(none->plugins().size(), all);
}

TEST_F(PluginScanner, MissingDisabledOrBrokenScannerLoadsInProcessAsBefore) {
  const std::size_t all = all_plugins();
  // A scanner that does not exist, is disabled, prints something else, or fails without a word.
  for (const char* scanner : {"/nonexistent/dichflow-plugin-scanner", "off", "/bin/echo", "/bin/false"}) {
    fs::remove_all(cache_dir);
    ::setenv("DICHFLOW_PLUGIN_SCANNER", scanner, 1);
    auto e = engine();
    ASSERT_NO_THROW(e->load_string(kNeedsNoPlugin)) << scanner;
    EXPECT_EQ(e->plugins().size(), all) << scanner;
    EXPECT_EQ(cached_plugins(), all) << scanner;
  }
}

TEST_F(PluginScanner, BrokenPluginIsReportedInTheInProcessLoadersWords) {
  for (const char* kind : {"abi_mismatch", "undefined_symbol", "no_entry", "old_engine"}) {
    const std::vector<std::string> dirs{kBroken + kind};
    const std::string expected = in_process_failures(dirs, kNeedsTesting);
    ASSERT_NE(expected.find(std::string("dichflow_") + kind + ".so: "), std::string::npos) << expected;
    for (int i = 0; i < 2; ++i) {  // cold, then warm: never cached, so scanned and reported every time
      auto e = engine(dirs);
      e->load_string(kNeedsTesting);
      EXPECT_EQ(failures(*e), expected) << kind;
      EXPECT_EQ(e->plugins().size(), 1u) << kind;
    }
    EXPECT_EQ(cache_text().find(kind), std::string::npos) << cache_text();
  }
}

TEST_F(PluginScanner, PluginThatCrashesWhileLoadingDoesNotCrashTheEngine) {
  const std::vector<std::string> dirs{kBroken + "crash_on_load"};  // before the install directory
  const std::string crash = "dichflow_crash_on_load.so: crashed while loading in the plugin scanner (signal " +
                            std::to_string(SIGSEGV) + ", ";
  auto e = engine(dirs);
  ASSERT_NO_THROW(e->load_string(kNeedsTesting));
  EXPECT_EQ(e->plugins().size(), 1u);
  EXPECT_NE(failures(*e).find(crash), std::string::npos) << failures(*e);
  EXPECT_NE(failures(*e).find("which last said: crash_on_load: crashing in a static initialiser; not loaded"),
            std::string::npos) << failures(*e);
  EXPECT_EQ(cached_plugins(), all_plugins()) << "the files after the crash were scanned by a new scanner\n" << cache_text();
  // A type no plugin has makes every plugin load in this process, except the one that crashed the scanner.
  auto typo = engine(dirs);
  const std::string error = error_of(*typo, "stages:\n  c: {type: test.countr}\n");
  EXPECT_NE(error.find("unknown stage type 'test.countr'"), std::string::npos) << error;
  EXPECT_NE(failures(*typo).find(crash), std::string::npos) << failures(*typo);
  EXPECT_EQ(typo->plugins().size(), all_plugins());
}

// `dichflow plugins` and `inspect` load everything: a crashing plugin is reported there too, not fatal.
TEST_F(PluginScanner, FullLoadSurvivesAPluginThatCrashesWhileLoading) {
  auto e = engine({kBroken + "crash_on_load"});
  ASSERT_NO_THROW(e->load_search_path());
  EXPECT_EQ(e->plugins().size(), all_plugins());
  EXPECT_NE(failures(*e).find("dichflow_crash_on_load.so: crashed while loading in the plugin scanner"), std::string::npos)
      << failures(*e);
}

}  // namespace
