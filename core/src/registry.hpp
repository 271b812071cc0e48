// Internal: the table of stage and resource types, and the plugin loader behind it.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "dichflow/engine.hpp"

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
  PluginInfo load_file(const std::filesystem::path& file, const std::string& origin);

  const StageSpec* find_stage(const std::string& type) const;
  const ResourceSpec* find_resource(const std::string& type) const;
  std::vector<std::string> stage_types() const;
  std::vector<std::string> resource_types() const;
  const std::vector<PluginInfo>& plugins() const { return plugins_; }
  const std::vector<PluginFailure>& failures() const { return failures_; }
  std::vector<std::pair<std::string, std::string>> searched_dirs() const { return searched_; }

 private:
  std::vector<std::pair<std::filesystem::path, std::string>> dirs_;
  std::map<std::string, StageSpec> stages_;
  std::map<std::string, ResourceSpec> resources_;
  std::vector<PluginInfo> plugins_;
  std::vector<PluginFailure> failures_;
  std::vector<std::pair<std::string, std::string>> searched_;  // (dir, origin) actually scanned
  std::map<std::string, bool> loaded_files_;
};

std::filesystem::path install_plugin_dir();  // next to the dichflow library, or the build tree's plugins/

}  // namespace dichflow
