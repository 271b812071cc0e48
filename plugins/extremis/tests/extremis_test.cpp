#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "dichflow/extremis/extremis.hpp"

namespace dichflow::extremis {
namespace {

cv::Mat random_image(int type, std::uint64_t seed, int width = 97, int height = 61) {
  cv::Mat m(height, width, type);
  cv::RNG rng(seed);
  if (CV_MAT_DEPTH(type) == CV_32F) {
    rng.fill(m, cv::RNG::UNIFORM, 0.0, 1.0);
  } else {
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  }
  return m;
}

// Eq. 5.1 written independently of the library, element by element.
double expected_value(double v, double c, double mean) { return v - c * (v - mean); }

TEST(Contrast, MatchesEquation51PerChannel) {
  for (int type : {CV_8UC1, CV_8UC3}) {
    for (double c : {0.0, 0.1, 0.37, 0.6, 0.8, 1.0}) {
      const cv::Mat image = random_image(type, 7 + static_cast<std::uint64_t>(c * 100));
      const cv::Mat out = reduce_contrast(image, c);
      ASSERT_EQ(out.type(), image.type());
      ASSERT_EQ(out.size(), image.size());
      const cv::Scalar mean = cv::mean(image);
      const int cn = image.channels();
      int mismatches = 0;
      for (int y = 0; y < image.rows; ++y) {
        for (int x = 0; x < image.cols * cn; ++x) {
          const double want = std::lround(expected_value(image.ptr<uchar>(y)[x], c, mean[x % cn]));
          mismatches += out.ptr<uchar>(y)[x] != want;
        }
      }
      EXPECT_EQ(mismatches, 0) << "type " << type << " c " << c;
    }
  }
}

TEST(Contrast, FloatImagesAreNotRounded) {
  const cv::Mat image = random_image(CV_32FC3, 3);
  const cv::Mat out = reduce_contrast(image, 0.6);
  const cv::Scalar mean = cv::mean(image);
  for (int y = 0; y < image.rows; y += 7) {
    for (int x = 0; x < image.cols; x += 5) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(out.at<cv::Vec3f>(y, x)[k], expected_value(image.at<cv::Vec3f>(y, x)[k], 0.6, mean[k]), 1e-6);
      }
    }
  }
}

TEST(Contrast, KeepsTheMeanAndScalesTheSpread) {
  const cv::Mat image = random_image(CV_8UC3, 11, 320, 240);
  cv::Scalar mean0, std0, mean1, std1;
  cv::meanStdDev(image, mean0, std0);
  const cv::Mat out = reduce_contrast(image, 0.8);
  cv::meanStdDev(out, mean1, std1);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(mean1[k], mean0[k], 0.3);
    EXPECT_NEAR(std1[k], 0.2 * std0[k], 0.3);  // rounding adds ~0.29 quantisation spread at most
  }
  const cv::Mat flat = reduce_contrast(image, 1.0);
  double lo = 0, hi = 0;
  cv::minMaxLoc(flat.reshape(1), &lo, &hi);
  EXPECT_LE(hi - lo, 2.0);  // every channel collapses to its own (rounded) mean
  EXPECT_EQ(cv::norm(reduce_contrast(image, 0.0), image, cv::NORM_INF), 0.0);
}

TEST(Contrast, LuminanceModeLeavesChromaAlone) {
  const cv::Mat image = random_image(CV_8UC3, 5, 128, 96);
  const cv::Mat out = reduce_contrast(image, 0.6, ContrastMode::Luminance);
  cv::Mat yin, yout;
  cv::cvtColor(image, yin, cv::COLOR_BGR2YCrCb);
  cv::cvtColor(out, yout, cv::COLOR_BGR2YCrCb);
  std::vector<cv::Mat> a, b;
  cv::split(yin, a);
  cv::split(yout, b);
  const double mean_y = cv::mean(a[0])[0];
  cv::Mat want_y;
  a[0].convertTo(want_y, CV_64F);
  want_y = want_y - 0.6 * (want_y - mean_y);
  cv::Mat got_y;
  b[0].convertTo(got_y, CV_64F);
  // Colour conversions in 8 bits and clipping to the gamut cost a few levels; chroma drifts only by that.
  EXPECT_LT(cv::mean(cv::abs(got_y - want_y))[0], 1.5);
  cv::Mat dcr, dcb;
  cv::absdiff(a[1], b[1], dcr);
  cv::absdiff(a[2], b[2], dcb);
  EXPECT_LT(cv::mean(dcr)[0], 3.0);
  EXPECT_LT(cv::mean(dcb)[0], 3.0);
  EXPECT_THROW(reduce_contrast(random_image(CV_8UC1, 1), 0.5, ContrastMode::Luminance), ExtremisError);
}

TEST(Contrast, RejectsBadArguments) {
  const cv::Mat image = random_image(CV_8UC1, 1);
  EXPECT_THROW(reduce_contrast(image, -0.1), ExtremisError);
  EXPECT_THROW(reduce_contrast(image, 1.5), ExtremisError);
  EXPECT_THROW(reduce_contrast(image, std::nan("")), ExtremisError);
  EXPECT_THROW(reduce_contrast(cv::Mat(), 0.5), ExtremisError);
}

TEST(Occlusion, BandIsCentredWithTheRequestedWidth) {
  for (int width : {640, 256, 161, 1}) {
    for (double w : {0.0, 0.1, 0.25, 0.5, 0.6, 0.9, 1.0}) {
      const Band band = occlusion_band(width, w);
      EXPECT_EQ(band.width, std::lround(w * width)) << width << " " << w;
      EXPECT_EQ(band.x0, (width - band.width) / 2);
      const int left = band.x0, right = width - band.x0 - band.width;
      EXPECT_GE(right - left, 0);
      EXPECT_LE(right - left, 1);  // centred to the pixel
    }
  }
  EXPECT_THROW(occlusion_band(640, 1.01), ExtremisError);
}

TEST(Occlusion, ReplacesOnlyTheBandWithUniformNoise) {
  const cv::Mat image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat out = occlude(image, 0.6, 42);
  const Band band = occlusion_band(640, 0.6);
  ASSERT_EQ(band.width, 384);
  const cv::Rect inside(band.x0, 0, band.width, 480);
  cv::Mat outside_diff;
  cv::absdiff(out, image, outside_diff);
  outside_diff(inside).setTo(0);
  EXPECT_EQ(cv::countNonZero(outside_diff.reshape(1)), 0);
  // Uniform over 0..255: mean 127.5, standard deviation 255/sqrt(12) ~ 73.9 (sampled over ~553k values).
  cv::Scalar mean, stddev;
  cv::meanStdDev(out(inside).clone().reshape(1), mean, stddev);
  EXPECT_NEAR(mean[0], 127.5, 1.0);
  EXPECT_NEAR(stddev[0], 73.9, 1.0);
  // Every grey level occurs, and neighbouring pixels are uncorrelated.
  cv::Mat hist;
  const cv::Mat band_pixels = out(inside).clone().reshape(1);
  int bins = 256;
  float range[] = {0, 256};
  const float* ranges[] = {range};
  int channels = 0;
  cv::calcHist(&band_pixels, 1, &channels, cv::Mat(), hist, 1, &bins, ranges);
  double lo = 0, hi = 0;
  cv::minMaxLoc(hist, &lo, &hi);
  EXPECT_GT(lo, 0.8 * band_pixels.total() / 256.0);
  EXPECT_LT(hi, 1.2 * band_pixels.total() / 256.0);
  cv::Mat a, b;
  band_pixels.colRange(0, band_pixels.cols - 1).convertTo(a, CV_64F);
  band_pixels.colRange(1, band_pixels.cols).convertTo(b, CV_64F);
  const double ma = cv::mean(a)[0], mb = cv::mean(b)[0];
  const double corr = cv::mean((a - ma).mul(b - mb))[0] / (73.9 * 73.9);
  EXPECT_LT(std::abs(corr), 0.02);
}

TEST(Occlusion, SeededAndReproducible) {
  const cv::Mat image = random_image(CV_8UC1, 9, 256, 192);
  const cv::Mat a = occlude(image, 0.3, 1), b = occlude(image, 0.3, 1), c = occlude(image, 0.3, 2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
  // Pinned values: the generator is SplitMix64, so these must never change between platforms or releases.
  const cv::Mat p = Occluder(0.5, 123).pattern(cv::Size(4, 1), CV_8UC1);
  ASSERT_EQ(p.cols, 2);
  EXPECT_EQ(static_cast<int>(p.at<uchar>(0, 0)), [] {
    std::uint64_t z = 123 + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<int>((z ^ (z >> 31)) >> 56);
  }());
}

TEST(Occlusion, StaticVersusPerFrameNoise) {
  const cv::Mat image = random_image(CV_8UC3, 4, 160, 120);
  const Occluder still(0.4, 77, OcclusionNoise::Static);
  const Occluder flicker(0.4, 77, OcclusionNoise::PerFrame);
  EXPECT_EQ(cv::norm(still.apply(image, 0), still.apply(image, 5), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(flicker.apply(image, 0), flicker.apply(image, 5), cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(flicker.apply(image, 5), flicker.apply(image, 5), cv::NORM_INF), 0.0);
}

TEST(Occlusion, ZeroWidthAndOtherTypes) {
  const cv::Mat image = random_image(CV_8UC3, 2);
  EXPECT_EQ(cv::norm(occlude(image, 0.0, 1), image, cv::NORM_INF), 0.0);
  const cv::Mat f = random_image(CV_32FC1, 2);
  const cv::Mat of = occlude(f, 1.0, 3);
  double lo = 0, hi = 0;
  cv::minMaxLoc(of, &lo, &hi);
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_THROW(Occluder(-0.1, 1), ExtremisError);
  EXPECT_THROW(occlude(cv::Mat(), 0.5, 1), ExtremisError);
}

}  // namespace
}  // namespace dichflow::extremis
