// Log levels per plugin, stage type and stage name (issue 14: one level for everything), the context the engine
// gives a stage's messages, and Graph::live_stats() during a run.
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "dichflow/log.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/testing.hpp"

using dichflow::LogLevel;
using dichflow::ProcessContext;
using dichflow::StageSpec;
using dichflow::msgs::Scalar;
using dichflow::testing::GraphHarness;

namespace {

// Logs at debug from produce(): "src debug frame N".
class ChattySource : public dichflow::Stage {
 public:
  bool produce(ProcessContext& ctx) override {
    if (n_ >= 2) return false;
    dichflow::log_debug("src debug frame " + std::to_string(n_));
    ctx.out("out", Scalar{static_cast<double>(n_++)});
    return true;
  }
  int n_ = 0;
};

// Logs at debug from process(), and from two threads of its own started in start(): one that sets the stage's
// context (LogScope), one that does not.
class ChattySink : public dichflow::Stage {
 public:
  void start() override {
    const dichflow::LogContext* context = dichflow::current_log_context();
    if (!context || context->type != "chatty.sink") throw std::logic_error("start() runs without the stage's log context");
    std::thread([context] {
      dichflow::LogScope scope(context);
      dichflow::log_debug("sink debug from its own thread, scoped");
    }).join();
    std::thread([] { dichflow::log_debug("sink debug from its own thread, unscoped"); }).join();
  }
  void process(ProcessContext& ctx) override {
    (void)ctx.in<Scalar>("in");
    dichflow::log_debug("sink debug in process");
  }
};

class LogLevels : public ::testing::Test {
 protected:
  void SetUp() override {
    StageSpec src("chatty.source", "logs at debug");
    src.source().output<Scalar>("out", "values").factory<ChattySource>();
    StageSpec sink("chatty.sink", "logs at debug");
    sink.sink().input<Scalar>("in", "values").factory<ChattySink>();
    h.engine().add_stage(src);
    h.engine().add_stage(sink);
  }
  void TearDown() override { dichflow::set_log_level(LogLevel::Info); }
  // stderr of one run with these levels.
  std::string run_with(const std::string& levels) {
    dichflow::set_log_levels(levels);
    ::testing::internal::CaptureStderr();
    auto r = h.run_string("stages:\n  talker: {type: chatty.source}\n  listener: {type: chatty.sink}\nconnections: [talker.out -> listener.in]\n");
    std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_TRUE(r.ok()) << r.error;
    return err;
  }
  GraphHarness h;
};

bool has(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

TEST_F(LogLevels, AStageTypeGetsALevelOfItsOwn) {
  const std::string err = run_with("info,chatty.sink=debug");
  EXPECT_TRUE(has(err, "sink debug in process")) << err;
  EXPECT_TRUE(has(err, "sink debug from its own thread, scoped")) << "a LogScope carries the stage's context\n" << err;
  EXPECT_FALSE(has(err, "unscoped")) << "a thread without the context logs as the engine\n" << err;
  EXPECT_FALSE(has(err, "src debug")) << err;
}

TEST_F(LogLevels, PatternsMatchStageNamesTypesAndPluginsAndTheLastEntryWins) {
  EXPECT_TRUE(has(run_with("info,talker=debug"), "src debug frame 1")) << "by the stage's name in the graph";
  std::string err = run_with("info,chatty=debug");  // the plugin: a built-in type's prefix
  EXPECT_TRUE(has(err, "src debug frame 0") && has(err, "sink debug in process")) << err;
  err = run_with("info,chatty.*=debug,listener=info");
  EXPECT_TRUE(has(err, "src debug frame 0")) << err;
  EXPECT_FALSE(has(err, "sink debug in process")) << "the later entry wins\n" << err;
  err = run_with("debug,chatty=warn,engine=info");
  EXPECT_FALSE(has(err, "debug")) << err;
  EXPECT_TRUE(has(run_with("warn,engine=debug"), "unscoped")) << "`engine` is what no stage logged";
}

TEST_F(LogLevels, MalformedEntriesAreRefusedNamingThem) {
  EXPECT_THROW(dichflow::set_log_levels("dich=loud"), std::invalid_argument);
  EXPECT_THROW(dichflow::set_log_levels("=debug"), std::invalid_argument);
  try {
    dichflow::set_log_levels("warn,tfrog:trace");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(has(e.what(), "'tfrog:trace'")) << e.what();
  }
  dichflow::set_log_levels("warn,,dich=debug,");  // empty entries are nothing
  EXPECT_EQ(dichflow::log_level(), LogLevel::Warn);
  EXPECT_FALSE(dichflow::log_enabled(LogLevel::Info));
}

// A sink slow enough that the run is still going when its statistics are read.
class SlowSink : public dichflow::Stage {
 public:
  void process(ProcessContext& ctx) override {
    (void)ctx.in<Scalar>("in");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
};

TEST(LiveStats, AreReadableWhileTheGraphRunsAndGrow) {
  GraphHarness h;
  StageSpec sink("t.slow", "20 ms per frame");
  sink.sink().input<Scalar>("in", "values").factory<SlowSink>();
  h.engine().add_stage(sink);
  dichflow::Graph g = h.engine().load_string("stages:\n  c: {type: test.counter, params: {count: 40}}\n  s: {type: t.slow}\nconnections: [c.value -> s.in]\n");
  EXPECT_TRUE(g.live_stats().stages.empty()) << "nothing before run()";
  std::uint64_t first = 0, later = 0;
  std::thread reader([&] {
    auto calls_of_s = [&] {
      for (auto& s : g.live_stats().stages)
        if (s.stage == "s") return s.calls;
      return std::uint64_t{0};
    };
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while ((first = calls_of_s()) == 0 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    later = calls_of_s();
  });
  auto r = g.run();
  reader.join();
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_GT(later, first) << "the counts grow while it runs";
  EXPECT_LT(later, 40u) << "read during the run, not after it";
  EXPECT_EQ(g.live_stats().stages.at(1).calls, 40u) << "after the run: its final statistics";
}

}  // namespace
