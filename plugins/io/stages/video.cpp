// io.video (any file OpenCV's FFmpeg back end decodes) and io.video_writer (cv::VideoWriter).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>

#include "stages.hpp"

namespace fs = std::filesystem;

namespace dichflow::io {
namespace {

// Why a file cannot be opened as a video, as precisely as can be told without FFmpeg's own error text.
std::string why_not_video(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return "no such file";
  if (fs::is_directory(path, ec)) return "it is a directory, not a video file (for a folder of images use io.images)";
  {
    std::ifstream f(path, std::ios::binary);
    if (!f) return "the file is not readable (permissions?)";
    if (fs::file_size(path, ec) == 0) return "the file is empty";
  }
  if (!cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
    return "this OpenCV build has no FFmpeg video back end (see cv::getBuildInformation(), section Video I/O)";
  return "not a video OpenCV's FFmpeg back end can decode (unknown container or codec, or a damaged file)";
}

class VideoSource : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.video", "Decodes a video file (any container/codec OpenCV's FFmpeg back end reads) frame by frame");
    s.source().output<msgs::Image>(
        "image", "decoded frames, 8-bit BGR; frame number = index of the frame in the file (from 0), stamp = its position "
                 "in the file (CAP_PROP_POS_MSEC, or index / fps when the container gives none), seconds");
    s.required<std::string>("path", "video file").path();
    s.param<std::int64_t>("start", 0, "index of the first frame to emit").min(0);
    s.param<std::int64_t>("count", 0, "number of frames to emit; 0 = to the end").min(0);
    s.param<std::int64_t>("step", 1, "emit every step-th frame (the others are decoded and dropped)").min(1);
    s.param<double>("fps", 0.0, "frame rate for stamps when the container gives no timestamps; 0 = the container's (30 if unknown)").min(0).unit("1/s");
    return s;
  }
  void configure(const Config& c) override {
    path_ = c.get<std::string>("path");
    start_ = c.get<std::int64_t>("start");
    count_ = c.get<std::int64_t>("count");
    step_ = c.get<std::int64_t>("step");
    fps_param_ = c.get<double>("fps");
  }
  void start() override {
    std::error_code ec;
    if (!fs::exists(path_, ec) || fs::is_directory(path_, ec)) throw std::runtime_error("cannot open video " + path_ + ": " + why_not_video(path_));
    const auto api = cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) ? cv::CAP_FFMPEG : cv::CAP_ANY;
    if (!cap_.open(path_, api)) throw std::runtime_error("cannot open video " + path_ + ": " + why_not_video(path_));
    fps_ = fps_param_ > 0 ? fps_param_ : cap_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0 && fps_ < 1000)) fps_ = 30.0;
    index_ = -1;
    // Skip by decoding rather than seeking: seeking by frame is inexact for many codecs.
    while (index_ + 1 < start_) {
      if (!cap_.grab()) {
        if (index_ < 0) throw std::runtime_error("cannot open video " + path_ + ": it contains no decodable frame");
        throw std::runtime_error("video " + path_ + " has only " + std::to_string(index_ + 1) + " frames; start = " + std::to_string(start_));
      }
      ++index_;
    }
    log_debug("io.video: " + path_ + " opened with back end " + cap_.getBackendName() + ", fps " + std::to_string(fps_));
  }
  bool produce(ProcessContext& ctx) override {
    if (count_ > 0 && emitted_ >= count_) return false;
    for (std::int64_t k = 0; k < (emitted_ == 0 ? 1 : step_); ++k) {
      if (!cap_.grab()) {
        if (index_ < 0) throw std::runtime_error("cannot open video " + path_ + ": it contains no decodable frame");
        return false;
      }
      ++index_;
    }
    cv::Mat frame;
    if (!cap_.retrieve(frame) || frame.empty())
      throw std::runtime_error("video " + path_ + ": frame " + std::to_string(index_) + " cannot be decoded");
    const double msec = cap_.get(cv::CAP_PROP_POS_MSEC);
    double stamp = static_cast<double>(index_) / fps_;
    // The container's position is used when it is plausible (finite, increasing); many files give 0 or junk.
    if (std::isfinite(msec) && msec >= 0 && (index_ == 0 || msec / 1000.0 > last_stamp_) && !(index_ > 0 && msec == 0))
      stamp = msec / 1000.0;
    if (emitted_ > 0 && stamp <= last_stamp_) stamp = last_stamp_ + 1e-6;
    last_stamp_ = stamp;
    ctx.set_frame(static_cast<std::uint64_t>(index_));
    ctx.set_stamp(stamp);
    ctx.out("image", msgs::Image{frame, static_cast<std::uint64_t>(index_), stamp});
    ++emitted_;
    return true;
  }
  void stop() override { cap_.release(); }

 private:
  std::string path_;
  std::int64_t start_ = 0, count_ = 0, step_ = 1, index_ = -1, emitted_ = 0;
  double fps_param_ = 0, fps_ = 30, last_stamp_ = -1;
  cv::VideoCapture cap_;
};

int parse_fourcc(const std::string& f) {
  if (f.size() != 4) throw std::invalid_argument("fourcc '" + f + "' must be exactly 4 characters, e.g. MJPG, XVID, mp4v, FFV1");
  return cv::VideoWriter::fourcc(f[0], f[1], f[2], f[3]);
}

class VideoWriterSink : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.video_writer", "Writes images to a video file (cv::VideoWriter; the container follows the file extension)");
    s.sink().input<msgs::Image>("image", "frames to write; all of one size; grey frames are written as BGR");
    s.required<std::string>("path", "output video file, e.g. out.avi (MJPG), out.mp4 (mp4v), out.mkv (FFV1, lossless)").path();
    s.param<std::string>("fourcc", "MJPG", "codec four-character code (MJPG, XVID, mp4v, FFV1, ...)");
    s.param<double>("fps", 30.0, "frame rate stored in the file").range(0.01, 1000).unit("1/s");
    return s;
  }
  void configure(const Config& c) override {
    path_ = c.get<std::string>("path");
    fourcc_name_ = c.get<std::string>("fourcc");
    fourcc_ = parse_fourcc(fourcc_name_);
    fps_ = c.get<double>("fps");
  }
  void start() override {
    const fs::path parent = fs::path(path_).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw std::runtime_error("cannot write video " + path_ + ": directory " + parent.string() + " does not exist");
  }
  void process(ProcessContext& ctx) override {
    const auto& img = ctx.in<msgs::Image>("image");
    if (img.image.empty()) throw std::runtime_error("io.video_writer: empty image at frame " + std::to_string(ctx.header().frame));
    if (img.image.depth() != CV_8U) throw std::runtime_error("io.video_writer: only 8-bit images can be written to video");
    cv::Mat bgr;
    if (img.image.channels() == 1) cv::cvtColor(img.image, bgr, cv::COLOR_GRAY2BGR);
    else if (img.image.channels() == 4) cv::cvtColor(img.image, bgr, cv::COLOR_BGRA2BGR);
    else bgr = img.image;
    if (!writer_.isOpened()) {
      size_ = bgr.size();
      const auto api = cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) ? cv::CAP_FFMPEG : cv::CAP_ANY;
      if (!writer_.open(path_, api, fourcc_, fps_, size_, true))
        throw std::runtime_error("cannot write video " + path_ + ": OpenCV cannot open a writer for fourcc " + fourcc_name_ +
                                 " with this file extension (try MJPG with .avi, mp4v with .mp4, FFV1 with .mkv)");
    } else if (bgr.size() != size_) {
      throw std::runtime_error("io.video_writer: frame " + std::to_string(ctx.header().frame) + " is " + std::to_string(bgr.cols) + "x" +
                               std::to_string(bgr.rows) + ", the video is " + std::to_string(size_.width) + "x" + std::to_string(size_.height));
    }
    writer_.write(bgr);
    ++written_;
  }
  void stop() override {
    if (writer_.isOpened()) {
      writer_.release();
      log_info("io.video_writer: wrote " + std::to_string(written_) + " frames to " + path_);
    }
  }

 private:
  std::string path_, fourcc_name_;
  int fourcc_ = 0;
  double fps_ = 30;
  cv::Size size_;
  cv::VideoWriter writer_;
  std::uint64_t written_ = 0;
};

}  // namespace

void register_video(PluginRegistrar& r) {
  r.stage<VideoSource>();
  r.stage<VideoWriterSink>();
}

}  // namespace dichflow::io
