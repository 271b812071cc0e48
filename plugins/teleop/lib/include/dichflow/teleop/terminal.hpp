// Raw, non-blocking terminal input that always gives the terminal back.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <vector>

#include "dichflow/teleop/keys.hpp"

namespace dichflow::teleop {

/// The longest a single read may wait, so that a source built on it can stop promptly.
inline constexpr std::chrono::milliseconds kMaxPollWait{100};

/// Puts a tty into raw mode (no line buffering, no echo, VMIN=0/VTIME=0 so reads never block) and
/// restores the saved settings on destruction. Only one RawTerminal may be active per process: the saved
/// settings live in a static slot so that restore_active() can be called from a signal handler or atexit.
///
/// O_NONBLOCK is deliberately NOT set: it lives on the open file description shared with the parent shell
/// and would survive a SIGKILL of this process, breaking the shell; termios settings can always be
/// repaired with `stty sane`. Reads are made non-blocking by VMIN=0/VTIME=0 plus poll().
class RawTerminal {
 public:
  struct Options {
    /// Keep ISIG so Ctrl-C still raises SIGINT (the engine's handler stops the graph and calls
    /// restore_active()). With false, Ctrl-C arrives as the byte 0x03 and maps to Quit.
    bool keep_signals = true;
  };

  /// Throws TeleopError if fd is not a terminal, termios calls fail, or another RawTerminal is active.
  explicit RawTerminal(int fd);
  RawTerminal(int fd, Options options);
  ~RawTerminal();
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;

  int fd() const { return fd_; }
  /// Restore now (idempotent). The destructor calls it.
  void restore() noexcept;
  bool active() const noexcept;

  /// Wait up to min(timeout, kMaxPollWait) for input and read what is available (up to max_bytes).
  /// Returns the bytes; sets *hangup when the terminal is gone (EOF / EIO / POLLHUP).
  std::vector<unsigned char> read_some(std::chrono::milliseconds timeout, bool* hangup = nullptr,
                                       std::size_t max_bytes = 64);

  /// Async-signal-safe and idempotent: restore the active RawTerminal's saved settings, if any.
  static void restore_active() noexcept;
  /// Register restore_active() with atexit() (once per process; safe to call repeatedly).
  static void install_atexit();

 private:
  int fd_;
  unsigned generation_ = 0;
};

/// Something that yields key presses; poll() never blocks longer than min(timeout, kMaxPollWait).
class KeySource {
 public:
  virtual ~KeySource() = default;
  virtual std::vector<Key> poll(std::chrono::milliseconds timeout) = 0;
  /// No more keys will come (terminal hung up, script ended). Treat as Quit.
  virtual bool finished() const = 0;
};

/// Keys from a terminal in raw mode (owns the RawTerminal).
class TerminalKeySource : public KeySource {
 public:
  explicit TerminalKeySource(int fd, RawTerminal::Options options = {}, double escape_timeout_s = 0.05);
  std::vector<Key> poll(std::chrono::milliseconds timeout) override;
  bool finished() const override { return hangup_; }
  RawTerminal& terminal() { return terminal_; }

 private:
  RawTerminal terminal_;
  KeyDecoder decoder_;
  bool hangup_ = false;
};

}  // namespace dichflow::teleop
