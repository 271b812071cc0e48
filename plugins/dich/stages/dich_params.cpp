#include "dich_params.hpp"

#include <sstream>

#include "dich/presets.hpp"

namespace dich::stages {

void declare_difference(dichflow::ParamDeclarations& d) {
  const dich::DifferenceParams def;
  d.param<double>("delta", def.delta, "Eq. 3.2 threshold on the log luminance ratio (0.1 = a change of about 10 %)").range(0.001, 10);
  d.param<std::int64_t>("tau", def.tau, "Eq. 3.3 camera-frame differences summed into one difference image J").range(1, 255);
  d.param<std::int64_t>("width", def.width, "width of J (the shift unit)").range(16, 4096).unit("px");
  d.param<std::int64_t>("height", def.height, "height of J").range(16, 4096).unit("px");
  d.param<std::string>("mode", "absolute", "Eq. 3.1: absolute log difference (2016 code) or signed log ratio (thesis as written)")
      .choices({"absolute", "signed"});
  d.param<double>("log_offset", def.log_offset, "c in log(c + I), keeps black pixels finite (1 = log(1+I))").range(0, 255);
  d.param<std::string>("threshold_at", "camera", "threshold at camera resolution then area-sum down [camera], or difference at J size [j]")
      .choices({"camera", "j"});
  d.param<std::int64_t>("area_levels", def.area_levels, "camera threshold only: J gain per fully changed cell and map; 0 = automatic").range(0, 255);
  d.param<double>("blur_sigma", def.blur_sigma, "Gaussian pre-blur of the luminance before differencing (0 = none, thesis)").range(0, 20).unit("camera px");
  d.param<double>("contrast_sd", def.contrast_sd, "map each frame's luminance to this standard deviation about its mean before differencing, "
                  "so J does not depend on the scene's contrast (0 = off, thesis)").range(0, 128).unit("grey levels");
}

std::vector<std::string> difference_param_names() {
  dichflow::ResourceSpec probe("probe", "");
  declare_difference(probe);
  std::vector<std::string> names;
  for (auto& p : probe.params()) names.push_back(p.name);
  return names;
}

dich::DifferenceParams read_difference(const dichflow::Config& c) {
  dich::DifferenceParams p;
  p.delta = c.get<double>("delta");
  p.tau = c.get<int>("tau");
  p.width = c.get<int>("width");
  p.height = c.get<int>("height");
  p.mode = c.get<std::string>("mode") == "signed" ? dich::LogRatioMode::signed_ratio : dich::LogRatioMode::absolute;
  p.log_offset = c.get<double>("log_offset");
  p.threshold_at = c.get<std::string>("threshold_at") == "j" ? dich::ThresholdAt::j_resolution : dich::ThresholdAt::camera_area_sum;
  p.area_levels = c.get<int>("area_levels");
  p.blur_sigma = c.get<double>("blur_sigma");
  p.contrast_sd = c.get<double>("contrast_sd");
  p.validate();
  return p;
}

void declare_contrast_match(dichflow::ParamDeclarations& d) {
  const dich::ContrastMatchParams def;
  d.param<bool>("contrast_match", def.enabled, "repeat only (with memory): while the repeat's frames are of clearly lower contrast than the teach's "
                "(median luminance sd / mean of the last contrast_match_frames below contrast_match_ratio x the teach's), stretch them about their "
                "mean by the teach's contrast / the repeat's (at most contrast_match_max_gain); otherwise they are left exactly as they are (thesis: off)");
  d.param<double>("contrast_match_ratio", def.ratio, "contrast match: act only below this fraction of the teach's contrast (luminance sd / mean)").range(0.01, 1);
  d.param<double>("contrast_match_max_gain", def.max_gain, "contrast match: largest stretch factor").range(1, 64);
  d.param<std::int64_t>("contrast_match_frames", def.frames, "contrast match: the repeat's contrast is the median over this many "
                        "most recent camera frames").range(1, 10000).unit("camera frames");
  d.param<std::string>("preset", "default", "default, or thesis: no contrast match (the frames differenced as they are)").choices({"default", "thesis"});
}

dich::ContrastMatchParams read_contrast_match(const dichflow::Config& c) {
  dich::ContrastMatchParams p;
  p.enabled = c.get<bool>("contrast_match");
  p.ratio = c.get<double>("contrast_match_ratio");
  p.max_gain = c.get<double>("contrast_match_max_gain");
  p.frames = c.get<int>("contrast_match_frames");
  if (c.get<std::string>("preset") == "thesis") dich::apply_thesis_behaviour(p);
  p.validate();
  return p;
}

void declare_aroi(dichflow::ParamDeclarations& d) {
  const dich::AroiParams def;
  d.param<std::int64_t>("alpha", def.alpha, "Eq. 3.4 interest point padding; aROI side l = 2*alpha + 1").range(1, 512).unit("px");
  d.param<std::int64_t>("max_count", def.max_count, "keep at most this many aROIs per repeat J, most salient first (0 = all, thesis)").range(0, 100000);
  d.param<double>("cutoff", def.cutoff, "keep aROIs with saliency >= cutoff * maximum saliency (0 = all positive, thesis)").range(0, 1);
}

dich::AroiParams read_aroi(const dichflow::Config& c) {
  dich::AroiParams p;
  p.alpha = c.get<int>("alpha");
  p.max_count = c.get<int>("max_count");
  p.cutoff = c.get<double>("cutoff");
  p.validate();
  return p;
}

void declare_pairing(dichflow::ParamDeclarations& d) {
  const dich::SimilarityParams s;
  const dich::PairingParams p;
  d.param<std::int64_t>("beta", s.beta, "Eq. 3.6 neighbourhood padding: offsets -beta..beta are searched").range(0, 512).unit("px");
  d.param<std::string>("border", "zero_pad", "scoring of neighbourhoods crossing the teach border: outside reads 0 [zero_pad], or offsets clipped [clip]")
      .choices({"zero_pad", "clip"});
  d.param<std::int64_t>("teach_cache", s.teach_cache_images, "teach images kept prepared for the similarity (~1 MB each; 0 = automatic, w_t + 32); at least w_t + 4 avoids recomputation").min(0);
  d.param<std::int64_t>("w_r", p.w_r, "Eq. 3.9 repeat images in the similarity map").range(2, 10000);
  d.param<std::int64_t>("w_t", p.w_t, "Eq. 3.10 teach images in the similarity map (window centred on the prediction)").range(2, 100000);
  d.param<double>("lambda", p.lambda, "Eq. 3.12-3.13 trend update rate").range(0, 1);
  d.param<std::int64_t>("ransac_iterations", p.ransac_iterations, "RANSAC hypotheses per fit").range(1, 1000000);
  d.param<double>("inlier_distance", p.inlier_distance, "RANSAC inlier distance").range(0.01, 1000).unit("teach images");
  d.param<std::int64_t>("seed", static_cast<std::int64_t>(p.seed), "RANSAC seed (fits are reproducible for a given seed)").min(0);
  d.param<double>("slope_min", p.slope_min, "smallest accepted trend slope (teach images per repeat image)").range(0, 100);
  d.param<double>("slope_max", p.slope_max, "largest accepted trend slope").range(0, 100);
  d.param<std::int64_t>("candidates_per_column", p.candidates_per_column, "trend candidate points per similarity column").range(1, 1000);
  d.param<std::int64_t>("min_columns", p.min_columns, "repeat images before the first fit").range(2, 10000);
  d.param<bool>("normalise_rows", p.normalise_rows, "normalise each teach row of the similarity map (teach images with large changed areas otherwise score high against everything)");
  d.param<double>("min_inlier_fraction", p.min_inlier_fraction, "fraction of columns with an inlier for a consensus; below: lost").range(0, 1);
  d.param<std::string>("initial", "start_of_route", "first trend: start at m0, b0 [start_of_route], or search the whole record [global_search, kidnapped robot]")
      .choices({"start_of_route", "global_search"});
  d.param<double>("initial_slope", p.initial_slope, "start_of_route: m0").range(0, 100);
  d.param<double>("initial_intercept", p.initial_intercept, "start_of_route: b0 (teach index paired with repeat index 0)").unit("teach images");
  d.param<std::int64_t>("global_min_columns", p.global.min_columns, "global search: repeat images needed before it is tried").range(1, 10000);
  d.param<bool>("global_report_guess", p.global.report_guess, "global search: until a place is confirmed, report its best candidate as a guess "
                "(status searching; never steered by; thesis: nothing)");
  d.param<double>("global_min_confidence", p.global.min_confidence, "global search: accept only at or above this confidence, else report 'searching'").range(0, 1);
  d.param<std::int64_t>("global_exhaustive_below", p.global.exhaustive_below, "global search: records shorter than this are searched with the full similarity instead of coarse descriptors (0 = never)").min(0);
  d.param<double>("global_appearance_weight", p.global.appearance_weight, "global search: weight of the camera frames' appearance "
                  "(16x12 thumbnails) beside the difference images in the line scores (0 = difference images alone, thesis)").range(0, 100);
  d.param<std::int64_t>("global_confirm_searches", p.global.confirm_searches, "exhaustive global search: also confirm a place when this many "
                        "searches in a row found it (0 = off)").range(0, 1000);
  d.param<std::int64_t>("global_start_check", p.global.start_check, "start of route: on the first this many moving images also search the whole "
                        "record, the start a candidate of its own, and follow the search where the start scores no better than the background and "
                        "a place elsewhere above it (0 = trust the start, thesis)")
      .range(0, 1000).unit("repeat images");
  d.param<std::int64_t>("global_candidates", p.global.candidates, "global search: coarse candidates verified with the full similarity").range(1, 1000);
  d.param<std::string>("global_slopes", "0.5,0.75,1,1.25,1.5,2,2.5,3", "global search: slopes tried by the coarse line search (comma-separated)");
  d.param<std::string>("preset", "default", "default, or thesis: the lambda blend, equal-weight fits, first fit after 5 images, no standstill, no re-search, "
                       "global search after 10 images and slopes from 0 (thesis behaviour; the other parameters as given)")
      .choices({"default", "thesis"});
  d.param<std::string>("trend", "kalman", "how the trend follows the fits: Kalman filter over position and rate with a gate [kalman], "
                       "or Eq. 3.12-3.13's fixed lambda blend [lambda]").choices({"kalman", "lambda"});
  d.param<double>("fit_half_life", p.fit_half_life, "age weighting of the trend fit: a column this many images old counts half (0 = equal, thesis)")
      .range(0, 10000).unit("repeat images");
  d.param<double>("rate_noise", p.rate_noise, "kalman: how much the speed along the route may change per image").range(1e-6, 10).unit("teach images per repeat image");
  d.param<double>("gate", p.gate, "kalman: squared distance, in standard deviations, of a fit's position from the prediction above which it is rejected (6.63 = 99 %)").range(0.01, 1e6);
  d.param<double>("odometry_rate_sd", p.odometry_rate_sd, "kalman: relative standard deviation of the rate evidence from the odometry input").range(1e-6, 10);
  d.param<std::int64_t>("switch_after", p.switch_after, "kalman: rejected fits in a row, agreeing with each other, that replace the trend").range(1, 1000);
  d.param<double>("standstill_fraction", p.standstill_fraction, "a J with less change (sum of J) than this fraction of the recent median is the robot "
                  "standing: the pairing is held (0 = off, thesis)").range(0, 0.99);
  d.param<std::int64_t>("relocalize_after", p.relocalize_after, "images in a row without a supported trend before the whole record is searched again "
                        "(0 = never, thesis)").range(0, 100000);
  d.param<double>("weak_evidence", p.weak_evidence, "a J showing under this fraction of its paired teach J's changed pixels is reported "
                  "uncertain at best, its confidence scaled down (a hazy, dim or covered view); the estimate is made as before; 0 = off").range(0, 0.99);
  d.param<bool>("follow_heading", p.follow_heading, "centre the aROI neighbourhoods on the repeat's recent shift once it exceeds beta/2 and the aROIs score higher there, "
                "so a yawed robot still pairs (off = Eq. 3.6 as written, thesis)");
  d.param<std::int64_t>("heading_w_c", p.heading_w_c, "follow_heading: Eq. 3.15 column width of the heading measurement (dich.shift reuses "
                        "it when its w_c is the same)").range(1, 100000).unit("px");
  d.param<std::int64_t>("heading_images", p.heading_images, "follow_heading: newest pairs whose shift likelihoods are summed").range(1, 1000);
  d.param<double>("warm_up_min_z", p.warm_up_min_z, "kalman, start of route: before min_columns, the newest image's strongest similarity peak "
                  "near the prediction (at least this column z-score) updates the position (0 = off)").range(0, 100);
}

void read_pairing(const dichflow::Config& c, dich::SimilarityParams& s, dich::PairingParams& p) {
  s.beta = c.get<int>("beta");
  s.border = c.get<std::string>("border") == "clip" ? dich::BorderMode::clip : dich::BorderMode::zero_pad;
  s.teach_cache_images = c.get<int>("teach_cache");
  p.w_r = c.get<int>("w_r");
  p.w_t = c.get<int>("w_t");
  p.lambda = c.get<double>("lambda");
  p.ransac_iterations = c.get<int>("ransac_iterations");
  p.inlier_distance = c.get<double>("inlier_distance");
  p.seed = static_cast<std::uint64_t>(c.get<std::int64_t>("seed"));
  p.slope_min = c.get<double>("slope_min");
  p.slope_max = c.get<double>("slope_max");
  p.candidates_per_column = c.get<int>("candidates_per_column");
  p.min_columns = c.get<int>("min_columns");
  p.min_inlier_fraction = c.get<double>("min_inlier_fraction");
  p.normalise_rows = c.get<bool>("normalise_rows");
  p.global.exhaustive_below = c.get<int>("global_exhaustive_below");
  p.initial = c.get<std::string>("initial") == "global_search" ? dich::InitialMode::global_search : dich::InitialMode::start_of_route;
  p.initial_slope = c.get<double>("initial_slope");
  p.initial_intercept = c.get<double>("initial_intercept");
  p.global.min_columns = c.get<int>("global_min_columns");
  p.global.min_confidence = c.get<double>("global_min_confidence");
  p.global.report_guess = c.get<bool>("global_report_guess");
  p.global.candidates = c.get<int>("global_candidates");
  p.global.appearance_weight = c.get<double>("global_appearance_weight");
  p.global.confirm_searches = c.get<int>("global_confirm_searches");
  p.global.start_check = c.get<int>("global_start_check");
  p.global.slopes.clear();
  std::stringstream ss(c.get<std::string>("global_slopes"));
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      p.global.slopes.push_back(std::stod(item));
    } catch (const std::exception&) {
      throw dich::ParameterError("global_slopes: '" + item + "' is not a number (write e.g. 0.5,1,2)");
    }
  }
  p.trend = c.get<std::string>("trend") == "lambda" ? dich::TrendMode::lambda_blend : dich::TrendMode::kalman;
  p.fit_half_life = c.get<double>("fit_half_life");
  p.rate_noise = c.get<double>("rate_noise");
  p.gate = c.get<double>("gate");
  p.switch_after = c.get<int>("switch_after");
  p.odometry_rate_sd = c.get<double>("odometry_rate_sd");
  p.standstill_fraction = c.get<double>("standstill_fraction");
  p.relocalize_after = c.get<int>("relocalize_after");
  p.weak_evidence = c.get<double>("weak_evidence");
  p.warm_up_min_z = c.get<double>("warm_up_min_z");
  p.follow_heading = c.get<bool>("follow_heading");
  p.heading_w_c = c.get<int>("heading_w_c");
  p.heading_images = c.get<int>("heading_images");
  if (c.get<std::string>("preset") == "thesis") {
    dich::LocalizerParams l;
    l.pairing = p;
    dich::apply_thesis_behaviour(l);
    p = l.pairing;
  }
  s.validate();
  p.validate();
}

void declare_shift(dichflow::ParamDeclarations& d) {
  const dich::ShiftParams s;
  d.param<std::int64_t>("w_c", s.w_c, "Eq. 3.15 teach column width").range(1, 4096).unit("px");
  d.param<std::int64_t>("w_r", s.w_r, "Eq. 3.16 pair likelihood vectors summed").range(1, 10000);
  d.param<std::int64_t>("epsilon", s.epsilon, "Eq. 3.17 half width of the weighted-mean window around the previous shift").range(1, 4096).unit("px");
  d.param<std::string>("start", "around_argmax", "first estimate's window: around the maximum [around_argmax], or the whole vector [full_range, thesis]")
      .choices({"around_argmax", "full_range"});
  d.param<double>("rate_max", s.rate_max, "heading tracking: the summed pair vectors are aligned for drift rates up to this (0 = Eq. 3.16 as written)")
      .range(0, 64).unit("px per image");
  d.param<double>("half_life", s.half_life, "age weighting of the summed pair vectors: this many images old counts half (0 = equal, thesis)")
      .range(0, 10000).unit("images");
  d.param<double>("peak_floor", s.peak_floor, "Eq. 3.17 weights are the likelihood minus this fraction of the window's peak (0 = max(s, 0), thesis)")
      .range(0, 0.99);
  d.param<std::string>("preset", "default", "default, or thesis: Eq. 3.16-3.17 as written (rate_max 0, half_life 0, peak_floor 0)").choices({"default", "thesis"});
}

dich::ShiftParams read_shift(const dichflow::Config& c) {
  dich::ShiftParams s;
  s.w_c = c.get<int>("w_c");
  s.w_r = c.get<int>("w_r");
  s.epsilon = c.get<int>("epsilon");
  s.start = c.get<std::string>("start") == "full_range" ? dich::ShiftStart::full_range : dich::ShiftStart::around_argmax;
  s.rate_max = c.get<double>("rate_max");
  s.half_life = c.get<double>("half_life");
  s.peak_floor = c.get<double>("peak_floor");
  if (c.get<std::string>("preset") == "thesis") {
    dich::LocalizerParams l;
    l.shift = s;
    dich::apply_thesis_behaviour(l);
    s = l.shift;
  }
  s.validate();
  return s;
}

}  // namespace dich::stages
