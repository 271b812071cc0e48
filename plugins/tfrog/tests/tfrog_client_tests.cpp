// Tests of tfrog::Client against the stand-in libypspur.so, loaded through the client's own dlopen path.
//
// Modes: the stand-in reads DICHFLOW_YPSPUR_STANDIN_MODE / _LOG at every YPSpur_initex, and the tests
// also force modes in-process with dichflow_standin_set_mode(); every test starts from
// dichflow_standin_reset() (a fresh coordinator), so the tests run in one process or one per test (ctest).
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <signal.h>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dichflow/tfrog/client.hpp"
#include "standin_access.hpp"

using namespace dichflow::tfrog;
using namespace std::chrono;
using namespace std::chrono_literals;

namespace {

// This program is not the plugin, so the client would look for the supervisor beside the test binary: point it
// at the one built in the tree (every connect() below starts one, as in production).
const bool supervisor_configured = [] {
  setenv("DICHFLOW_TFROG_SUPERVISOR", DICHFLOW_TFROG_SUPERVISOR, 0);
  return true;
}();

using tfrog_test::kStandinDir;
using tfrog_test::Standin;
using tfrog_test::standin;

struct LogLine {
  double t = 0;
  std::string fn;
  std::vector<std::string> args;
};

double mono_now() { return duration<double>(steady_clock::now().time_since_epoch()).count(); }

template <class Pred>
bool wait_for(Pred p, milliseconds budget) {
  const auto end = steady_clock::now() + budget;
  while (steady_clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return p();
}

class TfrogClient : public ::testing::Test {
 protected:
  void SetUp() override {
    log_path_ = testing::TempDir() + "/ypspur_standin_" + std::to_string(getpid()) + "_" +
                testing::UnitTest::GetInstance()->current_test_info()->name() + ".log";
    std::remove(log_path_.c_str());
    setenv("DICHFLOW_YPSPUR_STANDIN_LOG", log_path_.c_str(), 1);
    unsetenv("DICHFLOW_YPSPUR_STANDIN_MODE");
    standin().reset();
  }
  void TearDown() override {
    standin().release_stalls();  // let any worker stuck in the stand-in finish
    unsetenv("DICHFLOW_YPSPUR_STANDIN_MODE");
  }

  static ClientOptions options() {
    ClientOptions o;
    o.library_path = kStandinDir;
    o.user_limits = Limits{0.5, 10.0, 1.0, 10.0};  // robot maxima in the stand-in: 1.0, 3.14, 2.0, 6.28
    o.call_timeout = 100ms;
    o.command_timeout = 300ms;
    return o;
  }

  std::vector<LogLine> log() const {
    std::vector<LogLine> out;
    std::ifstream in(log_path_);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      LogLine l;
      ls >> l.t >> l.fn;
      std::string a;
      while (ls >> a) l.args.push_back(a);
      out.push_back(l);
    }
    return out;
  }
  static int find(const std::vector<LogLine>& log, const std::string& fn, int from = 0) {
    for (int i = from; i < static_cast<int>(log.size()); ++i)
      if (log[i].fn == fn) return i;
    return -1;
  }
  static bool is_zero_vel(const LogLine& l) {
    return l.fn == "YPSpur_vel" && l.args.size() == 2 && std::stod(l.args[0]) == 0.0 &&
           std::stod(l.args[1]) == 0.0;
  }

  std::string log_path_;
};

}  // namespace

// The stand-in itself behaves like a fresh coordinator: YPSpur_vel moves nothing until the limits are set.
TEST_F(TfrogClient, StandinLimitsStartAtZero) {
  Standin& s = standin();
  auto initex = reinterpret_cast<int (*)(int)>(dlsym(s.handle, "YPSpur_initex"));
  auto vel = reinterpret_cast<int (*)(double, double)>(dlsym(s.handle, "YPSpur_vel"));
  auto set = [&](const char* name, double v) {
    return reinterpret_cast<int (*)(double)>(dlsym(s.handle, name))(v);
  };
  ASSERT_TRUE(initex && vel);
  ASSERT_EQ(initex(0x7045), 1);
  ASSERT_EQ(vel(0.3, 0.0), 1);
  std::this_thread::sleep_for(50ms);
  double x, y, th, v, w;
  s.state(&x, &y, &th, &v, &w);
  EXPECT_EQ(v, 0.0);
  EXPECT_EQ(x, 0.0);
  ASSERT_EQ(set("YPSpur_set_vel", 1.0), 1);
  ASSERT_EQ(set("YPSpur_set_angvel", 1.0), 1);
  ASSERT_EQ(set("YPSpur_set_accel", 1.0), 1);
  ASSERT_EQ(set("YPSpur_set_angaccel", 1.0), 1);
  std::this_thread::sleep_for(50ms);
  s.state(&x, &y, &th, &v, &w);
  EXPECT_GT(v, 0.0);
  EXPECT_GT(x, 0.0);
  ASSERT_EQ(vel(0.0, 0.0), 1);
}

TEST_F(TfrogClient, LoadsThroughThePathParameterAndSetsLimitsBeforeDriving) {
  Client c(options());
  EXPECT_EQ(c.library_file(), kStandinDir + "/libypspur.so");
  EXPECT_EQ(c.state(), State::Disconnected);
  c.connect();
  ASSERT_EQ(c.state(), State::Connected);
  c.send(0.2, 0.1);
  ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.2, 0.1); }, 500ms));

  const Status st = c.status();
  EXPECT_DOUBLE_EQ(st.robot_maxima.v, 1.0);
  EXPECT_DOUBLE_EQ(st.robot_maxima.w, 3.14);
  EXPECT_DOUBLE_EQ(st.applied.v, 0.5);     // user's limit is lower
  EXPECT_DOUBLE_EQ(st.applied.w, 3.14);    // robot's limit is lower
  EXPECT_DOUBLE_EQ(st.applied.acc_v, 1.0);
  EXPECT_DOUBLE_EQ(st.applied.acc_w, 6.28);
  double v, w, av, aw;
  standin().limits(&v, &w, &av, &aw);
  EXPECT_DOUBLE_EQ(v, 0.5);
  EXPECT_DOUBLE_EQ(w, 3.14);
  EXPECT_DOUBLE_EQ(av, 1.0);
  EXPECT_DOUBLE_EQ(aw, 6.28);

  const auto L = log();
  const int init = find(L, "YPSpur_initex");
  ASSERT_GE(init, 0);
  EXPECT_EQ(L[init].args.at(0), "0x7045");
  const int first_vel = find(L, "YPSpur_vel");
  ASSERT_GT(first_vel, init);
  for (const char* fn : {"YPSpur_set_vel", "YPSpur_set_angvel", "YPSpur_set_accel", "YPSpur_set_angaccel"}) {
    const int i = find(L, fn);
    EXPECT_GT(i, init) << fn;
    EXPECT_LT(i, first_vel) << fn << " must come before the first YPSpur_vel";
  }
  // The maxima were read (ids 20..23) before the limits were set.
  int params = 0;
  for (int i = init; i < find(L, "YPSpur_set_vel"); ++i)
    if (L[i].fn == "YP_get_parameter") ++params;
  EXPECT_EQ(params, 4);
}

TEST_F(TfrogClient, CommandsReachTheRobotClampedAndOdometryFollows) {
  Client c(options());
  c.connect();
  SendResult r = c.send(3.0, -20.0);
  EXPECT_TRUE(r.accepted);
  EXPECT_TRUE(r.clamped);
  EXPECT_DOUBLE_EQ(r.v, 0.5);
  EXPECT_DOUBLE_EQ(r.w, -3.14);
  ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.5, -3.14); }, 500ms));

  r = c.send(0.3, 0.0);
  EXPECT_FALSE(r.clamped);
  const Pose p0 = c.pose(Frame::BS);
  const auto t0 = steady_clock::now();
  while (steady_clock::now() - t0 < 600ms) {  // keep the watchdog fed
    c.send(0.3, 0.0);
    std::this_thread::sleep_for(20ms);
  }
  const Pose p1 = c.pose(Frame::BS);
  const double moved = std::hypot(p1.x - p0.x, p1.y - p0.y);
  // 0.6 s at <= 0.3 m/s, ramping at 1 m/s^2 from a slower speed: well above 0.05 m, below 0.2 m.
  EXPECT_GT(moved, 0.05);
  EXPECT_LT(moved, 0.2);
  EXPECT_GT(p1.stamp, 1e9);  // Unix seconds
  const Velocity vel = c.velocity();
  EXPECT_NEAR(vel.v, 0.3, 1e-6);
  EXPECT_NEAR(vel.w, 0.0, 1e-6);
  EXPECT_GE(c.status().commands_sent, 2u);
}

TEST_F(TfrogClient, WatchdogStopsWithinTimeoutPlus50ms) {
  Client c(options());
  std::atomic<int> watchdog_events{0};
  c.set_event_callback([&](const Event& e) {
    if (e.kind == EventKind::WatchdogStop) ++watchdog_events;
  });
  c.connect();
  // Fed every 50 ms for 1 s: no stop.
  for (int i = 0; i < 20; ++i) {
    c.send(0.2, 0.0);
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(find(log(), "YPSpur_stop"), -1) << "watchdog fired while commands kept arriving";
  // The command is handed on (to the client's watchdog and the supervisor's) somewhere inside send(): between
  // these two times. No stop may come before 300 ms after the first, and it must come within 50 ms of the second
  // (on a loaded machine the return from send() came 2.6 ms after the supervisor had the command).
  const double t_before = mono_now();
  c.send(0.2, 0.05);
  const double t_last = mono_now();
  std::this_thread::sleep_for(600ms);

  const auto L = log();
  int stop = -1, zero = -1;
  for (int i = 0; i < static_cast<int>(L.size()); ++i) {
    if (L[i].t < t_before) continue;
    if (zero < 0 && is_zero_vel(L[i])) zero = i;
    if (zero >= 0 && L[i].fn == "YPSpur_stop") {
      stop = i;
      break;
    }
  }
  ASSERT_GE(zero, 0) << "no YPSpur_vel(0, 0) after the commands stopped";
  ASSERT_GT(stop, zero) << "no YPSpur_stop after YPSpur_vel(0, 0)";
  const double delay = L[stop].t - t_last;
  EXPECT_GE(L[stop].t - t_before, 0.300 - 0.002);
  EXPECT_LE(delay, 0.300 + 0.050);
  std::printf("watchdog: YPSpur_stop %.1f ms after the last send (timeout 300 ms)\n", delay * 1e3);
  EXPECT_EQ(c.status().watchdog_stops, 1u);
  EXPECT_EQ(watchdog_events.load(), 1);
  EXPECT_EQ(standin().vel(), std::make_pair(0.0, 0.0));
  EXPECT_EQ(c.state(), State::Connected);  // a watchdog stop is not an error: the next send drives again
  c.send(0.1, 0.0);
  EXPECT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.1, 0.0); }, 500ms));
}

TEST_F(TfrogClient, NoCoordinatorGivesAClearError) {
  setenv("DICHFLOW_YPSPUR_STANDIN_MODE", "no_coordinator", 1);
  Client c(options());
  try {
    c.connect();
    FAIL() << "expected ConnectError";
  } catch (const ConnectError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no ypspur-coordinator answers on message-queue key 0x7045"), std::string::npos) << m;
    EXPECT_NE(m.find("ypspur-coordinator -p ROBOT.param"), std::string::npos) << m;
    EXPECT_NE(m.find("--without-device"), std::string::npos) << m;
  }
  EXPECT_EQ(c.state(), State::Disconnected);
  try {
    c.connect(0x1234);
    FAIL();
  } catch (const ConnectError& e) {
    EXPECT_NE(std::string(e.what()).find("0x1234"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("--msq-key 4660"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(c.send(0.1, 0).accepted);
  // Once a coordinator is there, the same client connects (the process slot was released).
  unsetenv("DICHFLOW_YPSPUR_STANDIN_MODE");
  c.connect();
  EXPECT_EQ(c.state(), State::Connected);
}

TEST_F(TfrogClient, MissingLibraryAndMissingSymbolAreExplained) {
  ClientOptions o = options();
  o.library_path = "/nonexistent/ypspur/libypspur.so";
  try {
    Client c(o);
    FAIL();
  } catch (const LibraryError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/nonexistent/ypspur/libypspur.so"), std::string::npos) << m;
    EXPECT_NE(m.find("No such file"), std::string::npos) << m;  // the dlerror() text
    EXPECT_NE(m.find("install YP-Spur"), std::string::npos) << m;
    EXPECT_NE(m.find("library path"), std::string::npos) << m;
  }
  o.library_path = "libm.so.6";  // loads, but is not libypspur
  try {
    Client c(o);
    FAIL();
  } catch (const LibraryError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("libm.so.6"), std::string::npos) << m;
    EXPECT_NE(m.find("YPSpur_initex"), std::string::npos) << m;
  }
}

TEST_F(TfrogClient, StalledCoordinatorSendNeverBlocksLostIsReportedDestructionDoesNotHang) {
  static std::atomic<bool> destroyed{false};
  static std::atomic<int> events_after_destroy{0};
  destroyed = false;
  events_after_destroy = 0;
  std::atomic<int> lost_events{0};
  auto c = std::make_unique<Client>(options());
  c->set_event_callback([&lost_events](const Event& e) {
    if (destroyed) ++events_after_destroy;
    if (e.kind == EventKind::ConnectionLost) ++lost_events;
  });
  c->connect();
  ASSERT_EQ(standin().set_mode("stall_all"), 0);

  const auto t0 = steady_clock::now();
  double worst_send = 0;
  bool lost_seen = false;
  double lost_after = 0;
  for (int i = 0; i < 400 && steady_clock::now() - t0 < 400ms; ++i) {
    const auto s0 = steady_clock::now();
    c->send(0.1 + 0.001 * i, 0.0);
    worst_send = std::max(worst_send, duration<double>(steady_clock::now() - s0).count());
    if (!lost_seen && c->state() == State::Lost) {
      lost_seen = true;
      lost_after = duration<double>(steady_clock::now() - t0).count();
    }
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_LT(worst_send, 0.005) << "send() blocked";
  ASSERT_TRUE(lost_seen);
  EXPECT_LE(lost_after, 0.100 + 0.050);
  EXPECT_GE(standin().stalled_calls(), 1);
  EXPECT_EQ(lost_events.load(), 1);
  const Status st = c->status();
  EXPECT_NE(st.last_error.find("did not return within 100 ms"), std::string::npos) << st.last_error;
  EXPECT_GT(st.commands_replaced, 0u);  // the stalled worker never took them
  EXPECT_FALSE(c->send(0.1, 0).accepted);

  const auto g0 = steady_clock::now();
  EXPECT_THROW(c->pose(), ConnectionLost);
  EXPECT_LT(duration<double>(steady_clock::now() - g0).count(), 0.02);

  const auto d0 = steady_clock::now();
  c.reset();
  destroyed = true;
  const double destroy_s = duration<double>(steady_clock::now() - d0).count();
  EXPECT_LT(destroy_s, 0.4) << "destruction hung";
  std::printf("stall: lost reported after %.1f ms, worst send() %.3f ms, destructor %.1f ms\n",
              lost_after * 1e3, worst_send * 1e3, destroy_s * 1e3);

  // A new client in the same process sees the stuck worker; once the stall ends it exits cleanly and
  // never calls the destroyed client's callback.
  Client probe(options());
  EXPECT_GE(probe.status().stuck_workers_in_process, 1);
  standin().release_stalls();
  EXPECT_TRUE(wait_for([&] { return probe.status().stuck_workers_in_process == 0; }, 1000ms));
  EXPECT_EQ(events_after_destroy.load(), 0);
}

TEST_F(TfrogClient, StaleQueueAtConnectTimesOut) {
  setenv("DICHFLOW_YPSPUR_STANDIN_MODE", "stall_getters", 1);  // initex succeeds, replies never come
  auto c = std::make_unique<Client>(options());
  const auto t0 = steady_clock::now();
  try {
    c->connect();
    FAIL() << "expected ConnectionLost";
  } catch (const ConnectionLost& e) {
    EXPECT_NE(std::string(e.what()).find("YP_get_parameter"), std::string::npos) << e.what();
  }
  EXPECT_LE(duration<double>(steady_clock::now() - t0).count(), 0.100 + 0.050);
  EXPECT_EQ(c->state(), State::Lost);
  const auto d0 = steady_clock::now();
  c.reset();
  EXPECT_LT(duration<double>(steady_clock::now() - d0).count(), 0.4);
}

TEST_F(TfrogClient, StalledGettersAfterConnect) {
  Client c(options());
  c.connect();
  ASSERT_EQ(standin().set_mode("stall_getters"), 0);
  c.send(0.15, 0.0);  // commands still work
  ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.15, 0.0); }, 500ms));
  const auto t0 = steady_clock::now();
  EXPECT_THROW(c.pose(Frame::GL), ConnectionLost);
  EXPECT_LE(duration<double>(steady_clock::now() - t0).count(), 0.100 + 0.050);
  EXPECT_EQ(c.state(), State::Lost);
  EXPECT_FALSE(c.send(0.1, 0.0).accepted);
  EXPECT_THROW(c.velocity(), ConnectionLost);
}

TEST_F(TfrogClient, StickyErrorIsRecoveredByReinitialising) {
  // connect makes 9 counted calls (4 get_parameter, 4 set_*, vel(0,0); initex is not counted); 2 commands work
  // and the 3rd gets -1, sticky until YPSpur_initex.
  setenv("DICHFLOW_YPSPUR_STANDIN_MODE", "sticky_error_after=11", 1);
  std::atomic<int> failed{0}, reinit{0};
  // No heartbeat here: its get_vel calls are counted too, so on a loaded machine one of them, not the 3rd command,
  // met the sticky error (commands_sent 3 instead of 4). The heartbeat has tests of its own.
  ClientOptions o = options();
  o.heartbeat_period = std::chrono::milliseconds(0);
  Client c(o);
  c.set_event_callback([&](const Event& e) {
    if (e.kind == EventKind::CommandFailed) ++failed;
    if (e.kind == EventKind::Reinitialised) ++reinit;
  });
  c.connect();
  for (int i = 1; i <= 4; ++i) {
    c.send(0.01 * i, 0.0);
    const double want = 0.01 * i;
    ASSERT_TRUE(wait_for([&] { return standin().vel().first == want; }, 500ms)) << "command " << i;
  }
  EXPECT_EQ(c.state(), State::Connected);
  const Status st = c.status();
  EXPECT_EQ(st.reinits, 1u);
  EXPECT_EQ(st.failures, 1u);
  EXPECT_EQ(st.commands_sent, 4u);
  EXPECT_EQ(failed.load(), 1);
  EXPECT_EQ(reinit.load(), 1);

  // Log: the failed vel, then YP_get_error_state, YPSpur_initex, the four limits, the retried vel.
  const auto L = log();
  const int es = find(L, "YP_get_error_state");
  ASSERT_GE(es, 1);
  EXPECT_EQ(L[es - 1].fn, "YPSpur_vel");
  const int init2 = find(L, "YPSpur_initex", es);
  ASSERT_GT(init2, es);
  EXPECT_EQ(L[init2 + 1].fn, "YPSpur_set_vel");
  EXPECT_EQ(L[init2 + 2].fn, "YPSpur_set_angvel");
  EXPECT_EQ(L[init2 + 3].fn, "YPSpur_set_accel");
  EXPECT_EQ(L[init2 + 4].fn, "YPSpur_set_angaccel");
  EXPECT_EQ(L[init2 + 5].fn, "YPSpur_vel");
  EXPECT_EQ(L[init2 + 5].args, L[es - 1].args);  // the same command, retried
}

TEST_F(TfrogClient, StickyErrorWithoutCoordinatorFailsAndReconnects) {
  Client c(options());
  c.connect();
  ASSERT_EQ(standin().set_mode("sticky_error_after=0,no_coordinator"), 0);
  c.send(0.2, 0.0);
  ASSERT_TRUE(wait_for([&] { return c.state() == State::Failed; }, 500ms));
  // One message that says what happened and what to do; not a chain of "failed: ... failed".
  const std::string m = c.status().last_error;
  EXPECT_EQ(m.rfind("ypspur-coordinator (message-queue key 0x7045) stopped: YPSpur_vel returned -1 (YP_get_error_state() = 1, "
                    "libypspur's flag for a failed message-queue send or receive)", 0), 0u) << m;
  EXPECT_NE(m.find("restart it"), std::string::npos) << m;
  EXPECT_EQ(m.find("failed and"), std::string::npos) << m;
  try {
    c.pose();
  } catch (const CommandError& e) {
    EXPECT_EQ(std::string(e.what()), m) << "later calls repeat the reason, not 'call connect() again'";
  }
  EXPECT_FALSE(c.send(0.2, 0.0).accepted);
  EXPECT_THROW(c.pose(), CommandError);
  ASSERT_EQ(standin().set_mode("ok"), 0);
  c.connect();
  EXPECT_EQ(c.state(), State::Connected);
  c.send(0.12, 0.0);
  EXPECT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.12, 0.0); }, 500ms));
}

TEST_F(TfrogClient, StaleQueueIsNoticedByTheHeartbeatWithinASecond) {
  // A coordinator killed with SIGKILL: commands still "succeed" (msgsnd into its queue), replies never come.
  // Only the heartbeat (YPSpur_get_vel every 200 ms) can notice it in a client that only sends.
  for (const bool heartbeat : {true, false}) {
    standin().reset();
    ClientOptions o = options();
    o.heartbeat_period = heartbeat ? 200ms : 0ms;
    Client c(o);
    c.connect();
    std::atomic<bool> done{false};
    std::atomic<int> refused{0};
    std::thread sender([&] {
      while (!done) {
        if (!c.send(0.2, 0.0).accepted) ++refused;
        std::this_thread::sleep_for(20ms);
      }
    });
    std::this_thread::sleep_for(300ms);
    ASSERT_EQ(standin().set_mode("stale_queue"), 0);
    const auto t0 = steady_clock::now();
    const bool lost = wait_for([&] { return c.state() == State::Lost; }, 1500ms);
    const double after = duration<double>(steady_clock::now() - t0).count();
    done = true;
    sender.join();
    if (heartbeat) {
      ASSERT_TRUE(lost) << "a drive-only client must notice a dead coordinator";
      EXPECT_LT(after, 0.2 + 0.1 + 0.1) << "heartbeat period + call timeout + slack";
      const std::string m = c.status().last_error;
      EXPECT_EQ(m.rfind("ypspur-coordinator (message-queue key 0x7045) stopped answering (YPSpur_get_vel did not return within 100 ms)", 0), 0u) << m;
      EXPECT_NE(m.find("restart it"), std::string::npos) << m;
      std::printf("stale queue noticed by the heartbeat after %.0f ms\n", after * 1e3);
    } else {
      EXPECT_FALSE(lost) << "without a heartbeat the sends keep succeeding (what makes a stale queue dangerous)";
      EXPECT_EQ(refused.load(), 0);
    }
    standin().release_stalls();
  }
}

TEST_F(TfrogClient, ConnectStartsTheDeadManSupervisorAndAStopReapsIt) {
  int pid = -1;
  {
    Client c(options());
    c.connect();
    pid = c.status().supervisor_pid;
    ASSERT_GT(pid, 0);
    EXPECT_EQ(kill(pid, 0), 0) << "the supervisor runs";
    // It has a libypspur connection of its own (the stand-in logs it to a file of its own).
    std::ifstream sup(log_path_ + ".supervisor");
    std::string all((std::istreambuf_iterator<char>(sup)), std::istreambuf_iterator<char>());
    EXPECT_NE(all.find("YPSpur_initex 0x7045 1"), std::string::npos) << all;
  }
  // A clean close says goodbye: the supervisor exits and is reaped (no zombie left, so the pid is gone).
  EXPECT_TRUE(wait_for([&] { return kill(pid, 0) != 0; }, 500ms));

  ClientOptions o = options();
  o.supervisor = false;
  Client plain(o);
  plain.connect();
  EXPECT_EQ(plain.status().supervisor_pid, -1);
}

TEST_F(TfrogClient, ASupervisorThatDiesStopsTheRobotAndFailsTheClient) {
  Client c(options());
  c.connect();
  c.send(0.2, 0.0);
  ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.2, 0.0); }, 500ms));
  const int pid = c.status().supervisor_pid;
  ASSERT_GT(pid, 0);
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  const auto t0 = steady_clock::now();
  ASSERT_TRUE(wait_for([&] { return c.state() == State::Failed; }, 500ms));
  EXPECT_LT(duration<double>(steady_clock::now() - t0).count(), 0.1);
  EXPECT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.0, 0.0); }, 200ms)) << "the robot must be stopped";
  EXPECT_NE(c.status().last_error.find("dead-man supervisor"), std::string::npos) << c.status().last_error;
  EXPECT_FALSE(c.send(0.2, 0.0).accepted);
  c.connect();  // a new connection gets a new supervisor
  EXPECT_EQ(c.state(), State::Connected);
  EXPECT_GT(c.status().supervisor_pid, 0);
  EXPECT_NE(c.status().supervisor_pid, pid);
}

TEST_F(TfrogClient, AMissingSupervisorFailsTheConnectSayingHowToDoWithout) {
  ClientOptions o = options();
  o.supervisor_path = "/nonexistent/dichflow-tfrog-supervisor";
  Client c(o);
  try {
    c.connect();
    FAIL() << "connect() without its supervisor must fail";
  } catch (const ConnectError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("/nonexistent/dichflow-tfrog-supervisor"), std::string::npos) << m;
    EXPECT_NE(m.find("supervisor: false"), std::string::npos) << m;
  }
  EXPECT_EQ(c.state(), State::Disconnected);
  o.supervisor_path.clear();
  Client again(o);  // the process slot was given back
  EXPECT_NO_THROW(again.connect());
}

TEST_F(TfrogClient, UnfreezeSendsZeroFirst) {
  Client c(options());
  c.connect();
  c.freeze();
  c.send(0.2, 0.1);  // stored by the coordinator while frozen
  ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.2, 0.1); }, 500ms));
  c.unfreeze();
  const auto L = log();
  const int unfreeze = find(L, "YPSpur_unfreeze");
  ASSERT_GT(unfreeze, 0);
  EXPECT_TRUE(is_zero_vel(L[unfreeze - 1]));
  double x, y, th, v, w;
  std::this_thread::sleep_for(50ms);
  standin().state(&x, &y, &th, &v, &w);
  EXPECT_EQ(v, 0.0);  // the stored (0.2, 0.1) did not take effect
  EXPECT_EQ(w, 0.0);
}

TEST_F(TfrogClient, DestructionStopsTheRobot) {
  {
    Client c(options());
    c.connect();
    c.send(0.2, 0.0);
    ASSERT_TRUE(wait_for([] { return standin().vel() == std::make_pair(0.2, 0.0); }, 500ms));
  }
  const auto L = log();
  ASSERT_GE(L.size(), 2u);
  EXPECT_TRUE(is_zero_vel(L[L.size() - 2]));
  EXPECT_EQ(L.back().fn, "YPSpur_stop");
}

TEST_F(TfrogClient, ExplicitStopDropsThePendingCommand) {
  Client c(options());
  c.connect();
  c.send(0.2, 0.0);
  EXPECT_TRUE(c.stop_robot());
  EXPECT_EQ(standin().vel(), std::make_pair(0.0, 0.0));
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(standin().vel(), std::make_pair(0.0, 0.0));
}

TEST_F(TfrogClient, PoseFrames) {
  Client c(options());
  c.connect();
  c.set_pose(Frame::GL, 1.0, 2.0, 0.5);
  const Pose gl = c.pose(Frame::GL);
  EXPECT_NEAR(gl.x, 1.0, 1e-9);
  EXPECT_NEAR(gl.y, 2.0, 1e-9);
  EXPECT_NEAR(gl.theta, 0.5, 1e-9);
  const Pose bs = c.pose(Frame::BS);
  EXPECT_NEAR(bs.x, 0.0, 1e-9);
  EXPECT_NEAR(bs.theta, 0.0, 1e-9);
  const auto L = log();
  const int gp = find(L, "YPSpur_get_pos");
  ASSERT_GE(gp, 0);
  EXPECT_EQ(L[gp].args.at(0), "2");  // CS_GL
}

TEST_F(TfrogClient, OneConnectedClientPerProcess) {
  Client a(options());
  a.connect();
  Client b(options());
  try {
    b.connect();
    FAIL();
  } catch (const ConnectError& e) {
    EXPECT_NE(std::string(e.what()).find("one connection per process"), std::string::npos);
  }
}

TEST_F(TfrogClient, BadInputs) {
  ClientOptions o = options();
  o.user_limits.v = 0;
  EXPECT_THROW(Client{o}, ConfigError);
  Client c(options());
  EXPECT_THROW(c.pose(), CommandError);  // not connected
  c.connect();
  EXPECT_THROW(c.send(std::nan(""), 0.0), ConfigError);
  EXPECT_THROW(c.send(0.0, INFINITY), ConfigError);
}
