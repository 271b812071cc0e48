#include "dich/params.hpp"

#include <cmath>
#include <sstream>

namespace dich {
namespace {

template <typename T>
[[noreturn]] void fail(const char* field, const char* rule, T value) {
  std::ostringstream os;
  os << field << " must be " << rule << " (got " << value << ")";
  throw ParameterError(os.str());
}

}  // namespace

void DifferenceParams::validate() const {
  if (!(delta > 0.0) || !std::isfinite(delta)) fail("DifferenceParams.delta", "a finite number > 0", delta);
  if (tau < 1 || tau > 255) fail("DifferenceParams.tau", "in 1..255", tau);
  if (width < 8 || width > 4096) fail("DifferenceParams.width", "in 8..4096", width);
  if (height < 8 || height > 4096) fail("DifferenceParams.height", "in 8..4096", height);
  if (!(log_offset >= 0.0) || !std::isfinite(log_offset))
    fail("DifferenceParams.log_offset", "a finite number >= 0", log_offset);
  if (mode != LogRatioMode::absolute && mode != LogRatioMode::signed_ratio)
    fail("DifferenceParams.mode", "absolute or signed_ratio", static_cast<int>(mode));
  if (threshold_at != ThresholdAt::camera_area_sum && threshold_at != ThresholdAt::j_resolution)
    fail("DifferenceParams.threshold_at", "camera_area_sum or j_resolution", static_cast<int>(threshold_at));
  if (area_levels < 0 || area_levels * tau > 255)
    fail("DifferenceParams.area_levels", "0 (auto) or in 1..255/tau so that tau*area_levels fits 8 bits",
         area_levels);
  if (!(blur_sigma >= 0.0 && blur_sigma <= 20.0)) fail("DifferenceParams.blur_sigma", "in [0, 20]", blur_sigma);
  if (!(contrast_sd >= 0.0 && contrast_sd <= 128.0)) fail("DifferenceParams.contrast_sd", "in [0, 128] (0 = off)", contrast_sd);
}

std::string DifferenceParams::describe() const {
  std::ostringstream os;
  os.precision(17);
  os << "delta=" << delta << ";tau=" << tau << ";width=" << width << ";height=" << height
     << ";mode=" << (mode == LogRatioMode::absolute ? "absolute" : "signed_ratio") << ";log_offset=" << log_offset
     << ";threshold_at=" << (threshold_at == ThresholdAt::camera_area_sum ? "camera_area_sum" : "j_resolution")
     << ";area_levels=" << area_levels;
  if (blur_sigma > 0.0) os << ";blur_sigma=" << blur_sigma;  // absent when off: older cache keys stay valid
  if (contrast_sd > 0.0) os << ";contrast_sd=" << contrast_sd;
  return os.str();
}

void ContrastMatchParams::validate() const {
  if (!(ratio > 0.0 && ratio <= 1.0)) fail("ContrastMatchParams.ratio", "in (0, 1]", ratio);
  if (!(max_gain >= 1.0 && max_gain <= 64.0)) fail("ContrastMatchParams.max_gain", "in [1, 64]", max_gain);
  if (frames < 1 || frames > 10000) fail("ContrastMatchParams.frames", "in 1..10000", frames);
}

void AroiParams::validate() const {
  if (alpha < 1 || alpha > 63) fail("AroiParams.alpha", "in 1..63", alpha);
  if (max_count < 0) fail("AroiParams.max_count", ">= 0 (0 = no cap)", max_count);
  if (!(cutoff >= 0.0 && cutoff <= 1.0)) fail("AroiParams.cutoff", "in [0, 1]", cutoff);
}

void SimilarityParams::validate() const {
  if (beta < 0 || beta > 63) fail("SimilarityParams.beta", "in 0..63", beta);
  if (border != BorderMode::zero_pad && border != BorderMode::clip)
    fail("SimilarityParams.border", "zero_pad or clip", static_cast<int>(border));
  if (kernel != NccKernel::automatic && kernel != NccKernel::float_simd && kernel != NccKernel::avx2 &&
      kernel != NccKernel::vnni512 && kernel != NccKernel::avxvnni && kernel != NccKernel::neon_dotprod)
    fail("SimilarityParams.kernel", "automatic, float_simd, avx2, avxvnni, vnni512 or neon_dotprod", static_cast<int>(kernel));
  if (teach_cache_images < 0) fail("SimilarityParams.teach_cache_images", ">= 0 (0 = automatic)", teach_cache_images);
}

void GlobalSearchParams::validate() const {
  if (min_columns < 2) fail("PairingParams.global.min_columns", ">= 2", min_columns);
  if (slopes.empty()) throw ParameterError("PairingParams.global.slopes must not be empty");
  for (double s : slopes)
    if (!(s >= 0.0) || !std::isfinite(s)) fail("PairingParams.global.slopes[]", "finite and >= 0", s);
  if (coarse_shift < 0 || coarse_shift > 16) fail("PairingParams.global.coarse_shift", "in 0..16", coarse_shift);
  if (candidates < 1) fail("PairingParams.global.candidates", ">= 1", candidates);
  if (candidate_separation < 1) fail("PairingParams.global.candidate_separation", ">= 1", candidate_separation);
  if (margin < 0) fail("PairingParams.global.margin", ">= 0", margin);
  if (!(appearance_weight >= 0.0) || !std::isfinite(appearance_weight))
    fail("PairingParams.global.appearance_weight", "finite and >= 0 (0 = off)", appearance_weight);
  if (appearance_shift < 0 || appearance_shift > kAppearanceWidth / 4)
    fail("PairingParams.global.appearance_shift", "in 0..4", appearance_shift);
  if (confirm_searches < 0) fail("PairingParams.global.confirm_searches", ">= 0 (0 = off)", confirm_searches);
  if (start_check < 0) fail("PairingParams.global.start_check", ">= 0 (0 = off)", start_check);
  if (exhaustive_below < 0) fail("PairingParams.global.exhaustive_below", ">= 0 (0 = never)", exhaustive_below);
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0))
    fail("PairingParams.global.min_confidence", "in [0, 1]", min_confidence);
}

void PairingParams::validate() const {
  if (w_r < 2) fail("PairingParams.w_r", ">= 2", w_r);
  if (w_t < 3) fail("PairingParams.w_t", ">= 3", w_t);
  if (!(lambda >= 0.0 && lambda < 1.0)) fail("PairingParams.lambda", "in [0, 1)", lambda);
  if (ransac_iterations < 1) fail("PairingParams.ransac_iterations", ">= 1", ransac_iterations);
  if (!(inlier_distance > 0.0)) fail("PairingParams.inlier_distance", "> 0", inlier_distance);
  if (!std::isfinite(slope_min) || !std::isfinite(slope_max) || slope_min > slope_max)
    fail("PairingParams.slope_min", "finite and <= slope_max", slope_min);
  if (candidates_per_column < 1) fail("PairingParams.candidates_per_column", ">= 1", candidates_per_column);
  if (heading_w_c < 1) fail("PairingParams.heading_w_c", ">= 1 (J pixels)", heading_w_c);
  if (heading_images < 1) fail("PairingParams.heading_images", ">= 1", heading_images);
  if (!(odometry_rate_sd > 0.0)) fail("PairingParams.odometry_rate_sd", "> 0", odometry_rate_sd);
  if (min_columns < 2 || min_columns > w_r) fail("PairingParams.min_columns", "in 2..w_r", min_columns);
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0))
    fail("PairingParams.min_inlier_fraction", "in [0, 1]", min_inlier_fraction);
  if (initial != InitialMode::start_of_route && initial != InitialMode::global_search)
    fail("PairingParams.initial", "start_of_route or global_search", static_cast<int>(initial));
  if (!std::isfinite(initial_slope)) fail("PairingParams.initial_slope", "finite", initial_slope);
  if (!std::isfinite(initial_intercept)) fail("PairingParams.initial_intercept", "finite", initial_intercept);
  if (trend != TrendMode::kalman && trend != TrendMode::lambda_blend)
    fail("PairingParams.trend", "kalman or lambda_blend", static_cast<int>(trend));
  if (!(fit_half_life >= 0.0) || !std::isfinite(fit_half_life)) fail("PairingParams.fit_half_life", ">= 0", fit_half_life);
  if (!(position_noise > 0.0) || !std::isfinite(position_noise)) fail("PairingParams.position_noise", "> 0", position_noise);
  if (!(rate_noise > 0.0) || !std::isfinite(rate_noise)) fail("PairingParams.rate_noise", "> 0", rate_noise);
  if (!(gate > 0.0) || !std::isfinite(gate)) fail("PairingParams.gate", "> 0", gate);
  if (switch_after < 1) fail("PairingParams.switch_after", ">= 1", switch_after);
  if (!(standstill_fraction >= 0.0 && standstill_fraction < 1.0))
    fail("PairingParams.standstill_fraction", "in [0, 1)", standstill_fraction);
  if (relocalize_after < 0) fail("PairingParams.relocalize_after", ">= 0 (0 = never)", relocalize_after);
  if (!(weak_evidence >= 0.0 && weak_evidence < 1.0)) fail("PairingParams.weak_evidence", "in [0, 1) (0 = off)", weak_evidence);
  if (!(warm_up_min_z >= 0.0 && std::isfinite(warm_up_min_z))) fail("PairingParams.warm_up_min_z", ">= 0 (0 = off)", warm_up_min_z);
  global.validate();
}

void ShiftParams::validate() const {
  if (w_c < 1 || w_c > 1024) fail("ShiftParams.w_c", "in 1..1024", w_c);
  if (w_r < 1) fail("ShiftParams.w_r", ">= 1", w_r);
  if (epsilon < 0) fail("ShiftParams.epsilon", ">= 0", epsilon);
  if (start != ShiftStart::around_argmax && start != ShiftStart::full_range)
    fail("ShiftParams.start", "around_argmax or full_range", static_cast<int>(start));
  if (!(rate_max >= 0.0 && rate_max <= 64.0)) fail("ShiftParams.rate_max", "in [0, 64]", rate_max);
  if (!(half_life >= 0.0) || !std::isfinite(half_life)) fail("ShiftParams.half_life", ">= 0", half_life);
  if (!(peak_floor >= 0.0 && peak_floor < 1.0)) fail("ShiftParams.peak_floor", "in [0, 1)", peak_floor);
}

void LocalizerParams::validate() const {
  aroi.validate();
  similarity.validate();
  pairing.validate();
  shift.validate();
}

}  // namespace dich
