// Synthetic structured video for tests and benchmarks: a long textured scene (ellipses, polygons and bars of
// random grey levels, softly blurred) seen through a camera window that moves DOWN the scene (progress along
// the route) and may sit sideways (lateral offset = horizontal image shift). Deterministic for a seed.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core/mat.hpp>

#include "dich/teach_memory.hpp"

namespace dich {

class SyntheticScene {
 public:
  /// A scene for a camera of camera_width x camera_height, long enough for `length` pixels of travel.
  SyntheticScene(int camera_width, int camera_height, int length, std::uint64_t seed, int max_lateral = 64);
  /// The camera frame whose top row is scene row `travel` and which is offset `lateral` pixels: positive
  /// lateral moves the camera LEFT, so the content appears shifted RIGHT by `lateral` pixels.
  cv::Mat frame(int travel, int lateral = 0, double noise_sigma = 0.0, std::uint64_t noise_seed = 0) const;
  int length() const { return length_; }
  int camera_width() const { return w_; }
  int camera_height() const { return h_; }

 private:
  cv::Mat scene_;
  int w_, h_, length_, margin_;
};

/// A FrameSequence over a SyntheticScene: frame k at travel start + k*speed, fixed lateral offset, BGR.
class SyntheticSequence : public FrameSequence {
 public:
  SyntheticSequence(const SyntheticScene& scene, size_t frames, int start, int speed, int lateral = 0,
                    double noise_sigma = 0.0, std::uint64_t noise_seed = 0, std::string tag = "synthetic");
  size_t size() const override { return frames_; }
  cv::Mat frame(size_t i) const override;
  std::uint64_t frame_number(size_t i) const override { return i; }
  double stamp(size_t i) const override { return static_cast<double>(i) / 30.0; }
  std::string identity() const override;
  bool concurrent_frames() const override { return true; }

 private:
  const SyntheticScene& scene_;
  size_t frames_;
  int start_, speed_, lateral_;
  double noise_;
  std::uint64_t noise_seed_;
  std::string tag_;
};

}  // namespace dich
