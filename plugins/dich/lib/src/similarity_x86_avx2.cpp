// The 256-bit int8 NCC kernels, AVX2 and AVX-VNNI (they share one run loop), and their fused epilogue. x86-64
// only; chosen at run time (similarity.cpp).
#include <limits>

#include <immintrin.h>

#include "similarity_kernels.hpp"

namespace dich::detail {
namespace {

// Byte permutation that expands loaded teach bytes into lanes of 4 consecutive bytes (per 128-bit half, both
// halves holding the same 16 bytes): lane i of 8 holds bytes i ... i+3.
struct LaneTable {
  alignas(32) std::uint8_t avx2[32];
  constexpr LaneTable() : avx2{} {
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 4; ++j) avx2[4 * i + j] = static_cast<std::uint8_t>(i + j);
  }
};
constexpr LaneTable kLaneTables;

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

}  // namespace

// 4 or 5 offset rows per pass like the VNNI kernel (5 spill a few registers but waste no row at Table 5.1).
void cross_terms_avx2(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                      int group, std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) { cross_terms_avx2_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, group, out); });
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

}  // namespace dich::detail
