#include "dich/localizer.hpp"

#include "dich/teach_memory.hpp"

namespace dich {

namespace {
const LocalizerParams& validated(const LocalizerParams& p) {
  p.validate();
  return p;
}
}  // namespace

Localizer::Localizer(std::shared_ptr<const TeachMemory> teach, const LocalizerParams& params)
    : teach_(teach),
      params_(validated(params)),
      pairing_(std::move(teach), params.aroi, params.similarity, params.pairing),
      shift_(params.shift) {}

void Localizer::reset() {
  pairing_.reset();
  shift_.reset();
}

ShiftResult shift_for_pairing(ShiftEstimator& shift, const PairingResult& pairing, const TeachMemory& teach, const cv::Mat& repeat) {
  if (pairing.standing) return shift.hold();
  if (!pairing.shift_likelihood.empty() && pairing.shift_likelihood_w_c == shift.w_c()) return shift.push_likelihood(pairing.shift_likelihood);
  return shift.push(teach.image(static_cast<size_t>(pairing.teach_index)), repeat);
}

LocalizationResult Localizer::push(const DifferenceImage& repeat) {
  LocalizationResult r;
  r.repeat_first_frame = repeat.first_frame;
  r.repeat_last_frame = repeat.last_frame;
  r.repeat_first_stamp = repeat.first_stamp;
  r.repeat_last_stamp = repeat.last_stamp;
  r.pairing = pairing_.push(repeat);
  if (r.pairing.localized && !r.pairing.guess) {  // a guess has a place but no heading to follow
    // A standing robot's J carries no heading evidence: the shift is held like the pairing.
    r.shift = shift_for_pairing(shift_, r.pairing, *teach_, repeat.image);
    r.has_shift = true;
  }
  return r;
}

}  // namespace dich
