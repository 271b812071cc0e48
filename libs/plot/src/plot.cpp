#include "dichflow/plot/plot.hpp"

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <png.h>
#include <opencv2/imgproc.hpp>

namespace dichflow::plot {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kBlack{0, 0, 0};
const cv::Scalar kWhite{255, 255, 255};
const cv::Scalar kGrid{225, 225, 225};
const cv::Scalar kZero{150, 150, 150};

bool finite(const cv::Point2d& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
  // Empty -> [0, 1]; a single value -> +-0.5 around it.
  void settle(double fallback_lo = 0, double fallback_hi = 1) {
    if (!valid()) {
      lo = fallback_lo;
      hi = fallback_hi;
    } else if (hi - lo < 1e-12) {
      lo -= 0.5;
      hi += 0.5;
    }
  }
};

std::string tick_text(double value, double step) {
  int decimals = 0;
  if (step > 0 && step < 1) decimals = std::min(6, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  if (std::abs(value) < step * 1e-6) value = 0;  // no "-0"
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  return buf;
}

double tick_step(const std::vector<double>& ticks) { return ticks.size() > 1 ? ticks[1] - ticks[0] : 1.0; }

void put_text(cv::Mat& image, const std::string& text, cv::Point anchor, double scale, int align_x, int align_y,
              const cv::Scalar& colour = kBlack) {
  // align_x: -1 left, 0 centre, 1 right of anchor; align_y: -1 top, 0 middle, 1 bottom (baseline).
  if (text.empty()) return;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  int x = anchor.x - (align_x == 0 ? size.width / 2 : align_x > 0 ? size.width : 0);
  int y = anchor.y + (align_y == 0 ? size.height / 2 : align_y < 0 ? size.height : 0);
  cv::putText(image, text, cv::Point(x, y), kFont, scale, colour, 1, cv::LINE_AA);
}

// Vertical text (reading bottom-up) centred on anchor.
void put_vertical_text(cv::Mat& image, const std::string& text, cv::Point centre, double scale) {
  if (text.empty()) return;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  cv::Mat strip(size.height + baseline + 4, size.width + 4, CV_8UC3, kWhite);
  cv::putText(strip, text, cv::Point(2, size.height + 2), kFont, scale, kBlack, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  cv::Rect target(centre.x - rotated.cols / 2, centre.y - rotated.rows / 2, rotated.cols, rotated.rows);
  const cv::Rect clipped = target & cv::Rect(0, 0, image.cols, image.rows);
  if (clipped.area() == 0) return;
  rotated(cv::Rect(clipped.x - target.x, clipped.y - target.y, clipped.width, clipped.height))
      .copyTo(image(clipped));
}

struct AxisOptions {
  std::string x_label, y_label;
  bool x_tick_labels = true;
  bool grid = false;
  double font_scale = 0.45;
  const std::vector<double>* x_ticks = nullptr;  // override (e.g. equal-scale path grid)
  const std::vector<double>* y_ticks = nullptr;
  const std::vector<std::string>* x_tick_names = nullptr;  // one per x tick, instead of its number (categories)
};

void draw_axes(cv::Mat& image, const Axes& axes, const AxisOptions& o) {
  const std::vector<double> xt = o.x_ticks ? *o.x_ticks : nice_ticks(axes.x_min, axes.x_max);
  const std::vector<double> yt = o.y_ticks ? *o.y_ticks : nice_ticks(axes.y_min, axes.y_max, 5);
  const cv::Rect& a = axes.area;
  if (o.grid) {
    for (double t : xt) {
      const int x = cvRound(axes.px(t));
      cv::line(image, {x, a.y}, {x, a.y + a.height - 1}, kGrid, 1);
    }
    for (double t : yt) {
      const int y = cvRound(axes.py(t));
      cv::line(image, {a.x, y}, {a.x + a.width - 1, y}, kGrid, 1);
    }
  }
  const double xs = tick_step(xt), ys = tick_step(yt);
  for (std::size_t i = 0; i < xt.size(); ++i) {
    const int x = cvRound(axes.px(xt[i]));
    cv::line(image, {x, a.y + a.height}, {x, a.y + a.height + 5}, kBlack, 1);
    const std::string text = o.x_tick_names && i < o.x_tick_names->size() ? (*o.x_tick_names)[i] : tick_text(xt[i], xs);
    if (o.x_tick_labels) put_text(image, text, {x, a.y + a.height + 8}, o.font_scale, 0, -1);
  }
  for (double t : yt) {
    const int y = cvRound(axes.py(t));
    cv::line(image, {a.x - 5, y}, {a.x - 1, y}, kBlack, 1);
    put_text(image, tick_text(t, ys), {a.x - 8, y}, o.font_scale, 1, 0);
  }
  cv::rectangle(image, cv::Rect(a.x - 1, a.y - 1, a.width + 2, a.height + 2), kBlack, 1);
  if (!o.x_label.empty()) {
    put_text(image, o.x_label, {a.x + a.width / 2, a.y + a.height + (o.x_tick_labels ? 28 : 8)}, o.font_scale * 1.1, 0,
             -1);
  }
  if (!o.y_label.empty()) put_vertical_text(image, o.y_label, {std::max(10, a.x - 62), a.y + a.height / 2}, o.font_scale * 1.1);
}

void draw_title(cv::Mat& image, const std::string& title, double scale) {
  put_text(image, title, {image.cols / 2, 8}, scale * 1.3, 0, -1);
}

double min_spacing(std::vector<double> xs) {
  std::sort(xs.begin(), xs.end());
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < xs.size(); ++i) {
    const double d = xs[i] - xs[i - 1];
    if (d > 1e-12) best = std::min(best, d);
  }
  return std::isfinite(best) ? best : 1.0;
}

// Value at x of a polyline read as a function of x (points sorted by x within each NaN-free segment).
bool interpolate(const Polyline& line, double x, double& y) {
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const auto& a = line[i];
    const auto& b = line[i + 1];
    if (!finite(a) || !finite(b)) continue;
    const double lo = std::min(a.x, b.x), hi = std::max(a.x, b.x);
    if (x < lo || x > hi) continue;
    y = b.x == a.x ? a.y : a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
    return true;
  }
  if (line.size() == 1 && finite(line[0]) && line[0].x == x) {
    y = line[0].y;
    return true;
  }
  return false;
}

const cv::Scalar kPalette[] = {{180, 100, 30}, {30, 30, 210}, {40, 150, 40}, {150, 50, 150},
                               {20, 140, 230}, {130, 130, 0}, {90, 90, 90}};

void draw_legend(cv::Mat& image, const Axes& axes, const std::vector<std::string>& names,
                 const std::vector<cv::Scalar>& colours, const std::vector<bool>& dashed, const Style& style,
                 Corner corner) {
  if (names.empty()) return;
  int width = 0;
  for (const auto& n : names) {
    int baseline = 0;
    width = std::max(width, cv::getTextSize(n, kFont, style.font_scale, 1, &baseline).width);
  }
  const int row = 20;
  const int box_w = width + 54, box_h = row * static_cast<int>(names.size()) + 8;
  const bool right = corner == Corner::TopRight || corner == Corner::BottomRight;
  const bool bottom = corner == Corner::BottomLeft || corner == Corner::BottomRight;
  const cv::Rect box(right ? axes.area.x + axes.area.width - box_w - 8 : axes.area.x + 8,
                     bottom ? axes.area.y + axes.area.height - box_h - 8 : axes.area.y + 8, box_w, box_h);
  cv::rectangle(image, box, kWhite, cv::FILLED);
  cv::rectangle(image, box, kBlack, 1);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int y = box.y + 4 + row * static_cast<int>(i) + row / 2;
    const cv::Point2d p0(box.x + 6, y), p1(box.x + 40, y);
    if (dashed[i]) {
      double phase = 0;
      draw_dashed_line(image, p0, p1, colours[i], style.line_thickness, style.dash_length, style.gap_length, phase);
    } else {
      cv::line(image, p0, p1, colours[i], style.line_thickness, cv::LINE_8);
    }
    put_text(image, names[i], {box.x + 46, y}, style.font_scale, -1, 0);
  }
}

}  // namespace

double Axes::px(double x) const {
  const double span = x_max - x_min;
  return area.x + (span != 0 ? (x - x_min) / span : 0.5) * (area.width - 1);
}
double Axes::py(double y) const {
  const double span = y_max - y_min;
  return area.y + (span != 0 ? (y_max - y) / span : 0.5) * (area.height - 1);
}
cv::Point2d Axes::to_pixel(double x, double y) const { return {px(x), py(y)}; }

std::vector<double> nice_ticks(double lo, double hi, int target_count) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi < lo) return ticks;
  if (hi - lo < 1e-12) return {lo};
  const double raw = (hi - lo) / std::max(1, target_count);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double t = first; t <= hi + step * 1e-9; t += step) ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return ticks;
}

void draw_dashed_line(cv::Mat& image, cv::Point2d p0, cv::Point2d p1, const cv::Scalar& colour, int thickness,
                      int dash_length, int gap_length, double& phase) {
  const double period = std::max(1, dash_length) + std::max(0, gap_length);
  const double dash = std::max(1, dash_length);
  const cv::Point2d d = p1 - p0;
  const double length = std::hypot(d.x, d.y);
  if (!(length > 0)) return;
  const cv::Point2d unit = d / length;
  double s = 0;
  while (s < length) {
    const double in_period = std::fmod(phase + s, period);
    if (in_period < dash) {
      const double end = std::min(length, s + (dash - in_period));
      const cv::Point a = p0 + unit * s;
      const cv::Point b = p0 + unit * end;
      cv::line(image, a, b, colour, thickness, cv::LINE_8);
      s = end;
    } else {
      s += period - in_period;
    }
  }
  phase = std::fmod(phase + length, period);
}

void draw_polyline(cv::Mat& image, const Axes& axes, const Polyline& points, const cv::Scalar& colour, int thickness,
                   bool dashed, int dash_length, int gap_length) {
  // Drawn into the plot area only, so lines outside the data range are clipped at the frame.
  cv::Mat roi = image(axes.area);
  const cv::Point2d offset(axes.area.x, axes.area.y);
  double phase = 0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    if (!finite(points[i]) || !finite(points[i + 1])) {
      phase = 0;
      continue;
    }
    const cv::Point2d a = axes.to_pixel(points[i].x, points[i].y) - offset;
    const cv::Point2d b = axes.to_pixel(points[i + 1].x, points[i + 1].y) - offset;
    if (dashed) {
      draw_dashed_line(roi, a, b, colour, thickness, dash_length, gap_length, phase);
    } else {
      cv::line(roi, cv::Point(cvRound(a.x), cvRound(a.y)), cv::Point(cvRound(b.x), cvRound(b.y)), colour, thickness,
               cv::LINE_8);
    }
  }
  // Isolated points (NaN on both sides) would vanish otherwise.
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool prev = i > 0 && finite(points[i - 1]);
    const bool next = i + 1 < points.size() && finite(points[i + 1]);
    if (finite(points[i]) && !prev && !next) {
      const cv::Point2d p = axes.to_pixel(points[i].x, points[i].y) - offset;
      cv::circle(roi, cv::Point(cvRound(p.x), cvRound(p.y)), std::max(1, thickness), colour, cv::FILLED);
    }
  }
}

Polyline pairing_error(const Polyline& estimate, const Polyline& ground_truth) {
  Polyline error;
  for (const auto& p : estimate) {
    double truth = 0;
    if (!finite(p) || !interpolate(ground_truth, p.x, truth)) {
      if (!error.empty() && finite(error.back())) error.emplace_back(NAN, NAN);  // break the line over gaps
      continue;
    }
    error.emplace_back(p.x, p.y - truth);
  }
  return error;
}

MapPlot similarity_map_defaults() { return MapPlot{}; }

MapPlot shift_map_defaults() {
  MapPlot plot;
  plot.y_label = "shift (pixels)";
  plot.error_label = "shift error";
  return plot;
}

Figure render_map(const MapPlot& plot) {
  const Style& style = plot.style;
  const bool with_error = plot.error_height > 0;
  const int left = 90, right = 20;
  const int top = plot.title.empty() ? 14 : 40;
  const int gap = 16;
  const int bottom = 56;
  const int width = std::max(plot.width, left + right + 20);
  const int height = top + plot.map_height + (with_error ? gap + plot.error_height : 0) + bottom;
  Figure fig;
  fig.image = cv::Mat(height, width, CV_8UC3, kWhite);

  std::vector<double> xs;
  for (const auto& c : plot.columns) if (std::isfinite(c.x)) xs.push_back(c.x);
  const double cell_w = min_spacing(xs);
  Range xr, yr;
  for (const auto& c : plot.columns) {
    if (!std::isfinite(c.x) || c.values.empty()) continue;
    xr.add(c.x - cell_w / 2);
    xr.add(c.x + cell_w / 2);
    yr.add(c.first_y - c.step / 2);
    yr.add(c.first_y + c.step * (static_cast<double>(c.values.size()) - 0.5));
  }
  for (const Polyline* line : {&plot.estimate, &plot.ground_truth}) {
    for (const auto& p : *line) {
      if (!finite(p)) continue;
      xr.add(p.x);
      yr.add(p.y);
    }
  }
  xr.settle();
  yr.settle();
  Axes& main = fig.main;
  main.area = cv::Rect(left, top, width - left - right, plot.map_height);
  main.x_min = std::isfinite(plot.x_min) ? plot.x_min : xr.lo;
  main.x_max = std::isfinite(plot.x_max) ? plot.x_max : xr.hi;
  main.y_min = std::isfinite(plot.y_min) ? plot.y_min : yr.lo;
  main.y_max = std::isfinite(plot.y_max) ? plot.y_max : yr.hi;

  // Grey cells. Blank (no value) stays white; values span 245 (lowest) .. 30 (highest) when higher_is_darker.
  Range global;
  for (const auto& c : plot.columns) for (double v : c.values) global.add(v);
  cv::Mat roi = fig.image(main.area);
  const cv::Point2d offset(main.area.x, main.area.y);
  for (const auto& c : plot.columns) {
    if (!std::isfinite(c.x)) continue;
    Range r = global;
    if (plot.normalisation == Normalisation::PerColumn) {
      r = Range{};
      for (double v : c.values) r.add(v);
    }
    if (!r.valid()) continue;
    const double span = r.hi - r.lo;
    const int x0 = cvRound(main.px(c.x - cell_w / 2) - offset.x);
    const int x1 = std::max(x0 + 1, cvRound(main.px(c.x + cell_w / 2) - offset.x));
    for (std::size_t k = 0; k < c.values.size(); ++k) {
      const double v = c.values[k];
      if (!std::isfinite(v)) continue;
      double t = span > 0 ? (v - r.lo) / span : 1.0;
      if (!plot.higher_is_darker) t = 1.0 - t;
      const double grey = 245.0 - 215.0 * t;
      const double y = c.first_y + c.step * static_cast<double>(k);
      const int y0 = cvRound(main.py(y + c.step / 2) - offset.y);
      const int y1 = std::max(y0 + 1, cvRound(main.py(y - c.step / 2) - offset.y));
      const cv::Rect cell = cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, roi.cols, roi.rows);
      if (cell.area() > 0) roi(cell).setTo(cv::Scalar(grey, grey, grey));
    }
  }
  draw_polyline(fig.image, main, plot.ground_truth, style.truth_colour, style.line_thickness, true, style.dash_length,
                style.gap_length);
  draw_polyline(fig.image, main, plot.estimate, style.estimate_colour, style.line_thickness, false);
  AxisOptions ao;
  ao.y_label = plot.y_label;
  ao.font_scale = style.font_scale;
  ao.x_tick_labels = !with_error;
  ao.x_label = with_error ? "" : plot.x_label;
  draw_axes(fig.image, main, ao);
  draw_title(fig.image, plot.title, style.font_scale);

  if (with_error) {
    const Polyline error = pairing_error(plot.estimate, plot.ground_truth);
    double extent = 1;
    for (const auto& p : error) if (finite(p)) extent = std::max(extent, std::abs(p.y));
    const auto ticks = nice_ticks(0, extent, 2);
    extent = std::max(extent, ticks.empty() ? extent : ticks.back());
    Axes& ax = fig.error;
    ax.area = cv::Rect(left, top + plot.map_height + gap, main.area.width, plot.error_height);
    ax.x_min = main.x_min;
    ax.x_max = main.x_max;
    ax.y_min = -extent * 1.1;
    ax.y_max = extent * 1.1;
    const int zero = cvRound(ax.py(0));
    cv::line(fig.image, {ax.area.x, zero}, {ax.area.x + ax.area.width - 1, zero}, kZero, 1);
    draw_polyline(fig.image, ax, error, style.estimate_colour, std::max(1, style.line_thickness - 1), false);
    AxisOptions eo;
    eo.x_label = plot.x_label;
    eo.y_label = plot.error_label;
    eo.font_scale = style.font_scale;
    draw_axes(fig.image, ax, eo);
  }
  return fig;
}

Figure render_path(const PathPlot& plot) {
  const Style& style = plot.style;
  const int left = 80, right = 24, top = plot.title.empty() ? 16 : 40, bottom = 56;
  Figure fig;
  fig.image = cv::Mat(std::max(plot.height, top + bottom + 20), std::max(plot.width, left + right + 20), CV_8UC3, kWhite);
  Range xr, yr;
  for (const Polyline* line : {&plot.teach, &plot.repeat}) {
    for (const auto& p : *line) {
      if (!finite(p)) continue;
      xr.add(p.x);
      yr.add(p.y);
    }
  }
  xr.settle(0, 1);
  yr.settle(0, 1);
  const double pad = 0.05 * std::max(xr.hi - xr.lo, yr.hi - yr.lo);
  xr.lo -= pad; xr.hi += pad; yr.lo -= pad; yr.hi += pad;
  Axes& ax = fig.main;
  ax.area = cv::Rect(left, top, fig.image.cols - left - right, fig.image.rows - top - bottom);
  // Equal scale: metres per pixel the same on both axes; the shorter range grows around its centre.
  const double mpp = std::max((xr.hi - xr.lo) / (ax.area.width - 1), (yr.hi - yr.lo) / (ax.area.height - 1));
  const double cx = (xr.lo + xr.hi) / 2, cy = (yr.lo + yr.hi) / 2;
  ax.x_min = cx - mpp * (ax.area.width - 1) / 2;
  ax.x_max = cx + mpp * (ax.area.width - 1) / 2;
  ax.y_min = cy - mpp * (ax.area.height - 1) / 2;
  ax.y_max = cy + mpp * (ax.area.height - 1) / 2;

  double step = plot.grid_step;
  if (!(step > 0)) {
    const double extent = std::max(ax.x_max - ax.x_min, ax.y_max - ax.y_min);
    step = (extent >= 2 && extent <= 40) ? 1.0 : tick_step(nice_ticks(0, extent, 10));
  }
  std::vector<double> xt, yt;
  for (double t = std::ceil(ax.x_min / step) * step; t <= ax.x_max; t += step) xt.push_back(std::abs(t) < 1e-12 ? 0 : t);
  for (double t = std::ceil(ax.y_min / step) * step; t <= ax.y_max; t += step) yt.push_back(std::abs(t) < 1e-12 ? 0 : t);
  // Label every k-th grid line so labels do not collide.
  AxisOptions ao;
  ao.x_label = plot.x_label;
  ao.y_label = plot.y_label;
  ao.grid = true;
  ao.font_scale = style.font_scale;
  std::vector<double> xl, yl;
  const std::size_t kx = std::max<std::size_t>(1, (xt.size() + 11) / 12), ky = std::max<std::size_t>(1, (yt.size() + 9) / 10);
  for (std::size_t i = 0; i < xt.size(); i += kx) xl.push_back(xt[i]);
  for (std::size_t i = 0; i < yt.size(); i += ky) yl.push_back(yt[i]);
  // Grid on every step, ticks + labels on the thinned set.
  for (double t : xt) {
    const int x = cvRound(ax.px(t));
    cv::line(fig.image, {x, ax.area.y}, {x, ax.area.y + ax.area.height - 1}, kGrid, 1);
  }
  for (double t : yt) {
    const int y = cvRound(ax.py(t));
    cv::line(fig.image, {ax.area.x, y}, {ax.area.x + ax.area.width - 1, y}, kGrid, 1);
  }
  ao.grid = false;
  ao.x_ticks = &xl;
  ao.y_ticks = &yl;
  draw_polyline(fig.image, ax, plot.teach, style.truth_colour, style.line_thickness, true, style.dash_length,
                style.gap_length);
  draw_polyline(fig.image, ax, plot.repeat, style.estimate_colour, style.line_thickness, false);
  draw_axes(fig.image, ax, ao);
  draw_title(fig.image, plot.title, style.font_scale);
  draw_legend(fig.image, ax, {plot.teach_label, plot.repeat_label}, {style.truth_colour, style.estimate_colour},
              {true, false}, style, plot.legend);
  return fig;
}

Figure render_lines(const LinePlot& plot) {
  const Style& style = plot.style;
  const int left = 80, right = 24, top = plot.title.empty() ? 16 : 40, bottom = 56;
  Figure fig;
  fig.image = cv::Mat(std::max(plot.height, top + bottom + 20), std::max(plot.width, left + right + 20), CV_8UC3, kWhite);
  Range xr, yr;
  for (const auto& s : plot.series) {
    for (const auto& p : s.points) {
      if (!finite(p)) continue;
      xr.add(p.x);
      yr.add(p.y);
    }
  }
  xr.settle();
  yr.settle();
  const double ypad = 0.05 * (yr.hi - yr.lo);
  const double xpad = 0.03 * (xr.hi - xr.lo);  // markers at the ends stay whole
  Axes& ax = fig.main;
  ax.area = cv::Rect(left, top, fig.image.cols - left - right, fig.image.rows - top - bottom);
  ax.x_min = std::isfinite(plot.x_min) ? plot.x_min : xr.lo - xpad;
  ax.x_max = std::isfinite(plot.x_max) ? plot.x_max : xr.hi + xpad;
  std::vector<double> category_ticks;
  if (!plot.x_categories.empty()) {  // half a category of room at each end
    ax.x_min = -0.5;
    ax.x_max = static_cast<double>(plot.x_categories.size()) - 0.5;
    for (std::size_t i = 0; i < plot.x_categories.size(); ++i) category_ticks.push_back(static_cast<double>(i));
  }
  ax.y_min = std::isfinite(plot.y_min) ? plot.y_min : yr.lo - ypad;
  ax.y_max = std::isfinite(plot.y_max) ? plot.y_max : yr.hi + ypad;
  AxisOptions ao;
  ao.x_label = plot.x_label;
  ao.y_label = plot.y_label;
  ao.grid = true;
  ao.font_scale = style.font_scale;
  if (!plot.x_categories.empty()) {
    ao.x_ticks = &category_ticks;
    ao.x_tick_names = &plot.x_categories;
  }
  // Grid first (under the data), frame and labels after.
  {
    AxisOptions grid_only = ao;
    draw_axes(fig.image, ax, grid_only);
  }
  std::vector<std::string> names;
  std::vector<cv::Scalar> colours;
  std::vector<bool> dashed;
  std::size_t next = 0;
  cv::Mat roi = fig.image(ax.area);
  for (const auto& s : plot.series) {
    const cv::Scalar colour = s.colour[0] >= 0 ? s.colour : kPalette[next++ % std::size(kPalette)];
    draw_polyline(fig.image, ax, s.points, colour, style.line_thickness, s.dashed, style.dash_length, style.gap_length);
    if (s.markers) {
      for (const auto& p : s.points) {
        if (!finite(p)) continue;
        const cv::Point2d q = ax.to_pixel(p.x, p.y) - cv::Point2d(ax.area.x, ax.area.y);
        cv::circle(roi, cv::Point(cvRound(q.x), cvRound(q.y)), 3, colour, cv::FILLED, cv::LINE_8);
      }
    }
    if (!s.name.empty()) {
      names.push_back(s.name);
      colours.push_back(colour);
      dashed.push_back(s.dashed);
    }
  }
  cv::rectangle(fig.image, cv::Rect(ax.area.x - 1, ax.area.y - 1, ax.area.width + 2, ax.area.height + 2), kBlack, 1);
  draw_title(fig.image, plot.title, style.font_scale);
  draw_legend(fig.image, ax, names, colours, dashed, style, plot.legend);
  return fig;
}

namespace {

struct PngFile {
  std::FILE* file = nullptr;
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngFile() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
    if (file) std::fclose(file);
  }
};

[[noreturn]] void png_fail(png_structp png, png_const_charp message) {
  auto* why = static_cast<std::string*>(png_get_error_ptr(png));
  *why = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void png_quiet(png_structp, png_const_charp) {}

}  // namespace

// Written with libpng rather than cv::imwrite: OpenCV's imgcodecs pulls in ~80 libraries (GDAL, GDCM, poppler...)
// whose loading alone was a third of an offline repeat's peak RSS (docs/performance.md); PNG is all plots need.
void save_png(const std::string& path, const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4))
    throw std::runtime_error("save_png: cannot write '" + path + "': only 8-bit grey, BGR or BGRA images (got " +
                             (image.empty() ? std::string("an empty image") : cv::typeToString(image.type())) + ")");
  PngFile f;
  std::string why;
  f.file = std::fopen(path.c_str(), "wb");
  if (!f.file) throw std::runtime_error("save_png: cannot write '" + path + "': " + std::strerror(errno));
  f.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &why, png_fail, png_quiet);
  if (f.png) f.info = png_create_info_struct(f.png);
  if (!f.png || !f.info) throw std::runtime_error("save_png: cannot write '" + path + "': out of memory");
  // Nothing with a destructor is made between setjmp and the last libpng call.
  if (setjmp(png_jmpbuf(f.png))) throw std::runtime_error("save_png: cannot write '" + path + "': " + why);
  png_init_io(f.png, f.file);
  png_set_compression_level(f.png, 3);  // as cv::imwrite's default: fast, plots compress well anyway
  png_set_IHDR(f.png, f.info, static_cast<png_uint_32>(image.cols), static_cast<png_uint_32>(image.rows), 8,
               image.channels() == 1 ? PNG_COLOR_TYPE_GRAY : image.channels() == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(f.png, f.info);
  if (image.channels() > 1) png_set_bgr(f.png);
  for (int r = 0; r < image.rows; ++r) png_write_row(f.png, image.ptr<png_byte>(r));
  png_write_end(f.png, nullptr);
  if (std::fflush(f.file) != 0 || std::ferror(f.file))
    throw std::runtime_error("save_png: cannot write '" + path + "': " + std::strerror(errno));
}

}  // namespace dichflow::plot
