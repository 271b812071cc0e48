#include "ros_types.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace ros1::detail {

ros::Time time_of(double s) {
  if (!std::isfinite(s) || s < 0)
    throw std::runtime_error("time stamp " + std::to_string(s) + " s cannot be a ROS time (finite, >= 0 expected)");
  ros::Time t;
  t.fromSec(s);
  return t;
}

sensor_msgs::Image ros_image(const cv::Mat& image, double stamp, const std::string& frame_id, std::uint32_t seq) {
  sensor_msgs::Image m;
  m.header.seq = seq;
  m.header.stamp = time_of(stamp);
  m.header.frame_id = frame_id;
  m.encoding = encoding_of(image);
  m.width = static_cast<std::uint32_t>(image.cols);
  m.height = static_cast<std::uint32_t>(image.rows);
  m.is_bigendian = 0;
  m.step = static_cast<std::uint32_t>(image.cols * image.elemSize());
  m.data.resize(static_cast<std::size_t>(m.step) * m.height);
  for (int r = 0; r < image.rows; ++r)
    std::copy(image.ptr<std::uint8_t>(r), image.ptr<std::uint8_t>(r) + m.step, m.data.data() + static_cast<std::size_t>(r) * m.step);
  return m;
}

sensor_msgs::CompressedImage ros_compressed_image(const cv::Mat& image, double stamp, const std::string& frame_id,
                                                  const std::string& format) {
  encoding_of(image);  // 8-bit grey or BGR only, with its message
  sensor_msgs::CompressedImage m;
  m.header.stamp = time_of(stamp);
  m.header.frame_id = frame_id;
  m.format = format;
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode("." + format, image, bytes))
    throw std::runtime_error("cannot encode a " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + " image as " + format);
  m.data = std::move(bytes);
  return m;
}

nav_msgs::Odometry ros_odometry(const Odometry2D& o, const std::string& frame_id, const std::string& child_frame_id) {
  nav_msgs::Odometry m;
  m.header.stamp = time_of(o.stamp);
  m.header.frame_id = frame_id;
  m.child_frame_id = child_frame_id;
  m.pose.pose.position.x = o.x;
  m.pose.pose.position.y = o.y;
  auto& q = m.pose.pose.orientation;
  quaternion_of_yaw(o.theta, q.x, q.y, q.z, q.w);
  m.twist.twist.linear.x = o.v;
  m.twist.twist.angular.z = o.omega;
  return m;
}

}  // namespace ros1::detail
