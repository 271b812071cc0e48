#include <gtest/gtest.h>

#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#include "dichflow/teleop/terminal.hpp"

using namespace dichflow::teleop;
using namespace std::chrono;

namespace {

struct Pty {
  int master = -1;
  int slave = -1;
  Pty() {
    if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) throw std::runtime_error("openpty failed");
  }
  ~Pty() {
    if (master >= 0) close(master);
    if (slave >= 0) close(slave);
  }
  termios attrs() const {
    termios t{};
    tcgetattr(slave, &t);
    return t;
  }
  void write_master(const std::string& s) const { ASSERT_EQ(write(master, s.data(), s.size()), (ssize_t)s.size()); }
};

bool same_mode(const termios& a, const termios& b) {
  return a.c_lflag == b.c_lflag && a.c_iflag == b.c_iflag && a.c_oflag == b.c_oflag &&
         a.c_cc[VMIN] == b.c_cc[VMIN] && a.c_cc[VTIME] == b.c_cc[VTIME];
}

std::vector<Key> poll_until(KeySource& src, std::size_t n, milliseconds budget) {
  std::vector<Key> keys;
  const auto end = steady_clock::now() + budget;
  while (keys.size() < n && steady_clock::now() < end) {
    auto k = src.poll(milliseconds(100));
    keys.insert(keys.end(), k.begin(), k.end());
  }
  return keys;
}

}  // namespace

TEST(RawTerminal, RawModeThenRestoredOnDestruction) {
  Pty pty;
  const termios before = pty.attrs();
  ASSERT_TRUE(before.c_lflag & ICANON);
  ASSERT_TRUE(before.c_lflag & ECHO);
  {
    RawTerminal raw(pty.slave);
    EXPECT_TRUE(raw.active());
    const termios now = pty.attrs();
    EXPECT_FALSE(now.c_lflag & ICANON);
    EXPECT_FALSE(now.c_lflag & ECHO);
    EXPECT_TRUE(now.c_lflag & ISIG);  // keep_signals default
    EXPECT_TRUE(now.c_oflag & OPOST);
    EXPECT_EQ(now.c_cc[VMIN], 0);
    EXPECT_EQ(now.c_cc[VTIME], 0);
  }
  EXPECT_TRUE(same_mode(pty.attrs(), before));
}

TEST(RawTerminal, NoSignalsOption) {
  Pty pty;
  RawTerminal raw(pty.slave, RawTerminal::Options{false});
  EXPECT_FALSE(pty.attrs().c_lflag & ISIG);
}

TEST(RawTerminal, RestoredWhenAnExceptionUnwinds) {
  Pty pty;
  const termios before = pty.attrs();
  try {
    RawTerminal raw(pty.slave);
    throw std::runtime_error("boom");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(same_mode(pty.attrs(), before));
}

TEST(RawTerminal, RestoreActiveIsIdempotentAndOnlyOneActive) {
  Pty pty, other;
  const termios before = pty.attrs();
  RawTerminal raw(pty.slave);
  EXPECT_THROW(RawTerminal second(other.slave), TeleopError);
  RawTerminal::restore_active();
  EXPECT_FALSE(raw.active());
  EXPECT_TRUE(same_mode(pty.attrs(), before));
  RawTerminal::restore_active();
  raw.restore();
  EXPECT_TRUE(same_mode(pty.attrs(), before));
  // The slot is free again: a new one may be created, and the old object's destructor must not touch it.
  RawTerminal again(other.slave);
  EXPECT_TRUE(again.active());
}

TEST(RawTerminal, OldObjectDoesNotRestoreANewerTerminal) {
  Pty a, b;
  auto first = std::make_unique<RawTerminal>(a.slave);
  RawTerminal::restore_active();
  RawTerminal second(b.slave);
  first.reset();  // destructor of the stale one
  EXPECT_TRUE(second.active());
  EXPECT_FALSE(b.attrs().c_lflag & ICANON);
}

TEST(RawTerminal, RejectsNonTty) {
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  try {
    RawTerminal raw(p[0]);
    FAIL() << "expected TeleopError";
  } catch (const TeleopError& e) {
    EXPECT_NE(std::string(e.what()).find("not a tty"), std::string::npos);
  }
  close(p[0]);
  close(p[1]);
}

// In the children below the raw mode is checked before exiting (exit code 2 otherwise), so the parent's
// "restored" check cannot pass merely because raw mode was never set.
TEST(RawTerminal, RestoredByAtexitInAChildProcess) {
  Pty pty;
  const termios before = pty.attrs();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    RawTerminal::install_atexit();
    new RawTerminal(pty.slave);  // deliberately leaked: no destructor runs, only the atexit hook
    if (pty.attrs().c_lflag & ICANON) _exit(2);
    std::exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(same_mode(pty.attrs(), before));
}

namespace {
extern "C" void restore_and_exit(int) {
  RawTerminal::restore_active();
  _exit(0);
}
}  // namespace

TEST(RawTerminal, RestoredFromASignalHandler) {
  Pty pty;
  const termios before = pty.attrs();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    struct sigaction sa {};
    sa.sa_handler = restore_and_exit;
    sigaction(SIGTERM, &sa, nullptr);
    new RawTerminal(pty.slave);
    if (pty.attrs().c_lflag & ICANON) _exit(2);
    raise(SIGTERM);
    _exit(3);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(same_mode(pty.attrs(), before));
}

TEST(TerminalKeySource, ReadsCharactersAndArrowKeys) {
  Pty pty;
  TerminalKeySource src(pty.slave);
  pty.write_master("w\x1b[Ad");
  const auto keys = poll_until(src, 3, milliseconds(1000));
  ASSERT_EQ(keys.size(), 3u);
  EXPECT_EQ(action_for(keys[0]), Action::Forward);
  EXPECT_EQ(keys[1].kind, KeyKind::Up);
  EXPECT_EQ(action_for(keys[2]), Action::SpinRight);
}

TEST(TerminalKeySource, LoneEscapeIsReportedAfterTheEscapeTimeout) {
  Pty pty;
  TerminalKeySource src(pty.slave);
  pty.write_master("\x1b");
  const auto t0 = steady_clock::now();
  const auto keys = poll_until(src, 1, milliseconds(1000));
  const double dt = duration<double>(steady_clock::now() - t0).count();
  ASSERT_EQ(keys.size(), 1u);
  EXPECT_EQ(keys[0].kind, KeyKind::Escape);
  EXPECT_EQ(action_for(keys[0]), Action::Quit);
  EXPECT_GE(dt, 0.045);
  EXPECT_LT(dt, 0.3);
}

TEST(TerminalKeySource, EchoIsOffInRawMode) {
  Pty pty;
  TerminalKeySource src(pty.slave);
  pty.write_master("w");
  ASSERT_EQ(poll_until(src, 1, milliseconds(1000)).size(), 1u);
  // With ECHO on, the 'w' would come back on the master side.
  pollfd p{pty.master, POLLIN, 0};
  EXPECT_EQ(poll(&p, 1, 50), 0);
}

TEST(TerminalKeySource, PollNeverBlocksLongerThanTheCap) {
  Pty pty;
  TerminalKeySource src(pty.slave);
  const auto t0 = steady_clock::now();
  EXPECT_TRUE(src.poll(milliseconds(5000)).empty());
  const double dt = duration<double>(steady_clock::now() - t0).count();
  EXPECT_GE(dt, 0.09);
  EXPECT_LE(dt, 0.100 + 0.05);
  EXPECT_FALSE(src.finished());
}

TEST(TerminalKeySource, HangupFinishes) {
  Pty pty;
  TerminalKeySource src(pty.slave);
  close(pty.master);
  pty.master = -1;
  const auto t0 = steady_clock::now();
  while (!src.finished() && steady_clock::now() - t0 < seconds(1)) src.poll(milliseconds(100));
  EXPECT_TRUE(src.finished());
}
