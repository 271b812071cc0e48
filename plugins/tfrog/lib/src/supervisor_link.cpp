#include "supervisor_link.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>
#include <vector>

#include "dichflow/tfrog/client.hpp"

extern char** environ;

namespace dichflow::tfrog::detail {

namespace {

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

std::string SupervisorLink::find_binary(const std::string& configured) {
  if (!configured.empty()) return configured;
  if (const char* env = std::getenv("DICHFLOW_TFROG_SUPERVISOR"); env && *env) {
    if (std::strcmp(env, "off") == 0 || std::strcmp(env, "0") == 0) return {};
    return env;
  }
  // Beside the module this code is linked into: the plugin (dichflow_tfrog.so) when run by the engine.
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&SupervisorLink::find_binary), &info) && info.dli_fname) {
    std::error_code ec;
    auto p = std::filesystem::weakly_canonical(info.dli_fname, ec);
    if (ec) p = info.dli_fname;
    return (p.parent_path() / "dichflow-tfrog-supervisor").string();
  }
  return "dichflow-tfrog-supervisor";
}

void SupervisorLink::start(const std::string& binary, const std::string& library_file, int msq_key,
                           std::chrono::milliseconds command_timeout, std::chrono::milliseconds wait) {
  const std::string what = "the dead-man supervisor '" + binary + "'";
  const std::string off_hint = " (to drive without it, set the connection parameter `supervisor: false`)";
  if (::access(binary.c_str(), X_OK) != 0)
    throw ConnectError(what + " cannot be run: " + std::strerror(errno) +
                       "; it is built and installed beside the tfrog plugin" + off_hint);
  // A socket, not a pipe: send(MSG_NOSIGNAL) cannot raise SIGPIPE in this process when the supervisor is gone.
  int cmd[2] = {-1, -1}, ready[2] = {-1, -1};
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, cmd) != 0 || ::pipe2(ready, O_CLOEXEC) != 0) {
    const std::string err = std::strerror(errno);
    close_fd(cmd[0]);
    close_fd(cmd[1]);
    throw ConnectError(what + ": cannot create its pipes: " + err);
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, cmd[1], 0);
  posix_spawn_file_actions_adddup2(&fa, ready[1], 1);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // Its own process group: a Ctrl-C or Ctrl-Z in the terminal goes to dichflow, never to the supervisor.
  // Default dispositions and an empty mask: dichflow blocks SIGINT/SIGTERM for its signal thread.
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setpgroup(&attr, 0);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  const std::string key = std::to_string(msq_key), timeout = std::to_string(command_timeout.count()),
                    parent = std::to_string(::getpid());
  std::vector<char*> argv{const_cast<char*>(binary.c_str()),        const_cast<char*>("--library"),
                          const_cast<char*>(library_file.c_str()),  const_cast<char*>("--msq-key"),
                          const_cast<char*>(key.c_str()),           const_cast<char*>("--command-timeout-ms"),
                          const_cast<char*>(timeout.c_str()),       const_cast<char*>("--parent"),
                          const_cast<char*>(parent.c_str()),        nullptr};
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, binary.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  close_fd(cmd[1]);
  close_fd(ready[1]);
  if (rc != 0) {
    close_fd(cmd[0]);
    close_fd(ready[0]);
    throw ConnectError(what + " did not start: " + std::strerror(rc) + off_hint);
  }
  // Wait for "ready" (its libypspur connection is up) or "error: ...".
  std::string line;
  const auto deadline = std::chrono::steady_clock::now() + wait;
  bool eof = false;
  while (line.find('\n') == std::string::npos && !eof) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{ready[0], POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(left.count()));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    char buf[256];
    const ssize_t got = ::read(ready[0], buf, sizeof buf);
    if (got <= 0) eof = true;
    else line.append(buf, static_cast<std::size_t>(got));
  }
  close_fd(ready[0]);
  if (line.rfind("ready", 0) != 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    close_fd(cmd[0]);
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    throw ConnectError(what + (line.empty() ? " did not report ready within " + std::to_string(wait.count()) + " ms"
                                            : " failed: " + line) +
                       off_hint);
  }
  std::lock_guard lk(m_);
  fd_ = cmd[0];
  pid_ = pid;
}

void SupervisorLink::notify(char what) {
  std::lock_guard lk(m_);
  if (fd_ >= 0) (void)::send(fd_, &what, 1, MSG_NOSIGNAL | MSG_DONTWAIT);
}

bool SupervisorLink::gone() {
  std::lock_guard lk(m_);
  if (fd_ < 0) return false;
  // It never writes on the socket: readable means end of file, i.e. it exited.
  char c;
  const ssize_t n = ::recv(fd_, &c, 1, MSG_PEEK | MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

void SupervisorLink::close_clean() {
  pid_t pid;
  {
    std::lock_guard lk(m_);
    if (fd_ >= 0) {
      const char q = 'Q';
      (void)::send(fd_, &q, 1, MSG_NOSIGNAL | MSG_DONTWAIT);
      close_fd(fd_);
    }
    pid = pid_.exchange(-1);
  }
  if (pid <= 0) return;
  // It exits at once on 'Q'; reap it so that no zombie is left. Never wait long: it may be hung itself.
  for (int i = 0; i < 40; ++i) {
    const pid_t r = ::waitpid(pid, nullptr, WNOHANG);
    if (r == pid || (r < 0 && errno == ECHILD)) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

SupervisorLink::~SupervisorLink() { close_clean(); }

}  // namespace dichflow::tfrog::detail
