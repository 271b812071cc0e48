// Localization along a taught route: where the robot is in the teach record and how far its view is shifted.
// Produced by visual localizers (the DICH plugin), consumed by steering stages.
#pragma once

#include <cstdint>
#include <limits>
#include <string_view>

#include "dichflow/message.hpp"

namespace dichflow::msgs {

struct LocalizationEstimate {
  std::int64_t teach_index = -1;  // paired teach image (in the localizer's own units: DICH counts difference images)
  std::int64_t teach_count = 0;   // images in the teach record (end of route = teach_count - 1)
  double shift_px = 0.0;          // + = repeat view content lies to the RIGHT of the teach view (robot yawed left)
  double confidence = 0.0;        // 0..1
  bool lost = false;              // no consensus / not localized: steering should stop
  double stamp = 0.0;             // seconds, of the newest camera frame used
  // The command the teach run recorded at the paired teach image (mean over its frames); NaN when the record
  // has none. Steering that replays the teach commands uses it.
  double teach_v = std::numeric_limits<double>::quiet_NaN();
  double teach_omega = std::numeric_limits<double>::quiet_NaN();
  bool has_teach_command() const { return teach_v == teach_v && teach_omega == teach_omega; }
};

}  // namespace dichflow::msgs

template <>
struct dichflow::MessageTraits<dichflow::msgs::LocalizationEstimate> {
  static constexpr std::string_view name = "dichflow.LocalizationEstimate";
  static void fields(FieldSink& f, const msgs::LocalizationEstimate& m) {
    f("teach_index", m.teach_index);
    f("teach_count", m.teach_count);
    f("shift_px", m.shift_px);
    f("confidence", m.confidence);
    f("lost", m.lost);
    f("stamp", m.stamp);
    f("teach_v", m.teach_v);
    f("teach_omega", m.teach_omega);
  }
};
