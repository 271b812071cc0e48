#include "dichflow/log.hpp"
#include "dichflow/log_output.hpp"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <fnmatch.h>

#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace dichflow {

namespace {
// Time of day with milliseconds on the terminal (an operator reads it beside the run); the date too in files.
constexpr const char* kTerminalPattern = "%H:%M:%S.%e %^[%L]%$ %v";
constexpr const char* kFilePattern = "%Y-%m-%d %H:%M:%S.%e [%L] %v";
// One JSON object per line; the message is escaped before it reaches the pattern (log()).
// The payload (%v) is built by log(): the stage's context, when there is one, then "message".
constexpr const char* kJsonPattern = "{\"time\": \"%Y-%m-%dT%H:%M:%S.%e%z\", \"level\": \"%l\", %v}";
bool json_format = false;

std::shared_ptr<spdlog::logger> logger() {
  static std::shared_ptr<spdlog::logger> l = [] {
    auto lg = spdlog::stderr_color_mt("dichflow");
    lg->set_pattern(kTerminalPattern);
    lg->set_level(spdlog::level::info);
    return lg;
  }();
  return l;
}

std::string json_escape(std::string_view m) {
  std::string o;
  for (char c : m) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      case '\r': o += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o;
}
spdlog::level::level_enum to_spd(LogLevel l) {
  switch (l) {
    case LogLevel::Trace: return spdlog::level::trace;
    case LogLevel::Debug: return spdlog::level::debug;
    case LogLevel::Info: return spdlog::level::info;
    case LogLevel::Warn: return spdlog::level::warn;
    case LogLevel::Error: return spdlog::level::err;
    case LogLevel::Off: return spdlog::level::off;
  }
  return spdlog::level::info;
}
std::mutex hooks_mu;
std::map<int, std::function<void()>>& hooks() {
  static std::map<int, std::function<void()>> h;
  return h;
}
int next_hook = 1;

// The levels of set_log_levels(): a default and (pattern, level) entries, the last match winning. Replaced as a
// whole (never changed in place), so that threads logging while it is set see one or the other.
struct LevelRules {
  LogLevel fallback = LogLevel::Info;
  std::vector<std::pair<std::string, LogLevel>> entries;
};
std::shared_ptr<const LevelRules> rules = std::make_shared<const LevelRules>();

thread_local const LogContext* thread_context = nullptr;

LogLevel level_for(const LevelRules& r, const LogContext* c) {
  LogLevel level = r.fallback;
  auto matches = [](const std::string& pattern, const std::string& what) {
    return !what.empty() && fnmatch(pattern.c_str(), what.c_str(), 0) == 0;
  };
  for (auto& [pattern, l] : r.entries) {
    const bool hit = c ? matches(pattern, c->name) || matches(pattern, c->type) || matches(pattern, c->plugin)
                       : matches(pattern, "engine");
    if (hit) level = l;
  }
  return level;
}

void install_rules(LevelRules r) {
  // spdlog itself lets everything through that some entry may want; log() filters per context.
  LogLevel lowest = r.fallback;
  for (auto& e : r.entries) lowest = std::min(lowest, e.second);
  logger()->set_level(to_spd(lowest));
  std::atomic_store(&rules, std::shared_ptr<const LevelRules>(std::make_shared<const LevelRules>(std::move(r))));
}
}  // namespace

const LogContext* current_log_context() { return thread_context; }
LogScope::LogScope(const LogContext* context) : previous_(thread_context) { thread_context = context; }
LogScope::~LogScope() { thread_context = previous_; }

LogContext make_log_context(std::string_view plugin_file, std::string type, std::string name) {
  LogContext c;
  // dichflow_add_plugin(NAME) makes dichflow_NAME.so; types built into a program go by their prefix ("test").
  std::string_view file = plugin_file.substr(plugin_file.rfind('/') == std::string_view::npos ? 0 : plugin_file.rfind('/') + 1);
  if (file.rfind("dichflow_", 0) == 0 && file.size() > 12 && file.substr(file.size() - 3) == ".so")
    c.plugin = std::string(file.substr(9, file.size() - 12));
  else
    c.plugin = type.substr(0, type.find('.'));
  c.type = std::move(type);
  c.name = std::move(name);
  return c;
}

bool log_enabled(LogLevel level) {
  auto r = std::atomic_load(&rules);
  return level != LogLevel::Off && level >= level_for(*r, thread_context);
}

void log(LogLevel level, std::string_view message) {
  if (!log_enabled(level)) return;
  if (!json_format) {
    logger()->log(to_spd(level), "{}", message);
    return;
  }
  std::string payload;
  if (const LogContext* c = thread_context) {
    if (!c->name.empty()) payload += "\"stage\": \"" + json_escape(c->name) + "\", ";
    payload += "\"type\": \"" + json_escape(c->type) + "\", \"plugin\": \"" + json_escape(c->plugin) + "\", ";
  }
  payload += "\"message\": \"" + json_escape(message) + "\"";
  logger()->log(to_spd(level), "{}", payload);
}

void configure_log_output(const std::string& file, bool json) {
  auto lg = logger();
  json_format = json;
  if (!file.empty()) {
    // Also to the file (appended): stderr keeps the terminal's view.
    auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(file, /*truncate=*/false);
    sink->set_pattern(json ? kJsonPattern : kFilePattern);
    lg->sinks().push_back(sink);
    lg->flush_on(spdlog::level::trace);  // a file read while the robot runs, or after a crash, is complete
  }
  lg->sinks().front()->set_pattern(json ? kJsonPattern : kTerminalPattern);
}
void set_log_level(LogLevel level) {
  LevelRules r;
  r.fallback = level;
  install_rules(std::move(r));
}
LogLevel log_level() { return std::atomic_load(&rules)->fallback; }

void set_log_levels(std::string_view spec) {
  LevelRules r;
  std::size_t start = 0;
  while (start <= spec.size()) {
    const std::size_t end = std::min(spec.find(',', start), spec.size());
    const std::string_view entry = spec.substr(start, end - start);
    start = end + 1;
    if (entry.empty()) continue;
    const std::size_t eq = entry.find('=');
    LogLevel level;
    if (!parse_log_level(eq == std::string_view::npos ? entry : entry.substr(eq + 1), level))
      throw std::invalid_argument("'" + std::string(entry) + "': expected LEVEL or PATTERN=LEVEL, LEVEL one of trace, debug, info, warn, error, off");
    if (eq == std::string_view::npos) {
      r.fallback = level;
    } else if (eq == 0) {
      throw std::invalid_argument("'" + std::string(entry) + "': no plugin, stage type or stage name before '='");
    } else {
      r.entries.emplace_back(std::string(entry.substr(0, eq)), level);
    }
  }
  install_rules(std::move(r));
}
bool parse_log_level(std::string_view t, LogLevel& out) {
  static const std::map<std::string_view, LogLevel> names{{"trace", LogLevel::Trace}, {"debug", LogLevel::Debug}, {"info", LogLevel::Info},
                                                          {"warn", LogLevel::Warn},   {"warning", LogLevel::Warn}, {"error", LogLevel::Error},
                                                          {"off", LogLevel::Off}};
  auto it = names.find(t);
  if (it == names.end()) return false;
  out = it->second;
  return true;
}

int add_emergency_hook(std::function<void()> hook) {
  std::lock_guard lk(hooks_mu);
  hooks()[next_hook] = std::move(hook);
  return next_hook++;
}
void remove_emergency_hook(int id) {
  std::lock_guard lk(hooks_mu);
  hooks().erase(id);
}
void run_emergency_hooks() {
  std::map<int, std::function<void()>> copy;
  {
    std::lock_guard lk(hooks_mu);
    copy = hooks();
  }
  for (auto& [id, h] : copy) {
    try { h(); } catch (...) {}
  }
}

}  // namespace dichflow
