// The control path (`control_path: true`): its stages run on threads of their own, ahead of background stages
// that hold every TBB worker, at a raised priority when the system allows it and with a warning when not.
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "dichflow/msgs/robot.hpp"
#include "dichflow/testing.hpp"

using dichflow::ProcessContext;
using dichflow::StageSpec;
using dichflow::msgs::Scalar;
using dichflow::testing::GraphHarness;

namespace {

// What each stage saw of the thread that ran it: the thread's name and nice value.
struct ThreadSeen {
  std::string name;
  int nice = 0;
};
std::mutex seen_mu;
std::map<std::string, ThreadSeen> seen;  // by stage name

ThreadSeen this_thread() {
  char name[32] = {};
  pthread_getname_np(pthread_self(), name, sizeof name);
  return {name, getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)))};
}

// Passes `value` on (or just looks at it, as a sink) and notes its thread; `sleep_ms` of work per frame.
class Probe : public dichflow::Stage {
 public:
  void configure(const dichflow::Config& c) override {
    name_ = c.name();
    sleep_ = std::chrono::milliseconds(c.get_int("sleep_ms"));
  }
  void process(ProcessContext& ctx) override {
    {
      std::lock_guard lk(seen_mu);
      seen[name_] = this_thread();
    }
    std::this_thread::sleep_for(sleep_);
    if (const Scalar* v = ctx.maybe<Scalar>("value")) emitted_ = *v;
    if (has_output_) ctx.out("value", emitted_);
  }
  bool has_output_ = false;

 private:
  std::string name_;
  std::chrono::milliseconds sleep_{0};
  Scalar emitted_{};
};
class ProbeTransform : public Probe {
 public:
  ProbeTransform() { has_output_ = true; }
};

void add_probes(GraphHarness& h) {
  StageSpec t("t.probe", "passes value on, notes its thread, sleeps sleep_ms per frame");
  t.transform().input<Scalar>("value", "in").sampled_input<Scalar>("side", "not waited for").output<Scalar>("value", "out");
  t.param("sleep_ms", 0, "work per frame");
  t.factory<ProbeTransform>();
  StageSpec k("t.probe_sink", "notes its thread, sleeps sleep_ms per frame");
  k.sink().input<Scalar>("value", "in").param("sleep_ms", 0, "work per frame");
  k.factory<Probe>();
  h.engine().add_stage(t);
  h.engine().add_stage(k);
}

bool on_control_thread(const std::string& stage) {
  std::lock_guard lk(seen_mu);
  return seen.count(stage) && seen[stage].name.rfind("ctl:", 0) == 0;
}

TEST(ControlPath, TheMarkedStageAndEveryStageItWaitsForRunOnThreadsOfTheirOwn) {
  GraphHarness h;
  add_probes(h);
  seen.clear();
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 20}}
  slow_sensor: {type: test.counter, params: {count: 20}}
  a: {type: t.probe}
  b: {type: t.probe}
  drive: {type: t.probe_sink, control_path: true}
  side: {type: t.probe}
  view: {type: t.probe_sink}
connections:
  - c.value -> a.value
  - a.value -> b.value
  - b.value -> drive.value
  - slow_sensor.value -> side.value
  - side.value -> b.side
  - a.value -> view.value
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_TRUE(on_control_thread("a"));
  EXPECT_TRUE(on_control_thread("b"));
  EXPECT_TRUE(on_control_thread("drive"));
  EXPECT_FALSE(on_control_thread("side")) << "feeds only a sampled input from another source, which the control path does not wait for";
  EXPECT_FALSE(on_control_thread("view")) << "downstream of the control path, not on it";
  // Ahead of other processes when allowed (root, CAP_SYS_NICE); without the privilege see the test below.
  if (geteuid() == 0) {
    std::lock_guard lk(seen_mu);
    EXPECT_EQ(seen["drive"].nice, -10);
    EXPECT_EQ(seen["view"].nice, 0);
  }
}

TEST(ControlPath, RunsAheadOfBackgroundStagesHoldingEveryWorker) {
  GraphHarness h;
  add_probes(h);
  // Three background sinks (more than the TBB workers of a 2-core machine) that take 300 ms a frame, each behind
  // a bounded `latest` queue, beside a control sink that takes nothing: frames every 20 ms.
  std::vector<Scalar> frames(40);
  h.source<Scalar>("t.camera", frames, 0.020);
  auto r = h.run_string(R"(
stages:
  camera: {type: t.camera, pace: recorded}
  drive: {type: t.probe_sink, control_path: true}
  recorder: {type: t.probe_sink, params: {sleep_ms: 300}}
  report: {type: t.probe_sink, params: {sleep_ms: 300}}
  display: {type: t.probe_sink, params: {sleep_ms: 300}}
connections:
  - camera.out -> drive.value
  - {from: camera.out, to: recorder.value, queue: latest, capacity: 2}
  - {from: camera.out, to: report.value, queue: latest, capacity: 2}
  - {from: camera.out, to: display.value, queue: latest, capacity: 2}
)");
  ASSERT_TRUE(r.ok()) << r.error;
  for (auto& l : r.latencies)
    if (l.sink == "drive") {
      EXPECT_EQ(l.count, 40u) << "the control sink gets every frame";
      // Before the control path had threads of its own, it waited for a worker: p99 ~300 ms.
      EXPECT_LT(l.p99_ms, 50.0 * dichflow::testing::time_scale()) << r.stats_table();
    }
  for (auto& c : r.connections) {
    if (c.to == "recorder.value") {
      EXPECT_GT(c.dropped, 0u) << "the slow side branch drops its oldest frames\n" << r.stats_table();
    }
  }
}

// A control-path stage that runs a TBB parallel_for inside process() and notes the nice value of every thread
// that ran a piece of it.
class ParallelProbe : public dichflow::Stage {
 public:
  static inline std::mutex mu;
  static inline std::map<pid_t, int> nice_by_thread;
  void process(ProcessContext&) override {
    tbb::parallel_for(0, 64, [](int) {
      const ThreadSeen t = this_thread();
      {
        std::lock_guard lk(mu);
        nice_by_thread[static_cast<pid_t>(syscall(SYS_gettid))] = t.nice;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }, tbb::simple_partitioner());
  }
};

TEST(ControlPath, TbbWorkersHelpingAControlStageWorkAtItsPriority) {
  if (geteuid() != 0) GTEST_SKIP() << "needs the privilege to raise threads to nice -10 (root)";
  GraphHarness h;
  StageSpec k("t.parallel_probe", "a parallel_for per frame");
  k.sink().input<Scalar>("value", "in").factory<ParallelProbe>();
  h.engine().add_stage(k);
  add_probes(h);
  // TBB's workers started now, from this thread at the normal priority (a new thread inherits its creator's),
  // as in a process that used TBB before the run.
  const int workers = static_cast<int>(std::thread::hardware_concurrency());
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, workers + 1);
  tbb::task_arena all_workers(workers + 1);
  all_workers.execute([] {
    tbb::parallel_for(0, 64, [](int) { std::this_thread::sleep_for(std::chrono::milliseconds(2)); }, tbb::simple_partitioner());
  });
  ParallelProbe::nice_by_thread.clear();
  seen.clear();
  auto r = h.run_string("stages:\n  c: {type: test.counter, params: {count: 10}}\n  drive: {type: t.parallel_probe, control_path: true}\n"
                        "  view: {type: t.probe_sink}\nconnections: [c.value -> drive.value, c.value -> view.value]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  std::lock_guard lk(ParallelProbe::mu);
  if (ParallelProbe::nice_by_thread.size() < 2) GTEST_SKIP() << "no TBB worker joined the parallel_for (a busy machine)";
  for (auto& [tid, nice] : ParallelProbe::nice_by_thread) EXPECT_EQ(nice, -10) << "thread " << tid;
  std::lock_guard lk2(seen_mu);
  EXPECT_EQ(seen["view"].nice, 0) << "a worker back in the background arena has the normal priority again";
}

// Drops CAP_SYS_NICE from the calling thread's effective capabilities (Linux keeps them per thread, and a thread
// it starts inherits them), as for a user without the privilege.
bool drop_sys_nice_here() {
  __user_cap_header_struct hdr{_LINUX_CAPABILITY_VERSION_3, 0};
  __user_cap_data_struct data[2] = {};
  if (syscall(SYS_capget, &hdr, data) != 0) return false;
  data[CAP_SYS_NICE / 32].effective &= ~(1u << (CAP_SYS_NICE % 32));
  return syscall(SYS_capset, &hdr, data) == 0;
}

TEST(ControlPath, WithoutThePrivilegeItWarnsAndRunsAtTheNormalPriority) {
  rlimit nice_limit{};
  getrlimit(RLIMIT_NICE, &nice_limit);
  if (nice_limit.rlim_cur >= 30) GTEST_SKIP() << "RLIMIT_NICE allows nice -10 without privileges here";
  GraphHarness h;
  add_probes(h);
  seen.clear();
  dichflow::RunResult r;
  std::string err;
  std::thread unprivileged([&] {
    ASSERT_TRUE(drop_sys_nice_here());
    ::testing::internal::CaptureStderr();
    r = h.run_string("stages:\n  c: {type: test.counter, params: {count: 5}}\n  drive: {type: t.probe_sink, control_path: true}\n"
                     "connections: [c.value -> drive.value]\n");
    err = ::testing::internal::GetCapturedStderr();
  });
  unprivileged.join();
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_TRUE(on_control_thread("drive"));
  {
    std::lock_guard lk(seen_mu);
    EXPECT_EQ(seen["drive"].nice, 0);
  }
  EXPECT_NE(err.find("control path: cannot raise its threads to nice -10"), std::string::npos) << err;
  EXPECT_EQ(err.find("control path:", err.find("control path:") + 1), std::string::npos) << "warned once per run\n" << err;
}

TEST(ControlPath, NiceZeroLeavesTheThreadsAsTheyAre) {
  GraphHarness h;
  add_probes(h);
  seen.clear();
  auto r = h.run_string("settings: {control_nice: 0}\nstages:\n  c: {type: test.counter, params: {count: 5}}\n"
                        "  drive: {type: t.probe_sink, control_path: true}\nconnections: [c.value -> drive.value]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  std::lock_guard lk(seen_mu);
  EXPECT_EQ(seen["drive"].nice, 0);
  EXPECT_EQ(seen["drive"].name.rfind("ctl:", 0), 0u) << seen["drive"].name;
}

TEST(ControlPath, AStuckControlStageIsReportedAfterTheDrainTimeoutAndItsThreadLeftToReturn) {
  GraphHarness h;
  add_probes(h);
  seen.clear();
  auto g = h.engine().load_string(R"(
stages:
  c: {type: test.counter, params: {count: 0, period: 0.01}}
  stuck: {type: t.probe, params: {sleep_ms: 2000}}
  drive: {type: t.probe_sink, control_path: true}
connections: [c.value -> stuck.value, stuck.value -> drive.value]
)");
  dichflow::RunOptions o;
  o.drain_timeout = std::chrono::milliseconds(300);
  dichflow::RunResult r;
  std::thread t([&] { r = g.run(o); });
  while (!on_control_thread("stuck")) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  g.stop();
  t.join();  // returns, although the stage's lane is still inside process()
  EXPECT_TRUE(r.drain_timed_out);
  EXPECT_NE(r.error.find("stages still busy: stuck"), std::string::npos) << r.error;
  std::this_thread::sleep_for(std::chrono::milliseconds(2200));  // let the abandoned stage return
}

std::string load_error(const std::string& yaml) {
  GraphHarness h;
  add_probes(h);
  try {
    h.engine().load_string(yaml);
  } catch (const dichflow::GraphError& e) {
    return e.what();
  }
  return "";
}

TEST(ControlPath, BadValuesAreErrorsThatSayWhatWouldBeRight) {
  std::string m = load_error("stages:\n  c: {type: test.counter}\n  k: {type: t.probe_sink, control_path: yes please}\nconnections: [c.value -> k.value]\n");
  EXPECT_NE(m.find("<string>:3:"), std::string::npos) << m;
  EXPECT_NE(m.find("control_path: 'yes please' is not true or false"), std::string::npos) << m;
  m = load_error("settings: {control_nice: 5}\nstages:\n  c: {type: test.counter}\n  k: {type: t.probe_sink}\nconnections: [c.value -> k.value]\n");
  EXPECT_NE(m.find("settings.control_nice: '5' is not valid"), std::string::npos) << m;
  EXPECT_NE(m.find("from -20"), std::string::npos) << m;
}

TEST(ControlPath, ExpandKeepsTheMark) {
  GraphHarness h;
  add_probes(h);
  auto g = h.engine().load_string("settings: {control_nice: -5}\nstages:\n  c: {type: test.counter}\n"
                                  "  k: {type: t.probe_sink, control_path: true}\nconnections: [c.value -> k.value]\n");
  const std::string y = g.expanded_yaml();
  EXPECT_NE(y.find("control_path: true"), std::string::npos) << y;
  EXPECT_NE(y.find("control_nice: -5"), std::string::npos) << y;
}

}  // namespace
