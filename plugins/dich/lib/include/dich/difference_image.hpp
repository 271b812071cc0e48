// Difference images (thesis section 3.1, Eq. 3.1-3.3, luminance Eq. B.3).
//
// Indexing (non-overlapping accumulation): J_k sums the tau thresholded maps K of the consecutive camera-frame
// pairs (tau*k, tau*k+1) ... (tau*k+tau-1, tau*k+tau), i.e. tau+1 frames; frame tau*k+tau is shared as the
// first frame of J_{k+1}. Frames are counted in push order; the camera frame numbers and stamps the caller
// passes are carried through unchanged.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dich/params.hpp"

namespace dich {

/// One difference image J with where it came from.
struct DifferenceImage {
  cv::Mat image;                   ///< CV_8U, height x width (192x256 by default); counts of changes.
  std::uint64_t index = 0;         ///< k: position in its sequence of J's.
  std::uint64_t first_frame = 0;   ///< camera frame number of the first of its tau+1 frames.
  std::uint64_t last_frame = 0;    ///< camera frame number of the last of its tau+1 frames.
  double first_stamp = 0.0;        ///< timestamp of first_frame (seconds, caller's clock).
  double last_stamp = 0.0;         ///< timestamp of last_frame.
  /// Appearance of last_frame: its luminance area-averaged to kAppearanceWidth x kAppearanceHeight (CV_8UC1),
  /// for the global search. Empty when not known (a J made by hand): the search then uses J alone.
  cv::Mat appearance;
  /// Luminance mean and standard deviation (grey levels) of last_frame at camera resolution, as it entered the
  /// differencing (after DifferenceParams::contrast_sd, before any contrast match): the teach memory's contrast
  /// statistic (relative_contrast(), TeachMemory::contrast()). sd 0 = not known (a J made by hand).
  double luminance_mean = 0.0;
  double luminance_sd = 0.0;
};

/// The contrast the log ratio of Eq. 3.1 sees: sd / (mean + log_offset) of a frame's luminance. A gain (a darker
/// or brighter image) leaves it as it is, as it leaves the log ratio; Eq. 5.1 lowers it by the factor 1 - c.
/// 0 when nothing is known (sd <= 0) or the frame is black (mean + log_offset < 1).
double relative_contrast(double mean, double sd, double log_offset);

/// The appearance thumbnail of a luminance (or BGR) frame, as DifferenceImage::appearance.
cv::Mat appearance_thumbnail(const cv::Mat& frame);
/// A thumbnail as kAppearanceWidth x kAppearanceHeight floats standardised to mean 0, sd 1 (all 0 when the
/// thumbnail is empty or flat: no evidence), row-major, into out.
void appearance_descriptor(const cv::Mat& thumbnail, float* out);

/// Luminance of an 8-bit BGR, BGRA or gray image per Eq. B.3 (0.299 R + 0.587 G + 0.114 B, OpenCV's
/// 14-bit fixed-point rounding: within 1 grey level of the exact formula). Throws InputError otherwise.
cv::Mat luminance(const cv::Mat& frame);
/// The same into `out`, reusing its buffer when it has the right size (always a copy, never aliases frame).
void luminance_into(const cv::Mat& frame, cv::Mat& out);

/// The 256x256 threshold table T[previous][current] in {0, 1} of Eq. 3.1-3.2 for these parameters.
std::vector<std::uint8_t> threshold_table(const DifferenceParams& params);

/// The per-J-cell gain of ThresholdAt::camera_area_sum for a camera of this size (see area_levels).
int area_levels_for(const DifferenceParams& params, int camera_width, int camera_height);

/// Area-sum downscale used by camera_area_sum: out[r][c] = round(levels * sum_px A[px] * overlap(px, cell) /
/// cell_area), computed exactly in integers (round half up), saturated to 255. A is CV_8U (sum of maps).
cv::Mat area_sum_downscale(const cv::Mat& accumulated, int width, int height, int levels);

/// The relative contrast match's decision (ContrastMatchParams): fed each repeat frame's relative_contrast(), it
/// says by how much the frames of the next difference image are to be stretched. Plain state, no images.
class ContrastMatcher {
 public:
  /// teach_contrast: the teach's (TeachMemory::contrast()); 0 or less = not known, and the match never acts.
  /// Throws ParameterError if params are invalid.
  ContrastMatcher(const ContrastMatchParams& params, double teach_contrast);
  /// Adds one repeat frame's relative contrast to the window of the last params.frames (0 = a flat or black frame).
  void observe(double frame_contrast);
  /// The median relative contrast of the frames in the window (0 before the first).
  double repeat_contrast() const;
  /// 1 while the repeat is not clearly of lower contrast (repeat_contrast() >= ratio x the teach's, or nothing
  /// known, or disabled); else min(teach's / repeat_contrast(), max_gain).
  double gain() const;
  double teach_contrast() const { return teach_; }
  const ContrastMatchParams& params() const { return params_; }
  void reset();

 private:
  ContrastMatchParams params_;
  double teach_ = 0.0;
  std::vector<double> window_;  // ring of the last params_.frames contrasts
  size_t next_ = 0;
};

/// Stretches an 8-bit luminance image about its own mean: v' = mean + (v - mean) * gain, rounded and clamped
/// (a 256-entry table). gain 1 leaves every pixel as it is. In place when out is lum.
void stretch_contrast(const cv::Mat& lum, double gain, cv::Mat& out);

/// Streaming builder: push camera frames, get a J every tau frames (after the first frame).
/// Not thread-safe; use one builder per stream. Cost per 640x480 frame: one colour conversion plus one
/// table lookup per pixel (no per-pixel log; 64 pixels at a time with AVX-512 VBMI); the downscale runs once per J.
class DifferenceImageBuilder {
 public:
  /// Throws ParameterError if params are invalid.
  explicit DifferenceImageBuilder(const DifferenceParams& params);

  /// Adds one camera frame (CV_8UC3 BGR, CV_8UC4 BGRA or CV_8UC1 gray). Returns the finished J when this frame
  /// completes one. Throws InputError on an empty frame, another type, or a size change mid-stream.
  std::optional<DifferenceImage> push(const cv::Mat& frame, std::uint64_t camera_frame, double stamp);

  /// Forget the stream (next push starts J index 0 again with a new first frame; the contrast match's window too).
  void reset();

  /// Repeat side: match each difference image's frames to the teach's contrast (ContrastMatchParams;
  /// teach_contrast = TeachMemory::contrast()). The gain is decided once per J, when its first difference is made, and all of its
  /// tau+1 frames are stretched by it (the shared first frame is stretched again from its own luminance when the
  /// gain changed), so a J never mixes two gains. Throws ParameterError if params are invalid.
  void match_contrast(const ContrastMatchParams& params, double teach_contrast);
  /// The contrast match, when set (nullptr otherwise).
  const ContrastMatcher* contrast_matcher() const { return matcher_ ? &*matcher_ : nullptr; }
  /// The gain the J in progress (or the last one) is stretched by: 1 = the frames as they are.
  double contrast_gain() const { return gain_; }

  const DifferenceParams& params() const { return params_; }
  /// Number of J's produced since construction or reset().
  std::uint64_t produced() const { return next_index_; }

 private:
  cv::Mat prepare(cv::Mat lum) const;  // the pre-blur and J-resolution downscale of a luminance frame

  DifferenceParams params_;
  std::vector<std::uint8_t> table_;  // 256x256, row = previous luminance
  // The table as ranges: per previous luminance p the current luminances that are unchanged, [lo[p], hi[p]]
  // (lo = first 256 bytes, hi = the next 256), which SIMD code can look up; empty if the table is not of that form.
  std::vector<std::uint8_t> unchanged_range_;
  cv::Mat previous_;                 // luminance of the previous frame (camera or J resolution)
  cv::Mat spare_;                    // the luminance buffer before that, refilled by the next frame
  cv::Mat accumulated_;              // sum of the maps of the J in progress (zeroed in place after each J)
  std::optional<ContrastMatcher> matcher_;
  double gain_ = 1.0;                // contrast match gain of the J in progress
  cv::Mat raw_previous_;             // contrast match: the first frame of the J in progress before stretching
  cv::Mat raw_spare_;
  int diffs_ = 0;                    // differences accumulated into accumulated_
  int levels_ = 1;
  cv::Size camera_size_;
  std::uint64_t next_index_ = 0;
  std::uint64_t first_frame_ = 0;
  double first_stamp_ = 0.0;
};

}  // namespace dich
