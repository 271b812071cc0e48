// Shift estimation (thesis section 3.3, Eq. 3.15-3.17).
//
// Sign and unit: positive h = the repeat image content lies to the RIGHT of the teach content, in pixels of J
// (256 wide by default): teach column x is seen at repeat column x + h. A likelihood vector has 2*max_shift+1
// entries, index = h + max_shift, max_shift = width - w_c.
//
// Eq. 3.15 with per-offset NCC: teach column block k (columns w_c*k ... w_c*k + w_c - 1, full height; the
// width/w_c whole blocks) is correlated with the repeat J at every horizontal position x (Pearson NCC of the
// full-height w_c-wide windows, 0 for flat ones) and added at h = x - w_c*k. Eq. 3.16: the last w_r pair
// vectors are summed — by default aligned for the heading's drift rate and weighted by age (ShiftParams rate_max,
// half_life; both 0 = Eq. 3.16 as written). Eq. 3.17: h = weighted mean of h over the window round(h_prev) +- epsilon with weights
// max(s, 0); an all-zero window keeps the previous h and reports valid = false.
#pragma once

#include <deque>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dich/params.hpp"

namespace dich {

/// Eq. 3.15: the shift likelihood vector s_j of one (teach, repeat) pair of CV_8UC1 J's of equal size.
/// Throws InputError on type/size mismatch or when w_c exceeds the width.
std::vector<float> shift_likelihood(const cv::Mat& teach, const cv::Mat& repeat, int w_c);

struct ShiftResult {
  double h = 0.0;                     ///< shift estimate in J pixels (+ = repeat content to the right)
  bool valid = false;                 ///< false: no positive likelihood in the window, h kept from before
  int max_shift = 0;                  ///< likelihood[k] is for h = k - max_shift
  int window_lo = 0, window_hi = 0;   ///< shift range (inclusive) of the weighted mean
  int pairs = 0;                      ///< pair vectors summed
  std::vector<float> likelihood;      ///< Eq. 3.16 summed vector s-bar_j
  std::vector<float> pair_likelihood; ///< Eq. 3.15 vector s_j of this pair
  double rate = 0.0;                  ///< heading drift the sum was aligned for (J pixels per image)
};

/// Streaming Eq. 3.16-3.17 over successive (paired teach J, repeat J).
class ShiftEstimator {
 public:
  explicit ShiftEstimator(const ShiftParams& params);
  ShiftResult push(const cv::Mat& teach, const cv::Mat& repeat);
  /// The same with the pair's Eq. 3.15 vector already computed (shift_likelihood() with this estimator's w_c).
  ShiftResult push_likelihood(std::vector<float> pair_likelihood);
  int w_c() const { return p_.w_c; }
  /// The last result again, for a repeat image that shows no motion (the robot stands: no new evidence).
  const ShiftResult& hold() const { return last_; }
  void reset();
  double h() const { return h_; }

 private:
  std::vector<float> aligned_sum(double& best_rate) const;
  ShiftResult last_;
  ShiftParams p_;
  std::deque<std::vector<float>> recent_;
  bool have_h_ = false;
  double h_ = 0.0;
};

}  // namespace dich
