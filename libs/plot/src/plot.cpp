#include "dichflow/plot/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "canvas.hpp"

namespace dichflow::plot {

using detail::Canvas;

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

struct AxisOptions {
  std::string x_label, y_label;
  bool x_tick_labels = true;
  bool grid = false;
  double font_scale = 0.45;
  const std::vector<double>* x_ticks = nullptr;  // override (e.g. equal-scale path grid)
  const std::vector<double>* y_ticks = nullptr;
  const std::vector<std::string>* x_tick_names = nullptr;  // one per x tick, instead of its number (categories)
};

void draw_axes(Canvas& c, const Axes& axes, const AxisOptions& o) {
  const std::vector<double> xt = o.x_ticks ? *o.x_ticks : nice_ticks(axes.x_min, axes.x_max);
  const std::vector<double> yt = o.y_ticks ? *o.y_ticks : nice_ticks(axes.y_min, axes.y_max, 5);
  const cv::Rect& a = axes.area;
  if (o.grid) {
    for (double t : xt) {
      const int x = cvRound(axes.px(t));
      c.line(cv::Point(x, a.y), cv::Point(x, a.y + a.height - 1), kGrid, 1);
    }
    for (double t : yt) {
      const int y = cvRound(axes.py(t));
      c.line(cv::Point(a.x, y), cv::Point(a.x + a.width - 1, y), kGrid, 1);
    }
  }
  const double xs = tick_step(xt), ys = tick_step(yt);
  for (std::size_t i = 0; i < xt.size(); ++i) {
    const int x = cvRound(axes.px(xt[i]));
    c.line(cv::Point(x, a.y + a.height), cv::Point(x, a.y + a.height + 5), kBlack, 1);
    const std::string text = o.x_tick_names && i < o.x_tick_names->size() ? (*o.x_tick_names)[i] : tick_text(xt[i], xs);
    if (o.x_tick_labels) c.text(text, {x, a.y + a.height + 8}, o.font_scale, 0, -1, kBlack);
  }
  for (double t : yt) {
    const int y = cvRound(axes.py(t));
    c.line(cv::Point(a.x - 5, y), cv::Point(a.x - 1, y), kBlack, 1);
    c.text(tick_text(t, ys), {a.x - 8, y}, o.font_scale, 1, 0, kBlack);
  }
  c.outline(cv::Rect(a.x - 1, a.y - 1, a.width + 2, a.height + 2), kBlack);
  if (!o.x_label.empty()) {
    c.text(o.x_label, {a.x + a.width / 2, a.y + a.height + (o.x_tick_labels ? 28 : 8)}, o.font_scale * 1.1, 0, -1, kBlack);
  }
  if (!o.y_label.empty()) {
    // A label longer than its panel (an error panel's "pairing error (teach images)") is set smaller to fit.
    int baseline = 0;
    const double scale = o.font_scale * 1.1, length = cv::getTextSize(o.y_label, kFont, scale, 1, &baseline).width;
    c.vertical_text(o.y_label, {std::max(10, a.x - 62), a.y + a.height / 2}, length > a.height ? scale * a.height / length : scale);
  }
}

void draw_title(Canvas& c, int figure_width, const std::string& title, double scale) {
  c.text(title, {figure_width / 2, 8}, scale * 1.3, 0, -1, kBlack);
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

void draw_dashed(Canvas& c, cv::Point2d p0, cv::Point2d p1, const cv::Scalar& colour, int thickness, int dash_length,
                 int gap_length, double& phase);

// The legend box in a corner of the plot area: a line sample (full or dashed) and a name per entry; returns the box.
cv::Rect draw_legend(Canvas& c, const Axes& axes, const std::vector<std::string>& names, const std::vector<cv::Scalar>& colours,
                     const std::vector<bool>& dashed, const Style& style, Corner corner) {
  if (names.empty()) return {};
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
  c.fill(box, kWhite);
  c.outline(box, kBlack);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int y = box.y + 4 + row * static_cast<int>(i) + row / 2;
    const cv::Point2d p0(box.x + 6, y), p1(box.x + 40, y);
    if (dashed[i]) {
      double phase = 0;
      draw_dashed(c, p0, p1, colours[i], style.line_thickness, style.dash_length, style.gap_length, phase);
    } else {
      c.line(p0, p1, colours[i], style.line_thickness);
    }
    c.text(names[i], {box.x + 46, y}, style.font_scale, -1, 0, kBlack);
  }
  return box;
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

namespace {

void draw_dashed(Canvas& c, cv::Point2d p0, cv::Point2d p1, const cv::Scalar& colour, int thickness, int dash_length,
                 int gap_length, double& phase) {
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
      c.line(p0 + unit * s, p0 + unit * end, colour, thickness);
      s = end;
    } else {
      s += period - in_period;
    }
  }
  phase = std::fmod(phase + length, period);
}

void draw_polyline(Canvas& c, const Axes& axes, const Polyline& points, const cv::Scalar& colour, int thickness, bool dashed,
                   int dash_length, int gap_length) {
  // Drawn into the plot area only, so lines outside the data range are clipped at the frame.
  c.clip(axes.area);
  double phase = 0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    if (!finite(points[i]) || !finite(points[i + 1])) {
      phase = 0;
      continue;
    }
    const cv::Point2d a = axes.to_pixel(points[i].x, points[i].y), b = axes.to_pixel(points[i + 1].x, points[i + 1].y);
    if (dashed) draw_dashed(c, a, b, colour, thickness, dash_length, gap_length, phase);
    else c.line(a, b, colour, thickness);
  }
  // Isolated points (NaN on both sides) would vanish otherwise.
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool prev = i > 0 && finite(points[i - 1]);
    const bool next = i + 1 < points.size() && finite(points[i + 1]);
    if (finite(points[i]) && !prev && !next) c.dot(axes.to_pixel(points[i].x, points[i].y), std::max(1, thickness), colour);
  }
  c.unclip();
}

bool any_finite(const Polyline& line) { return std::any_of(line.begin(), line.end(), finite); }

// Grey of a map value at position t in [0, 1] of its range (0 lowest).
double map_grey(double t, bool higher_is_darker) { return 245.0 - 215.0 * (higher_is_darker ? t : 1.0 - t); }

constexpr int kBarGap = 14, kBarWidth = 14, kBarRoom = 84;  // grey bar right of a map: gap, bar, labels and caption

// The grey-scale bar: the map's grey for every value from highest (top) to lowest (bottom), labelled.
void draw_grey_bar(Canvas& c, const cv::Rect& bar, const MapPlot& plot) {
  cv::Mat gradient(bar.height, bar.width, CV_8UC3);
  for (int r = 0; r < bar.height; ++r) {
    const double t = bar.height > 1 ? 1.0 - static_cast<double>(r) / (bar.height - 1) : 1.0;
    const double g = map_grey(t, plot.higher_is_darker);
    gradient.row(r).setTo(cv::Scalar(g, g, g));
  }
  c.pixels(bar, gradient);
  c.outline(cv::Rect(bar.x - 1, bar.y - 1, bar.width + 2, bar.height + 2), kBlack);
  const double scale = plot.style.font_scale;
  const int label_x = bar.x + bar.width + 5;
  c.text("high", {label_x, bar.y}, scale, -1, -1, kBlack);
  c.text("low", {label_x, bar.y + bar.height - 1}, scale, -1, 1, kBlack);
  const std::string caption =
      plot.value_label + (plot.normalisation == Normalisation::PerColumn ? " (per column)" : " (whole map)");
  c.vertical_text(caption, {bar.x + bar.width + 54, bar.y + bar.height / 2}, scale);
}

cv::Size map_size(const MapPlot& plot) {
  const int top = plot.title.empty() ? 14 : 40, gap = 16, bottom = 56;
  const int right = 20 + (plot.grey_bar ? kBarRoom : 0);
  return {std::max(plot.width, 90 + right + 20),
          top + plot.map_height + (plot.error_height > 0 ? gap + plot.error_height : 0) + bottom};
}

void draw_map(Canvas& canvas, const MapPlot& plot, Figure& fig) {
  const Style& style = plot.style;
  const bool with_error = plot.error_height > 0;
  const int left = 90, right = 20 + (plot.grey_bar ? kBarRoom : 0);
  const int top = plot.title.empty() ? 14 : 40;
  const int gap = 16;
  const cv::Size size = map_size(plot);
  canvas.begin(size);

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
  main.area = cv::Rect(left, top, size.width - left - right, plot.map_height);
  main.x_min = std::isfinite(plot.x_min) ? plot.x_min : xr.lo;
  main.x_max = std::isfinite(plot.x_max) ? plot.x_max : xr.hi;
  main.y_min = std::isfinite(plot.y_min) ? plot.y_min : yr.lo;
  main.y_max = std::isfinite(plot.y_max) ? plot.y_max : yr.hi;

  // Grey cells, drawn as one image of the plot area. Blank (no value) stays white; values span 245 (lowest) ..
  // 30 (highest) when higher_is_darker.
  Range global;
  for (const auto& c : plot.columns) for (double v : c.values) global.add(v);
  cv::Mat cells(main.area.size(), CV_8UC3, kWhite);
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
      const double grey = map_grey(span > 0 ? (v - r.lo) / span : 1.0, plot.higher_is_darker);
      const double y = c.first_y + c.step * static_cast<double>(k);
      const int y0 = cvRound(main.py(y + c.step / 2) - offset.y);
      const int y1 = std::max(y0 + 1, cvRound(main.py(y - c.step / 2) - offset.y));
      const cv::Rect cell = cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, cells.cols, cells.rows);
      if (cell.area() > 0) cells(cell).setTo(cv::Scalar(grey, grey, grey));
    }
  }
  canvas.pixels(main.area, cells);
  draw_polyline(canvas, main, plot.ground_truth, style.truth_colour, style.line_thickness, true, style.dash_length, style.gap_length);
  draw_polyline(canvas, main, plot.estimate, style.estimate_colour, style.line_thickness, false, style.dash_length, style.gap_length);
  AxisOptions ao;
  ao.y_label = plot.y_label;
  ao.font_scale = style.font_scale;
  ao.x_tick_labels = !with_error;
  ao.x_label = with_error ? "" : plot.x_label;
  draw_axes(canvas, main, ao);
  draw_title(canvas, size.width, plot.title, style.font_scale);
  std::vector<std::string> names;
  std::vector<cv::Scalar> colours;
  std::vector<bool> dashed;
  if (any_finite(plot.estimate)) names.push_back(plot.estimate_label), colours.push_back(style.estimate_colour), dashed.push_back(false);
  if (any_finite(plot.ground_truth)) names.push_back(plot.truth_label), colours.push_back(style.truth_colour), dashed.push_back(true);
  fig.legend = draw_legend(canvas, main, names, colours, dashed, style, plot.legend);
  if (plot.grey_bar) {
    fig.grey_bar = cv::Rect(main.area.x + main.area.width + kBarGap, main.area.y, kBarWidth, main.area.height);
    draw_grey_bar(canvas, fig.grey_bar, plot);
  }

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
    canvas.line(cv::Point(ax.area.x, zero), cv::Point(ax.area.x + ax.area.width - 1, zero), kZero, 1);
    draw_polyline(canvas, ax, error, style.estimate_colour, std::max(1, style.line_thickness - 1), false, style.dash_length,
                  style.gap_length);
    AxisOptions eo;
    eo.x_label = plot.x_label;
    eo.y_label = plot.error_label;
    eo.font_scale = style.font_scale;
    draw_axes(canvas, ax, eo);
  }
}

// Path and line plots: a white figure of at least the margins' size, and the plot area inside the margins.
constexpr int kLeft = 80, kRight = 24, kBottom = 56;
int top_margin(const std::string& title) { return title.empty() ? 16 : 40; }
cv::Size begin_figure(Canvas& canvas, int width, int height, const std::string& title) {
  const cv::Size size(std::max(width, kLeft + kRight + 20), std::max(height, top_margin(title) + kBottom + 20));
  canvas.begin(size);
  return size;
}
cv::Rect plot_area(cv::Size size, const std::string& title) {
  return {kLeft, top_margin(title), size.width - kLeft - kRight, size.height - top_margin(title) - kBottom};
}

void draw_path(Canvas& canvas, const PathPlot& plot, Figure& fig) {
  const Style& style = plot.style;
  const cv::Size size = begin_figure(canvas, plot.width, plot.height, plot.title);
  const cv::Rect area = plot_area(size, plot.title);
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
  ax.area = area;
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
  ao.font_scale = style.font_scale;
  std::vector<double> xl, yl;
  const std::size_t kx = std::max<std::size_t>(1, (xt.size() + 11) / 12), ky = std::max<std::size_t>(1, (yt.size() + 9) / 10);
  for (std::size_t i = 0; i < xt.size(); i += kx) xl.push_back(xt[i]);
  for (std::size_t i = 0; i < yt.size(); i += ky) yl.push_back(yt[i]);
  // Grid on every step, ticks + labels on the thinned set.
  for (double t : xt) {
    const int x = cvRound(ax.px(t));
    canvas.line(cv::Point(x, ax.area.y), cv::Point(x, ax.area.y + ax.area.height - 1), kGrid, 1);
  }
  for (double t : yt) {
    const int y = cvRound(ax.py(t));
    canvas.line(cv::Point(ax.area.x, y), cv::Point(ax.area.x + ax.area.width - 1, y), kGrid, 1);
  }
  ao.x_ticks = &xl;
  ao.y_ticks = &yl;
  draw_polyline(canvas, ax, plot.teach, style.truth_colour, style.line_thickness, true, style.dash_length, style.gap_length);
  draw_polyline(canvas, ax, plot.repeat, style.estimate_colour, style.line_thickness, false, style.dash_length, style.gap_length);
  draw_axes(canvas, ax, ao);
  draw_title(canvas, size.width, plot.title, style.font_scale);
  fig.legend = draw_legend(canvas, ax, {plot.teach_label, plot.repeat_label}, {style.truth_colour, style.estimate_colour},
                           {true, false}, style, plot.legend);
}

void draw_lines(Canvas& canvas, const LinePlot& plot, Figure& fig) {
  const Style& style = plot.style;
  const cv::Size size = begin_figure(canvas, plot.width, plot.height, plot.title);
  const cv::Rect area = plot_area(size, plot.title);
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
  ax.area = area;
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
  draw_axes(canvas, ax, ao);  // grid first (under the data), frame again after
  std::vector<std::string> names;
  std::vector<cv::Scalar> colours;
  std::vector<bool> dashed;
  std::size_t next = 0;
  for (const auto& s : plot.series) {
    const cv::Scalar colour = s.colour[0] >= 0 ? s.colour : kPalette[next++ % std::size(kPalette)];
    draw_polyline(canvas, ax, s.points, colour, style.line_thickness, s.dashed, style.dash_length, style.gap_length);
    if (s.markers) {
      canvas.clip(ax.area);
      for (const auto& p : s.points)
        if (finite(p)) canvas.dot(ax.to_pixel(p.x, p.y), 3, colour);
      canvas.unclip();
    }
    if (!s.name.empty()) {
      names.push_back(s.name);
      colours.push_back(colour);
      dashed.push_back(s.dashed);
    }
  }
  canvas.outline(cv::Rect(ax.area.x - 1, ax.area.y - 1, ax.area.width + 2, ax.area.height + 2), kBlack);
  draw_title(canvas, size.width, plot.title, style.font_scale);
  fig.legend = draw_legend(canvas, ax, names, colours, dashed, style, plot.legend);
}

template <class Plot>
Figure render_raster(const Plot& plot, void (*draw)(Canvas&, const Plot&, Figure&)) {
  Figure fig;
  detail::RasterCanvas canvas(fig.image);
  draw(canvas, plot, fig);
  return fig;
}

template <class Plot>
std::string render_svg(const Plot& plot, void (*draw)(Canvas&, const Plot&, Figure&)) {
  Figure layout;
  detail::SvgCanvas canvas;
  draw(canvas, plot, layout);
  return canvas.finish();
}

// PNG at `path`, and with also_svg the same figure as SVG beside it (same name, .svg).
template <class Plot>
void save_figure(const std::string& path, const Plot& plot, bool also_svg, void (*draw)(Canvas&, const Plot&, Figure&)) {
  const bool svg_only = std::filesystem::path(path).extension() == ".svg";
  if (!svg_only) save_png(path, render_raster(plot, draw).image);
  if (svg_only || also_svg) save_svg(std::filesystem::path(path).replace_extension(".svg").string(), render_svg(plot, draw));
}

}  // namespace

void draw_dashed_line(cv::Mat& image, cv::Point2d p0, cv::Point2d p1, const cv::Scalar& colour, int thickness, int dash_length,
                      int gap_length, double& phase) {
  detail::RasterCanvas canvas(image);
  draw_dashed(canvas, p0, p1, colour, thickness, dash_length, gap_length, phase);
}

void draw_polyline(cv::Mat& image, const Axes& axes, const Polyline& points, const cv::Scalar& colour, int thickness, bool dashed,
                   int dash_length, int gap_length) {
  detail::RasterCanvas canvas(image);
  draw_polyline(canvas, axes, points, colour, thickness, dashed, dash_length, gap_length);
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
  plot.y_label = "shift (J px)";
  plot.error_label = "shift error (J px)";
  plot.value_label = "shift likelihood";
  return plot;
}

Figure render_map(const MapPlot& plot) { return render_raster(plot, draw_map); }
Figure render_path(const PathPlot& plot) { return render_raster(plot, draw_path); }
Figure render_lines(const LinePlot& plot) { return render_raster(plot, draw_lines); }
std::string render_map_svg(const MapPlot& plot) { return render_svg(plot, draw_map); }
std::string render_path_svg(const PathPlot& plot) { return render_svg(plot, draw_path); }
std::string render_lines_svg(const LinePlot& plot) { return render_svg(plot, draw_lines); }
void save(const std::string& path, const MapPlot& plot, bool also_svg) { save_figure(path, plot, also_svg, draw_map); }
void save(const std::string& path, const PathPlot& plot, bool also_svg) { save_figure(path, plot, also_svg, draw_path); }
void save(const std::string& path, const LinePlot& plot, bool also_svg) { save_figure(path, plot, also_svg, draw_lines); }

}  // namespace dichflow::plot
