// Standard messages for mobile robots: velocity commands, wheel speeds, poses and odometry.
// Units are SI (m, rad, s); angles counter-clockwise positive; x forward, y left.
#pragma once

#include <string_view>

#include "dichflow/message.hpp"

namespace dichflow::msgs {

struct VelocityCommand {
  double v = 0.0;      // linear velocity, m/s
  double omega = 0.0;  // angular velocity, rad/s, counter-clockwise positive
  bool stop = false;   // an explicit "stop the robot" (end of route, lost localisation, quit)
};

struct WheelSpeeds {
  double left = 0.0, right = 0.0;  // m/s at the wheel rim
};

struct Pose2D {
  double x = 0.0, y = 0.0, theta = 0.0;  // m, m, rad
};

struct Odometry {
  Pose2D pose;
  double v = 0.0, omega = 0.0;
  double stamp = 0.0;  // time the robot measured it, seconds
};

struct Scalar {
  double value = 0.0;
};

}  // namespace dichflow::msgs

template <>
struct dichflow::MessageTraits<dichflow::msgs::VelocityCommand> {
  static constexpr std::string_view name = "dichflow.VelocityCommand";
  static void fields(FieldSink& f, const msgs::VelocityCommand& m) { f("v", m.v); f("omega", m.omega); f("stop", m.stop); }
};
template <>
struct dichflow::MessageTraits<dichflow::msgs::WheelSpeeds> {
  static constexpr std::string_view name = "dichflow.WheelSpeeds";
  static void fields(FieldSink& f, const msgs::WheelSpeeds& m) { f("left", m.left); f("right", m.right); }
};
template <>
struct dichflow::MessageTraits<dichflow::msgs::Pose2D> {
  static constexpr std::string_view name = "dichflow.Pose2D";
  static void fields(FieldSink& f, const msgs::Pose2D& m) { f("x", m.x); f("y", m.y); f("theta", m.theta); }
};
template <>
struct dichflow::MessageTraits<dichflow::msgs::Odometry> {
  static constexpr std::string_view name = "dichflow.Odometry";
  static void fields(FieldSink& f, const msgs::Odometry& m) {
    f("x", m.pose.x); f("y", m.pose.y); f("theta", m.pose.theta); f("v", m.v); f("omega", m.omega); f("stamp", m.stamp);
  }
};
template <>
struct dichflow::MessageTraits<dichflow::msgs::Scalar> {
  static constexpr std::string_view name = "dichflow.Scalar";
  static void fields(FieldSink& f, const msgs::Scalar& m) { f("value", m.value); }
};
