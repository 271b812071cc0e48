#include "dich/similarity.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <opencv2/core.hpp>

#include "dich/teach_memory.hpp"
#include "similarity_kernels.hpp"

#if defined(__aarch64__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

namespace dich {
namespace {

using namespace detail;

// Cross terms sum_p T[p] * P[window(dy, dx) + p] for all offsets of one aROI, as (2beta+1) rows of
// n_chunks*kLanes floats. Two offset rows (dy, dy+1) are done per pass with four independent accumulators
// (one 32-float row each, in registers) sharing the template walk, which hides the FMA latency; a template
// row is skipped when both teach rows are empty across the neighbourhood width.
// Compiled for AVX-512, AVX2+FMA and baseline x86-64; the loader picks the best one for the CPU.
DICH_X86_TARGET_CLONES
void cross_terms(const float* __restrict padded, size_t stride, const std::uint64_t* __restrict mask,
                 size_t mask_words, int u, int v, int l, int beta, const SparsePixel* __restrict px,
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
        if (rows_empty(mask, mask_words, R, two ? 2 : 1, v, v + span)) continue;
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

// Bit c of mask[c / 64]: row[c] != 0, for c < n (the words' other bits 0). Eight bytes at a time: a byte's high
// bit of ((x & 0x7f..) + 0x7f..) | x is set iff the byte is non-zero, and the multiply gathers the 8 high bits.
void nonzero_bits(const std::uint8_t* row, int n, std::uint64_t* mask) {
  std::fill(mask, mask + (n + 63) / 64, 0);
  int c = 0;
  for (; c + 8 <= n; c += 8) {
    std::uint64_t x;
    std::memcpy(&x, row + c, sizeof x);
    const std::uint64_t high = (((x & 0x7f7f7f7f7f7f7f7fULL) + 0x7f7f7f7f7f7f7f7fULL) | x) & 0x8080808080808080ULL;
    const std::uint64_t bits = ((high >> 7) * 0x0102040810204080ULL) >> 56;  // bit i = byte i
    mask[c >> 6] |= bits << (c & 63);
  }
  for (; c < n; ++c) mask[c >> 6] |= static_cast<std::uint64_t>(row[c] != 0) << (c & 63);
}

// One row of window statistics (Eq. B.10-B.17) from the sums over l rows of the row sums of values (va) and of
// squares (vq): the window sum and 1 / ||I - mean I|| (0 when flat), n = l^2 (window_stats_row_avx512 does the same
// 8 windows at a time: computed one window at a time this was half of the rebuild).
void window_stats_row(const std::int64_t* va, const std::int64_t* vq, int wc, std::int64_t n, float* ws, float* wi) {
#if defined(__x86_64__)
  static const bool avx512 =
      __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
  if (avx512) return window_stats_row_avx512(va, vq, wc, n, ws, wi);
#endif
  for (int c = 0; c < wc; ++c) {
    const std::int64_t var_n = n * vq[c] - va[c] * va[c];  // n^2 * variance, exact in integers
    ws[c] = static_cast<float>(va[c]);
    wi[c] = var_n > 0 ? static_cast<float>(std::sqrt(static_cast<double>(n) / static_cast<double>(var_n))) : 0.0f;
  }
}

// The column sums of the next window row: the row entering the l rows added, the one leaving subtracted.
DICH_X86_TARGET_CLONES
void slide_columns(std::int32_t* __restrict col_a, std::int32_t* __restrict col_q, const std::uint8_t* __restrict enter,
                   const std::uint8_t* __restrict leave, int n) {
  for (int c = 0; c < n; ++c) {
    const std::int32_t e = enter[c], x = leave[c];
    col_a[c] += e - x;
    col_q[c] += e * e - x * x;
  }
}

#if defined(__x86_64__)
NccKernel detect_kernel() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512vnni") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi"))
    return NccKernel::vnni512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("avxvnni")) return NccKernel::avxvnni;
  if (__builtin_cpu_supports("avx2")) return NccKernel::avx2;
  return NccKernel::float_simd;
}
#elif defined(__aarch64__)
// The kernel's view of the CPU (also what qemu-aarch64 -cpu ... emulates): UDOT/SDOT are FEAT_DotProd.
NccKernel detect_kernel() { return (getauxval(AT_HWCAP) & HWCAP_ASIMDDP) ? NccKernel::neon_dotprod : NccKernel::float_simd; }
#else
NccKernel detect_kernel() { return NccKernel::float_simd; }
#endif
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

const char* kernel_name(NccKernel k) {
  switch (k) {
    case NccKernel::automatic: return "automatic";
    case NccKernel::float_simd: return "float_simd";
    case NccKernel::avx2: return "avx2";
    case NccKernel::vnni512: return "vnni512";
    case NccKernel::avxvnni: return "avxvnni";
    case NccKernel::neon_dotprod: return "neon_dotprod";
  }
  return "?";
}

// The int8 kernel (resolved) must find the word lists it reads: segments for vnni512, runs for the others.
void check_words_for(const RepeatFeatures& rf, NccKernel kernel) {
  const bool want_segments = kernel == NccKernel::vnni512, have_segments = rf.kernel == NccKernel::vnni512;
  if (want_segments != have_segments || rf.kernel == NccKernel::float_simd)
    throw InputError(std::string("similarity: these repeat features were prepared for the ") + kernel_name(rf.kernel) +
                     " kernel, not for " + kernel_name(kernel) + ": build them for the kernel that runs");
}

// int8 path: int32 cross terms in iacc (rows of 2*n_chunks*16 offsets); false when it does not apply.
bool compute_cross_int(const TeachFeatures& t, const RepeatFeatures& rf, size_t k, Kernel ks, NccKernel kernel,
                       std::vector<std::int32_t>& iacc) {
  const auto& tp = rf.templates[k];
  if (kernel == NccKernel::float_simd || !t.small_ || !tp.small || t.bytes_.empty()) return false;
  check_words_for(rf, kernel);
  // Rows rounded up to whole passes; the padding rows are computed (from the spare rows) and dropped.
  const int n16 = 2 * ks.n_chunks;
  const int rows = (ks.nd + kMaxRowsPerPass - 1) / kMaxRowsPerPass * kMaxRowsPerPass + kMaxRowsPerPass;
  iacc.resize(static_cast<size_t>(rows) * n16 * 16);
  TemplateRuns tr;
  for (int K = 0; K < 4; ++K) {
    tr.run[K] = rf.runs[K].data() + tp.first_run[K];
    tr.count[K] = tp.run_count[K];
  }
  tr.segment = rf.segments.data() + tp.first_segment;
  tr.segments = tp.segment_count;
  tr.segment_words = rf.segment_words.data();
  for (int K = 0; K < 3; ++K) {
    tr.stretch_run[K] = rf.stretch_runs[K].data() + tp.first_stretch_run[K];
    tr.stretch_count[K] = tp.stretch_run_count[K];
  }
  switch (kernel) {
#if defined(__x86_64__)
    case NccKernel::vnni512:
      cross_terms_vnni512(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr, iacc.data());
      return true;
    case NccKernel::avxvnni:
      cross_terms_avxvnni(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr, iacc.data());
      return true;
    case NccKernel::avx2:
      cross_terms_avx2(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr,
                       int16_group(t.max_value_, tp.max_value), iacc.data());
      return true;
#elif defined(__aarch64__)
    case NccKernel::neon_dotprod:
      cross_terms_neon_dotprod(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr, iacc.data());
      return true;
#endif
    default:
      return false;  // resolve_kernel gives only kernels this architecture has
  }
}

// The fused vector epilogue of an int8 kernel (the scalar for_each_ncc cost as much as the cross terms themselves).
using BestNcc = float (*)(const std::int32_t*, size_t, const float*, const float*, size_t, int, int, int, int, float,
                          float);
BestNcc best_ncc_for(NccKernel kernel) {
#if defined(__x86_64__)
  return kernel == NccKernel::vnni512 ? best_ncc_avx512 : best_ncc_avx2;
#elif defined(__aarch64__)
  (void)kernel;
  return best_ncc_neon;
#else
  (void)kernel;
  return nullptr;
#endif
}

void compute_cross(const TeachFeatures& t, const RepeatFeatures& rf, size_t k, Kernel ks, NccKernel kernel,
                   std::vector<float>& acc) {
  const auto& tp = rf.templates[k];
  acc.resize(static_cast<size_t>(ks.nd) * ks.n_chunks * kLanes);
  thread_local std::vector<std::int32_t> iacc;
  if (compute_cross_int(t, rf, k, ks, resolve_kernel(kernel), iacc)) {
    for (size_t i = 0; i < acc.size(); ++i) acc[i] = static_cast<float>(iacc[i]);
    return;
  }
  if (t.padded_.empty())
    throw InputError("similarity: these teach features were prepared for the int8 kernels only; build them with "
                     "NccKernel::float_simd to use the float kernel");
  cross_terms(t.padded_.data(), t.stride_, t.row_mask_.data(), t.mask_words_, tp.roi.row, tp.roi.col, t.l_,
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

RepeatFeatures make_repeat_features(const cv::Mat& J, const AroiParams& params, NccKernel kernel) {
  return make_repeat_features(J, select_arois(J, params), params, kernel);
}

RepeatFeatures make_repeat_features(const cv::Mat& J, const std::vector<Aroi>& arois, const AroiParams& params,
                                    NccKernel kernel) {
  if (J.type() != CV_8UC1) throw InputError("repeat features: J must be CV_8UC1");
  const int l = params.side();
  for (const Aroi& a : arois)
    if (a.size != l || a.row < 0 || a.col < 0 || a.row + l > J.rows || a.col + l > J.cols)
      throw InputError("repeat features: an aROI of side " + std::to_string(a.size) + " at (" + std::to_string(a.row) +
                       ", " + std::to_string(a.col) + ") does not fit J (" + std::to_string(J.cols) + "x" +
                       std::to_string(J.rows) + ", side " + std::to_string(l) + ")");
  RepeatFeatures rf;
  rf.rows = J.rows;
  rf.cols = J.cols;
  rf.kernel = resolve_kernel(kernel);
  // Only the word lists of the kernel that will run: the two kinds hold the same words, in as much memory as the
  // rest of the features.
  const bool segments = rf.kernel == NccKernel::vnni512, runs = !segments && rf.kernel != NccKernel::float_simd;
  const double n = static_cast<double>(l) * l;
  const int nq = (l + 3) / 4;
  std::vector<std::uint32_t> dense;  // one template's words, [q * l + r]
  for (const Aroi& a : arois) {
    RepeatFeatures::Template tp;
    tp.roi = a;
    tp.repeat_col = a.col;
    tp.first_row = static_cast<std::uint32_t>(rf.row_start.size());
    for (int K = 0; K < 4; ++K) tp.first_run[K] = static_cast<std::uint32_t>(rf.runs[K].size());
    tp.first_segment = static_cast<std::uint32_t>(rf.segments.size());
    for (int K = 0; K < 3; ++K) tp.first_stretch_run[K] = static_cast<std::uint32_t>(rf.stretch_runs[K].size());
    dense.assign(static_cast<size_t>(l) * nq, 0u);
    for (int r = 0; r < l; ++r) {
      const std::uint8_t* p = J.ptr<std::uint8_t>(a.row + r) + a.col;
      for (int c = 0; c < l; ++c) {
        if (p[c] > 127) tp.small = false;
        tp.max_value = std::max(tp.max_value, p[c]);
        dense[static_cast<size_t>(c / 4) * l + r] |= static_cast<std::uint32_t>(p[c]) << (8 * (c % 4));
      }
    }
    for (int q = 0; q < nq; ++q) {  // maximal vertical runs of non-zero words, cut into pieces of at most 4
      const std::uint32_t* col = dense.data() + static_cast<size_t>(q) * l;
      for (int r = 0; runs && r < l;) {
        if (!col[r]) {
          ++r;
          continue;
        }
        int K = 1;
        while (K < 4 && r + K < l && col[r + K]) ++K;
        QuadRun run{static_cast<std::uint16_t>(r), static_cast<std::uint16_t>(q), {0, 0, 0, 0}};
        for (int i = 0; i < K; ++i) run.value[i] = col[r + i];
        rf.runs[K - 1].push_back(run);
        r += K;
      }
      for (int r = 0; segments && r < l;) {  // the same words as whole stretches (the AVX-512 kernel's segments)
        if (!col[r]) {
          ++r;
          continue;
        }
        int n = 1;
        while (r + n < l && col[r + n]) ++n;
        if (n >= 4) {
          rf.segments.push_back(RepeatFeatures::Segment{static_cast<std::uint16_t>(r), static_cast<std::uint16_t>(q),
                                                        static_cast<std::uint32_t>(n),
                                                        static_cast<std::uint32_t>(rf.segment_words.size())});
          rf.segment_words.insert(rf.segment_words.end(), col + r, col + r + n);
        } else {
          QuadRun run{static_cast<std::uint16_t>(r), static_cast<std::uint16_t>(q), {0, 0, 0, 0}};
          for (int i = 0; i < n; ++i) run.value[i] = col[r + i];
          rf.stretch_runs[n - 1].push_back(run);
        }
        r += n;
      }
    }
    for (int K = 0; K < 4; ++K) tp.run_count[K] = static_cast<std::uint32_t>(rf.runs[K].size() - tp.first_run[K]);
    tp.segment_count = static_cast<std::uint32_t>(rf.segments.size() - tp.first_segment);
    for (int K = 0; K < 3; ++K)
      tp.stretch_run_count[K] = static_cast<std::uint32_t>(rf.stretch_runs[K].size() - tp.first_stretch_run[K]);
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

TeachFeatures::TeachFeatures(const cv::Mat& J, int l, int beta, NccKernel kernel) { rebuild(J, l, beta, kernel); }

void TeachFeatures::rebuild(const cv::Mat& J, int l, int beta, NccKernel kernel) {
  l_ = l;
  beta_ = beta;
  rows_ = J.rows;
  cols_ = J.cols;
  if (J.type() != CV_8UC1) throw InputError("teach features: J must be CV_8UC1");
  if (l < 1 || beta < 0 || J.rows < l || J.cols < l)
    throw InputError("teach features: J of " + std::to_string(J.cols) + "x" + std::to_string(J.rows) +
                     " is smaller than the aROI side " + std::to_string(l));
  const int prow = rows_ + 2 * beta, pcol = cols_ + 2 * beta;
  const Kernel ks = kernel_shape(beta);
  cv::Mat pad = cv::Mat::zeros(prow, pcol, CV_8UC1);
  J.copyTo(pad(cv::Rect(beta, beta, cols_, rows_)));
  double jmax = 0;
  cv::minMaxLoc(J, nullptr, &jmax);
  small_ = jmax <= 127;
  max_value_ = static_cast<int>(jmax);
  const NccKernel use = small_ ? resolve_kernel(kernel) : NccKernel::float_simd;

  // Non-zero mask, with spare all-zero rows for the kernels' last passes (see below).
  mask_words_ = static_cast<size_t>(pcol + 63) / 64;
  row_mask_.assign(static_cast<size_t>(prow + kMaxRowsPerPass) * mask_words_, 0);
  for (int r = 0; r < prow; ++r)
    nonzero_bits(pad.ptr<std::uint8_t>(r), pcol, row_mask_.data() + static_cast<size_t>(r) * mask_words_);
  bytes_.clear();
  padded_.clear();
  if (use == NccKernel::float_simd) {
    // Slack so the float kernel may read n_chunks*kLanes floats from any neighbourhood start without bounds checks.
    stride_ = static_cast<size_t>(pcol) + static_cast<size_t>(ks.n_chunks) * kLanes;
    padded_.assign(static_cast<size_t>(prow + 1) * stride_, 0.0f);  // +1 spare row: see cross_terms
    for (int r = 0; r < prow; ++r) {
      const std::uint8_t* p = pad.ptr<std::uint8_t>(r);
      float* o = padded_.data() + static_cast<size_t>(r) * stride_;
      for (int c = 0; c < pcol; ++c) o[c] = p[c];
    }
  } else {
    // The int8 kernels read 64 (VNNI) or 16 (AVX2) bytes from column v + 16 ch + 4q (NEON: 16 bytes from up to 3
    // columns further), and their last pass up to kMaxRowsPerPass - 1 rows past the end: all inside.
    bytes_stride_ = static_cast<size_t>(pcol) + static_cast<size_t>(ks.n_chunks) * 2 * 16 + 64;
    bytes_.assign(static_cast<size_t>(prow + kMaxRowsPerPass) * bytes_stride_, 0);
    for (int r = 0; r < prow; ++r) std::memcpy(bytes_.data() + static_cast<size_t>(r) * bytes_stride_, pad.ptr(r), pcol);
  }
  // Window sums and inverse norms (Eq. B.10-B.17) by separable sliding sums, exact in integers: the column sums of
  // l consecutive rows (values and squares), slid down the padded image, and per window row the sums of l
  // consecutive column sums. Column sums fit int32 (l * 255^2 < 2^31 for any l a J allows). Vertical first, so the
  // scratch is a row or two (a table of all row sums, written and read again, cost more than the sums).
  const int wr = prow - l + 1, wc = pcol - l + 1;
  window_stride_ = static_cast<size_t>(wc);
  window_sum_.resize(static_cast<size_t>(wr) * wc);
  window_inv_.resize(static_cast<size_t>(wr) * wc);
  thread_local std::vector<std::int32_t> col_a, col_q;
  thread_local std::vector<std::int64_t> va, vq;
  col_a.assign(static_cast<size_t>(pcol), 0);
  col_q.assign(static_cast<size_t>(pcol), 0);
  va.resize(static_cast<size_t>(wc));
  vq.resize(static_cast<size_t>(wc));
  for (int r = 0; r < l; ++r) {
    const std::uint8_t* p = pad.ptr<std::uint8_t>(r);
    for (int c = 0; c < pcol; ++c) {
      col_a[c] += p[c];
      col_q[c] += p[c] * p[c];
    }
  }
  const std::int64_t n = static_cast<std::int64_t>(l) * l;
  for (int r = 0;; ++r) {
    std::int64_t a = 0, q = 0;
    for (int c = 0; c < l; ++c) {
      a += col_a[c];
      q += col_q[c];
    }
    for (int c = 0;; ++c) {
      va[c] = a;
      vq[c] = q;
      if (c + 1 == wc) break;
      a += col_a[c + l] - col_a[c];
      q += col_q[c + l] - col_q[c];
    }
    window_stats_row(va.data(), vq.data(), wc, n, window_sum_.data() + static_cast<size_t>(r) * wc,
                     window_inv_.data() + static_cast<size_t>(r) * wc);
    if (r + 1 == wr) break;
    slide_columns(col_a.data(), col_q.data(), pad.ptr<std::uint8_t>(r + l), pad.ptr<std::uint8_t>(r), pcol);
  }
}

size_t TeachFeatures::bytes() const {
  return padded_.size() * sizeof(float) + row_mask_.size() * sizeof(std::uint64_t) +
         (window_sum_.size() + window_inv_.size()) * sizeof(float) + bytes_.size();
}

NccKernel resolve_kernel(NccKernel requested) {
  static const NccKernel best = detect_kernel();
  if (requested == NccKernel::automatic) return best;
#if defined(__x86_64__)
  static const bool has_avxvnni = best == NccKernel::vnni512 ? __builtin_cpu_supports("avxvnni") : best == NccKernel::avxvnni;
  if (requested == NccKernel::vnni512 && best != NccKernel::vnni512) return resolve_kernel(NccKernel::avxvnni);
  if (requested == NccKernel::avxvnni && !has_avxvnni) return resolve_kernel(NccKernel::avx2);
  if (requested == NccKernel::avx2 && best == NccKernel::float_simd) return NccKernel::float_simd;
  if (requested == NccKernel::neon_dotprod) return NccKernel::float_simd;
  return requested;
#elif defined(__aarch64__)
  if (requested == NccKernel::neon_dotprod) return best;  // itself where the CPU has it, else float_simd
  return NccKernel::float_simd;  // float_simd, or an x86 kernel asked for here
#else
  return NccKernel::float_simd;
#endif
}

void neighbourhood_ncc(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border,
                       float* out, NccKernel kernel) {
  check_compatible(teach, repeat);
  const Kernel ks = kernel_shape(teach.beta_);
  std::fill(out, out + static_cast<size_t>(ks.nd) * ks.nd, std::numeric_limits<float>::quiet_NaN());
  const auto& tp = repeat.templates.at(k);  // a flat template has inv_norm 0, so every NCC below is 0
  std::vector<float> acc;
  compute_cross(teach, repeat, k, ks, kernel, acc);
  for_each_ncc(teach, tp, acc.data(), ks, border,
               [&](int dyi, int dxi, float c) { out[dyi * ks.nd + dxi] = c; });
}

void move_neighbourhoods(RepeatFeatures& rf, int dx) {
  for (auto& tp : rf.templates) {
    tp.roi.col = std::clamp(tp.repeat_col + dx, 0, rf.cols - tp.roi.size);
  }
  rf.neighbourhood_dx = dx;
}

float aroi_similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border,
                      NccKernel kernel) {
  const auto& tp = repeat.templates.at(k);
  if (tp.inv_norm == 0.0) return 0.0f;  // flat template: NCC 0 everywhere
  const Kernel ks = kernel_shape(teach.beta_);
  // Whole neighbourhood empty in the teach image: every window is flat, NCC 0.
  const int span = teach.l_ + 2 * teach.beta_;
  if (rows_empty(teach.row_mask_.data(), teach.mask_words_, tp.roi.row, span, tp.roi.col, tp.roi.col + span))
    return 0.0f;
  kernel = resolve_kernel(kernel);
  if (kernel != NccKernel::float_simd) {
    thread_local std::vector<std::int32_t> iacc;
    {
      // The epilogue's window statistics, fetched while the cross terms are computed (they come from L2 or L3:
      // every cell meets another teach image), instead of when the epilogue waits for them.
      const size_t w0 = static_cast<size_t>(tp.roi.row) * teach.window_stride_ + tp.roi.col;
      for (int dy = 0; dy < ks.nd; ++dy) {
        const size_t w = w0 + static_cast<size_t>(dy) * teach.window_stride_;
        for (int x = 0; x < ks.nd; x += 16) {
          __builtin_prefetch(teach.window_sum_.data() + w + x);
          __builtin_prefetch(teach.window_inv_.data() + w + x);
        }
      }
    }
    if (compute_cross_int(teach, repeat, k, ks, kernel, iacc)) {
      const int u = tp.roi.row, v = tp.roi.col, beta = teach.beta_, l = teach.l_;
      int dy0 = 0, dy1 = ks.nd, dx0 = 0, dx1 = ks.nd;
      if (border == BorderMode::clip) {
        dy0 = std::max(0, beta - u);
        dy1 = std::min(ks.nd, teach.rows_ - l - u + beta + 1);
        dx0 = std::max(0, beta - v);
        dx1 = std::min(ks.nd, teach.cols_ - l - v + beta + 1);
      }
      const size_t w = static_cast<size_t>(u) * teach.window_stride_ + v;
      const float best = best_ncc_for(kernel)(iacc.data(), static_cast<size_t>(ks.n_chunks) * kLanes, teach.window_sum_.data() + w,
                                  teach.window_inv_.data() + w, teach.window_stride_, dy0, dy1, dx0, dx1,
                                  static_cast<float>(tp.mean), static_cast<float>(tp.inv_norm));
      return std::isfinite(best) ? best : 0.0f;
    }
  }
  thread_local std::vector<float> acc;
  compute_cross(teach, repeat, k, ks, kernel, acc);
  float best = -std::numeric_limits<float>::infinity();
  for_each_ncc(teach, tp, acc.data(), ks, border, [&](int, int, float c) { best = std::max(best, c); });
  return std::isfinite(best) ? best : 0.0f;
}

double similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, BorderMode border, NccKernel kernel) {
  check_compatible(teach, repeat);
  double s = 0.0;
  for (size_t k = 0; k < repeat.templates.size(); ++k) s += aroi_similarity(teach, repeat, k, border, kernel);
  return s;
}

TeachFeatureCache::TeachFeatureCache(std::shared_ptr<const TeachMemory> memory, int l, int beta, size_t capacity,
                                     NccKernel kernel)
    : memory_(std::move(memory)),
      l_(l),
      beta_(beta),
      capacity_(std::max<size_t>(capacity, 1)),
      kernel_(kernel),
      pool_(std::make_shared<Pool>()) {
  if (!memory_) throw InputError("teach feature cache: no teach memory");
}

std::shared_ptr<const TeachFeatures> TeachFeatureCache::get(size_t i) {
  std::shared_ptr<Slot> slot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = map_.find(i);
    if (it != map_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.second);
      slot = it->second.first;
    } else {
      ++misses_;
      slot = std::make_shared<Slot>();
      lru_.push_front(i);
      map_.emplace(i, std::make_pair(slot, lru_.begin()));
      while (map_.size() > capacity_) {  // an evicted slot still being built stays alive through its users
        map_.erase(lru_.back());
        lru_.pop_back();
      }
    }
  }
  std::call_once(slot->once, [&] {
    // Reuse the buffers of an evicted image: a fresh 0.5 MB costs ~120 page faults, more than building it.
    std::unique_ptr<TeachFeatures> tf;
    {
      std::lock_guard<std::mutex> lock(pool_->mutex);
      if (!pool_->spare.empty()) {
        tf = std::move(pool_->spare.back());
        pool_->spare.pop_back();
      }
    }
    if (tf)
      tf->rebuild(memory_->image(i), l_, beta_, kernel_);
    else
      tf = std::make_unique<TeachFeatures>(memory_->image(i), l_, beta_, kernel_);
    slot->features = std::shared_ptr<const TeachFeatures>(
        tf.release(), [pool = std::weak_ptr<Pool>(pool_)](const TeachFeatures* p) {
          std::unique_ptr<TeachFeatures> owned(const_cast<TeachFeatures*>(p));  // allocated non-const above
          if (auto live = pool.lock()) {
            std::lock_guard<std::mutex> lock(live->mutex);
            if (live->spare.size() < Pool::kMaxSpare) live->spare.push_back(std::move(owned));
          }
        });
  });
  return slot->features;
}

size_t TeachFeatureCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

}  // namespace dich
