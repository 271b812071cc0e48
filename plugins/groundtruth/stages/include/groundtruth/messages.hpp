// Message type of the groundtruth plugin: one recorded ground-truth match (see plugins/groundtruth/README.md).
#pragma once

#include <cstdint>
#include <string_view>

#include <dichflow/message.hpp>

namespace dichflow::msgs {

struct GroundTruthMatch {
  std::int64_t teach_frame = 0;   // camera frame number in the teach record (its frames.csv frame_number)
  std::int64_t repeat_frame = 0;  // camera frame number in the repeat record
  int shift_px = 0;               // + = repeat content lies to the right of the teach content, camera px
  int image_width = 0;            // width shift_px refers to
};

}  // namespace dichflow::msgs

template <>
struct dichflow::MessageTraits<dichflow::msgs::GroundTruthMatch> {
  static constexpr std::string_view name = "groundtruth.Match";
  static void fields(FieldSink& f, const msgs::GroundTruthMatch& m) {
    f("teach_frame", m.teach_frame);
    f("repeat_frame", m.repeat_frame);
    f("shift_px", m.shift_px);
    f("image_width", m.image_width);
  }
};
