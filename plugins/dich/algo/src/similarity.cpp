#include "dich/similarity.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/core.hpp>

#include "dich/teach_memory.hpp"

namespace dich {
namespace {

constexpr int kLanes = 32;  // offsets per SIMD chunk: 2*beta+1 = 25 fits one chunk at Table 5.1 values

// 16 floats as one value: one zmm register on AVX-512, two ymm on AVX2, four xmm otherwise. Written with GCC
// vector extensions because the auto-vectorizer did not keep the accumulators in registers.
typedef float v16f __attribute__((vector_size(64)));

// Cross terms sum_p T[p] * P[window(dy, dx) + p] for all offsets of one aROI, as (2beta+1) rows of
// n_chunks*kLanes floats. Two offset rows (dy, dy+1) are done per pass with four independent accumulators
// (one 32-float row each, in registers) sharing the template walk, which hides the FMA latency; a template
// row is skipped when both teach rows are empty across the neighbourhood width.
// Compiled for AVX-512, AVX2+FMA and baseline x86-64; the loader picks the best one for the CPU.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
void cross_terms(const float* __restrict padded, size_t stride, const std::uint16_t* __restrict prefix,
                 size_t prefix_stride, int u, int v, int l, int beta, const SparsePixel* __restrict px,
                 const std::uint32_t* __restrict row_start, int n_chunks, float* __restrict acc) {
  static_assert(kLanes == 32, "two v16f per chunk");
  const int nd = 2 * beta + 1;
  const int span = l + 2 * beta;
  for (int dyi = 0; dyi < nd; dyi += 2) {
    const bool two = dyi + 1 < nd;  // the last pass of an odd count reads one spare row (padded_ has it)
    for (int ch = 0; ch < n_chunks; ++ch) {
      v16f a0 = {}, a1 = {}, b0 = {}, b1 = {};
      for (int r = 0; r < l; ++r) {
        const std::uint32_t qb = row_start[r], qe = row_start[r + 1];
        if (qb == qe) continue;
        const int R = u + r + dyi;
        const std::uint16_t* pr = prefix + static_cast<size_t>(R) * prefix_stride;
        const bool empty0 = pr[v + span] == pr[v];
        const bool empty1 = !two || pr[prefix_stride + v + span] == pr[prefix_stride + v];
        if (empty0 && empty1) continue;
        const float* row = padded + static_cast<size_t>(R) * stride + v + ch * kLanes;
        for (std::uint32_t q = qb; q < qe; ++q) {
          const float t = px[q].value;
          const float* s = row + px[q].col;
          v16f x0, x1, y0, y1;
          __builtin_memcpy(&x0, s, sizeof x0);
          __builtin_memcpy(&x1, s + 16, sizeof x1);
          __builtin_memcpy(&y0, s + stride, sizeof y0);
          __builtin_memcpy(&y1, s + stride + 16, sizeof y1);
          a0 += t * x0;
          a1 += t * x1;
          b0 += t * y0;
          b1 += t * y1;
        }
      }
      float* o = acc + (static_cast<size_t>(dyi) * n_chunks + ch) * kLanes;
      __builtin_memcpy(o, &a0, sizeof a0);
      __builtin_memcpy(o + 16, &a1, sizeof a1);
      if (two) {
        float* o2 = o + static_cast<size_t>(n_chunks) * kLanes;
        __builtin_memcpy(o2, &b0, sizeof b0);
        __builtin_memcpy(o2 + 16, &b1, sizeof b1);
      }
    }
  }
}

struct Kernel {
  int nd, n_chunks;
};

inline Kernel kernel_shape(int beta) {
  const int nd = 2 * beta + 1;
  return Kernel{nd, (nd + kLanes - 1) / kLanes};
}

// Shared epilogue: NCC from cross terms; calls f(dyi, dxi, ncc) for every valid offset.
template <typename F>
void for_each_ncc(const TeachFeatures& t, const RepeatFeatures::Template& tp, const float* acc, Kernel k,
                  BorderMode border, F&& f) {
  const int u = tp.roi.row, v = tp.roi.col, beta = t.beta_, l = t.l_;
  const size_t accw = static_cast<size_t>(k.n_chunks) * kLanes;
  int dy0 = 0, dy1 = k.nd, dx0 = 0, dx1 = k.nd;
  if (border == BorderMode::clip) {  // window top-left (u+dy, v+dx) must lie in [0, rows-l] x [0, cols-l]
    dy0 = std::max(0, beta - u);
    dy1 = std::min(k.nd, t.rows_ - l - u + beta + 1);
    dx0 = std::max(0, beta - v);
    dx1 = std::min(k.nd, t.cols_ - l - v + beta + 1);
  }
  const float mean = static_cast<float>(tp.mean), inv_t = static_cast<float>(tp.inv_norm);
  for (int dyi = dy0; dyi < dy1; ++dyi) {
    const float* a = acc + static_cast<size_t>(dyi) * accw;
    const size_t w = static_cast<size_t>(u + dyi) * t.window_stride_ + v;  // padded window coordinates
    const float* ws = t.window_sum_.data() + w;
    const float* wi = t.window_inv_.data() + w;
    for (int dxi = dx0; dxi < dx1; ++dxi) f(dyi, dxi, (a[dxi] - mean * ws[dxi]) * inv_t * wi[dxi]);
  }
}

void compute_cross(const TeachFeatures& t, const RepeatFeatures& rf, size_t k, Kernel ks, std::vector<float>& acc) {
  const auto& tp = rf.templates[k];
  acc.resize(static_cast<size_t>(ks.nd) * ks.n_chunks * kLanes);
  cross_terms(t.padded_.data(), t.stride_, t.row_prefix_.data(), t.prefix_stride_, tp.roi.row, tp.roi.col, t.l_,
              t.beta_, rf.pixels.data(), rf.row_start.data() + tp.first_row, ks.n_chunks, acc.data());
}

void check_compatible(const TeachFeatures& t, const RepeatFeatures& rf) {
  if (t.rows_ != rf.rows || t.cols_ != rf.cols)
    throw InputError("similarity: teach J is " + std::to_string(t.cols_) + "x" + std::to_string(t.rows_) +
                     " but repeat J is " + std::to_string(rf.cols) + "x" + std::to_string(rf.rows));
  if (!rf.templates.empty() && rf.templates.front().roi.size != t.l_)
    throw InputError("similarity: aROI side " + std::to_string(rf.templates.front().roi.size) +
                     " does not match the teach features' l = " + std::to_string(t.l_));
}

}  // namespace

RepeatFeatures make_repeat_features(const cv::Mat& J, const AroiParams& params) {
  RepeatFeatures rf;
  rf.rows = J.rows;
  rf.cols = J.cols;
  const std::vector<Aroi> arois = select_arois(J, params);
  const int l = params.side();
  const double n = static_cast<double>(l) * l;
  for (const Aroi& a : arois) {
    RepeatFeatures::Template tp;
    tp.roi = a;
    tp.first_row = static_cast<std::uint32_t>(rf.row_start.size());
    std::int64_t s = 0, s2 = 0;
    for (int r = 0; r < l; ++r) {
      rf.row_start.push_back(static_cast<std::uint32_t>(rf.pixels.size()));
      const std::uint8_t* p = J.ptr<std::uint8_t>(a.row + r) + a.col;
      for (int c = 0; c < l; ++c)
        if (p[c]) {
          rf.pixels.push_back(SparsePixel{static_cast<std::uint16_t>(r), static_cast<std::uint16_t>(c),
                                          static_cast<float>(p[c])});
          s += p[c];
          s2 += static_cast<std::int64_t>(p[c]) * p[c];
        }
    }
    rf.row_start.push_back(static_cast<std::uint32_t>(rf.pixels.size()));
    const std::int64_t var_n = static_cast<std::int64_t>(n) * s2 - s * s;  // n^2 * variance, exact
    tp.sum = static_cast<double>(s);
    tp.mean = tp.sum / n;
    tp.inv_norm = var_n > 0 ? std::sqrt(n / static_cast<double>(var_n)) : 0.0;
    rf.templates.push_back(tp);
  }
  return rf;
}

TeachFeatures::TeachFeatures(const cv::Mat& J, int l, int beta) : l_(l), beta_(beta), rows_(J.rows), cols_(J.cols) {
  if (J.type() != CV_8UC1) throw InputError("teach features: J must be CV_8UC1");
  if (l < 1 || beta < 0 || J.rows < l || J.cols < l)
    throw InputError("teach features: J of " + std::to_string(J.cols) + "x" + std::to_string(J.rows) +
                     " is smaller than the aROI side " + std::to_string(l));
  const int prow = rows_ + 2 * beta, pcol = cols_ + 2 * beta;
  const Kernel ks = kernel_shape(beta);
  // Slack so the kernel may read n_chunks*kLanes floats from any neighbourhood start without bounds checks.
  stride_ = static_cast<size_t>(pcol) + static_cast<size_t>(ks.n_chunks) * kLanes;
  padded_.assign(static_cast<size_t>(prow + 1) * stride_, 0.0f);  // +1 spare row: see cross_terms
  prefix_stride_ = static_cast<size_t>(pcol) + 1;
  row_prefix_.assign(static_cast<size_t>(prow + 1) * prefix_stride_, 0);
  cv::Mat pad = cv::Mat::zeros(prow, pcol, CV_8UC1);
  J.copyTo(pad(cv::Rect(beta, beta, cols_, rows_)));
  for (int r = 0; r < prow; ++r) {
    const std::uint8_t* p = pad.ptr<std::uint8_t>(r);
    float* o = padded_.data() + static_cast<size_t>(r) * stride_;
    std::uint16_t* pre = row_prefix_.data() + static_cast<size_t>(r) * prefix_stride_;
    for (int c = 0; c < pcol; ++c) {
      o[c] = p[c];
      pre[c + 1] = static_cast<std::uint16_t>(pre[c] + (p[c] != 0));
    }
  }
  const IntegralImage s1(pad), s2(pad, true);
  const int wr = prow - l + 1, wc = pcol - l + 1;
  window_stride_ = static_cast<size_t>(wc);
  window_sum_.resize(static_cast<size_t>(wr) * wc);
  window_inv_.resize(static_cast<size_t>(wr) * wc);
  const std::int64_t n = static_cast<std::int64_t>(l) * l;
  for (int r = 0; r < wr; ++r)
    for (int c = 0; c < wc; ++c) {
      const std::int64_t a = s1.sum(r, c, r + l, c + l), b = s2.sum(r, c, r + l, c + l);
      const std::int64_t var_n = n * b - a * a;  // n^2 * variance, exact in integers
      const size_t i = static_cast<size_t>(r) * wc + c;
      window_sum_[i] = static_cast<float>(a);
      window_inv_[i] = var_n > 0 ? static_cast<float>(std::sqrt(static_cast<double>(n) / var_n)) : 0.0f;
    }
}

size_t TeachFeatures::bytes() const {
  return padded_.size() * sizeof(float) + row_prefix_.size() * sizeof(std::uint16_t) +
         (window_sum_.size() + window_inv_.size()) * sizeof(float);
}

void neighbourhood_ncc(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border,
                       float* out) {
  check_compatible(teach, repeat);
  const Kernel ks = kernel_shape(teach.beta_);
  std::fill(out, out + static_cast<size_t>(ks.nd) * ks.nd, std::numeric_limits<float>::quiet_NaN());
  const auto& tp = repeat.templates.at(k);  // a flat template has inv_norm 0, so every NCC below is 0
  std::vector<float> acc;
  compute_cross(teach, repeat, k, ks, acc);
  for_each_ncc(teach, tp, acc.data(), ks, border,
               [&](int dyi, int dxi, float c) { out[dyi * ks.nd + dxi] = c; });
}

float aroi_similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border) {
  const auto& tp = repeat.templates.at(k);
  if (tp.inv_norm == 0.0) return 0.0f;  // flat template: NCC 0 everywhere
  const Kernel ks = kernel_shape(teach.beta_);
  // Whole neighbourhood empty in the teach image: every window is flat, NCC 0.
  const int span = teach.l_ + 2 * teach.beta_;
  bool any = false;
  for (int r = 0; r < span && !any; ++r) {
    const std::uint16_t* pr = teach.row_prefix_.data() + static_cast<size_t>(tp.roi.row + r) * teach.prefix_stride_;
    any = pr[tp.roi.col + span] != pr[tp.roi.col];
  }
  if (!any) return 0.0f;
  thread_local std::vector<float> acc;
  compute_cross(teach, repeat, k, ks, acc);
  float best = -std::numeric_limits<float>::infinity();
  for_each_ncc(teach, tp, acc.data(), ks, border, [&](int, int, float c) { best = std::max(best, c); });
  return std::isfinite(best) ? best : 0.0f;
}

double similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, BorderMode border) {
  check_compatible(teach, repeat);
  double s = 0.0;
  for (size_t k = 0; k < repeat.templates.size(); ++k) s += aroi_similarity(teach, repeat, k, border);
  return s;
}

TeachFeatureCache::TeachFeatureCache(std::shared_ptr<const TeachMemory> memory, int l, int beta, size_t capacity)
    : memory_(std::move(memory)), l_(l), beta_(beta), capacity_(std::max<size_t>(capacity, 1)) {
  if (!memory_) throw InputError("teach feature cache: no teach memory");
}

std::shared_ptr<const TeachFeatures> TeachFeatureCache::get(size_t i) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = map_.find(i);
    if (it != map_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.second);
      return it->second.first;
    }
    ++misses_;
  }
  auto f = std::make_shared<const TeachFeatures>(memory_->image(i), l_, beta_);  // outside the lock
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = map_.find(i);
  if (it != map_.end()) return it->second.first;  // another thread was faster
  lru_.push_front(i);
  map_.emplace(i, std::make_pair(f, lru_.begin()));
  while (map_.size() > capacity_) {
    map_.erase(lru_.back());
    lru_.pop_back();
  }
  return f;
}

size_t TeachFeatureCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

}  // namespace dich
