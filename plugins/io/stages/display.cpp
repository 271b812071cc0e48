// io.display: shows images in an OpenCV HighGUI window. Never fails the graph for want of a display.
//
// All HighGUI calls of this plugin run on one thread of its own: the Qt back end binds its windows to the
// thread that created the first one and needs that thread to pump events (waitKey), while the engine calls
// a sink from whichever worker thread is free.
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>

#include "io/io_util.hpp"
#include "stages.hpp"

namespace dichflow::io {
namespace {

class GuiThread {
 public:
  static GuiThread& instance() {
    static GuiThread g;
    return g;
  }
  void open(const std::string& window) {
    std::unique_lock lk(mu_);
    windows_[window];
    if (!thread_.joinable()) {
      quit_ = false;
      thread_ = std::thread([this] { loop(); });
    }
  }
  void show(const std::string& window, cv::Mat image) {
    std::lock_guard lk(mu_);
    auto it = windows_.find(window);
    if (it == windows_.end()) return;
    it->second.pending = std::move(image);
    it->second.dirty = true;
    cv_.notify_all();
  }
  void close(const std::string& window) {
    std::thread t;
    {
      std::lock_guard lk(mu_);
      closing_.push_back(window);
      windows_.erase(window);
      if (windows_.empty()) {
        quit_ = true;
        t = std::move(thread_);
      }
      cv_.notify_all();
    }
    if (t.joinable()) t.join();
  }
  bool failed(std::string* why) {
    std::lock_guard lk(mu_);
    if (why) *why = error_;
    return !error_.empty();
  }

 private:
  struct Window {
    cv::Mat pending;
    bool dirty = false, created = false;
  };
  void loop() {
    std::vector<std::pair<std::string, cv::Mat>> todo;
    std::vector<std::string> closing;
    bool quit = false;
    while (!quit) {
      {
        std::unique_lock lk(mu_);
        cv_.wait_for(lk, std::chrono::milliseconds(10));
        for (auto& [name, w] : windows_)
          if (w.dirty) {
            todo.emplace_back(name, w.pending);
            w.dirty = false;
          }
        closing.swap(closing_);
        quit = quit_;
      }
      try {
        for (auto& name : closing) cv::destroyWindow(name);
        for (auto& [name, img] : todo) {
          cv::namedWindow(name, cv::WINDOW_AUTOSIZE);
          cv::imshow(name, img);
        }
        cv::waitKey(1);  // pumps the window system's events; keys are ignored here
      } catch (const cv::Exception& e) {
        std::lock_guard lk(mu_);
        if (error_.empty()) error_ = e.what();
      }
      todo.clear();
      closing.clear();
    }
    try {
      cv::destroyAllWindows();
      cv::waitKey(1);
    } catch (const cv::Exception&) {
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, Window> windows_;
  std::vector<std::string> closing_;
  std::thread thread_;
  bool quit_ = false;
  std::string error_;
};

class Display : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.display", "Shows images in a window (OpenCV HighGUI); without a display it logs once and shows nothing, never failing the graph");
    s.sink().input<msgs::Image>("image", "images to show (the newest is shown; the graph is never held back)");
    s.param<std::string>("enabled", "auto", "auto: on when a display is reachable ($DISPLAY set and its X server present), else off; on: show "
                                            "(warns once when impossible); off: never").choices({"auto", "on", "off"});
    s.param<std::string>("window", "", "window title; empty = the stage's name");
    s.param<double>("scale", 1.0, "resize factor for display").range(0.05, 10);
    return s;
  }
  void configure(const Config& c) override {
    mode_ = c.get<std::string>("enabled");
    window_ = c.get<std::string>("window");
    if (window_.empty()) window_ = c.name();
    scale_ = c.get<double>("scale");
  }
  void start() override {
    std::string why;
    const bool reachable = display_reachable(&why);
    active_ = mode_ != "off" && reachable;
    if (mode_ == "on" && !reachable)
      log_warn("io.display '" + window_ + "': cannot show a window (" + why + "); showing nothing. Set DISPLAY, or run under Xvfb (Xvfb :99 & export DISPLAY=:99)");
    else if (mode_ == "auto" && !reachable)
      log_info("io.display '" + window_ + "': no display (" + why + "), window off");
    if (active_) GuiThread::instance().open(window_);
  }
  void process(ProcessContext& ctx) override {
    if (!active_) return;
    std::string why;
    if (GuiThread::instance().failed(&why)) {
      if (!warned_) log_warn("io.display '" + window_ + "': the window system failed (" + why + "); showing nothing from now on");
      warned_ = true;
      return;
    }
    const cv::Mat& img = ctx.in<msgs::Image>("image").image;
    cv::Mat shown = img;
    if (scale_ != 1.0) cv::resize(img, shown, cv::Size(), scale_, scale_, cv::INTER_AREA);
    GuiThread::instance().show(window_, shown);
  }
  void stop() override {
    if (active_) GuiThread::instance().close(window_);
    active_ = false;
  }

 private:
  std::string mode_, window_;
  double scale_ = 1;
  bool active_ = false, warned_ = false;
};

}  // namespace

void register_display(PluginRegistrar& r) { r.stage<Display>(); }

}  // namespace dichflow::io
