#include "dich/shift.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <tbb/parallel_for.h>

#include "similarity_kernels.hpp"  // DICH_X86_TARGET_CLONES

namespace dich {
namespace {

typedef float v16f __attribute__((vector_size(64)));

// acc[x] += t * row[x] for every non-zero teach pixel of a block: the cross terms of all offsets at once,
// 16 offsets at a time so the accumulators stay in registers, 8 such chunks per walk over the pixels (a pixel's
// value and row address are read once per 128 offsets). Each offset still adds the pixels' products in pixel
// order, so the sums are those of one chunk at a time. acc holds ceil(nx/16)*16 floats and every repeat row has
// 16 floats of slack, so the last chunk needs no bounds check. start[q]: the offset of pixel q's repeat row
// start plus its column.
DICH_X86_TARGET_CLONES
void block_cross(const float* __restrict rep, const std::size_t* __restrict start, const float* __restrict vals,
                 size_t count, int nx, float* __restrict acc) {
  constexpr int kGroup = 8;
  const int chunks = (nx + 15) / 16;
  int c0 = 0;
  for (; c0 + kGroup <= chunks; c0 += kGroup) {
    v16f a[kGroup] = {};
    for (size_t q = 0; q < count; ++q) {
      const float t = vals[q];
      const float* p = rep + start[q] + 16 * c0;
#pragma GCC unroll 8
      for (int c = 0; c < kGroup; ++c) {
        v16f r;
        __builtin_memcpy(&r, p + 16 * c, sizeof r);
        a[c] += t * r;
      }
    }
    for (int c = 0; c < kGroup; ++c) __builtin_memcpy(acc + 16 * (c0 + c), &a[c], sizeof a[c]);
  }
  for (; c0 < chunks; ++c0) {
    v16f a = {};
    for (size_t q = 0; q < count; ++q) {
      v16f r;
      __builtin_memcpy(&r, rep + start[q] + 16 * c0, sizeof r);
      a += vals[q] * r;
    }
    __builtin_memcpy(acc + 16 * c0, &a, sizeof a);
  }
}

}  // namespace

std::vector<float> shift_likelihood(const cv::Mat& teach, const cv::Mat& repeat, int w_c) {
  if (teach.type() != CV_8UC1 || repeat.type() != CV_8UC1 || teach.size() != repeat.size())
    throw InputError("shift: teach and repeat J must be CV_8UC1 of the same size");
  const int H = teach.rows, W = teach.cols;
  if (w_c < 1 || w_c > W) throw InputError("shift: w_c = " + std::to_string(w_c) + " exceeds J width " + std::to_string(W));
  const int max_shift = W - w_c, nx = W - w_c + 1;
  std::vector<float> s(static_cast<size_t>(2 * max_shift + 1), 0.0f);
  // Repeat J as float rows with 16 floats of slack (the kernel reads whole 16-offset chunks) and column sums.
  const size_t stride = static_cast<size_t>(W) + 16;
  std::vector<float> rep(static_cast<size_t>(H) * stride, 0.0f);
  std::vector<double> cs(W + 1, 0.0), cq(W + 1, 0.0);
  for (int r = 0; r < H; ++r) {
    const std::uint8_t* p = repeat.ptr<std::uint8_t>(r);
    for (int c = 0; c < W; ++c) {
      rep[static_cast<size_t>(r) * stride + c] = p[c];
      cs[c + 1] += p[c];
      cq[c + 1] += double(p[c]) * p[c];
    }
  }
  for (int c = 0; c < W; ++c) {
    cs[c + 1] += cs[c];
    cq[c + 1] += cq[c];
  }
  const double n = static_cast<double>(H) * w_c;
  std::vector<double> inv_r(nx), sum_r(nx);
  for (int x = 0; x < nx; ++x) {
    const double a = cs[x + w_c] - cs[x], b = cq[x + w_c] - cq[x];
    const double var_n = n * b - a * a;
    sum_r[x] = a;
    inv_r[x] = var_n > 0.5 ? std::sqrt(n / var_n) : 0.0;  // integer data: var_n is 0 or >= 1
  }
  // One task per teach column block (TBB); each block's NCC row is kept and the rows are added in block order,
  // so the sum is the same for any thread count.
  const int blocks = W / w_c;
  std::vector<std::vector<float>> block_ncc(static_cast<size_t>(blocks));
  tbb::parallel_for(0, blocks, [&](int k) {
    // The block's non-zero pixels, without a branch per pixel (their pattern is unpredictable): every pixel is
    // written and the count advances past the non-zero ones. The sums in integers: the same values as summing in
    // doubles (integers far below 2^53), without a chain of floating-point adds.
    std::vector<std::size_t> start(static_cast<size_t>(H) * w_c);
    std::vector<float> vals(start.size()), acc((nx + 15) / 16 * 16, 0.0f);
    size_t count = 0;
    std::int64_t sum = 0, sum_sq = 0;
    for (int r = 0; r < H; ++r) {
      const std::uint8_t* p = teach.ptr<std::uint8_t>(r) + k * w_c;
      for (int c = 0; c < w_c; ++c) {
        start[count] = static_cast<std::size_t>(r) * stride + static_cast<std::size_t>(c);
        vals[count] = p[c];
        count += p[c] != 0;
        sum += p[c];
        sum_sq += p[c] * p[c];
      }
    }
    const double a = static_cast<double>(sum), b = static_cast<double>(sum_sq);
    const double var_n = n * b - a * a;
    if (var_n < 0.5) return;  // flat teach column: NCC 0 at every offset
    const double inv_t = std::sqrt(n / var_n), mean_t = a / n;
    block_cross(rep.data(), start.data(), vals.data(), count, nx, acc.data());
    std::vector<float>& out = block_ncc[static_cast<size_t>(k)];
    out.resize(static_cast<size_t>(nx));
    for (int x = 0; x < nx; ++x) out[x] = static_cast<float>((acc[x] - mean_t * sum_r[x]) * inv_t * inv_r[x]);
  });
  for (int k = 0; k < blocks; ++k) {
    const std::vector<float>& v = block_ncc[static_cast<size_t>(k)];
    for (int x = 0; x < static_cast<int>(v.size()); ++x) s[static_cast<size_t>(x - k * w_c + max_shift)] += v[x];
  }
  return s;
}

ShiftEstimator::ShiftEstimator(const ShiftParams& params) : p_(params) { p_.validate(); }

// Eq. 3.16 generalised: the recent pair vectors, each moved by rate * age (linear interpolation) and weighted by
// age, summed; the rate whose sum has the highest peak wins. A steady heading gives rate 0, i.e. Eq. 3.16 (with
// equal weights when half_life = 0); a drifting heading lines the older peaks up with the newest instead of
// smearing them over the drift and lagging behind it.
// Softmax temperature of the rate blend in aligned_sum(), as a fraction of the best alignment's peak.
constexpr double kRateBlend = 0.01;

std::vector<float> ShiftEstimator::aligned_sum(double& best_rate) const {
  const size_t len = recent_.back().size();
  const int ages = static_cast<int>(recent_.size());
  std::vector<double> weight(static_cast<size_t>(ages));
  for (int a = 0; a < ages; ++a) weight[static_cast<size_t>(a)] = p_.half_life > 0 ? std::exp2(-a / p_.half_life) : 1.0;
  const double step = 0.25;
  const int steps = ages < 2 ? 0 : static_cast<int>(std::floor(p_.rate_max / step + 1e-9));  // one vector: nothing to align
  std::vector<std::vector<float>> sums(static_cast<size_t>(2 * steps + 1), std::vector<float>(len, 0.0f));
  std::vector<double> peaks(sums.size());
  for (int q = -steps; q <= steps; ++q) {
    const double rate = q * step;
    std::vector<float>& sum = sums[static_cast<size_t>(q + steps)];
    for (int a = 0; a < ages; ++a) {
      const std::vector<float>& v = recent_[recent_.size() - 1 - static_cast<size_t>(a)];
      const float w = static_cast<float>(weight[static_cast<size_t>(a)]);
      // aligned(h) = v(h - rate * a): an older peak at h_a lands at h_a + rate * a.
      const double off = rate * a;
      const int whole = static_cast<int>(std::floor(off));
      const float frac = static_cast<float>(off - whole);
      const std::int64_t n = static_cast<std::int64_t>(len);
      auto add = [&](std::int64_t x) {
        const std::int64_t s0 = x - whole, s1 = s0 - 1;
        const float v0 = s0 >= 0 && s0 < n ? v[static_cast<size_t>(s0)] : 0.0f;
        const float v1 = s1 >= 0 && s1 < n ? v[static_cast<size_t>(s1)] : 0.0f;
        sum[static_cast<size_t>(x)] += w * ((1.0f - frac) * v0 + frac * v1);
      };
      // Where both samples lie inside v, the same sum without the bounds checks, a loop the compiler vectorises
      // (the same operations per element, so the same floats).
      const std::int64_t lo = std::clamp<std::int64_t>(whole + 1, 0, n), hi = std::clamp<std::int64_t>(n + whole, lo, n);
      for (std::int64_t x = 0; x < lo; ++x) add(x);
      const float* in = v.data();
      float* out = sum.data();
      for (std::int64_t x = lo; x < hi; ++x) out[x] += w * ((1.0f - frac) * in[x - whole] + frac * in[x - whole - 1]);
      for (std::int64_t x = hi; x < n; ++x) add(x);
    }
    peaks[static_cast<size_t>(q + steps)] = *std::max_element(sum.begin(), sum.end());
  }
  // The rate whose alignment collects the most likelihood, blended with the rates that come close to it: a hard
  // choice between two nearly equal rates made the shift jump (1.4 J px on one image, from grey levels that
  // differed by one between a video and its imported record). Rates a few percent of the peak below the best
  // weigh almost nothing, so a clear winner is what it was; rate 0 wins exact ties (Eq. 3.16).
  size_t best = static_cast<size_t>(steps);
  for (size_t q = 0; q < peaks.size(); ++q)
    if (peaks[q] > peaks[best] * (1.0 + 1e-6)) best = q;
  if (peaks.size() == 1 || !(peaks[best] > 0)) {
    best_rate = (static_cast<double>(best) - steps) * step;
    return sums[best];
  }
  const double temperature = kRateBlend * peaks[best];
  std::vector<float> out(len, 0.0f);
  double total = 0, rate_sum = 0;
  for (size_t q = 0; q < peaks.size(); ++q) {
    const double w = std::exp((peaks[q] - peaks[best]) / temperature);
    if (w < 1e-4) continue;  // exp(-9.2): more than 9 % below the best
    for (size_t x = 0; x < len; ++x) out[x] += static_cast<float>(w) * sums[q][x];
    total += w;
    rate_sum += w * (static_cast<double>(q) - steps) * step;
  }
  for (float& x : out) x = static_cast<float>(x / total);
  best_rate = rate_sum / total;
  return out;
}

void ShiftEstimator::reset() {
  recent_.clear();
  have_h_ = false;
  h_ = 0.0;
  last_ = ShiftResult{};
}

ShiftResult ShiftEstimator::push(const cv::Mat& teach, const cv::Mat& repeat) {
  return push_likelihood(shift_likelihood(teach, repeat, p_.w_c));
}

ShiftResult ShiftEstimator::push_likelihood(std::vector<float> pair_likelihood) {
  ShiftResult r;
  r.pair_likelihood = std::move(pair_likelihood);
  recent_.push_back(r.pair_likelihood);
  while (recent_.size() > static_cast<size_t>(p_.w_r)) recent_.pop_front();
  for (const auto& v : recent_)
    if (v.size() != r.pair_likelihood.size()) throw InputError("shift: J size changed mid-stream");
  r.likelihood = aligned_sum(r.rate);
  r.pairs = static_cast<int>(recent_.size());
  r.max_shift = static_cast<int>(r.likelihood.size() / 2);
  const int M = r.max_shift;
  int lo = -M, hi = M;
  if (have_h_) {
    const int c = static_cast<int>(std::lround(h_));
    lo = c - p_.epsilon;
    hi = c + p_.epsilon;
  } else if (p_.start == ShiftStart::around_argmax) {
    const int c = static_cast<int>(std::max_element(r.likelihood.begin(), r.likelihood.end()) - r.likelihood.begin()) - M;
    lo = c - p_.epsilon;
    hi = c + p_.epsilon;
  }
  lo = std::max(lo, -M);
  hi = std::min(hi, M);
  r.window_lo = lo;
  r.window_hi = hi;
  // Weights above a floor of peak_floor x the window's peak: the broad base of the likelihood (overlap falls off
  // with |h|, so the base leans towards 0) would otherwise pull the weighted mean off the peak.
  float peak = 0.0f;
  for (int h = lo; h <= hi; ++h) peak = std::max(peak, r.likelihood[static_cast<size_t>(h + M)]);
  const float floor = static_cast<float>(p_.peak_floor) * peak;
  double sw = 0, swh = 0;
  for (int h = lo; h <= hi; ++h) {
    const double w = std::max(0.0f, r.likelihood[static_cast<size_t>(h + M)] - floor);
    sw += w;
    swh += w * h;
  }
  if (sw > 0) {
    h_ = swh / sw;
    have_h_ = true;
    r.valid = true;
  }
  r.h = h_;
  last_ = r;
  return r;
}

}  // namespace dich
