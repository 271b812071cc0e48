// io.camera: a V4L2 camera through cv::VideoCapture(CAP_V4L2). A grab thread owns the device, so that a
// read() blocked inside the driver never keeps produce() from returning within ~50 ms or the graph from
// stopping.
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>

#include "stages.hpp"

namespace dichflow::io {
namespace {

using Clock = std::chrono::steady_clock;

// State shared between the stage and its grab thread; held by shared_ptr so that a thread that cannot be
// joined in time (driver stuck) can be detached without dangling references.
struct Grabber {
  cv::VideoCapture cap;
  std::mutex mu;
  std::condition_variable cv;
  cv::Mat latest;
  std::uint64_t seq = 0;  // frames grabbed so far
  double stamp = 0;       // capture time of `latest`
  bool stop = false, done = false;
  std::string error;
};

class CameraSource : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.camera", "A V4L2 camera (webcam) through OpenCV; frames are grabbed on a thread of their own, the newest is emitted");
    s.source().output<msgs::Image>("image",
                                   "camera frames, 8-bit BGR; frame number = count of frames grabbed (gaps = frames dropped because "
                                   "the graph was busy), stamp = capture time (wall clock, seconds since 1970)");
    s.param<std::string>("device", "0", "camera index (0 = /dev/video0) or device path such as /dev/video2");
    s.param<std::int64_t>("width", 0, "requested frame width; 0 = the driver's default").min(0).unit("px");
    s.param<std::int64_t>("height", 0, "requested frame height; 0 = the driver's default").min(0).unit("px");
    s.param<double>("fps", 0.0, "requested frame rate; 0 = the driver's default").min(0).unit("1/s");
    s.param<std::string>("fourcc", "", "requested pixel format, e.g. MJPG (needed by many webcams for 30 fps at 640x480); empty = default");
    s.param<double>("timeout", 5.0, "fail when the camera delivers no frame for this long; 0 = wait for ever").min(0).unit("s");
    return s;
  }
  void configure(const Config& c) override {
    device_ = c.get<std::string>("device");
    width_ = c.get<std::int64_t>("width");
    height_ = c.get<std::int64_t>("height");
    fps_ = c.get<double>("fps");
    fourcc_ = c.get<std::string>("fourcc");
    timeout_ = c.get<double>("timeout");
    if (!fourcc_.empty() && fourcc_.size() != 4) throw std::invalid_argument("fourcc '" + fourcc_ + "' must be 4 characters, e.g. MJPG or YUYV");
    if (device_.empty()) throw std::invalid_argument("device is empty: give an index (0) or a path (/dev/video0)");
  }
  void start() override {
    bool is_index = !device_.empty();
    for (char ch : device_) is_index = is_index && std::isdigit(static_cast<unsigned char>(ch));
    const std::string path = is_index ? "/dev/video" + device_ : device_;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
      throw std::runtime_error("camera " + path + " does not exist (no such device; is the camera plugged in? list cameras with `ls /dev/video*` "
                               "or `v4l2-ctl --list-devices`)");
    if (!S_ISCHR(st.st_mode)) throw std::runtime_error("camera " + path + " is not a device file");
    if (::access(path.c_str(), R_OK | W_OK) != 0)
      throw std::runtime_error("camera " + path + ": permission denied (add the user to group `video`)");
    if (!cv::videoio_registry::hasBackend(cv::CAP_V4L2))
      throw std::runtime_error("camera " + path + ": this OpenCV build has no V4L2 back end");
    g_ = std::make_shared<Grabber>();
    const bool opened = is_index ? g_->cap.open(std::stoi(device_), cv::CAP_V4L2) : g_->cap.open(path, cv::CAP_V4L2);
    if (!opened)
      throw std::runtime_error("cannot open camera " + path + " (busy in another program, or not a video capture device)");
    if (!fourcc_.empty()) g_->cap.set(cv::CAP_PROP_FOURCC, cv::VideoWriter::fourcc(fourcc_[0], fourcc_[1], fourcc_[2], fourcc_[3]));
    if (width_ > 0) g_->cap.set(cv::CAP_PROP_FRAME_WIDTH, static_cast<double>(width_));
    if (height_ > 0) g_->cap.set(cv::CAP_PROP_FRAME_HEIGHT, static_cast<double>(height_));
    if (fps_ > 0) g_->cap.set(cv::CAP_PROP_FPS, fps_);
    name_ = path;
    log_info("io.camera: " + path + " opened at " + std::to_string(static_cast<int>(g_->cap.get(cv::CAP_PROP_FRAME_WIDTH))) + "x" +
             std::to_string(static_cast<int>(g_->cap.get(cv::CAP_PROP_FRAME_HEIGHT))) + ", " +
             std::to_string(g_->cap.get(cv::CAP_PROP_FPS)) + " fps");
    thread_ = std::thread([g = g_, path] {
      int failures = 0;
      while (true) {
        {
          std::lock_guard lk(g->mu);
          if (g->stop) break;
        }
        cv::Mat f;
        const bool ok = g->cap.read(f);
        const double t = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
        std::lock_guard lk(g->mu);
        if (g->stop) break;
        if (!ok || f.empty()) {
          if (++failures >= 50) {
            g->error = "camera " + path + " stopped delivering frames (unplugged?)";
            break;
          }
          continue;
        }
        failures = 0;
        g->latest = f;
        g->stamp = t;
        ++g->seq;
        g->cv.notify_all();
      }
      std::lock_guard lk(g->mu);
      g->done = true;
      g->cv.notify_all();
    });
    last_frame_time_ = Clock::now();
  }
  bool produce(ProcessContext& ctx) override {
    std::unique_lock lk(g_->mu);
    g_->cv.wait_for(lk, std::chrono::milliseconds(50), [&] { return g_->seq != taken_ || g_->stop || g_->done; });
    if (!g_->error.empty()) throw std::runtime_error(g_->error);
    if (g_->stop || ctx.stop_requested()) return false;
    if (g_->seq == taken_) {
      if (timeout_ > 0 && Clock::now() - last_frame_time_ > std::chrono::duration<double>(timeout_))
        throw std::runtime_error("camera " + name_ + " delivered no frame for " + std::to_string(timeout_) + " s");
      return true;  // nothing new yet: a poll without a frame
    }
    taken_ = g_->seq;
    last_frame_time_ = Clock::now();
    cv::Mat img = g_->latest;  // the grab thread replaces, never modifies, `latest`
    const double stamp = g_->stamp;
    lk.unlock();
    ctx.set_frame(taken_ - 1);
    ctx.set_stamp(stamp);
    ctx.out("image", msgs::Image{img, taken_ - 1, stamp});
    return true;
  }
  void interrupt() override {
    if (!g_) return;
    std::lock_guard lk(g_->mu);
    g_->stop = true;
    g_->cv.notify_all();
  }
  void stop() override {
    if (!g_) return;
    interrupt();
    bool done = false;
    {
      std::unique_lock lk(g_->mu);
      done = g_->cv.wait_for(lk, std::chrono::seconds(2), [&] { return g_->done; });
    }
    if (thread_.joinable()) {
      if (done) {
        thread_.join();
        g_->cap.release();
      } else {
        // The driver is stuck in read(); leave the thread (it owns a reference to the device) rather than hang.
        log_warn("io.camera: " + name_ + " did not return from a frame grab within 2 s; leaving it behind");
        thread_.detach();
      }
    }
    g_.reset();
  }

 private:
  std::string device_, fourcc_, name_;
  std::int64_t width_ = 0, height_ = 0;
  double fps_ = 0, timeout_ = 5;
  std::shared_ptr<Grabber> g_;
  std::thread thread_;
  std::uint64_t taken_ = 0;
  Clock::time_point last_frame_time_;
};

}  // namespace

void register_camera(PluginRegistrar& r) { r.stage<CameraSource>(); }

}  // namespace dichflow::io
