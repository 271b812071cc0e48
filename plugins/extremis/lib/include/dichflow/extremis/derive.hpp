// Derived teach/repeat pairs with exact ground truth from one real drive (a video or a record): the thesis'
// extremis idea (section 5.3) extended to motion. The teach is the source at a base step (every base_step-th
// source frame) seen through a centred crop window; the repeat is the same source, advanced along a speed
// profile and seen through a window that slides sideways by a known number of pixels. Every repeat frame is
// a real source frame (no blending), so its truth is exact:
//   teach frame  (teach camera frames, 0-based position in the teach record) = source frame / base_step,
//                fractional when the repeat shows a source frame between two teach frames;
//   shift        (camera pixels of the output, integer) positive = repeat content lies to the RIGHT of the
//                teach content, i.e. the repeat window sits that many pixels LEFT of the teach window
//                (the convention of plugins/dich/lib/include/dich/params.hpp, there in J pixels).
// Plain library code: no engine types; docs/accuracy.md states the conventions for the whole evaluation.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dichflow/extremis/extremis.hpp"

namespace dichflow::extremis {

// Speed of the repeat relative to the teach (1 = the teach's speed, 0 = standing still), per repeat frame.
// Text form: comma-separated segments, each
//   S        constant speed S until the end (last segment only),
//   S:N      constant speed S for N repeat frames,
//   A..B:N   a linear ramp from A to B over N repeat frames,
// and optionally the word `cycle` as the last item: the segments repeat for ever. Without `cycle`, the last
// segment's final speed holds after it. Examples: "2", "0.5..2:60,2", "1:40,0:50,cycle" (stop-and-go).
class SpeedProfile {
 public:
  struct Segment {
    double from = 1, to = 1;
    std::int64_t frames = 0;  // 0 = until the end
  };
  SpeedProfile() : segments_{Segment{}} {}
  static SpeedProfile parse(const std::string& text);  // throws ExtremisError naming the bad item
  // Speed between repeat frame r and r + 1 (the step that leads away from frame r).
  double speed(std::int64_t repeat_frame) const;
  const std::vector<Segment>& segments() const { return segments_; }
  bool cycles() const { return cycle_; }

 private:
  std::vector<Segment> segments_;
  bool cycle_ = false;
};

// Sideways drift of the repeat view in output camera pixels (+ = repeat content to the right):
// shift(r) = constant + amplitude * sin(2 pi r / period), rounded to whole pixels (the window moves by whole
// source pixels per output pixel, so the truth stays exact).
struct Drift {
  double constant_px = 0;
  double amplitude_px = 0;
  double period_frames = 200;  // repeat camera frames per cycle
  int shift_at(std::int64_t repeat_frame) const;
};

// Where the views come from in a source frame. The window is window_width x window_height source pixels,
// centred for the teach (x0 = centre_x0), and downscaled by an integer factor with area averaging; a shift of
// s output pixels moves the window by s * downscale source pixels to the left, so the repeat view equals the
// teach view moved s pixels to the right, pixel for pixel, wherever both see the same source columns.
struct ViewGeometry {
  int source_width = 0, source_height = 0;
  int downscale = 1;
  int window_width = 0, window_height = 0;  // multiples of downscale
  int centre_x0 = 0, y0 = 0;
  int out_width() const { return window_width / downscale; }
  int out_height() const { return window_height / downscale; }
  int max_shift_px() const { return centre_x0 / downscale; }  // largest |shift| that keeps the window inside
  // crop_fraction: window width / source width, in (0, 1]; the window keeps the full height.
  static ViewGeometry make(int source_width, int source_height, double crop_fraction, int downscale);
  cv::Rect window(int shift_px) const;  // throws ExtremisError when the window would leave the source
};

// The view of a source frame at a shift (output camera pixels). Same type as the source.
cv::Mat render_view(const cv::Mat& source, const ViewGeometry& geometry, int shift_px);

// One frame of a derived repeat and its exact truth.
struct RepeatFrame {
  std::int64_t repeat_frame = 0;  // 0-based position in the repeat record (= its camera frame number)
  std::int64_t source_frame = 0;  // the source frame it shows
  double teach_frame = 0;         // source_frame / base_step: the teach camera frame at the same place
  int shift_px = 0;               // output camera pixels, + = repeat content to the right of the teach content
  double speed = 1;               // the profile's speed leaving this frame
};

// Walks the source along a speed profile: position p_0 = start_teach_frame * base_step source frames,
// p_{r+1} = p_r + base_step * speed(r); repeat frame r shows source frame round(p_r) (halves up). Speed 1 thus
// advances base_step source frames per repeat frame (the teach's rate); with base_step 2, 0.5x shows every
// source frame and 2x every 4th.
class RepeatPlan {
 public:
  RepeatPlan(SpeedProfile speed, Drift drift, int base_step, double start_teach_frame = 0);
  RepeatFrame next();  // the next repeat frame (never ends: the caller stops at the end of the source)
  int base_step() const { return base_step_; }

 private:
  SpeedProfile speed_;
  Drift drift_;
  int base_step_;
  double position_;
  std::int64_t next_frame_ = 0;
};

// The teach: source frames 0, base_step, 2 base_step, ... as teach frames 0, 1, 2, ...
inline std::int64_t teach_source_frame(std::int64_t teach_frame, int base_step) { return teach_frame * base_step; }

// Sensor noise of a standing camera, in place: each channel of each pixel gets an independent, roughly
// Gaussian value (sum of two uniforms, triangular) of standard deviation sd grey levels, from the seed and the
// frame number (deterministic, SplitMix64), rounded and saturated. 8-bit images only; sd 0 = unchanged.
void add_sensor_noise(cv::Mat& image, double sd, std::uint64_t seed, std::int64_t frame);

// The ground-truth CSV (the ground-truth tool's format, which dich.report reads: teach_frame, repeat_frame,
// shift_px, image_width in camera frames and camera pixels), with the source frame and speed as extra columns.
std::string ground_truth_header();
std::string ground_truth_row(const RepeatFrame& frame, int image_width);

}  // namespace dichflow::extremis
