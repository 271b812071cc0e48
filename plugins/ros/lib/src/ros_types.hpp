// The ROS 1 message types <-> the plain types of bridge.hpp. Private to the library (C++17: ROS headers).
#pragma once

#include <string>

#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "ros1/bridge.hpp"

namespace ros1::detail {

inline double seconds(const ros::Time& t) { return t.toSec(); }

// The header stamp, or `fallback` (receipt or record time) when the publisher left it zero.
inline double stamp_or(const ros::Time& t, double fallback) { return t.isZero() ? fallback : t.toSec(); }

ros::Time time_of(double seconds);  // throws for NaN, infinite or negative seconds

inline cv::Mat image_of(const sensor_msgs::Image& m) {
  RawImage raw;
  raw.width = m.width;
  raw.height = m.height;
  raw.step = m.step;
  raw.encoding = m.encoding;
  raw.big_endian = m.is_bigendian != 0;
  raw.data = m.data.data();
  raw.size = m.data.size();
  return image_from_raw(raw);
}

inline cv::Mat image_of(const sensor_msgs::CompressedImage& m) { return image_from_compressed(m.data.data(), m.data.size(), m.format); }

sensor_msgs::Image ros_image(const cv::Mat& image, double stamp, const std::string& frame_id, std::uint32_t seq);
sensor_msgs::CompressedImage ros_compressed_image(const cv::Mat& image, double stamp, const std::string& frame_id,
                                                  const std::string& format);

inline Velocity velocity_of(const geometry_msgs::Twist& t) { return {t.linear.x, t.angular.z}; }

inline geometry_msgs::Twist ros_twist(const Velocity& v) {
  geometry_msgs::Twist t;  // every other component stays zero: a ground robot
  t.linear.x = v.v;
  t.angular.z = v.omega;
  return t;
}

inline Odometry2D odometry_of(const nav_msgs::Odometry& o) {
  Odometry2D r;
  r.x = o.pose.pose.position.x;
  r.y = o.pose.pose.position.y;
  const auto& q = o.pose.pose.orientation;
  r.theta = yaw_of_quaternion(q.x, q.y, q.z, q.w);
  r.v = o.twist.twist.linear.x;
  r.omega = o.twist.twist.angular.z;
  r.stamp = o.header.stamp.toSec();
  return r;
}

nav_msgs::Odometry ros_odometry(const Odometry2D& o, const std::string& frame_id, const std::string& child_frame_id);

}  // namespace ros1::detail
