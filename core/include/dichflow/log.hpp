// Logging for the engine and plugins (to stderr, through the engine, so that --log-level governs all).
#pragma once

#include <functional>
#include <string_view>

namespace dichflow {

enum class LogLevel { Trace, Debug, Info, Warn, Error, Off };

void log(LogLevel level, std::string_view message);
void set_log_level(LogLevel level);
LogLevel log_level();
bool parse_log_level(std::string_view text, LogLevel& out);

inline void log_debug(std::string_view m) { log(LogLevel::Debug, m); }
inline void log_info(std::string_view m) { log(LogLevel::Info, m); }
inline void log_warn(std::string_view m) { log(LogLevel::Warn, m); }
inline void log_error(std::string_view m) { log(LogLevel::Error, m); }

// Last-resort hooks run when the process must exit at once (a second Ctrl-C): stop motors, restore the
// terminal. They must be quick and must not wait for the graph. Returns an id for remove_emergency_hook.
int add_emergency_hook(std::function<void()> hook);
void remove_emergency_hook(int id);
void run_emergency_hooks();

}  // namespace dichflow
