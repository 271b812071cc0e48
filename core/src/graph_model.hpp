// Internal: the graph as declared in files (after includes and variables) and as resolved against the
// registry. Not part of the SDK.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dichflow/engine.hpp"

namespace dichflow {

struct ScalarDecl {
  std::string text;  // after variable substitution
  SourceLocation where;
  bool quoted = false;        // written as a quoted string in YAML: never a number or bool
  std::filesystem::path base_dir;  // directory of the file that wrote it (for relative paths)
  bool from_command_line = false;
  bool invalid = false;  // its text could not be formed (already reported): skip further checks
};

struct StageDecl {
  std::string name;  // full name, include prefixes joined with '/'
  SourceLocation where;
  std::string type;
  SourceLocation type_where;
  std::vector<std::pair<std::string, ScalarDecl>> params;  // in file order; duplicates diagnosed at parse
  std::map<std::string, SourceLocation> param_key_where;
  std::string pace;  // "", "recorded" or "max"
  SourceLocation pace_where;
  int keep_alive = -1;  // sources: -1 = the spec's default (StageSpec::auxiliary), 0 = auxiliary, 1 = keeps the graph alive
  SourceLocation keep_alive_where;
  // `control_path: true`: this stage, and every stage whose results it waits for, runs ahead of the rest of the
  // graph (threads of their own at settings.control_nice; see docs/architecture.md, "The control path").
  bool control_path = false;
  SourceLocation control_path_where;
  std::string file;
};

struct ResourceDecl {
  std::string name;
  SourceLocation where;
  std::string type;
  SourceLocation type_where;
  std::vector<std::pair<std::string, ScalarDecl>> params;
  std::map<std::string, SourceLocation> param_key_where;
  std::string scope;  // include prefix ("" at top level) for lexical lookup
};

struct Endpoint {
  std::string stage, port;
  SourceLocation where;
  std::string str() const { return stage + "." + port; }
};

enum class QueuePolicy { Block, Latest };

struct ConnectionDecl {
  Endpoint from, to;
  SourceLocation where;
  QueuePolicy policy = QueuePolicy::Block;
  std::size_t capacity = 1;
  bool back_edge = false;
};

struct GraphSettings {
  std::size_t max_frames_in_flight = 16;
  std::chrono::milliseconds drain_timeout{5000};
  int control_nice = -10;  // nice value asked for the control path's threads; 0 leaves them as they are
};

struct GraphDecl {
  std::string name, description;
  std::string file;  // top-level file
  std::filesystem::path base_dir;
  GraphSettings settings;
  std::vector<StageDecl> stages;
  std::vector<ResourceDecl> resources;
  std::vector<ConnectionDecl> connections;
  std::vector<std::pair<std::filesystem::path, SourceLocation>> plugin_dirs;  // absolute
  std::map<std::string, std::string> variables;  // final values of top-level variables (for expand)
  std::map<std::string, std::string> variable_docs;  // their docs (`doc:` or the comment on their line), when any
};

// Parses YAML (with includes, variables, overrides). Problems are added to `diags`; the result is as complete
// as possible so that later checks can report more problems at once.
GraphDecl parse_graph_file(const std::filesystem::path& file, const std::vector<Override>& overrides, Diagnostics& diags);
GraphDecl parse_graph_string(const std::string& yaml, const std::string& name, const std::filesystem::path& base_dir,
                             const std::vector<Override>& overrides, Diagnostics& diags);

struct ResolvedParam {
  const ParamSpec* spec = nullptr;
  ParamValue value;
  bool was_set = false;
  std::string resource;  // for Resource params: the resolved resource name
};

struct ResolvedStage {
  const StageDecl* decl = nullptr;
  const StageSpec* spec = nullptr;
  std::map<std::string, ResolvedParam> params;
};

struct ResolvedResource {
  const ResourceDecl* decl = nullptr;
  const ResourceSpec* spec = nullptr;
  std::map<std::string, ResolvedParam> params;
};

struct ResolvedConnection {
  const ConnectionDecl* decl = nullptr;
  std::size_t from_stage = 0, from_port = 0, to_stage = 0, to_port = 0;
};

class ResolvedGraph {
 public:
  GraphDecl decl;
  std::vector<ResolvedStage> stages;             // in topological order (back edges ignored)
  std::vector<ResolvedResource> resources;
  std::vector<ResolvedConnection> connections;
  std::vector<std::size_t> stage_source;         // for each stage: the source index feeding its joined inputs
  Diagnostics warnings;                          // found while loading, not errors (an input that does not exist yet)
};

std::shared_ptr<ResolvedGraph> resolve_graph(GraphDecl decl, const Registry& registry, Diagnostics& diags);

std::string expand_yaml(const ResolvedGraph& g);
std::string to_dot(const ResolvedGraph& g);

// The graphs shipped with dichflow, where `include:` looks for a relative file that is not beside the including
// one: <datadir>/dichflow/graphs of the installed tree, or <build>/share/dichflow/graphs (the source tree's
// graphs/) when run from a build tree. Empty when neither exists.
std::filesystem::path shipped_graph_dir();

}  // namespace dichflow
