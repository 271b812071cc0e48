// NCC neighbourhood search (Eq. 3.5-3.8, B.18) and shift likelihoods (Eq. 3.15) against the direct formula.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#if defined(__aarch64__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

#include "dich/aroi.hpp"
#include "dich/shift.hpp"
#include "dich/similarity.hpp"

using namespace dich;

namespace {

cv::Mat sparse_random(std::mt19937& rng, int w, int h, int density_pct, int maxv) {
  cv::Mat J(h, w, CV_8UC1);
  for (int i = 0; i < w * h; ++i) J.data[i] = (int(rng() % 100) < density_pct) ? static_cast<std::uint8_t>(1 + rng() % maxv) : 0;
  return J;
}

const char* kernel_name(NccKernel k) {
  switch (k) {
    case NccKernel::automatic: return "automatic";
    case NccKernel::float_simd: return "float";
    case NccKernel::avx2: return "avx2";
    case NccKernel::vnni512: return "vnni512";
    case NccKernel::avxvnni: return "avxvnni";
    case NccKernel::neon_dotprod: return "neon_dotprod";
  }
  return "?";
}

// The int8 kernels this CPU has, each checked to be really the one that runs when asked for (a fallback would
// compare the reference with itself), and none of the others claimed.
std::vector<NccKernel> int8_kernels_of_this_cpu() {
  std::vector<NccKernel> have;
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) have.push_back(NccKernel::avx2);
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("avxvnni")) have.push_back(NccKernel::avxvnni);
  if (__builtin_cpu_supports("avx512vnni") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi"))
    have.push_back(NccKernel::vnni512);
#elif defined(__aarch64__)
  if (getauxval(AT_HWCAP) & HWCAP_ASIMDDP) have.push_back(NccKernel::neon_dotprod);
#endif
  for (NccKernel k : {NccKernel::avx2, NccKernel::avxvnni, NccKernel::vnni512, NccKernel::neon_dotprod}) {
    const bool has = std::find(have.begin(), have.end(), k) != have.end();
    if (has) {
      EXPECT_EQ(resolve_kernel(k), k) << kernel_name(k);
    } else {
      EXPECT_NE(resolve_kernel(k), k) << kernel_name(k) << " is not on this CPU";
    }
  }
  return have;
}

int at_or_zero(const cv::Mat& I, int r, int c) {
  return (r < 0 || c < 0 || r >= I.rows || c >= I.cols) ? 0 : I.at<std::uint8_t>(r, c);
}

// Pearson correlation of T (rows x cols at (tr, tc) in A) and the window at (ir, ic) of B (zero outside);
// 0 when either has zero variance.
double ncc_direct(const cv::Mat& A, int tr, int tc, const cv::Mat& B, int ir, int ic, int rows, int cols) {
  const double n = double(rows) * cols;
  double st = 0, si = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      st += at_or_zero(A, tr + r, tc + c);
      si += at_or_zero(B, ir + r, ic + c);
    }
  const double mt = st / n, mi = si / n;
  double num = 0, vt = 0, vi = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double a = at_or_zero(A, tr + r, tc + c) - mt, b = at_or_zero(B, ir + r, ic + c) - mi;
      num += a * b;
      vt += a * a;
      vi += b * b;
    }
  if (vt < 1e-9 || vi < 1e-9) return 0.0;
  return num / std::sqrt(vt * vi);
}

}  // namespace

TEST(Similarity, NeighbourhoodNccEqualsDirectFormula) {
  std::mt19937 rng(20);
  for (int trial = 0; trial < 6; ++trial) {
    const cv::Mat teach = sparse_random(rng, 70, 50, 8 + 6 * trial, 1 + 4 * trial);
    cv::Mat repeat = sparse_random(rng, 70, 50, 8 + 6 * trial, 1 + 4 * trial);
    if (trial == 5) repeat(cv::Rect(10, 10, 9, 9)).setTo(3);  // a flat (constant, non-zero) template
    AroiParams ap;
    ap.alpha = 4;  // l = 9
    ap.max_count = 0;
    ap.cutoff = 0.0;
    for (int beta : {5, 17}) {  // 17: 35 offsets, more than one SIMD chunk
      const TeachFeatures tf(teach, ap.side(), beta);
      const RepeatFeatures rf = make_repeat_features(repeat, ap);
      ASSERT_FALSE(rf.templates.empty());
      const int nd = 2 * beta + 1, l = ap.side();
      std::vector<float> out(nd * nd);
      double sum_zero = 0, sum_clip = 0;
      const size_t step = rf.templates.size() <= 25 ? 1 : 1 + rf.templates.size() / 25;
      for (size_t k = 0; k < rf.templates.size(); k += step) {
        const Aroi a = rf.templates[k].roi;
        for (auto border : {BorderMode::zero_pad, BorderMode::clip}) {
          neighbourhood_ncc(tf, rf, k, border, out.data());
          double best = -2;
          for (int dy = -beta; dy <= beta; ++dy)
            for (int dx = -beta; dx <= beta; ++dx) {
              const float got = out[(dy + beta) * nd + dx + beta];
              const bool inside = a.row + dy >= 0 && a.col + dx >= 0 && a.row + dy + l <= 50 && a.col + dx + l <= 70;
              if (border == BorderMode::clip && !inside) {
                ASSERT_TRUE(std::isnan(got));
                continue;
              }
              const double ref = ncc_direct(repeat, a.row, a.col, teach, a.row + dy, a.col + dx, l, l);
              ASSERT_NEAR(got, ref, 1e-5) << "trial " << trial << " k " << k << " offset " << dy << "," << dx;
              best = std::max(best, ref);
            }
          if (best < -1.5) best = 0;
          EXPECT_NEAR(aroi_similarity(tf, rf, k, border), best, 1e-5);
          (border == BorderMode::zero_pad ? sum_zero : sum_clip) += best;
        }
      }
      if (step == 1) {  // every template was checked: S is their sum
        EXPECT_NEAR(similarity(tf, rf, BorderMode::zero_pad), sum_zero, 1e-4);
        EXPECT_NEAR(similarity(tf, rf, BorderMode::clip), sum_clip, 1e-4);
      }
    }
  }
}

// The int8 kernels (AVX2, AVX-VNNI, AVX-512 VNNI, NEON dot product) against the float reference: cross terms are exact integers in all of
// them, so every NCC must be identical, for dense and sparse J's, several l / beta (one or more SIMD chunks, an
// odd number of offset rows), both border modes, and values > 127 (the int8 path must step aside).
TEST(Similarity, IntegerKernelsEqualFloatReference) {
  std::mt19937 rng(24);
  const NccKernel best = resolve_kernel(NccKernel::automatic);
  const std::vector<NccKernel> have = int8_kernels_of_this_cpu();
  std::printf("NCC kernel on this CPU: %s; int8 kernels compared with the float reference:", kernel_name(best));
  for (NccKernel k : have) std::printf(" %s", kernel_name(k));
  std::printf("\n");
  // scripts/arm64-test.sh runs this under qemu-aarch64 with and without the dot product and names the kernel
  // each CPU model must get, so that a broken detection cannot pass by comparing the reference with itself.
  if (const char* expect = std::getenv("DICH_EXPECT_NCC_KERNEL")) {
    EXPECT_STREQ(kernel_name(best), expect);
  }
  struct Case {
    int w, h, density, maxv, alpha, beta;
  };
  for (const Case c : {Case{256, 192, 80, 30, 12, 12}, Case{96, 70, 10, 5, 4, 30}, Case{80, 60, 45, 127, 6, 4},
                       Case{120, 90, 30, 200, 6, 9}, Case{64, 48, 60, 3, 2, 0}}) {
    const cv::Mat teach = sparse_random(rng, c.w, c.h, c.density, c.maxv);
    const cv::Mat repeat = sparse_random(rng, c.w, c.h, c.density, c.maxv);
    AroiParams ap;
    ap.alpha = c.alpha;
    ap.max_count = 40;
    ap.cutoff = 0.0;
    // Features are laid out for the kernel they serve.
    const TeachFeatures tf(teach, ap.side(), c.beta);  // for this CPU's best kernel
    const TeachFeatures tf_float(teach, ap.side(), c.beta, NccKernel::float_simd);
    const TeachFeatures tf_avx2(teach, ap.side(), c.beta, NccKernel::avx2);
    const TeachFeatures tf_vnni(teach, ap.side(), c.beta, NccKernel::vnni512);
    const TeachFeatures tf_avxvnni(teach, ap.side(), c.beta, NccKernel::avxvnni);
    const TeachFeatures tf_neon(teach, ap.side(), c.beta, NccKernel::neon_dotprod);
    auto features_for = [&](NccKernel k) -> const TeachFeatures& {
      return k == NccKernel::avx2 ? tf_avx2 : k == NccKernel::vnni512 ? tf_vnni : k == NccKernel::avxvnni ? tf_avxvnni
           : k == NccKernel::neon_dotprod ? tf_neon : tf;
    };
    // So are the repeat features (the word lists of the kernel they are made for).
    const RepeatFeatures rf = make_repeat_features(repeat, ap, NccKernel::float_simd);
    std::vector<RepeatFeatures> repeat_by_kernel;  // indexed by NccKernel
    for (int k = 0; k <= static_cast<int>(NccKernel::neon_dotprod); ++k)
      repeat_by_kernel.push_back(make_repeat_features(repeat, ap, static_cast<NccKernel>(k)));
    ASSERT_FALSE(rf.templates.empty());
    const bool int8 = resolve_kernel(NccKernel::automatic) != NccKernel::float_simd;
    if (int8 && tf.small_ && rf.templates[0].small && rf.templates[0].inv_norm > 0) {
      EXPECT_THROW(aroi_similarity(tf, rf, 0, BorderMode::zero_pad), InputError);  // float features, int8 kernel
    }
    EXPECT_EQ(tf.small_, c.maxv <= 127);
    EXPECT_TRUE(tf_float.bytes_.empty());
    EXPECT_EQ(tf.padded_.empty(), tf.small_ && resolve_kernel(NccKernel::automatic) != NccKernel::float_simd);
    const int nd = 2 * c.beta + 1;
    std::vector<float> ref(nd * nd), got(nd * nd);
    for (size_t k = 0; k < rf.templates.size(); ++k)
      for (auto border : {BorderMode::zero_pad, BorderMode::clip}) {
        neighbourhood_ncc(tf_float, rf, k, border, ref.data(), NccKernel::float_simd);
        for (auto kernel : {NccKernel::avx2, NccKernel::avxvnni, NccKernel::vnni512, NccKernel::neon_dotprod,
                            NccKernel::automatic}) {
          // A kernel this CPU lacks falls back to one of the others (checked above), already compared here.
          if (kernel != NccKernel::automatic && resolve_kernel(kernel) != kernel) continue;
          const RepeatFeatures& rk = repeat_by_kernel[static_cast<size_t>(kernel)];
          neighbourhood_ncc(features_for(kernel), rk, k, border, got.data(), kernel);
          for (int o = 0; o < nd * nd; ++o) {
            if (std::isnan(ref[o])) {
              ASSERT_TRUE(std::isnan(got[o]));
              continue;
            }
            ASSERT_EQ(got[o], ref[o]) << "case " << c.w << "x" << c.h << " beta " << c.beta << " k " << k
                                      << " offset " << o << " kernel " << kernel_name(kernel);
          }
          // The int8 paths have their own vector epilogue (fused multiply-add rounding may differ by an ulp).
          EXPECT_NEAR(aroi_similarity(features_for(kernel), rk, k, border, kernel),
                      aroi_similarity(tf_float, rf, k, border, NccKernel::float_simd), 1e-6);
        }
      }
  }
}

// The teach side's window statistics and non-zero mask (vectorised where the CPU allows) against the plain
// per-window sums, exactly: every NCC the kernels give is built on them.
TEST(Similarity, TeachWindowStatisticsAndMaskAreExact) {
  std::mt19937 rng(31);
  struct Case {
    int w, h, density, maxv, alpha, beta;
  };
  for (const Case c : {Case{256, 192, 40, 30, 12, 12}, Case{97, 61, 10, 5, 4, 7}, Case{50, 33, 70, 255, 3, 0},
                       Case{64, 48, 0, 1, 2, 3}}) {
    const cv::Mat J = sparse_random(rng, c.w, c.h, c.density, c.maxv);
    const int l = 2 * c.alpha + 1;
    for (NccKernel kernel : {NccKernel::automatic, NccKernel::float_simd}) {
      const TeachFeatures tf(J, l, c.beta, kernel);
      const int prow = c.h + 2 * c.beta, pcol = c.w + 2 * c.beta;
      auto padded = [&](int r, int col) { return at_or_zero(J, r - c.beta, col - c.beta); };
      for (int r = 0; r < prow + 1; ++r)
        for (int col = 0; col < static_cast<int>(tf.mask_words_) * 64; ++col) {
          const bool bit = (tf.row_mask_[static_cast<size_t>(r) * tf.mask_words_ + col / 64] >> (col % 64)) & 1;
          ASSERT_EQ(bit, r < prow && col < pcol && padded(r, col) != 0) << c.w << "x" << c.h << " row " << r << " col " << col;
        }
      const std::int64_t n = static_cast<std::int64_t>(l) * l;
      for (int r = 0; r + l <= prow; ++r)
        for (int col = 0; col + l <= pcol; ++col) {
          std::int64_t a = 0, q = 0;
          for (int y = 0; y < l; ++y)
            for (int x = 0; x < l; ++x) {
              const std::int64_t v = padded(r + y, col + x);
              a += v;
              q += v * v;
            }
          const std::int64_t var_n = n * q - a * a;
          const float inv = var_n > 0 ? static_cast<float>(std::sqrt(static_cast<double>(n) / static_cast<double>(var_n))) : 0.0f;
          const size_t at = static_cast<size_t>(r) * tf.window_stride_ + col;
          ASSERT_EQ(tf.window_sum_[at], static_cast<float>(a)) << c.w << "x" << c.h << " window " << r << "," << col;
          ASSERT_EQ(tf.window_inv_[at], inv) << c.w << "x" << c.h << " window " << r << "," << col;
        }
    }
  }
}

// The repeat features from aROIs selected beforehand (the dich.arois stage's) are those it selects itself.
TEST(Similarity, RepeatFeaturesFromGivenAroisEqualSelectingThem) {
  std::mt19937 rng(32);
  AroiParams ap;
  const cv::Mat J = sparse_random(rng, 256, 192, 40, 30);
  const RepeatFeatures a = make_repeat_features(J, ap), b = make_repeat_features(J, select_arois(J, ap), ap);
  ASSERT_FALSE(a.templates.empty());
  ASSERT_EQ(a.templates.size(), b.templates.size());
  for (size_t k = 0; k < a.templates.size(); ++k) {
    const auto &x = a.templates[k], &y = b.templates[k];
    EXPECT_TRUE(x.roi.row == y.roi.row && x.roi.col == y.roi.col && x.roi.size == y.roi.size && x.first_row == y.first_row);
    EXPECT_TRUE(x.sum == y.sum && x.mean == y.mean && x.inv_norm == y.inv_norm && x.small == y.small && x.max_value == y.max_value);
    for (int K = 0; K < 4; ++K) EXPECT_TRUE(x.first_run[K] == y.first_run[K] && x.run_count[K] == y.run_count[K]);
  }
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  for (size_t q = 0; q < a.pixels.size(); ++q)
    EXPECT_TRUE(a.pixels[q].row == b.pixels[q].row && a.pixels[q].col == b.pixels[q].col && a.pixels[q].value == b.pixels[q].value);
  EXPECT_EQ(a.row_start, b.row_start);
  for (int K = 0; K < 4; ++K) {
    ASSERT_EQ(a.runs[K].size(), b.runs[K].size());
    for (size_t q = 0; q < a.runs[K].size(); ++q)
      EXPECT_EQ(std::memcmp(&a.runs[K][q], &b.runs[K][q], sizeof(RepeatFeatures::QuadRun)), 0);
  }
  std::vector<Aroi> outside{Aroi{190, 0, ap.side(), 1}};
  EXPECT_THROW(make_repeat_features(J, outside, ap), InputError);
}

TEST(Similarity, FindsADisplacedPatchAndScoresFlatAsZero) {
  std::mt19937 rng(21);
  cv::Mat repeat = cv::Mat::zeros(192, 256, CV_8UC1);
  sparse_random(rng, 25, 25, 40, 5).copyTo(repeat(cv::Rect(100, 80, 25, 25)));
  cv::Mat teach = cv::Mat::zeros(192, 256, CV_8UC1);
  repeat(cv::Rect(100, 80, 25, 25)).copyTo(teach(cv::Rect(100 - 7, 80 + 4, 25, 25)));
  AroiParams ap;
  const RepeatFeatures rf = make_repeat_features(repeat, ap);
  ASSERT_GE(rf.templates.size(), 1u);
  EXPECT_EQ(rf.templates[0].roi.row, 80);
  EXPECT_EQ(rf.templates[0].roi.col, 100);
  const TeachFeatures tf(teach, 25, 12);
  std::vector<float> out(25 * 25);
  neighbourhood_ncc(tf, rf, 0, BorderMode::zero_pad, out.data());
  const int best = static_cast<int>(std::max_element(out.begin(), out.end()) - out.begin());
  EXPECT_EQ(best / 25 - 12, 4);
  EXPECT_EQ(best % 25 - 12, -7);
  EXPECT_NEAR(out[best], 1.0, 1e-5);
  const TeachFeatures empty(cv::Mat::zeros(192, 256, CV_8UC1), 25, 12);
  EXPECT_EQ(similarity(empty, rf, BorderMode::zero_pad), 0.0);
  // Near a border, zero padding searches symmetric offsets; clipping only the inside ones.
  cv::Mat rep2 = cv::Mat::zeros(192, 256, CV_8UC1);
  sparse_random(rng, 25, 25, 40, 5).copyTo(rep2(cv::Rect(0, 0, 25, 25)));
  cv::Mat teach2 = cv::Mat::zeros(192, 256, CV_8UC1);
  rep2(cv::Rect(3, 3, 22, 22)).copyTo(teach2(cv::Rect(0, 0, 22, 22)));  // content moved up-left, partly out
  const RepeatFeatures rf2 = make_repeat_features(rep2, ap);
  const TeachFeatures tf2(teach2, 25, 12);
  const float zp = aroi_similarity(tf2, rf2, 0, BorderMode::zero_pad), cl = aroi_similarity(tf2, rf2, 0, BorderMode::clip);
  EXPECT_GT(zp, 0.6);
  EXPECT_GT(zp, cl + 0.3);
}

// A repeat yawed by more than beta: its content lies 30 px right of the teach's, out of reach of +-12. Moving the
// neighbourhoods by -30 finds it exactly; near the border they are clamped (the search stays inside the padding).
TEST(Similarity, MovedNeighbourhoodsReachAShiftBeyondBeta) {
  std::mt19937 rng(22);
  cv::Mat repeat = cv::Mat::zeros(192, 256, CV_8UC1);
  sparse_random(rng, 25, 25, 40, 5).copyTo(repeat(cv::Rect(120, 80, 25, 25)));
  sparse_random(rng, 25, 25, 40, 5).copyTo(repeat(cv::Rect(10, 20, 25, 25)));
  cv::Mat teach = cv::Mat::zeros(192, 256, CV_8UC1);
  repeat(cv::Rect(120, 80, 25, 25)).copyTo(teach(cv::Rect(90, 80, 25, 25)));
  AroiParams ap;
  RepeatFeatures rf = make_repeat_features(repeat, ap);
  ASSERT_EQ(rf.templates.size(), 2u);
  const TeachFeatures tf(teach, 25, 12);
  size_t inner = rf.templates[0].roi.col == 120 ? 0 : 1, edge = 1 - inner;
  ASSERT_EQ(rf.templates[edge].roi.col, 10);
  EXPECT_LT(aroi_similarity(tf, rf, inner, BorderMode::zero_pad), 0.5f);
  move_neighbourhoods(rf, -30);
  EXPECT_EQ(rf.neighbourhood_dx, -30);
  EXPECT_EQ(rf.templates[inner].roi.col, 90);
  EXPECT_EQ(rf.templates[inner].repeat_col, 120);
  EXPECT_EQ(rf.templates[edge].roi.col, 0);  // 10 - 30 clamped to the image
  EXPECT_NEAR(aroi_similarity(tf, rf, inner, BorderMode::zero_pad), 1.0f, 1e-5);
  for (NccKernel k : {NccKernel::float_simd, NccKernel::automatic}) {
    const TeachFeatures tk(teach, 25, 12, k);
    EXPECT_NEAR(aroi_similarity(tk, rf, inner, BorderMode::clip, k), 1.0f, 1e-5) << kernel_name(k);
  }
  // Moving again starts from the aROI's own column, not from the moved one.
  move_neighbourhoods(rf, 0);
  EXPECT_EQ(rf.templates[inner].roi.col, 120);
  EXPECT_EQ(rf.templates[edge].roi.col, 10);
}

TEST(Shift, LikelihoodEqualsDirectFormula) {
  std::mt19937 rng(22);
  const int W = 64, H = 20, wc = 8;
  const cv::Mat teach = sparse_random(rng, W, H, 20, 4), repeat = sparse_random(rng, W, H, 20, 4);
  const auto s = shift_likelihood(teach, repeat, wc);
  const int M = W - wc;
  ASSERT_EQ(s.size(), size_t(2 * M + 1));
  std::vector<double> ref(2 * M + 1, 0.0);
  for (int k = 0; k < W / wc; ++k)
    for (int x = 0; x <= W - wc; ++x) ref[x - k * wc + M] += ncc_direct(teach, 0, k * wc, repeat, 0, x, H, wc);
  for (int i = 0; i < 2 * M + 1; ++i) ASSERT_NEAR(s[i], ref[i], 1e-4) << i;
}

TEST(Shift, SignConventionRepeatContentToTheRight) {
  std::mt19937 rng(23);
  const cv::Mat scene = sparse_random(rng, 340, 192, 10, 6);
  const cv::Mat teach = scene(cv::Rect(40, 0, 256, 192)).clone();
  for (int k : {-9, 0, 6, 30}) {
    // Repeat content shifted RIGHT by k: repeat column x shows scene column (40 + x - k).
    const cv::Mat repeat = scene(cv::Rect(40 - k, 0, 256, 192)).clone();
    ShiftEstimator est(ShiftParams{});
    const ShiftResult r = est.push(teach, repeat);
    const int argmax = static_cast<int>(std::max_element(r.likelihood.begin(), r.likelihood.end()) - r.likelihood.begin()) - r.max_shift;
    EXPECT_EQ(argmax, k);
    EXPECT_TRUE(r.valid);
    EXPECT_NEAR(r.h, k, 1.0);
  }
  ShiftEstimator est(ShiftParams{});
  const cv::Mat blank = cv::Mat::zeros(192, 256, CV_8UC1);
  const ShiftResult r = est.push(blank, blank);
  EXPECT_FALSE(r.valid);  // all-zero sum: no estimate, no division by zero
  EXPECT_EQ(r.h, 0.0);
  EXPECT_THROW(shift_likelihood(blank, cv::Mat::zeros(10, 10, CV_8UC1), 16), InputError);
}
