// The engine's public C++ API: load plugins, load and validate graph files, run them.
//
//   dichflow::Engine engine;                                  // searches the default plugin directories
//   dichflow::Graph graph = engine.load_file("graphs/repeat_offline.yaml", {{"teach", "rec/a"}});
//   dichflow::RunResult result = graph.run();                 // blocks until the sources end or stop() is called
//
// Loading validates everything before anything runs and throws GraphError with every problem found, each as
// "file:line:column: error: what; hint".
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dichflow/stage.hpp"

namespace dichflow {

struct SourceLocation {
  std::string file;  // "" for graphs given as strings without a name
  int line = 0;      // 1-based; 0 when unknown
  int column = 0;    // 1-based
  std::string str() const;
};

struct Diagnostic {
  enum class Severity { Error, Warning, Note };
  Severity severity = Severity::Error;
  SourceLocation where;
  std::string message;
  std::string hint;  // what would be right; may be empty
  std::string str() const;
};

class Diagnostics {
 public:
  void error(SourceLocation at, std::string message, std::string hint = {});
  void warning(SourceLocation at, std::string message, std::string hint = {});
  void note(SourceLocation at, std::string message, std::string hint = {});
  bool has_errors() const;
  std::size_t error_count() const;
  const std::vector<Diagnostic>& all() const { return items_; }
  std::string str() const;  // one line per diagnostic, in the order found
  void append(const Diagnostics& other);

 private:
  std::vector<Diagnostic> items_;
};

// A graph file (or string) that cannot be loaded; carries every problem found.
class GraphError : public std::runtime_error {
 public:
  explicit GraphError(Diagnostics d);
  const Diagnostics& diagnostics() const { return diagnostics_; }

 private:
  Diagnostics diagnostics_;
};

// A plugin file that cannot be used: names the file and why (versions, missing symbol, dlerror text).
class PluginLoadError : public std::runtime_error {
 public:
  PluginLoadError(std::string file, std::string message);
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

struct PluginInfo {
  std::string file;
  std::string name, version, description, engine_version;
  std::uint32_t abi_version = 0;
  std::vector<std::string> stages, resources;
  std::string found_via;  // which search-path entry found it
};

struct PluginFailure {
  std::string file;
  std::string message;
};

// --set values: "name=value" sets the graph variable `name`; "stage.param=value" sets one stage parameter.
struct Override {
  std::string key, value;
  SourceLocation where = {};  // where it was written (a --params file); empty: the command line
};
std::vector<Override> parse_overrides(const std::vector<std::string>& assignments);  // throws std::invalid_argument
// A parameters file (`dichflow run --params FILE.yaml`): a flat YAML map of the same keys as --set
// (`name: value`, `stage.param: value`, `alias/stage.param: value`), in file order. Throws GraphError with every
// problem as file:line:column.
std::vector<Override> read_params_file(const std::string& file);

// A top-level variable of a graph file as declared: its default (as written, before ${...} substitution) and its
// doc (a `doc:` of the long form `name: {default:, doc:}`, or the comment after it on its line).
struct GraphVariable {
  std::string name;
  bool has_default = false;  // false: must be given (`name:` with no value)
  std::string default_value;
  std::string doc;
  SourceLocation where;
};
// The variables of a graph file in file order, without loading plugins or needing values for them. Throws
// GraphError when the file cannot be read or is not YAML.
std::vector<GraphVariable> read_graph_variables(const std::string& file);
// `dichflow vars`: the variables as a parameters file (defaults, docs as comments) that --params reads back.
std::string describe_variables(const std::string& file, const std::vector<GraphVariable>& variables);

struct RunOptions {
  bool collect_stats = true;
  // Cap on drain time after a stop request or an error; stages still busy then are reported. A run whose
  // sources ended by themselves drains without a cap (sources told to stop must still return within it).
  std::chrono::milliseconds drain_timeout{5000};
};

struct StageStats {
  std::string stage, type;
  std::uint64_t calls = 0;
  double mean_ms = 0, p99_ms = 0, max_ms = 0;
  std::uint64_t skipped = 0;  // frames it received with no result on a required input
};
struct ConnectionStats {
  std::string from, to, policy;
  std::uint64_t delivered = 0, dropped = 0;
};
struct LatencyStats {
  std::string sink;
  std::uint64_t count = 0;
  double mean_ms = 0, p50_ms = 0, p99_ms = 0, max_ms = 0;  // source emit -> sink process start
};

struct RunResult {
  enum class Status { Completed, Stopped, Failed };
  Status status = Status::Completed;
  std::string error;        // first root-cause error: "stage 'x' (type t) failed at frame N: what"
  std::string error_stage;  // stage name of the root cause
  bool drain_timed_out = false;
  bool drain_failure_only = false;  // failed only because stages were still busy when the drain timed out
  double seconds = 0;
  std::uint64_t frames = 0;  // frames emitted by all sources
  std::vector<StageStats> stages;
  std::vector<ConnectionStats> connections;
  std::vector<LatencyStats> latencies;
  bool ok() const { return status != Status::Failed; }
  std::string stats_table() const;
};

class ResolvedGraph;  // validated graph: stages with their specs and checked parameters
class Registry;

class Graph {
 public:
  Graph();
  explicit Graph(std::shared_ptr<const ResolvedGraph> g);
  ~Graph();
  Graph(Graph&&) noexcept;
  Graph& operator=(Graph&&) noexcept;

  // Runs to completion: every source ended, or stop() was called, or a stage failed. Never throws for stage
  // errors (they are in the result); creates, configures, starts and always stops every stage.
  RunResult run(const RunOptions& options = {});
  // Thread-safe request to stop: sources stop, in-flight frames drain. A stop before run() makes run() stop
  // at once (so a Ctrl-C during start-up is not lost).
  void stop();
  // The statistics of the run in progress so far (thread-safe; `dichflow run --stats-every`): what run() returns
  // at the end, without status. Empty before run() has set its stages up; the last run's once it has ended.
  RunResult live_stats() const;

  const Diagnostics& warnings() const;  // found while loading: not errors (an input file that does not exist yet)
  std::string expanded_yaml() const;  // the resolved graph after includes, variables and overrides
  std::string dot() const;            // Graphviz
  const ResolvedGraph& resolved() const;

 private:
  std::shared_ptr<const ResolvedGraph> graph_;
  struct Running;
  std::shared_ptr<Running> running_;
  std::shared_ptr<std::atomic<bool>> stop_pending_ = std::make_shared<std::atomic<bool>>(false);
};

class Engine {
 public:
  // With default_search_path, plugins are searched (in this order) in the directories given to
  // add_plugin_dir, in DICHFLOW_PLUGIN_PATH, in the graph file's `plugin_path:` entries (relative to the
  // file), then in the install directory next to the dichflow library.
  explicit Engine(bool default_search_path = true);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  void add_plugin_dir(std::filesystem::path dir, std::string origin = "command line");
  // Stage and resource types compiled into the calling program (tests, embedders).
  void add_stage(StageSpec spec, std::string owner = "(built in)");
  void add_resource(ResourceSpec spec, std::string owner = "(built in)");
  // Loads one plugin file now (also outside the search path). Throws PluginLoadError.
  PluginInfo load_plugin(const std::filesystem::path& file);

  Graph load_file(const std::filesystem::path& file, const std::vector<Override>& overrides = {});
  Graph load_string(const std::string& yaml, const std::vector<Override>& overrides = {},
                    const std::string& name = "<string>", const std::filesystem::path& base_dir = ".");

  // Loads every plugin in the search path (plus `extra_dirs`); failures are recorded, not thrown. Loading a
  // graph does not need this: load_file/load_string open only the plugins that provide the graph's types, those
  // the plugin types cache does not know yet, and every plugin when a type is still unknown after that (see
  // docs/architecture.md, "The plugin types cache").
  void load_search_path(const std::vector<std::filesystem::path>& extra_dirs = {});
  // The plugins loaded so far (after a graph load, possibly only some of those in the search path).
  const std::vector<PluginInfo>& plugins() const;
  // Failures so far: plugins that could not be loaded, shadowed files, types provided twice.
  const std::vector<PluginFailure>& plugin_failures() const;
  std::vector<std::pair<std::string, std::string>> search_path() const;  // (dir, origin)
  const StageSpec* find_stage(const std::string& type) const;
  const ResourceSpec* find_resource(const std::string& type) const;
  std::vector<const StageSpec*> stages() const;
  std::vector<const ResourceSpec*> resources() const;

  Registry& registry();

 private:
  std::unique_ptr<Registry> registry_;
};

// gst-inspect-like descriptions, as text or JSON.
std::string describe_stage(const StageSpec& spec, bool json);
std::string describe_resource(const ResourceSpec& spec, bool json);

// Nearest names by edit distance, best first (for "did you mean").
std::vector<std::string> nearest_names(const std::string& word, const std::vector<std::string>& candidates,
                                       std::size_t max_results = 3);

}  // namespace dichflow
