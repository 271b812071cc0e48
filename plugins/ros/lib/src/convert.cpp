// sensor_msgs image encodings <-> the 8-bit BGR / grey images the engine's stages take. Plain OpenCV: cv_bridge
// would do the same but links some sixty OpenCV modules into the plugin (its pkg-config line), for a handful of
// cvtColor calls.
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ros1/bridge.hpp"

namespace ros1 {
namespace {

struct EncodingInfo {
  int type;       // OpenCV type of the pixels as they are in the message
  int to_bgr;     // cvtColor code to BGR, -1 = none (already BGR or grey)
  bool sixteen;   // 16-bit grey: high byte kept
};

bool info_of(const std::string& e, EncodingInfo& i) {
  if (e == "mono8" || e == "8UC1") i = {CV_8UC1, -1, false};
  else if (e == "bgr8" || e == "8UC3") i = {CV_8UC3, -1, false};
  else if (e == "rgb8") i = {CV_8UC3, cv::COLOR_RGB2BGR, false};
  else if (e == "bgra8" || e == "8UC4") i = {CV_8UC4, cv::COLOR_BGRA2BGR, false};
  else if (e == "rgba8") i = {CV_8UC4, cv::COLOR_RGBA2BGR, false};
  else if (e == "mono16" || e == "16UC1") i = {CV_16UC1, -1, true};
  else if (e == "yuv422" || e == "uyvy") i = {CV_8UC2, cv::COLOR_YUV2BGR_UYVY, false};
  else if (e == "yuv422_yuy2" || e == "yuyv") i = {CV_8UC2, cv::COLOR_YUV2BGR_YUY2, false};
  // OpenCV names a Bayer pattern by its second row's first two pixels, ROS by the first row's.
  else if (e == "bayer_rggb8") i = {CV_8UC1, cv::COLOR_BayerBG2BGR, false};
  else if (e == "bayer_bggr8") i = {CV_8UC1, cv::COLOR_BayerRG2BGR, false};
  else if (e == "bayer_gbrg8") i = {CV_8UC1, cv::COLOR_BayerGR2BGR, false};
  else if (e == "bayer_grbg8") i = {CV_8UC1, cv::COLOR_BayerGB2BGR, false};
  else return false;
  return true;
}

cv::Mat to_eight_bit(const cv::Mat& in) {
  cv::Mat out = in;
  if (out.depth() == CV_16U) out.convertTo(out, CV_8U, 1.0 / 256.0);
  else if (out.depth() != CV_8U) throw std::runtime_error("decoded image has pixel depth " + std::to_string(out.depth()) + ", not 8 or 16 bit");
  if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  else if (out.channels() == 2) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);  // never from imdecode; defensive
  return out;
}

}  // namespace

cv::Mat image_from_raw(const RawImage& raw) {
  EncodingInfo info{};
  if (!info_of(raw.encoding, info))
    throw std::runtime_error("sensor_msgs/Image encoding '" + raw.encoding +
                             "' is not supported (supported: mono8, mono16, bgr8, rgb8, bgra8, rgba8, 8UC1, 8UC3, 8UC4, 16UC1, "
                             "yuv422, yuv422_yuy2, bayer_rggb8, bayer_bggr8, bayer_gbrg8, bayer_grbg8)");
  if (raw.width == 0 || raw.height == 0)
    throw std::runtime_error("sensor_msgs/Image is empty (" + std::to_string(raw.width) + "x" + std::to_string(raw.height) + ")");
  const std::size_t row_bytes = static_cast<std::size_t>(raw.width) * CV_ELEM_SIZE(info.type);
  if (raw.step < row_bytes)
    throw std::runtime_error("sensor_msgs/Image " + std::to_string(raw.width) + "x" + std::to_string(raw.height) + " " + raw.encoding +
                             ": step " + std::to_string(raw.step) + " is shorter than a row (" + std::to_string(row_bytes) + " bytes)");
  const std::size_t needed = static_cast<std::size_t>(raw.step) * raw.height;
  if (raw.size < needed)
    throw std::runtime_error("sensor_msgs/Image " + std::to_string(raw.width) + "x" + std::to_string(raw.height) + " " + raw.encoding +
                             " with step " + std::to_string(raw.step) + " needs " + std::to_string(needed) + " bytes of data but has " +
                             std::to_string(raw.size));
  // A view of the message's bytes; every branch below copies, so the result owns its pixels.
  const cv::Mat view(static_cast<int>(raw.height), static_cast<int>(raw.width), info.type, const_cast<std::uint8_t*>(raw.data), raw.step);
  cv::Mat out;
  if (info.sixteen) {
    cv::Mat wide = view.clone();
    const bool host_big = false;  // every platform Debian's ROS 1 runs on is little-endian
    if (raw.big_endian != host_big)
      for (int r = 0; r < wide.rows; ++r) {
        auto* p = wide.ptr<std::uint16_t>(r);
        for (int c = 0; c < wide.cols; ++c) p[c] = static_cast<std::uint16_t>((p[c] >> 8) | (p[c] << 8));
      }
    wide.convertTo(out, CV_8U, 1.0 / 256.0);
  } else if (info.to_bgr >= 0) {
    cv::cvtColor(view, out, info.to_bgr);
  } else {
    out = view.clone();
  }
  return out;
}

cv::Mat image_from_compressed(const std::uint8_t* data, std::size_t size, const std::string& format) {
  if (size == 0) throw std::runtime_error("sensor_msgs/CompressedImage (format '" + format + "') has no data");
  const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
  cv::Mat img = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (img.empty())
    throw std::runtime_error("sensor_msgs/CompressedImage (format '" + format + "', " + std::to_string(size) +
                             " bytes) does not decode as an image (OpenCV's imdecode: jpeg, png, ...)");
  return to_eight_bit(img);
}

const char* encoding_of(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return "mono8";
  if (image.type() == CV_8UC3) return "bgr8";
  throw std::runtime_error("image of OpenCV type " + std::to_string(image.type()) + " (" + std::to_string(image.channels()) +
                           " channels) has no ROS encoding here: 8-bit grey (mono8) or BGR (bgr8) expected");
}

double yaw_of_quaternion(double x, double y, double z, double w) {
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

void quaternion_of_yaw(double yaw, double& x, double& y, double& z, double& w) {
  x = 0;
  y = 0;
  z = std::sin(yaw / 2);
  w = std::cos(yaw / 2);
}

}  // namespace ros1
