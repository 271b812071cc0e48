// Named parameter sets. The struct defaults (params.hpp) are thesis Table 5.1 for a 640x480 camera; these
// presets are for other data, each value documented with why it differs. Header-only on purpose.
#pragma once

#include "dich/params.hpp"

namespace dich {

/// Difference parameters for the corridor data set (/work/shared/data/corridor: 160x120 JPEG fisheye frames of
/// a slow camera, far apart). Tuned values, see plugins/dich/README.md "Corridor".
inline DifferenceParams corridor_difference_params() {
  DifferenceParams p;
  p.tau = 1;  // frames are far apart: one J per consecutive pair (tau = 5 would merge 5 ground-truth places)
  return p;
}

/// Localizer parameters for the corridor data set (pair with corridor_difference_params()).
inline LocalizerParams corridor_localizer_params() {
  LocalizerParams p;
  return p;
}

}  // namespace dich
