// Input degradations for the thesis' "extremis" experiments (section 5.3): contrast reduction (Eq. 5.1)
// and a centred occlusion band (5.3.2). Pure functions of their inputs and a seed: the same arguments give the
// same pixels on every platform (no std:: distributions, whose output differs between standard libraries).
#pragma once

#include <cstdint>
#include <stdexcept>

#include <opencv2/core/mat.hpp>

namespace dichflow::extremis {

class ExtremisError : public std::invalid_argument {
public:
  using std::invalid_argument::invalid_argument;
};

enum class ContrastMode {
  PerChannel,  // Eq. 5.1 on each channel with that channel's own mean (grey images: the plain formula)
  Luminance,   // Eq. 5.1 on Y of YCrCb only, chroma untouched (8-bit 3-channel BGR input only)
};

// I' = I - c (I - mean(I)), i.e. (1 - c) I + c mean(I): intensity variations around the mean compressed by
// the ratio c in [0, 1] (0 = unchanged, 1 = flat). Any depth / channel count (PerChannel); same type out;
// integer types rounded to nearest and saturated. The mean is taken over the whole image, in double.
cv::Mat reduce_contrast(const cv::Mat& image, double c, ContrastMode mode = ContrastMode::PerChannel);

// The occluded band: columns [x0, x0 + width) over the full height. width = round(w * image_width), and the
// band is centred: x0 = (image_width - width) / 2, rounded down.
struct Band {
  int x0 = 0;
  int width = 0;
};
Band occlusion_band(int image_width, double w);  // w in [0, 1]

enum class OcclusionNoise {
  Static,    // one random pattern for the whole record (default: the thesis speaks of "a random mask")
  PerFrame,  // a new pattern every frame (seed mixed with the frame index): the band flickers
};

// Fills the centred band of width w * image width with uniform random noise, each channel of each pixel
// drawn independently over the type's range (0..255 for 8-bit; 0..1 for float). Seeded and deterministic.
class Occluder {
public:
  Occluder(double w, std::uint64_t seed, OcclusionNoise noise = OcclusionNoise::Static);
  // Returns a copy of image with the band replaced; frame_index matters only for PerFrame noise.
  cv::Mat apply(const cv::Mat& image, std::int64_t frame_index = 0) const;
  // The noise that apply() puts into the band, band width x image height, of the image's type.
  cv::Mat pattern(cv::Size image_size, int type, std::int64_t frame_index = 0) const;
  double w() const { return w_; }

private:
  double w_;
  std::uint64_t seed_;
  OcclusionNoise noise_;
};

// Convenience for one image: Occluder(w, seed).apply(image).
cv::Mat occlude(const cv::Mat& image, double w, std::uint64_t seed);

// Brightness change (a darker or brighter repeat, like the simulator's light 0.8): I' = gain * I + offset,
// every channel, integer types rounded to nearest and saturated (cv::Mat::convertTo); same type out.
// gain >= 0 (1 and offset 0 = unchanged).
cv::Mat adjust_brightness(const cv::Mat& image, double gain, double offset = 0);

}  // namespace dichflow::extremis
