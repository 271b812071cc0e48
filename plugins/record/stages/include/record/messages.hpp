// Message types of the record plugin, for any plugin that consumes record.reader's streams.
#pragma once

#include <cstdint>
#include <limits>
#include <string_view>

#include <dichflow/message.hpp>

namespace dichflow::msgs {

// One row of a teach record's frame table (frames.csv), as record.reader emits it next to the frame's image.
// Unknown values are NaN with the matching has_ flag false.
struct RecordRow {
  std::uint64_t index = 0;          // position in the record, 0-based (what ground-truth files count)
  std::int64_t frame_number = 0;    // camera frame number (may have gaps: frames kept only while moving)
  double timestamp = std::numeric_limits<double>::quiet_NaN();  // seconds, the source's clock
  double v = std::numeric_limits<double>::quiet_NaN();          // commanded linear velocity, m/s
  double omega = std::numeric_limits<double>::quiet_NaN();      // commanded angular velocity, rad/s
  double odom_x = std::numeric_limits<double>::quiet_NaN();     // odometry pose, m
  double odom_y = std::numeric_limits<double>::quiet_NaN();     // m
  double odom_theta = std::numeric_limits<double>::quiet_NaN(); // rad
  bool has_command = false;  // v and omega known
  bool has_odom = false;     // odom_x, odom_y, odom_theta known
};

}  // namespace dichflow::msgs

template <>
struct dichflow::MessageTraits<dichflow::msgs::RecordRow> {
  static constexpr std::string_view name = "record.RecordRow";
  static void fields(FieldSink& f, const msgs::RecordRow& r) {
    f("index", r.index);
    f("frame_number", r.frame_number);
    f("timestamp", r.timestamp);
    f("v", r.v);
    f("omega", r.omega);
    f("odom_x", r.odom_x);
    f("odom_y", r.odom_y);
    f("odom_theta", r.odom_theta);
    f("has_command", r.has_command);
    f("has_odom", r.has_odom);
  }
};
