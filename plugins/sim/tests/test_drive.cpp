#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim/clock.hpp"
#include "sim/drive.hpp"

using namespace dichflow::sim;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDt = 1.0 / 30.0;

double dist(const Pose2D& a, const Pose2D& b) { return std::hypot(a.x - b.x, a.y - b.y); }
}  // namespace

TEST(SimClock, CountsFramesWithoutDrift) {
  SimClock c;
  EXPECT_DOUBLE_EQ(c.period(), 1.0 / 30.0);
  for (int i = 0; i < 30 * 3600; ++i) c.tick();
  EXPECT_EQ(c.frame(), 30 * 3600);
  EXPECT_DOUBLE_EQ(c.now(), 3600.0);
  EXPECT_THROW(SimClock(0.0), std::invalid_argument);
}

TEST(DiffDrive, AccelerationLimitsRespected) {
  DiffDriveConfig cfg;
  cfg.max_accel = 0.5;
  cfg.max_alpha = 1.0;
  DiffDrive d(cfg);
  d.command({1.0, 1.2});
  const double dt = 0.01;
  double prev_v = 0, prev_w = 0;
  for (int i = 0; i < 300; ++i) {
    d.step(dt);
    EXPECT_LE(std::abs(d.velocity().v - prev_v), 0.5 * dt + 1e-12);
    EXPECT_LE(std::abs(d.velocity().omega - prev_w), 1.0 * dt + 1e-12);
    prev_v = d.velocity().v;
    prev_w = d.velocity().omega;
  }
  EXPECT_NEAR(d.velocity().v, 1.0, 1e-9);      // reached after 2 s
  EXPECT_NEAR(d.velocity().omega, 1.2, 1e-9);  // reached after 1.2 s
  // Braking is limited too.
  d.command({0.0, 0.0});
  d.step(dt);
  EXPECT_NEAR(d.velocity().v, 1.0 - 0.5 * dt, 1e-12);
}

TEST(DiffDrive, SpeedLimitsClampCommands) {
  DiffDriveConfig cfg;
  cfg.max_v = 0.5;
  cfg.max_omega = 0.8;
  DiffDrive d(cfg);
  d.command({3.0, -5.0});
  EXPECT_DOUBLE_EQ(d.target().v, 0.5);
  EXPECT_DOUBLE_EQ(d.target().omega, -0.8);
}

TEST(DiffDrive, StraightKinematicsExact) {
  DiffDriveConfig cfg;
  cfg.max_accel = kInf;
  cfg.max_alpha = kInf;
  DiffDrive d(cfg, {1.0, 2.0, deg2rad(30.0)});
  d.command({0.3, 0.0});
  for (int i = 0; i < 300; ++i) d.step(kDt);  // 10 s
  EXPECT_NEAR(d.true_pose().x, 1.0 + 3.0 * std::cos(deg2rad(30.0)), 1e-9);
  EXPECT_NEAR(d.true_pose().y, 2.0 + 3.0 * std::sin(deg2rad(30.0)), 1e-9);
  EXPECT_NEAR(d.true_pose().theta, deg2rad(30.0), 1e-12);
  // With the acceleration limit, the ramp costs exactly v^2 / (2 a) of distance.
  cfg.max_accel = 0.5;
  DiffDrive r(cfg);
  r.command({0.3, 0.0});
  for (int i = 0; i < 300; ++i) r.step(kDt);
  EXPECT_NEAR(r.true_pose().x, 0.3 * 10.0 - 0.09 / 1.0, 1e-9);
}

TEST(DiffDrive, TurnKinematicsExact) {
  DiffDriveConfig cfg;
  cfg.max_accel = kInf;
  cfg.max_alpha = kInf;
  DiffDrive d(cfg);
  const double v = 0.3, w = 0.25, radius = v / w;
  d.command({v, w});
  const int half = static_cast<int>(std::lround(std::numbers::pi / w / kDt));  // pi/w = 12.566 s
  double t = 0;
  for (int i = 0; i < half; ++i, t += kDt) d.step(kDt);
  // Exact circle centred at (0, r): pose after time t.
  EXPECT_NEAR(d.true_pose().x, radius * std::sin(w * t), 1e-9);
  EXPECT_NEAR(d.true_pose().y, radius * (1 - std::cos(w * t)), 1e-9);
  EXPECT_NEAR(d.true_pose().theta, wrap_angle(w * t), 1e-9);
  // Turning in place.
  DiffDrive s(cfg);
  s.command({0.0, -0.5});
  for (int i = 0; i < 30; ++i) s.step(kDt);
  EXPECT_NEAR(s.true_pose().theta, -0.5, 1e-12);
  EXPECT_NEAR(s.true_pose().x, 0.0, 1e-15);
}

TEST(DiffDrive, OdometryEqualsTruthWithoutNoise) {
  DiffDrive d;
  for (int i = 0; i < 900; ++i) {
    d.command({0.3, 0.3 * std::sin(i * 0.01)});
    d.step(kDt);
  }
  EXPECT_LT(dist(d.true_pose(), d.odometry()), 1e-9);
  EXPECT_NEAR(d.true_pose().theta, d.odometry().theta, 1e-9);
}

TEST(DiffDrive, NoiseMakesOdometryDriftButNotTruth) {
  DiffDriveConfig clean;
  DiffDriveConfig noisy = clean;
  noisy.noise.scale_left = 0.01;
  noisy.noise.mult_sigma = 0.05;
  noisy.noise.add_sigma = 0.002;
  noisy.seed = 9;
  DiffDrive a(clean), b(noisy), c(noisy);
  noisy.seed = 10;
  DiffDrive e(noisy);
  for (int i = 0; i < 30 * 60; ++i) {  // 60 s, ~18 m
    for (DiffDrive* d : {&a, &b, &c, &e}) {
      d->command({0.3, 0.05 * std::sin(i * 0.005)});
      d->step(kDt);
    }
  }
  // Truth is independent of encoder noise.
  EXPECT_EQ(a.true_pose(), b.true_pose());
  // Odometry drifts: a 1 % wheel-scale error over ~18 m bends the estimate by decimetres.
  EXPECT_GT(dist(b.true_pose(), b.odometry()), 0.1);
  // Deterministic for a seed, different for another.
  EXPECT_EQ(b.odometry(), c.odometry());
  EXPECT_NE(b.odometry(), e.odometry());
}

TEST(DiffDrive, DisturbanceCurvesTheTruthButNotTheOdometry) {
  DiffDriveConfig cfg;
  cfg.max_accel = kInf;
  cfg.max_alpha = kInf;
  cfg.disturbance.scale_right = 0.01;  // right wheel 1 % long: curves left
  DiffDriveConfig plain_cfg = cfg;
  plain_cfg.disturbance = {};
  DiffDrive d(cfg), plain(plain_cfg);
  const int n = 30 * 10;  // 10 s straight at 0.3 m/s
  for (int i = 0; i < n; ++i) {
    for (DiffDrive* r : {&d, &plain}) {
      r->command({0.3, 0.0});
      r->step(kDt);
    }
  }
  // Exact arc: yaw rate v * (1 + 0.005) ... mean travel 0.3 * 1.005 m/s, dtheta = 0.3 * 0.01 / 0.4 rad/s.
  const double w = 0.3 * 0.01 / 0.4, v = 0.3 * 1.005, t = n * kDt;
  EXPECT_NEAR(d.true_pose().theta, w * t, 1e-9);
  EXPECT_NEAR(d.true_pose().x, v / w * std::sin(w * t), 1e-9);
  EXPECT_NEAR(d.true_pose().y, v / w * (1 - std::cos(w * t)), 1e-9);
  EXPECT_NEAR(d.distance(), v * t, 1e-9);
  // The encoders count the commanded rotation: odometry goes straight, exactly like the undisturbed robot.
  EXPECT_EQ(d.odometry(), plain.odometry());
  EXPECT_NEAR(d.odometry().y, 0.0, 1e-12);
  // At rest nothing moves, disturbance or not.
  d.command({0.0, 0.0});
  d.step(kDt);
  const Pose2D rest = d.true_pose();
  for (int i = 0; i < 30; ++i) d.step(kDt);
  EXPECT_EQ(d.true_pose(), rest);
  cfg.disturbance.scale_left = -1.0;
  EXPECT_THROW(DiffDrive{cfg}, std::invalid_argument);
}

TEST(DiffDrive, StandingStillDoesNotDrift) {
  DiffDriveConfig cfg;
  cfg.noise.add_sigma = 0.01;
  cfg.noise.mult_sigma = 0.1;
  DiffDrive d(cfg, {1, 1, 0.5});
  for (int i = 0; i < 100; ++i) d.step(kDt);
  EXPECT_EQ(d.odometry(), d.true_pose());
}

TEST(DiffDrive, RejectsBadInput) {
  DiffDriveConfig cfg;
  cfg.wheel_distance = 0.0;
  EXPECT_THROW(DiffDrive{cfg}, std::invalid_argument);
  DiffDrive d;
  EXPECT_THROW(d.step(0.0), std::invalid_argument);
  EXPECT_THROW(d.command({std::nan(""), 0.0}), std::invalid_argument);
}
