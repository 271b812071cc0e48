// Difference image similarity (thesis section 3.2.2, Eq. 3.5-3.8) with normalized cross-correlation
// (appendix B.3). NCC here is the Pearson correlation of the two windows,
//   ncc = sum((T - mean T)(I - mean I)) / (||T - mean T|| * ||I - mean I||)  in [-1, 1],
// which is Eq. B.18/B.22 with the window size factor that the thesis' std() normalisation leaves in; a window
// (or template) of zero variance has NCC 0 by definition.
//
// Why it is fast: J is small integer counts and mostly zero. A repeat aROI is kept as a sparse list of its
// non-zero pixels, so the cross term costs (non-zeros x offsets) instead of (l^2 x offsets), computed with
// SIMD rows of offsets; teach rows that are empty across a neighbourhood are skipped; the teach side's window
// sums and inverse norms for every window position come from integral images once per teach image
// (TeachFeatures) and are shared by every aROI and every repeat image.
#pragma once

#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dich/aroi.hpp"
#include "dich/params.hpp"

namespace dich {

class TeachMemory;

/// One non-zero pixel of an aROI template, relative to the aROI's top-left corner.
struct SparsePixel {
  std::uint16_t row = 0;
  std::uint16_t col = 0;
  float value = 0.0f;
};

/// The aROIs of one repeat J' with their sparse templates (Eq. 3.5 rho ranges): the non-zero pixels (for the float
/// kernel, which every J with values > 127 needs) and the word lists of the int8 kernel they were made for.
struct RepeatFeatures {
  struct Template {
    Aroi roi;                     ///< the aROI; roi.col is where its teach neighbourhood is centred (move_neighbourhoods)
    int repeat_col = 0;           ///< the aROI's column in the repeat J
    std::uint32_t first_row = 0;  ///< index into row_start of this template's l+1 row offsets
    double sum = 0.0;             ///< sum of T
    double mean = 0.0;            ///< mean of T over l^2 pixels
    double inv_norm = 0.0;        ///< 1 / ||T - mean T||; 0 for a flat template (its score is 0)
    std::uint32_t first_run[4] = {};  ///< per run length K = 1..4: index into runs[K-1] of this template's runs
    std::uint32_t run_count[4] = {};
    bool small = true;            ///< every value <= 127 (the int8 kernels may be used)
    std::uint8_t max_value = 0;   ///< largest value of the template
    std::uint32_t first_segment = 0, segment_count = 0;  ///< into segments
    std::uint32_t first_stretch_run[3] = {};  ///< per K = 1..3: index into stretch_runs[K-1]
    std::uint32_t stretch_run_count[3] = {};
  };
  int rows = 0, cols = 0;  ///< size of J'
  int neighbourhood_dx = 0;  ///< move_neighbourhoods(): horizontal offset of the teach neighbourhoods (0 = Eq. 3.6)
  /// The kernel these were made for (resolved): vnni512 has segments and stretch_runs, avx2, avxvnni and
  /// neon_dotprod have runs, float_simd neither.
  NccKernel kernel = NccKernel::float_simd;
  std::vector<Template> templates;
  std::vector<SparsePixel> pixels;        ///< all templates' non-zero pixels, row-major per template
  std::vector<std::uint32_t> row_start;   ///< per template: l+1 offsets into pixels, one per template row
  /// For the int8 kernels: the template's non-zero words of 4 int8 values (columns 4q..4q+3 of row r, zero past
  /// l, little-endian), as vertical runs of K = 1..4 consecutive rows in one column group. Lists rather than a
  /// dense block so the kernels' inner loops have no branch; runs because the kernels are bounded by teach-row
  /// loads, not arithmetic, and K words of a run share K + 4 of their 5K teach-row loads.
  struct QuadRun {
    std::uint16_t row, quad;   ///< first row r and column group q
    std::uint32_t value[4];    ///< words of rows r ... r+K-1 (the rest 0)
  };
  std::vector<QuadRun> runs[4];  ///< runs[K-1]: runs of K rows
  /// The same words for the AVX-512 kernel: every maximal vertical stretch of 4 or more non-zero words in one column
  /// group is one segment (its length + 4 teach-row loads per pass serve all its words; cut into runs of 4 it cost 8
  /// loads per 4 words), and the shorter stretches are runs of their length (stretch_runs[K-1], K = 1..3).
  struct Segment {
    std::uint16_t row, quad;        ///< first row r and column group q
    std::uint32_t length;           ///< rows r ... r+length-1
    std::uint32_t first_word;       ///< their words: segment_words[first_word ...]
  };
  std::vector<Segment> segments;
  std::vector<std::uint32_t> segment_words;
  std::vector<QuadRun> stretch_runs[3];
};

/// Selects the aROIs of J' (Algorithm 1) and prepares their sparse templates for `kernel` (automatic = the best
/// one of this CPU; the NCC functions need the features of the kernel they run).
RepeatFeatures make_repeat_features(const cv::Mat& J, const AroiParams& params,
                                    NccKernel kernel = NccKernel::automatic);
/// The same from the aROIs select_arois(J, params) gave (the dich.arois stage's), without selecting them again.
RepeatFeatures make_repeat_features(const cv::Mat& J, const std::vector<Aroi>& arois, const AroiParams& params,
                                    NccKernel kernel = NccKernel::automatic);

/// Moves every aROI's neighbourhood in the teach J by dx columns: template k is then matched around teach column
/// roi.col + dx instead of roi.col (its roi.col is changed; the template itself stays). A repeat whose content
/// lies h pixels to the right of the teach's (a yawed robot) finds its matches at dx = -h, which a neighbourhood of
/// +-beta around its own column misses once |h| > beta. Clamped per template so that the neighbourhood stays
/// where the teach features are padded (roi.col + dx in [0, cols - l]); rf.neighbourhood_dx records dx.
void move_neighbourhoods(RepeatFeatures& rf, int dx);

/// One teach J prepared for aROI matching with side l and padding beta: a zero-padded copy in the layout of
/// the kernel it serves (bytes for the int8 kernels; float rows for the float kernel and for J's with values
/// > 127), a one-bit-per-pixel non-zero mask (for skipping empty rows), and for every l x l window of the
/// padded image its sum and inverse norm (Eq. B.10-B.17). About 0.49 MB for 256x192, l = 25, beta = 12 (int8).
class TeachFeatures {
 public:
  /// `kernel`: the NCC kernel these features will be used with (automatic = the best one of this CPU). Features
  /// built for an int8 kernel serve every int8 kernel; the float kernel needs features built for it.
  TeachFeatures(const cv::Mat& J, int l, int beta, NccKernel kernel = NccKernel::automatic);
  /// Rebuilds in place for another J (reusing the allocated buffers).
  void rebuild(const cv::Mat& J, int l, int beta, NccKernel kernel = NccKernel::automatic);

  int l() const { return l_; }
  int beta() const { return beta_; }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  size_t bytes() const;

  // Layout (public for the kernels; treat as read-only).
  int l_ = 0, beta_ = 0, rows_ = 0, cols_ = 0;
  size_t stride_ = 0;                  // floats per padded row (with slack for full-width SIMD reads)
  size_t mask_words_ = 0;              // 64-bit words per row_mask_ row
  size_t window_stride_ = 0;           // entries per window-stat row
  std::vector<float> padded_;          // (rows + 2 beta + 1) x stride_; only for the float kernel
  std::vector<std::uint64_t> row_mask_;  // bit c of row R: padded pixel (R, c) is non-zero (spare zero rows)
  std::vector<float> window_sum_;      // (rows + 2 beta - l + 1) x window_stride_
  std::vector<float> window_inv_;      // 1 / ||I - mean I|| per window, 0 when flat
  bool small_ = false;                 // every value of J <= 127: the int8 kernels apply
  int max_value_ = 0;                  // largest value of J
  // For the int8 kernels: the padded bytes themselves, (rows + 2 beta + spare) x bytes_stride_. They expand
  // them in registers to lanes of 4 consecutive bytes (one lane meets four template columns), so a teach image
  // costs a quarter of the memory traffic and cache space of a stored expansion.
  size_t bytes_stride_ = 0;
  std::vector<std::uint8_t> bytes_;
};

/// The implementation NccKernel::automatic resolves to on this CPU (never automatic).
NccKernel resolve_kernel(NccKernel requested);

/// NCC of template k against the teach window at every offset (dy, dx) in [-beta, beta]^2, written to
/// out[(dy + beta) * (2 beta + 1) + (dx + beta)]. Offsets excluded by BorderMode::clip get NaN.
void neighbourhood_ncc(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border,
                       float* out, NccKernel kernel = NccKernel::automatic);

/// Eq. 3.7: s(i, j, k) = max NCC over the neighbourhood (0 for a flat template or no valid offset).
float aroi_similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, size_t k, BorderMode border,
                      NccKernel kernel = NccKernel::automatic);

/// Eq. 3.8: S(i, j) = sum over the aROIs of J'_j of s(i, j, k).
double similarity(const TeachFeatures& teach, const RepeatFeatures& repeat, BorderMode border,
                  NccKernel kernel = NccKernel::automatic);

/// Thread-safe LRU of TeachFeatures over a TeachMemory, shared by everything that scores aROIs.
class TeachFeatureCache {
 public:
  TeachFeatureCache(std::shared_ptr<const TeachMemory> memory, int l, int beta, size_t capacity,
                    NccKernel kernel = NccKernel::automatic);
  /// The prepared teach image i (computed once on first use; concurrent callers of the same i wait for it).
  std::shared_ptr<const TeachFeatures> get(size_t teach_index);
  size_t capacity() const { return capacity_; }
  size_t misses() const;

 private:
  // One slot per teach image: the first caller builds it (outside the cache lock) and concurrent callers of
  // the same image wait for that build instead of repeating it.
  struct Slot {
    std::once_flag once;
    std::shared_ptr<const TeachFeatures> features;
  };
  std::shared_ptr<const TeachMemory> memory_;
  // Evicted features return their buffers here (through the shared_ptr deleter, also after eviction while a
  // user still held them); weakly referenced, so features may outlive the cache.
  struct Pool {
    static constexpr size_t kMaxSpare = 4;
    std::mutex mutex;
    std::vector<std::unique_ptr<TeachFeatures>> spare;
  };
  int l_, beta_;
  size_t capacity_;
  NccKernel kernel_;
  std::shared_ptr<Pool> pool_;
  mutable std::mutex mutex_;
  std::list<size_t> lru_;  // front = most recent
  std::unordered_map<size_t, std::pair<std::shared_ptr<Slot>, std::list<size_t>::iterator>> map_;
  size_t misses_ = 0;
};

}  // namespace dich
