#include "dichflow/groundtruth/groundtruth.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>

#include <dichflow/csv.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace dichflow::groundtruth {

Key normalise_key(int code) {
  if (code < 0) return Key::None;
  // Win32 back end: virtual-key code in bits 16..23, low word zero.
  if ((code & 0xFFFF) == 0) {
    switch (code >> 16) {
      case 0x21: return Key::PageUp;    // VK_PRIOR
      case 0x22: return Key::PageDown;  // VK_NEXT
      case 0x25: return Key::Left;      // VK_LEFT  -> 2424832
      case 0x26: return Key::Up;        // VK_UP    -> 2490368
      case 0x27: return Key::Right;     // VK_RIGHT -> 2555904
      case 0x28: return Key::Down;      // VK_DOWN  -> 2621440
      default: return Key::None;
    }
  }
  // GTK puts the modifier state above bit 16 (NumLock on is common); the key itself is the low word.
  const int key = code & 0xFFFF;
  switch (key) {
    case 0xFF52: case 0xFF97: case 63232: return Key::Up;      // XK_Up, XK_KP_Up, NSUpArrowFunctionKey
    case 0xFF54: case 0xFF99: case 63233: return Key::Down;
    case 0xFF51: case 0xFF96: case 63234: return Key::Left;
    case 0xFF53: case 0xFF98: case 63235: return Key::Right;
    case 0xFF55: case 0xFF9A: case 63276: return Key::PageUp;  // XK_Prior, XK_KP_Prior, NSPageUpFunctionKey
    case 0xFF56: case 0xFF9B: case 63277: return Key::PageDown;
    case 0xFF0D: case 0xFF8D: case 10: case 13: return Key::Enter;  // XK_Return (Qt), XK_KP_Enter
    case 0xFF1B: case 27: return Key::Quit;                          // XK_Escape (Qt), ESC
    case 'w': return Key::Up;
    case 's': return Key::Down;
    case 'W': return Key::PageUp;
    case 'S': return Key::PageDown;
    case 'a': return Key::Left;
    case 'd': return Key::Right;
    case 'A': return Key::FastLeft;
    case 'D': return Key::FastRight;
    case 'n': case 'N': case ' ': return Key::Skip;
    case 'q': case 'Q': return Key::Quit;
    default: return Key::None;
  }
}

namespace {

cv::Mat to_bgr8(const cv::Mat& image) {
  cv::Mat out = image;
  if (out.depth() != CV_8U) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(out.reshape(1), &lo, &hi);
    out.convertTo(out, CV_MAKETYPE(CV_8U, out.channels()), hi > lo ? 255.0 / (hi - lo) : 1.0,
                  hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
  }
  if (out.channels() == 1) cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  else if (out.channels() == 4) cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  return out;
}

cv::Mat fetch(const FrameSource& source, std::size_t index, const char* which) {
  cv::Mat frame = source.frame(index);
  if (frame.empty()) {
    throw GroundTruthError(std::string(which) + " frame " + std::to_string(index) + " is empty");
  }
  return frame;
}

}  // namespace

Session::Session(FrameSource teach, FrameSource repeat, SessionOptions options, Sink sink)
    : teach_(std::move(teach)), repeat_(std::move(repeat)), options_(options), sink_(std::move(sink)) {
  if (options_.tau == 0) throw GroundTruthError("Session: tau must be at least 1");
  if (options_.shift_step_px <= 0) throw GroundTruthError("Session: shift_step_px must be positive");
  if (!teach_.frame || !repeat_.frame) throw GroundTruthError("Session: both frame sources need a frame callback");
  if (other_source().size == 0) throw GroundTruthError("Session: the record to choose frames from is empty");
  anchor_ = options_.first_anchor;
  other_ = std::min(options_.first_other, other_source().size - 1);
  if (anchor_ >= anchor_source().size) {
    finished_ = true;
    return;
  }
  width_ = fetch(anchor_source(), anchor_, "anchor").cols;
}

void Session::move_other(long delta) {
  const long last = static_cast<long>(other_source().size) - 1;
  other_ = static_cast<std::size_t>(std::clamp(static_cast<long>(other_) + delta, 0L, last));
}

Match Session::current_match() const {
  Match m;
  // The overlay slides the other image by slide_; aligned content means the repeat content sits at
  // -slide_ from the teach content when the repeat image is the one slid, +slide_ otherwise.
  const std::size_t teach = options_.anchor_is_teach ? anchor_ : other_;
  const std::size_t repeat = options_.anchor_is_teach ? other_ : anchor_;
  auto number = [](const FrameSource& src, std::size_t i) { return src.number ? src.number(i) : static_cast<std::int64_t>(i); };
  m.teach_frame = number(teach_, teach);
  m.repeat_frame = number(repeat_, repeat);
  m.shift_px = options_.anchor_is_teach ? -slide_ : slide_;
  m.image_width = width_;
  return m;
}

bool Session::handle(Key key) {
  if (finished_) return false;
  const int step = options_.shift_step_px;
  const int limit = std::max(0, width_ - 1);
  switch (key) {
    case Key::None: break;
    case Key::Up: move_other(1); break;
    case Key::Down: move_other(-1); break;
    case Key::PageUp: move_other(10); break;
    case Key::PageDown: move_other(-10); break;
    case Key::Left: slide_ = std::max(-limit, slide_ - step); break;
    case Key::Right: slide_ = std::min(limit, slide_ + step); break;
    case Key::FastLeft: slide_ = std::max(-limit, slide_ - 10 * step); break;
    case Key::FastRight: slide_ = std::min(limit, slide_ + 10 * step); break;
    case Key::Enter:
    case Key::Skip:
      if (key == Key::Enter) {
        if (sink_) sink_(current_match());
        ++recorded_;
      }
      // The candidate and the slide stay: the next anchor's match is usually close to this one.
      anchor_ += options_.tau;
      if (anchor_ >= anchor_source().size) finished_ = true;
      break;
    case Key::Quit: finished_ = true; break;
  }
  return !finished_;
}

cv::Mat Session::compose() const {
  if (finished_) {
    cv::Mat done(120, std::max(width_, 320), CV_8UC3, cv::Scalar(40, 40, 40));
    cv::putText(done, "done: " + std::to_string(recorded_) + " matches recorded", {10, 60}, cv::FONT_HERSHEY_SIMPLEX,
                0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    return done;
  }
  const cv::Mat base = to_bgr8(fetch(anchor_source(), anchor_, "anchor"));
  const cv::Mat other = to_bgr8(fetch(other_source(), other_, "other"));
  if (other.size() != base.size()) {
    throw GroundTruthError("Session: frames differ in size (" + std::to_string(base.cols) + "x" +
                           std::to_string(base.rows) + " vs " + std::to_string(other.cols) + "x" +
                           std::to_string(other.rows) + ")");
  }
  cv::Mat view = base.clone();
  const int w = base.cols;
  const int d = slide_;
  const int x0 = std::max(0, d), x1 = std::min(w, w + d);  // overlap of the slid image in view coordinates
  if (x1 > x0) {
    const cv::Rect dst(x0, 0, x1 - x0, base.rows);
    const cv::Rect src(x0 - d, 0, x1 - x0, base.rows);
    cv::addWeighted(base(dst), 1.0 - options_.overlay_alpha, other(src), options_.overlay_alpha, 0.0, view(dst));
  }
  if (!options_.legend) return view;

  const Match m = current_match();
  const std::string anchor_name = options_.anchor_is_teach ? "teach" : "repeat";
  const std::string other_name = options_.anchor_is_teach ? "repeat" : "teach";
  const std::vector<std::string> lines = {
      anchor_name + " " + std::to_string(anchor_) + "/" + std::to_string(anchor_source().size - 1) + "   " +
          other_name + " " + std::to_string(other_) + "/" + std::to_string(other_source().size - 1) + "   slide " +
          std::to_string(slide_) + " px (shift " + std::to_string(m.shift_px) + ")   recorded " +
          std::to_string(recorded_),
      "UP/DOWN (w/s): " + other_name + " frame +-1   PGUP/PGDN (W/S): +-10",
      "LEFT/RIGHT (a/d): slide +-" + std::to_string(options_.shift_step_px) + " px   A/D: +-" +
          std::to_string(10 * options_.shift_step_px),
      "ENTER: record   N/SPACE: skip   Q/ESC: quit"};
  const double scale = 0.42;
  const int line_h = 17;
  cv::Mat strip(line_h * static_cast<int>(lines.size()) + 8, w, CV_8UC3, cv::Scalar(30, 30, 30));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    cv::putText(strip, lines[i], {6, 16 + line_h * static_cast<int>(i)}, cv::FONT_HERSHEY_SIMPLEX, scale,
                i == 0 ? cv::Scalar(120, 230, 255) : cv::Scalar(235, 235, 235), 1, cv::LINE_AA);
  }
  cv::Mat out;
  cv::vconcat(view, strip, out);
  return out;
}

struct MatchWriter::Impl {
  std::string path;
  std::ofstream file;
  std::ostream* console = nullptr;
};

MatchWriter::MatchWriter(const std::string& path, std::ostream* console) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->console = console;
  bool has_header = false;
  {
    std::ifstream in(path);
    std::string first;
    if (in && std::getline(in, first)) {
      if (!first.empty() && first.back() == '\r') first.pop_back();
      if (first != kGroundTruthHeader) {
        throw GroundTruthError("MatchWriter: '" + path + "' exists with header '" + first + "', expected '" +
                               kGroundTruthHeader + "'; refusing to append");
      }
      has_header = true;
    }
  }
  impl_->file.open(path, std::ios::app);
  if (!impl_->file) throw GroundTruthError("MatchWriter: cannot open '" + path + "' for writing");
  if (!has_header) impl_->file << kGroundTruthHeader << '\n' << std::flush;
}

MatchWriter::~MatchWriter() = default;
MatchWriter::MatchWriter(MatchWriter&&) noexcept = default;
MatchWriter& MatchWriter::operator=(MatchWriter&&) noexcept = default;

void MatchWriter::write(const Match& m) {
  // Flushed line by line: a session interrupted at any point keeps every match made so far.
  impl_->file << m.teach_frame << ',' << m.repeat_frame << ',' << m.shift_px << ',' << m.image_width << '\n'
              << std::flush;
  if (!impl_->file) throw GroundTruthError("MatchWriter: write to '" + impl_->path + "' failed");
  if (impl_->console != nullptr) {
    *impl_->console << "match: teach " << m.teach_frame << "  repeat " << m.repeat_frame << "  shift " << m.shift_px
                    << " px (image width " << m.image_width << ")\n"
                    << std::flush;
  }
}

Session::Sink MatchWriter::sink() {
  return [this](const Match& m) { write(m); };
}

std::vector<Match> read_ground_truth(const std::string& path) {
  // A FIFO would block here for ever and a device never ends: only regular files, of a size a CSV of matches
  // can have (a line per repeat frame: 256 MB is millions).
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw GroundTruthError("read_ground_truth: '" + path + "' is not a regular file (a directory, FIFO or device)");
  if (std::filesystem::exists(st) && std::filesystem::file_size(path, ec) > (256u << 20))
    throw GroundTruthError("read_ground_truth: '" + path + "' has " + std::to_string(std::filesystem::file_size(path, ec)) +
                           " bytes, more than a ground-truth CSV has (256 MB): is it the right file?");
  std::ifstream in(path);
  if (!in) throw GroundTruthError("read_ground_truth: cannot open '" + path + "'");
  csv::Reader table(in, path);
  std::vector<std::string> fields;
  std::vector<Match> matches;
  try {
    if (!table.next(fields)) throw GroundTruthError("read_ground_truth: '" + path + "' is empty");
    if (csv::join(fields) != kGroundTruthHeader) {
      throw GroundTruthError("read_ground_truth: '" + path + "' line " + std::to_string(table.line()) + " is '" + csv::join(fields) +
                             "', expected '" + kGroundTruthHeader + "'");
    }
    while (table.next(fields)) {
      std::int64_t values[4] = {};
      bool ok = fields.size() == 4;
      for (std::size_t i = 0; i < 4 && ok; ++i) {
        const std::string& f = fields[i];
        const auto r = std::from_chars(f.data(), f.data() + f.size(), values[i]);
        ok = r.ec == std::errc() && r.ptr == f.data() + f.size();
      }
      const std::string where = "read_ground_truth: '" + path + "' line " + std::to_string(table.line());
      if (!ok) throw GroundTruthError(where + ": expected 4 integers, got '" + csv::join(fields) + "'");
      if (values[0] < 0 || values[1] < 0) throw GroundTruthError(where + ": negative frame index");
      if (values[3] <= 0) throw GroundTruthError(where + ": image_width must be positive");
      matches.push_back({values[0], values[1], static_cast<int>(values[2]), static_cast<int>(values[3])});
    }
  } catch (const csv::ParseError& e) {
    throw GroundTruthError(std::string("read_ground_truth: ") + e.what());
  }
  return matches;
}

}  // namespace dichflow::groundtruth
