// AVX-512 VNNI + VBMI int8 NCC kernel and its fused epilogue (x86-64 only; chosen at run time, see similarity.cpp).
#include <limits>
#include <utility>

#include <immintrin.h>

#include "similarity_kernels.hpp"

namespace dich::detail {
namespace {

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

// One teach row of a segment (see vnni_add_segments): loaded and expanded once, multiplied with the words that
// meet it at offset rows dd in [LO, HI), word_at[-dd] being the word of template row d - dd.
template <int DY, int LO, int HI>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi"), always_inline)) inline void vnni_segment_row(
    __m512i (&a)[DY][2], const std::uint8_t* row, const std::uint32_t* word_at, __m512i lanes0, __m512i lanes1) {
  const __m512i raw = _mm512_loadu_si512(row);
  const __m512i x0 = _mm512_permutexvar_epi8(lanes0, raw), x1 = _mm512_permutexvar_epi8(lanes1, raw);
#pragma GCC unroll 8
  for (int dd = 0; dd < DY; ++dd) {
    if (dd < LO || dd >= HI) continue;
    const __m512i w = _mm512_set1_epi32(static_cast<int>(word_at[-dd]));
    a[dd][0] = _mm512_dpbusd_epi32(a[dd][0], x0, w);
    a[dd][1] = _mm512_dpbusd_epi32(a[dd][1], x1, w);
  }
}

template <int DY, int... D>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi"), always_inline)) inline void vnni_segment_head(
    __m512i (&a)[DY][2], const std::uint8_t* b, size_t bs, const std::uint32_t* w, __m512i lanes0, __m512i lanes1,
    std::integer_sequence<int, D...>) {
  (vnni_segment_row<DY, 0, D + 1>(a, b + D * bs, w + D, lanes0, lanes1), ...);
}

template <int DY, int... E>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi"), always_inline)) inline void vnni_segment_tail(
    __m512i (&a)[DY][2], const std::uint8_t* b_end, size_t bs, const std::uint32_t* w_end, __m512i lanes0,
    __m512i lanes1, std::integer_sequence<int, E...>) {
  (vnni_segment_row<DY, E + 1, DY>(a, b_end + E * bs, w_end + E, lanes0, lanes1), ...);
}

// The segments of a template: a segment of L >= 4 words (rows r ... r+L-1 of column group q) meets teach rows
// r ... r+L+DY-2, each loaded once; row d is multiplied with the words of rows d-DY+1 ... d that exist. The first
// and last DY-1 rows meet fewer words (compile-time unrolled: L >= DY-1 makes them the same for every segment),
// the rows between meet DY.
template <int DY>
__attribute__((target("avx512f,avx512bw,avx512vnni,avx512vbmi"), always_inline)) inline void vnni_add_segments(
    __m512i (&a)[DY][2], const std::uint8_t* __restrict base, size_t bs, const TemplateRuns& tr, __m512i lanes0,
    __m512i lanes1) {
  static_assert(DY - 1 <= 4, "segments are at least 4 words long");
  for (size_t k = 0; k < tr.segments; ++k) {
    const RepeatFeatures::Segment& sg = tr.segment[k];
    const std::uint8_t* b = base + static_cast<size_t>(sg.row) * bs + 4 * sg.quad;
    const std::uint32_t* w = tr.segment_words + sg.first_word;
    const int length = static_cast<int>(sg.length);
    vnni_segment_head<DY>(a, b, bs, w, lanes0, lanes1, std::make_integer_sequence<int, DY - 1>{});
    for (int d = DY - 1; d < length; ++d) vnni_segment_row<DY, 0, DY>(a, b + d * bs, w + d, lanes0, lanes1);
    vnni_segment_tail<DY>(a, b + length * bs, bs, w + length, lanes0, lanes1, std::make_integer_sequence<int, DY - 1>{});
  }
}

// Byte permutation that expands 64 loaded teach bytes into lanes of 4 consecutive bytes: lane i of the first
// (second) 16 holds bytes i ... i+3 (16+i ... 16+i+3).
struct LaneTables {
  alignas(64) std::uint8_t idx[2][64];
  constexpr LaneTables() : idx{} {
    for (int h = 0; h < 2; ++h)
      for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 4; ++j) idx[h][4 * i + j] = static_cast<std::uint8_t>(16 * h + i + j);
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
      vnni_add_segments<DY>(a, base, bs, tr, lanes0, lanes1);
      vnni_add_runs<3, DY>(a, base, bs, tr.stretch_run[2], tr.stretch_count[2], lanes0, lanes1);
      vnni_add_runs<2, DY>(a, base, bs, tr.stretch_run[1], tr.stretch_count[1], lanes0, lanes1);
      vnni_add_runs<1, DY>(a, base, bs, tr.stretch_run[0], tr.stretch_count[0], lanes0, lanes1);
      for (int d = 0; d < DY; ++d) {
        std::int32_t* o = out + static_cast<size_t>(dy0 + d) * ow + ch * 16;
        _mm512_storeu_si512(o, a[d][0]);
        _mm512_storeu_si512(o + 16, a[d][1]);
      }
    }
  }
}

}  // namespace

void cross_terms_vnni512(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                         std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) { cross_terms_vnni512_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, out); });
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

// n^2 * variance = n vq - va^2 in int64 (exact), then float(sqrt(n / var)) where it is > 0 and 0 elsewhere, and the
// window sum as a float: vcvtqq2ps, vdivpd, vsqrtpd and vcvtpd2ps round like their scalar forms.
__attribute__((target("avx512f,avx512dq,avx512vl")))
void window_stats_row_avx512(const std::int64_t* va, const std::int64_t* vq, int wc, std::int64_t n, float* ws,
                             float* wi) {
  const __m512i vn = _mm512_set1_epi64(n);
  const __m512d nd = _mm512_set1_pd(static_cast<double>(n));
  for (int c = 0; c < wc; c += 8) {
    const __mmask8 m = static_cast<__mmask8>(wc - c >= 8 ? 0xFF : (1u << (wc - c)) - 1u);
    const __m512i a = _mm512_maskz_loadu_epi64(m, va + c), q = _mm512_maskz_loadu_epi64(m, vq + c);
    const __m512i var = _mm512_sub_epi64(_mm512_mullo_epi64(vn, q), _mm512_mullo_epi64(a, a));
    const __mmask8 positive = _mm512_cmpgt_epi64_mask(var, _mm512_setzero_si512());
    const __m512d inv = _mm512_maskz_sqrt_pd(positive, _mm512_maskz_div_pd(positive, nd, _mm512_cvtepi64_pd(var)));
    _mm256_mask_storeu_ps(ws + c, m, _mm512_cvtepi64_ps(a));
    _mm256_mask_storeu_ps(wi + c, m, _mm512_cvtpd_ps(inv));
  }
}
#pragma GCC diagnostic pop

}  // namespace dich::detail
