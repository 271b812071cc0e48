#include "registry.hpp"

#include <cxxabi.h>
#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <sstream>

#include "dichflow/plugin.hpp"
#include "dichflow/version.hpp"

namespace fs = std::filesystem;

namespace dichflow {

namespace {

std::string demangle(const std::string& symbol) {
  int status = 0;
  char* out = abi::__cxa_demangle(symbol.c_str(), nullptr, nullptr, &status);
  if (status != 0 || !out) return symbol;
  std::string s(out);
  std::free(out);
  return s;
}

// Turns dlopen's "undefined symbol: _ZN..." into a readable message with the demangled name.
std::string explain_dlerror(const std::string& err) {
  static const std::regex undefined(R"(undefined symbol: ([^\s,]+))");
  std::smatch m;
  if (std::regex_search(err, m, undefined)) {
    std::string sym = m[1].str();
    std::string pretty = demangle(sym);
    return "undefined symbol " + sym + (pretty != sym ? " (" + pretty + ")" : "") +
           ": the plugin needs a library or an engine function that this process does not provide; rebuild the "
           "plugin against this dichflow " DICHFLOW_VERSION_STRING
           " and link every library it uses (dlopen said: " + err + ")";
  }
  return err;
}

bool looks_like_plugin(const fs::path& p) {
  const std::string name = p.filename().string();
  return name.rfind("dichflow_", 0) == 0 && p.extension() == ".so";
}

}  // namespace

PluginLoadError::PluginLoadError(std::string file, std::string message)
    : std::runtime_error(file + ": " + message), file_(std::move(file)) {}

void Registry::add_stage(StageSpec spec, const std::string& owner) {
  spec.plugin = owner;
  const std::string type = spec.type();
  stages_.try_emplace(type, std::move(spec));
}

void Registry::add_resource(ResourceSpec spec, const std::string& owner) {
  spec.plugin = owner;
  const std::string type = spec.type();
  resources_.try_emplace(type, std::move(spec));
}

void Registry::add_search_dir(fs::path dir, std::string origin) { dirs_.emplace_back(std::move(dir), std::move(origin)); }

void Registry::add_search_dir_before(fs::path dir, std::string origin, const std::string& before_origin) {
  auto it = std::find_if(dirs_.begin(), dirs_.end(), [&](auto& d) { return d.second == before_origin; });
  dirs_.emplace(it, std::move(dir), std::move(origin));
}

std::vector<std::pair<std::string, std::string>> Registry::search_path() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (auto& [d, o] : dirs_) out.emplace_back(d.string(), o);
  return out;
}

namespace {

// Collects what a plugin registers, so that a plugin that throws while registering leaves nothing behind.
class CollectingRegistrar : public PluginRegistrar {
 public:
  void add_stage(StageSpec spec) override { stages.push_back(std::move(spec)); }
  void add_resource(ResourceSpec spec) override { resources.push_back(std::move(spec)); }
  std::vector<StageSpec> stages;
  std::vector<ResourceSpec> resources;
};

}  // namespace

PluginInfo Registry::load_file(const fs::path& file, const std::string& origin) {
  const std::string path = file.string();
  std::error_code ec;
  if (!fs::exists(file, ec)) throw PluginLoadError(path, "no such file");
  // RTLD_NOW: an undefined symbol is an error now, with its name, not a crash later. RTLD_LOCAL: plugins
  // cannot clash with each other's symbols.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = dlerror();
    throw PluginLoadError(path, "cannot load: " + explain_dlerror(e ? e : "unknown dlopen error"));
  }
  using Entry = const dichflow_plugin_descriptor* (*)();
  dlerror();
  void* sym = dlsym(handle, DICHFLOW_PLUGIN_ENTRY_SYMBOL);
  if (!sym) {
    dlclose(handle);
    throw PluginLoadError(path, "not a dichflow plugin: it has no entry point '" DICHFLOW_PLUGIN_ENTRY_SYMBOL
                                "' (declare one with DICHFLOW_PLUGIN(...) and build it with dichflow_add_plugin())");
  }
  const dichflow_plugin_descriptor* d = reinterpret_cast<Entry>(sym)();
  if (!d) {
    dlclose(handle);
    throw PluginLoadError(path, "its entry point returned no descriptor");
  }
  const std::string built_against = d->engine_version ? d->engine_version : "?";
  auto major_minor = [](const std::string& v) { return v.substr(0, v.find('.', v.find('.') + 1)); };
  if (d->abi_version != DICHFLOW_PLUGIN_ABI_VERSION ||
      major_minor(built_against) != major_minor(DICHFLOW_VERSION_STRING)) {
    std::ostringstream msg;
    msg << "version mismatch: plugin '" << (d->name ? d->name : "?") << "' was built against dichflow "
        << built_against << " (plugin ABI " << d->abi_version << "), this engine is dichflow "
        << DICHFLOW_VERSION_STRING << " (plugin ABI " << DICHFLOW_PLUGIN_ABI_VERSION
        << "): rebuild the plugin against this dichflow (find_package(dichflow " DICHFLOW_VERSION_STRING " CONFIG))";
    // Not dlclose'd on purpose: its static destructors may belong to another ABI; leaving it mapped is harmless.
    throw PluginLoadError(path, msg.str());
  }
  CollectingRegistrar collected;
  try {
    d->register_types(&collected);
  } catch (const std::exception& e) {
    throw PluginLoadError(path, std::string("failed while registering its types: ") + e.what());
  }
  PluginInfo info;
  info.file = path;
  info.name = d->name ? d->name : "";
  info.version = d->version ? d->version : "";
  info.description = d->description ? d->description : "";
  info.engine_version = built_against;
  info.abi_version = d->abi_version;
  info.found_via = origin;
  for (auto& s : collected.stages) {
    info.stages.push_back(s.type());
    if (stages_.count(s.type())) {
      failures_.push_back({path, "stage type '" + s.type() + "' is already provided by " +
                                     stages_.at(s.type()).plugin + ", which comes first in the search path; this one is ignored"});
      continue;
    }
    add_stage(std::move(s), path);
  }
  for (auto& r : collected.resources) {
    info.resources.push_back(r.type());
    if (resources_.count(r.type())) {
      failures_.push_back({path, "resource type '" + r.type() + "' is already provided by " +
                                     resources_.at(r.type()).plugin + "; this one is ignored"});
      continue;
    }
    add_resource(std::move(r), path);
  }
  plugins_.push_back(info);
  return info;
}

void Registry::load_search_path(const std::vector<std::pair<fs::path, std::string>>& extra) {
  std::vector<std::pair<fs::path, std::string>> dirs = dirs_;
  dirs.insert(dirs.end(), extra.begin(), extra.end());
  dirs.emplace_back(install_plugin_dir(), "install directory");
  std::map<std::string, std::string> by_name;  // plugin file name -> first file
  for (auto& p : plugins_) by_name[fs::path(p.file).filename().string()] = p.file;
  for (auto& [dir, origin] : dirs) {
    std::error_code ec;
    fs::path canonical = fs::weakly_canonical(dir, ec);
    if (ec) canonical = dir;
    bool seen = false;
    for (auto& [d, o] : searched_) seen |= (d == canonical.string());
    if (seen) continue;
    searched_.emplace_back(canonical.string(), origin);
    if (!fs::is_directory(canonical, ec)) continue;
    std::vector<fs::path> files;
    for (auto& entry : fs::directory_iterator(canonical, ec))
      if (entry.is_regular_file() && looks_like_plugin(entry.path())) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (auto& f : files) {
      const std::string key = f.string();
      if (loaded_files_.count(key)) continue;
      loaded_files_[key] = true;
      const std::string fname = f.filename().string();
      if (auto it = by_name.find(fname); it != by_name.end()) {
        failures_.push_back({key, "shadowed by " + it->second + ", found earlier in the search path; not loaded"});
        continue;
      }
      by_name[fname] = key;
      try {
        load_file(f, origin);
      } catch (const PluginLoadError& e) {
        failures_.push_back({e.file(), std::string(e.what()).substr(e.file().size() + 2)});
      }
    }
  }
}

const StageSpec* Registry::find_stage(const std::string& type) const {
  auto it = stages_.find(type);
  return it == stages_.end() ? nullptr : &it->second;
}
const ResourceSpec* Registry::find_resource(const std::string& type) const {
  auto it = resources_.find(type);
  return it == resources_.end() ? nullptr : &it->second;
}
std::vector<std::string> Registry::stage_types() const {
  std::vector<std::string> out;
  for (auto& [k, v] : stages_) out.push_back(k);
  return out;
}
std::vector<std::string> Registry::resource_types() const {
  std::vector<std::string> out;
  for (auto& [k, v] : resources_) out.push_back(k);
  return out;
}

fs::path install_plugin_dir() {
  // The directory of the library holding this function: <prefix>/lib/ when installed, <build>/core/ in a
  // build tree. Plugins live in <prefix>/lib/dichflow/plugins or <build>/plugins respectively.
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&install_plugin_dir), &info) && info.dli_fname) {
    fs::path lib_dir = fs::path(info.dli_fname).parent_path();
    std::error_code ec;
    if (fs::is_directory(lib_dir / "dichflow" / "plugins", ec)) return lib_dir / "dichflow" / "plugins";
    if (fs::is_directory(lib_dir.parent_path() / "plugins", ec)) return lib_dir.parent_path() / "plugins";
    return lib_dir / "dichflow" / "plugins";
  }
  return "/usr/local/lib/dichflow/plugins";
}

}  // namespace dichflow
