#pragma once
// Differential-drive robot: velocity commands with acceleration and speed limits drive the TRUE pose
// exactly; the ODOMETRY pose is integrated from noisy wheel encoders and drifts from the truth.

#include <cstdint>
#include <limits>
#include <memory>

#include "sim/geometry.hpp"

namespace dichflow::sim {

struct DriveCommand {
  double v = 0.0;      // m/s, forward positive
  double omega = 0.0;  // rad/s, CCW (left) positive
  friend constexpr bool operator==(const DriveCommand&, const DriveCommand&) = default;
};

/// Encoder errors per wheel (odometry only; the true pose never depends on them). Each step the measured wheel travel is
///   d_meas = d_true * (1 + scale + mult_sigma * n1) + add_sigma * sqrt(dt) * n2      (n1, n2 ~ N(0, 1))
/// where the additive term applies only while the robot moves (encoders do not tick at rest).
struct WheelNoise {
  double scale_left = 0.0;   // constant calibration error, e.g. 0.01 = the left encoder reads 1 % long
  double scale_right = 0.0;
  double mult_sigma = 0.0;   // per-step relative error (slip)
  double add_sigma = 0.0;    // m / sqrt(s) random walk per wheel
};

/// Errors of the TRUE motion (not of the encoders): each wheel really travels (1 + scale) times what the
/// controller commanded, like a wheel whose radius differs from the nominal one, a soft tyre or a floor that
/// drags one side. The encoders count the commanded rotation, so odometry() does not see it (it sees only
/// WheelNoise). Unequal scales make the robot curve although it is commanded straight: the yaw-rate error is
/// v * (scale_right - scale_left) / wheel_distance, e.g. 0.3 m/s * 0.01 / 0.4 m = 0.0075 rad/s, which without
/// a correction takes the robot about 5 m sideways over 20 m. Default 0 (a perfect drive, e.g. for teach runs).
struct DriveDisturbance {
  double scale_left = 0.0;   // the left wheel travels this fraction more than commanded (-0.01 = 1 % less)
  double scale_right = 0.0;
};

struct DiffDriveConfig {
  double wheel_distance = 0.4;  // m between the wheels
  double max_v = 1.0;           // m/s (|v|)
  double max_omega = 1.5;       // rad/s (|omega|)
  double max_accel = 0.5;       // m/s^2; infinity = no limit
  double max_alpha = 2.0;       // rad/s^2; infinity = no limit
  WheelNoise noise;
  DriveDisturbance disturbance;
  std::uint64_t seed = 1;
};

class DiffDrive {
 public:
  /// Throws std::invalid_argument for non-positive wheel distance, limits or negative noise.
  explicit DiffDrive(const DiffDriveConfig& cfg = {}, const Pose2D& start = {});
  ~DiffDrive();
  DiffDrive(DiffDrive&&) noexcept;
  DiffDrive& operator=(DiffDrive&&) noexcept;

  /// Sets the target velocities (clamped to max_v / max_omega); held until the next command.
  void command(const DriveCommand& cmd);
  /// Advances simulated time by dt seconds (> 0): velocities move towards the target within the
  /// acceleration limits, the true pose integrates the mean velocities of the step along an exact arc.
  void step(double dt);

  const Pose2D& true_pose() const { return true_pose_; }
  const Pose2D& odometry() const { return odom_pose_; }
  /// Current (acceleration-limited) velocities.
  DriveCommand velocity() const { return vel_; }
  DriveCommand target() const { return target_; }
  double time() const { return time_; }
  /// True distance driven (|ds| summed).
  double distance() const { return distance_; }
  /// Puts the robot at `pose` at rest; odometry restarts there too.
  void reset(const Pose2D& pose);
  const DiffDriveConfig& config() const { return cfg_; }

 private:
  struct Noise;
  DiffDriveConfig cfg_;
  Pose2D true_pose_;
  Pose2D odom_pose_;
  DriveCommand vel_;
  DriveCommand target_;
  double time_ = 0.0;
  double distance_ = 0.0;
  std::unique_ptr<Noise> noise_;
};

/// Moves `pose` by travel ds along an arc turning by dtheta (exact for constant curvature).
Pose2D integrate_arc(const Pose2D& pose, double ds, double dtheta);

}  // namespace dichflow::sim
