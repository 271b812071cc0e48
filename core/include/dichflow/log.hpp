// Logging for the engine and plugins (to stderr, through the engine, so that --log-level governs all).
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace dichflow {

enum class LogLevel { Trace, Debug, Info, Warn, Error, Off };

void log(LogLevel level, std::string_view message);
// One level for every message (clears per-plugin and per-stage levels).
void set_log_level(LogLevel level);
LogLevel log_level();  // the default level (for messages no per-plugin or per-stage level matches)
bool parse_log_level(std::string_view text, LogLevel& out);
// A level for all and levels for some, as DICHFLOW_LOG and --log-level take them: comma-separated entries, each
// LEVEL (the default) or PATTERN=LEVEL, where PATTERN (`*` and `?` as in a shell) is matched against the stage's
// name in the graph (`dich/pairing`), its type (`dich.pairing`) and its plugin (`dich`), or `engine` for the
// engine's own messages. Later entries win: "warn,dich=debug,dich.shift=info,tfrog=trace". Throws
// std::invalid_argument naming the entry that is not of that form.
void set_log_levels(std::string_view spec);
// Whether a message of this level from the calling thread would be written (to skip building costly ones).
bool log_enabled(LogLevel level);

inline void log_debug(std::string_view m) { log(LogLevel::Debug, m); }
inline void log_info(std::string_view m) { log(LogLevel::Info, m); }
inline void log_warn(std::string_view m) { log(LogLevel::Warn, m); }
inline void log_error(std::string_view m) { log(LogLevel::Error, m); }

// Who is logging. The engine sets it around each of its calls into a stage or resource (configure, start,
// produce/process, halt, stop, ...), so that per-plugin and per-stage levels apply to what the stage logs there.
// A stage logging from a thread of its own takes its context in start() and sets it on that thread:
//   context_ = dichflow::current_log_context();               // in start()
//   std::thread([this] { dichflow::LogScope scope(context_); ... });
struct LogContext {
  std::string plugin;  // "dich" (from dichflow_dich.so), or the type's prefix for types built into a program
  std::string type;    // "dich.pairing"
  std::string name;    // the stage's or resource's name in the graph: "dich/pairing"
};
// The calling thread's context; null outside any stage (the engine's own messages). Valid while the stage lives.
const LogContext* current_log_context();
// Sets the calling thread's context until the scope ends (nests; null: the engine's own).
class LogScope {
 public:
  explicit LogScope(const LogContext* context);
  ~LogScope();
  LogScope(const LogScope&) = delete;
  LogScope& operator=(const LogScope&) = delete;

 private:
  const LogContext* previous_;
};
// The context of a stage or resource of `type` declared by the plugin file `plugin_file` ("" or "(built in)" for a
// type built into the program).
LogContext make_log_context(std::string_view plugin_file, std::string type, std::string name);

// Last-resort hooks run when the process must exit at once (a second Ctrl-C): stop motors, restore the
// terminal. They must be quick and must not wait for the graph. Returns an id for remove_emergency_hook.
int add_emergency_hook(std::function<void()> hook);
void remove_emergency_hook(int id);
void run_emergency_hooks();

}  // namespace dichflow
