// Internal: the plugin types cache, so that loading a graph opens only the plugins it needs.
//
// For every plugin file that loaded, the cache remembers which stage and resource types it registers, keyed by
// the file's canonical path, size and modification time (ns). A file whose entry no longer matches is simply
// loaded again. The cache is an optimisation only: a missing, corrupt, unreadable or unwritable cache file is
// ignored (and rebuilt), never an error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace dichflow {

// What identifies one version of a plugin file.
struct FileStamp {
  std::string path;  // canonical
  std::uintmax_t size = 0;
  std::int64_t mtime_ns = 0;
  bool operator==(const FileStamp&) const = default;
};
std::optional<FileStamp> stamp_of(const std::filesystem::path& file);  // nullopt when it cannot be stat'ed

// "engine\t<version>\t<plugin ABI>\t<engine library path>\t<size>\t<mtime ns>": what the cache's entries are
// valid for. The plugin scanner prints it too, so that results from another engine build are not trusted.
std::string engine_identity();

// The cache's and the scanner protocol's field lists: `s` cut at every `sep` (empty fields kept), and back.
std::vector<std::string> split_fields(const std::string& s, char sep);
std::string join_fields(const std::vector<std::string>& v, char sep);

struct CachedPlugin {
  std::string name;
  std::vector<std::string> stages, resources;
};

class PluginTypesCache {
 public:
  // ${DICHFLOW_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/dichflow}/plugin-types.v1, or an empty path when
  // DICHFLOW_PLUGIN_CACHE=off (or 0) or no directory can be determined.
  static std::filesystem::path default_file();

  // Reads `file` (empty: a disabled cache that finds nothing and saves nothing).
  explicit PluginTypesCache(std::filesystem::path file);
  PluginTypesCache(const PluginTypesCache&) = delete;  // entries_ points into sections_
  PluginTypesCache& operator=(const PluginTypesCache&) = delete;

  bool enabled() const { return !file_.empty(); }
  const std::filesystem::path& file() const { return file_; }
  // The entry recorded for exactly this version of the file, or nullptr.
  const CachedPlugin* find(const FileStamp& stamp) const;
  void put(const FileStamp& stamp, CachedPlugin plugin);
  void forget(const std::string& path);
  // Writes the cache if it changed: to a temporary file renamed over the old one, so that a concurrent reader
  // sees the old or the new cache, never half of one. Failures are logged at debug level and otherwise ignored.
  void save();

 private:
  struct Entry {
    FileStamp stamp;
    CachedPlugin plugin;
  };
  using Section = std::map<std::string, Entry>;  // by canonical path
  void read();

  std::filesystem::path file_;
  // One section per engine build (several build trees and an install may share one cache): entries are only
  // valid for the engine that wrote them. Keyed by the section's "engine ..." line.
  std::map<std::string, Section> sections_;
  std::string engine_;  // this engine's line
  Section* entries_ = nullptr;  // this engine's section
  bool dirty_ = false;
};

}  // namespace dichflow
