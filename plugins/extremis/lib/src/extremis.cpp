#include "dichflow/extremis/extremis.hpp"

#include "splitmix64.hpp"

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace dichflow::extremis {

namespace {

void check_fraction(double value, const char* name, const char* where) {
  if (!(value >= 0.0 && value <= 1.0)) {
    throw ExtremisError(std::string(where) + ": " + name + " = " + std::to_string(value) + " is outside [0, 1]");
  }
}

using detail::SplitMix64;

// Eq. 5.1 on one single-channel plane, in place, literally v' = v - c (v - mean) in double; integer types
// rounded half away from zero (std::lround) and saturated. Written out rather than convertTo(), which works
// in single precision for 8-bit data and would round ties differently from the formula.
template <typename T>
void compress_plane_as(cv::Mat& plane, double c, double mean) {
  for (int y = 0; y < plane.rows; ++y) {
    T* row = plane.ptr<T>(y);
    for (int x = 0; x < plane.cols; ++x) {
      const double v = static_cast<double>(row[x]);
      const double out = v - c * (v - mean);
      if constexpr (std::is_integral_v<T>) {
        row[x] = cv::saturate_cast<T>(std::lround(out));
      } else {
        row[x] = static_cast<T>(out);
      }
    }
  }
}

void compress_plane(cv::Mat& plane, double c) {
  const double mean = cv::mean(plane)[0];
  switch (plane.depth()) {
    case CV_8U: compress_plane_as<std::uint8_t>(plane, c, mean); break;
    case CV_8S: compress_plane_as<std::int8_t>(plane, c, mean); break;
    case CV_16U: compress_plane_as<std::uint16_t>(plane, c, mean); break;
    case CV_16S: compress_plane_as<std::int16_t>(plane, c, mean); break;
    case CV_32S: compress_plane_as<std::int32_t>(plane, c, mean); break;
    case CV_32F: compress_plane_as<float>(plane, c, mean); break;
    case CV_64F: compress_plane_as<double>(plane, c, mean); break;
    default: throw ExtremisError("reduce_contrast: unsupported pixel depth " + std::to_string(plane.depth()));
  }
}

}  // namespace

cv::Mat reduce_contrast(const cv::Mat& image, double c, ContrastMode mode) {
  check_fraction(c, "c", "reduce_contrast");
  if (image.empty()) throw ExtremisError("reduce_contrast: empty image");
  if (mode == ContrastMode::Luminance) {
    if (image.type() != CV_8UC3) throw ExtremisError("reduce_contrast: Luminance mode needs an 8-bit BGR image");
    cv::Mat ycrcb;
    cv::cvtColor(image, ycrcb, cv::COLOR_BGR2YCrCb);
    std::vector<cv::Mat> planes;
    cv::split(ycrcb, planes);
    compress_plane(planes[0], c);
    cv::merge(planes, ycrcb);
    cv::Mat out;
    cv::cvtColor(ycrcb, out, cv::COLOR_YCrCb2BGR);
    return out;
  }
  std::vector<cv::Mat> planes;
  cv::split(image, planes);
  for (auto& plane : planes) compress_plane(plane, c);
  cv::Mat out;
  cv::merge(planes, out);
  return out;
}

Band occlusion_band(int image_width, double w) {
  check_fraction(w, "w", "occlusion_band");
  if (image_width < 0) throw ExtremisError("occlusion_band: negative image width");
  Band band;
  band.width = static_cast<int>(std::lround(w * image_width));
  band.x0 = (image_width - band.width) / 2;
  return band;
}

Occluder::Occluder(double w, std::uint64_t seed, OcclusionNoise noise) : w_(w), seed_(seed), noise_(noise) {
  check_fraction(w, "w", "Occluder");
}

cv::Mat Occluder::pattern(cv::Size image_size, int type, std::int64_t frame_index) const {
  const Band band = occlusion_band(image_size.width, w_);
  cv::Mat out(image_size.height, band.width, type);
  std::uint64_t seed = seed_;
  if (noise_ == OcclusionNoise::PerFrame) {
    SplitMix64 mix{seed ^ (static_cast<std::uint64_t>(frame_index) * 0xD1B54A32D192ED03ull)};
    seed = mix.next();
  }
  SplitMix64 rng{seed};
  const int depth = CV_MAT_DEPTH(type);
  const std::size_t count = out.total() * static_cast<std::size_t>(out.channels());
  auto fill = [&](auto* p, auto convert) {
    for (std::size_t i = 0; i < count; ++i) p[i] = convert(rng.next());
  };
  // Top bits of each draw: uniform over the type's range.
  switch (depth) {
    case CV_8U: fill(out.ptr<std::uint8_t>(), [](std::uint64_t r) { return static_cast<std::uint8_t>(r >> 56); }); break;
    case CV_8S: fill(out.ptr<std::int8_t>(), [](std::uint64_t r) { return static_cast<std::int8_t>(static_cast<int>(r >> 56) - 128); }); break;
    case CV_16U: fill(out.ptr<std::uint16_t>(), [](std::uint64_t r) { return static_cast<std::uint16_t>(r >> 48); }); break;
    case CV_16S: fill(out.ptr<std::int16_t>(), [](std::uint64_t r) { return static_cast<std::int16_t>(static_cast<int>(r >> 48) - 32768); }); break;
    case CV_32F: fill(out.ptr<float>(), [](std::uint64_t r) { return static_cast<float>(static_cast<double>(r >> 40) / 16777216.0); }); break;
    case CV_64F: fill(out.ptr<double>(), [](std::uint64_t r) { return static_cast<double>(r >> 11) / 9007199254740992.0; }); break;
    default: throw ExtremisError("Occluder: unsupported pixel depth " + std::to_string(depth));
  }
  return out;
}

cv::Mat Occluder::apply(const cv::Mat& image, std::int64_t frame_index) const {
  if (image.empty()) throw ExtremisError("Occluder::apply: empty image");
  cv::Mat out = image.clone();
  const Band band = occlusion_band(image.cols, w_);
  if (band.width == 0) return out;
  pattern(image.size(), image.type(), frame_index).copyTo(out(cv::Rect(band.x0, 0, band.width, image.rows)));
  return out;
}

cv::Mat occlude(const cv::Mat& image, double w, std::uint64_t seed) { return Occluder(w, seed).apply(image); }

cv::Mat adjust_brightness(const cv::Mat& image, double gain, double offset) {
  if (image.empty()) throw ExtremisError("adjust_brightness: empty image");
  if (!(gain >= 0.0) || !std::isfinite(gain) || !std::isfinite(offset))
    throw ExtremisError("adjust_brightness: gain = " + std::to_string(gain) + ", offset = " + std::to_string(offset) +
                        " (gain must be finite and >= 0, offset finite)");
  // Unlike Eq. 5.1 no formula is being reproduced to the last level: convertTo's rounding (nearest) will do.
  cv::Mat out;
  image.convertTo(out, -1, gain, offset);
  return out;
}

}  // namespace dichflow::extremis
