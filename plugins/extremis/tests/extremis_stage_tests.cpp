// extremis stages in graphs, checked against the formulas (computed here independently of extremis_core).
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "dichflow/msgs/image.hpp"
#include "dichflow/testing.hpp"

using dichflow::msgs::Image;
using dichflow::testing::GraphHarness;

namespace {

std::vector<Image> inputs(int type, int n = 4) {
  std::vector<Image> v;
  for (int i = 0; i < n; ++i) {
    cv::Mat m(37, 50, type);
    cv::RNG rng(100 + i);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    v.push_back(Image{m, static_cast<std::uint64_t>(i), 0.5 * i});
  }
  return v;
}

std::vector<Image> run(const std::vector<Image>& in, const std::string& stage_yaml) {
  GraphHarness h;
  h.source<Image>("t.in", in);
  h.sink<Image>("t.out");
  auto r = h.run_string("stages:\n  src: {type: t.in}\n  x: " + stage_yaml + "\n  out: {type: t.out}\nconnections: [src.out -> x.image, x.image -> out.in]\n");
  EXPECT_TRUE(r.ok()) << r.error;
  return h.collected<Image>("out");
}

// Eq. 5.1 per channel: I' = I - c (I - mean), rounded half away from zero, saturated.
cv::Mat expected_contrast(const cv::Mat& img, double c) {
  const cv::Scalar mean = cv::mean(img);
  cv::Mat out(img.size(), img.type());
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols * img.channels(); ++x) {
      const int ch = x % img.channels();
      const double v = img.ptr<std::uint8_t>(y)[x];
      const double r = std::round(v - c * (v - mean[ch]));
      out.ptr<std::uint8_t>(y)[x] = static_cast<std::uint8_t>(std::clamp(r, 0.0, 255.0));
    }
  return out;
}

TEST(ExtremisStages, ContrastFollowsEquation51) {
  for (int type : {CV_8UC1, CV_8UC3})
    for (double c : {0.0, 0.3, 0.75, 1.0}) {
      auto in = inputs(type);
      auto out = run(in, "{type: extremis.contrast, params: {c: " + std::to_string(c) + "}}");
      ASSERT_EQ(out.size(), in.size());
      for (std::size_t i = 0; i < in.size(); ++i) {
        EXPECT_EQ(out[i].frame, in[i].frame);
        EXPECT_EQ(out[i].stamp, in[i].stamp);
        ASSERT_EQ(out[i].image.type(), type);
        EXPECT_LE(cv::norm(out[i].image, expected_contrast(in[i].image, c), cv::NORM_INF), 0) << "type " << type << " c " << c;
      }
    }
}

TEST(ExtremisStages, ContrastLuminanceModeScalesYAndKeepsChroma) {
  // Mildly coloured images: random uniform BGR noise is largely out of gamut once its Y is changed, and the
  // saturation on the way back to BGR would then move Y; real camera images are far from that.
  std::vector<Image> in;
  for (int i = 0; i < 2; ++i) {
    cv::Mat grey(37, 50, CV_8UC1);
    cv::RNG rng(7 + i);
    rng.fill(grey, cv::RNG::UNIFORM, 40, 216);
    cv::Mat bgr;
    cv::merge(std::vector<cv::Mat>{grey + 15, grey, grey - 15}, bgr);
    in.push_back(Image{bgr, static_cast<std::uint64_t>(i), 0.0});
  }
  const double c = 0.6;
  auto out = run(in, "{type: extremis.contrast, params: {c: 0.6, mode: luminance}}");
  ASSERT_EQ(out.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    cv::Mat yin, yout;
    cv::cvtColor(in[i].image, yin, cv::COLOR_BGR2YCrCb);
    cv::cvtColor(out[i].image, yout, cv::COLOR_BGR2YCrCb);
    std::vector<cv::Mat> a, b;
    cv::split(yin, a);
    cv::split(yout, b);
    // Y follows Eq. 5.1 within the rounding of two colour conversions; standard deviation scales by (1 - c).
    EXPECT_LE(cv::norm(b[0], expected_contrast(a[0], c), cv::NORM_INF), 2.0);
    cv::Scalar ma, sa, mb, sb;
    cv::meanStdDev(a[0], ma, sa);
    cv::meanStdDev(b[0], mb, sb);
    EXPECT_NEAR(sb[0], (1 - c) * sa[0], 0.5);
    EXPECT_NEAR(mb[0], ma[0], 0.5);
    EXPECT_LE(cv::norm(b[1], a[1], cv::NORM_L1) / b[1].total(), 1.0);  // chroma kept (up to rounding)
  }
}

TEST(ExtremisStages, ContrastOutOfRangeIsRejectedBeforeRunning) {
  GraphHarness h;
  h.source<Image>("t.in", inputs(CV_8UC1, 1));
  h.sink<Image>("t.out");
  EXPECT_THROW(h.run_string("stages:\n  src: {type: t.in}\n  x: {type: extremis.contrast, params: {c: 1.5}}\n  out: {type: t.out}\n"
                            "connections: [src.out -> x.image, x.image -> out.in]\n"),
               std::exception);
}

TEST(ExtremisStages, OcclusionBandIsCentredNoiseOfWidthRoundWTimesWidth) {
  auto in = inputs(CV_8UC3, 3);
  const double w = 0.3;
  const int width = 50, band = static_cast<int>(std::lround(w * width)), x0 = (width - band) / 2;  // 15 px from x = 17
  auto out = run(in, "{type: extremis.occlusion, params: {w: 0.3, seed: 7}}");
  ASSERT_EQ(out.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    cv::Mat diff;
    cv::absdiff(out[i].image, in[i].image, diff);
    cv::Mat changed_cols;
    cv::reduce(diff.reshape(1, diff.rows * diff.cols), changed_cols, 1, cv::REDUCE_MAX);  // per pixel
    changed_cols = changed_cols.reshape(1, diff.rows);
    for (int x = 0; x < width; ++x) {
      const double col_max = cv::norm(changed_cols.col(x), cv::NORM_INF);
      if (x < x0 || x >= x0 + band) EXPECT_EQ(col_max, 0) << "column " << x << " outside the band changed";
      else EXPECT_GT(col_max, 0) << "column " << x << " inside the band unchanged";
    }
    // Uniform noise over 0..255: band mean near 127.5.
    EXPECT_NEAR(cv::mean(out[i].image.colRange(x0, x0 + band))[0], 127.5, 12.0);
  }
  // Static mode: the same pattern in every frame; per_frame: different per frame, same for the same seed.
  EXPECT_EQ(cv::norm(out[0].image.colRange(x0, x0 + band), out[2].image.colRange(x0, x0 + band), cv::NORM_INF), 0);
  auto pf = run(in, "{type: extremis.occlusion, params: {w: 0.3, seed: 7, mode: per_frame}}");
  auto pf2 = run(in, "{type: extremis.occlusion, params: {w: 0.3, seed: 7, mode: per_frame}}");
  ASSERT_EQ(pf.size(), 3u);
  EXPECT_GT(cv::norm(pf[0].image.colRange(x0, x0 + band), pf[1].image.colRange(x0, x0 + band), cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(pf[1].image, pf2[1].image, cv::NORM_INF), 0);
  // w = 0: identity.
  auto none = run(in, "{type: extremis.occlusion, params: {w: 0}}");
  EXPECT_EQ(cv::norm(none[1].image, in[1].image, cv::NORM_INF), 0);
}

}  // namespace
