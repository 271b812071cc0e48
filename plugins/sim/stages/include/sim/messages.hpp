// Message types of the `sim` plugin that other plugins may consume (include this header, link nothing:
// it only needs the dichflow SDK). Conventions as in plugins/sim/README.md: metres, radians, CCW positive.
#pragma once

#include <cstdint>
#include <string_view>

#include "dichflow/message.hpp"

namespace dichflow::sim {

// Where the (repeat) robot truly is with respect to the taught path, one per frame (sim.ground_truth).
struct GroundTruth {
  std::int64_t teach_index = 0;    // row (0-based) of the teach pose nearest, by arc length, to the closest path point
  std::int64_t teach_frame = 0;    // that teach pose's frame number (its frame / frame_number column; = row if absent)
  double lateral_error = 0.0;      // m, signed distance to the teach path, LEFT of the teach direction > 0
  double heading_error = 0.0;      // rad, wrap(repeat.theta - teach heading at the closest point), CCW > 0
  double expected_shift_px = 0.0;  // image shift the heading error alone causes at the centre of a J image
                                   // (width given to the stage, 256 by default); > 0 = repeat content to the right
  double arc_length = 0.0;         // m along the teach path to the closest point
  double along_error = 0.0;        // m beyond the teach path's ends (negative before its start), 0 inside
};

}  // namespace dichflow::sim

template <>
struct dichflow::MessageTraits<dichflow::sim::GroundTruth> {
  static constexpr std::string_view name = "sim.GroundTruth";
  static void fields(FieldSink& f, const sim::GroundTruth& m) {
    f("teach_index", m.teach_index);
    f("teach_frame", m.teach_frame);
    f("lateral_error", m.lateral_error);
    f("heading_error", m.heading_error);
    f("expected_shift_px", m.expected_shift_px);
    f("arc_length", m.arc_length);
    f("along_error", m.along_error);
  }
};
