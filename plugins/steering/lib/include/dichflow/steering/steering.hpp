// DICH steering (thesis section 3.4, Eq. 3.18-3.21) and the teach-replay variant.
//
// Shift sign convention (the one place it is fixed for steering):
//   positive h  = the repeat image content lies to the RIGHT of the teach content (pixels of the 256-wide
//                 difference image) -> the robot is yawed LEFT of the teach heading -> turn right, i.e.
//                 NEGATIVE omega.
// Angular velocity follows the usual right-handed convention: positive omega turns the robot left
// (counter-clockwise seen from above), as in YP-Spur.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace dichflow::steering {

/// Bad parameters or bad input values (negative index, non-finite shift, ...).
class SteeringError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A velocity command: linear v [m/s], angular omega [rad/s] (positive = turn left).
struct Twist {
  double v = 0.0;
  double omega = 0.0;
  friend bool operator==(const Twist&, const Twist&) = default;
};

/// Wheel surface speeds of a differential drive [m/s].
struct WheelSpeeds {
  double left = 0.0;
  double right = 0.0;
};

/// Eq. 3.18-3.19 inverted: v_R = v + omega*l/2, v_L = v - omega*l/2. Throws if wheel_distance <= 0.
WheelSpeeds wheel_speeds(const Twist& cmd, double wheel_distance);
/// Eq. 3.18-3.19: v = (v_R + v_L)/2, omega = (v_R - v_L)/l. Throws if wheel_distance <= 0.
Twist twist_from_wheels(const WheelSpeeds& wheels, double wheel_distance);

/// The shift at the peak of a shift likelihood vector (Eq. 3.16's summed s-bar: likelihood[k] is for
/// h = k - max_shift, size 2 * max_shift + 1): the argmax over |h| <= search (0 = the whole vector), refined by
/// the weighted mean of max(s, 0) over argmax +- refine. Unlike Eq. 3.17's window around the PREVIOUS estimate,
/// it cannot stay on a local maximum near an old value while the robot turns away (closed loop: the robot then
/// keeps turning the wrong way). Returns nullopt when the vector has no positive value in the search range.
/// Throws SteeringError for a size that does not match max_shift or negative search/refine.
std::optional<double> likelihood_peak(const std::vector<float>& likelihood, int max_shift, int search, int refine);

/// Eq. 3.21 with a dead zone: -1 if h > h_dead, +1 if h < -h_dead, 0 otherwise (h_dead >= 0).
int steering_direction(double shift_px, double dead_zone_px);
/// Eq. 3.20: omega = d * omega0.
double thesis_omega(double shift_px, double omega0, double dead_zone_px);

enum class Mode {
  Thesis,       ///< constant v, omega = -sign(h) * omega0 (Eq. 3.20-3.21) with a dead zone
  TeachReplay,  ///< the teach record's own (v, omega) at the paired teach image + a shift correction
};

enum class Correction {
  Sign,          ///< correction = -sign(h) * omega0 (the thesis rule), 0 inside the dead zone
  Proportional,  ///< correction = -k * h, 0 inside the dead zone
};

struct SteeringParams {
  Mode mode = Mode::Thesis;
  double v = 0.3;              ///< [m/s] constant linear velocity of the thesis mode (Table 5.1)
  double omega0 = 0.1;         ///< [rad/s] thesis omega (Table 5.1); also the Sign correction magnitude
  double dead_zone_px = 2.0;   ///< |h| <= this -> no turn / no correction (the thesis had none: set 0)
  Correction correction = Correction::Sign;  ///< TeachReplay only
  double gain = 0.01;          ///< [rad/s per pixel] Proportional correction gain (TeachReplay only)
  /// TeachReplay only: apply the correction only where the recorded omega is ~0 (|omega| <= straight_eps),
  /// which is what the thesis author's 2016 code did. Default off: correct everywhere.
  bool correct_only_when_straight = false;
  double straight_eps = 1e-3;  ///< [rad/s]
  double max_omega = 0.0;      ///< [rad/s] clamp |omega| of the output; 0 = no clamp
  /// Stop for good (latched) once the paired teach index >= last index - end_margin.
  std::size_t end_margin = 3;
  /// [s] must be > 0. Stop when no usable estimate (none, or one flagged lost) arrived for longer than this;
  /// until then keep the last driving command, since the localizer extrapolates its trend through short
  /// losses and stopping at once would blind it (a still camera sees no difference images).
  double lost_timeout_s = 1.0;
  /// [s] Before the first usable estimate, drive straight at v for at most this long: difference images
  /// need motion, so a robot waiting stopped for its first estimate would wait for ever. 0 = wait stopped.
  double startup_s = 3.0;
};

/// One localization result for one repeat image.
struct Estimate {
  double time_s = 0.0;         ///< monotonic time of the estimate [s]
  long teach_index = 0;        ///< paired teach image p(j) (0-based index into the teach record)
  double shift_px = 0.0;       ///< h_j, sign convention above
  bool lost = false;           ///< the localizer says it is lost (e.g. failed trend fit)
  /// TeachReplay: the teach run's command at the paired image, when the localizer provides it (it then
  /// takes precedence over the teach_commands given at construction).
  std::optional<Twist> teach_command;
};

enum class Reason {
  Steer,        ///< driving; omega from the rule
  DeadZone,     ///< driving; |h| inside the dead zone, no turn / no correction
  ReplayOnly,   ///< driving; teach command replayed uncorrected (correct_only_when_straight on a turn)
  EndOfRoute,   ///< stopped: the paired teach index reached the end of the route (latched)
  Lost,         ///< stopped: the estimates carried the lost flag for longer than lost_timeout_s
  Coasting,     ///< driving; lost for less than lost_timeout_s: the last driving command is kept
  Startup,      ///< driving straight at v: no usable estimate yet, within startup_s
  Timeout,      ///< stopped: no estimate for longer than lost_timeout_s
  NoEstimate,   ///< stopped: no estimate yet
};
std::string to_string(Reason r);

struct Decision {
  Twist cmd;
  Reason reason = Reason::NoEstimate;
  bool stopped() const { return reason == Reason::EndOfRoute || reason == Reason::Lost ||
                                reason == Reason::Timeout || reason == Reason::NoEstimate; }
};

/// Stateful steering: feed it estimates (update) and call tick() periodically for the timeout rule.
/// Not thread-safe; one instance per repeat run.
class Steering {
 public:
  /// teach_count: number of images in the teach record (> 0). teach_commands: the recorded (v, omega) per
  /// teach image (size == teach_count) in TeachReplay mode, or empty when every estimate carries its
  /// teach_command; ignored in Thesis mode.
  Steering(SteeringParams params, std::size_t teach_count, std::vector<Twist> teach_commands = {});

  /// Decide the command for a new estimate. Throws SteeringError for a negative index or non-finite
  /// shift/time. A teach index past the end of the record counts as end of route.
  Decision update(const Estimate& e);
  /// The command to send now (at time now_s) given the last decision and the timeout and startup rules.
  Decision tick(double now_s);

  bool finished() const { return finished_; }
  const SteeringParams& params() const { return params_; }

 private:
  Twist clamp(Twist t) const;
  Decision decide(const Estimate& e, std::size_t index) const;  // the steering rule for a usable estimate

  SteeringParams params_;
  std::size_t teach_count_;
  std::vector<Twist> teach_commands_;
  bool finished_ = false;
  std::optional<double> last_time_;   // newest estimate, usable or not
  std::optional<double> last_good_;   // newest usable estimate
  std::optional<double> first_time_;  // first update or tick: start of the startup window
  Decision last_;
  Decision last_driving_;
};

}  // namespace dichflow::steering
