#include "dichflow/steering/steering.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace dichflow::steering {

namespace {

void require_wheel_distance(double l) {
  if (!(l > 0.0) || !std::isfinite(l))
    throw SteeringError("wheel distance must be a positive finite number of metres, got " +
                        std::to_string(l));
}

void require(bool ok, const std::string& what) {
  if (!ok) throw SteeringError("steering parameter " + what);
}

}  // namespace

WheelSpeeds wheel_speeds(const Twist& cmd, double wheel_distance) {
  require_wheel_distance(wheel_distance);
  const double half = 0.5 * cmd.omega * wheel_distance;
  return WheelSpeeds{cmd.v - half, cmd.v + half};
}

Twist twist_from_wheels(const WheelSpeeds& wheels, double wheel_distance) {
  require_wheel_distance(wheel_distance);
  return Twist{0.5 * (wheels.right + wheels.left), (wheels.right - wheels.left) / wheel_distance};
}

std::optional<double> likelihood_peak(const std::vector<float>& s, int max_shift, int search, int refine) {
  if (max_shift < 0 || s.size() != static_cast<std::size_t>(2 * max_shift + 1))
    throw SteeringError("likelihood_peak: a likelihood vector for max_shift " + std::to_string(max_shift) + " has " +
                        std::to_string(2L * max_shift + 1) + " entries, got " + std::to_string(s.size()));
  if (search < 0 || refine < 0) throw SteeringError("likelihood_peak: search and refine must be >= 0");
  const int lim = search > 0 ? std::min(search, max_shift) : max_shift;
  int best = 0;
  float best_v = 0.0f;
  bool any = false;
  for (int h = -lim; h <= lim; ++h) {
    const float v = s[static_cast<std::size_t>(h + max_shift)];
    // Ties go to the smaller |h|: a flat top stays near the middle, not at the left end.
    if (v > 0.0f && (!any || v > best_v || (v == best_v && std::abs(h) < std::abs(best)))) {
      best = h;
      best_v = v;
      any = true;
    }
  }
  if (!any) return std::nullopt;
  double sw = 0.0, swh = 0.0;
  for (int h = std::max(-lim, best - refine); h <= std::min(lim, best + refine); ++h) {
    const double w = std::max(0.0f, s[static_cast<std::size_t>(h + max_shift)]);
    sw += w;
    swh += w * h;
  }
  return swh / sw;  // sw >= best_v > 0
}

int steering_direction(double shift_px, double dead_zone_px) {
  if (shift_px > dead_zone_px) return -1;
  if (shift_px < -dead_zone_px) return 1;
  return 0;
}

double thesis_omega(double shift_px, double omega0, double dead_zone_px) {
  return steering_direction(shift_px, dead_zone_px) * omega0;
}

std::string to_string(Reason r) {
  switch (r) {
    case Reason::Steer: return "steer";
    case Reason::DeadZone: return "dead_zone";
    case Reason::ReplayOnly: return "replay_only";
    case Reason::EndOfRoute: return "end_of_route";
    case Reason::Lost: return "lost";
    case Reason::Timeout: return "timeout";
    case Reason::Coasting: return "coasting";
    case Reason::Startup: return "startup";
    case Reason::NoEstimate: return "no_estimate";
  }
  return "unknown";
}

Steering::Steering(SteeringParams params, std::size_t teach_count, std::vector<Twist> teach_commands)
    : params_(params), teach_count_(teach_count), teach_commands_(std::move(teach_commands)) {
  require(teach_count_ > 0, "teach_count must be > 0 (empty teach record)");
  require(std::isfinite(params_.v), "v must be finite");
  require(std::isfinite(params_.omega0) && params_.omega0 >= 0.0, "omega0 must be finite and >= 0");
  require(std::isfinite(params_.dead_zone_px) && params_.dead_zone_px >= 0.0,
          "dead_zone_px must be finite and >= 0");
  require(std::isfinite(params_.gain) && params_.gain >= 0.0, "gain must be finite and >= 0");
  require(std::isfinite(params_.max_omega) && params_.max_omega >= 0.0,
          "max_omega must be finite and >= 0 (0 = no clamp)");
  require(std::isfinite(params_.lost_timeout_s) && params_.lost_timeout_s > 0.0,
          "lost_timeout_s must be > 0");
  require(std::isfinite(params_.startup_s) && params_.startup_s >= 0.0, "startup_s must be >= 0");
  require(params_.straight_eps >= 0.0, "straight_eps must be >= 0");
  if (params_.mode == Mode::TeachReplay && !teach_commands_.empty()) {
    require(teach_commands_.size() == teach_count_,
            "teach_commands must hold one (v, omega) per teach image in teach-replay mode: got " +
                std::to_string(teach_commands_.size()) + " commands for " + std::to_string(teach_count_) +
                " teach images");
    for (std::size_t i = 0; i < teach_commands_.size(); ++i)
      require(std::isfinite(teach_commands_[i].v) && std::isfinite(teach_commands_[i].omega),
              "teach command " + std::to_string(i) + " is not finite");
  }
}

Twist Steering::clamp(Twist t) const {
  if (params_.max_omega > 0.0) t.omega = std::clamp(t.omega, -params_.max_omega, params_.max_omega);
  return t;
}

Decision Steering::update(const Estimate& e) {
  if (e.teach_index < 0)
    throw SteeringError("estimate teach_index must be >= 0, got " + std::to_string(e.teach_index));
  if (!std::isfinite(e.shift_px) || !std::isfinite(e.time_s))
    throw SteeringError("estimate shift_px and time_s must be finite");
  last_time_ = e.time_s;
  if (!first_time_) first_time_ = e.time_s;

  // End of route is latched: pairing jitter near the end must not restart the robot.
  const auto index = static_cast<std::size_t>(e.teach_index);
  const std::size_t last_index = teach_count_ - 1;
  const std::size_t end_from = last_index > params_.end_margin ? last_index - params_.end_margin : 0;
  if (finished_ || index >= end_from) {
    finished_ = true;
    return last_ = Decision{Twist{}, Reason::EndOfRoute};
  }
  // Lost is not latched: the localizer may recover and the robot continues. Short losses coast on the last
  // driving command; before any usable estimate the startup rule applies.
  if (e.lost) {
    if (!last_good_) {
      if (params_.startup_s > 0.0 && e.time_s - *first_time_ <= params_.startup_s)
        return last_ = Decision{Twist{params_.v, 0.0}, Reason::Startup};
      return last_ = Decision{Twist{}, Reason::Lost};
    }
    if (e.time_s - *last_good_ <= params_.lost_timeout_s && !last_driving_.stopped())
      return last_ = Decision{last_driving_.cmd, Reason::Coasting};
    return last_ = Decision{Twist{}, Reason::Lost};
  }
  last_good_ = e.time_s;
  last_ = decide(e, index);
  last_driving_ = last_;
  return last_;
}

Decision Steering::decide(const Estimate& e, std::size_t index) const {

  const int d = steering_direction(e.shift_px, params_.dead_zone_px);
  if (params_.mode == Mode::Thesis) {
    return Decision{clamp(Twist{params_.v, d * params_.omega0}), d == 0 ? Reason::DeadZone : Reason::Steer};
  }

  if (!e.teach_command && teach_commands_.empty())
    throw SteeringError("teach-replay mode needs the teach run's command at teach image " + std::to_string(index) +
                        ": the estimate carries none and no teach_commands were given");
  const Twist teach = e.teach_command ? *e.teach_command : teach_commands_[index];
  const bool may_correct =
      !params_.correct_only_when_straight || std::abs(teach.omega) <= params_.straight_eps;
  if (d == 0) return Decision{clamp(teach), Reason::DeadZone};
  if (!may_correct) return Decision{clamp(teach), Reason::ReplayOnly};
  const double correction =
      params_.correction == Correction::Sign ? d * params_.omega0 : -params_.gain * e.shift_px;
  return Decision{clamp(Twist{teach.v, teach.omega + correction}), Reason::Steer};
}

Decision Steering::tick(double now_s) {
  if (!first_time_) first_time_ = now_s;
  if (!last_time_ || !last_good_) {
    if (last_time_ && last_.reason == Reason::Lost) return last_;
    if (params_.startup_s > 0.0 && now_s - *first_time_ <= params_.startup_s) return Decision{Twist{params_.v, 0.0}, Reason::Startup};
    return Decision{Twist{}, last_time_ ? Reason::Lost : Reason::NoEstimate};
  }
  if (last_.reason == Reason::EndOfRoute || last_.reason == Reason::Lost) return last_;
  if (now_s - *last_time_ > params_.lost_timeout_s) return Decision{Twist{}, Reason::Timeout};
  return last_;
}

}  // namespace dichflow::steering
