// Standard camera image message. Frame number and timestamp travel in the message Header; the image keeps
// its own copy of them so that it stays self-describing when stored or handed to plain C++ code.
#pragma once

#include <cstdint>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "dichflow/message.hpp"

namespace dichflow::msgs {

struct Image {
  cv::Mat image;              // 8-bit BGR or grey; never modified after it is sent (messages are shared)
  std::uint64_t frame = 0;    // camera frame number
  double stamp = 0.0;         // seconds
};

}  // namespace dichflow::msgs

template <>
struct dichflow::MessageTraits<dichflow::msgs::Image> {
  static constexpr std::string_view name = "dichflow.Image";
  static void fields(FieldSink& f, const msgs::Image& m) {
    f("frame", m.frame);
    f("stamp", m.stamp);
    f("width", m.image.cols);
    f("height", m.image.rows);
    f("channels", m.image.channels());
  }
};
