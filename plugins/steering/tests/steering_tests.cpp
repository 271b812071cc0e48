#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dichflow/steering/steering.hpp"

using namespace dichflow::steering;

namespace {
Estimate est(double t, long idx, double h, bool lost = false) { return Estimate{t, idx, h, lost, std::nullopt}; }
}  // namespace

TEST(WheelSpeeds, ForwardAndInverse) {
  const double l = 0.4;
  const WheelSpeeds w = wheel_speeds(Twist{0.3, 0.5}, l);
  EXPECT_DOUBLE_EQ(w.right, 0.3 + 0.5 * 0.2);
  EXPECT_DOUBLE_EQ(w.left, 0.3 - 0.5 * 0.2);
  // Eq. 3.18-3.19 applied to the result gives the command back.
  const Twist t = twist_from_wheels(w, l);
  EXPECT_NEAR(t.v, 0.3, 1e-12);
  EXPECT_NEAR(t.omega, 0.5, 1e-12);
}

TEST(WheelSpeeds, PositiveOmegaSpeedsUpTheRightWheel) {
  const WheelSpeeds w = wheel_speeds(Twist{0.0, 1.0}, 0.3);
  EXPECT_GT(w.right, 0.0);
  EXPECT_LT(w.left, 0.0);
  EXPECT_DOUBLE_EQ(w.right, -w.left);
}

TEST(WheelSpeeds, Eq318And319FromWheels) {
  const Twist t = twist_from_wheels(WheelSpeeds{0.2, 0.4}, 0.5);
  EXPECT_DOUBLE_EQ(t.v, 0.3);
  EXPECT_DOUBLE_EQ(t.omega, 0.4);
}

TEST(WheelSpeeds, RejectsBadWheelDistance) {
  EXPECT_THROW(wheel_speeds(Twist{}, 0.0), SteeringError);
  EXPECT_THROW(twist_from_wheels(WheelSpeeds{}, -1.0), SteeringError);
  EXPECT_THROW(wheel_speeds(Twist{}, std::numeric_limits<double>::quiet_NaN()), SteeringError);
}

TEST(ThesisRule, SignConvention) {
  // Positive h: repeat content right of teach content -> robot yawed left -> turn right (negative omega).
  EXPECT_EQ(steering_direction(10.0, 0.0), -1);
  EXPECT_EQ(steering_direction(-10.0, 0.0), 1);
  EXPECT_EQ(steering_direction(0.0, 0.0), 0);
  EXPECT_DOUBLE_EQ(thesis_omega(3.0, 0.1, 0.0), -0.1);
  EXPECT_DOUBLE_EQ(thesis_omega(-3.0, 0.1, 0.0), 0.1);
}

TEST(ThesisRule, DeadZoneIsInclusive) {
  EXPECT_EQ(steering_direction(2.0, 2.0), 0);
  EXPECT_EQ(steering_direction(-2.0, 2.0), 0);
  EXPECT_EQ(steering_direction(2.01, 2.0), -1);
  EXPECT_EQ(steering_direction(-2.01, 2.0), 1);
}

TEST(SteeringThesis, ConstantVelocityAndSignedOmega) {
  SteeringParams p;
  p.dead_zone_px = 1.5;
  Steering s(p, 100);
  Decision d = s.update(est(0.0, 10, 5.0));
  EXPECT_EQ(d.reason, Reason::Steer);
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.3);
  EXPECT_DOUBLE_EQ(d.cmd.omega, -0.1);
  d = s.update(est(0.1, 11, -5.0));
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.3);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.1);
  d = s.update(est(0.2, 12, 1.0));
  EXPECT_EQ(d.reason, Reason::DeadZone);
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.3);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.0);
  EXPECT_FALSE(d.stopped());
}

TEST(SteeringThesis, ZeroDeadZoneIsTheThesisRule) {
  SteeringParams p;
  p.dead_zone_px = 0.0;
  Steering s(p, 100);
  EXPECT_DOUBLE_EQ(s.update(est(0, 1, 0.01)).cmd.omega, -0.1);
  EXPECT_DOUBLE_EQ(s.update(est(0, 1, 0.0)).cmd.omega, 0.0);
}

TEST(SteeringThesis, MaxOmegaClamp) {
  SteeringParams p;
  p.omega0 = 0.8;
  p.max_omega = 0.5;
  Steering s(p, 100);
  EXPECT_DOUBLE_EQ(s.update(est(0, 1, 10)).cmd.omega, -0.5);
}

TEST(SteeringEnd, StopsWithinMarginOfLastAndLatches) {
  SteeringParams p;
  p.end_margin = 3;
  Steering s(p, 50);  // last index 49 -> stop from 46 on
  EXPECT_FALSE(s.update(est(0.0, 45, 0)).stopped());
  Decision d = s.update(est(0.1, 46, 0));
  EXPECT_EQ(d.reason, Reason::EndOfRoute);
  EXPECT_EQ(d.cmd, (Twist{0, 0}));
  EXPECT_TRUE(s.finished());
  // A pairing that jumps back does not restart the robot.
  d = s.update(est(0.2, 30, 10));
  EXPECT_EQ(d.reason, Reason::EndOfRoute);
  EXPECT_EQ(s.tick(0.25).reason, Reason::EndOfRoute);
  // Nor does the timeout rule change the reason.
  EXPECT_EQ(s.tick(100.0).reason, Reason::EndOfRoute);
}

TEST(SteeringEnd, IndexPastTheRecordIsEndOfRoute) {
  Steering s(SteeringParams{}, 10);
  EXPECT_EQ(s.update(est(0, 500, 0)).reason, Reason::EndOfRoute);
}

TEST(SteeringEnd, MarginLargerThanRouteStopsAtOnce) {
  SteeringParams p;
  p.end_margin = 100;
  Steering s(p, 10);
  EXPECT_EQ(s.update(est(0, 0, 0)).reason, Reason::EndOfRoute);
}

TEST(SteeringLost, LostFlagCoastsThenStopsAndRecovers) {
  Steering s(SteeringParams{}, 100);  // lost_timeout_s = 1
  EXPECT_FALSE(s.update(est(0.0, 5, 10)).stopped());
  // A short loss keeps the last driving command (the localizer extrapolates its trend meanwhile).
  Decision d = s.update(est(0.1, 6, 10, true));
  EXPECT_EQ(d.reason, Reason::Coasting);
  EXPECT_FALSE(d.stopped());
  EXPECT_EQ(d.cmd, (Twist{0.3, -0.1}));
  // Lost for longer than the timeout: stop.
  d = s.update(est(1.2, 6, 10, true));
  EXPECT_EQ(d.reason, Reason::Lost);
  EXPECT_EQ(d.cmd, (Twist{0, 0}));
  EXPECT_EQ(s.tick(1.25).reason, Reason::Lost);
  d = s.update(est(1.3, 7, -10));
  EXPECT_EQ(d.reason, Reason::Steer);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.1);
}

TEST(SteeringStartup, DrivesStraightUntilTheFirstEstimateThenStops) {
  SteeringParams p;
  p.startup_s = 2.0;
  Steering s(p, 100);
  Decision d = s.tick(10.0);
  EXPECT_EQ(d.reason, Reason::Startup);
  EXPECT_EQ(d.cmd, (Twist{0.3, 0.0}));
  EXPECT_EQ(s.update(est(11.0, 0, 0, true)).reason, Reason::Startup) << "lost before any usable estimate";
  EXPECT_EQ(s.tick(12.0).reason, Reason::Startup) << "still within startup_s: keep moving so the localizer can see";
  Decision after = s.tick(12.1);
  EXPECT_EQ(after.reason, Reason::Lost) << "startup window over, and the only estimate was lost";
  EXPECT_EQ(after.cmd, (Twist{0, 0}));
  SteeringParams off;
  off.startup_s = 0;
  Steering waits(off, 100);
  EXPECT_EQ(waits.tick(0.0).reason, Reason::NoEstimate);
}

TEST(SteeringLost, TimeoutWithoutEstimates) {
  SteeringParams p;
  p.lost_timeout_s = 0.5;
  p.startup_s = 0;
  Steering s(p, 100);
  EXPECT_EQ(s.tick(0.0).reason, Reason::NoEstimate);
  EXPECT_EQ(s.tick(0.0).cmd, (Twist{0, 0}));
  s.update(est(1.0, 5, 10));
  Decision d = s.tick(1.4);
  EXPECT_EQ(d.reason, Reason::Steer);
  EXPECT_DOUBLE_EQ(d.cmd.omega, -0.1);
  d = s.tick(1.5);  // exactly the timeout: still fine
  EXPECT_EQ(d.reason, Reason::Steer);
  d = s.tick(1.51);
  EXPECT_EQ(d.reason, Reason::Timeout);
  EXPECT_EQ(d.cmd, (Twist{0, 0}));
  // A fresh estimate resumes.
  EXPECT_FALSE(s.update(est(2.0, 6, 0)).stopped());
  EXPECT_FALSE(s.tick(2.1).stopped());
}

TEST(SteeringReplay, UsesTeachCommandAtPairedIndexWithSignCorrection) {
  SteeringParams p;
  p.mode = Mode::TeachReplay;
  p.correction = Correction::Sign;
  p.omega0 = 0.1;
  p.dead_zone_px = 1.0;
  std::vector<Twist> teach(20, Twist{0.25, 0.0});
  teach[7] = Twist{0.2, 0.3};
  Steering s(p, teach.size(), teach);
  Decision d = s.update(est(0, 7, 0.5));  // inside dead zone: pure replay
  EXPECT_EQ(d.reason, Reason::DeadZone);
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.2);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.3);
  d = s.update(est(0, 7, 4.0));  // yawed left -> subtract
  EXPECT_EQ(d.reason, Reason::Steer);
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.2);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.3 - 0.1);
  d = s.update(est(0, 3, -4.0));
  EXPECT_DOUBLE_EQ(d.cmd.v, 0.25);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.1);
}

TEST(SteeringReplay, ProportionalCorrection) {
  SteeringParams p;
  p.mode = Mode::TeachReplay;
  p.correction = Correction::Proportional;
  p.gain = 0.02;
  p.dead_zone_px = 1.0;
  std::vector<Twist> teach(20, Twist{0.3, 0.05});
  Steering s(p, teach.size(), teach);
  EXPECT_DOUBLE_EQ(s.update(est(0, 2, 5.0)).cmd.omega, 0.05 - 0.1);
  EXPECT_DOUBLE_EQ(s.update(est(0, 2, -2.5)).cmd.omega, 0.05 + 0.05);
  EXPECT_DOUBLE_EQ(s.update(est(0, 2, 0.9)).cmd.omega, 0.05);  // dead zone
}

TEST(SteeringReplay, CorrectOnlyWhenStraightLikeThe2016Code) {
  SteeringParams p;
  p.mode = Mode::TeachReplay;
  p.correct_only_when_straight = true;
  p.dead_zone_px = 0.0;
  std::vector<Twist> teach(20, Twist{0.3, 0.0});
  teach[4] = Twist{0.3, 0.2};
  Steering s(p, teach.size(), teach);
  Decision d = s.update(est(0, 4, 10.0));
  EXPECT_EQ(d.reason, Reason::ReplayOnly);
  EXPECT_DOUBLE_EQ(d.cmd.omega, 0.2);
  d = s.update(est(0, 5, 10.0));
  EXPECT_EQ(d.reason, Reason::Steer);
  EXPECT_DOUBLE_EQ(d.cmd.omega, -0.1);
}

TEST(SteeringReplay, EndAndLostStillStop) {
  SteeringParams p;
  p.mode = Mode::TeachReplay;
  p.end_margin = 0;
  p.startup_s = 0;  // lost before any usable estimate, without the startup rule: stop at once
  std::vector<Twist> teach(10, Twist{0.3, 0.1});
  Steering s(p, teach.size(), teach);
  EXPECT_EQ(s.update(est(0, 3, 0, true)).cmd, (Twist{0, 0}));
  EXPECT_FALSE(s.update(est(0, 8, 0)).stopped());
  EXPECT_EQ(s.update(est(0, 9, 0)).reason, Reason::EndOfRoute);
}

TEST(SteeringReplay, RequiresOneCommandPerTeachImage) {
  SteeringParams p;
  p.mode = Mode::TeachReplay;
  EXPECT_THROW(Steering(p, 10, std::vector<Twist>(9)), SteeringError);
  std::vector<Twist> bad(3);
  bad[1].omega = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Steering(p, 3, bad), SteeringError);
}

TEST(SteeringInput, RejectsBadEstimatesAndParams) {
  Steering s(SteeringParams{}, 10);
  EXPECT_THROW(s.update(est(0, -1, 0)), SteeringError);
  EXPECT_THROW(s.update(est(0, 1, std::numeric_limits<double>::quiet_NaN())), SteeringError);
  EXPECT_THROW(Steering(SteeringParams{}, 0), SteeringError);
  SteeringParams p;
  p.dead_zone_px = -1;
  EXPECT_THROW(Steering(p, 10), SteeringError);
  p = SteeringParams{};
  p.lost_timeout_s = 0;
  EXPECT_THROW(Steering(p, 10), SteeringError);
}

TEST(LikelihoodPeak, ArgmaxRefinedAndSearchRange) {
  // max_shift 10: index k is h = k - 10. A broad bump round h = -2 (what Eq. 3.17 would stick to from an old
  // estimate near 0) and the true, higher peak at h = +6 with symmetric shoulders.
  std::vector<float> s(21, 0.5f);
  s[8] = 1.0f;          // h = -2
  s[15] = 1.5f;         // h = +5
  s[16] = 3.0f;         // h = +6
  s[17] = 1.5f;         // h = +7
  s[0] = 5.0f;          // h = -10: an edge artefact, outside |h| <= 8
  EXPECT_DOUBLE_EQ(*likelihood_peak(s, 10, 8, 0), 6.0);
  EXPECT_DOUBLE_EQ(*likelihood_peak(s, 10, 8, 1), 6.0);  // symmetric shoulders: refined mean stays at 6
  EXPECT_DOUBLE_EQ(*likelihood_peak(s, 10, 0, 0), -10.0);  // whole vector: the artefact wins
  s[17] = 3.0f;  // flat top over 6 and 7: argmax takes the smaller |h|, the refinement moves towards 7
  EXPECT_DOUBLE_EQ(*likelihood_peak(s, 10, 8, 0), 6.0);
  EXPECT_NEAR(*likelihood_peak(s, 10, 8, 1), (5 * 1.5 + 6 * 3.0 + 7 * 3.0) / 7.5, 1e-12);
  EXPECT_FALSE(likelihood_peak(std::vector<float>(21, -1.0f), 10, 0, 3).has_value());
  EXPECT_THROW(likelihood_peak(s, 9, 0, 3), SteeringError);
  EXPECT_THROW(likelihood_peak(s, 10, -1, 3), SteeringError);
}
