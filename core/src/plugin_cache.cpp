#include "plugin_cache.hpp"

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "dichflow/log.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/version.hpp"

namespace fs = std::filesystem;

namespace dichflow {

namespace {

constexpr const char* kMagic = "dichflow plugin types cache v1";

// Entries are only valid for the engine that wrote them: another engine version may refuse a plugin, and a
// rebuilt engine library may lack a symbol a plugin needs. Either would turn a cached "provides X" into a load
// failure that must be reported, so an engine's entries are keyed by its version, plugin ABI and library file.
std::string engine_line() {
  std::string line = std::string("engine\t") + DICHFLOW_VERSION_STRING + "\t" + std::to_string(DICHFLOW_PLUGIN_ABI_VERSION);
  Dl_info info{};
  std::optional<FileStamp> lib;
  if (dladdr(reinterpret_cast<void*>(&engine_line), &info) && info.dli_fname) lib = stamp_of(info.dli_fname);
  if (lib && lib->path.find_first_of("\t\n\r") == std::string::npos)
    return line + "\t" + lib->path + "\t" + std::to_string(lib->size) + "\t" + std::to_string(lib->mtime_ns);
  return line + "\t\t0\t0";
}

template <class T>
bool parse_number(const std::string& s, T& out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size() && !s.empty();
}

// Text that a line of the cache can hold unambiguously.
bool storable(const std::string& s, bool is_type) {
  if (s.find_first_of(is_type ? "\t\n\r," : "\t\n\r") != std::string::npos) return false;
  return !is_type || !s.empty();
}

}  // namespace

std::vector<std::string> split_fields(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = s.find(sep, start);
    out.push_back(s.substr(start, end - start));
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}

std::string join_fields(const std::vector<std::string>& v, char sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += v[i];
  }
  return out;
}

std::string engine_identity() { return engine_line(); }

std::optional<FileStamp> stamp_of(const fs::path& file) {
  std::error_code ec;
  fs::path canonical = fs::canonical(file, ec);
  if (ec) return std::nullopt;
  struct stat st {};
  if (::stat(canonical.c_str(), &st) != 0) return std::nullopt;
  FileStamp s;
  s.path = canonical.string();
  s.size = static_cast<std::uintmax_t>(st.st_size);
  s.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  return s;
}

fs::path PluginTypesCache::default_file() {
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  const std::string mode = env("DICHFLOW_PLUGIN_CACHE");
  if (mode == "off" || mode == "0") return {};
  fs::path dir;
  if (!env("DICHFLOW_CACHE_DIR").empty()) {
    dir = env("DICHFLOW_CACHE_DIR");
  } else if (fs::path xdg = env("XDG_CACHE_HOME"); xdg.is_absolute()) {  // the XDG spec: ignore relative values
    dir = xdg / "dichflow";
  } else if (!env("HOME").empty()) {
    dir = fs::path(env("HOME")) / ".cache" / "dichflow";
  } else {
    return {};
  }
  return dir / "plugin-types.v1";
}

PluginTypesCache::PluginTypesCache(fs::path file) : file_(std::move(file)) {
  if (enabled()) read();
}

void PluginTypesCache::read() {
  engine_ = engine_line();
  entries_ = &sections_[engine_];
  std::ifstream in(file_);
  if (!in) return;  // no cache yet (or unreadable): everything is loaded and the cache written
  std::string line;
  if (!std::getline(in, line) || line != kMagic) {
    log_debug("plugin types cache " + file_.string() + ": not a v1 cache; rebuilding it");
    dirty_ = true;
    return;
  }
  std::map<std::string, Section> sections;
  Section* section = nullptr;
  while (std::getline(in, line)) {
    auto f = split_fields(line, '\t');
    Entry e;
    if (f.size() == 6 && f[0] == "engine") {
      section = &sections[line];
      continue;
    }
    if (!section || f.size() != 7 || f[0] != "plugin" || !parse_number(f[1], e.stamp.size) ||
        !parse_number(f[2], e.stamp.mtime_ns) || f[3].empty()) {
      // Half a line (a disk full while writing, an edit by hand): trust none of it.
      log_debug("plugin types cache " + file_.string() + ": unreadable line '" + line + "'; rebuilding it");
      dirty_ = true;
      return;
    }
    e.stamp.path = f[3];
    e.plugin.name = f[4];
    if (!f[5].empty()) e.plugin.stages = split_fields(f[5], ',');
    if (!f[6].empty()) e.plugin.resources = split_fields(f[6], ',');
    (*section)[e.stamp.path] = std::move(e);
  }
  sections_ = std::move(sections);
  entries_ = &sections_[engine_];
}

const CachedPlugin* PluginTypesCache::find(const FileStamp& stamp) const {
  if (!entries_) return nullptr;
  auto it = entries_->find(stamp.path);
  if (it == entries_->end() || !(it->second.stamp == stamp)) return nullptr;
  return &it->second.plugin;
}

void PluginTypesCache::put(const FileStamp& stamp, CachedPlugin plugin) {
  if (!enabled()) return;
  bool ok = storable(stamp.path, false) && storable(plugin.name, false);
  for (auto& t : plugin.stages) ok = ok && storable(t, true);
  for (auto& t : plugin.resources) ok = ok && storable(t, true);
  if (!ok) {  // such a plugin is simply loaded every time
    forget(stamp.path);
    return;
  }
  auto it = entries_->find(stamp.path);
  if (it != entries_->end() && it->second.stamp == stamp && it->second.plugin.name == plugin.name &&
      it->second.plugin.stages == plugin.stages && it->second.plugin.resources == plugin.resources)
    return;
  (*entries_)[stamp.path] = Entry{stamp, std::move(plugin)};
  dirty_ = true;
}

void PluginTypesCache::forget(const std::string& path) {
  if (entries_ && entries_->erase(path)) dirty_ = true;
}

void PluginTypesCache::save() {
  if (!enabled() || !dirty_) return;
  // Entries of files that are gone, and sections of engine libraries that were rebuilt or removed, would only
  // accumulate.
  for (auto s = sections_.begin(); s != sections_.end();) {
    auto f = split_fields(s->first, '\t');
    std::optional<FileStamp> lib = f.size() == 6 && !f[3].empty() ? stamp_of(f[3]) : std::nullopt;
    const bool live = s->first == engine_ || (lib && std::to_string(lib->size) == f[4] && std::to_string(lib->mtime_ns) == f[5]);
    if (!live) {
      s = sections_.erase(s);
      continue;
    }
    for (auto it = s->second.begin(); it != s->second.end();) it = stamp_of(it->first) ? std::next(it) : s->second.erase(it);
    ++s;
  }
  std::error_code ec;
  fs::create_directories(file_.parent_path(), ec);
  const fs::path tmp = file_.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << kMagic << "\n";
    for (auto& [engine, section] : sections_) {
      if (section.empty()) continue;
      out << engine << "\n";
      for (auto& [path, e] : section)
        out << "plugin\t" << e.stamp.size << "\t" << e.stamp.mtime_ns << "\t" << path << "\t" << e.plugin.name << "\t"
            << join_fields(e.plugin.stages, ',') << "\t" << join_fields(e.plugin.resources, ',') << "\n";
    }
    out.flush();
    if (!out) {
      log_debug("plugin types cache " + file_.string() + ": cannot write " + tmp.string() + ": " + std::strerror(errno) +
                "; plugins are loaded without it");
      out.close();
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, file_, ec);
  if (ec) {
    log_debug("plugin types cache " + file_.string() + ": cannot replace it: " + ec.message() +
              "; plugins are loaded without it");
    fs::remove(tmp, ec);
    return;
  }
  dirty_ = false;
}

}  // namespace dichflow
