#pragma once
// Simulated time. Nothing in the simulator sleeps: whoever drives the loop advances the clock.

#include <cstdint>
#include <stdexcept>

namespace dichflow::sim {

/// Frame-counting clock; now() = frame() * period(), computed from the count so it never accumulates
/// rounding error over long runs.
class SimClock {
 public:
  explicit SimClock(double period_s = 1.0 / 30.0) : period_(period_s) {
    if (!(period_s > 0.0)) throw std::invalid_argument("SimClock: period must be > 0 seconds");
  }
  double period() const { return period_; }
  std::int64_t frame() const { return frame_; }
  double now() const { return static_cast<double>(frame_) * period_; }
  /// Advances one frame and returns the new time.
  double tick() {
    ++frame_;
    return now();
  }
  void reset() { frame_ = 0; }

 private:
  double period_;
  std::int64_t frame_ = 0;
};

}  // namespace dichflow::sim
