// The deterministic synthetic images of io.test_pattern, as a plain function, so that tests elsewhere (record
// round trips, crash tests) can regenerate the exact pixels a graph wrote from the frame number alone.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace dichflow::io {

// "gradient": a diagonal triangle wave (x + 2y + 4 frame, period 512) per channel, offset by 85 per channel.
//   Smooth, so lossy codecs (MJPG) keep it within a few grey levels; it moves by 4 levels per frame.
// "noise": uniform noise seeded by the frame number (SplitMix64), identical on every platform. Lossless only.
// "frame": flat image whose value is frame mod 256 (channel c: (frame + 85 c) mod 256).
inline cv::Mat test_pattern(std::uint64_t frame, int width, int height, int channels, const std::string& kind = "gradient") {
  cv::Mat m(height, width, CV_8UC(channels));
  if (kind == "noise") {
    std::uint64_t s = frame * 0x9E3779B97F4A7C15ull + 0x1234567ull;
    for (int y = 0; y < height; ++y) {
      auto* row = m.ptr<std::uint8_t>(y);
      for (int i = 0; i < width * channels; ++i) {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        row[i] = static_cast<std::uint8_t>((z ^ (z >> 31)) >> 56);
      }
    }
    return m;
  }
  const bool flat = kind == "frame";
  for (int y = 0; y < height; ++y) {
    auto* row = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < channels; ++c) {
        const std::uint64_t base = flat ? frame : static_cast<std::uint64_t>(x + 2 * y) + 4 * frame;
        const unsigned t = static_cast<unsigned>((base + 85u * static_cast<unsigned>(c)) % (flat ? 256u : 512u));
        row[x * channels + c] = static_cast<std::uint8_t>(t < 256 ? t : 511 - t);
      }
  }
  return m;
}

}  // namespace dichflow::io
