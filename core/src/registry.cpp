#include "registry.hpp"

#include <cxxabi.h>
#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <sstream>

#include "dichflow/log.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/version.hpp"
#include "graph_model.hpp"
#include "plugin_scanner.hpp"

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

namespace {

// Wraps every stage the registry hands out, so that what the stage logs inside the engine's calls into it carries
// its plugin, type and name (per-stage log levels, the JSON log's fields) with no help from the executor or the
// plugin. Every virtual of dichflow::Stage must be forwarded here.
class LogScopedStage final : public Stage {
 public:
  LogScopedStage(std::unique_ptr<Stage> inner, LogContext context) : inner_(std::move(inner)), context_(std::move(context)) {}
  void configure(const Config& config) override {
    context_.name = config.name();  // known from here on
    LogScope scope(&context_);
    inner_->configure(config);
  }
  void attach(RunControl& run) override {
    LogScope scope(&context_);
    inner_->attach(run);
  }
  void start() override {
    LogScope scope(&context_);
    inner_->start();
  }
  bool produce(ProcessContext& ctx) override {
    LogScope scope(&context_);
    return inner_->produce(ctx);
  }
  void process(ProcessContext& ctx) override {
    LogScope scope(&context_);
    inner_->process(ctx);
  }
  void interrupt() override {
    LogScope scope(&context_);
    inner_->interrupt();
  }
  void halt() override {
    LogScope scope(&context_);
    inner_->halt();
  }
  void stop() override {
    LogScope scope(&context_);
    inner_->stop();
  }
  ~LogScopedStage() override {
    LogScope scope(&context_);
    inner_.reset();  // a destructor that logs (a thread joined late) is the stage's too
  }

 private:
  std::unique_ptr<Stage> inner_;
  LogContext context_;
};

}  // namespace

void Registry::add_stage(StageSpec spec, const std::string& owner) {
  spec.plugin = owner;
  const std::string type = spec.type();
  if (spec.has_factory()) {
    auto original = std::make_shared<const StageSpec>(spec);
    spec.factory([original, context = make_log_context(owner, type, "")]() -> std::unique_ptr<Stage> {
      std::unique_ptr<Stage> stage = original->create();
      if (!stage) return nullptr;
      return std::make_unique<LogScopedStage>(std::move(stage), context);
    });
  }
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

Registry::Walk Registry::walk(const std::vector<std::pair<fs::path, std::string>>& extra) const {
  std::vector<std::pair<fs::path, std::string>> dirs = dirs_;
  dirs.insert(dirs.end(), extra.begin(), extra.end());
  dirs.emplace_back(install_plugin_dir(), "install directory");
  std::map<std::string, std::string> by_name;  // plugin file name -> first file
  for (auto& p : plugins_) by_name[fs::path(p.file).filename().string()] = p.file;
  std::set<std::string> walked;  // a directory listed twice is searched once
  Walk w;
  for (auto& [dir, origin] : dirs) {
    std::error_code ec;
    fs::path canonical = fs::weakly_canonical(dir, ec);
    if (ec) canonical = dir;
    if (!walked.insert(canonical.string()).second) continue;
    w.dirs.emplace_back(canonical.string(), origin);
    if (!fs::is_directory(canonical, ec)) continue;
    std::vector<fs::path> files;
    for (auto& entry : fs::directory_iterator(canonical, ec))
      if (entry.is_regular_file() && looks_like_plugin(entry.path())) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (auto& f : files) {
      const std::string key = f.string();
      if (loaded_files_.count(key)) continue;
      const std::string fname = f.filename().string();
      std::string shadowed_by;
      if (auto it = by_name.find(fname); it != by_name.end())
        shadowed_by = it->second;
      else
        by_name[fname] = key;
      w.files.push_back({f, origin, shadowed_by});
    }
  }
  return w;
}

void Registry::scan(const std::vector<std::pair<fs::path, std::string>>& extra,
                    const std::function<bool(const std::optional<FileStamp>&)>& wanted) {
  const Walk w = walk(extra);
  // Earlier passes (another graph, a lazy pass) may have searched a directory already: it is listed once, with
  // the origin it was first found through, but walked again for the files those passes did not load.
  for (auto& [dir, origin] : w.dirs) {
    bool listed = false;
    for (auto& [d, o] : searched_) listed |= (d == dir);
    if (!listed) searched_.emplace_back(dir, origin);
  }
  for (auto& [f, origin, shadowed_by] : w.files) {
    const std::string key = f.string();
    if (!shadowed_by.empty()) {
      loaded_files_[key] = true;
      tried_order_.push_back(key);
      failures_.push_back({key, "shadowed by " + shadowed_by + ", found earlier in the search path; not loaded"});
      continue;
    }
    // Stamped before dlopen: should the file change in between, the stale stamp makes the next run reload it.
    const std::optional<FileStamp> stamp = stamp_of(f);
    if (!wanted(stamp)) continue;
    loaded_files_[key] = true;
    tried_order_.push_back(key);
    if (auto crashed = crashed_files_.find(key); crashed != crashed_files_.end()) {
      if (stamp) cache().forget(stamp->path);
      failures_.push_back({key, crashed->second});
      continue;
    }
    try {
      PluginInfo info = load_file(f, origin);
      if (stamp) cache().put(*stamp, CachedPlugin{info.name, info.stages, info.resources});
    } catch (const PluginLoadError& e) {
      // Never cached: a broken plugin is tried (and reported) every time, until it is fixed.
      if (stamp) cache().forget(stamp->path);
      failures_.push_back({e.file(), std::string(e.what()).substr(e.file().size() + 2)});
    }
  }
}

void Registry::scan_unknown_out_of_process(const std::vector<std::pair<fs::path, std::string>>& extra) {
  std::vector<std::string> unknown;
  std::map<std::string, FileStamp> stamps;  // taken before the scanner opens the files, as scan() does
  for (auto& c : walk(extra).files) {
    const std::string key = c.file.string();
    if (!c.shadowed_by.empty() || crashed_files_.count(key)) continue;
    const std::optional<FileStamp> stamp = stamp_of(c.file);
    // Unstat-able files (scan() loads them in-process, which says why) and names the protocol cannot carry.
    if (!stamp || cache().find(*stamp) || key.find_first_of("\t\n\r") != std::string::npos) continue;
    unknown.push_back(key);
    stamps.emplace(key, *stamp);
  }
  if (unknown.empty()) return;
  const fs::path scanner = plugin_scanner_path();
  if (scanner.empty()) {
    log_debug("plugins: no plugin scanner (DICHFLOW_PLUGIN_SCANNER=off, or none next to the engine library); "
              "opening the " + std::to_string(unknown.size()) + " plugin files the types cache does not know in this process");
    return;
  }
  ScanResults results = scan_out_of_process(scanner, unknown);
  // Cached like an in-process load, so that scan() opens them only if the graph needs them; a failure or a
  // silent scanner leaves the file uncached, and scan() loads it here and reports it in its own words.
  for (auto& [file, plugin] : results.loaded) cache().put(stamps.at(file), std::move(plugin));
  log_debug("plugins: the plugin scanner learnt the types of " + std::to_string(results.loaded.size()) + " of the " +
            std::to_string(unknown.size()) + " plugin files the types cache did not know" +
            (results.crashed.empty() ? "" : "; " + std::to_string(results.crashed.size()) + " crashed it"));
  crashed_files_.merge(results.crashed);
}

void Registry::load_search_path(const std::vector<std::pair<fs::path, std::string>>& extra) {
  // Files the cache does not know go through the scanner first, also here where everything is opened anyway:
  // one that crashes at load is then reported instead of taking `dichflow plugins` or `inspect` down with it.
  if (cache().enabled()) scan_unknown_out_of_process(extra);
  scan(extra, [](const std::optional<FileStamp>&) { return true; });
  cache().save();
}

void Registry::load_needed(const std::vector<std::pair<fs::path, std::string>>& extra, const std::set<std::string>& stage_types,
                           const std::set<std::string>& resource_types) {
  if (!cache().enabled()) {
    load_search_path(extra);
    return;
  }
  std::set<std::string> missing_stages, missing_resources;
  for (auto& t : stage_types)
    if (!find_stage(t)) missing_stages.insert(t);
  for (auto& t : resource_types)
    if (!find_resource(t)) missing_resources.insert(t);
  const Checkpoint before = checkpoint();
  const std::size_t loaded_before = plugins_.size();
  scan_unknown_out_of_process(extra);
  scan(extra, [&](const std::optional<FileStamp>& stamp) {
    const CachedPlugin* cached = stamp ? cache().find(*stamp) : nullptr;
    if (!cached) return true;  // unknown (new, rebuilt, touched, or a cache miss): load it to learn its types
    for (auto& t : cached->stages)
      if (missing_stages.count(t)) return true;
    for (auto& t : cached->resources)
      if (missing_resources.count(t)) return true;
    return false;
  });
  cache().save();
  bool all_found = true;
  for (auto& t : missing_stages) all_found = all_found && find_stage(t);
  for (auto& t : missing_resources) all_found = all_found && find_resource(t);
  if (all_found) {
    log_debug("plugins: loaded " + std::to_string(plugins_.size() - loaded_before) + " that the graph needs or the types cache " +
              cache().file().string() + " did not know; the others stay unloaded");
    return;
  }
  // A type no cached plugin provides: a typo, or a stale cache entry with equal size and mtime. Either way
  // the full load decides, from the state before this pass, so that errors are exactly those of a full load.
  log_debug("plugins: a type the graph needs is not in the types cache; loading every plugin");
  rewind(before);
  load_search_path(extra);
}

Registry::Checkpoint Registry::checkpoint() const {
  return {plugins_.size(), failures_.size(), searched_.size(), tried_order_.size()};
}

void Registry::rewind(const Checkpoint& c) {
  // Only types registered by the plugins of this pass go, and no graph was resolved against them yet.
  // Their libraries stay mapped (never dlclose'd, as everywhere here): loading them again finds them.
  for (std::size_t i = c.plugins; i < plugins_.size(); ++i) {
    const PluginInfo& p = plugins_[i];
    for (auto& t : p.stages)
      if (auto it = stages_.find(t); it != stages_.end() && it->second.plugin == p.file) stages_.erase(it);
    for (auto& t : p.resources)
      if (auto it = resources_.find(t); it != resources_.end() && it->second.plugin == p.file) resources_.erase(it);
  }
  plugins_.resize(c.plugins);
  failures_.resize(c.failures);
  searched_.resize(c.searched);
  for (std::size_t i = c.tried; i < tried_order_.size(); ++i) loaded_files_.erase(tried_order_[i]);
  tried_order_.resize(c.tried);
}

PluginTypesCache& Registry::cache() {
  if (!cache_) cache_.emplace(PluginTypesCache::default_file());
  return *cache_;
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

#ifndef DICHFLOW_LIBDIR_TO_DATADIR  // set by core/CMakeLists.txt; builds of the sources elsewhere (the fuzz targets)
#define DICHFLOW_LIBDIR_TO_DATADIR "../share"
#endif

fs::path shipped_graph_dir() {
  Dl_info info{};
  if (!dladdr(reinterpret_cast<void*>(&shipped_graph_dir), &info) || !info.dli_fname) return {};
  const fs::path lib_dir = fs::path(info.dli_fname).parent_path();
  std::error_code ec;
  // DICHFLOW_LIBDIR_TO_DATADIR: the install tree's libdir -> datadir ("../share", or "../../share" for a
  // multiarch libdir); the build tree mirrors <build>/lib -> <build>/share (a link to the sources' graphs/).
  for (const fs::path& dir : {lib_dir / DICHFLOW_LIBDIR_TO_DATADIR / "dichflow" / "graphs", lib_dir / ".." / "share" / "dichflow" / "graphs"})
    if (fs::is_directory(dir, ec)) return fs::weakly_canonical(dir, ec);
  return {};
}

}  // namespace dichflow
