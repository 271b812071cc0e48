#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/drive.hpp"
#include "sim/route.hpp"

using namespace dichflow::sim;

namespace {
constexpr double kDt = 1.0 / 30.0;

struct RunResult {
  std::vector<Pose2D> poses;
  bool finished = false;
  double time = 0;
};

RunResult follow(const std::vector<Vec2>& wps, const Pose2D& start, double max_time) {
  PurePursuit pp(wps);
  DiffDrive robot({}, start);
  RunResult r;
  while (r.time < max_time) {
    const DriveCommand c = pp.update(robot.true_pose());
    if (pp.finished()) {
      r.finished = true;
      break;
    }
    EXPECT_DOUBLE_EQ(c.v, 0.3);  // constant speed
    robot.command(c);
    robot.step(kDt);
    r.time += kDt;
    r.poses.push_back(robot.true_pose());
  }
  return r;
}
}  // namespace

TEST(PurePursuit, FollowsStraightRouteFromOffset) {
  const RunResult r = follow({{0, 0}, {10, 0}}, {0.0, 0.3, 0.0}, 60.0);
  ASSERT_TRUE(r.finished);
  EXPECT_NEAR(r.time, 10.0 / 0.3, 2.0);
  EXPECT_NEAR(r.poses.back().x, 10.0, 0.1);
  EXPECT_LT(std::abs(r.poses.back().y), 0.02);
  // Converges: in the second half it stays within 2 cm.
  for (std::size_t i = r.poses.size() / 2; i < r.poses.size(); ++i) EXPECT_LT(std::abs(r.poses[i].y), 0.02);
}

TEST(PurePursuit, FollowsCurvedRoute) {
  // Straight 3 m, quarter circle of radius 3 m to the left, straight 3 m north.
  std::vector<Vec2> wps{{0, 0}, {3, 0}};
  for (int k = 1; k <= 30; ++k) {
    const double a = k * (std::numbers::pi / 2) / 30;
    wps.push_back({3 + 3 * std::sin(a), 3 - 3 * std::cos(a)});
  }
  wps.push_back({6, 6});
  const RunResult r = follow(wps, {0, 0, 0}, 120.0);
  ASSERT_TRUE(r.finished);
  std::vector<Pose2D> ref;
  for (const Vec2& p : wps) ref.push_back({p.x, p.y, 0});
  const TeachPath path(ref);
  double worst = 0;
  for (const Pose2D& p : r.poses) worst = std::max(worst, std::abs(path.locate(p).lateral_error));
  // Pure pursuit cuts curves by about lookahead^2 / (2 R)... bounded well below the 2.5 m corridor.
  EXPECT_LT(worst, 0.08);
  EXPECT_NEAR(r.poses.back().x, 6.0, 0.1);
  EXPECT_NEAR(r.poses.back().y, 6.0, 0.1);
  EXPECT_NEAR(r.poses.back().theta, std::numbers::pi / 2, 0.1);
}

TEST(PurePursuit, RejectsDegenerateRoute) {
  EXPECT_THROW(PurePursuit({{1, 1}, {1, 1}}), std::invalid_argument);
}

TEST(CommandScript, PlaysStepsInOrder) {
  const CommandScript s({{2.0, 0.3, 0.0}, {1.0, 0.3, 0.2}, {0.5, 0.0, -0.1}});
  EXPECT_DOUBLE_EQ(s.duration(), 3.5);
  EXPECT_EQ(s.at(0.0), (DriveCommand{0.3, 0.0}));
  EXPECT_EQ(s.at(2.5), (DriveCommand{0.3, 0.2}));
  EXPECT_EQ(s.at(3.2), (DriveCommand{0.0, -0.1}));
  EXPECT_EQ(s.at(3.5), (DriveCommand{}));
  EXPECT_TRUE(s.finished(3.5));
  EXPECT_THROW(CommandScript({{-1.0, 0, 0}}), std::invalid_argument);
}

TEST(TeachPath, GroundTruthOnStraightPath) {
  std::vector<Pose2D> teach;
  for (int i = 0; i <= 100; ++i) teach.push_back({0.1 * i, 0.0, 0.0});
  const TeachPath path(teach);
  EXPECT_NEAR(path.length(), 10.0, 1e-9);
  PathGroundTruth g = path.locate({2.34, 0.2, 0.1});
  EXPECT_EQ(g.nearest_index, 23u);
  EXPECT_EQ(g.segment, 23u);
  EXPECT_NEAR(g.fraction, 0.4, 1e-9);
  EXPECT_NEAR(g.arc_length, 2.34, 1e-9);
  EXPECT_NEAR(g.lateral_error, 0.2, 1e-12);  // left of the path: positive
  EXPECT_NEAR(g.heading_error, 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(g.along_error, 0.0);
  g = path.locate({5.27, -0.3, -0.2});
  EXPECT_EQ(g.nearest_index, 53u);
  EXPECT_NEAR(g.lateral_error, -0.3, 1e-12);  // right: negative
  EXPECT_NEAR(g.heading_error, -0.2, 1e-12);
  g = path.locate({10.5, 0.1, 0.0});
  EXPECT_EQ(g.nearest_index, 100u);
  EXPECT_NEAR(g.along_error, 0.5, 1e-12);
}

TEST(TeachPath, GroundTruthAroundCornerAndHeadingInterpolation) {
  // L path: east 2 m then north 2 m; headings recorded as the robot turned.
  const TeachPath path({{0, 0, 0}, {1, 0, 0}, {2, 0, std::numbers::pi / 2}, {2, 1, std::numbers::pi / 2},
                        {2, 2, std::numbers::pi / 2}});
  // x = 1.8 lies WEST of the northbound leg at x = 2, i.e. on the robot's left when heading north.
  const PathGroundTruth g = path.locate({1.8, 1.5, std::numbers::pi / 2});
  EXPECT_EQ(g.segment, 3u);
  EXPECT_NEAR(g.lateral_error, 0.2, 1e-12);
  EXPECT_NEAR(g.arc_length, 3.5, 1e-12);
  EXPECT_NEAR(g.heading_error, 0.0, 1e-12);
  const PathGroundTruth h = path.locate({1.5, 0.1, 0.0});
  EXPECT_EQ(h.segment, 1u);
  EXPECT_NEAR(h.heading_error, -std::numbers::pi / 4, 1e-12);  // teach heading halfway through the turn
  // A restricted range ignores the other leg.
  const PathGroundTruth r = path.locate({1.9, 1.0, 0.0}, 0, 2);
  EXPECT_EQ(r.segment, 1u);
}

TEST(HeadingShift, MatchesPinholeAndSignConvention) {
  const double f = 320.0 / std::tan(deg2rad(30.0));
  EXPECT_NEAR(heading_to_image_shift_px(deg2rad(3.0), deg2rad(60.0), 640), f * std::tan(deg2rad(3.0)), 1e-9);
  EXPECT_GT(heading_to_image_shift_px(0.05, deg2rad(60.0), 640), 0.0);   // yawed left -> content right
  EXPECT_LT(heading_to_image_shift_px(-0.05, deg2rad(60.0), 640), 0.0);
  // Scales with image width (e.g. a 256-wide difference image).
  EXPECT_NEAR(heading_to_image_shift_px(0.05, deg2rad(60.0), 256),
              heading_to_image_shift_px(0.05, deg2rad(60.0), 640) * 256.0 / 640.0, 1e-9);
}
