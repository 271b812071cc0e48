#include "dichflow/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <map>
#include <mutex>

namespace dichflow {

namespace {
std::shared_ptr<spdlog::logger> logger() {
  static std::shared_ptr<spdlog::logger> l = [] {
    auto lg = spdlog::stderr_color_mt("dichflow");
    lg->set_pattern("%^[%L]%$ %v");
    lg->set_level(spdlog::level::info);
    return lg;
  }();
  return l;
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
LogLevel current = LogLevel::Info;

std::mutex hooks_mu;
std::map<int, std::function<void()>>& hooks() {
  static std::map<int, std::function<void()>> h;
  return h;
}
int next_hook = 1;
}  // namespace

void log(LogLevel level, std::string_view message) { logger()->log(to_spd(level), "{}", message); }
void set_log_level(LogLevel level) {
  current = level;
  logger()->set_level(to_spd(level));
}
LogLevel log_level() { return current; }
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
