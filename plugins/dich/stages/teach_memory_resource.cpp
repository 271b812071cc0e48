#include "teach_memory_resource.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <unistd.h>
#include <filesystem>

#include <dichflow/log.hpp>
#include <dichflow/record/record.hpp>
#include <dichflow/record/video.hpp>

#include "dich/evaluation.hpp"
#include "dich_params.hpp"

namespace fs = std::filesystem;

namespace dich::stages {

namespace {

// A teach record (plugins/record) as the frame sequence the teach memory reads.
class RecordSequence : public dich::FrameSequence {
 public:
  explicit RecordSequence(const std::string& dir) : reader_(dichflow::record::Reader::open(dir)) {
    for (auto& w : reader_.warnings()) dichflow::log_warn("teach record " + dir + ": " + w);
    identity_ = record_identity(dir, reader_);
  }
  size_t size() const override { return reader_.size(); }
  cv::Mat frame(size_t i) const override { return reader_.frame(i); }
  void read(size_t i, cv::Mat& out) const override { reader_.frame(i, out); }
  std::uint64_t frame_number(size_t i) const override {
    const auto f = reader_.row(i).frame_number;
    return f >= 0 ? static_cast<std::uint64_t>(f) : i;
  }
  double stamp(size_t i) const override {
    const double t = reader_.row(i).timestamp;
    return std::isnan(t) ? static_cast<double>(i) / 30.0 : t;
  }
  std::string identity() const override { return identity_; }
  const dichflow::record::Reader& reader() const { return reader_; }

 private:
  dichflow::record::Reader reader_;
  std::string identity_;
};

// A teach video read in place of a record: decoded straight to luminance (the teach memory needs nothing else);
// an MJPEG video on both cores (random access), any other in order on one.
class VideoSequence : public dich::FrameSequence {
 public:
  explicit VideoSequence(const std::string& path) : video_(dichflow::record::VideoReader::open(path)) {
    dichflow::log_info("teach video " + path + ": " + std::to_string(video_.size()) + " frames, decoded by " + video_.decoder());
  }
  size_t size() const override { return video_.size(); }
  cv::Mat frame(size_t i) const override {
    cv::Mat out;
    read(i, out);
    return out;
  }
  void read(size_t i, cv::Mat& out) const override { video_.frame(i, out, dichflow::record::VideoReader::Pixels::luminance); }
  std::uint64_t frame_number(size_t i) const override { return i; }
  double stamp(size_t i) const override { return video_.stamp(i); }
  std::string identity() const override { return video_.identity(); }
  bool concurrent_frames() const override { return video_.random_access(); }

 private:
  dichflow::record::VideoReader video_;
};

}  // namespace

std::string record_identity(const std::string& dir, const dichflow::record::Reader& reader) {
  // Path, frame count and creation time alone are shared by a record re-recorded into the same directory within
  // a second, or edited in place: the digest of the frames' CRCs tells their contents apart.
  char digest[17];
  std::snprintf(digest, sizeof digest, "%016llx", static_cast<unsigned long long>(reader.frames_digest()));
  return "record:" + fs::weakly_canonical(dir).string() + ":" + std::to_string(reader.size()) + ":" + reader.metadata().created +
         ":frames=" + digest;
}

std::string default_cache_dir() {
  // A user cache folder, never beside the record: a teach given as a folder of images, or a record in shared data,
  // is input that must stay as it is. The cache files are named by the record's identity and the difference
  // parameters, so records share the folder. The same root as the engine's plugin types cache.
  fs::path root;
  if (const char* d = std::getenv("DICHFLOW_CACHE_DIR"); d && *d) root = d;
  else if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) root = fs::path(x) / "dichflow";
  else if (const char* home = std::getenv("HOME"); home && *home) root = fs::path(home) / ".cache" / "dichflow";
  else root = fs::temp_directory_path() / "dichflow-cache";
  return (root / "dich").string();
}

dichflow::ResourceSpec TeachMemoryResource::spec() {
  dichflow::ResourceSpec s("dich.teach_memory",
                           "A teach record's difference images, computed once (cached in the user cache folder) and shared by pairing and shift");
  s.required<std::string>("record", "teach record directory (plugins/record format), a video file (anything FFmpeg reads; no import "
                                    "needed) or a folder of images (sorted by name)").path().must_exist();
  s.param<std::string>("cache_dir", "", "where to keep the difference-image cache; empty = the user cache folder ${DICHFLOW_CACHE_DIR:-${XDG_CACHE_HOME:-~/.cache}/dichflow}/dich").path();
  s.param<double>("fps", 30.0, "image folders only: frame rate for timestamps").range(0.001, 10000).unit("Hz");
  s.param<bool>("rebuild", false, "recompute the difference images even when a valid cache exists");
  declare_difference(s);
  return s;
}

void TeachMemoryResource::configure(const dichflow::Config& c) {
  params_ = read_difference(c);
  source_ = c.get<std::string>("record");
  std::error_code ec;
  if (!fs::exists(source_, ec)) throw std::runtime_error("teach record " + source_ + " does not exist");
  std::unique_ptr<dich::FrameSequence> seq;
  const RecordSequence* record = nullptr;
  if (dichflow::record::is_record(source_)) {
    auto r = std::make_unique<RecordSequence>(source_);
    record = r.get();
    seq = std::move(r);
  }
  else if (fs::is_directory(source_, ec)) seq = std::make_unique<dich::ImageFolderSequence>(source_, c.get<double>("fps"));
  else if (dichflow::record::is_video_file(source_)) seq = std::make_unique<VideoSequence>(source_);
  else throw std::runtime_error(source_ + " is neither a teach record (no record.yaml), a video file nor a folder of images");
  if (seq->size() < static_cast<size_t>(params_.tau) + 1)
    throw std::runtime_error("teach record " + source_ + " has " + std::to_string(seq->size()) + " frames; at least tau + 1 = " +
                             std::to_string(params_.tau + 1) + " are needed for one difference image");
  dich::TeachMemoryOptions opt;
  const std::string cache = c.get<std::string>("cache_dir");
  opt.cache_dir = cache.empty() ? default_cache_dir() : cache;
  opt.rebuild = c.get<bool>("rebuild");
  const auto t0 = std::chrono::steady_clock::now();
  memory_ = dich::TeachMemory::open(*seq, params_, opt);
  if (!memory_->cache_note().empty()) dichflow::log_warn("teach memory: " + memory_->cache_note());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (record) {
    // The teach run's commands per teach image, for steering that replays them (thesis author's robot).
    const auto& rd = record->reader();
    std::size_t row = 0;
    for (std::size_t k = 0; k < memory_->size(); ++k) {
      const auto info = memory_->info(k);
      double sv = 0, sw = 0, travel = 0;
      int n = 0, poses = 0;
      double px = NAN, py = NAN;
      while (row < rd.size() && static_cast<std::uint64_t>(std::max<std::int64_t>(rd.row(row).frame_number, 0)) < info.first_frame) ++row;
      for (std::size_t r = row; r < rd.size() && static_cast<std::uint64_t>(std::max<std::int64_t>(rd.row(r).frame_number, 0)) <= info.last_frame; ++r) {
        const auto& fr = rd.row(r);
        if (!std::isnan(fr.odom_x) && !std::isnan(fr.odom_y)) {
          if (poses++ > 0) travel += std::hypot(fr.odom_x - px, fr.odom_y - py);
          px = fr.odom_x;
          py = fr.odom_y;
        }
        if (std::isnan(rd.row(r).v) || std::isnan(rd.row(r).omega)) continue;
        sv += rd.row(r).v;
        sw += rd.row(r).omega;
        ++n;
      }
      commands_.emplace_back(n ? sv / n : NAN, n ? sw / n : NAN);
      travels_.push_back(poses >= 2 ? travel : NAN);
    }
  }
  dichflow::log_info("teach memory: " + std::to_string(memory_->size()) + " difference images from " + source_ + " (" +
                     (memory_->from_cache() ? "cache" : "computed") + ", " + std::to_string(static_cast<int>(ms)) + " ms, " +
                     std::to_string(memory_->bytes_per_image() / 1024) + " KiB each)");
}

}  // namespace dich::stages
