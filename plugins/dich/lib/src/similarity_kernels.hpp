// Internal to dich_algo: what the NCC cross-term kernels of every instruction set share, and their entry points.
// The portable part (float reference, dispatch, epilogue, feature preparation) is similarity.cpp; each
// instruction set has a file of its own, compiled only for its architecture:
//   similarity_x86_avx2.cpp    AVX2 and AVX-VNNI (256-bit; one run loop)
//   similarity_x86_avx512.cpp  AVX-512 VNNI + VBMI
//   similarity_arm_neon.cpp    AArch64 NEON with the dot-product instructions (Armv8.2 UDOT)
// Every int8 kernel writes the same thing: exact int32 cross terms, rows of n16*16 offsets (see compute_cross_int).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "dich/similarity.hpp"

// The float kernels (similarity.cpp, shift.cpp) are compiled for AVX-512, AVX2+FMA and baseline x86-64 and the
// loader picks the best one for the CPU. GCC 12 has no target_clones for AArch64, where NEON is the baseline.
#if defined(__x86_64__)
#define DICH_X86_TARGET_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define DICH_X86_TARGET_CLONES
#endif

namespace dich::detail {

constexpr int kLanes = 32;  // offsets per SIMD chunk: 2*beta+1 = 25 fits one chunk at Table 5.1 values

// 16 floats as one value: one zmm register on AVX-512, two ymm on AVX2, four xmm (or NEON q) otherwise. Written
// with GCC vector extensions because the auto-vectorizer did not keep the accumulators in registers.
typedef float v16f __attribute__((vector_size(64)));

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

// ---- int8 kernels ---------------------------------------------------------------------------------------
// Dense template x quad-interleaved teach rows: a 32-bit lane holds 4 consecutive teach bytes and a template word
// holds template columns 4q ... 4q+3 of one row, so one dot-product instruction adds four template columns to
// 16 (AVX-512), 8 (AVX2) or 4 (NEON) offsets at once, exactly in int32. 4 or 5 offset rows (dy) x 16 or 32
// offsets are accumulated per pass (independent accumulators hide the latency); each teach row a run of
// template words meets is loaded once per pass. Output: int32 cross terms, rows of n16*16 offsets.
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

// The runs of one template, by length; and its words as segments and stretch runs (the AVX-512 kernel's).
struct TemplateRuns {
  const QuadRun* run[4];
  size_t count[4];
  const RepeatFeatures::Segment* segment;
  size_t segments;
  const std::uint32_t* segment_words;  // all templates' (Segment::first_word indexes it)
  const QuadRun* stretch_run[3];
  size_t stretch_count[3];
};

#if defined(__x86_64__)
// similarity_x86_avx512.cpp
void cross_terms_vnni512(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                         std::int32_t* out);
// max over the valid offsets of (cross - mean_t * window_sum) * inv_t * window_inv, straight from the int32
// cross terms (rows of ow offsets), 16 offsets per step; -inf when no offset is valid.
float best_ncc_avx512(const std::int32_t* cross, size_t ow, const float* ws, const float* wi, size_t wstride,
                      int dy0, int dy1, int dx0, int dx1, float mean, float inv_t);

// The window statistics of one row of TeachFeatures (see window_stats_row in similarity.cpp), 8 windows a step:
// the same IEEE operations as the scalar code, so the same floats.
void window_stats_row_avx512(const std::int64_t* va, const std::int64_t* vq, int wc, std::int64_t n, float* ws,
                             float* wi);

// similarity_x86_avx2.cpp
// `group`: template words the kernel may sum in int16 before widening (int16_group).
void cross_terms_avx2(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                      int group, std::int32_t* out);
void cross_terms_avxvnni(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16, const TemplateRuns& tr,
                         std::int32_t* out);
// best_ncc_avx512 on 8 offsets per step, for the AVX2 and AVX-VNNI kernels.
float best_ncc_avx2(const std::int32_t* cross, size_t ow, const float* ws, const float* wi, size_t wstride, int dy0,
                    int dy1, int dx0, int dx1, float mean, float inv_t);

// Words the AVX2 kernel may sum in int16 before widening (see avx2_widen).
inline int int16_group(int max_teach, int max_template) {
  const int pair = 2 * max_teach * max_template;
  return pair == 0 ? 1 << 20 : std::max(1, 32767 / pair);
}
#endif

#if defined(__aarch64__)
// similarity_arm_neon.cpp: the dot-product kernel (call only where the CPU has it) and the NEON epilogue
void cross_terms_neon_dotprod(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16,
                              const TemplateRuns& tr, std::int32_t* out);
// best_ncc_avx512 on 4 offsets per step.
float best_ncc_neon(const std::int32_t* cross, size_t ow, const float* ws, const float* wi, size_t wstride, int dy0,
                    int dy1, int dx0, int dx1, float mean, float inv_t);
#endif

}  // namespace dich::detail
