// GoogleTest tests of the hello plugin through dichflow::testing::GraphHarness (docs/testing.md).
#include <dichflow/testing.hpp>
#include <gtest/gtest.h>

namespace {

const char* kGraph = R"(
stages:
  greeter: {type: hello.greeter, params: {text: hi, count: 2}}
  listener: {type: hello.listener, params: {expect: 2}}
connections: [greeter.greeting -> listener.greeting]
)";

TEST(HelloPlugin, ListenerReceivesEveryGreeting) {
  dichflow::testing::GraphHarness harness;  // finds dichflow_hello.so through DICHFLOW_PLUGIN_PATH
  dichflow::RunResult r = harness.run_string(kGraph);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.frames, 2u);
}

TEST(HelloPlugin, AMissingGreetingFailsTheRunNamingTheStage) {
  dichflow::testing::GraphHarness harness;
  dichflow::RunResult r = harness.run_string(kGraph, {{"listener.expect", "3"}});
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error_stage, "listener");
  EXPECT_NE(r.error.find("expected 3 greetings, got 2"), std::string::npos) << r.error;
}

TEST(HelloPlugin, AnInvalidGraphThrowsBeforeAnythingRuns) {
  dichflow::testing::GraphHarness harness;
  try {
    harness.run_string("stages:\n  greeter: {type: hello.greeter, params: {count: 0}}\n");
    FAIL() << "run_string accepted a count outside its range";
  } catch (const dichflow::GraphError& e) {
    EXPECT_NE(e.diagnostics().str().find("count"), std::string::npos) << e.diagnostics().str();
  }
}

}  // namespace
