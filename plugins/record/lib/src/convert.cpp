#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include <glob.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "dichflow/record/convert.hpp"

namespace dichflow::record {

namespace fs = std::filesystem;

namespace {

// "img2.png" < "img10.png": digit runs compare by value, everything else byte-wise.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      std::size_t is = i, js = j;  // skip leading zeros for the value comparison
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      if (ie - i != je - j) return ie - i < je - j;  // "01" vs "1": fewer zeros first, for a total order
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

bool has_image_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp"}) {
    if (ext == e) return true;
  }
  return false;
}

}  // namespace

std::vector<std::string> list_images(const std::string& dir_or_glob) {
  std::vector<std::string> files;
  std::error_code ec;
  if (fs::is_directory(dir_or_glob, ec)) {
    for (const auto& entry : fs::directory_iterator(dir_or_glob)) {
      if (entry.is_regular_file() && has_image_extension(entry.path())) files.push_back(entry.path().string());
    }
  } else {
    glob_t g{};
    const int rc = ::glob(dir_or_glob.c_str(), 0, nullptr, &g);
    if (rc == 0) {
      for (std::size_t i = 0; i < g.gl_pathc; ++i) {
        if (fs::is_regular_file(g.gl_pathv[i], ec)) files.emplace_back(g.gl_pathv[i]);
      }
    }
    globfree(&g);
  }
  std::sort(files.begin(), files.end(), natural_less);
  return files;
}

std::size_t import_images(const std::string& dir_or_glob, const std::string& record_dir,
                          const ImportOptions& options) {
  if (!(options.fps > 0.0)) {
    throw RecordError(ErrorKind::BadInput, "import_images: fps must be > 0 (images carry no timing)");
  }
  const auto files = list_images(dir_or_glob);
  if (files.empty()) throw RecordError(ErrorKind::BadInput, "import_images: no images found at '" + dir_or_glob + "'");
  Metadata meta = options.meta;
  meta.fps = options.fps;
  Writer writer = Writer::create(record_dir, meta, options.writer);
  for (const auto& file : files) {
    if (options.max_frames > 0 && writer.size() >= options.max_frames) break;
    const cv::Mat image = cv::imread(file, cv::IMREAD_UNCHANGED);
    if (image.empty()) throw RecordError(ErrorKind::BadInput, "import_images: cannot decode '" + file + "'");
    FrameRow row;
    row.frame_number = static_cast<std::int64_t>(writer.size());
    row.timestamp = static_cast<double>(row.frame_number) / options.fps;
    try {
      writer.append(image, row);
    } catch (const RecordError& e) {
      throw RecordError(e.kind(), "import_images: '" + file + "': " + e.what());
    }
  }
  writer.close();
  return writer.size();
}

std::size_t import_video(const std::string& video_path, const std::string& record_dir,
                         const ImportOptions& options) {
  if (!fs::exists(video_path)) throw RecordError(ErrorKind::BadInput, "import_video: '" + video_path + "' does not exist");
  cv::VideoCapture capture(video_path, cv::CAP_FFMPEG);
  if (!capture.isOpened()) capture.open(video_path, cv::CAP_ANY);
  if (!capture.isOpened()) throw RecordError(ErrorKind::BadInput, "import_video: cannot open '" + video_path + "'");
  double fps = options.fps > 0.0 ? options.fps : capture.get(cv::CAP_PROP_FPS);
  if (!(fps > 0.0) || !std::isfinite(fps)) fps = 0.0;
  Metadata meta = options.meta;
  meta.fps = fps;
  Writer writer = Writer::create(record_dir, meta, options.writer);
  cv::Mat image;
  while (options.max_frames == 0 || writer.size() < options.max_frames) {
    if (!capture.read(image) || image.empty()) break;
    FrameRow row;
    row.frame_number = static_cast<std::int64_t>(writer.size());
    row.timestamp = fps > 0.0 ? static_cast<double>(row.frame_number) / fps : kUnknown;
    writer.append(image, row);
  }
  writer.close();
  return writer.size();
}

std::size_t export_video(const std::string& record_dir, const std::string& video_path,
                         const ExportOptions& options) {
  if (options.fourcc.size() != 4) throw RecordError(ErrorKind::BadInput, "export_video: fourcc must have 4 characters");
  const Reader reader = Reader::open(record_dir);
  if (reader.size() == 0) throw RecordError(ErrorKind::BadInput, "export_video: record '" + record_dir + "' has no frames");
  double fps = options.fps > 0.0 ? options.fps : reader.metadata().fps;
  if (!(fps > 0.0)) fps = 30.0;
  cv::Mat frame = reader.frame(0);
  if (frame.depth() != CV_8U) {
    throw RecordError(ErrorKind::BadInput, "export_video: only 8-bit records can be exported");
  }
  const bool colour = frame.channels() != 1;
  const int fourcc = cv::VideoWriter::fourcc(options.fourcc[0], options.fourcc[1], options.fourcc[2], options.fourcc[3]);
  cv::VideoWriter writer(video_path, cv::CAP_FFMPEG, fourcc, fps, frame.size(), colour);
  if (!writer.isOpened()) writer.open(video_path, fourcc, fps, frame.size(), colour);
  if (!writer.isOpened()) throw RecordError(ErrorKind::Io, "export_video: cannot open '" + video_path + "' for writing");
  cv::Mat bgr;
  for (std::size_t i = 0; i < reader.size(); ++i) {
    reader.frame(i, frame);
    if (frame.channels() == 4) {
      cv::Mat channels[4];
      cv::split(frame, channels);
      cv::merge(channels, 3, bgr);
      writer.write(bgr);
    } else {
      writer.write(frame);
    }
  }
  writer.release();
  return reader.size();
}

}  // namespace dichflow::record
