// Graph-level tests of teleop.keyboard through the engine: key scripts (fast and real time), quit stops the
// graph, the 100 ms produce() bound, the tty requirement, and a real raw terminal on a pseudo-terminal
// restored on every exit path.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pty.h>
#include <termios.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "dichflow/log.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/testing.hpp"

using dichflow::RunResult;
using dichflow::msgs::VelocityCommand;
using dichflow::testing::GraphHarness;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

class TeleopStage : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("teleop_stage_" + std::to_string(getpid()) + "_" +
                                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    h_.sink<VelocityCommand>("t.cmd");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string script(const std::string& text) {
    const auto p = dir_ / "keys.txt";
    std::ofstream(p) << text;
    return p.string();
  }

  GraphHarness h_;
  fs::path dir_;
};

TEST_F(TeleopStage, FastScriptGivesTheKeyCommandsResentAtTheRateThenAFinalStop) {
  const auto file = script("forward 1.0\nspin_left 0.5\n# a comment\ns 0.2\nesc\n");
  auto r = h_.run_string(R"(
stages:
  keys: {type: teleop.keyboard, params: {mode: script, script: )" + file + R"(, pace: fast, rate: 10, v: 0.25, spin_omega: 0.4}}
  out: {type: t.cmd}
connections: [keys.command -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.status, RunResult::Status::Completed);
  const auto got = h_.collected_messages("out");
  ASSERT_GE(got.size(), 10u);
  int forward = 0, spin = 0, still = 0;
  for (std::size_t i = 0; i + 1 < got.size(); ++i) {
    const auto& c = got[i].message.get<VelocityCommand>();
    const double t = got[i].header.stamp;
    EXPECT_FALSE(c.stop) << "only the last command is an explicit stop";
    if (i > 0) {
      EXPECT_GT(t, got[i - 1].header.stamp) << "script-time stamps increase";
    }
    if (t < 1.0 - 1e-9) {
      EXPECT_EQ(c.v, 0.25) << "t=" << t;
      EXPECT_EQ(c.omega, 0.0);
      ++forward;
    } else if (t < 1.5 - 1e-9) {
      EXPECT_EQ(c.v, 0.0) << "t=" << t;
      EXPECT_EQ(c.omega, 0.4);
      ++spin;
    } else {
      EXPECT_EQ(c.v, 0.0);
      EXPECT_EQ(c.omega, 0.0);
      ++still;
    }
  }
  EXPECT_EQ(forward, 10);  // t = 0, 0.1, ..., 0.9
  EXPECT_EQ(spin, 5);
  EXPECT_GE(still, 2);
  const auto& last = got.back().message.get<VelocityCommand>();
  EXPECT_TRUE(last.stop);
  EXPECT_EQ(last.v, 0.0);
  EXPECT_NEAR(got.back().header.stamp, 1.7, 1e-9);
  EXPECT_LT(r.seconds, 0.5) << "fast pace does not wait out the holds";
}

TEST_F(TeleopStage, DeadManHoldTimeoutRevertsToStop) {
  const auto file = script("w 1.0\nquit\n");
  auto r = h_.run_string(R"(
stages:
  keys: {type: teleop.keyboard, params: {mode: script, script: )" + file + R"(, pace: fast, rate: 0, hold_timeout: 0.3}}
  out: {type: t.cmd}
connections: [keys.command -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto got = h_.collected_messages("out");
  // rate 0: only changes are sent: forward at 0, stop at the hold expiry (0.3 s), the final stop at 1.0 s.
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].message.get<VelocityCommand>().v, 0.3);
  EXPECT_EQ(got[1].message.get<VelocityCommand>().v, 0.0);
  EXPECT_FALSE(got[1].message.get<VelocityCommand>().stop);
  EXPECT_NEAR(got[1].header.stamp, 0.3, 1e-6);
  EXPECT_TRUE(got[2].message.get<VelocityCommand>().stop);
}

TEST_F(TeleopStage, QuitKeyStopsTheWholeGraphInRealTime) {
  const auto file = script("forward 0.3\nd 0.2\nquit\nforward 5\n");
  const double t0 = now_s();
  // The blocking source alone would keep the graph running for ever: only the quit key can end it.
  auto r = h_.run_string(R"(
stages:
  keys: {type: teleop.keyboard, params: {mode: script, script: )" + file + R"(}}
  cam: {type: test.blocking_source, params: {count: 1}}
  p: {type: test.expect_count, params: {count: 1}}
  out: {type: t.cmd}
connections: [keys.command -> out.in, cam.value -> p.in]
)");
  const double dt = now_s() - t0;
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_GE(dt, 0.5);
  // The script would hold "forward" for 5 s more after quit: ending well before that proves quit stopped the
  // graph (the bound leaves room for loading plugins on a busy machine).
  EXPECT_LT(dt, 4.0);
  const auto cmds = h_.collected<VelocityCommand>("out");
  ASSERT_GE(cmds.size(), 5u);  // forward (+2 re-sends), spin right (+1), final stop
  EXPECT_EQ(cmds.front().v, 0.3);
  bool spun = false;
  for (auto& c : cmds) spun |= c.omega == -0.5;
  EXPECT_TRUE(spun);
  EXPECT_TRUE(cmds.back().stop);
  for (std::size_t i = 0; i + 1 < cmds.size(); ++i) EXPECT_FALSE(cmds[i].stop);
}

TEST_F(TeleopStage, ProduceReturnsWithin100msSoAStopIsPrompt) {
  // rate 0 and a long hold: produce() has nothing to send for 10 s and must still return every 100 ms.
  const auto file = script("forward 10\n");
  auto g = h_.engine().load_string(R"(
stages:
  keys: {type: teleop.keyboard, params: {mode: script, script: )" + file + R"(, rate: 0}}
  out: {type: t.cmd}
connections: [keys.command -> out.in]
)");
  RunResult r;
  double t_stop = 0, t_end = 0;
  std::thread runner([&] {
    r = g.run();
    t_end = now_s();
  });
  std::this_thread::sleep_for(300ms);
  t_stop = now_s();
  g.stop();
  runner.join();
  EXPECT_EQ(r.status, RunResult::Status::Stopped);
  EXPECT_LT(t_end - t_stop, 0.15);
  EXPECT_EQ(h_.collected<VelocityCommand>("out").size(), 1u);
}

TEST_F(TeleopStage, TerminalModeWithoutATtyFailsClearly) {
  const int saved = dup(STDIN_FILENO);
  const int null_fd = open("/dev/null", O_RDONLY);
  ASSERT_GE(null_fd, 0);
  dup2(null_fd, STDIN_FILENO);
  auto r = h_.run_string("stages:\n  keys: {type: teleop.keyboard}\n  out: {type: t.cmd}\nconnections: [keys.command -> out.in]\n");
  dup2(saved, STDIN_FILENO);
  close(saved);
  close(null_fd);
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_NE(r.error.find("teleop.keyboard needs a terminal (stdin is not a tty); use mode: script"), std::string::npos) << r.error;
}

TEST_F(TeleopStage, BadParametersAreRejected) {
  auto r1 = h_.run_string("stages:\n  keys: {type: teleop.keyboard, params: {mode: script}}\n  out: {type: t.cmd}\nconnections: [keys.command -> out.in]\n");
  EXPECT_EQ(r1.status, RunResult::Status::Failed);
  EXPECT_NE(r1.error.find("mode script needs the `script` parameter"), std::string::npos) << r1.error;
  const auto file = script("forward 1\nfly 2\n");
  auto r2 = h_.run_string("stages:\n  keys: {type: teleop.keyboard, params: {mode: script, script: " + file +
                          "}}\n  out: {type: t.cmd}\nconnections: [keys.command -> out.in]\n");
  EXPECT_EQ(r2.status, RunResult::Status::Failed);
  EXPECT_NE(r2.error.find("line 2"), std::string::npos) << r2.error;
  auto r3 = h_.run_string("stages:\n  keys: {type: teleop.keyboard, params: {pace: fast}}\n  out: {type: t.cmd}\nconnections: [keys.command -> out.in]\n");
  EXPECT_EQ(r3.status, RunResult::Status::Failed);
  EXPECT_NE(r3.error.find("apply to mode: script"), std::string::npos) << r3.error;
}

// A real terminal: a pseudo-terminal's slave as stdin.
class TeleopPty : public TeleopStage {
 protected:
  void SetUp() override {
    TeleopStage::SetUp();
    ASSERT_EQ(openpty(&master_, &slave_, nullptr, nullptr, nullptr), 0);
    saved_stdin_ = dup(STDIN_FILENO);
    dup2(slave_, STDIN_FILENO);
    ASSERT_EQ(tcgetattr(STDIN_FILENO, &before_), 0);
    ASSERT_TRUE(before_.c_lflag & ICANON);
  }
  void TearDown() override {
    dup2(saved_stdin_, STDIN_FILENO);
    close(saved_stdin_);
    close(slave_);
    close(master_);
    TeleopStage::TearDown();
  }
  bool raw_now() {
    termios t{};
    tcgetattr(STDIN_FILENO, &t);
    return !(t.c_lflag & ICANON) && !(t.c_lflag & ECHO);
  }
  bool restored() {
    termios t{};
    tcgetattr(STDIN_FILENO, &t);
    return t.c_lflag == before_.c_lflag && t.c_iflag == before_.c_iflag && t.c_cc[VMIN] == before_.c_cc[VMIN];
  }
  void type(const char* bytes) { ASSERT_EQ(write(master_, bytes, std::strlen(bytes)), static_cast<ssize_t>(std::strlen(bytes))); }
  static bool wait_until(const std::function<bool()>& p, std::chrono::milliseconds budget) {
    const auto end = std::chrono::steady_clock::now() + budget;
    while (std::chrono::steady_clock::now() < end) {
      if (p()) return true;
      std::this_thread::sleep_for(2ms);
    }
    return p();
  }

  const char* kGraph = "stages:\n  keys: {type: teleop.keyboard, params: {rate: 20}}\n  out: {type: t.cmd}\nconnections: [keys.command -> out.in]\n";
  int master_ = -1, slave_ = -1, saved_stdin_ = -1;
  termios before_{};
};

TEST_F(TeleopPty, KeysDriveAndCtrlDQuitsAndTheTerminalIsRestored) {
  auto g = h_.engine().load_string(kGraph);
  RunResult r;
  std::atomic<bool> done{false};
  std::thread runner([&] {
    r = g.run();
    done = true;
  });
  ASSERT_TRUE(wait_until([&] { return raw_now(); }, 2000ms)) << "raw mode while running";
  type("w");
  ASSERT_TRUE(wait_until([&] {
    for (auto& c : h_.collected<VelocityCommand>("out"))
      if (c.v > 0) return true;
    return false;
  }, 2000ms));
  type("\x1b[D");  // Left arrow: spin left
  std::this_thread::sleep_for(150ms);
  type("\x04");  // Ctrl-D: quit
  const bool ended = wait_until([&] { return done.load(); }, 2000ms);
  if (!ended) g.stop();
  runner.join();
  ASSERT_TRUE(ended) << "the quit key must end the graph";
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_TRUE(restored());
  const auto cmds = h_.collected<VelocityCommand>("out");
  bool spun = false;
  for (auto& c : cmds) spun |= c.omega == 0.5 && c.v == 0.0;
  EXPECT_TRUE(spun);
  ASSERT_FALSE(cmds.empty());
  EXPECT_TRUE(cmds.back().stop);
}

TEST_F(TeleopPty, GraphStopRestoresTheTerminal) {
  auto g = h_.engine().load_string(kGraph);
  RunResult r;
  std::thread runner([&] { r = g.run(); });
  ASSERT_TRUE(wait_until([&] { return raw_now(); }, 2000ms));
  g.stop();
  runner.join();
  EXPECT_EQ(r.status, RunResult::Status::Stopped) << r.error;
  EXPECT_TRUE(restored());
}

TEST_F(TeleopPty, EmergencyHookRestoresTheTerminalWhileRunning) {
  auto g = h_.engine().load_string(kGraph);
  RunResult r;
  std::thread runner([&] { r = g.run(); });
  ASSERT_TRUE(wait_until([&] { return raw_now(); }, 2000ms));
  dichflow::run_emergency_hooks();  // the second-Ctrl-C path, just before _Exit
  EXPECT_TRUE(restored());
  g.stop();
  runner.join();
  EXPECT_TRUE(restored());
}

// ---- through the CLI ----

TEST_F(TeleopStage, CliRunOfAKeyScriptPrintsTheCommandsAndEndsWithTheStop) {
  const auto file = script("forward 0.2\nquit\n");
  const auto graph = dir_ / "g.yaml";
  std::ofstream(graph) << "stages:\n  keys: {type: teleop.keyboard, params: {mode: script, script: keys.txt, pace: fast}}\n"
                          "  p: {type: test.print}\nconnections: [keys.command -> p.in]\n";
  const std::string cmd = std::string(DICHFLOW_CLI) + " run " + graph.string() + " 2>/dev/null";
  FILE* f = popen(cmd.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, f)) out += buf;
  const int rc = pclose(f);
  EXPECT_EQ(WEXITSTATUS(rc), 0) << out;
  EXPECT_NE(out.find("frame=0 v=0.3 omega=0 stop=0"), std::string::npos) << out;
  EXPECT_NE(out.find("v=0 omega=0 stop=1\n"), std::string::npos) << out;
  EXPECT_EQ(out.rfind("stop=1"), out.size() - std::string("stop=1\n").size()) << "the stop comes last:\n" << out;
}

}  // namespace
