// Integral images, saliency (Eq. 3.4) and aROI selection (Algorithm 1) against plain reference code.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <random>

#include "dich/aroi.hpp"

using namespace dich;

namespace {

cv::Mat sparse_random(std::mt19937& rng, int w, int h, int density_pct, int maxv) {
  cv::Mat J(h, w, CV_8UC1);
  for (int i = 0; i < w * h; ++i) J.data[i] = (int(rng() % 100) < density_pct) ? static_cast<std::uint8_t>(1 + rng() % maxv) : 0;
  return J;
}

std::int64_t box_ref(const cv::Mat& J, int r0, int c0, int r1, int c1, bool sq) {
  std::int64_t s = 0;
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) {
      const std::int64_t v = J.at<std::uint8_t>(r, c);
      s += sq ? v * v : v;
    }
  return s;
}

// Algorithm 1 written plainly: sort every positive saliency (stable, descending), greedily keep the squares
// that overlap no kept one.
std::vector<Aroi> arois_ref(const cv::Mat& J, const AroiParams& p) {
  const int l = p.side();
  std::vector<Aroi> all;
  int smax = 0;
  for (int u = 0; u + l <= J.rows; ++u)
    for (int v = 0; v + l <= J.cols; ++v) {
      const int s = static_cast<int>(box_ref(J, u, v, u + l, v + l, false));
      smax = std::max(smax, s);
      if (s > 0) all.push_back(Aroi{u, v, l, s});
    }
  std::stable_sort(all.begin(), all.end(), [](const Aroi& a, const Aroi& b) { return a.saliency > b.saliency; });
  std::vector<Aroi> out;
  for (const Aroi& a : all) {
    if (a.saliency < p.cutoff * smax) continue;
    bool overlap = false;
    for (const Aroi& b : out) overlap = overlap || (std::abs(a.row - b.row) < l && std::abs(a.col - b.col) < l);
    if (overlap) continue;
    out.push_back(a);
    if (p.max_count > 0 && static_cast<int>(out.size()) >= p.max_count) break;
  }
  return out;
}

}  // namespace

TEST(Aroi, IntegralImageSumsEqualDirectSums) {
  std::mt19937 rng(10);
  const cv::Mat J = sparse_random(rng, 53, 37, 40, 255);
  const IntegralImage s(J), q(J, true);
  for (int t = 0; t < 2000; ++t) {
    int r0 = rng() % 38, r1 = rng() % 38, c0 = rng() % 54, c1 = rng() % 54;
    if (r0 > r1) std::swap(r0, r1);
    if (c0 > c1) std::swap(c0, c1);
    ASSERT_EQ(s.sum(r0, c0, r1, c1), box_ref(J, r0, c0, r1, c1, false));
    ASSERT_EQ(q.sum(r0, c0, r1, c1), box_ref(J, r0, c0, r1, c1, true));
  }
}

TEST(Aroi, SaliencyMapEqualsDirectSums) {
  std::mt19937 rng(11);
  const cv::Mat J = sparse_random(rng, 60, 45, 10, 5);
  for (int l : {1, 5, 25}) {
    const cv::Mat S = saliency_map(J, l);
    ASSERT_EQ(S.rows, 45 - l + 1);
    ASSERT_EQ(S.cols, 60 - l + 1);
    for (int u = 0; u < S.rows; ++u)
      for (int v = 0; v < S.cols; ++v) ASSERT_EQ(S.at<std::int32_t>(u, v), box_ref(J, u, v, u + l, v + l, false));
  }
  EXPECT_TRUE(saliency_map(J, 61).empty());
}

TEST(Aroi, SelectionEqualsNaiveAlgorithm1) {
  std::mt19937 rng(12);
  int checked = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const cv::Mat J = sparse_random(rng, 64 + trial, 48, 1 + trial % 8, 1 + trial % 5);
    AroiParams p;
    p.alpha = 2 + trial % 5;
    p.max_count = (trial % 3 == 0) ? 0 : 7 + trial;
    p.cutoff = (trial % 4 == 0) ? 0.0 : 0.02 * (1 + trial % 10);
    const auto got = select_arois(J, p), ref = arois_ref(J, p);
    ASSERT_EQ(got.size(), ref.size()) << "trial " << trial;
    for (size_t k = 0; k < got.size(); ++k) {
      EXPECT_EQ(got[k].row, ref[k].row);
      EXPECT_EQ(got[k].col, ref[k].col);
      EXPECT_EQ(got[k].saliency, ref[k].saliency);
      EXPECT_EQ(got[k].size, p.side());
      if (k) {
        EXPECT_GE(got[k - 1].saliency, got[k].saliency);  // bucket order: decreasing saliency
      }
    }
    checked += static_cast<int>(got.size());
  }
  EXPECT_GT(checked, 50);
}

TEST(Aroi, CapAndCutoffAndBlank) {
  std::mt19937 rng(13);
  const cv::Mat J = sparse_random(rng, 256, 192, 20, 5);
  AroiParams p;  // Table 5.1: alpha 12, cap 30, cutoff 0.02
  const auto a = select_arois(J, p);
  EXPECT_EQ(a.size(), 30u);
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t k = i + 1; k < a.size(); ++k)
      EXPECT_TRUE(std::abs(a[i].row - a[k].row) >= 25 || std::abs(a[i].col - a[k].col) >= 25);
  EXPECT_TRUE(select_arois(cv::Mat::zeros(192, 256, CV_8UC1), p).empty());
  EXPECT_TRUE(select_arois(cv::Mat::zeros(10, 10, CV_8UC1), p).empty());  // smaller than an aROI
  EXPECT_THROW(select_arois(cv::Mat::zeros(50, 50, CV_32FC1), p), InputError);
  p.cutoff = 2;
  EXPECT_THROW(select_arois(J, p), ParameterError);
}
