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
};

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

/// Streaming builder: push camera frames, get a J every tau frames (after the first frame).
/// Not thread-safe; use one builder per stream. Cost per 640x480 frame: one colour conversion plus one
/// table lookup per pixel (no per-pixel log); the downscale runs once per J.
class DifferenceImageBuilder {
 public:
  /// Throws ParameterError if params are invalid.
  explicit DifferenceImageBuilder(const DifferenceParams& params);

  /// Adds one camera frame (CV_8UC3 BGR, CV_8UC4 BGRA or CV_8UC1 gray). Returns the finished J when this frame
  /// completes one. Throws InputError on an empty frame, another type, or a size change mid-stream.
  std::optional<DifferenceImage> push(const cv::Mat& frame, std::uint64_t camera_frame, double stamp);

  /// Forget the stream (next push starts J index 0 again with a new first frame).
  void reset();

  const DifferenceParams& params() const { return params_; }
  /// Number of J's produced since construction or reset().
  std::uint64_t produced() const { return next_index_; }

 private:
  DifferenceParams params_;
  std::vector<std::uint8_t> table_;  // 256x256, row = previous luminance
  cv::Mat previous_;                 // luminance of the previous frame (camera or J resolution)
  cv::Mat spare_;                    // the luminance buffer before that, refilled by the next frame
  cv::Mat accumulated_;              // sum of the maps of the J in progress (zeroed in place after each J)
  int diffs_ = 0;                    // differences accumulated into accumulated_
  int levels_ = 1;
  cv::Size camera_size_;
  std::uint64_t next_index_ = 0;
  std::uint64_t first_frame_ = 0;
  double first_stamp_ = 0.0;
};

}  // namespace dich
