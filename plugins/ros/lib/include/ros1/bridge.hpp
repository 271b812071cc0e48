// The ROS 1 side of the ros plugin, behind an interface of plain types (OpenCV images, doubles, strings): no
// ROS header and no dichflow header appears here. Why:
//   - ROS 1's generated message headers do not compile as C++20 (they use std::allocator<void>::rebind), while
//     the engine's SDK is C++20: the ROS code is compiled as C++17 in this library, the stage adapters as C++20.
//   - A ROS 2 twin (rclcpp) can implement the same interface beside it, and the stage adapters stay as they are.
// Thread safety: every class here may be used from one thread while roscpp's spinner threads deliver messages.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace ros1 {

// ---- plain messages -------------------------------------------------------------------------------------

struct ImageFrame {
  cv::Mat image;             // 8-bit BGR or grey (converted from the ROS encoding)
  double stamp = 0;          // header.stamp, seconds; the receipt time when the publisher left it zero
  std::uint64_t received = 0;  // count of messages received on the topic before this one (gaps = dropped)
};

struct Velocity {
  double v = 0;      // m/s, geometry_msgs/Twist linear.x
  double omega = 0;  // rad/s, angular.z
};

struct Odometry2D {
  double x = 0, y = 0, theta = 0;  // pose in the odometry frame (yaw of the quaternion)
  double v = 0, omega = 0;         // twist.linear.x, twist.angular.z
  double stamp = 0;                // header.stamp, seconds
};

// ---- the process's node ---------------------------------------------------------------------------------

// roscpp allows one node per process: every subscriber and publisher of the plugin shares it. The first use
// initialises roscpp (node name "dichflow" made unique, no SIGINT handler: Ctrl-C is the engine's) with the
// master from ROS_MASTER_URI, as every ROS tool takes it; ROS_IP / ROS_HOSTNAME are honoured by roscpp.
// Throws std::runtime_error naming the URI when ROS_MASTER_URI is unset or the master does not answer
// within `timeout_s` (roscpp itself would wait for ever, or abort).
void ensure_node(const std::string& who, double timeout_s = 2.0);
std::string master_uri();  // as the node uses it ("" before ensure_node)
double now();              // ros::Time::now() in seconds (the node's clock; wall time unless /use_sim_time)

// ---- subscribers: newest message semantics ---------------------------------------------------------------

// Keeps the newest message (queue of one, TCP_NODELAY) and converts it on the caller's thread.
class ImageSubscriber {
 public:
  // transport "raw": sensor_msgs/Image on `topic`; "compressed": sensor_msgs/CompressedImage on
  // `topic`/compressed (image_transport's naming, so that a camera's compressed stream is found as usual).
  ImageSubscriber(const std::string& topic, const std::string& transport);
  ~ImageSubscriber();
  // Waits up to timeout_s for a message newer than the last one taken; converts it. Returns nullopt on
  // timeout or after interrupt(). Throws std::runtime_error when the message cannot be converted.
  std::optional<ImageFrame> wait_newest(double timeout_s);
  void interrupt();
  std::string topic() const;  // the resolved topic subscribed
  std::uint64_t received() const;
  int publishers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class OdometrySubscriber {
 public:
  explicit OdometrySubscriber(const std::string& topic);
  ~OdometrySubscriber();
  std::optional<Odometry2D> wait_newest(double timeout_s);
  void interrupt();
  std::string topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// geometry_msgs/Twist commands published by someone else (a teleop node): the newest, with its receipt time.
class VelocitySubscriber {
 public:
  explicit VelocitySubscriber(const std::string& topic);
  ~VelocitySubscriber();
  struct Received {
    Velocity velocity;
    double received = 0;  // now() when it arrived
  };
  std::optional<Received> wait_newest(double timeout_s);
  void interrupt();
  std::string topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- publishers -----------------------------------------------------------------------------------------

class VelocityPublisher {
 public:
  // stamped: geometry_msgs/TwistStamped (header.stamp = the frame's stamp, frame_id) instead of Twist.
  VelocityPublisher(const std::string& topic, bool stamped, const std::string& frame_id);
  ~VelocityPublisher();
  void publish(const Velocity& v, double stamp);
  // roscpp writes to each subscriber's socket from its own threads and has no flush: after a last message
  // (the zero at a stop), wait until it had the time to go out, at most timeout_s, only when someone listens.
  void settle(double timeout_s);
  int subscribers() const;
  std::string topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class ImagePublisher {
 public:
  ImagePublisher(const std::string& topic, const std::string& frame_id);
  ~ImagePublisher();
  void publish(const cv::Mat& image, double stamp);  // 8-bit grey -> mono8, 8-bit BGR -> bgr8
  int subscribers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The DICH localisation in standard message types, under a namespace (default /dich):
//   <ns>/status      std_msgs/String   searching | tracking | lost | end_of_route
//   <ns>/pairing     std_msgs/Int64    paired teach image (difference images counted), -1 when not localised
//   <ns>/progress    std_msgs/Float64  pairing / last teach index, 0..1
//   <ns>/shift       std_msgs/Float64  horizontal shift, px (+ = repeat view content right of the teach view)
//   <ns>/confidence  std_msgs/Float64  0..1
// status is latched (a late `rostopic echo` sees the current one at once).
class LocalizationPublisher {
 public:
  explicit LocalizationPublisher(const std::string& ns);
  ~LocalizationPublisher();
  void publish(const std::string& status, std::int64_t pairing, double progress, double shift_px, double confidence);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- conversions (also used by the bags) ------------------------------------------------------------------

// A sensor_msgs/Image's fields, without the ROS type (so that this header stays ROS-free).
struct RawImage {
  std::uint32_t width = 0, height = 0, step = 0;
  std::string encoding;
  bool big_endian = false;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};
// To 8-bit BGR or grey: rgb8, bgr8, rgba8, bgra8, mono8, mono16 (high byte), 8UC1, 8UC3 (as BGR), 16UC1,
// yuv422 (UYVY), yuv422_yuy2 (YUYV), bayer_{rggb,bggr,gbrg,grbg}8. Throws std::runtime_error naming the
// encoding or the size that is wrong.
cv::Mat image_from_raw(const RawImage& raw);
// CompressedImage payload (jpeg, png, ...) to 8-bit BGR or grey. Throws when it does not decode.
cv::Mat image_from_compressed(const std::uint8_t* data, std::size_t size, const std::string& format);
const char* encoding_of(const cv::Mat& image);  // "mono8" / "bgr8"; throws for other pixel types

// Yaw of a unit quaternion (x, y, z, w) and back (rotation about z only).
double yaw_of_quaternion(double x, double y, double z, double w);
void quaternion_of_yaw(double yaw, double& x, double& y, double& z, double& w);

// ---- bags -------------------------------------------------------------------------------------------------

// One image of a bag with the command and the odometry in force when it was recorded.
struct BagFrame {
  ImageFrame image;                      // stamp: the header's, else the bag's record time
  double bag_time = 0;                   // when `rosbag record` received it
  std::optional<Velocity> command;       // newest command received at or before bag_time, if not older than
                                         // command_max_age (a robot base stops on a silent cmd_vel)
  std::optional<Odometry2D> odometry;    // newest odometry received at or before bag_time
};

struct BagReadOptions {
  std::string image_topic = "/camera/image_raw";  // sensor_msgs/Image or sensor_msgs/CompressedImage (either)
  std::string command_topic;                       // geometry_msgs/Twist or TwistStamped; "" = none
  std::string odometry_topic;                      // nav_msgs/Odometry; "" = none
  double command_max_age = 0.5;                    // s
};

// Reads a bag's image topic in record-time order, time-aligning the command and odometry topics. Opening
// fails (std::runtime_error, naming the bag and listing its topics with their types) when the image topic
// is missing or a topic has another type.
class BagReader {
 public:
  BagReader(const std::string& path, const BagReadOptions& options);
  ~BagReader();
  std::optional<BagFrame> next();
  std::size_t image_count() const;
  // Optional topics that the bag does not hold (imported without them), for the caller to report.
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class BagWriter {
 public:
  // compression: none | lz4 | bz2 (rosbag's chunk compression). Refuses an existing file unless overwrite.
  BagWriter(const std::string& path, const std::string& compression, bool overwrite);
  ~BagWriter();
  // Record time = stamp (clamped to rosbag's smallest time, 1 ns, which stamps counted from 0 need).
  void write_image(const std::string& topic, const cv::Mat& image, double stamp, const std::string& frame_id);
  void write_compressed_image(const std::string& topic, const cv::Mat& image, double stamp, const std::string& frame_id,
                              const std::string& format);
  void write_velocity(const std::string& topic, const Velocity& v, double stamp);
  void write_odometry(const std::string& topic, const Odometry2D& o, const std::string& frame_id,
                      const std::string& child_frame_id);
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ros1
