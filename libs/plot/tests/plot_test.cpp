#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "dichflow/plot/plot.hpp"

namespace dichflow::plot {
namespace {

bool is_colour(const cv::Mat& image, int x, int y, const cv::Scalar& c) {
  if (x < 0 || y < 0 || x >= image.cols || y >= image.rows) return false;
  const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
  return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}

// True when a pixel of colour c lies in column x within +-tolerance rows of y.
bool colour_near_row(const cv::Mat& image, int x, double y, const cv::Scalar& c, int tolerance = 1) {
  for (int dy = -tolerance; dy <= tolerance; ++dy) {
    if (is_colour(image, x, static_cast<int>(std::lround(y)) + dy, c)) return true;
  }
  return false;
}

// A 60 x 100 similarity map: columns j = 0..59, teach window of 21 around 40 + j/2, peak at 40 + j/2.
MapPlot known_map() {
  MapPlot plot = similarity_map_defaults();
  plot.title = "known map";
  for (int j = 0; j < 60; ++j) {
    MapColumn c;
    c.x = j;
    c.first_y = 30 + j / 2;
    for (int k = 0; k < 21; ++k) c.values.push_back(-std::abs(k - 10.0));
    plot.columns.push_back(c);
    plot.estimate.emplace_back(j, 40 + j / 2);
  }
  for (int j = 0; j < 60; j += 5) plot.ground_truth.emplace_back(j, 42 + j / 2.0);
  plot.y_min = 0;
  plot.y_max = 100;
  return plot;
}

TEST(Plot, MapFigureHasTheRequestedSize) {
  MapPlot plot = known_map();
  const Figure fig = render_map(plot);
  EXPECT_EQ(fig.image.type(), CV_8UC3);
  EXPECT_EQ(fig.image.cols, plot.width);
  EXPECT_EQ(fig.image.rows, 40 + plot.map_height + 16 + plot.error_height + 56);
  EXPECT_EQ(fig.main.area.height, plot.map_height);
  EXPECT_EQ(fig.error.area.height, plot.error_height);
  EXPECT_GT(fig.error.area.y, fig.main.area.y + fig.main.area.height);  // error graph below the map
  plot.error_height = 0;
  const Figure bare = render_map(plot);
  EXPECT_EQ(bare.image.rows, 40 + plot.map_height + 56);
  EXPECT_EQ(bare.error.area.area(), 0);
}

TEST(Plot, EstimateAndTruthLandOnTheirRows) {
  const MapPlot plot = known_map();
  const Figure fig = render_map(plot);
  const Style& st = plot.style;
  int estimate_hits = 0, truth_hits = 0, truth_checked = 0;
  for (int j = 1; j < 59; ++j) {
    const int x = static_cast<int>(std::lround(fig.main.px(j)));
    estimate_hits += colour_near_row(fig.image, x, fig.main.py(40 + j / 2), st.estimate_colour);
    ++truth_checked;
    truth_hits += colour_near_row(fig.image, x, fig.main.py(42 + j / 2.0), st.truth_colour);
  }
  EXPECT_EQ(estimate_hits, 58);              // full line: everywhere
  EXPECT_GT(truth_hits, truth_checked / 3);  // dashed: often, not always
  EXPECT_LT(truth_hits, truth_checked);
  // Nothing of the estimate colour far from the estimate row inside the map (e.g. at teach index 80).
  for (int j = 0; j < 60; ++j) {
    EXPECT_FALSE(colour_near_row(fig.image, static_cast<int>(std::lround(fig.main.px(j))), fig.main.py(80),
                                 st.estimate_colour, 3));
  }
  // Error graph: estimate - truth, with the truth interpolated between its sparse points (every 5th image):
  // -2 at even j, -2.5 at odd j (the estimate moves in whole steps).
  int error_hits = 0;
  for (int j = 1; j < 55; ++j) {
    const double error = (40 + j / 2) - (42 + j / 2.0);
    error_hits += colour_near_row(fig.image, static_cast<int>(std::lround(fig.error.px(j))), fig.error.py(error),
                                  st.estimate_colour);
  }
  EXPECT_EQ(error_hits, 54);
}

TEST(Plot, DarkerMeansMoreSimilar) {
  MapPlot plot = known_map();
  plot.estimate.clear();
  plot.ground_truth.clear();
  const Figure fig = render_map(plot);
  const int x = static_cast<int>(std::lround(fig.main.px(20)));
  // Column 20 covers teach 40..60 with its highest value at 50.
  const cv::Vec3b peak = fig.image.at<cv::Vec3b>(static_cast<int>(std::lround(fig.main.py(50))), x);
  const cv::Vec3b side = fig.image.at<cv::Vec3b>(static_cast<int>(std::lround(fig.main.py(44))), x);
  const cv::Vec3b edge = fig.image.at<cv::Vec3b>(static_cast<int>(std::lround(fig.main.py(40))), x);
  const cv::Vec3b blank = fig.image.at<cv::Vec3b>(static_cast<int>(std::lround(fig.main.py(90))), x);
  EXPECT_LT(peak[0], side[0]);
  EXPECT_EQ(peak[0], peak[2]);  // grey
  EXPECT_EQ(blank, cv::Vec3b(255, 255, 255));  // outside the teach window: no data, white
  EXPECT_NEAR(peak[0], 30, 2);   // highest value of its column: darkest
  EXPECT_NEAR(edge[0], 245, 2);  // lowest value: lightest grey, still distinct from blank white
}

TEST(Plot, ShiftMapUsesShiftAxis) {
  MapPlot plot = shift_map_defaults();
  for (int j = 0; j < 30; ++j) {
    MapColumn c;
    c.x = j;
    c.first_y = -20;
    c.step = 2;  // likelihood every 2 px, -20 .. +20
    for (int k = 0; k <= 20; ++k) c.values.push_back(std::exp(-std::pow(-20 + 2 * k - 6.0, 2) / 20));
    plot.columns.push_back(c);
    plot.estimate.emplace_back(j, 6);
    plot.ground_truth.emplace_back(j, 4);
  }
  const Figure fig = render_map(plot);
  EXPECT_DOUBLE_EQ(fig.main.y_min, -21);
  EXPECT_DOUBLE_EQ(fig.main.y_max, 21);
  const int x = static_cast<int>(std::lround(fig.main.px(15)));
  EXPECT_TRUE(colour_near_row(fig.image, x, fig.main.py(6), plot.style.estimate_colour));
  // Error +2 everywhere: the estimate is 2 px further left than the truth.
  EXPECT_TRUE(colour_near_row(fig.image, x, fig.error.py(2), plot.style.estimate_colour));
}

TEST(Plot, DashedLineHasGaps) {
  cv::Mat image(40, 400, CV_8UC3, cv::Scalar(255, 255, 255));
  double phase = 0;
  const cv::Scalar blue(255, 0, 0);
  draw_dashed_line(image, {10, 20}, {390, 20}, blue, 1, 8, 6, phase);
  int runs = 0, on = 0;
  bool prev = false;
  for (int x = 0; x < 400; ++x) {
    const bool hit = is_colour(image, x, 20, blue);
    on += hit;
    if (hit && !prev) ++runs;
    prev = hit;
  }
  // 380 px at period 14 = 27 dashes of 8 px (+1 px per dash end, LINE_8 draws both endpoints).
  EXPECT_GE(runs, 26);
  EXPECT_LE(runs, 28);
  EXPECT_GT(on, 380 * 8 / 14 - 10);
  EXPECT_LT(on, 380 * 9 / 14 + 10);
  EXPECT_NEAR(phase, std::fmod(380.0, 14.0), 1e-9);
}

TEST(Plot, DashPatternContinuesAcrossPolylineCorners) {
  cv::Mat a(60, 300, CV_8UC3, cv::Scalar::all(255)), b = a.clone();
  double p1 = 0, p2 = 0;
  const cv::Scalar red(0, 0, 255);
  draw_dashed_line(a, {0, 30}, {295, 30}, red, 1, 8, 6, p1);
  draw_dashed_line(b, {0, 30}, {101, 30}, red, 1, 8, 6, p2);  // same line in two pieces
  draw_dashed_line(b, {101, 30}, {295, 30}, red, 1, 8, 6, p2);
  int differ = 0;
  for (int x = 0; x < 300; ++x) differ += is_colour(a, x, 30, red) != is_colour(b, x, 30, red);
  EXPECT_LE(differ, 2);  // at most the rounding at the joint
}

TEST(Plot, EmptyAndNaNInputsDoNotCrash) {
  EXPECT_NO_THROW(render_map(MapPlot{}));
  EXPECT_NO_THROW(render_path(PathPlot{}));
  EXPECT_NO_THROW(render_lines(LinePlot{}));
  MapPlot plot;
  const double nan = std::nan("");
  plot.columns.push_back({nan, 0, 1, {1, 2, 3}});
  plot.columns.push_back({3, nan, 1, {nan, nan}});
  plot.columns.push_back({4, 0, 1, {nan, 5, nan}});
  plot.columns.push_back({5, 0, 1, {}});
  plot.estimate = {{0, nan}, {1, 2}, {nan, 3}, {3, 4}, {4, 4}};
  plot.ground_truth = {{nan, nan}};
  const Figure fig = render_map(plot);
  EXPECT_FALSE(fig.image.empty());
  PathPlot path;
  path.teach = {{0, 0}, {nan, 1}, {2, 0}};
  path.repeat = {{1, 1}};
  EXPECT_FALSE(render_path(path).image.empty());
  LinePlot lines;
  lines.series.push_back({"a", {{0, nan}, {1, 1}}, cv::Scalar(-1, -1, -1, -1), false, true});
  lines.series.push_back({"b", {}, cv::Scalar(-1, -1, -1, -1), true, false});
  EXPECT_FALSE(render_lines(lines).image.empty());
}

TEST(Plot, PathPlotKeepsEqualScale) {
  PathPlot plot;
  for (int i = 0; i <= 20; ++i) {
    plot.teach.emplace_back(i, 0.0);
    plot.repeat.emplace_back(i, 0.05 * i);
  }
  const Figure fig = render_path(plot);
  EXPECT_EQ(fig.image.cols, plot.width);
  EXPECT_EQ(fig.image.rows, plot.height);
  const double sx = (fig.main.area.width - 1) / (fig.main.x_max - fig.main.x_min);
  const double sy = (fig.main.area.height - 1) / (fig.main.y_max - fig.main.y_min);
  EXPECT_NEAR(sx, sy, 1e-9);
  // Repeat (full) line at (10, 0.5), teach (dashed) somewhere along y = 0.
  const int x = static_cast<int>(std::lround(fig.main.px(10)));
  EXPECT_TRUE(colour_near_row(fig.image, x, fig.main.py(0.5), plot.style.estimate_colour));
  int teach_hits = 0;
  for (int i = 1; i < 19; ++i) {
    teach_hits += colour_near_row(fig.image, static_cast<int>(std::lround(fig.main.px(i))), fig.main.py(0),
                                  plot.style.truth_colour);
  }
  EXPECT_GT(teach_hits, 3);
  EXPECT_LT(teach_hits, 18);
}

TEST(Plot, LinePlotPlacesPoints) {
  LinePlot plot;
  plot.x_label = "c";
  plot.y_label = "MAE";
  Series s;
  s.name = "pairing MAE";
  s.colour = cv::Scalar(0, 128, 0);
  for (int i = 1; i <= 9; ++i) s.points.emplace_back(0.1 * i, i * i * 0.1);
  plot.series.push_back(s);
  const Figure fig = render_lines(plot);
  EXPECT_EQ(fig.image.cols, plot.width);
  EXPECT_EQ(fig.image.rows, plot.height);
  for (int i = 1; i <= 9; ++i) {
    const cv::Point2d p = fig.main.to_pixel(0.1 * i, i * i * 0.1);
    EXPECT_TRUE(is_colour(fig.image, static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)), s.colour)) << i;
  }
}

// A sweep over choices (dichflow-sweep --vary initial=start_of_route,global_search): one tick per category,
// named by it, points at the category indices.
TEST(Plot, LinePlotCategoryAxisNamesItsTicks) {
  LinePlot plot;
  plot.x_label = "initial";
  plot.x_categories = {"start_of_route", "global_search"};
  Series s;
  s.colour = cv::Scalar(0, 128, 0);
  s.points = {{0, 0.9}, {1, 0.4}};
  plot.series.push_back(s);
  const Figure fig = render_lines(plot);
  EXPECT_DOUBLE_EQ(fig.main.x_min, -0.5);
  EXPECT_DOUBLE_EQ(fig.main.x_max, 1.5);
  for (const auto& p : s.points) {
    const cv::Point2d q = fig.main.to_pixel(p.x, p.y);
    EXPECT_TRUE(is_colour(fig.image, static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)), s.colour)) << p.x;
  }
  // Under each tick a name as wide as "start_of_route" (about 100 pixels), not a one-digit number (about 8).
  for (int i = 0; i < 2; ++i) {
    const int tick = static_cast<int>(std::lround(fig.main.px(i)));
    const int band = fig.main.area.y + fig.main.area.height + 8;
    int columns = 0;
    for (int x = std::max(0, tick - 80); x < std::min(fig.image.cols, tick + 80); ++x) {
      bool ink = false;
      for (int y = band; y < band + 14 && !ink; ++y) ink = fig.image.at<cv::Vec3b>(y, x)[0] < 128;
      columns += ink;
    }
    EXPECT_GT(columns, 50) << "category " << plot.x_categories[static_cast<std::size_t>(i)];
  }
}

TEST(Plot, NiceTicks) {
  EXPECT_EQ(nice_ticks(0, 100, 5), (std::vector<double>{0, 20, 40, 60, 80, 100}));
  EXPECT_EQ(nice_ticks(-3, 3, 6), (std::vector<double>{-3, -2, -1, 0, 1, 2, 3}));
  const auto small = nice_ticks(0.13, 0.52, 4);
  ASSERT_FALSE(small.empty());
  EXPECT_NEAR(small.front(), 0.2, 1e-12);
  EXPECT_TRUE(nice_ticks(1, 0).empty());
}

TEST(Plot, SavesPng) {
  const auto path = std::filesystem::temp_directory_path() / ("dichflow-plot-" + std::to_string(::getpid()) + ".png");
  const Figure fig = render_map(known_map());
  save_png(path.string(), fig.image);
  const cv::Mat back = cv::imread(path.string(), cv::IMREAD_COLOR);
  EXPECT_EQ(back.size(), fig.image.size());
  EXPECT_EQ(cv::norm(back, fig.image, cv::NORM_INF), 0.0);
  std::filesystem::remove(path);
  EXPECT_THROW(save_png("/nonexistent-dir/x.png", fig.image), std::runtime_error);
}

}  // namespace
}  // namespace dichflow::plot
