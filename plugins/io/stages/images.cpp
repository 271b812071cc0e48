// io.images (a folder or glob of image files, natural order) and io.image_writer (one file per frame).
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>

#include "io/io_util.hpp"
#include "stages.hpp"

namespace fs = std::filesystem;

namespace dichflow::io {
namespace {

class ImagesSource : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.images", "Reads the image files of a directory or glob pattern in natural order (img2 before img10)");
    s.source().output<msgs::Image>("image",
                                   "one image per file; frame number = index of the file in the sorted list (from 0), stamp = index / fps");
    s.required<std::string>("path", "a directory (its png jpg jpeg bmp tif tiff pgm ppm pbm webp jp2 files) or a glob such as dir/*.png").path();
    s.param<double>("fps", 30.0, "frame rate the stamps assume").range(1e-6, 1e6).unit("1/s");
    s.param<std::int64_t>("start", 0, "index of the first file to emit").min(0);
    s.param<std::int64_t>("count", 0, "number of images to emit; 0 = all").min(0);
    s.param<std::int64_t>("step", 1, "emit every step-th file").min(1);
    s.param<std::string>("color", "any", "any: 8-bit, grey files stay grey, colour files BGR (alpha dropped); bgr: always BGR; grey: always grey")
        .choices({"any", "bgr", "grey"});
    return s;
  }
  void configure(const Config& c) override {
    path_ = c.get<std::string>("path");
    fps_ = c.get<double>("fps");
    start_ = c.get<std::int64_t>("start");
    count_ = c.get<std::int64_t>("count");
    step_ = c.get<std::int64_t>("step");
    const std::string color = c.get<std::string>("color");
    flags_ = color == "bgr" ? cv::IMREAD_COLOR : color == "grey" ? cv::IMREAD_GRAYSCALE : cv::IMREAD_ANYCOLOR;
  }
  void start() override {
    files_ = list_images(path_);  // throws naming the pattern when nothing matches
    next_ = static_cast<std::size_t>(start_);
    if (next_ >= files_.size())
      throw std::runtime_error("io.images: start = " + std::to_string(start_) + " but '" + path_ + "' names only " +
                               std::to_string(files_.size()) + " images");
    log_debug("io.images: " + std::to_string(files_.size()) + " images in " + path_);
  }
  bool produce(ProcessContext& ctx) override {
    if (next_ >= files_.size() || (count_ > 0 && emitted_ >= count_)) return false;
    const std::string& f = files_[next_];
    cv::Mat img = cv::imread(f, flags_);
    if (img.empty()) throw std::runtime_error("io.images: cannot read image " + f + " (not an image, or damaged)");
    const double stamp = static_cast<double>(next_) / fps_;
    ctx.set_frame(next_);
    ctx.set_stamp(stamp);
    ctx.out("image", msgs::Image{img, next_, stamp});
    next_ += static_cast<std::size_t>(step_);
    ++emitted_;
    return true;
  }

 private:
  std::string path_;
  double fps_ = 30;
  std::int64_t start_ = 0, count_ = 0, step_ = 1, emitted_ = 0;
  int flags_ = cv::IMREAD_ANYCOLOR;
  std::vector<std::string> files_;
  std::size_t next_ = 0;
};

class ImageWriterSink : public Stage {
 public:
  static StageSpec spec() {
    StageSpec s("io.image_writer", "Writes each image to its own file (format from the pattern's extension)");
    s.sink().input<msgs::Image>("image", "images to write");
    s.required<std::string>("directory", "output directory (created when missing)").path();
    s.param<std::string>("pattern", "frame_%06d.png", "file name with one %d / %0Nd conversion for the number");
    s.param<std::string>("number", "frame", "what goes into the file name: frame = the frame number, index = 0, 1, 2, ... in arrival order")
        .choices({"frame", "index"});
    s.param<bool>("overwrite", true, "replace existing files; false = fail at the first file that exists");
    return s;
  }
  void configure(const Config& c) override {
    dir_ = c.get<std::string>("directory");
    pattern_ = c.get<std::string>("pattern");
    validate_pattern(pattern_);
    if (pattern_.find('/') != std::string::npos) throw std::invalid_argument("pattern '" + pattern_ + "' must be a file name, not a path; put the folder in `directory`");
    by_index_ = c.get<std::string>("number") == "index";
    overwrite_ = c.get<bool>("overwrite");
  }
  void start() override {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (!fs::is_directory(dir_)) throw std::runtime_error("io.image_writer: cannot create directory " + dir_ + (ec ? ": " + ec.message() : ""));
  }
  void process(ProcessContext& ctx) override {
    const auto& img = ctx.in<msgs::Image>("image");
    const std::int64_t n = by_index_ ? index_ : static_cast<std::int64_t>(ctx.header().frame);
    const std::string file = (fs::path(dir_) / format_pattern(pattern_, n)).string();
    if (!overwrite_ && fs::exists(file)) throw std::runtime_error("io.image_writer: " + file + " exists (overwrite: false)");
    bool ok = false;
    try {
      ok = cv::imwrite(file, img.image);
    } catch (const cv::Exception& e) {
      throw std::runtime_error("io.image_writer: cannot write " + file + ": " + e.what());
    }
    if (!ok) throw std::runtime_error("io.image_writer: cannot write " + file + " (unknown extension, or the disk is full / not writable)");
    ++index_;
  }

 private:
  std::string dir_, pattern_;
  bool by_index_ = false, overwrite_ = true;
  std::int64_t index_ = 0;
};

}  // namespace

void register_images(PluginRegistrar& r) {
  r.stage<ImagesSource>();
  r.stage<ImageWriterSink>();
}

}  // namespace dichflow::io
