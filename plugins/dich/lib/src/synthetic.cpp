#include "dich/synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace dich {

SyntheticScene::SyntheticScene(int w, int h, int length, std::uint64_t seed, int max_lateral)
    : w_(w), h_(h), length_(length), margin_(max_lateral) {
  const int W = w + 2 * margin_, H = length + h;
  std::mt19937_64 rng(seed);
  auto uni = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
  scene_.create(H, W, CV_8UC3);
  // Slow background gradient so flat areas are not all one grey.
  for (int y = 0; y < H; ++y) scene_.row(y).setTo(cv::Scalar::all(90 + 40 * std::sin(y * 0.003)));
  const double scale = w / 640.0;  // shape sizes follow the camera resolution
  const int shapes = static_cast<int>(static_cast<double>(H) * W / (2200.0 * scale * scale));
  for (int k = 0; k < shapes; ++k) {
    const cv::Point c(uni(0, W - 1), uni(0, H - 1));
    const cv::Scalar col(uni(20, 235), uni(20, 235), uni(20, 235));
    const int kind = uni(0, 2);
    if (kind == 0) {
      const cv::Size ax(std::max(2, static_cast<int>(uni(6, 40) * scale)), std::max(2, static_cast<int>(uni(6, 40) * scale)));
      cv::ellipse(scene_, c, ax, uni(0, 179), 0, 360, col, cv::FILLED);
    } else if (kind == 1) {
      std::vector<cv::Point> poly;
      const int r = std::max(3, static_cast<int>(uni(8, 45) * scale));
      for (int q = 0; q < 4; ++q) poly.emplace_back(c.x + uni(-r, r), c.y + uni(-r, r));
      cv::fillConvexPoly(scene_, poly, col);
    } else {
      const int len = std::max(4, static_cast<int>(uni(20, 90) * scale));
      cv::line(scene_, c, c + cv::Point(uni(-len, len), uni(-len, len)), col, std::max(1, static_cast<int>(uni(2, 7) * scale)));
    }
  }
  cv::GaussianBlur(scene_, scene_, cv::Size(0, 0), std::max(0.6, 1.2 * scale));
}

cv::Mat SyntheticScene::frame(int travel, int lateral, double noise_sigma, std::uint64_t noise_seed) const {
  const int y = std::clamp(travel, 0, length_);
  const int x = std::clamp(margin_ - lateral, 0, 2 * margin_);
  cv::Mat f = scene_(cv::Rect(x, y, w_, h_)).clone();
  if (noise_sigma > 0) {
    cv::Mat n(f.size(), CV_16SC3);
    cv::RNG rng(noise_seed * 7919 + static_cast<std::uint64_t>(travel) * 104729 + 17);
    rng.fill(n, cv::RNG::NORMAL, 0, noise_sigma);
    cv::Mat g;
    f.convertTo(g, CV_16SC3);
    g += n;
    g.convertTo(f, CV_8UC3);
  }
  return f;
}

SyntheticSequence::SyntheticSequence(const SyntheticScene& scene, size_t frames, int start, int speed, int lateral,
                                     double noise_sigma, std::uint64_t noise_seed, std::string tag)
    : scene_(scene), frames_(frames), start_(start), speed_(speed), lateral_(lateral), noise_(noise_sigma),
      noise_seed_(noise_seed), tag_(std::move(tag)) {}

cv::Mat SyntheticSequence::frame(size_t i) const {
  return scene_.frame(start_ + static_cast<int>(i) * speed_, lateral_, noise_, noise_seed_ + i);
}

std::string SyntheticSequence::identity() const {
  return tag_ + ":" + std::to_string(scene_.camera_width()) + "x" + std::to_string(scene_.camera_height()) + ":" +
         std::to_string(frames_) + ":" + std::to_string(start_) + ":" + std::to_string(speed_) + ":" +
         std::to_string(lateral_) + ":" + std::to_string(noise_) + ":" + std::to_string(noise_seed_);
}

}  // namespace dich
