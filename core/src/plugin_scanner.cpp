#include "plugin_scanner.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <set>
#include <thread>

#include "dichflow/log.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace dichflow {

namespace {

// For all files of one graph load together: a plugin that hangs in its initialisers must not hang the engine.
constexpr auto kScannerTimeout = std::chrono::seconds(30);
constexpr std::size_t kStderrKept = 4096;  // the tail, for the debug log and a crash's last words

struct ChildOutput {
  bool started = false;
  bool timed_out = false;  // killed by us
  bool status_known = false;
  int status = 0;  // waitpid's
  std::string out, err;
};

bool ends_protocol(const std::string& out) { return out == "end\n" || (out.size() > 4 && out.ends_with("\nend\n")); }

ChildOutput run_child(const fs::path& program, const std::vector<std::string>& args,
                      std::chrono::steady_clock::time_point deadline) {
  ChildOutput r;
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    log_debug(std::string("plugin scanner: pipe: ") + std::strerror(errno));
    return r;
  }
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    log_debug(std::string("plugin scanner: pipe: ") + std::strerror(errno));
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return r;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  // The scanner reads nothing; a plugin that did would otherwise steal the user's terminal input.
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // Ignored signals and the blocked mask survive exec: the engine's threads may block some, a caller may ignore
  // SIGPIPE or SIGCHLD. The scanner gets the defaults, so that it dies of what it should die of.
  sigset_t none, defaults;
  sigemptyset(&none);
  sigemptyset(&defaults);
  for (int s : {SIGPIPE, SIGCHLD, SIGINT, SIGTERM, SIGHUP, SIGQUIT}) sigaddset(&defaults, s);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::vector<std::string> argv_text{program.string()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, program.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    log_debug("plugin scanner " + program.string() + ": cannot start it: " + std::strerror(rc));
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    return r;
  }
  r.started = true;

  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  bool open[2] = {true, true};
  char buf[65536];
  // Until "end" (a plugin may have started a process that keeps the pipes open), both pipes close, or the deadline.
  while ((open[0] || open[1]) && !ends_protocol(r.out)) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    for (int i = 0; i < 2; ++i) fds[i].fd = open[i] ? (i == 0 ? out_pipe[0] : err_pipe[0]) : -1;
    const int n = ::poll(fds, 2, static_cast<int>(left.count()));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    for (int i = 0; i < 2; ++i) {
      if (!open[i] || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        open[i] = false;
        continue;
      }
      std::string& into = i == 0 ? r.out : r.err;
      into.append(buf, static_cast<std::size_t>(got));
      if (i == 1 && into.size() > 2 * kStderrKept) into.erase(0, into.size() - kStderrKept);
    }
  }
  ::close(out_pipe[0]);
  ::close(err_pipe[0]);
  if (r.err.size() > kStderrKept) r.err.erase(0, r.err.size() - kStderrKept);

  while (true) {
    const pid_t w = ::waitpid(pid, &r.status, WNOHANG);
    if (w == pid) {
      r.status_known = true;
      break;
    }
    if (w < 0 && errno != EINTR) break;  // e.g. SIGCHLD ignored by the application: the status is lost
    if (std::chrono::steady_clock::now() >= deadline) {
      ::kill(pid, SIGKILL);
      r.timed_out = !ends_protocol(r.out);
      r.status_known = ::waitpid(pid, &r.status, 0) == pid;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return r;
}

std::string last_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const std::size_t nl = text.rfind('\n');
  return nl == std::string::npos ? text : text.substr(nl + 1);
}

// Signals that say someone stopped the scanner (Ctrl-C, the OOM killer, a session ending), not that the plugin
// it was loading crashed: that plugin is left to the in-process loader.
bool stopped_from_outside(int status) {
  if (!WIFSIGNALED(status)) return false;
  const int s = WTERMSIG(status);
  return s == SIGINT || s == SIGTERM || s == SIGHUP || s == SIGKILL;
}

std::string crash_message(int status, const std::string& err) {
  std::string m;
  if (WIFSIGNALED(status)) {
    const int s = WTERMSIG(status);
    m = "crashed while loading in the plugin scanner (signal " + std::to_string(s) + ", " + ::strsignal(s) + ")";
  } else {
    m = "ended the plugin scanner while loading (exit status " + std::to_string(WEXITSTATUS(status)) + ")";
  }
  if (const std::string said = last_line(err); !said.empty()) m += ", which last said: " + said;
  return m + "; not loaded into this process, so that it cannot take dichflow down with it";
}

}  // namespace

fs::path plugin_scanner_path() {
  if (const char* env = std::getenv("DICHFLOW_PLUGIN_SCANNER"); env && *env) {
    const std::string v = env;
    if (v == "off" || v == "0") return {};
    return v;
  }
  Dl_info info{};
  if (!dladdr(reinterpret_cast<void*>(&plugin_scanner_path), &info) || !info.dli_fname) return {};
  fs::path scanner = fs::path(info.dli_fname).parent_path() / "dichflow" / "dichflow-plugin-scanner";
  std::error_code ec;
  return fs::is_regular_file(scanner, ec) ? scanner : fs::path();
}

ScanResults scan_out_of_process(const fs::path& scanner, const std::vector<std::string>& files) {
  ScanResults results;
  const auto deadline = std::chrono::steady_clock::now() + kScannerTimeout;
  const std::string header = std::string(kPluginScannerHeader) + "\t" + engine_identity();
  std::vector<std::string> pending = files;
  while (!pending.empty()) {
    ChildOutput child = run_child(scanner, pending, deadline);
    if (!child.started) return results;
    if (!child.err.empty()) log_debug("plugin scanner " + scanner.string() + " said: " + child.err);
    // Parsed into a copy: output that turns out to be nonsense is not trusted at all.
    std::map<std::string, CachedPlugin> loaded;
    const std::set<std::string> asked(pending.begin(), pending.end());
    std::string current;  // the file being loaded when the output stopped
    bool ended = false, garbage = false;
    std::vector<std::string> lines = split_fields(child.out, '\n');
    lines.pop_back();  // the text after the last newline: empty, or a line the scanner died writing
    if (lines.empty() || lines[0] != header) {
      log_debug("plugin scanner " + scanner.string() + ": unexpected first line '" + (lines.empty() ? "" : lines[0]) +
                "' (expected '" + header + "'); loading the plugins in this process");
      return results;
    }
    for (std::size_t i = 1; i < lines.size() && !garbage && !ended; ++i) {
      auto f = split_fields(lines[i], '\t');
      if (f.size() == 1 && f[0] == "end" && current.empty()) {
        ended = true;
      } else if (f.size() == 2 && f[0] == "scanning" && current.empty() && asked.count(f[1])) {
        current = f[1];
      } else if (f.size() == 5 && f[0] == "ok" && f[1] == current && !f[2].empty()) {
        CachedPlugin p{f[2], {}, {}};
        if (!f[3].empty()) p.stages = split_fields(f[3], ',');
        if (!f[4].empty()) p.resources = split_fields(f[4], ',');
        loaded[current] = std::move(p);
        current.clear();
      } else if (f.size() == 3 && f[0] == "failed" && f[1] == current) {
        log_debug("plugin scanner: " + f[1] + ": " + f[2] + " (loading it in this process, which reports it)");
        current.clear();
      } else {
        garbage = true;
      }
    }
    if (garbage) {
      log_debug("plugin scanner " + scanner.string() + ": unexpected output:\n" + child.out + "loading the plugins in this process");
      return results;
    }
    results.loaded.merge(loaded);
    if (ended) return results;
    if (child.timed_out) {
      log_debug("plugin scanner " + scanner.string() + ": no answer within " + std::to_string(kScannerTimeout.count()) +
                " s" + (current.empty() ? "" : " (loading " + current + ")") + "; loading the rest in this process");
      return results;
    }
    if (current.empty() || !child.status_known || stopped_from_outside(child.status)) {
      log_debug("plugin scanner " + scanner.string() + ": stopped before its end; loading the rest in this process");
      return results;
    }
    // The plugin being loaded took the scanner down: it would take the engine down the same way. The files
    // after it get a scanner of their own.
    results.crashed[current] = crash_message(child.status, child.err);
    auto it = std::find(pending.begin(), pending.end(), current);
    pending.erase(pending.begin(), it + 1);
  }
  return results;
}

}  // namespace dichflow
