#include <cstdlib>
#include <set>
#include <sstream>

#include "graph_model.hpp"
#include "registry.hpp"

namespace fs = std::filesystem;

namespace dichflow {

Engine::Engine(bool default_search_path) : registry_(std::make_unique<Registry>()) {
  if (default_search_path) {
    if (const char* env = std::getenv("DICHFLOW_PLUGIN_PATH")) {
      std::stringstream ss(env);
      std::string dir;
      while (std::getline(ss, dir, ':'))
        if (!dir.empty()) registry_->add_search_dir(dir, "DICHFLOW_PLUGIN_PATH");
    }
  }
}
Engine::~Engine() = default;

void Engine::add_plugin_dir(fs::path dir, std::string origin) {
  // Directories given by the caller (the command line) are searched before DICHFLOW_PLUGIN_PATH's.
  registry_->add_search_dir_before(std::move(dir), std::move(origin), "DICHFLOW_PLUGIN_PATH");
}

void Engine::add_stage(StageSpec spec, std::string owner) { registry_->add_stage(std::move(spec), owner); }
void Engine::add_resource(ResourceSpec spec, std::string owner) { registry_->add_resource(std::move(spec), owner); }
PluginInfo Engine::load_plugin(const fs::path& file) { return registry_->load_file(file, "explicit"); }

void Engine::load_search_path(const std::vector<fs::path>& extra_dirs) {
  std::vector<std::pair<fs::path, std::string>> extra;
  for (auto& d : extra_dirs) extra.emplace_back(d, "graph file");
  registry_->load_search_path(extra);
}

namespace {
Graph finish_load(GraphDecl decl, Diagnostics& diags, Registry& reg) {
  std::vector<std::pair<fs::path, std::string>> extra;
  for (auto& [d, where] : decl.plugin_dirs) extra.emplace_back(d, "plugin_path in " + where.str());
  // Only the plugins that provide the graph's types (and those the types cache does not know yet) are opened:
  // some pull in large libraries (OpenCV's GUI and video back ends) that a graph without them should not pay for.
  std::set<std::string> stage_types, resource_types;
  for (auto& s : decl.stages)
    if (!s.type.empty()) stage_types.insert(s.type);
  for (auto& r : decl.resources)
    if (!r.type.empty()) resource_types.insert(r.type);
  reg.load_needed(extra, stage_types, resource_types);
  auto resolved = resolve_graph(std::move(decl), reg, diags);
  if (diags.has_errors()) throw GraphError(diags);
  return Graph(resolved);
}
}  // namespace

Graph Engine::load_file(const fs::path& file, const std::vector<Override>& overrides) {
  Diagnostics diags;
  GraphDecl decl = parse_graph_file(file, overrides, diags);
  return finish_load(std::move(decl), diags, *registry_);
}

Graph Engine::load_string(const std::string& yaml, const std::vector<Override>& overrides, const std::string& name,
                          const fs::path& base_dir) {
  Diagnostics diags;
  GraphDecl decl = parse_graph_string(yaml, name, base_dir, overrides, diags);
  return finish_load(std::move(decl), diags, *registry_);
}

const std::vector<PluginInfo>& Engine::plugins() const { return registry_->plugins(); }
const std::vector<PluginFailure>& Engine::plugin_failures() const { return registry_->failures(); }
std::vector<std::pair<std::string, std::string>> Engine::search_path() const {
  auto out = registry_->search_path();
  out.emplace_back(install_plugin_dir().string(), "install directory");
  return out;
}
const StageSpec* Engine::find_stage(const std::string& type) const { return registry_->find_stage(type); }
const ResourceSpec* Engine::find_resource(const std::string& type) const { return registry_->find_resource(type); }
std::vector<const StageSpec*> Engine::stages() const {
  std::vector<const StageSpec*> out;
  for (auto& t : registry_->stage_types()) out.push_back(registry_->find_stage(t));
  return out;
}
std::vector<const ResourceSpec*> Engine::resources() const {
  std::vector<const ResourceSpec*> out;
  for (auto& t : registry_->resource_types()) out.push_back(registry_->find_resource(t));
  return out;
}
Registry& Engine::registry() { return *registry_; }

}  // namespace dichflow
