// AArch64 int8 NCC kernel with the dot-product instructions (UDOT, Armv8.2-A FEAT_DotProd: Cortex-A55/A76/A78,
// Raspberry Pi 5, Jetson Orin) and the fused NEON epilogue. AArch64 only; chosen at run time when the kernel
// reports HWCAP_ASIMDDP (similarity.cpp), so the same binary still runs on Cortex-A72/A57 (Pi 4, Jetson Nano),
// which take the float kernel. The rest of this file's code is baseline Armv8-A.
//
// Layout. A UDOT lane adds 4 byte products: lane j of `vdotq_laneq_u32(acc, x, w, i)` gets
// x[4j..4j+3] . w[4i..4i+3]. With x a plain 16-byte load of a teach row at column c + s and w holding template
// words (columns 4q ... 4q+3), lane j is the cross term of offset 4j + s. So the four loads at c, c+1, c+2, c+3
// give 16 consecutive offsets in four accumulators "by phase" (offsets s, s+4, s+8, s+12), with no byte shuffle
// at all (x86 expands one load with vpshufb/vpermb instead; unaligned loads are cheap here), and one ST4 at the
// end of a pass interleaves the phases back into offset order. The run's K template words sit in one register
// and are selected by lane, so no broadcast either.
// Per pass: DY offset rows x 16 offsets = 4 DY accumulators (20 at Table 5.1), 4 teach vectors, 1 word register:
// 25 of the 32 vector registers. Sums are exact: values <= 127, at most 4 l^2 products of <= 127^2 per lane.
#include <limits>

#include <arm_neon.h>

#include "similarity_kernels.hpp"

// GCC 12's arm_neon.h defines the dot-product intrinsics for this target only; functions that use them must have
// it too (a plain "+dotprod" is not enough for the always_inline intrinsics).
#define DICH_DOTPROD __attribute__((target("arch=armv8.2-a+dotprod")))

namespace dich::detail {
namespace {

// acc[s] += x[s] . word I of w, for the four phases s (I must be a constant: it is the instruction's lane).
template <int I>
DICH_DOTPROD __attribute__((always_inline)) inline void dot_phases(uint32x4_t (&acc)[4], const uint8x16_t (&x)[4],
                                                                   uint8x16_t w) {
  acc[0] = vdotq_laneq_u32(acc[0], x[0], w, I);
  acc[1] = vdotq_laneq_u32(acc[1], x[1], w, I);
  acc[2] = vdotq_laneq_u32(acc[2], x[2], w, I);
  acc[3] = vdotq_laneq_u32(acc[3], x[3], w, I);
}

// The runs of K template rows in column group q: teach rows base + (row + d) * bs, d = 0 ... DY+K-2, each loaded
// once (4 phases) and multiplied with every word of the run that meets it at an offset row in [0, DY) (template
// row r+i meets teach row r+d at offset row d-i).
template <int K, int DY>
DICH_DOTPROD __attribute__((always_inline)) inline void dot_add_runs(uint32x4_t (&a)[DY][4],
                                                                     const std::uint8_t* __restrict base, size_t bs,
                                                                     const QuadRun* __restrict runs, size_t n) {
  for (size_t k = 0; k < n; ++k) {
    const uint8x16_t w = vreinterpretq_u8_u32(vld1q_u32(runs[k].value));  // words K ... 3 are 0 and unused
    const std::uint8_t* b = base + static_cast<size_t>(runs[k].row) * bs + 4 * runs[k].quad;
#pragma GCC unroll 8
    for (int d = 0; d < DY + K - 1; ++d) {
      const std::uint8_t* p = b + d * bs;
      const uint8x16_t x[4] = {vld1q_u8(p), vld1q_u8(p + 1), vld1q_u8(p + 2), vld1q_u8(p + 3)};
      if (d < DY) dot_phases<0>(a[d], x, w);
      if (K > 1 && d >= 1 && d - 1 < DY) dot_phases<(K > 1 ? 1 : 0)>(a[d - 1], x, w);
      if (K > 2 && d >= 2 && d - 2 < DY) dot_phases<(K > 2 ? 2 : 0)>(a[d - 2], x, w);
      if (K > 3 && d >= 3 && d - 3 < DY) dot_phases<(K > 3 ? 3 : 0)>(a[d - 3], x, w);
    }
  }
}

template <int DY>
DICH_DOTPROD void cross_terms_neon_dotprod_t(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16,
                                             const TemplateRuns& tr, std::int32_t* __restrict out) {
  const size_t ow = static_cast<size_t>(n16) * 16;
  for (int dy0 = 0; dy0 < nd; dy0 += DY) {
    for (int ch = 0; ch < n16; ++ch) {
      uint32x4_t a[DY][4];
      for (auto& row : a)
        for (auto& x : row) x = vdupq_n_u32(0);
      const std::uint8_t* base = bytes + static_cast<size_t>(u + dy0) * bs + v + ch * 16;
      dot_add_runs<4, DY>(a, base, bs, tr.run[3], tr.count[3]);
      dot_add_runs<3, DY>(a, base, bs, tr.run[2], tr.count[2]);
      dot_add_runs<2, DY>(a, base, bs, tr.run[1], tr.count[1]);
      dot_add_runs<1, DY>(a, base, bs, tr.run[0], tr.count[0]);
      for (int d = 0; d < DY; ++d) {  // phases back into offset order: ST4 stores a0[0] a1[0] a2[0] a3[0] a0[1] ...
        const uint32x4x4_t phases = {{a[d][0], a[d][1], a[d][2], a[d][3]}};
        vst4q_u32(reinterpret_cast<std::uint32_t*>(out + static_cast<size_t>(dy0 + d) * ow + ch * 16), phases);
      }
    }
  }
}

}  // namespace

void cross_terms_neon_dotprod(const std::uint8_t* bytes, size_t bs, int u, int v, int nd, int n16,
                              const TemplateRuns& tr, std::int32_t* out) {
  with_rows_per_pass(nd, [&](auto dy) {
    cross_terms_neon_dotprod_t<decltype(dy)::value>(bytes, bs, u, v, nd, n16, tr, out);
  });
}

float best_ncc_neon(const std::int32_t* __restrict cross, size_t ow, const float* __restrict ws,
                    const float* __restrict wi, size_t wstride, int dy0, int dy1, int dx0, int dx1, float mean,
                    float inv_t) {
  const float minus_inf = -std::numeric_limits<float>::infinity();
  float32x4_t best = vdupq_n_f32(minus_inf);
  const float32x4_t vm = vdupq_n_f32(mean), vt = vdupq_n_f32(inv_t);
  const uint32x4_t lane = {0, 1, 2, 3};
  for (int dy = dy0; dy < dy1; ++dy) {
    const std::int32_t* c = cross + static_cast<size_t>(dy) * ow;
    const float* s = ws + static_cast<size_t>(dy) * wstride;
    const float* w = wi + static_cast<size_t>(dy) * wstride;
    for (int x = dx0; x < dx1; x += 4) {
      const int n = dx1 - x;
      int32x4_t cv;
      float32x4_t sv, wv;
      if (n >= 4) {
        cv = vld1q_s32(c + x);
        sv = vld1q_f32(s + x);
        wv = vld1q_f32(w + x);
      } else {  // the last offsets of a row: the window statistics end here, so no full-width read past them
        std::int32_t ct[4] = {};
        float st[4] = {}, wt[4] = {};
        for (int i = 0; i < n; ++i) {
          ct[i] = c[x + i];
          st[i] = s[x + i];
          wt[i] = w[x + i];
        }
        cv = vld1q_s32(ct);
        sv = vld1q_f32(st);
        wv = vld1q_f32(wt);
      }
      const float32x4_t num = vfmsq_f32(vcvtq_f32_s32(cv), vm, sv);  // cross - mean * window_sum, fused
      const float32x4_t val = vmulq_f32(vmulq_f32(num, vt), wv);
      const uint32x4_t valid = vcltq_u32(lane, vdupq_n_u32(static_cast<std::uint32_t>(n < 4 ? n : 4)));
      best = vmaxq_f32(best, vbslq_f32(valid, val, vdupq_n_f32(minus_inf)));
    }
  }
  return vmaxvq_f32(best);
}

}  // namespace dich::detail
