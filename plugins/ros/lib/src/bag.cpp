// Bags through librosbag (rosbag_storage): an image topic with the command and odometry in force at each image,
// and the reverse.
#include <filesystem>
#include <set>
#include <stdexcept>

#include <geometry_msgs/TwistStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "ros1/bridge.hpp"
#include "ros_types.hpp"

namespace ros1 {
namespace {

const char* kImage = "sensor_msgs/Image";
const char* kCompressed = "sensor_msgs/CompressedImage";
const char* kTwist = "geometry_msgs/Twist";
const char* kTwistStamped = "geometry_msgs/TwistStamped";
const char* kOdometry = "nav_msgs/Odometry";

}  // namespace

struct BagReader::Impl {
  std::string path;
  BagReadOptions options;
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> view;
  rosbag::View::iterator it;
  std::size_t images = 0;
  std::uint64_t image_index = 0;
  std::optional<Velocity> command;
  double command_time = 0;
  std::optional<Odometry2D> odometry;
  std::vector<std::string> warnings;
};

BagReader::BagReader(const std::string& path, const BagReadOptions& options) : impl_(std::make_unique<Impl>()) {
  auto& d = *impl_;
  d.path = path;
  d.options = options;
  try {
    d.bag.open(path, rosbag::bagmode::Read);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot open the bag " + path + ": " + e.what());
  }
  // What the bag holds, topic -> type, to check the topics asked for and to list them when one is wrong.
  std::map<std::string, std::string> types;
  {
    rosbag::View all(d.bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  }
  auto listing = [&] {
    std::string s;
    for (const auto& [t, ty] : types) s += (s.empty() ? "" : ", ") + t + " (" + ty + ")";
    return s.empty() ? std::string("no topics") : s;
  };
  auto check = [&](const std::string& topic, std::initializer_list<const char*> ok, bool required, const char* what) {
    auto f = types.find(topic);
    if (f == types.end()) {
      if (required)
        throw std::runtime_error("the bag " + path + " has no " + what + " topic " + topic + "; it holds " + listing());
      d.warnings.push_back("the bag " + path + " has no " + what + " topic " + topic + ": imported without it (it holds " + listing() + ")");
      return false;
    }
    for (const char* t : ok)
      if (f->second == t) return true;
    std::string expected;
    for (const char* t : ok) expected += (expected.empty() ? "" : " or ") + std::string(t);
    throw std::runtime_error("the bag " + path + ": topic " + topic + " is " + f->second + ", not " + expected + " (" + what + ")");
  };
  std::vector<std::string> topics;
  check(options.image_topic, {kImage, kCompressed}, true, "image");
  topics.push_back(options.image_topic);
  if (!options.command_topic.empty() && check(options.command_topic, {kTwist, kTwistStamped}, false, "command"))
    topics.push_back(options.command_topic);
  if (!options.odometry_topic.empty() && check(options.odometry_topic, {kOdometry}, false, "odometry"))
    topics.push_back(options.odometry_topic);
  {
    rosbag::View images(d.bag, rosbag::TopicQuery(options.image_topic));
    d.images = images.size();
  }
  d.view = std::make_unique<rosbag::View>(d.bag, rosbag::TopicQuery(topics));
  d.it = d.view->begin();
}

BagReader::~BagReader() = default;

std::optional<BagFrame> BagReader::next() {
  auto& d = *impl_;
  // Commands and odometry update the state in force; an image takes it. Those recorded at exactly the image's
  // time count as in force at it, whatever order the bag's index gives equal times (an exported record writes
  // them at the image's stamp): they are applied before the image is emitted.
  auto apply = [&](const rosbag::MessageInstance& m) {
    const double t = m.getTime().toSec();
    if (m.getTopic() == d.options.command_topic) {
      if (auto tw = m.instantiate<geometry_msgs::Twist>()) d.command = detail::velocity_of(*tw);
      else if (auto ts = m.instantiate<geometry_msgs::TwistStamped>()) d.command = detail::velocity_of(ts->twist);
      d.command_time = t;
    } else if (m.getTopic() == d.options.odometry_topic) {
      if (auto o = m.instantiate<nav_msgs::Odometry>()) {
        Odometry2D od = detail::odometry_of(*o);
        if (o->header.stamp.isZero()) od.stamp = t;
        d.odometry = od;
      }
    }
  };
  auto where = [&](const rosbag::MessageInstance& m) {
    return "the bag " + d.path + ": message on " + m.getTopic() + " at " + std::to_string(m.getTime().toSec()) + " s: ";
  };
  for (; d.it != d.view->end(); ++d.it) {
    const rosbag::MessageInstance m = *d.it;
    if (m.getTopic() != d.options.image_topic) {
      try {
        apply(m);
      } catch (const std::exception& e) {
        throw std::runtime_error(where(m) + e.what());
      }
      continue;
    }
    const ros::Time image_time = m.getTime();
    for (++d.it; d.it != d.view->end() && d.it->getTime() == image_time && d.it->getTopic() != d.options.image_topic; ++d.it) {
      try {
        apply(*d.it);
      } catch (const std::exception& e) {
        throw std::runtime_error(where(*d.it) + e.what());
      }
    }
    const double t = image_time.toSec();
    BagFrame f;
    f.bag_time = t;
    f.image.received = d.image_index++;
    try {
      if (auto raw = m.instantiate<sensor_msgs::Image>()) {
        f.image.image = detail::image_of(*raw);
        f.image.stamp = detail::stamp_or(raw->header.stamp, t);
      } else if (auto comp = m.instantiate<sensor_msgs::CompressedImage>()) {
        f.image.image = detail::image_of(*comp);
        f.image.stamp = detail::stamp_or(comp->header.stamp, t);
      } else {
        throw std::runtime_error("is " + m.getDataType() + ", not an image");
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(where(m) + e.what());
    }
    if (d.command) f.command = t - d.command_time <= d.options.command_max_age ? *d.command : Velocity{0, 0};  // else the base timed out: it stood
    f.odometry = d.odometry;
    return f;
  }
  return std::nullopt;
}

std::size_t BagReader::image_count() const { return impl_->images; }
const std::vector<std::string>& BagReader::warnings() const { return impl_->warnings; }

// ---- BagWriter ---------------------------------------------------------------------------------------------

struct BagWriter::Impl {
  std::string path;
  rosbag::Bag bag;
  std::uint32_t seq = 0;
  bool open = false;
};

namespace {
ros::Time record_time(double stamp) {
  ros::Time t = detail::time_of(stamp);
  return t < ros::TIME_MIN ? ros::TIME_MIN : t;  // rosbag refuses a record time of 0
}
}  // namespace

BagWriter::BagWriter(const std::string& path, const std::string& compression, bool overwrite) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  namespace fs = std::filesystem;
  if (fs::exists(path) && !overwrite)
    throw std::runtime_error("the bag " + path + " exists already (set overwrite=true to replace it)");
  const auto parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw std::runtime_error("cannot write the bag " + path + ": the folder " + parent.string() + " does not exist");
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot create the bag " + path + ": " + e.what());
  }
  if (compression == "lz4") impl_->bag.setCompression(rosbag::compression::LZ4);
  else if (compression == "bz2") impl_->bag.setCompression(rosbag::compression::BZ2);
  else if (compression != "none") throw std::invalid_argument("bag compression '" + compression + "': none, lz4 or bz2 expected");
  impl_->open = true;
}

BagWriter::~BagWriter() {
  try {
    close();
  } catch (...) {
  }
}

void BagWriter::write_image(const std::string& topic, const cv::Mat& image, double stamp, const std::string& frame_id) {
  impl_->bag.write(topic, record_time(stamp), detail::ros_image(image, stamp, frame_id, impl_->seq++));
}

void BagWriter::write_compressed_image(const std::string& topic, const cv::Mat& image, double stamp, const std::string& frame_id,
                                       const std::string& format) {
  impl_->bag.write(topic, record_time(stamp), detail::ros_compressed_image(image, stamp, frame_id, format));
}

void BagWriter::write_velocity(const std::string& topic, const Velocity& v, double stamp) {
  impl_->bag.write(topic, record_time(stamp), detail::ros_twist(v));
}

void BagWriter::write_odometry(const std::string& topic, const Odometry2D& o, const std::string& frame_id,
                               const std::string& child_frame_id) {
  impl_->bag.write(topic, record_time(o.stamp), detail::ros_odometry(o, frame_id, child_frame_id));
}

void BagWriter::close() {
  if (!impl_->open) return;
  impl_->open = false;
  impl_->bag.close();
}

}  // namespace ros1
