// Named parameter sets. The struct defaults (params.hpp) are thesis Table 5.1 for a 640x480 camera; these
// presets are for other data, each value documented with why it differs. Header-only on purpose.
#pragma once

#include "dich/params.hpp"

namespace dich {

/// Switches every mechanism added after the thesis off, on parameters that keep their Table 5.1 values: the
/// lambda blend of Eq. 3.12-3.13 with equal-weight fits from the 5th image, no standstill detection, no re-search when lost, a global
/// search after 10 images, slopes from 0 (where the default lower bound was in force), aROI neighbourhoods around their own column (Eq. 3.6), and Eq. 3.16-3.17 as written (equal weights, no heading alignment). Used by
/// thesis_localizer_params() and by the stages' `preset: thesis`, so the thesis' figures can be reproduced beside
/// the current defaults.
inline void apply_thesis_behaviour(LocalizerParams& p) {
  p.pairing.trend = TrendMode::lambda_blend;
  p.pairing.fit_half_life = 0.0;
  p.pairing.standstill_fraction = 0.0;
  p.pairing.relocalize_after = 0;
  p.pairing.weak_evidence = 0.0;
  p.pairing.warm_up_min_z = 0.0;
  // Slopes from 0 (the thesis), unless the data set's own range was given (the corridor's 0.75-1.33): only the
  // default's 0.25, which exists because standing images are held, goes back to 0.
  if (p.pairing.slope_min == PairingParams{}.slope_min) p.pairing.slope_min = 0.0;
  p.pairing.min_columns = 5;
  p.pairing.global.min_columns = 10;
  p.pairing.global.report_guess = false;
  p.pairing.global.appearance_weight = 0.0;
  p.pairing.global.confirm_searches = 0;
  p.pairing.global.start_check = 0;
  p.pairing.follow_heading = false;
  p.shift.rate_max = 0.0;
  p.shift.half_life = 0.0;
  p.shift.peak_floor = 0.0;
}

/// The thesis differences the repeat's frames as they are: no contrast match.
inline void apply_thesis_behaviour(ContrastMatchParams& p) { p.enabled = false; }

/// Table 5.1 with the thesis' behaviour (see apply_thesis_behaviour()).
inline LocalizerParams thesis_localizer_params() {
  LocalizerParams p;
  apply_thesis_behaviour(p);
  return p;
}

/// Difference parameters for the corridor data set (/work/shared/data/corridor: 160x120 JPEG fisheye frames of
/// a slow camera, far apart). Only tau differs from Table 5.1; see plugins/dich/README.md "Corridor" for what
/// was tried (smaller J, higher delta, pre-blur, log offset: all worse on this data).
inline DifferenceParams corridor_difference_params() {
  DifferenceParams p;
  p.tau = 1;  // frames are far apart: one J per consecutive pair (tau = 5 would merge 5 ground-truth places)
  return p;
}

/// Localizer parameters for the corridor data set (pair with corridor_difference_params()).
inline LocalizerParams corridor_localizer_params() {
  LocalizerParams p;
  // The two runs differ by a lateral offset seen through a fisheye: matches lie up to ~30 J pixels away.
  p.similarity.beta = 30;
  // Every positive aROI (thesis; ~48 per J here): the evidence is weak per aROI, so more of them count.
  p.aroi.max_count = 0;
  p.aroi.cutoff = 0.0;
  // Teach images with large changed areas score high against everything (horizontal stripes in the map).
  p.pairing.normalise_rows = true;
  // Both runs move at about the same speed (ground truth: query i <-> ref i-2 ... i+2).
  p.pairing.slope_min = 0.75;
  p.pairing.slope_max = 1.33;
  // 110 teach images: search the whole record with the full similarity instead of coarse descriptors.
  p.pairing.global.exhaustive_below = 200;
  p.pairing.global.min_confidence = 0.5;
  // Weak evidence per image (about 15 of 20 columns support the true line) from a slow camera (one J a second),
  // and two runs at the same speed: the first fit waits for 5 images, as in the 2016 code; the rate is held
  // nearly constant (rate noise 0.005 per image instead of 0.2) and a trend is replaced only after 5 rejected
  // fits in a row that agree (instead of 3). Chosen by the worst case over the neighbouring constants (beta
  // 28-32, w_r 18-22, w_t 45/55; scripts/corridor-robustness.sh), not at one point: with rate noise 0.05 and 3
  // fits a one-step change of beta or w_r could cost 20 images (start of route per J 0.83-1.00, per query
  // 0.86-0.99), now 0.98-1.00 and 0.991 everywhere.
  p.pairing.min_columns = 5;
  p.pairing.rate_noise = 0.005;
  p.pairing.switch_after = 5;
  return p;
}

}  // namespace dich
