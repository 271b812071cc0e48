// Offline evaluation of pairing against frame-range ground truth (e.g. /work/shared/data/corridor), reusable
// by tests, benchmarks and docs.
//
// Unit mapping: a repeat camera frame q is estimated by the repeat J whose frame span (first, last] contains
// it (the first frame of a stream has no J: it counts as not estimated). Its paired teach J_i is turned back
// into a teach camera frame by aligning the spans: first_i + round((q - first) * (last_i - first_i) /
// (last - first)); with tau = 1 that is simply J_i's last frame (FramePairing::ref_frame, for display). A frame
// is correct when the paired teach J's frame span [first_i, last_i] (tau+1 frames) intersects its ground-truth
// range; the fraction is over ALL ground-truth frames (not-estimated ones count as wrong). With tau = 1: repeat
// J_k = frames (k, k+1) estimates query frame k+1 (known when frame k+1 arrives, so the estimate is causal), and
// is correct when teach J_i = frames (i, i+1) has i or i+1 in the range.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dich/localizer.hpp"
#include "dich/params.hpp"
#include "dich/teach_memory.hpp"

namespace dich {

/// Frames of a folder (*.jpg, *.jpeg, *.png, sorted by name) as a FrameSequence; frame_number = position,
/// stamp = position / fps. Identity = folder path + names + sizes + modification times.
class ImageFolderSequence : public FrameSequence {
 public:
  explicit ImageFolderSequence(const std::string& folder, double fps = 1.0);
  size_t size() const override { return files_.size(); }
  cv::Mat frame(size_t i) const override;
  std::uint64_t frame_number(size_t i) const override { return i; }
  double stamp(size_t i) const override { return static_cast<double>(i) / fps_; }
  std::string identity() const override { return identity_; }
  bool concurrent_frames() const override { return true; }

 private:
  std::vector<std::string> files_;
  double fps_;
  std::string identity_;
};

struct GroundTruthRange {
  std::uint64_t query_frame = 0;
  std::uint64_t first_ref_frame = 0;  ///< inclusive
  std::uint64_t last_ref_frame = 0;   ///< inclusive
};

/// Reads "query_index,first_ref_index,last_ref_index" lines (a header line is skipped). Throws InputError.
std::vector<GroundTruthRange> load_ground_truth_csv(const std::string& path);

struct FramePairing {
  std::uint64_t query_frame = 0;
  bool estimated = false;
  std::int64_t ref_frame = -1;
  bool correct = false;
  PairingStatus status = PairingStatus::searching;
};

struct PairingEvaluation {
  size_t frames = 0;     ///< ground-truth frames
  size_t estimated = 0;  ///< frames with a pairing
  size_t correct = 0;
  double fraction = 0.0;  ///< correct / frames
  double seconds = 0.0;   ///< wall time of teach memory + localization
  std::vector<FramePairing> per_frame;
};

/// Runs DifferenceImageBuilder + Localizer over the repeat sequence against the teach sequence.
PairingEvaluation evaluate_pairing(const FrameSequence& teach, const FrameSequence& repeat,
                                   const std::vector<GroundTruthRange>& truth, const DifferenceParams& difference,
                                   const LocalizerParams& params, const TeachMemoryOptions& memory = {});

/// Baseline: each repeat J paired with argmax_i S(i, j) over the whole teach record (no sequence).
PairingEvaluation evaluate_single_image(const FrameSequence& teach, const FrameSequence& repeat,
                                        const std::vector<GroundTruthRange>& truth,
                                        const DifferenceParams& difference, const LocalizerParams& params);

/// One repeat difference image as the tracking metrics see it (docs/accuracy.md, "Metrics").
struct ImageOutcome {
  bool has_truth = false;     ///< the ground truth covers this image
  bool localized = false;     ///< the pairing gave a teach image
  double error_frames = 0.0;  ///< pairing error in teach camera frames (meaningful when both are true)
  bool guess = false;         ///< localized by the global search's unconfirmed best candidate
};

/// Tracking metrics over a repeat, images in repeat order. An image is *right* when it has truth, is
/// localized and |error_frames| <= tolerance; an image with truth that is not localized is wrong.
struct TrackingMetrics {
  std::size_t images = 0;      ///< all difference images
  std::size_t with_truth = 0;  ///< images with truth
  std::size_t right = 0;
  double fraction = NAN;       ///< right / with_truth (unlocalized images count as wrong)
  double error_mae = NAN;      ///< mean |error_frames| over localized images with truth
  double error_max = NAN;
  /// 1-based position (among all difference images) of the first localized image that is not a guess (a
  /// confirmed place) / of the first right one (guess or not); 0 = never. "Localized by the 3rd image" is
  /// first_localized <= 3. `guesses`: localized images that were guesses.
  std::size_t first_localized = 0, first_right = 0, guesses = 0;
  /// Recovery: after the first localized image, an episode starts at a wrong image (with truth) that follows
  /// a right one, or at the first localized image if that is wrong (a lock onto a wrong place); it lasts
  /// until the next right image. Its length counts the images with truth from its start up to (not
  /// including) that right image, i.e. "images until within tolerance again". An episode still open at the
  /// end is counted with its length so far and sets `unrecovered`.
  std::size_t episodes = 0, recover_max = 0;
  double recover_mean = NAN;
  bool unrecovered = false;
};
TrackingMetrics tracking_metrics(const std::vector<ImageOutcome>& images, double tolerance_frames);

}  // namespace dich
