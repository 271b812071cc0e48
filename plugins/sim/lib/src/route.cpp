#include "sim/route.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dichflow::sim {

PurePursuit::PurePursuit(std::vector<Vec2> waypoints, const PurePursuitConfig& cfg) : cfg_(cfg) {
  if (!(cfg.v > 0.0) || !(cfg.lookahead > 0.0) || !(cfg.max_omega > 0.0) || !(cfg.goal_tolerance > 0.0))
    throw std::invalid_argument("PurePursuit: v, lookahead, max_omega and goal_tolerance must be > 0");
  for (const Vec2& p : waypoints)
    if (pts_.empty() || norm(p - pts_.back()) > 1e-9) pts_.push_back(p);  // drop repeated points
  if (pts_.size() < 2) throw std::invalid_argument("PurePursuit: need at least 2 distinct waypoints");
  cum_.push_back(0.0);
  for (std::size_t i = 1; i < pts_.size(); ++i) cum_.push_back(cum_.back() + norm(pts_[i] - pts_[i - 1]));
}

Vec2 PurePursuit::point_at(double s) const {
  s = std::clamp(s, 0.0, cum_.back());
  const auto it = std::upper_bound(cum_.begin(), cum_.end(), s);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(it - cum_.begin()), pts_.size() - 1);
  const std::size_t a = i - 1;
  const double len = cum_[i] - cum_[a];
  return pts_[a] + ((s - cum_[a]) / len) * (pts_[i] - pts_[a]);
}

DriveCommand PurePursuit::update(const Pose2D& pose) {
  if (finished_) return {};
  const Vec2 p = pose.position();
  // Closest point, searching forward from the current segment over about two lookaheads of path.
  double best_d = std::numeric_limits<double>::infinity(), best_s = progress_, best_t = 0.0;
  std::size_t best_seg = seg_;
  for (std::size_t i = seg_; i + 1 < pts_.size(); ++i) {
    if (cum_[i] > progress_ + 2.0 * cfg_.lookahead + 1e-9 && i > seg_) break;
    const Vec2 e = pts_[i + 1] - pts_[i];
    const double len2 = dot(e, e);
    const double t = std::clamp(dot(p - pts_[i], e) / len2, 0.0, 1.0);
    const double d = norm(p - (pts_[i] + t * e));
    if (d < best_d) {
      best_d = d;
      best_seg = i;
      best_t = dot(p - pts_[i], e) / len2;  // unclamped, to detect passing the end
      best_s = cum_[i] + std::clamp(best_t, 0.0, 1.0) * std::sqrt(len2);
    }
  }
  seg_ = best_seg;
  progress_ = std::max(progress_, best_s);
  const bool past_end = seg_ + 2 == pts_.size() && best_t >= 1.0;
  if (norm(p - pts_.back()) < cfg_.goal_tolerance || past_end) {
    finished_ = true;
    return {};
  }
  // Target ahead; near the end, extend the last segment so the robot drives through the goal.
  const double s_target = progress_ + cfg_.lookahead;
  Vec2 target;
  if (s_target <= cum_.back()) {
    target = point_at(s_target);
  } else {
    const Vec2 e = pts_.back() - pts_[pts_.size() - 2];
    target = pts_.back() + ((s_target - cum_.back()) / norm(e)) * e;
  }
  const Vec2 q = target - p;
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double xr = c * q.x + s * q.y, yr = -s * q.x + c * q.y;  // target in the robot frame
  const double l2 = xr * xr + yr * yr;
  const double curvature = l2 > 1e-12 ? 2.0 * yr / l2 : 0.0;
  return {cfg_.v, std::clamp(cfg_.v * curvature, -cfg_.max_omega, cfg_.max_omega)};
}

CommandScript::CommandScript(std::vector<ScriptStep> steps) : steps_(std::move(steps)) {
  for (const ScriptStep& s : steps_) {
    if (!(s.duration >= 0.0) || !std::isfinite(s.duration) || !std::isfinite(s.v) || !std::isfinite(s.omega))
      throw std::invalid_argument("CommandScript: durations must be finite and >= 0, velocities finite");
    total_ += s.duration;
  }
}

DriveCommand CommandScript::at(double t) const {
  double t0 = 0.0;
  for (const ScriptStep& s : steps_) {
    if (t < t0 + s.duration) return {s.v, s.omega};
    t0 += s.duration;
  }
  return {};
}

TeachPath::TeachPath(std::vector<Pose2D> poses) : poses_(std::move(poses)) {
  if (poses_.empty()) throw std::invalid_argument("TeachPath: need at least one pose");
  cum_.push_back(0.0);
  for (std::size_t i = 1; i < poses_.size(); ++i)
    cum_.push_back(cum_.back() + norm(poses_[i].position() - poses_[i - 1].position()));
}

PathGroundTruth TeachPath::locate(const Pose2D& q, std::size_t first, std::size_t last) const {
  PathGroundTruth g;
  const Vec2 p = q.position();
  if (poses_.size() == 1) {
    const Pose2D& t = poses_[0];
    const Vec2 dir{std::cos(t.theta), std::sin(t.theta)};
    g.lateral_error = cross(dir, p - t.position());
    g.along_error = dot(dir, p - t.position());
    g.heading_error = wrap_angle(q.theta - t.theta);
    return g;
  }
  last = std::min(last, poses_.size() - 1);
  if (first >= last) throw std::invalid_argument("TeachPath::locate: empty segment range");
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = first; i < last; ++i) {
    const Vec2 a = poses_[i].position(), e = poses_[i + 1].position() - a;
    const double len2 = dot(e, e);
    const double t = len2 > 0 ? std::clamp(dot(p - a, e) / len2, 0.0, 1.0) : 0.0;
    const double d = norm(p - (a + t * e));
    if (d < best - 1e-12) {
      best = d;
      g.segment = i;
      g.fraction = t;
    }
  }
  const std::size_t i = g.segment;
  const Pose2D &A = poses_[i], &B = poses_[i + 1];
  const Vec2 e = B.position() - A.position();
  const double len = norm(e);
  // Path direction: the segment, or the recorded heading where the robot stood still.
  const Vec2 dir = len > 1e-12 ? (1.0 / len) * e : Vec2{std::cos(A.theta), std::sin(A.theta)};
  const Vec2 rel = p - A.position();
  g.lateral_error = cross(dir, rel);
  g.arc_length = cum_[i] + g.fraction * len;
  if (i == 0 && g.fraction == 0.0) g.along_error = std::min(0.0, dot(dir, rel));
  if (i + 2 == poses_.size() && g.fraction == 1.0) g.along_error = std::max(0.0, dot(dir, rel) - len);
  // Nearest teach pose by arc length; ties to the earlier one.
  g.nearest_index = (g.arc_length - cum_[i] <= cum_[i + 1] - g.arc_length) ? i : i + 1;
  const double teach_theta = A.theta + g.fraction * wrap_angle(B.theta - A.theta);
  g.heading_error = wrap_angle(q.theta - teach_theta);
  return g;
}

double heading_to_image_shift_px(double heading_diff_rad, double hfov_rad, int image_width) {
  if (!(hfov_rad > 0.0 && hfov_rad < std::numbers::pi) || image_width <= 0)
    throw std::invalid_argument("heading_to_image_shift_px: need 0 < hfov < pi and image_width > 0");
  const double f = 0.5 * image_width / std::tan(0.5 * hfov_rad);
  return f * std::tan(heading_diff_rad);
}

}  // namespace dichflow::sim
