// Internal: the table of stage and resource types, and the plugin loader behind it.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "dichflow/engine.hpp"
#include "plugin_cache.hpp"

namespace dichflow {

class Registry {
 public:
  void add_stage(StageSpec spec, const std::string& owner);
  void add_resource(ResourceSpec spec, const std::string& owner);

  void add_search_dir(std::filesystem::path dir, std::string origin);
  // Inserts before the first directory that came from `origin` (e.g. command-line directories go before
  // DICHFLOW_PLUGIN_PATH's), or at the end when there is none.
  void add_search_dir_before(std::filesystem::path dir, std::string origin, const std::string& before_origin);
  std::vector<std::pair<std::string, std::string>> search_path() const;

  // Loads every plugin file found in the search path followed by `extra` (graph-file directories, given
  // before the install directory). A plugin name found twice: the first wins, the second is a failure
  // entry explaining the shadowing. Idempotent per file.
  void load_search_path(const std::vector<std::pair<std::filesystem::path, std::string>>& extra);
  // Loads only what a graph needs: walks the same search path with the same shadowing rules, but opens only
  // the files the types cache does not know (recording their types) and those whose cached types include a
  // needed one. If a needed type is still unknown after that, everything this pass did is undone and the full
  // load_search_path runs instead, so that the graph's "unknown type" errors list exactly what they always did.
  // Without a cache (DICHFLOW_PLUGIN_CACHE=off, no cache directory) this is load_search_path.
  void load_needed(const std::vector<std::pair<std::filesystem::path, std::string>>& extra,
                   const std::set<std::string>& stage_types, const std::set<std::string>& resource_types);
  PluginInfo load_file(const std::filesystem::path& file, const std::string& origin);

  const StageSpec* find_stage(const std::string& type) const;
  const ResourceSpec* find_resource(const std::string& type) const;
  std::vector<std::string> stage_types() const;
  std::vector<std::string> resource_types() const;
  const std::vector<PluginInfo>& plugins() const { return plugins_; }
  const std::vector<PluginFailure>& failures() const { return failures_; }
  std::vector<std::pair<std::string, std::string>> searched_dirs() const { return searched_; }

 private:
  // Walks the search path plus `extra` in order and loads each plugin file not tried yet for which `wanted`
  // (given the file's stamp, nullopt if it cannot be stat'ed) is true; the others stay untried, for a later
  // pass. Shadowing is by file name, first wins, whether or not the first one was loaded.
  void scan(const std::vector<std::pair<std::filesystem::path, std::string>>& extra,
            const std::function<bool(const std::optional<FileStamp>&)>& wanted);
  // The walk behind scan(), without its effects: the directories in order (canonical, origin; each once) and
  // the plugin files in them not tried yet, with the earlier file of the same name if one shadows it.
  struct Candidate {
    std::filesystem::path file;
    std::string origin, shadowed_by;
  };
  struct Walk {
    std::vector<std::pair<std::string, std::string>> dirs;
    std::vector<Candidate> files;
  };
  Walk walk(const std::vector<std::pair<std::filesystem::path, std::string>>& extra) const;
  // Learns the types of the walk's files that the cache does not know with dichflow-plugin-scanner, in another
  // process, so that those the graph does not need are never mapped into this one (plugin_scanner.hpp).
  void scan_unknown_out_of_process(const std::vector<std::pair<std::filesystem::path, std::string>>& extra);
  PluginTypesCache& cache();
  // What load_needed's lazy pass may have to undo before it falls back to the full load.
  struct Checkpoint {
    std::size_t plugins, failures, searched, tried;
  };
  Checkpoint checkpoint() const;
  void rewind(const Checkpoint& c);

  std::vector<std::pair<std::filesystem::path, std::string>> dirs_;
  std::map<std::string, StageSpec> stages_;
  std::map<std::string, ResourceSpec> resources_;
  std::vector<PluginInfo> plugins_;
  std::vector<PluginFailure> failures_;
  std::vector<std::pair<std::string, std::string>> searched_;  // (dir, origin) actually scanned
  std::map<std::string, bool> loaded_files_;  // files tried (loaded, failed or shadowed)
  std::vector<std::string> tried_order_;      // the keys of loaded_files_ in the order tried, for rewind
  std::optional<PluginTypesCache> cache_;     // read on first use, so that the environment of that moment counts
  // Files that crashed the plugin scanner (path as walked -> failure message): never opened in this process.
  std::map<std::string, std::string> crashed_files_;
};

std::filesystem::path install_plugin_dir();  // next to the dichflow library, or the build tree's plugins/

}  // namespace dichflow
