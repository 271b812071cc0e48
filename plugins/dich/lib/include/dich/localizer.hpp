// Repeat-side DICH localization in one object: pairing (section 3.2) then shift (section 3.3) for every repeat
// difference image. An engine stage adapter wraps exactly this: DifferenceImage in, LocalizationResult out.
#pragma once

#include <memory>

#include "dich/difference_image.hpp"
#include "dich/pairing.hpp"
#include "dich/params.hpp"
#include "dich/shift.hpp"

namespace dich {

class TeachMemory;

/// The shift step for one pairing: held while the robot stands (no new evidence), else Eq. 3.15-3.17 on the
/// paired teach J — with the pairing's own Eq. 3.15 vector when it measured one with the estimator's w_c
/// (PairingParams::follow_heading), so that it is computed once.
ShiftResult shift_for_pairing(ShiftEstimator& shift, const PairingResult& pairing, const TeachMemory& teach, const cv::Mat& repeat);

struct LocalizationResult {
  PairingResult pairing;
  bool has_shift = false;  ///< shift is computed whenever a pairing exists (also while lost)
  ShiftResult shift;
  std::uint64_t repeat_first_frame = 0, repeat_last_frame = 0;
  double repeat_first_stamp = 0.0, repeat_last_stamp = 0.0;
};

class Localizer {
 public:
  /// Throws ParameterError (invalid params) or InputError (empty teach memory).
  Localizer(std::shared_ptr<const TeachMemory> teach, const LocalizerParams& params);
  LocalizationResult push(const DifferenceImage& repeat);
  void reset();
  const PairingTracker& pairing() const { return pairing_; }
  const LocalizerParams& params() const { return params_; }

 private:
  std::shared_ptr<const TeachMemory> teach_;
  LocalizerParams params_;
  PairingTracker pairing_;
  ShiftEstimator shift_;
};

}  // namespace dich
