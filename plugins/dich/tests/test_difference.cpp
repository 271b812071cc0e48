// Difference images (Eq. 3.1-3.3, B.3) against plain reference code.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <functional>
#include <random>

#include <opencv2/imgproc.hpp>

#include "dich/difference_image.hpp"
#include "dich/teach_memory.hpp"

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

// Issue 11, "contrast 0.8": the relative contrast match. The teach memory knows the teach's contrast (the median
// sd / mean of its J's last frames); a repeat of clearly lower contrast is stretched back to it, and gets (nearly)
// the teach's J's, while a repeat of about the teach's contrast is left bit-identical.
TEST(ContrastMatch, LowContrastRepeatGetsTheTeachsJsAndAnEqualContrastRepeatIsUntouched) {
  std::mt19937 rng(11);
  std::vector<cv::Mat> colour{random_frame(rng, 160, 120)};
  for (int i = 0; i < 12; ++i) colour.push_back(perturb(rng, colour.back()));
  std::vector<cv::Mat> frames;
  for (const cv::Mat& f : colour) frames.push_back(luminance(f));
  DifferenceParams p;
  p.tau = 2;
  // Eq. 5.1 at c: I' = I - c (I - mean), what extremis.contrast does to the repeat.
  auto eq51 = [](const cv::Mat& f, double c) {
    cv::Mat out;
    f.convertTo(out, CV_8U, 1.0 - c, c * cv::mean(f)[0]);
    return out;
  };
  auto gain = [](const cv::Mat& f, double g) {
    cv::Mat out;
    f.convertTo(out, CV_8U, g);
    return out;
  };
  // The J's of a stream of frames, each one transformed by `degrade`, with or without the contrast match.
  auto js = [&](const std::function<cv::Mat(const cv::Mat&)>& degrade, const ContrastMatchParams* match, double teach_contrast,
                std::vector<double>* gains = nullptr) {
    DifferenceImageBuilder b(p);
    if (match) b.match_contrast(*match, teach_contrast);
    std::vector<DifferenceImage> out;
    for (size_t i = 0; i < frames.size(); ++i)
      if (auto J = b.push(degrade(frames[i]), i, 0.0)) {
        out.push_back(*J);
        if (gains) gains->push_back(b.contrast_gain());
      }
    return out;
  };
  // How far J's are from reference J's, relative to the reference's changes.
  auto differing = [](const std::vector<DifferenceImage>& got, const std::vector<DifferenceImage>& ref) {
    double d = 0, total = 0;
    for (size_t k = 0; k < got.size(); ++k) {
      d += cv::norm(got[k].image, ref[k].image, cv::NORM_L1);
      total += cv::norm(ref[k].image, cv::NORM_L1);
    }
    return d / std::max(total, 1.0);
  };
  auto identical = [](const std::vector<DifferenceImage>& a, const std::vector<DifferenceImage>& b) {
    if (a.size() != b.size()) return false;
    for (size_t k = 0; k < a.size(); ++k)
      if (cv::norm(a[k].image, b[k].image, cv::NORM_INF) != 0) return false;
    return true;
  };
  auto as_is = [](const cv::Mat& f) { return f; };

  // The teach: its J's carry the luminance statistics of their last frames, and the teach memory their median.
  const std::vector<DifferenceImage> teach = js(as_is, nullptr, 0.0);
  ASSERT_EQ(teach.size(), 6u);
  cv::Scalar m, sd;
  cv::meanStdDev(frames.back(), m, sd);
  EXPECT_DOUBLE_EQ(teach.back().luminance_sd, sd[0]);
  EXPECT_DOUBLE_EQ(teach.back().luminance_mean, m[0]);
  const auto memory = TeachMemory::from_images(teach, p);
  const double teach_contrast = memory->contrast();
  EXPECT_NEAR(teach_contrast, sd[0] / (m[0] + p.log_offset), 0.05 * teach_contrast);
  EXPECT_DOUBLE_EQ(memory->info(5).luminance_sd, static_cast<float>(teach.back().luminance_sd));

  ContrastMatchParams on;
  on.enabled = true;
  on.frames = 3;
  // A repeat at a fifth of the teach's contrast (Eq. 5.1, c = 0.8): unmatched, its J's lose most changes; matched,
  // every J (from the first on) is close to the teach's.
  auto faded = [&](const cv::Mat& f) { return eq51(f, 0.8); };
  std::vector<double> gains;
  const auto low = js(faded, nullptr, 0.0), matched = js(faded, &on, teach_contrast, &gains);
  const double without = differing(low, teach), with = differing(matched, teach);
  std::printf("J difference of the c = 0.8 repeat from the teach: %.3f unmatched, %.3f matched\n", without, with);
  EXPECT_GT(without, 0.5);
  EXPECT_LT(with, without / 2);
  EXPECT_LT(with, 0.35);  // the rounding of the compressed frames is stretched too (0.20 here)
  // About 1 / (1 - c) = 5: the teach's median contrast over the repeat's median of its last 3 frames.
  for (double g : gains) EXPECT_TRUE(g > 3.5 && g < 7.0) << g;

  // Repeats of about the teach's contrast: the same frames, and a darker copy (a gain keeps sd / mean, as it keeps
  // the log ratio). The match leaves them bit-identical.
  EXPECT_TRUE(identical(js(as_is, &on, teach_contrast), teach));
  auto darker = [&](const cv::Mat& f) { return gain(f, 0.7); };
  gains.clear();
  EXPECT_TRUE(identical(js(darker, &on, teach_contrast, &gains), js(darker, nullptr, 0.0)));
  for (double g : gains) EXPECT_EQ(g, 1.0);
  // Off, or without a teach contrast: nothing happens.
  ContrastMatchParams off = on;
  off.enabled = false;
  EXPECT_TRUE(identical(js(faded, &off, teach_contrast), low));
  EXPECT_TRUE(identical(js(faded, &on, 0.0), low));

  // A repeat that fades from frame 6 on: its J's are the teach's before (J_0, J_1: frames 0..4), J_2 (frames 4..6,
  // its gain decided at frame 5) is not stretched, and from J_3 on (frames 6..8, decided at frame 7: 2 of the last
  // 3 faded) they are close to the teach's again. J_3's first frame was differenced unstretched as J_2's last:
  // it is stretched again from its own luminance, so no J mixes two gains.
  auto fading = [&](const cv::Mat& f) {
    const auto i = &f - frames.data();
    return i >= 6 ? eq51(f, 0.8) : f;
  };
  gains.clear();
  const auto part = js(fading, &on, teach_contrast, &gains);
  ASSERT_EQ(part.size(), 6u);
  for (size_t k = 0; k < 2; ++k) EXPECT_EQ(cv::norm(part[k].image, teach[k].image, cv::NORM_INF), 0) << "J " << k;
  EXPECT_EQ(gains[2], 1.0);
  for (size_t k = 3; k < 6; ++k) {
    EXPECT_GT(gains[k], 3.5) << "J " << k;
    EXPECT_LT(differing({part[k]}, {teach[k]}), 0.35) << "J " << k;
  }
}

TEST(ContrastMatch, OneDarkFrameDoesNotSwitchItAndTheGainIsCapped) {
  ContrastMatchParams p;
  p.enabled = true;
  p.frames = 5;
  p.ratio = 0.5;
  p.max_gain = 4.0;
  ContrastMatcher m(p, 0.4);
  EXPECT_EQ(m.gain(), 1.0);  // nothing seen yet
  for (int i = 0; i < 5; ++i) m.observe(0.38);
  EXPECT_EQ(m.gain(), 1.0);
  m.observe(0.02);  // one dark frame
  m.observe(0.03);  // and another: still the minority of the last 5
  EXPECT_DOUBLE_EQ(m.repeat_contrast(), 0.38);
  EXPECT_EQ(m.gain(), 1.0);
  m.observe(0.08);  // now 3 of 5 are low
  EXPECT_DOUBLE_EQ(m.repeat_contrast(), 0.08);
  EXPECT_DOUBLE_EQ(m.gain(), 4.0);  // 0.4 / 0.08 = 5, capped
  for (int i = 0; i < 5; ++i) m.observe(0.16);
  EXPECT_DOUBLE_EQ(m.gain(), 2.5);
  for (int i = 0; i < 3; ++i) m.observe(0.2);  // exactly ratio x the teach's: not clearly lower
  EXPECT_EQ(m.gain(), 1.0);
  m.reset();
  EXPECT_EQ(m.repeat_contrast(), 0.0);
  EXPECT_EQ(m.gain(), 1.0);
  // Flat or black frames: nothing to stretch.
  for (int i = 0; i < 5; ++i) m.observe(0.0);
  EXPECT_EQ(m.gain(), 1.0);
  // The statistic: a gain leaves it, Eq. 5.1 scales it.
  EXPECT_DOUBLE_EQ(relative_contrast(99.0, 40.0, 1.0), 0.4);
  EXPECT_DOUBLE_EQ(relative_contrast(99.0, 0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(relative_contrast(0.0, 0.0, 0.0), 0.0);
  // stretch_contrast about the mean.
  cv::Mat f(1, 4, CV_8UC1);
  f.at<std::uint8_t>(0) = 90, f.at<std::uint8_t>(1) = 110, f.at<std::uint8_t>(2) = 100, f.at<std::uint8_t>(3) = 100;
  cv::Mat g;
  stretch_contrast(f, 3.0, g);
  EXPECT_EQ(g.at<std::uint8_t>(0), 70);
  EXPECT_EQ(g.at<std::uint8_t>(1), 130);
  EXPECT_EQ(g.at<std::uint8_t>(2), 100);
  stretch_contrast(f, 1.0, g);
  EXPECT_EQ(cv::norm(f, g, cv::NORM_INF), 0);
}

TEST(ContrastMatch, BadParametersAreRefusedNamingTheField) {
  auto message = [](const ContrastMatchParams& p) {
    try {
      p.validate();
    } catch (const ParameterError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ContrastMatchParams p;
  EXPECT_EQ(message(p), "");
  p.ratio = 0;
  EXPECT_NE(message(p).find("ContrastMatchParams.ratio must be in (0, 1]"), std::string::npos) << message(p);
  p = {};
  p.ratio = 1.5;
  EXPECT_THROW(p.validate(), ParameterError);
  p = {};
  p.max_gain = 0.5;
  EXPECT_NE(message(p).find("ContrastMatchParams.max_gain"), std::string::npos);
  p = {};
  p.frames = 0;
  EXPECT_NE(message(p).find("ContrastMatchParams.frames"), std::string::npos);
  EXPECT_THROW(ContrastMatcher(p, 0.3), ParameterError);
  DifferenceImageBuilder b{DifferenceParams{}};
  EXPECT_THROW(b.match_contrast(p, 0.3), ParameterError);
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
