#include "dichflow/extremis/derive.hpp"

#include "splitmix64.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace dichflow::extremis {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

double parse_speed(const std::string& s, const std::string& item) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size() || !std::isfinite(v) || v < 0)
    throw ExtremisError("speed profile: '" + item + "': '" + s + "' is not a speed (a number >= 0, 1 = the teach's speed)");
  return v;
}

using detail::SplitMix64;

}  // namespace

SpeedProfile SpeedProfile::parse(const std::string& text) {
  SpeedProfile p;
  p.segments_.clear();
  std::stringstream ss(text);
  std::string raw;
  std::vector<std::string> items;
  while (std::getline(ss, raw, ',')) items.push_back(trim(raw));
  if (!items.empty() && items.back() == "cycle") {
    p.cycle_ = true;
    items.pop_back();
  }
  if (items.empty()) throw ExtremisError("speed profile '" + text + "': no segments");
  for (std::size_t i = 0; i < items.size(); ++i) {
    const std::string& item = items[i];
    Segment seg;
    std::string speeds = item;
    if (const auto colon = item.find(':'); colon != std::string::npos) {
      speeds = item.substr(0, colon);
      const std::string n = item.substr(colon + 1);
      std::size_t used = 0;
      long long frames = 0;
      try {
        frames = std::stoll(n, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != n.size() || frames <= 0)
        throw ExtremisError("speed profile: '" + item + "': '" + n + "' is not a number of repeat frames (> 0)");
      seg.frames = frames;
    } else if (i + 1 != items.size() || p.cycle_) {
      throw ExtremisError("speed profile: '" + item + "': only the last segment (and not in a cycle) may omit :FRAMES");
    }
    if (const auto dots = speeds.find(".."); dots != std::string::npos) {
      if (seg.frames == 0) throw ExtremisError("speed profile: '" + item + "': a ramp needs :FRAMES");
      seg.from = parse_speed(speeds.substr(0, dots), item);
      seg.to = parse_speed(speeds.substr(dots + 2), item);
    } else {
      seg.from = seg.to = parse_speed(speeds, item);
    }
    p.segments_.push_back(seg);
  }
  return p;
}

double SpeedProfile::speed(std::int64_t r) const {
  std::int64_t total = 0;
  for (const auto& s : segments_) total += s.frames;
  if (cycle_ && total > 0) r %= total;
  for (const auto& s : segments_) {
    if (s.frames == 0) return s.from;
    if (r < s.frames) return s.from + (s.to - s.from) * static_cast<double>(r) / static_cast<double>(s.frames);
    r -= s.frames;
  }
  return segments_.back().to;
}

int Drift::shift_at(std::int64_t r) const {
  double s = constant_px;
  if (amplitude_px != 0) s += amplitude_px * std::sin(2 * kPi * static_cast<double>(r) / period_frames);
  return static_cast<int>(std::lround(s));
}

ViewGeometry ViewGeometry::make(int source_width, int source_height, double crop_fraction, int downscale) {
  if (source_width <= 0 || source_height <= 0) throw ExtremisError("view geometry: empty source");
  if (!(crop_fraction > 0 && crop_fraction <= 1)) throw ExtremisError("view geometry: crop fraction " + std::to_string(crop_fraction) + " outside (0, 1]");
  if (downscale < 1) throw ExtremisError("view geometry: downscale " + std::to_string(downscale) + " < 1");
  ViewGeometry g;
  g.source_width = source_width;
  g.source_height = source_height;
  g.downscale = downscale;
  g.window_width = static_cast<int>(std::lround(crop_fraction * source_width)) / downscale * downscale;
  g.window_height = source_height / downscale * downscale;
  if (g.window_width < downscale || g.window_height < downscale) throw ExtremisError("view geometry: window smaller than one output pixel");
  // Centred, and on the downscale grid so that every shift moves the area cells by whole output pixels.
  g.centre_x0 = (source_width - g.window_width) / 2 / downscale * downscale;
  g.y0 = (source_height - g.window_height) / 2;
  return g;
}

cv::Rect ViewGeometry::window(int shift_px) const {
  const int x0 = centre_x0 - shift_px * downscale;
  if (x0 < 0 || x0 + window_width > source_width) {
    char msg[200];
    std::snprintf(msg, sizeof msg, "view: a shift of %d px moves the %d px window out of the %d px source (at most %d px here; "
                  "use a smaller crop fraction)", shift_px, window_width, source_width, max_shift_px());
    throw ExtremisError(msg);
  }
  return {x0, y0, window_width, window_height};
}

cv::Mat render_view(const cv::Mat& source, const ViewGeometry& g, int shift_px) {
  if (source.cols != g.source_width || source.rows != g.source_height)
    throw ExtremisError("render_view: source frame " + std::to_string(source.cols) + "x" + std::to_string(source.rows) +
                        ", geometry made for " + std::to_string(g.source_width) + "x" + std::to_string(g.source_height));
  const cv::Mat crop = source(g.window(shift_px));
  if (g.downscale == 1) return crop.clone();
  cv::Mat out;
  // An integer factor: INTER_AREA averages whole downscale x downscale cells, so shifted windows give the
  // same cells moved by whole pixels.
  cv::resize(crop, out, cv::Size(g.out_width(), g.out_height()), 0, 0, cv::INTER_AREA);
  return out;
}

RepeatPlan::RepeatPlan(SpeedProfile speed, Drift drift, int base_step, double start_teach_frame)
    : speed_(std::move(speed)), drift_(drift), base_step_(base_step), position_(start_teach_frame * base_step) {
  if (base_step < 1) throw ExtremisError("repeat plan: base step " + std::to_string(base_step) + " < 1");
  if (!(start_teach_frame >= 0)) throw ExtremisError("repeat plan: start " + std::to_string(start_teach_frame) + " < 0");
  if (!(drift.period_frames > 0)) throw ExtremisError("repeat plan: weave period must be > 0");
}

RepeatFrame RepeatPlan::next() {
  RepeatFrame f;
  f.repeat_frame = next_frame_;
  f.source_frame = static_cast<std::int64_t>(std::floor(position_ + 0.5));
  f.teach_frame = static_cast<double>(f.source_frame) / base_step_;
  f.shift_px = drift_.shift_at(next_frame_);
  f.speed = speed_.speed(next_frame_);
  position_ += base_step_ * f.speed;
  ++next_frame_;
  return f;
}

void add_sensor_noise(cv::Mat& image, double sd, std::uint64_t seed, std::int64_t frame) {
  if (!(sd >= 0)) throw ExtremisError("sensor noise: sd " + std::to_string(sd) + " < 0");
  if (sd == 0) return;
  if (image.depth() != CV_8U) throw ExtremisError("sensor noise: 8-bit images only");
  SplitMix64 mix{seed ^ (static_cast<std::uint64_t>(frame) * 0xD1B54A32D192ED03ull)};
  SplitMix64 rng{mix.next()};
  // u1 + u2 - 1 (two uniforms on [0, 1)) has variance 1/6: scale by sd * sqrt(6).
  const double scale = sd * std::sqrt(6.0) / 4294967296.0;
  for (int y = 0; y < image.rows; ++y) {
    std::uint8_t* p = image.ptr<std::uint8_t>(y);
    const int n = image.cols * image.channels();
    for (int x = 0; x < n; ++x) {
      const std::uint64_t r = rng.next();
      const double u = static_cast<double>(r >> 32) + static_cast<double>(r & 0xFFFFFFFFu) - 4294967295.0;
      p[x] = cv::saturate_cast<std::uint8_t>(std::lround(p[x] + u * scale));
    }
  }
}

std::string ground_truth_header() { return "teach_frame,repeat_frame,shift_px,image_width,source_frame,speed"; }

std::string ground_truth_row(const RepeatFrame& f, int image_width) {
  char buf[160];
  // teach_frame is a multiple of 1/base_step: %.10g prints it exactly enough for any base step that matters.
  std::snprintf(buf, sizeof buf, "%.10g,%lld,%d,%d,%lld,%.6g", f.teach_frame, static_cast<long long>(f.repeat_frame), f.shift_px,
                image_width, static_cast<long long>(f.source_frame), f.speed);
  return buf;
}

}  // namespace dichflow::extremis
