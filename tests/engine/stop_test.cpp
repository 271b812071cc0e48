// How a run ends: Stage::halt() at once when a stop is asked (even with a stage stuck in process()), auxiliary
// sources (StageSpec::auxiliary, `keep_alive:`), and the drain timeout applying only after an asked stop.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/testing.hpp"

using dichflow::ProcessContext;
using dichflow::RunResult;
using dichflow::StageSpec;
using dichflow::msgs::Scalar;
using dichflow::testing::GraphHarness;
using Clock = std::chrono::steady_clock;

namespace {

// What the probe sink saw, shared by every instance (the engine creates the stage itself).
struct Probe {
  static inline std::atomic<int> halts{0}, stops{0}, processed{0}, processed_after_halt{0};
  static inline std::atomic<Clock::rep> halt_at{0}, stop_at{0};
  static void reset() {
    halts = stops = processed = processed_after_halt = 0;
    halt_at = stop_at = 0;
  }
};

// A sink like a motor driver: halt() must come at once and only for an asked stop.
class ProbeSink : public dichflow::Stage {
 public:
  void process(ProcessContext& ctx) override {
    (void)ctx.in<Scalar>("in");
    ++Probe::processed;
    if (halted_) ++Probe::processed_after_halt;
  }
  void halt() override {
    halted_ = true;
    Probe::halt_at = Clock::now().time_since_epoch().count();
    ++Probe::halts;
  }
  void stop() override {
    Probe::stop_at = Clock::now().time_since_epoch().count();
    ++Probe::stops;
  }

 private:
  std::atomic<bool> halted_{false};
};

// Never ends by itself (like odometry polling a robot); declared auxiliary in its spec.
class EndlessSource : public dichflow::Stage {
 public:
  bool produce(ProcessContext& ctx) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (ctx.stop_requested()) return false;
    ctx.out("value", Scalar{0});
    return true;
  }
};

void add_test_stages(GraphHarness& h) {
  Probe::reset();
  StageSpec probe("t.probe", "records halt() and stop()");
  probe.sink().input<Scalar>("in", "anything").factory<ProbeSink>();
  h.engine().add_stage(probe);
  StageSpec aux("t.endless_aux", "endless, auxiliary");
  aux.source().auxiliary().output<Scalar>("value", "zeros").factory<EndlessSource>();
  h.engine().add_stage(aux);
}

double ms_between(Clock::rep a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(Clock::time_point(Clock::duration(a)) - b).count();
}

TEST(Stop, NormalEndDrainsASlowLastStageWithoutTheTimeout) {
  // 10 frames, 60 ms each in the last stage, a 100 ms drain timeout: the source ends by itself, so every frame
  // is processed and the run succeeds; halt() is not called for a normal end.
  GraphHarness h;
  add_test_stages(h);
  dichflow::RunOptions o;
  o.drain_timeout = std::chrono::milliseconds(100);
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 10}}
  w: {type: test.work, params: {sleep: 60}}
  k: {type: t.probe}
connections: [c.value -> w.value, w.value -> k.in]
)", {}, o);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_FALSE(r.drain_timed_out);
  EXPECT_EQ(Probe::processed.load(), 10);
  EXPECT_EQ(Probe::halts.load(), 0);
  EXPECT_EQ(Probe::stops.load(), 1);
}

TEST(Stop, HaltRunsAtOnceWhileAStageIsStuckAndTheDrainStaysBounded) {
  GraphHarness h;
  add_test_stages(h);
  auto g = h.engine().load_string(R"(
stages:
  c: {type: test.counter, params: {count: 0, period: 0.01}}
  w: {type: test.work, params: {sleep: 3000}}
  k: {type: t.probe}
  p: {type: test.print}
connections: [c.value -> w.value, w.value -> p.in, c.value -> k.in]
)");
  dichflow::RunOptions o;
  o.drain_timeout = std::chrono::milliseconds(400);
  RunResult r;
  std::thread t([&] { r = g.run(o); });
  while (Probe::processed < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));  // w is stuck now
  const auto asked = Clock::now();
  g.stop();
  t.join();
  const double took = std::chrono::duration<double, std::milli>(Clock::now() - asked).count();
  ASSERT_EQ(Probe::halts.load(), 1);
  EXPECT_LT(ms_between(Probe::halt_at, asked), 50 * dichflow::testing::time_scale()) << "halt() must come at once, not after the drain";
  EXPECT_GT(ms_between(Probe::stop_at, asked), 350) << "stop() comes after the (timed-out) drain";
  EXPECT_TRUE(r.drain_timed_out);
  EXPECT_TRUE(r.drain_failure_only);
  EXPECT_NE(r.error.find("stages still busy: w"), std::string::npos) << r.error;
  EXPECT_LT(took, 1500 * dichflow::testing::time_scale());
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // let the abandoned stage return
}

TEST(Stop, StageStopRequestAndFailureHaltToo) {
  GraphHarness h;
  add_test_stages(h);
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 1000, period: 0.002}}
  s: {type: test.stop_at, params: {at: 3}}
  k: {type: t.probe}
connections: [c.value -> s.value, s.value -> k.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(Probe::halts.load(), 1);
  EXPECT_FALSE(r.drain_failure_only);

  GraphHarness h2;
  add_test_stages(h2);
  r = h2.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 1000, period: 0.002}}
  f: {type: test.fail, params: {at: 3}}
  k: {type: t.probe}
connections: [c.value -> f.value, c.value -> k.in]
)");
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_FALSE(r.drain_failure_only);
  EXPECT_EQ(Probe::halts.load(), 1);
}

TEST(Stop, AStopAskedDuringAnUnboundedDrainHaltsAndBoundsIt) {
  // The source ends by itself after 2 frames, the last stage takes 5 s per frame: a stop asked during that
  // drain halts the stages at once and the drain timeout counts from then.
  GraphHarness h;
  add_test_stages(h);
  auto g = h.engine().load_string(R"(
stages:
  c: {type: test.counter, params: {count: 2}}
  w: {type: test.work, params: {sleep: 5000}}
  p: {type: test.print}
  k: {type: t.probe}
connections: [c.value -> w.value, w.value -> p.in, c.value -> k.in]
)");
  dichflow::RunOptions o;
  o.drain_timeout = std::chrono::milliseconds(300);
  RunResult r;
  std::thread t([&] { r = g.run(o); });
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // well past the 300 ms: the drain is unbounded
  EXPECT_EQ(Probe::halts.load(), 0);
  const auto asked = Clock::now();
  g.stop();
  t.join();
  EXPECT_EQ(Probe::halts.load(), 1);
  EXPECT_LT(ms_between(Probe::halt_at, asked), 50 * dichflow::testing::time_scale());
  const double took = std::chrono::duration<double, std::milli>(Clock::now() - asked).count();
  EXPECT_LT(took, 1000 * dichflow::testing::time_scale());
  EXPECT_TRUE(r.drain_timed_out);
  std::this_thread::sleep_for(std::chrono::milliseconds(5000));
}

TEST(Stop, AuxiliarySourcesEndWhenTheMainOnesHaveEnded) {
  // By the spec's default (t.endless_aux is auxiliary), and by `keep_alive: false` on a source that is not.
  for (const char* aux : {"{type: t.endless_aux}", "{type: test.blocking_source, params: {count: 0}, keep_alive: false}"}) {
    GraphHarness h;
    add_test_stages(h);
    const auto t0 = Clock::now();
    auto r = h.run_string(std::string(R"(
stages:
  c: {type: test.counter, params: {count: 5}}
  a: )") + aux + R"(
  k: {type: t.probe}
  p: {type: test.print}
connections: [c.value -> k.in, a.value -> p.in]
)");
    ASSERT_TRUE(r.ok()) << r.error;
    EXPECT_EQ(r.status, RunResult::Status::Completed) << aux;
    EXPECT_EQ(Probe::processed.load(), 5);
    EXPECT_EQ(Probe::halts.load(), 0) << "a normal end, not a stop";
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0 * dichflow::testing::time_scale());
  }
}

TEST(Stop, KeepAliveTrueAndAnAllAuxiliaryGraphKeepRunning) {
  for (const char* yaml : {R"(
stages:
  c: {type: test.counter, params: {count: 5}}
  a: {type: t.endless_aux, keep_alive: true}
  k: {type: t.probe}
  p: {type: test.print}
connections: [c.value -> k.in, a.value -> p.in]
)", R"(
stages:
  a: {type: t.endless_aux}
  k: {type: t.probe}
connections: [a.value -> k.in]
)"}) {
    GraphHarness h;
    add_test_stages(h);
    auto g = h.engine().load_string(yaml);
    RunResult r;
    std::atomic<bool> done{false};
    std::thread t([&] { r = g.run(); done = true; });
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    EXPECT_FALSE(done.load()) << "the run must not end while a keep-alive source runs\n" << yaml;
    g.stop();
    t.join();
    EXPECT_EQ(r.status, RunResult::Status::Stopped) << r.error;
  }
}

// A stage whose own thread notices a dead device while no frame is coming.
class AsyncFailer : public dichflow::Stage {
 public:
  void attach(dichflow::RunControl& run) override { run_ = &run; }
  void start() override {
    t_ = std::thread([this] {
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
      run_->fail("the device stopped answering");
    });
  }
  void process(ProcessContext&) override {}
  void stop() override {
    if (t_.joinable()) t_.join();  // RunControl is valid until stop() returns: no use after it
  }

 private:
  dichflow::RunControl* run_ = nullptr;
  std::thread t_;
};

TEST(Stop, RunControlFailsTheRunFromAStagesOwnThread) {
  GraphHarness h;
  add_test_stages(h);
  StageSpec f("t.async_fail", "fails the run from its own thread after 150 ms");
  f.sink().input<Scalar>("in", "anything").factory<AsyncFailer>();
  h.engine().add_stage(f);
  const auto t0 = Clock::now();
  auto r = h.run_string(R"(
stages:
  c: {type: test.blocking_source, params: {count: 1}}
  k: {type: t.probe}
  f: {type: t.async_fail}
connections: [c.value -> k.in, c.value -> f.in]
)");
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_EQ(r.error, "stage 'f' (t.async_fail) failed: the device stopped answering");
  EXPECT_EQ(r.error_stage, "f");
  EXPECT_EQ(Probe::halts.load(), 1) << "a failure halts the stages";
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0 * dichflow::testing::time_scale());
}

TEST(Stop, KeepAliveIsForSourcesAndBoolean) {
  GraphHarness h;
  add_test_stages(h);
  auto error_of = [&](const std::string& yaml) {
    try {
      h.engine().load_string(yaml);
    } catch (const dichflow::GraphError& e) {
      return e.diagnostics().str();
    }
    return std::string("(loaded without error)");
  };
  std::string m = error_of("stages:\n  c: {type: test.counter, keep_alive: maybe}\n  k: {type: t.probe}\nconnections: [c.value -> k.in]\n");
  EXPECT_NE(m.find("keep_alive: 'maybe' is not true or false"), std::string::npos) << m;
  m = error_of("stages:\n  c: {type: test.counter}\n  k: {type: t.probe, keep_alive: false}\nconnections: [c.value -> k.in]\n");
  EXPECT_NE(m.find("keep_alive: applies to sources; 'k' is a"), std::string::npos) << m;
}

}  // namespace
