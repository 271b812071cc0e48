// bgr_to_luminance (record.hpp): OpenCV's BGR -> grey conversion, with its 15-bit fixed-point weights.
#include <cstdint>

#include <opencv2/core.hpp>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "dichflow/record/record.hpp"

namespace dichflow::record {
namespace {

// cv::cvtColor's weights for 8-bit BGR -> grey (0.114, 0.587, 0.299 in units of 2^-15, summing to 2^15) and its
// rounding; record_core_tests checks every one of the 2^24 colours against cvtColor itself.
constexpr int kBlue = 3735, kGreen = 19235, kRed = 9798, kShift = 15;

void luminance_row(const std::uint8_t* bgr, std::uint8_t* grey, int from, int n) {
  for (int x = from; x < n; ++x)
    grey[x] = static_cast<std::uint8_t>((bgr[3 * x] * kBlue + bgr[3 * x + 1] * kGreen + bgr[3 * x + 2] * kRed +
                                         (1 << (kShift - 1))) >> kShift);
}

#if defined(__x86_64__)
// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_* placeholders.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

bool cpu_has_vbmi() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi");
}

// Byte permutations of 16 BGR pixels (48 bytes) into one 32-bit lane per pixel: the words (B, G) and (R, 0), for
// two multiply-adds of word pairs; the 1 that carries the rounding is or-ed into the second word.
struct LaneTables {
  alignas(64) std::uint8_t blue_green[64];
  alignas(64) std::uint8_t red[64];
  constexpr LaneTables() : blue_green{}, red{} {
    for (int i = 0; i < 16; ++i) {
      blue_green[4 * i] = static_cast<std::uint8_t>(3 * i);
      blue_green[4 * i + 2] = static_cast<std::uint8_t>(3 * i + 1);
      red[4 * i] = static_cast<std::uint8_t>(3 * i + 2);
    }
  }
};
constexpr LaneTables kLanes;

// The pixels [0, n) of a row, 16 at a time; returns how many it did (the rest is the scalar loop's).
__attribute__((target("avx512f,avx512bw,avx512vbmi"))) int luminance_row_vbmi(const std::uint8_t* bgr,
                                                                              std::uint8_t* grey, int n) {
  const __m512i blue_green = _mm512_load_si512(kLanes.blue_green), red = _mm512_load_si512(kLanes.red);
  const __m512i weights_bg = _mm512_set1_epi32(kGreen << 16 | kBlue);
  const __m512i weights_r1 = _mm512_set1_epi32((1 << (kShift - 1)) << 16 | kRed);
  const __m512i one_high = _mm512_set1_epi32(1 << 16);
  const __mmask64 even_bytes = 0x5555555555555555ULL, first_bytes = 0x1111111111111111ULL;
  const __mmask64 pixels = 0xFFFFFFFFFFFFULL;  // 48 bytes: never reads past the row
  int x = 0;
  for (; x + 16 <= n; x += 16) {
    const __m512i raw = _mm512_maskz_loadu_epi8(pixels, bgr + 3 * x);
    const __m512i bg = _mm512_maskz_permutexvar_epi8(even_bytes, blue_green, raw);
    const __m512i r1 = _mm512_or_si512(_mm512_maskz_permutexvar_epi8(first_bytes, red, raw), one_high);
    const __m512i sum = _mm512_add_epi32(_mm512_madd_epi16(bg, weights_bg), _mm512_madd_epi16(r1, weights_r1));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(grey + x), _mm512_cvtepi32_epi8(_mm512_srli_epi32(sum, kShift)));
  }
  return x;
}
#pragma GCC diagnostic pop
#endif

}  // namespace

void bgr_to_luminance(const cv::Mat& bgr, cv::Mat& grey) {
  CV_Assert(bgr.type() == CV_8UC3);
  grey.create(bgr.rows, bgr.cols, CV_8UC1);
#if defined(__x86_64__)
  static const bool vbmi = cpu_has_vbmi();
#endif
  for (int y = 0; y < bgr.rows; ++y) {
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(y);
    std::uint8_t* out = grey.ptr<std::uint8_t>(y);
    int done = 0;
#if defined(__x86_64__)
    if (vbmi) done = luminance_row_vbmi(in, out, bgr.cols);
#endif
    luminance_row(in, out, done, bgr.cols);
  }
}

}  // namespace dichflow::record
