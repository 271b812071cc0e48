// The process's roscpp node, its subscribers (newest message kept) and its publishers.
#include <dlfcn.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <geometry_msgs/TwistStamped.h>
#include <ros/ros.h>
#include <std_msgs/Float64.h>
#include <std_msgs/Int64.h>
#include <std_msgs/String.h>

#include "ros1/bridge.hpp"
#include "ros_types.hpp"

namespace ros1 {
namespace {

std::mutex g_node_mu;
bool g_initialised = false;
// Deliberately never destroyed: roscpp shuts itself down at exit (its own atexit handler), and destroying a
// spinner or the last NodeHandle from a static destructor races that (and ros::init cannot be called again
// after ros::shutdown, so the node lives as long as the process anyway).
ros::NodeHandle* g_handle = nullptr;
ros::AsyncSpinner* g_spinner = nullptr;

ros::NodeHandle& handle() {
  if (!g_handle) throw std::logic_error("ros1: ensure_node() was not called before a subscriber or publisher was made");
  return *g_handle;
}

// The newest message of a topic, for a consumer thread that takes it at its own pace.
template <class Msg>
struct Newest {
  std::mutex mu;
  std::condition_variable cv;
  boost::shared_ptr<const Msg> msg;
  double received_at = 0;
  std::uint64_t count = 0, taken = 0;
  bool interrupted = false;
  ros::Subscriber sub;

  void subscribe(const std::string& topic) {
    boost::function<void(const boost::shared_ptr<const Msg>&)> cb = [this](const boost::shared_ptr<const Msg>& m) {
      const double t = ros::Time::now().toSec();
      std::lock_guard lk(mu);
      msg = m;
      received_at = t;
      ++count;
      cv.notify_all();
    };
    // Newest-message semantics are this slot's (a message the consumer has not taken when the next arrives is
    // replaced, and counted): roscpp's own queue is only a buffer for a spinner that fell behind, so that what
    // it drops silently stays rare and `count` numbers nearly every message that arrived. TCP_NODELAY: a
    // command or frame must not wait for Nagle's 40 ms.
    sub = handle().subscribe<Msg>(topic, 10, cb, ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
  }
  // Returns the message (and how many came before it) when one newer than the last taken arrives in time.
  bool wait(double timeout_s, boost::shared_ptr<const Msg>& out, std::uint64_t& index, double& at) {
    std::unique_lock lk(mu);
    cv.wait_for(lk, std::chrono::duration<double>(timeout_s), [&] { return count != taken || interrupted; });
    if (interrupted || count == taken) return false;
    taken = count;
    out = msg;
    index = count - 1;
    at = received_at;
    return true;
  }
  void interrupt() {
    std::lock_guard lk(mu);
    interrupted = true;
    cv.notify_all();
  }
  // shutdown() returns once no callback of this subscriber runs (roscpp removes its callbacks under their lock).
  ~Newest() { sub.shutdown(); }
};

}  // namespace

void ensure_node(const std::string& who, double timeout_s) {
  std::lock_guard lk(g_node_mu);
  const char* uri = std::getenv("ROS_MASTER_URI");
  if (!uri || !*uri)
    throw std::runtime_error(who + ": ROS_MASTER_URI is not set; export it as for any ROS tool, e.g. "
                                   "ROS_MASTER_URI=http://localhost:11311 for a roscore on this machine or "
                                   "http://ROBOT:11311 for the robot's");
  if (!g_initialised) {
    // roscpp's threads (spinner, poll manager, XML-RPC) run until its own exit handler stops them: the module
    // holding this code and the ROS libraries must not be unloaded under them when the engine dlcloses its
    // plugins at the end of a run (the threads would then lock destroyed mutexes). Pinned for the process.
    Dl_info self{};
    if (::dladdr(reinterpret_cast<void*>(&ensure_node), &self) && self.dli_fname)
      ::dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
    ros::init(ros::M_string{}, "dichflow", ros::init_options::AnonymousName | ros::init_options::NoSigintHandler);
    g_initialised = true;
  }
  // check() does not retry; a master that starts a moment later (roslaunch) gets until timeout_s.
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  bool up = ros::master::check();
  while (!up && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    up = ros::master::check();
  }
  if (!up)
    throw std::runtime_error(who + ": the ROS master at " + ros::master::getURI() + " (ROS_MASTER_URI) does not answer: start roscore "
                                   "there, or set ROS_MASTER_URI to the machine that runs it");
  if (!g_handle) {
    ros::start();
    g_handle = new ros::NodeHandle();
    g_spinner = new ros::AsyncSpinner(2);
    g_spinner->start();
    // At exit, stop (join) the spinner threads and shut roscpp down before any static object of the ROS
    // libraries is destroyed: threads still spinning then lock destroyed mutexes and abort the exit
    // (boost::lock_error). Registered after ros::init, so it runs before roscpp's own exit handler.
    std::atexit([] {
      if (g_spinner) g_spinner->stop();
      ros::shutdown();
    });
  }
}

std::string master_uri() { return g_initialised ? ros::master::getURI() : std::string(); }

double now() { return ros::Time::now().toSec(); }

// ---- ImageSubscriber -------------------------------------------------------------------------------------

struct ImageSubscriber::Impl {
  bool compressed = false;
  std::string topic;
  Newest<sensor_msgs::Image> raw;
  Newest<sensor_msgs::CompressedImage> comp;
};

ImageSubscriber::ImageSubscriber(const std::string& topic, const std::string& transport) : impl_(std::make_unique<Impl>()) {
  if (transport == "compressed") {
    impl_->compressed = true;
    impl_->topic = topic + "/compressed";
    impl_->comp.subscribe(impl_->topic);
    impl_->topic = impl_->comp.sub.getTopic();
  } else if (transport == "raw") {
    impl_->topic = topic;
    impl_->raw.subscribe(topic);
    impl_->topic = impl_->raw.sub.getTopic();
  } else {
    throw std::invalid_argument("image transport '" + transport + "': raw or compressed expected");
  }
}

ImageSubscriber::~ImageSubscriber() = default;

std::optional<ImageFrame> ImageSubscriber::wait_newest(double timeout_s) {
  ImageFrame f;
  double at = 0;
  if (impl_->compressed) {
    sensor_msgs::CompressedImageConstPtr m;
    if (!impl_->comp.wait(timeout_s, m, f.received, at)) return std::nullopt;
    try {
      f.image = detail::image_of(*m);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + ", received on " + impl_->topic);
    }
    f.stamp = detail::stamp_or(m->header.stamp, at);
  } else {
    sensor_msgs::ImageConstPtr m;
    if (!impl_->raw.wait(timeout_s, m, f.received, at)) return std::nullopt;
    try {
      f.image = detail::image_of(*m);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + ", received on " + impl_->topic);
    }
    f.stamp = detail::stamp_or(m->header.stamp, at);
  }
  return f;
}

void ImageSubscriber::interrupt() {
  impl_->raw.interrupt();
  impl_->comp.interrupt();
}

std::string ImageSubscriber::topic() const { return impl_->topic; }

std::uint64_t ImageSubscriber::received() const {
  if (impl_->compressed) {
    std::lock_guard lk(impl_->comp.mu);
    return impl_->comp.count;
  }
  std::lock_guard lk(impl_->raw.mu);
  return impl_->raw.count;
}

int ImageSubscriber::publishers() const {
  return static_cast<int>(impl_->compressed ? impl_->comp.sub.getNumPublishers() : impl_->raw.sub.getNumPublishers());
}

// ---- OdometrySubscriber, VelocitySubscriber --------------------------------------------------------------

struct OdometrySubscriber::Impl {
  Newest<nav_msgs::Odometry> odom;
};

OdometrySubscriber::OdometrySubscriber(const std::string& topic) : impl_(std::make_unique<Impl>()) { impl_->odom.subscribe(topic); }
OdometrySubscriber::~OdometrySubscriber() = default;

std::optional<Odometry2D> OdometrySubscriber::wait_newest(double timeout_s) {
  nav_msgs::OdometryConstPtr m;
  std::uint64_t index = 0;
  double at = 0;
  if (!impl_->odom.wait(timeout_s, m, index, at)) return std::nullopt;
  Odometry2D o = detail::odometry_of(*m);
  if (m->header.stamp.isZero()) o.stamp = at;
  return o;
}

void OdometrySubscriber::interrupt() { impl_->odom.interrupt(); }
std::string OdometrySubscriber::topic() const { return impl_->odom.sub.getTopic(); }

struct VelocitySubscriber::Impl {
  Newest<geometry_msgs::Twist> twist;
};

VelocitySubscriber::VelocitySubscriber(const std::string& topic) : impl_(std::make_unique<Impl>()) { impl_->twist.subscribe(topic); }
VelocitySubscriber::~VelocitySubscriber() = default;

std::optional<VelocitySubscriber::Received> VelocitySubscriber::wait_newest(double timeout_s) {
  geometry_msgs::TwistConstPtr m;
  std::uint64_t index = 0;
  double at = 0;
  if (!impl_->twist.wait(timeout_s, m, index, at)) return std::nullopt;
  return Received{detail::velocity_of(*m), at};
}

void VelocitySubscriber::interrupt() { impl_->twist.interrupt(); }
std::string VelocitySubscriber::topic() const { return impl_->twist.sub.getTopic(); }

// ---- VelocityPublisher -----------------------------------------------------------------------------------

struct VelocityPublisher::Impl {
  bool stamped = false;
  std::string frame_id;
  ros::Publisher pub;
};

VelocityPublisher::VelocityPublisher(const std::string& topic, bool stamped, const std::string& frame_id) : impl_(std::make_unique<Impl>()) {
  impl_->stamped = stamped;
  impl_->frame_id = frame_id;
  impl_->pub = stamped ? handle().advertise<geometry_msgs::TwistStamped>(topic, 10) : handle().advertise<geometry_msgs::Twist>(topic, 10);
}

VelocityPublisher::~VelocityPublisher() { impl_->pub.shutdown(); }

void VelocityPublisher::publish(const Velocity& v, double stamp) {
  if (impl_->stamped) {
    geometry_msgs::TwistStamped m;
    m.header.stamp = detail::time_of(stamp);
    m.header.frame_id = impl_->frame_id;
    m.twist = detail::ros_twist(v);
    impl_->pub.publish(m);
  } else {
    impl_->pub.publish(detail::ros_twist(v));
  }
}

void VelocityPublisher::settle(double timeout_s) {
  if (impl_->pub.getNumSubscribers() == 0) return;
  std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
}

int VelocityPublisher::subscribers() const { return static_cast<int>(impl_->pub.getNumSubscribers()); }
std::string VelocityPublisher::topic() const { return impl_->pub.getTopic(); }

// ---- ImagePublisher, LocalizationPublisher ---------------------------------------------------------------

struct ImagePublisher::Impl {
  std::string frame_id;
  std::uint32_t seq = 0;
  ros::Publisher pub;
};

ImagePublisher::ImagePublisher(const std::string& topic, const std::string& frame_id) : impl_(std::make_unique<Impl>()) {
  impl_->frame_id = frame_id;
  impl_->pub = handle().advertise<sensor_msgs::Image>(topic, 2);
}

ImagePublisher::~ImagePublisher() { impl_->pub.shutdown(); }

void ImagePublisher::publish(const cv::Mat& image, double stamp) {
  // Converting costs a copy of the pixels: skip it while nobody looks (rqt_image_view closed).
  if (impl_->pub.getNumSubscribers() == 0) {
    ++impl_->seq;
    return;
  }
  impl_->pub.publish(detail::ros_image(image, stamp, impl_->frame_id, impl_->seq++));
}

int ImagePublisher::subscribers() const { return static_cast<int>(impl_->pub.getNumSubscribers()); }

struct LocalizationPublisher::Impl {
  ros::Publisher status, pairing, progress, shift, confidence;
  std::string last_status;
};

LocalizationPublisher::LocalizationPublisher(const std::string& ns) : impl_(std::make_unique<Impl>()) {
  ros::NodeHandle nh(handle(), ns);
  impl_->status = nh.advertise<std_msgs::String>("status", 10, /*latch=*/true);
  impl_->pairing = nh.advertise<std_msgs::Int64>("pairing", 10);
  impl_->progress = nh.advertise<std_msgs::Float64>("progress", 10);
  impl_->shift = nh.advertise<std_msgs::Float64>("shift", 10);
  impl_->confidence = nh.advertise<std_msgs::Float64>("confidence", 10);
}

LocalizationPublisher::~LocalizationPublisher() {
  for (auto* p : {&impl_->status, &impl_->pairing, &impl_->progress, &impl_->shift, &impl_->confidence}) p->shutdown();
}

void LocalizationPublisher::publish(const std::string& status, std::int64_t pairing, double progress, double shift_px, double confidence) {
  std_msgs::String s;
  s.data = status;
  impl_->status.publish(s);
  std_msgs::Int64 p;
  p.data = pairing;
  impl_->pairing.publish(p);
  std_msgs::Float64 f;
  f.data = progress;
  impl_->progress.publish(f);
  f.data = shift_px;
  impl_->shift.publish(f);
  f.data = confidence;
  impl_->confidence.publish(f);
}

}  // namespace ros1
