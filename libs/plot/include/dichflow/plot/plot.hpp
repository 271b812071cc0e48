// Thesis-style figures drawn with OpenCV only (no plotting library): similarity maps, shift maps, x-y paths
// and line plots, written as PNG and, for papers, as SVG (the same drawing as vector elements). Coordinates of
// every panel are exposed (Axes) so callers and tests can find where a data point landed in the image.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

namespace dichflow::plot {

// Maps data coordinates to image pixels for one panel. y grows upwards in data, downwards in pixels.
struct Axes {
  cv::Rect area;            // plot area in image pixels (inside the frame)
  double x_min = 0, x_max = 1;
  double y_min = 0, y_max = 1;
  cv::Point2d to_pixel(double x, double y) const;  // data -> pixel (sub-pixel, not rounded)
  double px(double x) const;
  double py(double y) const;
};

struct Style {
  cv::Scalar estimate_colour{0, 0, 220};   // BGR: red full line
  cv::Scalar truth_colour{200, 90, 0};     // BGR: blue dashed line
  int line_thickness = 2;
  int dash_length = 8;                     // pixels on
  int gap_length = 6;                      // pixels off
  double font_scale = 0.45;
};

// A (x, y) point sequence. NaN in either coordinate breaks the line there.
using Polyline = std::vector<cv::Point2d>;

// One column of a map: values for consecutive y positions first_y, first_y + step, ...
// Similarity map: x = repeat image index, first_y = first teach index of the window, step = 1.
// Shift map: x = repeat image index, first_y = smallest shift in pixels, step = shift resolution.
struct MapColumn {
  double x = 0;
  double first_y = 0;
  double step = 1;
  std::vector<double> values;  // NaN = no value (left blank)
};

enum class Corner { TopLeft, TopRight, BottomLeft, BottomRight };  // where a legend goes

enum class Normalisation {
  PerColumn,  // each column scaled to its own [min, max]: readable when column sums vary (aROI counts)
  Global,     // one [min, max] over the whole map
};

struct MapPlot {
  std::vector<MapColumn> columns;
  Polyline estimate;       // full line; e.g. (repeat j, paired teach p(j))
  Polyline ground_truth;   // dashed line; sparse points are joined and linearly interpolated for the error
  std::string title;
  // Units on every axis: indices count difference images (J); the error panel says its unit.
  std::string x_label = "repeat image (J index)";
  std::string y_label = "teach image (J index)";
  std::string error_label = "pairing error (teach images)";
  std::string estimate_label = "estimate";      // legend entries (shown for the lines that have points)
  std::string truth_label = "ground truth";
  Corner legend = Corner::TopLeft;
  std::string value_label = "similarity";       // caption of the grey-scale bar
  bool grey_bar = true;                         // the grey-scale bar right of the map (high at the top)
  Normalisation normalisation = Normalisation::PerColumn;
  bool higher_is_darker = true;   // similarity / likelihood: darker = higher
  // Data range; NaN = from the columns and lines.
  double x_min = std::numeric_limits<double>::quiet_NaN(), x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN(), y_max = std::numeric_limits<double>::quiet_NaN();
  int width = 900;                // whole figure, pixels
  int map_height = 520;           // plot area of the map
  int error_height = 160;         // plot area of the error graph; 0 = no error graph
  Style style;
};

// Error samples estimate - truth at each estimate x inside the ground truth's x range (truth interpolated
// linearly between its points; NaN-separated truth segments are not bridged).
Polyline pairing_error(const Polyline& estimate, const Polyline& ground_truth);

struct Figure {
  cv::Mat image;      // CV_8UC3
  Axes main;          // the map / path / line plot panel
  Axes error;         // the error graph under a map (area empty when absent)
  cv::Rect legend;    // the legend box (empty when there is none)
  cv::Rect grey_bar;  // a map's grey-scale bar, inside its frame (empty when there is none)
};

// Similarity map (thesis Figs 5.3, 5.5) or shift map (Fig 5.4) — the same drawing with other labels.
Figure render_map(const MapPlot& plot);
MapPlot similarity_map_defaults();   // labels for a similarity map
MapPlot shift_map_defaults();        // labels for a shift map ("shift (J px)", "shift error (J px)", "shift likelihood")

struct PathPlot {
  Polyline teach;     // metres, dashed
  Polyline repeat;    // metres, full
  std::string title;
  std::string teach_label = "teach";
  std::string repeat_label = "repeat";
  Corner legend = Corner::TopRight;
  std::string x_label = "x (m)";
  std::string y_label = "y (m)";
  int width = 900;
  int height = 600;   // whole figure; the axes keep one metre the same length in x and y
  double grid_step = 0;  // metres; 0 = chosen (1 m unless the route is tiny or huge)
  Style style;
};
Figure render_path(const PathPlot& plot);  // thesis Fig 5.14

struct Series {
  std::string name;
  Polyline points;
  cv::Scalar colour{-1, -1, -1, -1};  // negative = next colour of the default palette
  bool dashed = false;
  bool markers = true;                // small circles at each point
};

struct LinePlot {
  std::vector<Series> series;
  Corner legend = Corner::TopLeft;
  std::string title;
  std::string x_label;
  std::string y_label;
  // Non-empty: x is a category axis (a sweep over choices): a point's x is an index into this list, each index
  // a tick named by its entry; x_min/x_max are ignored.
  std::vector<std::string> x_categories;
  double x_min = std::numeric_limits<double>::quiet_NaN(), x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN(), y_max = std::numeric_limits<double>::quiet_NaN();
  int width = 800;
  int height = 500;
  Style style;
};
Figure render_lines(const LinePlot& plot);  // thesis Figs 5.25, 5.31; lateral error along a route

// Dashed line from p0 to p1. phase carries the dash pattern across calls so a polyline's dashes run on
// smoothly through its corners; pass the same variable for consecutive segments (start at 0).
void draw_dashed_line(cv::Mat& image, cv::Point2d p0, cv::Point2d p1, const cv::Scalar& colour, int thickness,
                      int dash_length, int gap_length, double& phase);
// Draws a polyline in data coordinates, full or dashed, skipping NaN points (which break the line).
void draw_polyline(cv::Mat& image, const Axes& axes, const Polyline& points, const cv::Scalar& colour, int thickness,
                   bool dashed, int dash_length = 8, int gap_length = 6);

// "Nice" tick positions (1, 2, 5 x 10^k steps) covering [lo, hi], about target_count of them.
std::vector<double> nice_ticks(double lo, double hi, int target_count = 6);

// The same figures as SVG documents: lines, text, legend and frames as vector elements; a map's grey cells and
// its grey bar as embedded PNG images (drawn without smoothing).
std::string render_map_svg(const MapPlot& plot);
std::string render_path_svg(const PathPlot& plot);
std::string render_lines_svg(const LinePlot& plot);

// Writes a PNG; throws std::runtime_error naming the path on failure.
void save_png(const std::string& path, const cv::Mat& image);
void save_svg(const std::string& path, const std::string& svg);
// Writes the figure at `path` (PNG; SVG when the path ends in .svg) and, with also_svg, its SVG beside the PNG
// (same name, .svg). Throws std::runtime_error naming the path on failure.
void save(const std::string& path, const MapPlot& plot, bool also_svg = false);
void save(const std::string& path, const PathPlot& plot, bool also_svg = false);
void save(const std::string& path, const LinePlot& plot, bool also_svg = false);

}  // namespace dichflow::plot
