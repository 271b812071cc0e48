// io.test_pattern: deterministic synthetic images (like GStreamer's videotestsrc) for tests and demos.
#include <chrono>
#include <condition_variable>
#include <mutex>

#include <dichflow/msgs/image.hpp>

#include "io/test_pattern.hpp"
#include "stages.hpp"

namespace dichflow::io {
namespace {

class TestPattern : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.test_pattern", "Synthetic images whose pixels are a function of the frame number (see plugins/io/lib/include/io/test_pattern.hpp)");
    s.source().output<msgs::Image>("image", "8-bit images; frame number 0, 1, 2, ...; stamp = frame * period (or frame / 30 when period is 0)");
    s.param<std::int64_t>("count", 10, "frames to emit; 0 = until the graph stops").min(0);
    s.param<std::int64_t>("width", 64, "image width").range(1, 16384).unit("px");
    s.param<std::int64_t>("height", 48, "image height").range(1, 16384).unit("px");
    s.param<std::int64_t>("channels", 3, "1 = grey, 3 = BGR").range(1, 4);
    s.param<std::string>("pattern", "gradient", "gradient (smooth, survives lossy codecs), noise (seeded per frame), frame (flat, value = frame)")
        .choices({"gradient", "noise", "frame"});
    s.param<double>("period", 0.0, "seconds between frames (interruptible sleep); 0 = as fast as the graph takes them").min(0).unit("s");
    return s;
  }
  void configure(const Config& c) override {
    count_ = c.get<std::int64_t>("count");
    width_ = static_cast<int>(c.get<std::int64_t>("width"));
    height_ = static_cast<int>(c.get<std::int64_t>("height"));
    channels_ = static_cast<int>(c.get<std::int64_t>("channels"));
    pattern_ = c.get<std::string>("pattern");
    period_ = c.get<double>("period");
  }
  bool produce(ProcessContext& ctx) override {
    if (count_ > 0 && static_cast<std::int64_t>(i_) >= count_) return false;
    if (period_ > 0 && i_ > 0) {
      std::unique_lock lk(mu_);
      if (cv_.wait_for(lk, std::chrono::duration<double>(period_), [&] { return interrupted_; })) return false;
    }
    const double stamp = static_cast<double>(i_) * (period_ > 0 ? period_ : 1.0 / 30);
    ctx.set_frame(i_);
    ctx.set_stamp(stamp);
    ctx.out("image", msgs::Image{test_pattern(i_, width_, height_, channels_, pattern_), i_, stamp});
    ++i_;
    return true;
  }
  void interrupt() override {
    std::lock_guard lk(mu_);
    interrupted_ = true;
    cv_.notify_all();
  }

 private:
  std::int64_t count_ = 10;
  int width_ = 64, height_ = 48, channels_ = 3;
  std::string pattern_;
  double period_ = 0;
  std::uint64_t i_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
};

}  // namespace

void register_test_pattern(PluginRegistrar& r) { r.stage<TestPattern>(); }

}  // namespace dichflow::io
