// Difference images (Eq. 3.1-3.3, B.3) against plain reference code.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "dich/difference_image.hpp"

using namespace dich;

namespace {

cv::Mat random_frame(std::mt19937& rng, int w, int h) {
  cv::Mat f(h, w, CV_8UC3);
  for (int i = 0; i < w * h * 3; ++i) f.data[i] = static_cast<std::uint8_t>(rng() % 256);
  return f;
}

// Next frame = previous frame with some pixels changed by a random amount (so both changed and unchanged
// pixels occur at every level).
cv::Mat perturb(std::mt19937& rng, const cv::Mat& f) {
  cv::Mat g = f.clone();
  for (int i = 0; i < g.rows * g.cols * 3; ++i)
    if (rng() % 3 == 0) g.data[i] = static_cast<std::uint8_t>(std::clamp<int>(g.data[i] + int(rng() % 61) - 30, 0, 255));
  // plus a brightened/darkened block, so that changes survive the J-resolution area average too
  const cv::Rect box(int(rng() % (g.cols / 2)), int(rng() % (g.rows / 2)), g.cols / 3, g.rows / 3);
  g(box) *= (rng() % 2) ? 1.4 : 0.6;
  return g;
}

bool changed_ref(int prev, int cur, const DifferenceParams& p) {
  auto lg = [&](int v) { return std::log(p.log_offset + v > 0 ? p.log_offset + v : 0.5); };
  const double d = lg(cur) - lg(prev);
  return p.mode == LogRatioMode::absolute ? std::abs(d) > p.delta : d > p.delta;
}

// Plain area sum: overlap of camera pixel [x, x+1) with cell [c*W/n, (c+1)*W/n), in doubles (test sizes make
// every quantity exact in binary).
cv::Mat area_sum_ref(const cv::Mat& A, int n, int m, int levels) {
  const double cw = double(A.cols) / n, chh = double(A.rows) / m;
  cv::Mat out(m, n, CV_8UC1);
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < n; ++c) {
      double s = 0;
      for (int y = 0; y < A.rows; ++y)
        for (int x = 0; x < A.cols; ++x) {
          const double ox = std::max(0.0, std::min(x + 1.0, (c + 1) * cw) - std::max(double(x), c * cw));
          const double oy = std::max(0.0, std::min(y + 1.0, (r + 1) * chh) - std::max(double(y), r * chh));
          s += A.at<std::uint8_t>(y, x) * ox * oy;
        }
      out.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::min(255.0, std::floor(levels * s / (cw * chh) + 0.5)));
    }
  return out;
}

}  // namespace

TEST(DifferenceImage, LuminanceFollowsB3WithinOneLevel) {
  std::mt19937 rng(1);
  const cv::Mat f = random_frame(rng, 97, 31);
  const cv::Mat L = luminance(f);
  ASSERT_EQ(L.type(), CV_8UC1);
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      const cv::Vec3b p = f.at<cv::Vec3b>(y, x);  // BGR
      const double ref = 0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0];
      EXPECT_LE(std::abs(L.at<std::uint8_t>(y, x) - ref), 1.0);
    }
  cv::Mat gray(5, 5, CV_8UC1, cv::Scalar(7));
  EXPECT_EQ(cv::countNonZero(luminance(gray) != 7), 0);
  EXPECT_THROW(luminance(cv::Mat(3, 3, CV_16UC1)), InputError);
  EXPECT_THROW(luminance(cv::Mat()), InputError);
}

TEST(DifferenceImage, ThresholdTableEqualsDirectFormula) {
  for (auto mode : {LogRatioMode::absolute, LogRatioMode::signed_ratio})
    for (double offset : {1.0, 0.0, 5.0}) {
      DifferenceParams p;
      p.mode = mode;
      p.log_offset = offset;
      p.delta = 0.07;
      const auto t = threshold_table(p);
      for (int a = 0; a < 256; ++a)
        for (int b = 0; b < 256; ++b) ASSERT_EQ(t[a * 256 + b], changed_ref(a, b, p) ? 1 : 0) << a << " " << b;
    }
}

TEST(DifferenceImage, AreaSumDownscaleEqualsPlainOverlapSum) {
  std::mt19937 rng(2);
  for (auto [W, H, n, m] : {std::array<int, 4>{80, 60, 32, 24}, {24, 18, 32, 24}, {64, 48, 32, 24}, {40, 30, 16, 12}}) {
    cv::Mat A(H, W, CV_8UC1);
    for (int i = 0; i < W * H; ++i) A.data[i] = static_cast<std::uint8_t>(rng() % 6);
    for (int levels : {1, 3}) {
      const cv::Mat got = area_sum_downscale(A, n, m, levels), ref = area_sum_ref(A, n, m, levels);
      ASSERT_EQ(cv::countNonZero(got != ref), 0) << W << "x" << H << " -> " << n << "x" << m << " levels " << levels;
    }
  }
}

// The streaming builder equals: luminance, direct log-ratio threshold per pixel, sum of tau maps, downscale.
TEST(DifferenceImage, BuilderEqualsNaivePipeline) {
  for (auto where : {ThresholdAt::camera_area_sum, ThresholdAt::j_resolution})
    for (auto mode : {LogRatioMode::absolute, LogRatioMode::signed_ratio}) {
      DifferenceParams p;
      p.width = 32;
      p.height = 24;
      p.tau = 3;
      p.threshold_at = where;
      p.mode = mode;
      std::mt19937 rng(3);
      std::vector<cv::Mat> frames{random_frame(rng, 80, 60)};
      for (int i = 0; i < 9; ++i) frames.push_back(perturb(rng, frames.back()));
      DifferenceImageBuilder b(p);
      std::vector<DifferenceImage> out;
      for (size_t i = 0; i < frames.size(); ++i)
        if (auto J = b.push(frames[i], 100 + i, 0.5 * i)) out.push_back(*J);
      ASSERT_EQ(out.size(), 3u);  // 10 frames, tau 3: J_0 (0..3), J_1 (3..6), J_2 (6..9)
      const int levels = area_levels_for(p, 80, 60);
      EXPECT_EQ(levels, where == ThresholdAt::camera_area_sum ? 6 : 1);  // round(2.5 * 2.5)
      for (size_t k = 0; k < out.size(); ++k) {
        EXPECT_EQ(out[k].index, k);
        EXPECT_EQ(out[k].first_frame, 100 + 3 * k);
        EXPECT_EQ(out[k].last_frame, 100 + 3 * k + 3);
        EXPECT_DOUBLE_EQ(out[k].first_stamp, 0.5 * (3 * k));
        EXPECT_DOUBLE_EQ(out[k].last_stamp, 0.5 * (3 * k + 3));
        std::vector<cv::Mat> lum;
        for (int f = 0; f <= 3; ++f) {
          cv::Mat L = luminance(frames[3 * k + f]);
          if (where == ThresholdAt::j_resolution) cv::resize(L, L, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
          lum.push_back(L);
        }
        cv::Mat A = cv::Mat::zeros(lum[0].size(), CV_8UC1);
        for (int f = 1; f <= 3; ++f)
          for (int y = 0; y < A.rows; ++y)
            for (int x = 0; x < A.cols; ++x)
              A.at<std::uint8_t>(y, x) += changed_ref(lum[f - 1].at<std::uint8_t>(y, x), lum[f].at<std::uint8_t>(y, x), p);
        const cv::Mat ref = where == ThresholdAt::j_resolution ? A : area_sum_ref(A, 32, 24, levels);
        ASSERT_EQ(out[k].image.type(), CV_8UC1);
        ASSERT_EQ(out[k].image.size(), cv::Size(32, 24));
        EXPECT_EQ(cv::countNonZero(out[k].image != ref), 0) << "J " << k;
        EXPECT_GT(cv::countNonZero(ref), 0);
        // The appearance: the thumbnail of its last camera frame's luminance, at camera resolution.
        cv::Mat thumb;
        cv::resize(luminance(frames[3 * k + 3]), thumb, cv::Size(kAppearanceWidth, kAppearanceHeight), 0, 0, cv::INTER_AREA);
        ASSERT_EQ(out[k].appearance.size(), thumb.size());
        EXPECT_EQ(cv::countNonZero(out[k].appearance != thumb), 0) << "J " << k;
      }
    }
}

TEST(DifferenceImage, AppearanceDescriptorIsStandardisedAndZeroWithoutEvidence) {
  std::vector<float> d(static_cast<size_t>(kAppearanceWidth) * kAppearanceHeight, 7.0f);
  appearance_descriptor(cv::Mat(), d.data());  // none: all 0
  for (float v : d) ASSERT_EQ(v, 0.0f);
  appearance_descriptor(cv::Mat(kAppearanceHeight, kAppearanceWidth, CV_8UC1, cv::Scalar(90)), d.data());  // flat
  for (float v : d) ASSERT_EQ(v, 0.0f);
  cv::Mat t(kAppearanceHeight, kAppearanceWidth, CV_8UC1);
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) t.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(10 * x + 3 * y);
  appearance_descriptor(t, d.data());
  double sum = 0, sq = 0;
  for (float v : d) sum += v, sq += double(v) * v;
  EXPECT_NEAR(sum / d.size(), 0.0, 1e-5);
  EXPECT_NEAR(sq / d.size(), 1.0, 1e-4);
  EXPECT_LT(d[0], d[kAppearanceWidth - 1]);  // brighter to the right stays brighter
  EXPECT_THROW(appearance_descriptor(cv::Mat(5, 5, CV_8UC1), d.data()), InputError);
}

TEST(DifferenceImage, ContrastNormalisationUndoesEq51) {
  // A repeat at a fifth of the teach's contrast (Eq. 5.1, c = 0.8): without normalisation its J's lose most
  // changes; stretched back to the teach's contrast they nearly equal the teach's.
  std::mt19937 rng(11);
  std::vector<cv::Mat> frames{random_frame(rng, 160, 120)};
  for (int i = 0; i < 6; ++i) frames.push_back(perturb(rng, frames.back()));
  auto compress = [](const cv::Mat& f) {
    const double mean = cv::mean(f)[0];
    cv::Mat out;
    f.convertTo(out, CV_8U, 0.2, 0.8 * mean);
    return out;
  };
  auto js = [&](const DifferenceParams& p, bool compressed) {
    DifferenceImageBuilder b(p);
    std::vector<cv::Mat> out;
    for (size_t i = 0; i < frames.size(); ++i) {
      cv::Mat g = luminance(frames[i]);
      if (auto J = b.push(compressed ? compress(g) : g, i, 0.0)) out.push_back(J->image);
    }
    return out;
  };
  auto differing = [](const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b) {
    double d = 0, total = 0;
    for (size_t k = 0; k < a.size(); ++k) {
      d += cv::norm(a[k], b[k], cv::NORM_L1);
      total += cv::norm(a[k], cv::NORM_L1);
    }
    return d / std::max(total, 1.0);
  };
  DifferenceParams off;
  off.tau = 2;
  DifferenceParams on = off;
  on.contrast_sd = 48;
  const cv::Mat sample = luminance(frames[0]);
  cv::Scalar m, sd;
  cv::meanStdDev(sample, m, sd);
  ASSERT_GT(sd[0], 48.0);  // the teach frames themselves are left as they are (stretch only)
  EXPECT_EQ(differing(js(on, false), js(off, false)), 0.0);
  const double without = differing(js(off, true), js(off, false)), with = differing(js(on, true), js(on, false));
  EXPECT_GT(without, 0.5) << "the compressed repeat's J's differ by " << without;
  std::printf("J difference of the compressed repeat: %.3f without, %.3f with contrast_sd 48\n", without, with);
  EXPECT_LT(with, without / 2) << "normalised, they differ by " << with << ", without " << without;
  EXPECT_LT(with, 0.35) << "normalised, they differ by " << with;  // measured 0.26 (arm64), 0.2-0.26 (x86)
  DifferenceParams bad = off;
  bad.contrast_sd = -1;
  EXPECT_THROW(bad.validate(), ParameterError);
  EXPECT_NE(on.describe(), off.describe());  // another teach cache
}

TEST(DifferenceImage, RejectsBadInputAndParameters) {
  DifferenceParams p;
  DifferenceImageBuilder b(p);
  std::mt19937 rng(4);
  b.push(random_frame(rng, 64, 48), 0, 0);
  EXPECT_THROW(b.push(random_frame(rng, 32, 48), 1, 0), InputError);
  EXPECT_THROW(b.push(cv::Mat(48, 64, CV_32FC1), 1, 0), InputError);
  DifferenceParams bad;
  bad.delta = -1;
  try {
    bad.validate();
    FAIL();
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("DifferenceParams.delta"), std::string::npos);
  }
  bad = DifferenceParams{};
  bad.tau = 0;
  EXPECT_THROW(DifferenceImageBuilder{bad}, ParameterError);
  bad = DifferenceParams{};
  bad.area_levels = 60;  // 60 * tau 5 > 255
  EXPECT_THROW(bad.validate(), ParameterError);
}

TEST(DifferenceImage, StaticSceneGivesEmptyJ) {
  DifferenceImageBuilder b(DifferenceParams{});
  cv::Mat f(480, 640, CV_8UC3, cv::Scalar(30, 120, 200));
  std::optional<DifferenceImage> J;
  for (int i = 0; i <= 5; ++i) J = b.push(f, i, i);
  ASSERT_TRUE(J);
  EXPECT_EQ(J->image.size(), cv::Size(256, 192));
  EXPECT_EQ(cv::countNonZero(J->image), 0);
}
