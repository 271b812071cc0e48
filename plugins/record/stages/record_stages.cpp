#include <unistd.h>
#include <chrono>
#include <cstdio>
// The `record` plugin: record.reader (teach record -> image + row streams) and record.writer (image stream +
// latest command / odometry -> teach record, crash-safe frame by frame). Thin adapters over record_core.
#include <cmath>
#include <filesystem>
#include <sstream>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plugin.hpp>
#include <dichflow/version.hpp>

#include "dichflow/record/record.hpp"
#include "dichflow/record/video.hpp"
#include "record/messages.hpp"

#include <opencv2/imgproc.hpp>

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
namespace msgs = dichflow::msgs;
namespace rec = dichflow::record;

bool known(double x) { return !std::isnan(x); }

// Frame buffers the rest of the graph has let go of, refilled instead of allocated: a fresh 0.9 MB buffer per
// 640x480 frame costs ~225 page faults, as much as reading the frame. A frame leaves the source as a cv::Mat
// sharing its buffer; when every consumer has dropped it, the pool's header is the only reference left.
class FramePool {
 public:
  explicit FramePool(std::size_t capacity) : capacity_(capacity) { pool_.reserve(capacity); }
  // A buffer no one else holds (empty the first time; the reader allocates it).
  cv::Mat& acquire() {
    for (cv::Mat& m : pool_)
      if (m.u != nullptr && __atomic_load_n(&m.u->refcount, __ATOMIC_ACQUIRE) == 1) return m;
    if (pool_.size() < capacity_) return pool_.emplace_back();
    overflow_ = cv::Mat();  // every pooled buffer is still in use downstream: a fresh one
    return overflow_;
  }
  void clear() {
    pool_.clear();
    overflow_ = cv::Mat();
  }

 private:
  std::size_t capacity_;
  std::vector<cv::Mat> pool_;
  cv::Mat overflow_;
};

class Reader : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("record.reader",
                "Replays a teach record (plugins/record/README.md), or a video file in its place (no import needed): its frames and their table rows");
    s.source()
        .output<msgs::Image>("image", "the record's frames (pixels as stored); frame number = the record's frame_number, stamp = its timestamp")
        .output<msgs::RecordRow>("row", "the frame's table row: index, frame_number, timestamp, commanded v/omega, odometry pose");
    s.required<std::string>("path", "record directory (holding record.yaml, frames.bin, frames.csv), or a video file (anything FFmpeg reads; "
                                    "frame numbers from 0, stamps = position in the video, no commands or odometry)").path().must_exist();
    s.param<std::int64_t>("start", 0, "index of the first frame to emit (0-based position in the record)").min(0);
    s.param<std::int64_t>("count", 0, "number of frames to emit; 0 = to the end").min(0);
    s.param<std::int64_t>("step", 1, "emit every step-th frame").min(1);
    s.param<bool>("verify_crc", true, "check each frame's CRC32 when reading it (~0.2 ms per 640x480 frame); a damaged frame fails the run");
    s.param<bool>("strict", false, "refuse a record whose tail was cut by a crash instead of warning and reading what is complete");
    s.param<bool>("luminance", false, "emit 8-bit grey luminance instead of the stored colour: a video is then decoded straight to "
                                      "luminance (MJPEG: ~2x faster), a record's frames are converted (Eq. B.3, as dich.difference_image does)");
    s.param<std::string>("progress", "auto", "progress bar on stderr: auto = when stderr is a terminal").choices({"auto", "on", "off"});
    return s;
  }
  void configure(const Config& c) override {
    const std::string progress = c.get<std::string>("progress");
    progress_ = progress == "on" || (progress == "auto" && ::isatty(2));
    path_ = c.get<std::string>("path");
    start_ = c.get<std::int64_t>("start");
    count_ = c.get<std::int64_t>("count");
    step_ = c.get<std::int64_t>("step");
    options_.verify_crc = c.get<bool>("verify_crc");
    options_.strict = c.get<bool>("strict");
    luminance_ = c.get<bool>("luminance");
  }
  void start() override {
    // A file, or a missing path named like one (clip.mp4: say "no such video", not "no such record").
    std::error_code ec;
    if (rec::is_video_file(path_) || (!std::filesystem::exists(path_, ec) && std::filesystem::path(path_).has_extension())) {
      video_ = std::make_unique<rec::VideoReader>(rec::VideoReader::open(path_));
      dichflow::log_info("record.reader: video " + path_ + ", " + std::to_string(video_->size()) + " frames " +
                         std::to_string(video_->width()) + "x" + std::to_string(video_->height()) + ", decoded by " + video_->decoder());
      next_ = static_cast<std::size_t>(start_);
      return;
    }
    reader_ = std::make_unique<rec::Reader>(rec::Reader::open(path_, options_));
    for (auto& w : reader_->warnings()) dichflow::log_warn("record.reader " + path_ + ": " + w);
    next_ = static_cast<std::size_t>(start_);
    fps_ = reader_->metadata().fps > 0 ? reader_->metadata().fps : 30.0;
    if (reader_->size() == 0) dichflow::log_warn("record.reader: record " + path_ + " has no frames");
  }
  std::size_t size() const { return video_ ? video_->size() : reader_->size(); }
  bool produce(ProcessContext& ctx) override {
    if (next_ >= size() || (count_ > 0 && emitted_ >= count_)) {
      if (progress_) draw_progress(true);
      return false;
    }
    if (video_) return produce_video(ctx);
    if (progress_) draw_progress(false);
    const rec::FrameRow& r = reader_->row(next_);
    msgs::RecordRow row;
    row.index = next_;
    row.frame_number = r.frame_number;
    row.timestamp = known(r.timestamp) ? r.timestamp : static_cast<double>(r.frame_number) / fps_;
    row.v = r.v;
    row.omega = r.omega;
    row.has_command = known(r.v) && known(r.omega);
    row.odom_x = r.odom_x;
    row.odom_y = r.odom_y;
    row.odom_theta = r.odom_theta;
    row.has_odom = known(r.odom_x) && known(r.odom_y) && known(r.odom_theta);
    cv::Mat& img = frames_.acquire();
    if (luminance_) {
      reader_->frame(next_, colour_);  // throws RecordError(CorruptFrame) naming the frame
      to_luminance(colour_, img);
    } else {
      reader_->frame(next_, img);
    }
    ctx.set_frame(static_cast<std::uint64_t>(r.frame_number));
    ctx.set_stamp(row.timestamp);
    ctx.out("image", msgs::Image{img, static_cast<std::uint64_t>(r.frame_number), row.timestamp});
    ctx.out("row", row);
    next_ += static_cast<std::size_t>(step_);
    ++emitted_;
    return true;
  }
  void stop() override {
    reader_.reset();
    video_.reset();
    frames_.clear();
  }

 private:
  // A video's frame: number = its index in the file, stamp = its position; no commands or odometry.
  bool produce_video(ProcessContext& ctx) {
    if (progress_) draw_progress(false);
    msgs::RecordRow row;
    row.index = next_;
    row.frame_number = static_cast<std::int64_t>(next_);
    row.timestamp = video_->stamp(next_);
    cv::Mat& img = frames_.acquire();
    video_->frame(next_, img, luminance_ ? rec::VideoReader::Pixels::luminance : rec::VideoReader::Pixels::bgr);
    ctx.set_frame(static_cast<std::uint64_t>(next_));
    ctx.set_stamp(row.timestamp);
    ctx.out("image", msgs::Image{img, static_cast<std::uint64_t>(next_), row.timestamp});
    ctx.out("row", row);
    next_ += static_cast<std::size_t>(step_);
    ++emitted_;
    return true;
  }
  static void to_luminance(const cv::Mat& frame, cv::Mat& out) {
    if (frame.channels() == 3) rec::bgr_to_luminance(frame, out);  // = cv::cvtColor(COLOR_BGR2GRAY), faster
    else if (frame.channels() == 4) cv::cvtColor(frame, out, cv::COLOR_BGRA2GRAY);
    else frame.copyTo(out);
  }
  // One line, redrawn at most ten times a second: [#####.....]  45%  540/1200 frames  350 frames/s
  void draw_progress(bool last) {
    const auto now = std::chrono::steady_clock::now();
    if (emitted_ == 0) started_ = now;
    if (!last && now - drawn_ < std::chrono::milliseconds(100)) return;
    drawn_ = now;
    const std::size_t total = count_ > 0 ? std::min<std::size_t>(static_cast<std::size_t>(count_), size())
                                         : (size() - static_cast<std::size_t>(start_) + step_ - 1) / static_cast<std::size_t>(step_);
    const double frac = total ? std::min(1.0, static_cast<double>(emitted_) / static_cast<double>(total)) : 1.0;
    const int width = 30, filled = static_cast<int>(frac * width);
    const double secs = std::chrono::duration<double>(now - started_).count();
    std::fprintf(stderr, "\r%s [%s%s] %3d%%  %lld/%zu frames  %.0f frames/s%s", path_.c_str(), std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), static_cast<int>(frac * 100), static_cast<long long>(emitted_), total,
                 secs > 0 ? static_cast<double>(emitted_) / secs : 0.0, last ? "\n" : "");
    std::fflush(stderr);
  }
  bool progress_ = false;
  std::chrono::steady_clock::time_point started_, drawn_;
  std::string path_;
  std::int64_t start_ = 0, count_ = 0, step_ = 1, emitted_ = 0;
  rec::OpenOptions options_;
  std::unique_ptr<rec::Reader> reader_;
  std::unique_ptr<rec::VideoReader> video_;  // instead of reader_ when the path is a video file
  bool luminance_ = false;
  cv::Mat colour_;  // a record's frame before its conversion to luminance
  FramePool frames_{32};  // > frames in flight + queued at any usual setting
  std::size_t next_ = 0;
  double fps_ = 30;
};

class Writer : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("record.writer",
                "Writes a teach record frame by frame (thesis 4.2.1): each frame with the latest commanded velocity and odometry. Every "
                "frame is in the files when process() returns, so a killed run (kill -9) leaves a record readable up to its last frame");
    s.transform()
        .input<msgs::Image>("image", "camera frames; frame number and stamp of the record row = the frame's header (the source's)")
        .sampled_input<msgs::VelocityCommand>("command", "latest commanded velocity (any rate); row v/omega, empty until the first arrives")
        .sampled_input<msgs::Odometry>("odometry", "latest odometry (optional); row odom_x/y/theta, empty when not connected")
        .output<msgs::Image>("recorded", "each frame kept, once it is stored, with the record's frame number and stamp (e.g. for dich.teach_cache); "
                                         "no result for a frame not kept");
    s.required<std::string>("path", "record directory to create").path();
    s.param<bool>("overwrite", false, "replace an existing record in that directory (false: refuse, naming it)");
    s.param<bool>("only_while_moving", false,
                  "keep only frames taken while the latest command moves the robot (|v| > eps or |omega| > eps, and not a stop); "
                  "no command yet = not moving. The thesis' teach network records only while moving (4.2.1)");
    s.param<double>("eps", 1e-3, "velocity below which the robot counts as standing (m/s for v, rad/s for omega)").min(0);
    s.param<std::string>("camera", "", "free text naming the camera, stored in record.yaml");
    s.param<double>("fps", 0.0, "nominal frame rate stored in record.yaml; 0 = unknown").min(0).unit("1/s");
    s.param<bool>("sync_each_frame", false, "fdatasync both files after every frame (survives power loss, costs a disk flush per frame)");
    s.param<std::string>("storage", "raw", "frame storage: raw (0.92 MB per 640x480 colour frame: 553 MB for 20 s at 30 fps; fast to read) or zstd "
                                         "(x1.1-2.4 smaller, ~1 ms more CPU per frame written and read; docs/record-format.md)").choices({"raw", "zstd"});
    s.param<std::int64_t>("compression_level", 1, "zstd level (storage zstd only)").range(-7, 19);
    s.param<std::string>("metadata", "", "extra key=value pairs for record.yaml's parameters, separated by ';' (e.g. \"tau=5;route=corridor\")");
    return s;
  }
  void configure(const Config& c) override {
    path_ = c.get<std::string>("path");
    options_.overwrite = c.get<bool>("overwrite");
    options_.sync_each_frame = c.get<bool>("sync_each_frame");
    only_moving_ = c.get<bool>("only_while_moving");
    eps_ = c.get<double>("eps");
    meta_.camera = c.get<std::string>("camera");
    meta_.fps = c.get<double>("fps");
    meta_.frames_storage = c.get<std::string>("storage") == "zstd" ? rec::FrameStorage::ChunksZstd : rec::FrameStorage::ChunksRaw;
    meta_.compression_level = static_cast<int>(c.get<std::int64_t>("compression_level"));
    meta_.software_version = std::string("dichflow ") + DICHFLOW_VERSION_STRING;
    // Provenance: every parameter of this stage as it was in force, the graph file and the caller's extras.
    const StageSpec declared = spec();  // a named copy: iterating spec().params() would dangle
    for (const auto& p : declared.params()) {
      std::string v;
      switch (p.type) {
        case dichflow::ParamType::Bool: v = c.get_bool(p.name) ? "true" : "false"; break;
        case dichflow::ParamType::Int: v = std::to_string(c.get_int(p.name)); break;
        case dichflow::ParamType::Double: {
          std::ostringstream o;
          o.precision(17);
          o << c.get_double(p.name);
          v = o.str();
          break;
        }
        default: v = c.get_string(p.name); break;
      }
      if (p.name != "metadata") meta_.parameters["writer." + p.name] = v;
    }
    meta_.parameters["graph_file"] = c.graph_file();
    meta_.parameters["stage"] = c.name();
    std::stringstream extra(c.get<std::string>("metadata"));
    std::string item;
    while (std::getline(extra, item, ';')) {
      if (item.find_first_not_of(" \t") == std::string::npos) continue;
      const auto eq = item.find('=');
      if (eq == std::string::npos || eq == 0)
        throw std::invalid_argument("metadata: '" + item + "' is not key=value (pairs are separated by ';')");
      meta_.parameters[item.substr(0, eq)] = item.substr(eq + 1);
    }
  }
  void start() override {
    // Refuse an existing record before anything runs; create the record only with the first frame kept, so
    // that a run failing at start-up (a missing input video...) leaves no empty record that the next run would
    // then refuse to overwrite.
    if (!options_.overwrite && rec::is_record(path_)) throw std::runtime_error(exists_message());
  }
  void process(ProcessContext& ctx) override {
    const auto& img = ctx.in<msgs::Image>("image");
    const auto* cmd = ctx.maybe<msgs::VelocityCommand>("command");
    const auto* odo = ctx.maybe<msgs::Odometry>("odometry");
    if (only_moving_) {
      const bool moving = cmd && !cmd->stop && (std::abs(cmd->v) > eps_ || std::abs(cmd->omega) > eps_);
      if (!moving) {
        ++dropped_;
        return;
      }
    }
    rec::FrameRow row;
    row.frame_number = static_cast<std::int64_t>(ctx.header().frame);
    row.timestamp = ctx.header().stamp;
    if (cmd) {
      row.v = cmd->v;
      row.omega = cmd->omega;
    }
    if (odo) {
      row.odom_x = odo->pose.x;
      row.odom_y = odo->pose.y;
      row.odom_theta = odo->pose.theta;
    }
    if (!writer_) {
      try {
        writer_ = std::make_unique<rec::Writer>(rec::Writer::create(path_, meta_, options_));
      } catch (const rec::RecordError& e) {
        if (e.kind() == rec::ErrorKind::Exists) throw std::runtime_error(exists_message());  // appeared since start()
        throw;
      }
    }
    writer_->append(img.image, row);  // RecordError(BadInput) for a frame of another size/type: names both
    ctx.out("recorded", msgs::Image{img.image, static_cast<std::uint64_t>(row.frame_number), row.timestamp});
  }
  void stop() override {
    if (!writer_) {
      dichflow::log_warn("record.writer: no frame " + std::string(only_moving_ && dropped_ ? "taken while moving " : "") + "arrived; no record written at " + path_);
      return;
    }
    const std::size_t n = writer_->size();
    writer_->close();  // fsync only: nothing written here is needed to read the record
    writer_.reset();
    dichflow::log_info("record.writer: " + path_ + ": " + std::to_string(n) + " frames" +
                       (only_moving_ ? " (" + std::to_string(dropped_) + " taken while standing not kept)" : ""));
  }

 private:
  std::string exists_message() const {
    return "record " + path_ + " already exists; refusing to overwrite it (set overwrite: true on this stage, or --set STAGE.overwrite=true, "
           "to replace it; or choose another path)";
  }
  std::string path_;
  rec::Metadata meta_;
  rec::WriterOptions options_;
  bool only_moving_ = false;
  double eps_ = 1e-3;
  std::unique_ptr<rec::Writer> writer_;
  std::uint64_t dropped_ = 0;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "record", "1.0.0", "Teach records: read them as image + row streams, write them crash-safely") {
  registry.stage<Reader>();
  registry.stage<Writer>();
}
