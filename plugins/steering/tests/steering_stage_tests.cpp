// Graph-level tests of steering.dich through the engine, on constructed estimate sequences: sign
// convention, dead zone, wheels, end of route (stop command, then the graph stops), lost flag, low
// confidence, frames without an estimate (lost timeout), teach replay from a CSV, and bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/testing.hpp"
#include "steering/estimate_msg.hpp"

using dichflow::ProcessContext;
using dichflow::RunResult;
using dichflow::StageSpec;
using dichflow::msgs::LocalizationEstimate;
using dichflow::msgs::Scalar;
using dichflow::msgs::VelocityCommand;
using dichflow::msgs::WheelSpeeds;
using dichflow::testing::GraphHarness;
namespace fs = std::filesystem;

namespace {

// Stands in for the DICH localiser: camera frame N -> table[N], or no result when that entry is empty.
std::vector<std::optional<LocalizationEstimate>> g_table;

class FakeDich : public dichflow::Stage {
 public:
  void process(ProcessContext& ctx) override {
    (void)ctx.in<Scalar>("image");
    const auto f = ctx.header().frame;
    if (f < g_table.size() && g_table[f]) ctx.out("estimate", *g_table[f]);
  }
};

LocalizationEstimate est(std::int64_t index, double shift, std::int64_t count = 100, bool lost = false, double conf = 1.0) {
  return LocalizationEstimate{index, count, shift, conf, lost, 0.0};
}

class SteeringStage : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("steering_stage_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs camera (frames 0.1 s apart) -> fake dich -> steering.dich -> sinks, with the given steering params.
  RunResult run(std::vector<std::optional<LocalizationEstimate>> table, const std::string& params = "") {
    g_table = std::move(table);
    // A fresh harness per run: a registered test source keeps the messages it was registered with.
    h_ = std::make_unique<GraphHarness>();
    StageSpec s("t.fake_dich", "frame N -> the test's table[N] (or no result)");
    s.transform().input<Scalar>("image", "camera frame").output<LocalizationEstimate>("estimate", "estimate").factory<FakeDich>();
    h_->engine().add_stage(s);
    h_->sink<VelocityCommand>("t.cmd");
    h_->sink<WheelSpeeds>("t.wheels");
    h_->source<Scalar>("t.camera", std::vector<Scalar>(g_table.size()), 0.1);
    return h_->run_string(R"(
stages:
  cam: {type: t.camera}
  dich: {type: t.fake_dich}
  steer: {type: steering.dich, params: {)" + params + R"(}}
  cmd: {type: t.cmd}
  wheels: {type: t.wheels}
connections: [cam.out -> dich.image, dich.estimate -> steer.estimate, steer.command -> cmd.in, steer.wheels -> wheels.in]
)");
  }
  std::vector<VelocityCommand> commands() const { return h_->collected<VelocityCommand>("cmd"); }

  std::unique_ptr<GraphHarness> h_;
  fs::path dir_;
};

TEST_F(SteeringStage, ThesisModeSignConventionAndDeadZone) {
  // Positive shift = repeat content right of teach content = robot yawed left -> turn right (omega < 0).
  auto r = run({est(0, 10.0), est(1, -10.0), est(2, 2.0), est(3, -2.0), est(4, 2.5), est(5, 0.0)},
               "v: 0.3, omega: 0.1, dead_zone: 2, wheel_distance: 0.4");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 6u);
  const double expected_w[] = {-0.1, 0.1, 0.0, 0.0, -0.1, 0.0};
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c[i].v, 0.3) << i;
    EXPECT_DOUBLE_EQ(c[i].omega, expected_w[i]) << i;
    EXPECT_FALSE(c[i].stop) << i;
  }
  const auto w = h_->collected<WheelSpeeds>("wheels");
  ASSERT_EQ(w.size(), 6u);
  EXPECT_DOUBLE_EQ(w[0].left, 0.3 + 0.1 * 0.4 / 2);  // turning right: left wheel faster
  EXPECT_DOUBLE_EQ(w[0].right, 0.3 - 0.1 * 0.4 / 2);
  EXPECT_DOUBLE_EQ(w[2].left, 0.3);
  EXPECT_DOUBLE_EQ(w[2].right, 0.3);
}

TEST_F(SteeringStage, EndOfRouteEmitsStopThenStopsTheGraph) {
  std::vector<std::optional<LocalizationEstimate>> t;
  for (int i = 0; i < 60; ++i) t.push_back(est(i, 0.0, 20));
  auto r = run(t, "end_margin: 3");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.status, RunResult::Status::Completed);
  const auto c = commands();
  ASSERT_GE(c.size(), 17u);
  for (int i = 0; i < 16; ++i) EXPECT_FALSE(c[i].stop) << i;
  EXPECT_TRUE(c[16].stop) << "teach index 16 >= 19 - 3";
  EXPECT_EQ(c[16].v, 0.0);
  EXPECT_EQ(c[16].omega, 0.0);
  for (std::size_t i = 16; i < c.size(); ++i) EXPECT_TRUE(c[i].stop) << "latched, frame " << i;
  EXPECT_LT(c.size(), 60u) << "the graph was asked to stop";
}

TEST_F(SteeringStage, EndOfRouteIsLatchedAndTheGraphRunsOnWhenToldNotToStop) {
  std::vector<std::optional<LocalizationEstimate>> t;
  for (int i = 0; i < 30; ++i) t.push_back(est(i < 20 ? i : 5, 0.0, 20));  // pairing jumps back after the end
  auto r = run(t, "end_margin: 0, stop_graph_at_end: false");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 30u);
  for (int i = 0; i < 19; ++i) EXPECT_FALSE(c[i].stop) << i;
  for (int i = 19; i < 30; ++i) EXPECT_TRUE(c[i].stop) << i;
}

TEST_F(SteeringStage, LostAndLowConfidenceStopUntilAGoodEstimate) {
  auto r = run({est(0, 5.0), est(1, 5.0, 100, true), est(2, 5.0, 100, false, 0.2), est(3, -5.0), est(4, 5.0, 100, true)},
               "min_confidence: 0.5, lost_timeout: 0.01");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 5u);
  EXPECT_FALSE(c[0].stop);
  EXPECT_TRUE(c[1].stop);
  EXPECT_EQ(c[1].v, 0.0);
  EXPECT_TRUE(c[2].stop) << "confidence 0.2 < 0.5 counts as lost";
  EXPECT_FALSE(c[3].stop) << "lost is not latched";
  EXPECT_DOUBLE_EQ(c[3].omega, 0.1);
  EXPECT_TRUE(c[4].stop);
}

TEST_F(SteeringStage, FramesWithoutAnEstimateStopAfterTheLostTimeout) {
  std::vector<std::optional<LocalizationEstimate>> t;
  for (int i = 0; i < 5; ++i) t.push_back(est(i, 0.0));        // frames 0..4: stamps 0.0 .. 0.4
  for (int i = 5; i < 25; ++i) t.push_back(std::nullopt);      // the localiser produces nothing
  for (int i = 25; i < 28; ++i) t.push_back(est(i, 0.0));
  auto r = run(t, "lost_timeout: 0.5");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto msgs = h_->collected_messages("cmd");
  ASSERT_EQ(msgs.size(), 28u) << "the stage is called for frames without an estimate too";
  for (auto& m : msgs) {
    const auto& c = m.message.get<VelocityCommand>();
    const double t_s = m.header.stamp;
    const bool expect_stop = t_s > 0.4 + 0.5 + 1e-9 && t_s < 2.5 - 1e-9;
    EXPECT_EQ(c.stop, expect_stop) << "frame " << m.header.frame << " at " << t_s << " s";
  }
}

TEST_F(SteeringStage, TeachReplayFollowsTheRecordedCommandsWithACorrection) {
  const auto csv = dir_ / "teach_commands.csv";
  std::ofstream(csv) << "# written by the record plugin\nteach_index,stamp,v,omega\n0,0.0,0.2,0.0\n1,0.1,0.25,0.3\n2,0.2,0.3,-0.1\n"
                        "3,0.3,0.3,0.0\n4,0.4,0.3,0.0\n5,0.5,0.3,0.0\n6,0.6,0.3,0.0\n7,0.7,0.3,0.0\n";
  auto r = run({est(0, 0.0, 8), est(1, 10.0, 8), est(2, -10.0, 8), est(3, 10.0, 8)},
               "mode: teach_replay, teach_commands: " + csv.string() + ", correction: proportional, gain: 0.01");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 4u);
  EXPECT_DOUBLE_EQ(c[0].v, 0.2);
  EXPECT_DOUBLE_EQ(c[0].omega, 0.0);
  EXPECT_DOUBLE_EQ(c[1].v, 0.25);
  EXPECT_DOUBLE_EQ(c[1].omega, 0.3 - 0.1);  // -gain * shift
  EXPECT_DOUBLE_EQ(c[2].v, 0.3);
  EXPECT_DOUBLE_EQ(c[2].omega, -0.1 + 0.1);
  EXPECT_FALSE(c[3].stop) << "index 3 < 7 - end_margin 3";
  EXPECT_DOUBLE_EQ(c[3].omega, 0.0 - 0.1);
}

// io.csv quotes a text field holding a comma (here a note between index and v): the columns stay where the
// header says, and the quoted header name is found.
TEST_F(SteeringStage, TeachCommandsReadQuotedFieldsAsIoCsvWritesThem) {
  const auto csv = dir_ / "quoted.csv";
  std::ofstream(csv) << "frame,stamp,teach_index,note,\"v\",omega\n"
                        "0,0,0,\"start, slowly\",0.2,0.05\n"
                        "1,0.1,1,\"a \"\"quoted\"\"\nnote\",0.25,-0.1\n"
                        "2,0.2,2,,0.3,0\n";
  auto r = run({est(0, 0.0, 3), est(1, 0.0, 3)}, "mode: teach_replay, teach_commands: " + csv.string() + ", end_margin: 0");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].v, 0.2);
  EXPECT_DOUBLE_EQ(c[0].omega, 0.05);
  EXPECT_DOUBLE_EQ(c[1].v, 0.25);
  EXPECT_DOUBLE_EQ(c[1].omega, -0.1);
}

TEST_F(SteeringStage, TeachReplayUsesTheCommandTheEstimateCarries) {
  auto e0 = est(0, 0.0, 8), e1 = est(1, 5.0, 8);
  e0.teach_v = 0.25;
  e0.teach_omega = 0.05;
  e1.teach_v = 0.2;
  e1.teach_omega = -0.02;
  auto r = run({e0, e1}, "mode: teach_replay");
  ASSERT_TRUE(r.ok()) << r.error;
  const auto c = commands();
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].v, 0.25);
  EXPECT_DOUBLE_EQ(c[0].omega, 0.05);
  EXPECT_DOUBLE_EQ(c[1].v, 0.2);
  EXPECT_DOUBLE_EQ(c[1].omega, -0.02 - 0.1) << "recorded omega plus the sign correction for h > 0";
}

TEST_F(SteeringStage, TeachReplayNeedsACompleteCommandFile) {
  auto r1 = run({est(0, 0.0, 8)}, "mode: teach_replay");
  EXPECT_EQ(r1.status, RunResult::Status::Failed);
  EXPECT_NE(r1.error.find("teach-replay mode needs the teach run's command at teach image 0: the estimate carries none and no "
                          "teach_commands were given"),
            std::string::npos) << r1.error;

  const auto csv = dir_ / "short.csv";
  std::ofstream(csv) << "teach_index,v,omega\n0,0.3,0\n1,0.3,0\n";
  auto r2 = run({est(0, 0.0, 8)}, "mode: teach_replay, teach_commands: " + csv.string());
  EXPECT_EQ(r2.status, RunResult::Status::Failed);
  EXPECT_NE(r2.error.find("has no row for teach_index 2 (the teach record has 8 images)"), std::string::npos) << r2.error;

  const auto bad = dir_ / "bad.csv";
  std::ofstream(bad) << "index,v,omega\n0,0.3,0\n";
  auto r3 = run({est(0, 0.0, 8)}, "mode: teach_replay, teach_commands: " + bad.string());
  EXPECT_EQ(r3.status, RunResult::Status::Failed);
  EXPECT_NE(r3.error.find("bad.csv:1: the header must name the columns teach_index, v, omega"), std::string::npos) << r3.error;
}

TEST_F(SteeringStage, BadEstimatesFailTheRunNamingTheProblem) {
  auto r1 = run({est(0, 0.0, 10), est(1, 0.0, 12)});
  EXPECT_EQ(r1.status, RunResult::Status::Failed);
  EXPECT_NE(r1.error.find("teach_count changed from 10 to 12"), std::string::npos) << r1.error;
  auto r2 = run({est(-1, 0.0, 10)});
  EXPECT_EQ(r2.status, RunResult::Status::Failed);
  EXPECT_NE(r2.error.find("teach_index must be >= 0"), std::string::npos) << r2.error;
  auto r3 = run({est(0, 0.0, 0)});
  EXPECT_EQ(r3.status, RunResult::Status::Failed);
  EXPECT_NE(r3.error.find("teach_count must be > 0"), std::string::npos) << r3.error;
}

}  // namespace
