// The `extremis` plugin: the thesis' input degradations (5.3) as image transforms over extremis_core, and the
// derived-repeat source (extremis.derive: a teach or a repeat with exact ground truth from one real drive).
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include <opencv2/videoio.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>
#include <dichflow/plugin.hpp>
#include <dichflow/record/record.hpp>

#include "dichflow/extremis/derive.hpp"
#include "dichflow/extremis/extremis.hpp"

namespace {

// A parameter value as the user wrote it: 37, 12.5 (not 37.000000).
std::string format_number(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
namespace msgs = dichflow::msgs;
namespace ex = dichflow::extremis;

class Contrast : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.contrast", "Contrast reduction, thesis Eq. 5.1: I' = I - c (I - mean(I)), mean over the whole image");
    s.transform().concurrent()
        .input<msgs::Image>("image", "frames to degrade")
        .output<msgs::Image>("image", "degraded frames (same size, type, frame number and stamp)");
    s.required<double>("c", "contrast reduction ratio: 0 = unchanged, 1 = flat (every pixel the mean)").range(0, 1);
    s.param<std::string>("mode", "per_channel",
                         "per_channel: each channel with its own mean (grey images: exactly Eq. 5.1); luminance: Eq. 5.1 on Y of YCrCb, "
                         "chroma untouched (8-bit BGR only)")
        .choices({"per_channel", "luminance"});
    return s;
  }
  void configure(const Config& cfg) override {
    c_ = cfg.get<double>("c");
    mode_ = cfg.get<std::string>("mode") == "luminance" ? ex::ContrastMode::Luminance : ex::ContrastMode::PerChannel;
  }
  void process(ProcessContext& ctx) override {
    const auto& in = ctx.in<msgs::Image>("image");
    ctx.out("image", msgs::Image{ex::reduce_contrast(in.image, c_, mode_), in.frame, in.stamp});
  }

 private:
  double c_ = 0;
  ex::ContrastMode mode_ = ex::ContrastMode::PerChannel;
};

class Occlusion : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.occlusion",
                "Occlusion, thesis 5.3.2: a centred vertical band, round(w * width) px wide over the full height, replaced by uniform noise");
    s.transform().concurrent()
        .input<msgs::Image>("image", "frames to degrade")
        .output<msgs::Image>("image", "occluded frames (same size, type, frame number and stamp)");
    s.required<double>("w", "band width as a fraction of the image width").range(0, 1);
    s.param<std::int64_t>("seed", 0, "noise seed (SplitMix64; the same seed gives the same pixels on every platform)").min(0);
    s.param<std::string>("mode", "static",
                         "static: one noise pattern for the whole stream (removes information); per_frame: a new pattern per frame, from "
                         "seed and frame number (the band flickers, adding spurious differences)")
        .choices({"static", "per_frame"});
    return s;
  }
  void configure(const Config& cfg) override {
    occluder_ = std::make_unique<ex::Occluder>(cfg.get<double>("w"), static_cast<std::uint64_t>(cfg.get<std::int64_t>("seed")),
                                               cfg.get<std::string>("mode") == "per_frame" ? ex::OcclusionNoise::PerFrame
                                                                                         : ex::OcclusionNoise::Static);
  }
  void process(ProcessContext& ctx) override {
    const auto& in = ctx.in<msgs::Image>("image");
    // Occluder::apply is const and pure, so concurrent frames are safe.
    ctx.out("image", msgs::Image{occluder_->apply(in.image, static_cast<std::int64_t>(ctx.header().frame)), in.frame, in.stamp});
  }

 private:
  std::unique_ptr<ex::Occluder> occluder_;
};

class Brightness : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.brightness", "Brightness change: I' = gain * I + offset on every channel, rounded and saturated");
    s.transform().concurrent()
        .input<msgs::Image>("image", "frames to change")
        .output<msgs::Image>("image", "changed frames (same size, type, frame number and stamp)");
    s.param<double>("gain", 1.0, "multiplies every pixel (1 = unchanged; 0.8 = the simulator's darker repeat light)").range(0, 10);
    s.param<double>("offset", 0.0, "added after the gain, in grey levels").range(-255, 255);
    return s;
  }
  void configure(const Config& cfg) override {
    gain_ = cfg.get<double>("gain");
    offset_ = cfg.get<double>("offset");
  }
  void process(ProcessContext& ctx) override {
    const auto& in = ctx.in<msgs::Image>("image");
    ctx.out("image", msgs::Image{ex::adjust_brightness(in.image, gain_, offset_), in.frame, in.stamp});
  }

 private:
  double gain_ = 1, offset_ = 0;
};

// Frames of a record (random access) or a video file (decoded in order; the derive plan only moves forward).
class SourceFrames {
 public:
  explicit SourceFrames(const std::string& path) : path_(path) {
    if (dichflow::record::is_record(path)) {
      record_ = std::make_unique<dichflow::record::Reader>(dichflow::record::Reader::open(path));
      for (auto& w : record_->warnings()) dichflow::log_warn("extremis.derive: " + path + ": " + w);
    } else {
      if (!std::filesystem::is_regular_file(path)) throw std::runtime_error("extremis.derive: source " + path + " is neither a record nor a video file");
      video_.open(path);
      if (!video_.isOpened()) throw std::runtime_error("extremis.derive: cannot open video " + path);
    }
  }
  // Source frame `index` (0-based), or false past the end. Video indices must not decrease.
  bool read(std::int64_t index, cv::Mat& out) {
    if (record_) {
      if (index >= static_cast<std::int64_t>(record_->size())) return false;
      out = record_->frame(static_cast<std::size_t>(index));
      return true;
    }
    if (index < current_index_) throw std::logic_error("extremis.derive: video frames requested out of order");
    while (current_index_ < index) {
      if (!video_.read(current_)) return false;
      ++current_index_;
    }
    out = current_.clone();
    return !out.empty();
  }

 private:
  std::string path_;
  std::unique_ptr<dichflow::record::Reader> record_;
  cv::VideoCapture video_;
  cv::Mat current_;
  std::int64_t current_index_ = -1;
};

class Derive : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("extremis.derive",
                "Teach or repeat with exact ground truth from one real drive (record or video): the teach = every base_step-th source frame "
                "through a centred crop window; the repeat = source frames along a speed profile through a window sliding sideways "
                "(docs/accuracy.md)");
    s.source().output<msgs::Image>("image", "the derived frames, numbered 0, 1, 2, ... (= camera frames of the record written from them)");
    s.required<std::string>("source", "a record directory or a video file (anything OpenCV's FFmpeg back end reads)").path();
    s.param<std::string>("role", "repeat", "teach: every base_step-th source frame, centred; repeat: the speed profile, drift, noise")
        .choices({"teach", "repeat"});
    s.param<std::int64_t>("base_step", 2, "source frames per teach frame: speed 1 advances this many source frames per repeat frame").min(1);
    s.param<double>("crop", 0.75, "window width as a fraction of the source width (full height); the rest is room for the drift").range(0.05, 1);
    s.param<std::int64_t>("downscale", 1, "integer area downscale of the window (camera pixels = output pixels)").min(1).max(16);
    s.param<std::string>("speed", "1",
                         "speed profile relative to the teach: S | S:N | A..B:N segments, comma-separated, optional `cycle` "
                         "(e.g. 2, 0.5..2:60,2, 1:40,0:50,cycle)");
    s.param<double>("start", 0, "teach frame where the repeat starts (a start part-way along the route)").min(0).unit("teach frames");
    s.param<double>("shift", 0, "constant sideways shift, + = repeat content to the right of the teach content").unit("camera px");
    s.param<double>("weave_amplitude", 0, "amplitude of a sinusoidal shift (weaving heading)").unit("camera px");
    s.param<double>("weave_period", 200, "period of the weaving").min(1).unit("repeat frames");
    s.param<double>("noise", 0, "sensor noise standard deviation (so a standing camera is not bit-identical)").range(0, 64).unit("grey levels");
    s.param<std::int64_t>("seed", 1, "noise seed").min(0);
    s.param<std::string>("ground_truth", "", "repeat role: CSV to write (teach_frame,repeat_frame,shift_px,image_width,source_frame,speed)").path();
    s.param<std::int64_t>("max_frames", 100000, "stop after this many frames (a profile that stands still for ever)").min(1);
    s.param<double>("fps", 30, "stamps = frame / fps").min(0.001).unit("1/s");
    return s;
  }
  void configure(const Config& c) override {
    source_path_ = c.get<std::string>("source");
    teach_ = c.get<std::string>("role") == "teach";
    base_step_ = static_cast<int>(c.get<std::int64_t>("base_step"));
    crop_ = c.get<double>("crop");
    downscale_ = static_cast<int>(c.get<std::int64_t>("downscale"));
    ex::Drift drift;
    drift.constant_px = c.get<double>("shift");
    drift.amplitude_px = c.get<double>("weave_amplitude");
    drift.period_frames = c.get<double>("weave_period");
    if (teach_) drift = ex::Drift{};
    const ex::SpeedProfile speed = ex::SpeedProfile::parse(c.get<std::string>("speed"));  // checked for both roles
    start_ = teach_ ? 0.0 : c.get<double>("start");
    plan_ = std::make_unique<ex::RepeatPlan>(teach_ ? ex::SpeedProfile{} : speed, drift, base_step_, start_);
    noise_ = teach_ ? 0.0 : c.get<double>("noise");
    seed_ = static_cast<std::uint64_t>(c.get<std::int64_t>("seed"));
    truth_path_ = c.get<std::string>("ground_truth");
    if (teach_ && !truth_path_.empty()) throw std::runtime_error("extremis.derive: ground_truth is written by the repeat role only");
    max_frames_ = c.get<std::int64_t>("max_frames");
    fps_ = c.get<double>("fps");
  }
  void start() override {
    source_ = std::make_unique<SourceFrames>(source_path_);
    if (!truth_path_.empty()) {
      if (auto dir = std::filesystem::path(truth_path_).parent_path(); !dir.empty()) std::filesystem::create_directories(dir);
      truth_.open(truth_path_);
      if (!truth_) throw std::runtime_error("extremis.derive: cannot write " + truth_path_);
      truth_ << ex::ground_truth_header() << '\n';
    }
  }
  bool produce(ProcessContext& ctx) override {
    if (emitted_ >= max_frames_) return false;
    const ex::RepeatFrame f = plan_->next();
    if (!source_->read(f.source_frame, frame_)) {
      // Past the end before the first frame: a start beyond the route (or an empty source) would otherwise end
      // the run with no record and no error, and the next tool would be the one to complain.
      if (emitted_ == 0)
        throw std::runtime_error("extremis.derive: " + std::string(teach_ ? "the teach" : "the repeat") + "'s first frame, source frame " +
                                 std::to_string(f.source_frame) + (teach_ ? "" : " (start " + format_number(start_) + " teach frames x base_step " + std::to_string(base_step_) + ")") +
                                 ", lies past the end of " + source_path_ + ": nothing to derive" +
                                 (teach_ || start_ == 0 ? "" : "; a start part-way must lie inside the route (below its frames / base_step)"));
      return false;
    }
    if (!geometry_) {
      geometry_ = ex::ViewGeometry::make(frame_.cols, frame_.rows, crop_, downscale_);
      dichflow::log_info("extremis.derive: " + std::string(teach_ ? "teach" : "repeat") + " " + std::to_string(geometry_->out_width()) + "x" +
                         std::to_string(geometry_->out_height()) + " from a " + std::to_string(geometry_->window_width) + " px window of " +
                         source_path_ + " (shifts up to +-" + std::to_string(geometry_->max_shift_px()) + " px)");
    }
    cv::Mat view = ex::render_view(frame_, *geometry_, f.shift_px);  // throws, naming the limit, when the drift is too wide
    ex::add_sensor_noise(view, noise_, seed_, f.repeat_frame);
    if (truth_.is_open()) {
      truth_ << ex::ground_truth_row(f, view.cols) << '\n';
      truth_.flush();
    }
    const double stamp = static_cast<double>(f.repeat_frame) / fps_;
    ctx.set_frame(static_cast<std::uint64_t>(f.repeat_frame));
    ctx.set_stamp(stamp);
    ctx.out("image", msgs::Image{view, static_cast<std::uint64_t>(f.repeat_frame), stamp});
    ++emitted_;
    return true;
  }
  void stop() override {
    source_.reset();
    if (truth_.is_open()) truth_.close();
  }

 private:
  std::string source_path_, truth_path_;
  bool teach_ = false;
  int base_step_ = 2, downscale_ = 1;
  double crop_ = 0.75, noise_ = 0, fps_ = 30, start_ = 0;
  std::uint64_t seed_ = 1;
  std::int64_t max_frames_ = 0, emitted_ = 0;
  std::unique_ptr<ex::RepeatPlan> plan_;
  std::unique_ptr<SourceFrames> source_;
  std::optional<ex::ViewGeometry> geometry_;
  cv::Mat frame_;
  std::ofstream truth_;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "extremis", "1.1.0",
                "Extremis experiments: contrast reduction, occlusion, brightness, and derived repeats with exact ground truth") {
  registry.stage<Contrast>();
  registry.stage<Occlusion>();
  registry.stage<Brightness>();
  registry.stage<Derive>();
}
