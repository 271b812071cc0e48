#pragma once
// Reading routes and teach paths from text: waypoint lists for scripted drives, and teach poses from a CSV
// (a plain x,y,theta table or a teach record's frames.csv) for ground truth.

#include <cstdint>
#include <string>
#include <vector>

#include "sim/geometry.hpp"

namespace dichflow::sim {

/// "x1,y1; x2,y2; ..." (metres; spaces anywhere; a trailing ';' allowed). Throws std::invalid_argument
/// naming the offending item and its position, e.g. "waypoint 2 ('3,x'): 'x' is not a number".
std::vector<Vec2> parse_waypoints(const std::string& text);

/// Waypoints from a file. `.yaml` / `.yml`: a sequence of [x, y] pairs, or a mapping with key `waypoints`
/// holding one. Anything else is read as CSV: one "x,y" per line, '#' comments and blank lines ignored, an
/// optional first line "x,y" (header). Throws std::runtime_error with "file:line: message".
std::vector<Vec2> load_waypoints(const std::string& path);

struct TeachPoses {
  std::vector<std::int64_t> frames;  // the `frame` / `frame_number` column, or the row index when absent
  std::vector<Pose2D> poses;
  std::string columns;               // the column names used, e.g. "odom_x,odom_y,odom_theta"
};

/// Teach poses from a CSV with a header row. `path` may be the CSV itself or a teach record directory
/// (then its frames.csv). Which columns give the pose: `columns` = "plain" (x, y, theta), "true"
/// (true_x, ...), "gt" (gt_x, ...), "odom" (odom_x, ... as a record's frames.csv has) or "auto": the first of
/// those four present. theta in radians. Throws std::runtime_error ("file:line: message") for a missing
/// file, missing columns (listing the header), non-numeric cells or an empty table.
TeachPoses load_teach_poses(const std::string& path, const std::string& columns = "auto");

}  // namespace dichflow::sim
