// Named parameter sets. The struct defaults (params.hpp) are thesis Table 5.1 for a 640x480 camera; these
// presets are for other data, each value documented with why it differs. Header-only on purpose.
#pragma once

#include "dich/params.hpp"

namespace dich {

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
  return p;
}

}  // namespace dich
