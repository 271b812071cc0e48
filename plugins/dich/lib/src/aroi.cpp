#include "dich/aroi.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace dich {

IntegralImage::IntegralImage(const cv::Mat& image, bool squares) {
  CV_Assert(image.type() == CV_8UC1);
  rows_ = image.rows;
  cols_ = image.cols;
  stride_ = static_cast<size_t>(cols_) + 1;
  table_.assign((static_cast<size_t>(rows_) + 1) * stride_, 0);
  for (int r = 0; r < rows_; ++r) {
    const std::uint8_t* p = image.ptr<std::uint8_t>(r);
    std::int64_t run = 0;  // Eq. B.8 as row prefix + the row above
    std::int64_t* out = table_.data() + (r + 1) * stride_;
    const std::int64_t* above = table_.data() + r * stride_;
    for (int c = 0; c < cols_; ++c) {
      const std::int64_t v = p[c];
      run += squares ? v * v : v;
      out[c + 1] = above[c + 1] + run;
    }
  }
}

cv::Mat saliency_map(const cv::Mat& J, int l) {
  if (J.type() != CV_8UC1) throw InputError("saliency: J must be CV_8UC1");
  if (l < 1) throw InputError("saliency: aROI side must be >= 1");
  const int m = J.rows - l + 1, n = J.cols - l + 1;
  if (m <= 0 || n <= 0) return cv::Mat();
  // The l x l box sums by separable sliding sums: the column sums of l rows, slid down J, and l of them summed
  // along each row. The same integers as sums over an integral image, without building one (a 64-bit table of
  // the whole J per repeat image).
  std::vector<std::int32_t> column(static_cast<size_t>(J.cols), 0);
  for (int r = 0; r < l; ++r) {
    const std::uint8_t* p = J.ptr<std::uint8_t>(r);
    for (int c = 0; c < J.cols; ++c) column[c] += p[c];
  }
  cv::Mat s(m, n, CV_32SC1);
  for (int u = 0;; ++u) {
    std::int32_t* o = s.ptr<std::int32_t>(u);
    std::int32_t box = 0;
    for (int c = 0; c < l; ++c) box += column[c];
    o[0] = box;
    for (int v = 1; v < n; ++v) {
      box += column[v + l - 1] - column[v - 1];
      o[v] = box;
    }
    if (u + 1 == m) break;
    const std::uint8_t* enter = J.ptr<std::uint8_t>(u + l);
    const std::uint8_t* leave = J.ptr<std::uint8_t>(u);
    for (int c = 0; c < J.cols; ++c) column[c] += enter[c] - leave[c];
  }
  return s;
}

std::vector<Aroi> select_arois(const cv::Mat& J, const AroiParams& params) {
  params.validate();
  if (J.type() != CV_8UC1) throw InputError("aROI selection: J must be CV_8UC1");
  const int l = params.side();
  const cv::Mat sal = saliency_map(J, l);
  std::vector<Aroi> out;
  if (sal.empty()) return out;
  const int m = sal.rows, n = sal.cols;
  const std::int32_t* s = sal.ptr<std::int32_t>(0);
  const size_t total = static_cast<size_t>(m) * n;
  std::int32_t smax = 0;
  for (size_t i = 0; i < total; ++i) smax = std::max(smax, s[i]);
  if (smax <= 0) return out;
  // Cutoff as an integer threshold: sigma >= cutoff*smax  <=>  sigma >= ceil(cutoff*smax) (and > 0).
  std::int32_t lo = static_cast<std::int32_t>(std::ceil(params.cutoff * smax - 1e-9));
  lo = std::max(lo, 1);

  // Counting sort: buckets indexed by smax - sigma so the most salient come first; within a bucket the
  // raster order is kept (stable), which fixes tie order.
  const size_t nb = static_cast<size_t>(smax - lo) + 1;
  std::vector<std::uint32_t> start(nb + 1, 0);
  size_t candidates = 0;
  for (size_t i = 0; i < total; ++i)
    if (s[i] >= lo) {
      ++start[static_cast<size_t>(smax - s[i]) + 1];
      ++candidates;
    }
  for (size_t b = 0; b < nb; ++b) start[b + 1] += start[b];
  std::vector<std::uint32_t> order(candidates);
  for (size_t i = 0; i < total; ++i)
    if (s[i] >= lo) order[start[static_cast<size_t>(smax - s[i])]++] = static_cast<std::uint32_t>(i);

  // Greedy disjoint selection with a mask of forbidden top-left corners.
  std::vector<std::uint8_t> taken(total, 0);
  const size_t cap = params.max_count > 0 ? static_cast<size_t>(params.max_count) : total;
  for (std::uint32_t idx : order) {
    if (taken[idx]) continue;
    const int u = static_cast<int>(idx / n), v = static_cast<int>(idx % n);
    out.push_back(Aroi{u, v, l, s[idx]});
    if (out.size() >= cap) break;
    const int r0 = std::max(0, u - l + 1), r1 = std::min(m, u + l);
    const int c0 = std::max(0, v - l + 1), c1 = std::min(n, v + l);
    for (int r = r0; r < r1; ++r) std::fill(taken.begin() + r * n + c0, taken.begin() + r * n + c1, 1);
  }
  return out;
}

}  // namespace dich
