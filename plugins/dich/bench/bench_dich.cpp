// DICH benchmarks (plain chrono, figures printed). Other builds may share the 2 cores: rerun when in doubt.
//  (a) pairing + shift per repeat J at Table 5.1 parameters vs a cv::matchTemplate baseline, 1 and 2 threads
//  (b) global search over a 1000-image teach record, 1 thread
//  (c) TeachMemory bytes per J and warm-cache start-up for 1000 images
//  (d) difference image time per 640x480 camera frame
// Usage: dich_algo_bench [--only=abcd] [--kernel=automatic|vnni512|avxvnni|avx2|neon_dotprod|float] [cache_dir]
//   (default cache: <tmp>/dich_bench_cache, removed at the end; --kernel: the NCC kernel of (a) and (b))
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "dich/localizer.hpp"
#include "dich/presets.hpp"
#include "dich/similarity.hpp"
#include "dich/synthetic.hpp"
#include "dich/teach_memory.hpp"

using namespace dich;
using Clock = std::chrono::steady_clock;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

std::vector<DifferenceImage> difference_images(const FrameSequence& seq, const DifferenceParams& p) {
  DifferenceImageBuilder b(p);
  std::vector<DifferenceImage> out;
  for (size_t f = 0; f < seq.size(); ++f)
    if (auto J = b.push(seq.frame(f), seq.frame_number(f), seq.stamp(f))) out.push_back(*J);
  return out;
}

// Baseline Eq. 3.7-3.8 with OpenCV: one matchTemplate(TM_CCOEFF_NORMED) per aROI per teach image, the
// neighbourhood clipped to the image.
double baseline_similarity(const cv::Mat& teach, const cv::Mat& repeat, const std::vector<Aroi>& arois, int beta) {
  double s = 0;
  cv::Mat res;
  for (const Aroi& a : arois) {
    const cv::Rect nb = cv::Rect(a.col - beta, a.row - beta, a.size + 2 * beta, a.size + 2 * beta) &
                        cv::Rect(0, 0, teach.cols, teach.rows);
    cv::matchTemplate(teach(nb), repeat(cv::Rect(a.col, a.row, a.size, a.size)), res, cv::TM_CCOEFF_NORMED);
    double mx;
    cv::minMaxLoc(res, nullptr, &mx);
    s += mx;
  }
  return s;
}

// Baseline Eq. 3.15: one matchTemplate per teach column.
void baseline_shift(const cv::Mat& teach, const cv::Mat& repeat, int w_c, std::vector<float>& s) {
  const int W = teach.cols, M = W - w_c;
  s.assign(2 * M + 1, 0.0f);
  cv::Mat res;
  for (int k = 0; k < W / w_c; ++k) {
    cv::matchTemplate(repeat, teach(cv::Rect(k * w_c, 0, w_c, teach.rows)), res, cv::TM_CCOEFF_NORMED);
    for (int x = 0; x < res.cols; ++x) s[x - k * w_c + M] += res.at<float>(0, x);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string only = "abcd", cache_arg;
  bool thesis = false;
  NccKernel kernel = NccKernel::automatic;
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    if (s == "--preset=thesis") {
      thesis = true;  // the thesis' trend and Eq. 3.16 (apply_thesis_behaviour), to compare the cost of the defaults
    } else if (s.rfind("--only=", 0) == 0) {
      only = s.substr(7);
    } else if (s.rfind("--kernel=", 0) == 0) {
      const std::string k = s.substr(9);
      if (k == "automatic") kernel = NccKernel::automatic;
      else if (k == "vnni512") kernel = NccKernel::vnni512;
      else if (k == "avxvnni") kernel = NccKernel::avxvnni;
      else if (k == "avx2") kernel = NccKernel::avx2;
      else if (k == "neon_dotprod") kernel = NccKernel::neon_dotprod;
      else if (k == "float") kernel = NccKernel::float_simd;
      else {
        std::fprintf(stderr, "dich_algo_bench: --kernel=%s: expected automatic, vnni512, avxvnni, avx2, neon_dotprod or float\n", k.c_str());
        return 2;
      }
    } else if (s == "-h" || s == "--help") {
      std::printf("usage: dich_algo_bench [--only=abcd] [--kernel=automatic|vnni512|avxvnni|avx2|neon_dotprod|float] [--preset=thesis] [cache_dir]\n"
                  "  (a) pairing + shift per repeat J, (b) global search, (c) teach memory, (d) difference images;\n"
                  "  cache_dir: where (c) writes its teach cache (default: a temporary folder, removed after)\n");
      return 0;
    } else if (s.rfind("-", 0) == 0) {
      std::fprintf(stderr, "dich_algo_bench: unknown option '%s' (try --help)\n", s.c_str());
      return 2;
    } else {
      cache_arg = s;
    }
  }
  auto part = [&](char c) { return only.find(c) != std::string::npos; };
  const std::string cache_dir =
      !cache_arg.empty() ? cache_arg : (std::filesystem::temp_directory_path() / "dich_bench_cache").string();
  const bool remove_cache = cache_arg.empty();
  cv::setNumThreads(1);
  std::printf("DICH benchmarks (other builds may be running on this 2-core machine; figures are wall time)\n");

  const DifferenceParams dp;  // Table 5.1: delta 0.1, tau 5, 256x192
  LocalizerParams lp;  // Table 5.1: alpha 12, beta 12, w_r 20, w_t 50, lambda 0.98, w_C 16
  if (thesis) apply_thesis_behaviour(lp);
  lp.similarity.kernel = kernel;
  const SyntheticScene scene(640, 480, 10600, 2024);

  // (d) difference images per camera frame
  if (part('d')) {
    SyntheticSequence seq(scene, 301, 0, 2, 0, 1.0, 1, "bench-d");
    std::vector<cv::Mat> frames;
    for (size_t f = 0; f < seq.size(); ++f) frames.push_back(seq.frame(f));
    for (auto where : {ThresholdAt::camera_area_sum, ThresholdAt::j_resolution}) {
      DifferenceParams p = dp;
      p.threshold_at = where;
      DifferenceImageBuilder b(p);
      const auto t0 = Clock::now();
      size_t n = 0;
      for (size_t f = 0; f < frames.size(); ++f) n += b.push(frames[f], f, f).has_value();
      std::printf("(d) difference image, 640x480 BGR, %s: %.3f ms per camera frame (%zu J's from %zu frames)\n",
                  where == ThresholdAt::camera_area_sum ? "camera_area_sum" : "j_resolution",
                  ms_since(t0) / frames.size(), n, frames.size());
    }
    // The repeat's contrast match (on by default): watching a repeat of the teach's contrast (no stretch), and
    // stretching one against a teach of twice its contrast.
    for (double teach_factor : {1.0, 2.0}) {
      DifferenceImageBuilder b(dp);
      cv::Scalar m, sd;
      cv::meanStdDev(luminance(frames[0]), m, sd);
      b.match_contrast(ContrastMatchParams{}, teach_factor * relative_contrast(m[0], sd[0], dp.log_offset));
      const auto t0 = Clock::now();
      size_t n = 0;
      for (size_t f = 0; f < frames.size(); ++f) n += b.push(frames[f], f, f).has_value();
      std::printf("(d) difference image, 640x480 BGR, camera_area_sum, contrast match %s: %.3f ms per camera frame\n",
                  teach_factor == 1.0 ? "watching (gain 1)" : "stretching (gain 2)", ms_since(t0) / frames.size());
    }
  }

  // (b)+(c) a 1000-image teach record (5001 frames at 640x480, 2 px of travel per frame)
  SyntheticSequence teach_seq(scene, 5001, 0, 2, 0, 1.0, 2, "bench-teach-1000");
  std::filesystem::remove_all(cache_dir);
  auto t0 = Clock::now();
  auto built = TeachMemory::open(teach_seq, dp, TeachMemoryOptions{cache_dir});
  const double build_ms = ms_since(t0);
  t0 = Clock::now();
  std::shared_ptr<const TeachMemory> mem = TeachMemory::open(teach_seq, dp, TeachMemoryOptions{cache_dir});
  const double open_ms = ms_since(t0);
  t0 = Clock::now();
  Localizer ready(mem, lp);
  const double ready_ms = ms_since(t0) + open_ms;
  std::printf("(c) TeachMemory: %zu teach J's, %zu bytes per J stored (image %d, coarse %d floats), file %.1f MB; "
              "first build %.0f ms (TBB, both cores, incl. rendering frames); warm-cache open %.2f ms, "
              "ready to match (open + Localizer) %.2f ms; from_cache=%d\n",
              mem->size(), mem->bytes_per_image(), mem->width() * mem->height(),
              mem->coarse_width() * mem->coarse_height(), mem->total_bytes() / 1e6, build_ms, open_ms, ready_ms,
              mem->from_cache());

  if (part('b')) {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    // Repeat starts at teach J 600 (kidnapped), same speed, other sensor noise.
    SyntheticSequence rep_seq(scene, 5 * 14 + 1, 600 * 5 * 2, 2, 0, 1.0, 3, "bench-kidnap");
    const auto rep = difference_images(rep_seq, dp);
    LocalizerParams g = lp;
    g.pairing.initial = InitialMode::global_search;
    Localizer loc(mem, g);
    for (const auto& J : rep) {
      const auto t = Clock::now();
      const auto r = loc.push(J);
      const double ms = ms_since(t);
      if (r.pairing.global_search_ran || r.pairing.localized) {
        std::printf("(b) global search, 1000 teach J's, 1 thread: repeat J %zu: %s, %.0f ms, %zu S(i,j) computed, "
                    "confidence %.2f, paired teach %lld (truth %zu)\n",
                    static_cast<size_t>(J.index), to_string(r.pairing.status), ms, r.pairing.evaluations,
                    r.pairing.confidence, static_cast<long long>(r.pairing.teach_index), 600 + static_cast<size_t>(J.index));
        if (r.pairing.localized) break;
      }
    }
  }

  // (a) pairing + shift per repeat J vs baseline, on the first 300 teach J's; repeat = same route.
  if (part('a')) {
    SyntheticSequence rep_seq(scene, 5 * 140 + 1, 0, 2, 0, 1.0, 4, "bench-repeat");
    const auto rep = difference_images(rep_seq, dp);
    const int warm = 20;
    double median_1 = 0;
    for (int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      Localizer loc(mem, lp);
      double ours = 0, base_col = 0, base_map = 0, base_eq = 0;
      std::vector<double> ours_steps, base_steps_ms, base_eq_ms;  // per-step times: the median resists load spikes
      size_t evals = 0, arois = 0, steps = 0, base_steps = 0, map_steps = 0, base_eq_cells = 0;
      // Equal-work baseline state: the last w_r repeat J's with their aROIs, and the previous teach window.
      std::deque<std::pair<cv::Mat, std::vector<Aroi>>> recent;
      std::int64_t prev_lo = 0, prev_hi = 0;
      arena.execute([&] {
        for (const auto& J : rep) {
          auto t = Clock::now();
          const auto r = loc.push(J);
          const double ms = ms_since(t);
          const std::int64_t lo = r.pairing.window_first, hi = lo + static_cast<std::int64_t>(r.pairing.similarity.size());
          if (threads == 1) {
            recent.emplace_back(J.image, select_arois(J.image, lp.aroi));
            while (recent.size() > static_cast<size_t>(lp.pairing.w_r)) recent.pop_front();
          }
          const std::int64_t entered_lo = prev_lo, entered_hi = prev_hi;
          prev_lo = lo;
          prev_hi = hi;
          if (static_cast<int>(J.index) < warm) continue;
          ours += ms;
          ours_steps.push_back(ms);
          evals += r.pairing.evaluations;
          arois += r.pairing.arois;
          ++steps;
          if (threads == 1) {
            // Baseline, same work per step as a cache-less column: every teach image of the window x every aROI
            // of the new repeat J, plus the shift of the new pair.
            const std::vector<Aroi> ar = select_arois(J.image, lp.aroi);
            t = Clock::now();
            double sink = 0;
            for (size_t i = 0; i < r.pairing.similarity.size(); ++i)
              sink += baseline_similarity(mem->image(r.pairing.window_first + i), J.image, ar, lp.similarity.beta);
            std::vector<float> sv;
            baseline_shift(mem->image(r.pairing.teach_index), J.image, lp.shift.w_c, sv);
            base_col += ms_since(t);
            base_steps_ms.push_back(ms_since(t));
            ++base_steps;
            // Equal work: the same cells the tracker computes per J -- the new column, plus every teach image
            // that entered the window against the w_r - 1 older repeat J's (their column needs it for the fit).
            t = Clock::now();
            size_t cells = 0;
            for (std::int64_t i = lo; i < hi; ++i) {
              sink += baseline_similarity(mem->image(i), J.image, recent.back().second, lp.similarity.beta);
              ++cells;
              if (i >= entered_lo && i < entered_hi) continue;
              for (size_t e = 0; e + 1 < recent.size(); ++e, ++cells)
                sink += baseline_similarity(mem->image(i), recent[e].first, recent[e].second, lp.similarity.beta);
            }
            baseline_shift(mem->image(r.pairing.teach_index), J.image, lp.shift.w_c, sv);
            base_eq += ms_since(t);
            base_eq_ms.push_back(ms_since(t));
            base_eq_cells += cells;
            if (sink < -1e9) std::printf("?");
            if (map_steps < 2 && J.index % 50 == 0) {  // plain Eq. 3.11: the whole w_t x w_r map every step
              t = Clock::now();
              for (int k = 0; k < lp.pairing.w_r; ++k) {
                const auto& Jk = rep[J.index - k];
                const std::vector<Aroi> ak = select_arois(Jk.image, lp.aroi);
                for (size_t i = 0; i < r.pairing.similarity.size(); ++i)
                  sink += baseline_similarity(mem->image(r.pairing.window_first + i), Jk.image, ak, lp.similarity.beta);
              }
              base_map += ms_since(t);
              ++map_steps;
            }
          }
        }
      });
      const double med = median(ours_steps);
      std::printf("(a) pairing+shift per repeat J, %d thread(s), NCC kernel %d: %.2f ms mean, %.2f ms median (over "
                  "%zu J's; %.1f S(i,j) computed and %.1f aROIs per J)\n", threads,
                  static_cast<int>(resolve_kernel(lp.similarity.kernel)), ours / steps, med, steps,
                  double(evals) / steps, double(arois) / steps);
      if (threads == 1) {
        median_1 = med;
        std::printf("(a) baseline matchTemplate, 1 thread: new column (w_t x aROIs) + shift: %.2f ms mean, %.2f ms "
                    "median per J -> ours is %.1fx (mean) / %.1fx (median) faster\n", base_col / base_steps,
                    median(base_steps_ms), (base_col / base_steps) / (ours / steps), median(base_steps_ms) / med);
        std::printf("(a) baseline matchTemplate, 1 thread, equal work (%.1f S(i,j) per J: new column + entering teach "
                    "rows x older columns) + shift: %.2f ms mean, %.2f ms median per J -> ours is %.1fx (mean) / %.1fx "
                    "(median) faster\n", double(base_eq_cells) / base_steps, base_eq / base_steps, median(base_eq_ms),
                    (base_eq / base_steps) / (ours / steps), median(base_eq_ms) / med);
        std::printf("(a) baseline matchTemplate, 1 thread: whole w_t x w_r map every J (plain Eq. 3.11): %.0f ms per J "
                    "-> ours is %.0fx faster\n", base_map / map_steps, (base_map / map_steps) / (ours / steps));
      } else {
        std::printf("(a) %d threads vs 1: %.2fx (medians)\n", threads, median_1 / med);
      }
    }
  }
  if (remove_cache) std::filesystem::remove_all(cache_dir);
  return 0;
}
