// Regions of interest (thesis section 3.2.1, Eq. 3.4, Algorithm 1) and the integral images they rest on
// (appendix B.2, Eq. B.7-B.9).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dich/params.hpp"

namespace dich {

/// Summed-area table of a CV_8U image (Eq. B.7), one extra zero row/column so sums need no branches.
class IntegralImage {
 public:
  IntegralImage() = default;
  /// squares = true builds the table of I∘I (Eq. B.10) instead of I.
  explicit IntegralImage(const cv::Mat& image, bool squares = false);
  /// Sum of image[r0:r1, c0:c1] (half-open, Eq. B.9). Requires 0 <= r0 <= r1 <= rows, same for columns.
  std::int64_t sum(int r0, int c0, int r1, int c1) const {
    const std::int64_t* a = table_.data();
    const size_t s = stride_;
    return a[r1 * s + c1] - a[r0 * s + c1] - a[r1 * s + c0] + a[r0 * s + c0];
  }
  int rows() const { return rows_; }
  int cols() const { return cols_; }

 private:
  std::vector<std::int64_t> table_;
  int rows_ = 0, cols_ = 0;
  size_t stride_ = 0;
};

/// An aROI: the l x l square of J' with top-left (row, col) (thesis (u, v, l)).
struct Aroi {
  int row = 0;
  int col = 0;
  int size = 0;
  int saliency = 0;  ///< Eq. 3.4 sum of J' inside the square.
};

/// Eq. 3.4 saliency map Sigma of a CV_8U J for aROI side l: CV_32S, (rows-l+1) x (cols-l+1); empty if J is
/// smaller than l.
cv::Mat saliency_map(const cv::Mat& J, int l);

/// Algorithm 1: disjoint aROIs in decreasing saliency order (ties: raster order of the top-left corner),
/// keeping those with saliency > 0 and >= cutoff * max saliency, at most max_count. Linear time: counting
/// (bucket) sort by saliency, then one pass with a mask. "Disjoint" means exactly that: two selected squares
/// never overlap (|du| >= l or |dv| >= l); the thesis' mask E[u-l:u+l, v-l:v+l] would also reject squares that
/// merely touch on the top/left side. Throws InputError if J is not CV_8UC1.
std::vector<Aroi> select_arois(const cv::Mat& J, const AroiParams& params);

}  // namespace dich
