// Exploration tool for the corridor data set: builds J's with the given parameters, dumps the full similarity
// matrix S(i, j) (teach vertical, repeat horizontal, darker = more similar, per-column normalised, ground truth
// marked) and a montage of frames/J's as PNG, and prints the sequence and single-image accuracies.
// Usage: dich_corridor_explore [key=value ...] (keys below; out=<prefix> for the PNGs)
#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dich/evaluation.hpp"
#include "key_value_args.hpp"
#include "dich/presets.hpp"
#include "dich/similarity.hpp"

using namespace dich;

int main(int argc, char** argv) {
  const dich::bench::KeyValueArgs args(argc, argv);
  auto num = [&](const char* k, double d) { return args.num(k, d); };
  const std::string dir = args.str("dir", "/work/shared/data/corridor");
  const std::string out = args.str("out", "/tmp/dich_corr");
  const bool preset = num("preset", 1) != 0;
  DifferenceParams dp = preset ? corridor_difference_params() : DifferenceParams{};
  LocalizerParams lp = preset ? corridor_localizer_params() : LocalizerParams{};
  if (!preset) dp.tau = 1;
  dp.delta = num("delta", dp.delta);
  dp.tau = static_cast<int>(num("tau", dp.tau));
  dp.width = static_cast<int>(num("w", dp.width));
  dp.height = static_cast<int>(num("h", dp.height));
  dp.blur_sigma = num("blur", dp.blur_sigma);
  dp.log_offset = num("logoff", dp.log_offset);
  dp.area_levels = static_cast<int>(num("levels", dp.area_levels));
  dp.threshold_at = num("jres", dp.threshold_at == ThresholdAt::j_resolution) ? ThresholdAt::j_resolution
                                                                              : ThresholdAt::camera_area_sum;
  dp.mode = num("signed", dp.mode == LogRatioMode::signed_ratio) ? LogRatioMode::signed_ratio : LogRatioMode::absolute;
  lp.aroi.alpha = static_cast<int>(num("alpha", lp.aroi.alpha));
  lp.aroi.max_count = static_cast<int>(num("arois", lp.aroi.max_count));
  lp.aroi.cutoff = num("cutoff", lp.aroi.cutoff);
  lp.similarity.beta = static_cast<int>(num("beta", lp.similarity.beta));
  lp.similarity.border = num("clip", lp.similarity.border == BorderMode::clip) ? BorderMode::clip : BorderMode::zero_pad;
  lp.pairing.w_r = static_cast<int>(num("wr", lp.pairing.w_r));
  lp.pairing.w_t = static_cast<int>(num("wt", lp.pairing.w_t));
  lp.pairing.lambda = num("lambda", lp.pairing.lambda);
  lp.pairing.inlier_distance = num("inlier", lp.pairing.inlier_distance);
  lp.pairing.ransac_iterations = static_cast<int>(num("iters", lp.pairing.ransac_iterations));
  lp.pairing.slope_min = num("smin", lp.pairing.slope_min);
  lp.pairing.slope_max = num("smax", lp.pairing.slope_max);
  lp.pairing.candidates_per_column = static_cast<int>(num("cand", lp.pairing.candidates_per_column));
  lp.pairing.min_inlier_fraction = num("minfrac", lp.pairing.min_inlier_fraction);
  lp.pairing.global.min_confidence = num("minconf", lp.pairing.global.min_confidence);
  lp.pairing.global.min_columns = static_cast<int>(num("gmin", lp.pairing.global.min_columns));
  lp.pairing.global.margin = static_cast<int>(num("gmargin", lp.pairing.global.margin));
  lp.pairing.global.coarse_shift = static_cast<int>(num("gshift", lp.pairing.global.coarse_shift));
  lp.pairing.min_columns = static_cast<int>(num("minc", lp.pairing.min_columns));
  lp.pairing.normalise_rows = num("rown", lp.pairing.normalise_rows) != 0;
  lp.pairing.global.exhaustive_below = static_cast<int>(num("exh", lp.pairing.global.exhaustive_below));
  lp.pairing.global.start_check = static_cast<int>(num("startcheck", lp.pairing.global.start_check));
  if (args.has("slopes")) {
    lp.pairing.global.slopes.clear();
    std::string s = args.str("slopes", "");
    size_t p = 0;
    while (p < s.size()) {
      size_t q = s.find(',', p);
      if (q == std::string::npos) q = s.size();
      lp.pairing.global.slopes.push_back(std::stod(s.substr(p, q - p)));
      p = q + 1;
    }
  }
  std::printf("%s\n", dp.describe().c_str());

  const ImageFolderSequence ref(dir + "/ref"), query(dir + "/query");
  const auto truth = load_ground_truth_csv(dir + "/ground_truth.csv");
  auto mem = TeachMemory::open(ref, dp);
  DifferenceImageBuilder b(dp);
  std::vector<DifferenceImage> rep;
  for (size_t f = 0; f < query.size(); ++f)
    if (auto J = b.push(query.frame(f), query.frame_number(f), query.stamp(f))) rep.push_back(*J);
  const size_t n = mem->size(), m = rep.size();
  double nz = 0;
  for (const auto& J : rep) nz += cv::countNonZero(J.image) / double(J.image.total());
  std::printf("teach J's %zu, repeat J's %zu, repeat non-zero fraction %.3f\n", n, m, nz / m);

  if (num("S", 1) != 0) {
  std::vector<TeachFeatures> tf;
  for (size_t i = 0; i < n; ++i) tf.emplace_back(mem->image(i), lp.aroi.side(), lp.similarity.beta);
  cv::Mat S(static_cast<int>(n), static_cast<int>(m), CV_32F);
  size_t arois = 0, correct1 = 0;
  for (size_t j = 0; j < m; ++j) {
    const RepeatFeatures rf = make_repeat_features(rep[j].image, lp.aroi);
    arois += rf.templates.size();
    for (size_t i = 0; i < n; ++i) S.at<float>(int(i), int(j)) = float(similarity(tf[i], rf, lp.similarity.border));
    cv::Point mx;
    cv::minMaxLoc(S.col(int(j)), nullptr, nullptr, nullptr, &mx);
    const auto q = rep[j].last_frame;
    const auto t = mem->info(size_t(mx.y));
    for (const auto& g : truth)
      if (g.query_frame == q) correct1 += t.last_frame >= g.first_ref_frame && t.first_frame <= g.last_ref_frame;
  }
  // Diagnostic only (uses the whole matrix, not causal): rows z-scored over all repeat images, then argmax.
  {
    cv::Mat R = S.clone();
    for (int i = 0; i < R.rows; ++i) {
      cv::Scalar mean, sd;
      cv::meanStdDev(R.row(i), mean, sd);
      R.row(i) = (R.row(i) - mean[0]) / std::max(sd[0], 1e-9);
    }
    size_t c2 = 0;
    for (size_t j = 0; j < m; ++j) {
      cv::Point mx;
      cv::minMaxLoc(R.col(int(j)), nullptr, nullptr, nullptr, &mx);
      const auto q = rep[j].last_frame;
      const auto t = mem->info(size_t(mx.y));
      for (const auto& g : truth)
        if (g.query_frame == q) c2 += t.last_frame >= g.first_ref_frame && t.first_frame <= g.last_ref_frame;
    }
    std::printf("row-normalised single-image argmax: %zu/%zu\n", c2, m);
    // Sequence upper bound (SeqSLAM-like, causal): column z-scores summed along lines of slope 1 over the last
    // w columns ending at (i, j); argmax i.
    for (int w : {5, 10, 20}) {
      for (int rown = 0; rown < 2; ++rown) {
        cv::Mat Z = (rown ? R : S).clone();
        for (int j = 0; j < Z.cols; ++j) {
          cv::Scalar mean, sd;
          cv::meanStdDev(Z.col(j), mean, sd);
          Z.col(j) = (Z.col(j) - mean[0]) / std::max(sd[0], 1e-9);
        }
        size_t c3 = 0;
        for (size_t j = 0; j < m; ++j) {
          int best = 0;
          double bs = -1e300;
          for (int i = 0; i < int(n); ++i) {
            double sc = 0;
            int cnt = 0;
            for (int k = 0; k < w && k <= int(j) && k <= i; ++k, ++cnt) sc += Z.at<float>(i - k, int(j) - k);
            if (cnt) sc /= cnt;
            if (sc > bs) bs = sc, best = i;
          }
          const auto q = rep[j].last_frame;
          const auto t = mem->info(size_t(best));
          for (const auto& g : truth)
            if (g.query_frame == q) c3 += t.last_frame >= g.first_ref_frame && t.first_frame <= g.last_ref_frame;
        }
        std::printf("  diag-sum w=%d %s: %zu/%zu\n", w, rown ? "rownorm" : "raw", c3, m);
      }
    }
    if (num("rowpng", 0) != 0) S = R;
    if (args.has("dump")) {  // S as CSV (teach rows x repeat columns), for analysis elsewhere
      FILE* f = std::fopen(args.str("dump", "").c_str(), "w");
      for (int i = 0; i < S.rows; ++i)
        for (int j = 0; j < S.cols; ++j) std::fprintf(f, "%.6g%c", S.at<float>(i, j), j + 1 == S.cols ? '\n' : ',');
      std::fclose(f);
    }
  }
  std::printf("mean aROIs %.1f; single-image argmax (J frame span intersects GT range, per J): %zu/%zu\n",
              double(arois) / m, correct1, m);
  // PNG: per-column z-score, darker = more similar.
  cv::Mat img(static_cast<int>(n), static_cast<int>(m), CV_8UC3);
  for (int j = 0; j < int(m); ++j) {
    cv::Scalar mean, sd;
    cv::meanStdDev(S.col(j), mean, sd);
    for (int i = 0; i < int(n); ++i) {
      const double z = sd[0] > 0 ? (S.at<float>(i, j) - mean[0]) / sd[0] : 0;
      const int g = std::clamp(int(128 - 40 * z), 0, 255);
      img.at<cv::Vec3b>(i, j) = cv::Vec3b(g, g, g);
    }
    const auto q = rep[size_t(j)].last_frame;
    for (const auto& gt : truth)
      if (gt.query_frame == q)
        for (int i = 0; i < int(n); ++i) {
          const auto t = mem->info(size_t(i));
          if (t.last_frame == gt.first_ref_frame || t.first_frame == gt.last_ref_frame)
            img.at<cv::Vec3b>(i, j) = cv::Vec3b(0, 0, 255);
        }
  }
  cv::resize(img, img, cv::Size(), 4, 4, cv::INTER_NEAREST);
  cv::imwrite(out + "_S.png", img);
  // Montage: frames and J's at a few places.
  {
    std::vector<cv::Mat> rows;
    for (int k : {5, 30, 60, 90}) {
      std::vector<cv::Mat> cells;
      auto up = [&](const cv::Mat& x, bool scale) {
        cv::Mat g = x.channels() == 3 ? x : x.clone();
        if (x.channels() == 1) {
          if (scale) {
            double mx;
            cv::minMaxLoc(x, nullptr, &mx);
            g.convertTo(g, CV_8U, mx > 0 ? 255.0 / mx : 1);
          }
          cv::cvtColor(g, g, cv::COLOR_GRAY2BGR);
        }
        cv::resize(g, g, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
        cells.push_back(g);
      };
      up(ref.frame(size_t(k)), false);
      up(mem->image(size_t(k - 1)), true);
      up(query.frame(size_t(k)), false);
      up(rep[size_t(k - 1)].image, true);
      cv::Mat r;
      cv::hconcat(cells, r);
      rows.push_back(r);
    }
    cv::Mat mtg;
    cv::vconcat(rows, mtg);
    cv::imwrite(out + "_J.png", mtg);
  }
  }
  if (num("trace", 0) != 0) {  // trace=1: global search, trace=2: start of route
    LocalizerParams g = lp;
    g.pairing.initial = num("trace", 0) == 2 ? InitialMode::start_of_route : InitialMode::global_search;
    Localizer loc(mem, g);
    for (const auto& J : rep) {
      const auto r = loc.push(J);
      const auto& gs = loc.pairing().last_global_search();
      std::printf("j%llu %s conf %.2f m %.2f b %.1f teach %lld fit %.2f/%.1f inl %d/%d%s\n", (unsigned long long)J.index,
                  to_string(r.pairing.status), r.pairing.confidence, r.pairing.m, r.pairing.b,
                  (long long)r.pairing.teach_index, r.pairing.m_fit, r.pairing.b_fit, r.pairing.inlier_columns,
                  r.pairing.columns, r.pairing.global_search_ran && gs.best >= 0 ? " (global)" : "");
    }
  }
  if (num("kidnap", 0) != 0) {
    // Kidnapped starts: the global search from every 3rd repeat image for `len` images. Per step: the fraction of
    // starts whose estimate (guess or confirmed) is right, confirmed, and confirmed but wrong.
    const int len = static_cast<int>(num("len", 20));
    LocalizerParams g = lp;
    g.pairing.initial = InitialMode::global_search;
    std::vector<int> right(len, 0), conf(len, 0), conf_wrong(len, 0);
    int starts = 0;
    for (size_t q0 = 0; q0 + len <= m; q0 += 3, ++starts) {
      Localizer loc(mem, g);
      for (int t = 0; t < len; ++t) {
        const auto r = loc.push(rep[q0 + t]);
        bool ok = false;
        if (r.pairing.localized) {
          const auto ti = mem->info(static_cast<size_t>(r.pairing.teach_index));
          for (const auto& gt : truth)
            if (gt.query_frame == rep[q0 + t].last_frame) ok = ti.last_frame >= gt.first_ref_frame && ti.first_frame <= gt.last_ref_frame;
        }
        const bool c = r.pairing.localized && !r.pairing.guess;
        right[t] += ok;
        conf[t] += c;
        conf_wrong[t] += c && !ok;
      }
    }
    std::printf("kidnapped starts: %d (every 3rd image, %d images each)\n step: right / confirmed / confirmed-wrong\n", starts, len);
    for (int t = 0; t < len; ++t)
      std::printf(" %2d: %.2f / %.2f / %.2f\n", t + 1, double(right[t]) / starts, double(conf[t]) / starts, double(conf_wrong[t]) / starts);
  }
  if (num("seq", 1) != 0) {
    TeachMemoryOptions mo;
    LocalizerParams g = lp, s = lp;
    g.pairing.initial = InitialMode::global_search;
    s.pairing.initial = InitialMode::start_of_route;
    const auto eg = evaluate_pairing(ref, query, truth, dp, g, mo);
    const auto es = evaluate_pairing(ref, query, truth, dp, s, mo);
    std::printf("sequence: global search %zu/%zu = %.3f (estimated %zu), start of route %zu/%zu = %.3f\n",
                eg.correct, eg.frames, eg.fraction, eg.estimated, es.correct, es.frames, es.fraction);
    if (num("v", 0) != 0)
      for (size_t k = 0; k < eg.per_frame.size(); ++k)
        std::printf("q%zu g=%lld%s s=%lld%s\n", k, (long long)eg.per_frame[k].ref_frame, eg.per_frame[k].correct ? "" : "x",
                    (long long)es.per_frame[k].ref_frame, es.per_frame[k].correct ? "" : "x");
  }
  return 0;
}
