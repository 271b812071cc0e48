#include "dich/similarity.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include <immintrin.h>

#include <opencv2/core.hpp>

#include "dich/teach_memory.hpp"

namespace dich {
namespace {

constexpr int kLanes = 32;  // offsets per SIMD chunk: 2*beta+1 = 25 fits one chunk at Table 5.1 values

// True when padded rows R0 ... R0+nrows-1 of the teach image have no non-zero pixel in columns [c0, c1): the
// kernels skip such rows, which is exact (they would only add zeros). One bit per pixel, 64 per word.
inline bool rows_empty(const std::uint64_t* __restrict mask, size_t words, int R0, int nrows, int c0, int c1) {
  const int w0 = c0 >> 6, w1 = (c1 - 1) >> 6;
  const std::uint64_t first = ~0ULL << (c0 & 63), last = ~0ULL >> (63 - ((c1 - 1) & 63));
  for (int d = 0; d < nrows; ++d) {
    const std::uint64_t* row = mask + static_cast<size_t>(R0 + d) * words;
    if (w0 == w1) {
      if (row[w0] & first & last) return false;
      continue;
    }
    if ((row[w0] & first) || (row[w1] & last)) return false;
    for (int w = w0 + 1; w < w1; ++w)
      if (row[w]) return false;
  }
  return true;
}

// 16 floats as one value: one zmm register on AVX-512, two ymm on AVX2, four xmm otherwise. Written with GCC
// vector extensions because the auto-vectorizer did not keep the accumulators in registers.
typedef float v16f __attribute__((vector_size(64)));

// Cross terms sum_p T[p] * P[window(dy, dx) + p] for all offsets of one aROI, as (2beta+1) rows of
// n_chunks*kLanes floats. Two offset rows (dy, dy+1) are done per pass with four independent accumulators
// (one 32-float row each, in registers) sharing the template walk, which hides the FMA latency; a template
// row is skipped when both teach rows are empty across the neighbourhood width.
// Compiled for AVX-512, AVX2+FMA and baseline x86-64; the loader picks the best one for the CPU.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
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

// ---- int8 kernels ---------------------------------------------------------------------------------------
// Dense template x quad-interleaved teach rows: lane x of a 32-bit vector holds teach bytes x ... x+3 and the
// broadcast template word holds template columns 4q ... 4q+3, so one multiply-accumulate instruction adds four
// template columns to 16 (AVX-512) or 8 (AVX2) offsets at once, exactly in int32. Four offset rows (dy) x two
// 16-offset chunks are accumulated per pass (8 independent accumulators hide the latency); the template word
// is loaded once per pass and an all-zero word is skipped. Output: int32 cross terms, rows of n16*16 offsets.
constexpr int kMaxRowsPerPass = 5;  // buffers and spare rows are sized for the largest pass

// Offset rows per pass: 5 when it divides 2*beta+1 (Table 5.1: 25 rows, no wasted row), else 4.
inline int rows_per_pass(int nd) { return nd % 5 == 0 ? 5 : 4; }

// Calls kernel(std::integral_constant<int, DY>) with DY = rows_per_pass(nd): the kernels take it as a template
// parameter so that their accumulators stay in registers.
template <typename F>
void with_rows_per_pass(int nd, F&& kernel) {
  if (rows_per_pass(nd) == 5)
    kernel(std::integral_constant<int, 5>{});
  else
    kernel(std::integral_constant<int, 4>{});
}

using QuadRun = RepeatFeatures::QuadRun;

// The runs of one template, by length.
struct TemplateRuns {
  const QuadRun* run[4];
  size_t count[4];
};

// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_* placeholders.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// One run of K template rows in column group q: teach rows base + (row + d) * bs, d = 0 ... DY+K-2, each loaded
// once (64 bytes, expanded in registers to 32 lanes of 4 consecutive bytes) and multiplied with every template
// word that meets it at an offset row in [0, DY).
template <int K, int DY>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi"), always_inline)) inline void vnni_add_runs(
    __m512i (&a)[DY][2], const std::uint8_t* __restrict base, size_t bs, const QuadRun* __restrict runs, size_t n,
    __m512i lanes0, __m512i lanes1) {
  for (size_t k = 0; k < n; ++k) {
    __m512i w[K];
#pragma GCC unroll 4
    for (int i = 0; i < K; ++i) w[i] = _mm512_set1_epi32(static_cast<int>(runs[k].value[i]));
    const std::uint8_t* b = base + static_cast<size_t>(runs[k].row) * bs + 4 * runs[k].quad;
#pragma GCC unroll 8
    for (int d = 0; d < DY + K - 1; ++d) {
      const __m512i raw = _mm512_loadu_si512(b + d * bs);
      const __m512i x0 = _mm512_permutexvar_epi8(lanes0, raw), x1 = _mm512_permutexvar_epi8(lanes1, raw);
#pragma GCC unroll 4
      for (int i = 0; i < K; ++i) {
        const int dd = d - i;  // template row r+i meets teach row r+d at offset row dd
        if (dd < 0 || dd >= DY) continue;
        a[dd][0] = _mm512_dpbusd_epi32(a[dd][0], x0, w[i]);
        a[dd][1] = _mm512_dpbusd_epi32(a[dd][1], x1, w[i]);
      }
    }
  }
}

// Byte permutations that expand loaded teach bytes into lanes of 4 consecutive bytes. VNNI: lane i of the first
// (second) 16 holds bytes i ... i+3 (16+i ... 16+i+3) of the 64 loaded. AVX2 (per 128-bit half, both holding
// the same 16 bytes): lane i of 8 holds bytes i ... i+3.
struct LaneTables {
  alignas(64) std::uint8_t idx[2][64];
  alignas(32) std::uint8_t avx2[32];
  constexpr LaneTables() : idx{}, avx2{} {
    for (int h = 0; h < 2; ++h)
      for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 4; ++j) idx[h][4 * i + j] = static_cast<std::uint8_t>(16 * h + i + j);
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 4; ++j) avx2[4 * i + j] = static_cast<std::uint8_t>(i + j);
  }
};
constexpr LaneTables kLaneTables;

template <int DY>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi")))
void cross_terms_vnni512_t(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                           std::int32_t* __restrict out) {
  const size_t ow = static_cast<size_t>(n16) * 16;
  const __m512i lanes0 = _mm512_load_si512(kLaneTables.idx[0]), lanes1 = _mm512_load_si512(kLaneTables.idx[1]);
  for (int dy0 = 0; dy0 < nd; dy0 += DY) {
    for (int ch = 0; ch < n16; ch += 2) {
      __m512i a[DY][2];
      for (auto& x : a) x[0] = x[1] = _mm512_setzero_si512();
      const std::uint8_t* base = bytes + static_cast<size_t>(u + dy0) * bs + v + ch * 16;
      vnni_add_runs<4, DY>(a, base, bs, tr.run[3], tr.count[3], lanes0, lanes1);
      vnni_add_runs<3, DY>(a, base, bs, tr.run[2], tr.count[2], lanes0, lanes1);
      vnni_add_runs<2, DY>(a, base, bs, tr.run[1], tr.count[1], lanes0, lanes1);
      vnni_add_runs<1, DY>(a, base, bs, tr.run[0], tr.count[0], lanes0, lanes1);
      for (int d = 0; d < DY; ++d) {
        std::int32_t* o = out + static_cast<size_t>(dy0 + d) * ow + ch * 16;
        _mm512_storeu_si512(o, a[d][0]);
        _mm512_storeu_si512(o + 16, a[d][1]);
      }
    }
  }
}

void cross_terms_vnni512(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                         std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) { cross_terms_vnni512_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, out); });
}

// AVX2: maddubs (u8 x s8 -> pairs summed in int16), then madd with ones (-> int32). A pair sum is at most
// 2 * 127 * 127 = 32258 < 32767, so one word is always exact. Up to `group` words are summed in int16 before one
// madd widens them, exact while group * 2 * max_teach * max_template <= 32767 (no saturation, no wrap); with
// typical J values (tens) that is a dozen words, which saves a madd and an add per word.
//
// avx2_widen: the int16 partial sums added into the int32 cross terms in `out` (rows of ow offsets, DY rows of 16).
template <int DY>
__attribute__((target("avx2"), always_inline)) inline void avx2_widen(std::int32_t* out, size_t ow, __m256i (&p)[DY][2],
                                                                  __m256i ones) {
  for (int d = 0; d < DY; ++d)
    for (int h = 0; h < 2; ++h) {
      auto* o = reinterpret_cast<__m256i*>(out + static_cast<size_t>(d) * ow + 8 * h);
      _mm256_storeu_si256(o, _mm256_add_epi32(_mm256_loadu_si256(o), _mm256_madd_epi16(p[d][h], ones)));
      p[d][h] = _mm256_setzero_si256();
    }
}

// The run loop both 256-bit kernels share: for a run RUN of K template words, each teach row it meets is loaded
// once (16 bytes broadcast to both halves, vpshufb into 8 lanes of 4 consecutive bytes, for the two 8-offset
// halves) and MAC(acc, x, w) accumulates it with every word that meets it at an offset row in [0, DY) (template
// row r+i meets teach row r+d at offset row d-i). Uses `base`, `bs` and `lanes` of the caller. A macro rather
// than a template: the kernels are compiled for different targets (avx2, avx2+avxvnni), and a GCC target
// attribute cannot depend on a template parameter.
#define DICH_YMM_ADD_RUN(K, DY, ACC, RUN, MAC)                                                                  \
  do {                                                                                                         \
    __m256i w_[K];                                                                                             \
    _Pragma("GCC unroll 4") for (int i_ = 0; i_ < (K); ++i_) w_[i_] = _mm256_set1_epi32(static_cast<int>((RUN).value[i_])); \
    const std::uint8_t* b_ = base + static_cast<size_t>((RUN).row) * bs + 4 * (RUN).quad;                      \
    _Pragma("GCC unroll 8") for (int d_ = 0; d_ < (K) + (DY) - 1; ++d_) {                                     \
      _Pragma("GCC unroll 2") for (int h_ = 0; h_ < 2; ++h_) {                                                 \
        const __m256i x_ = _mm256_shuffle_epi8(                                                                \
            _mm256_broadcastsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(b_ + d_ * bs + h_ * 8))), lanes); \
        _Pragma("GCC unroll 4") for (int i_ = 0; i_ < (K); ++i_) {                                             \
          const int dd_ = d_ - i_;                                                                             \
          if (dd_ >= 0 && dd_ < (DY)) ACC[dd_][h_] = MAC(ACC[dd_][h_], x_, w_[i_]);                            \
        }                                                                                                      \
      }                                                                                                        \
    }                                                                                                          \
  } while (0)

// AVX2 multiply-accumulate: u8 x s8 pairs summed into the int16 partial sums.
__attribute__((target("avx2"), always_inline)) inline __m256i maddubs_add(__m256i acc, __m256i x, __m256i w) {
  return _mm256_add_epi16(acc, _mm256_maddubs_epi16(x, w));
}

// One run of K template rows into the AVX2 kernel's int16 partial sums.
template <int K, int DY>
__attribute__((target("avx2"), always_inline)) inline void avx2_add_run(__m256i (&p)[DY][2], const std::uint8_t* base,
                                                                    size_t bs, const QuadRun& run, __m256i lanes) {
  DICH_YMM_ADD_RUN(K, DY, p, run, maddubs_add);
}

// The runs of K rows of a template into the AVX2 accumulators, widening to int32 before `group` words would have
// shared an int16 sum (see avx2_widen).
template <int K, int DY>
__attribute__((target("avx2"), always_inline)) inline void avx2_runs(std::int32_t* out, size_t ow, __m256i (&p)[DY][2],
                                                                 const std::uint8_t* base, size_t bs,
                                                                 const TemplateRuns& tr, int group, int& pending,
                                                                 __m256i lanes, __m256i ones) {
  for (size_t k = 0; k < tr.count[K - 1]; ++k) {
    const QuadRun& run = tr.run[K - 1][k];
    if (K > group) {  // large values: fewer words than a run may share an int16 sum; one word at a time
      for (int i = 0; i < K; ++i) {
        const QuadRun one{static_cast<std::uint16_t>(run.row + i), run.quad, {run.value[i], 0, 0, 0}};
        if (pending + 1 > group) {
          avx2_widen<DY>(out, ow, p, ones);
          pending = 0;
        }
        avx2_add_run<1, DY>(p, base, bs, one, lanes);
        ++pending;
      }
      continue;
    }
    if (pending + K > group) {
      avx2_widen<DY>(out, ow, p, ones);
      pending = 0;
    }
    avx2_add_run<K, DY>(p, base, bs, run, lanes);
    pending += K;
  }
}

template <int DY>
__attribute__((target("avx2")))
void cross_terms_avx2_t(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                        int group, std::int32_t* __restrict out) {
  const size_t ow = static_cast<size_t>(n16) * 16;
  const __m256i ones = _mm256_set1_epi16(1);
  const __m256i lanes = _mm256_load_si256(reinterpret_cast<const __m256i*>(kLaneTables.avx2));
  for (int dy0 = 0; dy0 < nd; dy0 += DY) {
    for (int ch = 0; ch < n16; ++ch) {
      std::int32_t* o = out + static_cast<size_t>(dy0) * ow + ch * 16;
      for (int d = 0; d < DY; ++d)
        for (int h = 0; h < 2; ++h) _mm256_storeu_si256(reinterpret_cast<__m256i*>(o + d * ow + 8 * h), _mm256_setzero_si256());
      __m256i p[DY][2];
      for (auto& x : p) x[0] = x[1] = _mm256_setzero_si256();
      const std::uint8_t* base = bytes + static_cast<size_t>(u + dy0) * bs + v + ch * 16;
      int pending = 0;  // words summed into p since the last widening (each word adds once to every p)
      avx2_runs<4, DY>(o, ow, p, base, bs, tr, group, pending, lanes, ones);
      avx2_runs<3, DY>(o, ow, p, base, bs, tr, group, pending, lanes, ones);
      avx2_runs<2, DY>(o, ow, p, base, bs, tr, group, pending, lanes, ones);
      avx2_runs<1, DY>(o, ow, p, base, bs, tr, group, pending, lanes, ones);
      avx2_widen<DY>(o, ow, p, ones);
    }
  }
}

// 4 or 5 offset rows per pass like the VNNI kernel (5 spill a few registers but waste no row at Table 5.1).
void cross_terms_avx2(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                      int group, std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) { cross_terms_avx2_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, group, out); });
}

// AVX-VNNI (256-bit vpdpbusd: Intel Alder Lake and later, AMD Zen 5 -- the laptops without AVX-512): the AVX2
// kernel's loads (16 bytes broadcast to both halves, vpshufb into 8 lanes of 4 consecutive bytes) with the
// VNNI kernel's exact int32 multiply-accumulate and its run order, each teach row loaded once per run and
// multiplied with every template word that meets it. 4 or 5 offset rows x 16 offsets per pass, as the AVX-512
// kernel: 8 or 10 accumulators, up to 4 template words and the lane table (5 rows spill a few registers, and
// still win at Table 5.1, where they waste no row).
// AVX-VNNI multiply-accumulate: 4 u8 x s8 products summed straight into the int32 lanes (exact).
__attribute__((target("avx2,avxvnni"), always_inline)) inline __m256i dpbusd(__m256i acc, __m256i x, __m256i w) {
  return _mm256_dpbusd_avx_epi32(acc, x, w);
}

template <int K, int DY>
__attribute__((target("avx2,avxvnni"), always_inline)) inline void avxvnni_add_runs(
    __m256i (&a)[DY][2], const std::uint8_t* __restrict base, size_t bs, const QuadRun* __restrict runs, size_t n,
    __m256i lanes) {
  for (size_t k = 0; k < n; ++k) DICH_YMM_ADD_RUN(K, DY, a, runs[k], dpbusd);
}

template <int DY>
__attribute__((target("avx2,avxvnni")))
void cross_terms_avxvnni_t(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                           std::int32_t* __restrict out) {
  const size_t ow = static_cast<size_t>(n16) * 16;
  const __m256i lanes = _mm256_load_si256(reinterpret_cast<const __m256i*>(kLaneTables.avx2));
  for (int dy0 = 0; dy0 < nd; dy0 += DY) {
    for (int ch = 0; ch < n16; ++ch) {
      __m256i a[DY][2];
      for (auto& x : a) x[0] = x[1] = _mm256_setzero_si256();
      const std::uint8_t* base = bytes + static_cast<size_t>(u + dy0) * bs + v + ch * 16;
      avxvnni_add_runs<4, DY>(a, base, bs, tr.run[3], tr.count[3], lanes);
      avxvnni_add_runs<3, DY>(a, base, bs, tr.run[2], tr.count[2], lanes);
      avxvnni_add_runs<2, DY>(a, base, bs, tr.run[1], tr.count[1], lanes);
      avxvnni_add_runs<1, DY>(a, base, bs, tr.run[0], tr.count[0], lanes);
      for (int d = 0; d < DY; ++d) {
        std::int32_t* o = out + static_cast<size_t>(dy0 + d) * ow + ch * 16;
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(o), a[d][0]);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(o + 8), a[d][1]);
      }
    }
  }
}

void cross_terms_avxvnni(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                         std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) { cross_terms_avxvnni_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, out); });
}

// The fused epilogue of best_ncc_avx512 below on 8 offsets per step, for the AVX2 and AVX-VNNI kernels.
__attribute__((target("avx2,fma")))
float best_ncc_avx2(const std::int32_t* __restrict cross, size_t ow, const float* __restrict ws,
                    const float* __restrict wi, size_t wstride, int dy0, int dy1, int dx0, int dx1, float mean,
                    float inv_t) {
  const __m256 minus_inf = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
  __m256 best = minus_inf;
  const __m256 vm = _mm256_set1_ps(mean), vt = _mm256_set1_ps(inv_t);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int dy = dy0; dy < dy1; ++dy) {
    const std::int32_t* c = cross + static_cast<size_t>(dy) * ow;
    const float* s = ws + static_cast<size_t>(dy) * wstride;
    const float* w = wi + static_cast<size_t>(dy) * wstride;
    for (int x = dx0; x < dx1; x += 8) {
      const __m256i m = _mm256_cmpgt_epi32(_mm256_set1_epi32(dx1 - x), lane);  // lanes x ... dx1-1
      const __m256 a = _mm256_cvtepi32_ps(_mm256_maskload_epi32(c + x, m));
      const __m256 num = _mm256_fnmadd_ps(vm, _mm256_maskload_ps(s + x, m), a);
      const __m256 v = _mm256_mul_ps(_mm256_mul_ps(num, vt), _mm256_maskload_ps(w + x, m));
      best = _mm256_max_ps(best, _mm256_blendv_ps(minus_inf, v, _mm256_castsi256_ps(m)));
    }
  }
  __m128 b = _mm_max_ps(_mm256_castps256_ps128(best), _mm256_extractf128_ps(best, 1));
  b = _mm_max_ps(b, _mm_movehl_ps(b, b));
  b = _mm_max_ss(b, _mm_shuffle_ps(b, b, 1));
  return _mm_cvtss_f32(b);
}

// max over the valid offsets of (cross - mean_t * window_sum) * inv_t * window_inv, straight from the int32
// cross terms (rows of ow offsets), 16 offsets per step; -inf when no offset is valid.
__attribute__((target("avx512f,avx512bw,avx512vnni")))
float best_ncc_avx512(const std::int32_t* __restrict cross, size_t ow, const float* __restrict ws,
                      const float* __restrict wi, size_t wstride, int dy0, int dy1, int dx0, int dx1, float mean,
                      float inv_t) {
  __m512 best = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  const __m512 vm = _mm512_set1_ps(mean), vt = _mm512_set1_ps(inv_t);
  for (int dy = dy0; dy < dy1; ++dy) {
    const std::int32_t* c = cross + static_cast<size_t>(dy) * ow;
    const float* s = ws + static_cast<size_t>(dy) * wstride;
    const float* w = wi + static_cast<size_t>(dy) * wstride;
    for (int x = dx0; x < dx1; x += 16) {
      const __mmask16 m = static_cast<__mmask16>(dx1 - x >= 16 ? 0xFFFF : (1u << (dx1 - x)) - 1u);
      const __m512 a = _mm512_cvtepi32_ps(_mm512_maskz_loadu_epi32(m, c + x));
      const __m512 num = _mm512_fnmadd_ps(vm, _mm512_maskz_loadu_ps(m, s + x), a);
      const __m512 v = _mm512_mul_ps(_mm512_mul_ps(num, vt), _mm512_maskz_loadu_ps(m, w + x));
      best = _mm512_mask_max_ps(best, m, best, v);
    }
  }
  return _mm512_reduce_max_ps(best);
}
#pragma GCC diagnostic pop

NccKernel detect_kernel() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512vnni") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi"))
    return NccKernel::vnni512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("avxvnni")) return NccKernel::avxvnni;
  if (__builtin_cpu_supports("avx2")) return NccKernel::avx2;
  return NccKernel::float_simd;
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

// Words the AVX2 kernel may sum in int16 before widening (see avx2_widen).
inline int int16_group(int max_teach, int max_template) {
  const int pair = 2 * max_teach * max_template;
  return pair == 0 ? 1 << 20 : std::max(1, 32767 / pair);
}

// int8 path: int32 cross terms in iacc (rows of 2*n_chunks*16 offsets); false when it does not apply.
bool compute_cross_int(const TeachFeatures& t, const RepeatFeatures& rf, size_t k, Kernel ks, NccKernel kernel,
                       std::vector<std::int32_t>& iacc) {
  const auto& tp = rf.templates[k];
  if (kernel == NccKernel::float_simd || !t.small_ || !tp.small || t.bytes_.empty()) return false;
  {
    // Rows rounded up to whole passes; the padding rows are computed (from the spare rows) and dropped.
    const int n16 = 2 * ks.n_chunks;
    const int rows = (ks.nd + kMaxRowsPerPass - 1) / kMaxRowsPerPass * kMaxRowsPerPass + kMaxRowsPerPass;
    iacc.resize(static_cast<size_t>(rows) * n16 * 16);
    TemplateRuns tr;
    for (int K = 0; K < 4; ++K) {
      tr.run[K] = rf.runs[K].data() + tp.first_run[K];
      tr.count[K] = tp.run_count[K];
    }
    if (kernel == NccKernel::vnni512)
      cross_terms_vnni512(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr, iacc.data());
    else if (kernel == NccKernel::avxvnni)
      cross_terms_avxvnni(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr, iacc.data());
    else
      cross_terms_avx2(t.bytes_.data(), t.bytes_stride_, tp.roi.row, tp.roi.col, ks.nd, n16, tr,
                       int16_group(t.max_value_, tp.max_value), iacc.data());
  }
  return true;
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

RepeatFeatures make_repeat_features(const cv::Mat& J, const AroiParams& params) {
  RepeatFeatures rf;
  rf.rows = J.rows;
  rf.cols = J.cols;
  const std::vector<Aroi> arois = select_arois(J, params);
  const int l = params.side();
  const double n = static_cast<double>(l) * l;
  const int nq = (l + 3) / 4;
  std::vector<std::uint32_t> dense;  // one template's words, [q * l + r]
  for (const Aroi& a : arois) {
    RepeatFeatures::Template tp;
    tp.roi = a;
    tp.first_row = static_cast<std::uint32_t>(rf.row_start.size());
    for (int K = 0; K < 4; ++K) tp.first_run[K] = static_cast<std::uint32_t>(rf.runs[K].size());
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
      for (int r = 0; r < l;) {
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
    }
    for (int K = 0; K < 4; ++K) tp.run_count[K] = static_cast<std::uint32_t>(rf.runs[K].size() - tp.first_run[K]);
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
  for (int r = 0; r < prow; ++r) {
    const std::uint8_t* p = pad.ptr<std::uint8_t>(r);
    std::uint64_t* m = row_mask_.data() + static_cast<size_t>(r) * mask_words_;
    for (int c = 0; c < pcol; ++c) m[c >> 6] |= static_cast<std::uint64_t>(p[c] != 0) << (c & 63);
  }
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
    // The int8 kernels read 64 (VNNI) or 16 (AVX2) bytes from column v + 16 ch + 4q, and their last pass up to
    // kMaxRowsPerPass - 1 rows past the end: all inside.
    bytes_stride_ = static_cast<size_t>(pcol) + static_cast<size_t>(ks.n_chunks) * 2 * 16 + 64;
    bytes_.assign(static_cast<size_t>(prow + kMaxRowsPerPass) * bytes_stride_, 0);
    for (int r = 0; r < prow; ++r) std::memcpy(bytes_.data() + static_cast<size_t>(r) * bytes_stride_, pad.ptr(r), pcol);
  }
  // Window sums and inverse norms (Eq. B.10-B.17) by separable sliding sums, exact in integers: per row the sums
  // of l consecutive values and squares, then l consecutive rows of those.
  const int wr = prow - l + 1, wc = pcol - l + 1;
  window_stride_ = static_cast<size_t>(wc);
  window_sum_.resize(static_cast<size_t>(wr) * wc);
  window_inv_.resize(static_cast<size_t>(wr) * wc);
  // Row sums fit int32 (l * 255^2 < 2^31 for any l a J allows); scratch kept per thread (fresh pages cost more
  // than the sums).
  thread_local std::vector<std::int32_t> hs, hq;
  hs.resize(static_cast<size_t>(prow) * wc);
  hq.resize(hs.size());
  for (int r = 0; r < prow; ++r) {
    const std::uint8_t* p = pad.ptr<std::uint8_t>(r);
    std::int32_t a = 0, q = 0;
    for (int c = 0; c < l; ++c) {
      a += p[c];
      q += p[c] * p[c];
    }
    std::int32_t* ha = hs.data() + static_cast<size_t>(r) * wc;
    std::int32_t* hb = hq.data() + static_cast<size_t>(r) * wc;
    for (int c = 0;; ++c) {
      ha[c] = a;
      hb[c] = q;
      if (c + 1 == wc) break;
      a += p[c + l] - p[c];
      q += p[c + l] * p[c + l] - p[c] * p[c];
    }
  }
  thread_local std::vector<std::int64_t> va, vq;
  va.assign(hs.begin(), hs.begin() + wc);
  vq.assign(hq.begin(), hq.begin() + wc);
  for (int r = 1; r < l; ++r)
    for (int c = 0; c < wc; ++c) {
      va[c] += hs[static_cast<size_t>(r) * wc + c];
      vq[c] += hq[static_cast<size_t>(r) * wc + c];
    }
  const std::int64_t n = static_cast<std::int64_t>(l) * l;
  for (int r = 0;; ++r) {
    float* ws = window_sum_.data() + static_cast<size_t>(r) * wc;
    float* wi = window_inv_.data() + static_cast<size_t>(r) * wc;
    for (int c = 0; c < wc; ++c) {
      const std::int64_t var_n = n * vq[c] - va[c] * va[c];  // n^2 * variance, exact in integers
      ws[c] = static_cast<float>(va[c]);
      wi[c] = var_n > 0 ? static_cast<float>(std::sqrt(static_cast<double>(n) / static_cast<double>(var_n))) : 0.0f;
    }
    if (r + 1 == wr) break;
    const std::int32_t* add_a = hs.data() + static_cast<size_t>(r + l) * wc;
    const std::int32_t* sub_a = hs.data() + static_cast<size_t>(r) * wc;
    const std::int32_t* add_q = hq.data() + static_cast<size_t>(r + l) * wc;
    const std::int32_t* sub_q = hq.data() + static_cast<size_t>(r) * wc;
    for (int c = 0; c < wc; ++c) {
      va[c] += add_a[c] - sub_a[c];
      vq[c] += add_q[c] - sub_q[c];
    }
  }
}

size_t TeachFeatures::bytes() const {
  return padded_.size() * sizeof(float) + row_mask_.size() * sizeof(std::uint64_t) +
         (window_sum_.size() + window_inv_.size()) * sizeof(float) + bytes_.size();
}

NccKernel resolve_kernel(NccKernel requested) {
  static const NccKernel best = detect_kernel();
  if (requested == NccKernel::automatic) return best;
  static const bool has_avxvnni = best == NccKernel::vnni512 ? __builtin_cpu_supports("avxvnni") : best == NccKernel::avxvnni;
  if (requested == NccKernel::vnni512 && best != NccKernel::vnni512) return resolve_kernel(NccKernel::avxvnni);
  if (requested == NccKernel::avxvnni && !has_avxvnni) return resolve_kernel(NccKernel::avx2);
  if (requested == NccKernel::avx2 && best == NccKernel::float_simd) return NccKernel::float_simd;
  return requested;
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
    if (compute_cross_int(teach, repeat, k, ks, kernel, iacc)) {
      // Fused vector epilogue (the scalar one below cost as much as the cross terms themselves).
      const int u = tp.roi.row, v = tp.roi.col, beta = teach.beta_, l = teach.l_;
      int dy0 = 0, dy1 = ks.nd, dx0 = 0, dx1 = ks.nd;
      if (border == BorderMode::clip) {
        dy0 = std::max(0, beta - u);
        dy1 = std::min(ks.nd, teach.rows_ - l - u + beta + 1);
        dx0 = std::max(0, beta - v);
        dx1 = std::min(ks.nd, teach.cols_ - l - v + beta + 1);
      }
      const size_t w = static_cast<size_t>(u) * teach.window_stride_ + v;
      const auto epilogue = kernel == NccKernel::vnni512 ? best_ncc_avx512 : best_ncc_avx2;
      const float best = epilogue(iacc.data(), static_cast<size_t>(ks.n_chunks) * kLanes, teach.window_sum_.data() + w,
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
