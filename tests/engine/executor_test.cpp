// Executor semantics on real oneTBB graphs: ordering, joins with missing results, queue policies, bounded
// memory, errors, stopping, lifecycle.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/testing.hpp"

using dichflow::ProcessContext;
using dichflow::RunResult;
using dichflow::StageSpec;
using dichflow::msgs::Scalar;
using dichflow::testing::GraphHarness;

namespace {

std::vector<double> values(const std::vector<Scalar>& v) {
  std::vector<double> out;
  for (auto& s : v) out.push_back(s.value);
  return out;
}

TEST(Executor, SerialPipelineKeepsOrder) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 200}}
  w: {type: test.work, params: {factor: 2}}
  out: {type: t.collect}
connections: [c.value -> w.value, w.value -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto v = values(h.collected<Scalar>("out"));
  ASSERT_EQ(v.size(), 200u);
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], 2.0 * i);
  EXPECT_EQ(r.frames, 200u);
}

TEST(Executor, ConcurrentStageStillDeliversInFrameOrder) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  // Variable work per frame so that parallel frames finish out of order inside the stage.
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 300}}
  w: {type: test.work_parallel, params: {busy: 200}}
  out: {type: t.collect}
connections: [c.value -> w.value, w.value -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto frames = h.collected_frames("out");
  ASSERT_EQ(frames.size(), 300u);
  for (std::size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i], i);
}

TEST(Executor, JoinWithMissingResultsNeverStalls) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  // skip produces nothing for odd frames; add (b required) must then skip those frames, add_optional must
  // still run with a alone. Neither may wait for ever.
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 50}}
  skip: {type: test.skip, params: {every: 2, phase: 1}}
  req: {type: test.add}
  opt: {type: test.add_optional}
  out_req: {type: t.collect}
  out_opt: {type: t.collect}
connections:
  - c.value -> skip.value
  - c.value -> req.a
  - skip.value -> req.b
  - c.value -> opt.a
  - skip.value -> opt.b
  - req.sum -> out_req.in
  - opt.sum -> out_opt.in
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto req = h.collected_frames("out_req");
  ASSERT_EQ(req.size(), 25u);
  for (auto f : req) EXPECT_EQ(f % 2, 0u);
  auto opt = values(h.collected<Scalar>("out_opt"));
  ASSERT_EQ(opt.size(), 50u);
  for (std::size_t i = 0; i < opt.size(); ++i) EXPECT_EQ(opt[i], i % 2 ? double(i) : 2.0 * i);
  for (auto& s : r.stages) {
    if (s.stage == "req") {
      EXPECT_EQ(s.skipped, 25u);
    }
  }
}

TEST(Executor, LatestQueueDropsAndCounts) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  // A fast source into a slow stage through a `latest` queue of capacity 1: most frames are dropped, the
  // source is never held back, the count of drops is reported, and the frames that pass stay in order.
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 400, period: 0.0005}}
  slow: {type: test.work, params: {sleep: 5}}
  out: {type: t.collect}
connections:
  - {from: c.value, to: slow.value, queue: latest, capacity: 1}
  - slow.value -> out.in
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto frames = h.collected_frames("out");
  ASSERT_GT(frames.size(), 5u);
  ASSERT_LT(frames.size(), 300u);
  for (std::size_t i = 1; i < frames.size(); ++i) EXPECT_LT(frames[i - 1], frames[i]);
  std::uint64_t dropped = 0;
  for (auto& c : r.connections)
    if (c.to == "slow.value") dropped = c.dropped;
  EXPECT_EQ(dropped + frames.size(), 400u);
  EXPECT_EQ(r.frames, 400u);
}

// Messages whose 64 KiB payload counts how many payloads are alive, to check that memory stays bounded.
struct Payload {
  static std::atomic<int> live, peak;
  std::vector<char> bytes = std::vector<char>(1 << 16);
  Payload() {
    int l = ++live;
    int p = peak.load();
    while (l > p && !peak.compare_exchange_weak(p, l)) {}
  }
  ~Payload() { --live; }
};
std::atomic<int> Payload::live{0}, Payload::peak{0};
struct Tracked {
  std::shared_ptr<Payload> payload = std::make_shared<Payload>();
};
}  // namespace
template <>
struct dichflow::MessageTraits<Tracked> {
  static constexpr std::string_view name = "test.Tracked";
};
namespace {

class TrackedSource : public dichflow::Stage {
 public:
  bool produce(ProcessContext& ctx) override {
    if (n_++ >= 500) return false;
    ctx.out("out", Tracked{});
    return true;
  }
  int n_ = 0;
};
class SlowSink : public dichflow::Stage {
 public:
  void process(ProcessContext& ctx) override {
    (void)ctx.in<Tracked>("in");
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
};

TEST(Executor, MemoryStaysBoundedUnderASlowStage) {
  GraphHarness h;
  StageSpec src("t.tracked_source", "500 tracked messages, as fast as possible");
  src.source().output<Tracked>("out", "tracked").factory<TrackedSource>();
  StageSpec sink("t.slow_sink", "slow consumer");
  sink.sink().input<Tracked>("in", "tracked").factory<SlowSink>();
  h.engine().add_stage(src);
  h.engine().add_stage(sink);
  Payload::peak = 0;
  auto r = h.run_string(R"(
settings: {max_frames_in_flight: 4}
stages:
  s: {type: t.tracked_source}
  k: {type: t.slow_sink}
connections: [s.out -> k.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.frames, 500u);
  // The source waits for a free slot before producing, so at most 4 frames' payloads exist at once.
  EXPECT_LE(Payload::peak.load(), 4) << "payloads alive at once";
  EXPECT_GE(Payload::peak.load(), 2) << "the slow sink should have let frames queue up";
  EXPECT_EQ(Payload::live.load(), 0);
}

TEST(Executor, ExceptionCancelsGraphWithRootCause) {
  GraphHarness h;
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 100000}}
  f: {type: test.fail, params: {at: 7}}
  w: {type: test.work}
  p: {type: test.expect_count, params: {count: 100000}}
connections: [c.value -> f.value, f.value -> w.value, w.value -> p.in]
)");
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_EQ(r.error_stage, "f");
  EXPECT_EQ(r.error, "stage 'f' (test.fail) failed at frame 7: deliberate failure at frame 7") << r.error;
  EXPECT_LT(r.frames, 100000u);
}

TEST(Executor, ConfigureAndStartFailuresAreReportedAndStartedStagesStopped) {
  GraphHarness h;
  auto cfg = h.run_string(R"(
stages:
  c: {type: test.counter}
  f: {type: test.fail, params: {phase: configure}}
  p: {type: test.print}
connections: [c.value -> f.value, f.value -> p.in]
)");
  EXPECT_EQ(cfg.status, RunResult::Status::Failed);
  EXPECT_NE(cfg.error.find("stage 'f' (test.fail) rejected its configuration: configured to fail in configure()"), std::string::npos) << cfg.error;
  auto st = h.run_string(R"(
stages:
  c: {type: test.counter}
  f: {type: test.fail, params: {phase: start}}
  p: {type: test.expect_count, params: {count: 99}}
connections: [c.value -> f.value, f.value -> p.in]
)");
  EXPECT_EQ(st.status, RunResult::Status::Failed);
  EXPECT_NE(st.error.find("failed to start: configured to fail in start()"), std::string::npos) << st.error;
}

TEST(Executor, StopIsAlwaysCalledEvenAfterAFailure) {
  // expect_count throws from stop() when its count is wrong: that it reports proves stop() ran after the
  // failure upstream.
  GraphHarness h;
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 20}}
  f: {type: test.fail, params: {at: 2}}
  p: {type: test.expect_count, params: {count: 20}}
connections: [c.value -> f.value, f.value -> p.in]
)");
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_EQ(r.error_stage, "f") << "the root cause, not the consequence, is reported";
}

TEST(Executor, StopFromAnotherThreadStopsABlockingSourcePromptly) {
  dichflow::Engine e;
  auto g = e.load_string(R"(
stages:
  s: {type: test.blocking_source, params: {count: 3}}
  p: {type: test.expect_count, params: {count: 3}}
connections: [s.value -> p.in]
)");
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    g.stop();
  });
  auto t0 = std::chrono::steady_clock::now();
  auto r = g.run();
  auto dt = std::chrono::steady_clock::now() - t0;
  stopper.join();
  EXPECT_EQ(r.status, RunResult::Status::Stopped) << r.error;
  EXPECT_LT(dt, dichflow::testing::scaled(std::chrono::seconds(2)));
}

TEST(Executor, StageRequestsStopAndInFlightFramesDrain) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 0, period: 0.001}}
  s: {type: test.stop_at, params: {at: 20}}
  out: {type: t.collect}
connections: [c.value -> s.value, s.value -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto frames = h.collected_frames("out");
  ASSERT_GE(frames.size(), 21u);
  EXPECT_EQ(frames[20], 20u);
}

TEST(Executor, StuckStageHitsDrainTimeoutAndRunReturns) {
  GraphHarness h;
  auto t0 = std::chrono::steady_clock::now();
  dichflow::RunOptions o;
  o.drain_timeout = std::chrono::milliseconds(300);
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 0, period: 0.01}}
  w: {type: test.work, params: {sleep: 3000}}
  s: {type: test.stop_at, params: {at: 0}}
  p: {type: test.print}
connections: [c.value -> s.value, s.value -> w.value, w.value -> p.in]
)", {}, o);
  auto dt = std::chrono::steady_clock::now() - t0;
  EXPECT_TRUE(r.drain_timed_out);
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_NE(r.error.find("did not drain within 300 ms"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("w"), std::string::npos) << r.error;
  EXPECT_LT(dt, dichflow::testing::scaled(std::chrono::milliseconds(2000)));
  // Let the stuck stage finish before the process ends (it was abandoned, not destroyed).
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
}

TEST(Executor, SampledInputTakesLatestValueFromAnotherSource) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  auto r = h.run_string(R"(
stages:
  main: {type: test.counter, params: {count: 30, period: 0.002}}
  side: {type: test.counter, params: {count: 1, start: 1000}}
  s: {type: test.sample}
  out: {type: t.collect}
connections: [main.value -> s.value, side.value -> s.side, s.value -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto v = values(h.collected<Scalar>("out"));
  ASSERT_EQ(v.size(), 30u);
  EXPECT_EQ(v.back(), 29 + 1000) << "the side value arrived long before the last frame";
}

TEST(Executor, SampledInputFromTheSameSourceIsJoinedByFrame) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  // side = 2 * value of the SAME frame, computed by a slower stage: a deterministic join, not "the latest".
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 60}}
  dbl: {type: test.work, params: {factor: 2, sleep: 1}}
  s: {type: test.sample}
  out: {type: t.collect}
connections: [c.value -> dbl.value, dbl.value -> s.side, c.value -> s.value, s.value -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto v = values(h.collected<Scalar>("out"));
  ASSERT_EQ(v.size(), 60u);
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], 3.0 * i) << "frame " << i;
}

TEST(Executor, BackEdgeCarriesThePreviousFramesValue) {
  GraphHarness h;
  h.sink<Scalar>("t.collect");
  // sum(j) = j + w(j-1), w = sum: a running sum through a declared back edge, with frames in flight = 1.
  auto r = h.run_string(R"(
settings: {max_frames_in_flight: 1}
stages:
  c: {type: test.counter, params: {count: 6}}
  s: {type: test.add_optional}
  w: {type: test.work}
  out: {type: t.collect}
connections:
  - c.value -> s.a
  - s.sum -> w.value
  - {from: w.value, to: s.b, back_edge: true}
  - w.value -> out.in
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(values(h.collected<Scalar>("out")), (std::vector<double>{0, 1, 3, 6, 10, 15}));
}

TEST(Executor, RecordedPacingFollowsStamps) {
  GraphHarness h;
  h.source<Scalar>("t.src", std::vector<Scalar>(11, Scalar{1}), 0.02);  // 11 frames 20 ms apart: 200 ms
  h.sink<Scalar>("t.collect");
  auto t0 = std::chrono::steady_clock::now();
  auto r = h.run_string("stages:\n  s: {type: t.src, pace: recorded}\n  out: {type: t.collect}\nconnections: [s.out -> out.in]\n");
  auto dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.ok());
  EXPECT_GE(dt, 0.19);
  EXPECT_LT(dt, 1.0 * dichflow::testing::time_scale());
  auto t1 = std::chrono::steady_clock::now();
  r = h.run_string("stages:\n  s: {type: t.src, pace: max}\n  out: {type: t.collect}\nconnections: [s.out -> out.in]\n");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 0.15 * dichflow::testing::time_scale());
}

TEST(Executor, MessageTypeIsCheckedWhenRead) {
  GraphHarness h;
  struct WrongReader : dichflow::Stage {
    void process(ProcessContext& ctx) override { (void)ctx.in<dichflow::msgs::VelocityCommand>("in"); }
  };
  StageSpec s("t.wrong_reader", "declares Scalar but reads VelocityCommand (a plugin bug)");
  s.sink().input<Scalar>("in", "x").factory<WrongReader>();
  h.engine().add_stage(s);
  auto r = h.run_string("stages:\n  c: {type: test.counter}\n  w: {type: t.wrong_reader}\nconnections: [c.value -> w.in]\n");
  EXPECT_EQ(r.status, RunResult::Status::Failed);
  EXPECT_NE(r.error.find("message holds dichflow.Scalar, read as dichflow.VelocityCommand"), std::string::npos) << r.error;
}

TEST(Executor, StatsStayExactInCountBeyondTheSampleReservoir) {
  GraphHarness h;
  // More frames than the 100 000 timing samples kept per stage: counts stay exact, memory stays bounded.
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 120000}}
  w: {type: test.work}
  p: {type: test.expect_count, params: {count: 120000}}
connections: [c.value -> w.value, w.value -> p.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  for (auto& s : r.stages)
    if (s.stage == "w") {
      EXPECT_EQ(s.calls, 120000u);
      EXPECT_GE(s.max_ms, s.p99_ms);
      EXPECT_GE(s.p99_ms, 0.0);
    }
  ASSERT_EQ(r.latencies.size(), 1u);
  EXPECT_EQ(r.latencies[0].count, 120000u);
}

TEST(Executor, StatsCountCallsAndLatency) {
  GraphHarness h;
  auto r = h.run_string(R"(
stages:
  c: {type: test.counter, params: {count: 40}}
  w: {type: test.work, params: {busy: 500}}
  p: {type: test.expect_count, params: {count: 40}}
connections: [c.value -> w.value, w.value -> p.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  bool found = false;
  for (auto& s : r.stages)
    if (s.stage == "w") {
      found = true;
      EXPECT_EQ(s.calls, 40u);
      EXPECT_GE(s.mean_ms, 0.45);
      EXPECT_GE(s.p99_ms, s.mean_ms * 0.9);
    }
  EXPECT_TRUE(found);
  ASSERT_EQ(r.latencies.size(), 1u);
  EXPECT_EQ(r.latencies[0].count, 40u);
  EXPECT_GE(r.latencies[0].p50_ms, 0.45);
  EXPECT_NE(r.stats_table().find("end-to-end latency"), std::string::npos);
}

}  // namespace

// Wall-clock bounds in tests scale with DICHFLOW_TEST_TIME_SCALE (the sanitizer pass sets 4); nonsense is 1.
TEST(Harness, TimeScaleComesFromTheEnvironment) {
  const char* saved = std::getenv("DICHFLOW_TEST_TIME_SCALE");
  const std::string keep = saved ? saved : "";
  ::setenv("DICHFLOW_TEST_TIME_SCALE", "4", 1);
  EXPECT_EQ(dichflow::testing::time_scale(), 4.0);
  EXPECT_EQ(dichflow::testing::scaled(std::chrono::milliseconds(50)), std::chrono::milliseconds(200));
  for (const char* bad : {"", "fast", "0.5", "-3", "2x"}) {
    ::setenv("DICHFLOW_TEST_TIME_SCALE", bad, 1);
    EXPECT_EQ(dichflow::testing::time_scale(), 1.0) << "'" << bad << "'";
  }
  if (saved) ::setenv("DICHFLOW_TEST_TIME_SCALE", keep.c_str(), 1);
  else ::unsetenv("DICHFLOW_TEST_TIME_SCALE");
}
