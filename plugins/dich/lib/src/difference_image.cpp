#include "dich/difference_image.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include <opencv2/imgproc.hpp>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace dich {

cv::Mat luminance(const cv::Mat& frame) {
  cv::Mat lum;
  luminance_into(frame, lum);
  return lum;
}

void luminance_into(const cv::Mat& frame, cv::Mat& lum) {
  if (frame.empty()) throw InputError("difference image: empty camera frame");
  if (frame.depth() != CV_8U)
    throw InputError("difference image: camera frame must be 8-bit (got OpenCV depth " +
                     std::to_string(frame.depth()) + ")");
  switch (frame.channels()) {
    case 1: frame.copyTo(lum); break;
    case 3: cv::cvtColor(frame, lum, cv::COLOR_BGR2GRAY); break;
    case 4: cv::cvtColor(frame, lum, cv::COLOR_BGRA2GRAY); break;
    default:
      throw InputError("difference image: camera frame must have 1, 3 or 4 channels (got " +
                       std::to_string(frame.channels()) + ")");
  }
}

std::vector<std::uint8_t> threshold_table(const DifferenceParams& p) {
  p.validate();
  double lg[256];
  for (int i = 0; i < 256; ++i) {
    const double v = p.log_offset + i;
    lg[i] = std::log(v > 0.0 ? v : 0.5);  // log_offset 0: a black pixel reads as half a grey level
  }
  std::vector<std::uint8_t> t(256 * 256);
  for (int prev = 0; prev < 256; ++prev)
    for (int cur = 0; cur < 256; ++cur) {
      const double d = lg[cur] - lg[prev];
      const bool changed = p.mode == LogRatioMode::absolute ? std::abs(d) > p.delta : d > p.delta;
      t[prev * 256 + cur] = changed ? 1 : 0;
    }
  return t;
}

int area_levels_for(const DifferenceParams& p, int camera_width, int camera_height) {
  if (p.threshold_at != ThresholdAt::camera_area_sum) return 1;
  if (p.area_levels > 0) return p.area_levels;
  const double cell = (double(camera_width) / p.width) * (double(camera_height) / p.height);
  return std::clamp(static_cast<int>(std::lround(cell)), 1, std::max(1, 255 / p.tau));
}

namespace {

// Overlap weights of a 1-D area resampling from n_in to n_out samples, in integer units: input sample x spans
// [x*n_out, (x+1)*n_out) and output cell c spans [c*n_in, (c+1)*n_in) on a common grid of n_in*n_out units.
struct Taps {
  std::vector<int> start;   // first input index per output cell
  std::vector<int> count;   // number of input samples per output cell
  std::vector<int> weight;  // flattened weights
  std::vector<int> offset;  // offset into weight per output cell
};

Taps make_taps(int n_in, int n_out) {
  Taps t;
  t.start.resize(n_out);
  t.count.resize(n_out);
  t.offset.resize(n_out);
  for (int c = 0; c < n_out; ++c) {
    const long long lo = static_cast<long long>(c) * n_in, hi = static_cast<long long>(c + 1) * n_in;
    const int x0 = static_cast<int>(lo / n_out);
    const int x1 = static_cast<int>((hi + n_out - 1) / n_out);  // exclusive
    t.start[c] = x0;
    t.offset[c] = static_cast<int>(t.weight.size());
    int cnt = 0;
    for (int x = x0; x < x1 && x < n_in; ++x) {
      const long long a = std::max<long long>(lo, static_cast<long long>(x) * n_out);
      const long long b = std::min<long long>(hi, static_cast<long long>(x + 1) * n_out);
      if (b > a) {
        t.weight.push_back(static_cast<int>(b - a));
        ++cnt;
      } else if (cnt == 0) {
        ++t.start[c];
      }
    }
    t.count[c] = cnt;
  }
  return t;
}

}  // namespace

cv::Mat area_sum_downscale(const cv::Mat& acc, int width, int height, int levels) {
  CV_Assert(acc.type() == CV_8UC1);
  const int W = acc.cols, H = acc.rows;
  const Taps tx = make_taps(W, width), ty = make_taps(H, height);
  // Vertical pass first, on whole camera rows (the inner loop runs along a row, which the compiler vectorises):
  // J rows x camera columns, weights in units of 1/height of a camera pixel. A column's weights add up to H, so
  // a sum is at most 255 H. Scratch kept per thread: a fresh buffer per J cost page faults.
  // Rows of W + taps values, the last ones 0: the horizontal pass reads a fixed number of taps per cell (below).
  const int taps = *std::max_element(tx.count.begin(), tx.count.end());
  const size_t vs_stride = static_cast<size_t>(W) + static_cast<size_t>(taps);
  thread_local std::vector<std::int32_t> vs;
  vs.resize(static_cast<size_t>(height) * vs_stride);
  for (int r = 0; r < height; ++r) {
    std::int32_t* out = vs.data() + static_cast<size_t>(r) * vs_stride;
    std::fill(out, out + vs_stride, 0);
    const int* w = ty.weight.data() + ty.offset[r];
    for (int k = 0; k < ty.count[r]; ++k) {
      const std::uint8_t* in = acc.ptr<std::uint8_t>(ty.start[r] + k);
      const std::int32_t wk = w[k];
      for (int x = 0; x < W; ++x) out[x] += wk * in[x];
    }
  }
  // Horizontal pass and the rounding, per J row. The cell sums are exact in 64 bits (at most 255 W H). The
  // rounding division is done in doubles where that is exact: the numerator x and the divisor 2 den are integers
  // below 2^53, and the floor of the rounded quotient is the integer quotient q while 2 den (q + 1) < 2^53 (a
  // quotient that is not an integer lies at least 1 / (2 den) below q + 1). A 64-bit division per J pixel cost
  // a third of the downscale.
  cv::Mat out(height, width, CV_8UC1);
  const long long den = static_cast<long long>(W) * H;  // cell area in (1/width)x(1/height) units
  const bool exact_in_double = 2.0 * static_cast<double>(den) * (255.0 * levels + 2.0) < 0x1p52;
  const double den2 = 2.0 * static_cast<double>(den);
  // Every cell's weights padded with zeros to the same number of taps, so that the cell loop has a fixed inner
  // trip count (unrolled for the usual 2-4; a loop over each cell's own taps cost as much as the rest).
  std::vector<int> weight(static_cast<size_t>(width) * taps, 0);
  for (int c = 0; c < width; ++c)
    std::copy_n(tx.weight.begin() + tx.offset[c], tx.count[c], weight.begin() + static_cast<std::ptrdiff_t>(c) * taps);
  std::vector<long long> cell(width);
  std::vector<double> quotient(width);
  auto cells = [&](const std::int32_t* row, auto fixed) {
    constexpr int kTaps = decltype(fixed)::value;
    const int n = kTaps > 0 ? kTaps : taps;
    for (int c = 0; c < width; ++c) {
      const int* w = weight.data() + static_cast<size_t>(c) * n;
      const std::int32_t* px = row + tx.start[c];
      long long s = 0;
      for (int k = 0; k < n; ++k) s += static_cast<long long>(w[k]) * px[k];
      cell[c] = s;
    }
  };
  for (int r = 0; r < height; ++r) {
    const std::int32_t* row = vs.data() + static_cast<size_t>(r) * vs_stride;
    switch (taps) {
      case 2: cells(row, std::integral_constant<int, 2>{}); break;
      case 3: cells(row, std::integral_constant<int, 3>{}); break;
      case 4: cells(row, std::integral_constant<int, 4>{}); break;
      default: cells(row, std::integral_constant<int, 0>{}); break;
    }
    std::uint8_t* o = out.ptr<std::uint8_t>(r);
    if (exact_in_double) {
      for (int c = 0; c < width; ++c) quotient[c] = static_cast<double>(2 * levels * cell[c] + den);  // round half up
      for (int c = 0; c < width; ++c) quotient[c] = std::min(quotient[c] / den2, 255.0);  // vectorised
      for (int c = 0; c < width; ++c) o[c] = static_cast<std::uint8_t>(quotient[c]);
    } else {
      for (int c = 0; c < width; ++c)
        o[c] = static_cast<std::uint8_t>(std::min<long long>((2 * levels * cell[c] + den) / (2 * den), 255));
    }
  }
  return out;
}

namespace {

// The threshold table as one range of unchanged current luminances per previous luminance (lo[p] in the first 256
// bytes, hi[p] in the next 256), or empty where some row is not of that form. The log ratio is monotonic in the
// current luminance, so every row is (the check keeps the SIMD path exact whatever std::log does).
std::vector<std::uint8_t> unchanged_ranges(const std::vector<std::uint8_t>& table) {
  std::vector<std::uint8_t> range(512);
  for (int p = 0; p < 256; ++p) {
    const std::uint8_t* row = table.data() + p * 256;
    int lo = 0;
    while (lo < 256 && row[lo]) ++lo;
    if (lo == 256) return {};  // nothing unchanged: not a range
    int hi = lo;
    while (hi + 1 < 256 && !row[hi + 1]) ++hi;
    for (int c = 0; c < 256; ++c)
      if ((c < lo || c > hi) != (row[c] != 0)) return {};
    range[p] = static_cast<std::uint8_t>(lo);
    range[256 + p] = static_cast<std::uint8_t>(hi);
  }
  return range;
}

#if defined(__x86_64__)
bool cpu_has_vbmi() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vbmi");
}

// acc[x] += 1 where cur[x] lies outside the unchanged range of prev[x]: the table lookup for 64 pixels at a time,
// the two 256-entry range tables held in registers (a byte permutation looks up 128 entries; the high bit of prev
// picks the half).
__attribute__((target("avx512f,avx512bw,avx512vbmi"))) void add_changes_vbmi(const std::uint8_t* prev,
                                                                             const std::uint8_t* cur, std::uint8_t* acc,
                                                                             int n, const std::uint8_t* range) {
  const __m512i lo0 = _mm512_loadu_si512(range), lo1 = _mm512_loadu_si512(range + 64);
  const __m512i lo2 = _mm512_loadu_si512(range + 128), lo3 = _mm512_loadu_si512(range + 192);
  const __m512i hi0 = _mm512_loadu_si512(range + 256), hi1 = _mm512_loadu_si512(range + 320);
  const __m512i hi2 = _mm512_loadu_si512(range + 384), hi3 = _mm512_loadu_si512(range + 448);
  for (int x = 0; x < n; x += 64) {
    const __mmask64 m = n - x >= 64 ? ~0ULL : (1ULL << (n - x)) - 1;
    const __m512i p = _mm512_maskz_loadu_epi8(m, prev + x);
    const __m512i c = _mm512_maskz_loadu_epi8(m, cur + x);
    const __mmask64 upper = _mm512_movepi8_mask(p);
    const __m512i lo = _mm512_mask_blend_epi8(upper, _mm512_permutex2var_epi8(lo0, p, lo1), _mm512_permutex2var_epi8(lo2, p, lo3));
    const __m512i hi = _mm512_mask_blend_epi8(upper, _mm512_permutex2var_epi8(hi0, p, hi1), _mm512_permutex2var_epi8(hi2, p, hi3));
    const __mmask64 changed = _mm512_cmplt_epu8_mask(c, lo) | _mm512_cmpgt_epu8_mask(c, hi);
    const __m512i a = _mm512_maskz_loadu_epi8(m, acc + x);
    _mm512_mask_storeu_epi8(acc + x, m, _mm512_sub_epi8(a, _mm512_movm_epi8(changed)));  // movm: -1 where changed
  }
}
#endif

}  // namespace

DifferenceImageBuilder::DifferenceImageBuilder(const DifferenceParams& params) : params_(params) {
  params_.validate();
  table_ = threshold_table(params_);
#if defined(__x86_64__)
  static const bool vbmi = cpu_has_vbmi();
  if (vbmi) unchanged_range_ = unchanged_ranges(table_);
#endif
}

namespace {

// v' = mean + (v - mean) * gain, rounded and clamped, through a 256-entry table (the mean is kept: the log ratio
// of Eq. 3.1 depends on the level). In place when out is lum.
void stretch_about(const cv::Mat& lum, double mean, double gain, cv::Mat& out) {
  cv::Mat table(1, 256, CV_8UC1);
  for (int v = 0; v < 256; ++v)
    table.at<std::uint8_t>(v) = cv::saturate_cast<std::uint8_t>(std::lround(mean + (v - mean) * gain));
  cv::LUT(lum, table, out);
}

// In place: the frame stretched to sd_target about its own mean (DifferenceParams::contrast_sd).
void normalise_contrast(cv::Mat& lum, double sd_target) {
  cv::Scalar mean, sd;
  cv::meanStdDev(lum, mean, sd);
  // Stretch only: a frame of at least this contrast is left as it is (a flat frame: nothing to stretch).
  const double gain = sd[0] > 0.5 ? std::max(1.0, sd_target / sd[0]) : 1.0;
  stretch_about(lum, mean[0], gain, lum);
}

}  // namespace

void stretch_contrast(const cv::Mat& lum, double gain, cv::Mat& out) {
  if (lum.type() != CV_8UC1) throw InputError("stretch_contrast: the luminance must be CV_8UC1");
  if (!(gain > 0.0) || !std::isfinite(gain)) throw InputError("stretch_contrast: the gain must be finite and > 0");
  if (gain == 1.0) {
    if (out.data != lum.data) lum.copyTo(out);
    return;
  }
  stretch_about(lum, cv::mean(lum)[0], gain, out);
}

double relative_contrast(double mean, double sd, double log_offset) {
  const double level = mean + log_offset;
  if (!(sd > 0.0) || !(level >= 1.0) || !std::isfinite(sd) || !std::isfinite(level)) return 0.0;
  return sd / level;
}

ContrastMatcher::ContrastMatcher(const ContrastMatchParams& params, double teach_contrast)
    : params_(params), teach_(std::isfinite(teach_contrast) && teach_contrast > 0.0 ? teach_contrast : 0.0) {
  params_.validate();
  window_.reserve(static_cast<size_t>(params_.frames));
}

void ContrastMatcher::observe(double frame_contrast) {
  if (!std::isfinite(frame_contrast)) return;
  if (window_.size() < static_cast<size_t>(params_.frames)) {
    window_.push_back(frame_contrast);
  } else {
    window_[next_] = frame_contrast;
    next_ = (next_ + 1) % window_.size();
  }
}

double ContrastMatcher::repeat_contrast() const {
  if (window_.empty()) return 0.0;
  std::vector<double> v = window_;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));  // the mean of the two middle ones
}

double ContrastMatcher::gain() const {
  if (!params_.enabled || teach_ <= 0.0 || window_.empty()) return 1.0;
  const double s = repeat_contrast();
  if (s <= 0.0) return 1.0;  // flat or black frames (a covered lens): nothing to stretch
  if (s >= params_.ratio * teach_) return 1.0;
  return std::min(teach_ / s, params_.max_gain);
}

void ContrastMatcher::reset() {
  window_.clear();
  next_ = 0;
}

cv::Mat appearance_thumbnail(const cv::Mat& frame) {
  cv::Mat lum = frame.channels() == 1 ? frame : luminance(frame);
  cv::Mat out;
  cv::resize(lum, out, cv::Size(kAppearanceWidth, kAppearanceHeight), 0, 0, cv::INTER_AREA);
  return out;
}

void appearance_descriptor(const cv::Mat& thumbnail, float* out) {
  constexpr int n = kAppearanceWidth * kAppearanceHeight;
  std::fill(out, out + n, 0.0f);
  if (thumbnail.empty()) return;
  if (thumbnail.type() != CV_8UC1 || thumbnail.cols != kAppearanceWidth || thumbnail.rows != kAppearanceHeight)
    throw InputError("appearance thumbnail must be CV_8UC1 " + std::to_string(kAppearanceWidth) + "x" +
                     std::to_string(kAppearanceHeight));
  double sum = 0, sq = 0;
  for (int y = 0; y < kAppearanceHeight; ++y)
    for (int x = 0; x < kAppearanceWidth; ++x) {
      const double v = thumbnail.at<std::uint8_t>(y, x);
      sum += v;
      sq += v * v;
    }
  const double mean = sum / n, var = sq / n - mean * mean;
  if (!(var > 1e-6)) return;
  const double inv = 1.0 / std::sqrt(var);
  for (int y = 0; y < kAppearanceHeight; ++y)
    for (int x = 0; x < kAppearanceWidth; ++x)
      out[y * kAppearanceWidth + x] = static_cast<float>((thumbnail.at<std::uint8_t>(y, x) - mean) * inv);
}

void DifferenceImageBuilder::match_contrast(const ContrastMatchParams& params, double teach_contrast) {
  params.validate();
  gain_ = 1.0;
  raw_previous_.release();
  // Off: no matcher at all, so nothing is measured or copied and the J's are those of a builder without it.
  if (params.enabled) matcher_.emplace(params, teach_contrast);
  else matcher_.reset();
}

void DifferenceImageBuilder::reset() {
  if (matcher_) matcher_->reset();
  gain_ = 1.0;
  raw_previous_.release();
  previous_.release();
  accumulated_.release();
  diffs_ = 0;
  next_index_ = 0;
  camera_size_ = cv::Size();
}

cv::Mat DifferenceImageBuilder::prepare(cv::Mat lum) const {
  if (params_.blur_sigma > 0.0) {
    cv::Mat blurred;  // a new buffer, so the caller's frame is never aliased
    cv::GaussianBlur(lum, blurred, cv::Size(0, 0), params_.blur_sigma, params_.blur_sigma, cv::BORDER_REFLECT_101);
    lum = blurred;
  }
  if (params_.threshold_at == ThresholdAt::j_resolution) {
    cv::Mat small;
    cv::resize(lum, small, cv::Size(params_.width, params_.height), 0, 0, cv::INTER_AREA);
    lum = small;
  }
  return lum;
}

std::optional<DifferenceImage> DifferenceImageBuilder::push(const cv::Mat& frame, std::uint64_t camera_frame,
                                                            double stamp) {
  // Luminance into the buffer of the frame before the previous one: no allocation per frame. It is our own copy,
  // so the caller may reuse its frame buffer.
  luminance_into(frame, spare_);
  cv::Mat lum = spare_;
  // The appearance of the frame that completes a J, from its camera-resolution luminance (before blur/downscale).
  cv::Mat appearance;
  if (!previous_.empty() && diffs_ + 1 >= params_.tau) appearance = appearance_thumbnail(lum);
  if (params_.contrast_sd > 0.0) normalise_contrast(lum, params_.contrast_sd);
  if (camera_size_.area() == 0) {
    camera_size_ = lum.size();
    levels_ = area_levels_for(params_, lum.cols, lum.rows);
  } else if (lum.size() != camera_size_) {
    throw InputError("difference image: camera frame size changed from " + std::to_string(camera_size_.width) +
                     "x" + std::to_string(camera_size_.height) + " to " + std::to_string(lum.cols) + "x" +
                     std::to_string(lum.rows) + " mid-stream");
  }
  // The frame's contrast as it enters the differencing: the teach memory's statistic (a J's last frame), and
  // what the contrast match watches (every frame).
  const bool completes = !previous_.empty() && diffs_ + 1 >= params_.tau;
  double frame_mean = 0.0, frame_sd = 0.0;
  if (completes || matcher_) {
    cv::Scalar mean, sd;
    cv::meanStdDev(lum, mean, sd);
    frame_mean = mean[0];
    frame_sd = sd[0];
  }
  if (matcher_) {
    matcher_->observe(relative_contrast(frame_mean, frame_sd, params_.log_offset));
    // The gain is decided when a J starts (its first frame, or its first difference) and kept for all its frames.
    if (previous_.empty() || diffs_ == 0) {
      const double g = matcher_->gain();
      if (g != gain_ && !previous_.empty()) {
        // The J's first frame (the last of the one before) was stretched by the old gain: again, by the new one.
        cv::Mat first;
        stretch_contrast(raw_previous_, g, first);
        previous_ = prepare(first);
      }
      gain_ = g;
    }
    // Kept for the next frame only when that one starts a J (this frame is the first one or completes a J): the
    // only frame the block above reads.
    if (previous_.empty() || completes) {
      lum.copyTo(raw_spare_);
      std::swap(raw_previous_, raw_spare_);
    }
    if (gain_ != 1.0) stretch_about(lum, frame_mean, gain_, lum);  // = stretch_contrast, whose mean is known here
  }
  lum = prepare(lum);
  // Keep lum as the previous frame; the old previous buffer becomes the spare (never handed out).
  auto keep_as_previous = [&] {
    if (lum.data == spare_.data) std::swap(previous_, spare_);
    else previous_ = lum;
  };
  if (previous_.empty()) {
    keep_as_previous();
    first_frame_ = camera_frame;
    first_stamp_ = stamp;
    return std::nullopt;
  }
  if (accumulated_.empty()) accumulated_ = cv::Mat::zeros(lum.size(), CV_8UC1);

  // K_t via the 256x256 table, added into the running sum (values <= tau <= 255, no overflow).
  const std::uint8_t* table = table_.data();
  const int rows = lum.rows, cols = lum.cols;
  for (int y = 0; y < rows; ++y) {
    const std::uint8_t* cur = lum.ptr<std::uint8_t>(y);
    const std::uint8_t* prev = previous_.ptr<std::uint8_t>(y);
    std::uint8_t* acc = accumulated_.ptr<std::uint8_t>(y);
#if defined(__x86_64__)
    if (!unchanged_range_.empty()) {
      add_changes_vbmi(prev, cur, acc, cols, unchanged_range_.data());
      continue;
    }
#endif
    for (int x = 0; x < cols; ++x) acc[x] += table[(prev[x] << 8) | cur[x]];
  }
  keep_as_previous();
  if (++diffs_ < params_.tau) return std::nullopt;

  DifferenceImage out;
  if (params_.threshold_at == ThresholdAt::j_resolution)
    out.image = accumulated_.clone();  // the sum buffer is reused for the next J
  else
    out.image = area_sum_downscale(accumulated_, params_.width, params_.height, levels_);
  out.index = next_index_++;
  out.first_frame = first_frame_;
  out.first_stamp = first_stamp_;
  out.last_frame = camera_frame;
  out.last_stamp = stamp;
  out.appearance = appearance;
  out.luminance_mean = frame_mean;
  out.luminance_sd = frame_sd;
  accumulated_.setTo(0);
  diffs_ = 0;
  first_frame_ = camera_frame;  // the last frame of J_k is the first frame of J_{k+1}
  first_stamp_ = stamp;
  return out;
}

}  // namespace dich
