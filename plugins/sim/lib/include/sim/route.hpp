#pragma once
// Scripted driving for teach runs, and ground truth of a repeat pose w.r.t. a recorded teach path.

#include <cstddef>
#include <limits>
#include <vector>

#include "sim/drive.hpp"
#include "sim/geometry.hpp"

namespace dichflow::sim {

struct PurePursuitConfig {
  double v = 0.3;               // constant forward speed, m/s
  double lookahead = 0.6;       // m along the path ahead of the closest point
  double max_omega = 1.0;       // rad/s
  double goal_tolerance = 0.05; // m: finished within this distance of the last waypoint (or past it)
};

/// Pure-pursuit follower of a waypoint polyline at constant speed. Progress along the path only moves
/// forward, so a route that passes near itself is not short-cut.
class PurePursuit {
 public:
  /// Throws std::invalid_argument for fewer than 2 distinct waypoints or non-positive v / lookahead.
  explicit PurePursuit(std::vector<Vec2> waypoints, const PurePursuitConfig& cfg = {});
  /// Command for the current pose; {0, 0} once finished.
  DriveCommand update(const Pose2D& pose);
  bool finished() const { return finished_; }
  /// Metres along the path of the closest point found so far.
  double progress() const { return progress_; }
  double length() const { return cum_.back(); }
  const std::vector<Vec2>& waypoints() const { return pts_; }

 private:
  Vec2 point_at(double s) const;
  std::vector<Vec2> pts_;
  std::vector<double> cum_;  // arc length at each waypoint
  PurePursuitConfig cfg_;
  std::size_t seg_ = 0;
  double progress_ = 0.0;
  bool finished_ = false;
};

struct ScriptStep {
  double duration = 0.0;  // s
  double v = 0.0;
  double omega = 0.0;
};

/// Open-loop command script: step k is held for its duration, then the next; {0, 0} after the end.
class CommandScript {
 public:
  /// Throws std::invalid_argument for a negative or non-finite duration.
  explicit CommandScript(std::vector<ScriptStep> steps);
  DriveCommand at(double t) const;
  double duration() const { return total_; }
  bool finished(double t) const { return t >= total_; }
  const std::vector<ScriptStep>& steps() const { return steps_; }

 private:
  std::vector<ScriptStep> steps_;
  double total_ = 0.0;
};

/// Where a repeat pose is w.r.t. the teach path (polyline through the teach poses).
struct PathGroundTruth {
  std::size_t nearest_index = 0;  // teach pose nearest to the closest path point (by arc length)
  std::size_t segment = 0;        // closest point lies between teach poses segment and segment + 1
  double fraction = 0.0;          // 0..1 along that segment
  double arc_length = 0.0;        // metres along the teach path to the closest point
  double lateral_error = 0.0;     // signed distance to the path's line there, LEFT of the teach direction > 0
  double along_error = 0.0;       // metres beyond the path ends (negative before the start), 0 inside
  double heading_error = 0.0;     // wrap(repeat.theta - teach heading interpolated at the closest point), CCW > 0
};

class TeachPath {
 public:
  static constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();
  /// Throws std::invalid_argument for an empty pose list.
  explicit TeachPath(std::vector<Pose2D> poses);
  /// Closest point on the path among segments with start index in [first, last) (whole path by default;
  /// restrict it to track progress on routes that cross themselves).
  PathGroundTruth locate(const Pose2D& repeat, std::size_t first = 0, std::size_t last = npos) const;
  double length() const { return cum_.back(); }
  double arc_length(std::size_t i) const { return cum_.at(i); }
  const std::vector<Pose2D>& poses() const { return poses_; }

 private:
  std::vector<Pose2D> poses_;
  std::vector<double> cum_;
};

/// Horizontal image shift (pixels, for an image `image_width` wide with horizontal FOV `hfov_rad`) that a
/// heading difference causes at the image centre: f * tan(heading_diff), f = (width / 2) / tan(hfov / 2).
/// Sign convention (used throughout the project): positive shift = repeat image content lies to the RIGHT
/// of the teach content. heading_diff = repeat heading - teach heading; a robot yawed LEFT of the teach
/// heading (CCW, heading_diff > 0) sees the scene move right, i.e. a positive shift.
double heading_to_image_shift_px(double heading_diff_rad, double hfov_rad, int image_width);

}  // namespace dichflow::sim
