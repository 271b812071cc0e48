#include "dichflow/teleop/terminal.hpp"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>

namespace dichflow::teleop {

namespace {

// The one saved terminal of the process. A plain static (not a member) so that an async-signal handler or
// an atexit hook can restore it without touching any object that may already be destroyed.
// Slot states: 0 free, 1 being armed/restored (owned by one thread), 2 armed.
struct Slot {
  std::atomic<int> state{0};
  std::atomic<unsigned> generation{0};
  int fd = -1;
  struct termios saved {};
};
Slot g_slot;
static_assert(std::atomic<int>::is_always_lock_free, "restore_active must be async-signal-safe");

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

RawTerminal::RawTerminal(int fd) : RawTerminal(fd, Options{}) {}

RawTerminal::RawTerminal(int fd, Options options) : fd_(fd) {
  if (!::isatty(fd))
    throw TeleopError("keyboard teleop needs a terminal: file descriptor " + std::to_string(fd) +
                      " is not a tty (run it in a terminal, or use a key script)");
  struct termios original {};
  if (::tcgetattr(fd, &original) != 0) throw TeleopError(errno_text("tcgetattr on the teleop terminal"));

  int expected = 0;
  if (!g_slot.state.compare_exchange_strong(expected, 1))
    throw TeleopError("another RawTerminal is already active in this process");
  g_slot.fd = fd;
  g_slot.saved = original;

  struct termios raw = original;
  raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO | ECHONL | IEXTEN);
  if (!options.keep_signals) raw.c_lflag &= ~static_cast<tcflag_t>(ISIG);
  raw.c_iflag &= ~static_cast<tcflag_t>(IXON | ICRNL | INLCR | IGNCR | ISTRIP);
  // OPOST stays on so that log lines written to the same terminal still get their carriage returns.
  raw.c_cc[VMIN] = 0;
  raw.c_cc[VTIME] = 0;
  if (::tcsetattr(fd, TCSANOW, &raw) != 0) {
    const std::string msg = errno_text("tcsetattr (raw mode) on the teleop terminal");
    g_slot.state.store(0);
    throw TeleopError(msg);
  }
  generation_ = g_slot.generation.fetch_add(1) + 1;
  g_slot.state.store(2, std::memory_order_release);
}

RawTerminal::~RawTerminal() { restore(); }

bool RawTerminal::active() const noexcept {
  return g_slot.state.load() == 2 && g_slot.generation.load() == generation_;
}

void RawTerminal::restore() noexcept {
  // Only restore our own settings: after restore_active() ran, another RawTerminal may own the slot.
  if (g_slot.generation.load() == generation_) restore_active();
}

void RawTerminal::restore_active() noexcept {
  int expected = 2;
  if (!g_slot.state.compare_exchange_strong(expected, 1)) return;
  // tcsetattr is async-signal-safe (POSIX); retry on EINTR.
  while (::tcsetattr(g_slot.fd, TCSANOW, &g_slot.saved) != 0 && errno == EINTR) {
  }
  g_slot.state.store(0);
}

void RawTerminal::install_atexit() {
  static std::once_flag once;
  std::call_once(once, [] { std::atexit([] { RawTerminal::restore_active(); }); });
}

std::vector<unsigned char> RawTerminal::read_some(std::chrono::milliseconds timeout, bool* hangup,
                                                  std::size_t max_bytes) {
  if (hangup) *hangup = false;
  std::vector<unsigned char> out;
  if (timeout < std::chrono::milliseconds::zero()) timeout = std::chrono::milliseconds::zero();
  if (timeout > kMaxPollWait) timeout = kMaxPollWait;
  struct pollfd p {};
  p.fd = fd_;
  p.events = POLLIN;
  const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (r <= 0) return out;  // timeout or EINTR: the caller simply polls again
  if (p.revents & POLLIN) {
    out.resize(max_bytes);
    const ssize_t n = ::read(fd_, out.data(), out.size());
    if (n > 0) {
      out.resize(static_cast<std::size_t>(n));
      return out;
    }
    out.clear();
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return out;
    if (n < 0 && hangup) *hangup = true;  // EIO: the terminal is gone
    // n == 0 with VMIN=0 may just mean "nothing yet"; a real hangup also shows as POLLHUP.
  }
  if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) && hangup) *hangup = true;
  return out;
}

TerminalKeySource::TerminalKeySource(int fd, RawTerminal::Options options, double escape_timeout_s)
    : terminal_(fd, options), decoder_(escape_timeout_s) {}

std::vector<Key> TerminalKeySource::poll(std::chrono::milliseconds timeout) {
  std::vector<Key> keys;
  if (hangup_) return keys;
  // While a lone ESC is pending, wait no longer than the escape timeout so it is reported promptly.
  if (decoder_.pending() && timeout > std::chrono::milliseconds(50)) timeout = std::chrono::milliseconds(50);
  bool hup = false;
  const auto bytes = terminal_.read_some(timeout, &hup);
  const double now = now_seconds();
  for (unsigned char b : bytes) {
    auto k = decoder_.feed(b, now);
    keys.insert(keys.end(), k.begin(), k.end());
  }
  auto flushed = decoder_.flush(now, hup);
  keys.insert(keys.end(), flushed.begin(), flushed.end());
  if (hup) hangup_ = true;
  return keys;
}

}  // namespace dichflow::teleop
