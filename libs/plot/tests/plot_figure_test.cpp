// Issue 14: maps carry a legend (estimate, truth), a grey-scale bar and units on every axis; every figure can
// also be written as SVG, checked here with an XML parser (expat) and for its content.
#include <expat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "dichflow/plot/plot.hpp"

namespace dichflow::plot {
namespace {

// 40 columns of a similarity map with its estimate on the diagonal and a sparse truth beside it.
MapPlot diagonal_map() {
  MapPlot plot = similarity_map_defaults();
  plot.title = "diagonal <&> map";
  for (int j = 0; j < 40; ++j) {
    MapColumn c;
    c.x = j;
    c.first_y = j;
    for (int k = 0; k < 10; ++k) c.values.push_back(-std::abs(k - 2.0));
    plot.columns.push_back(c);
    plot.estimate.emplace_back(j, j + 2);
  }
  for (int j = 0; j < 40; j += 4) plot.ground_truth.emplace_back(j, j + 3);
  return plot;
}

int count_colour(const cv::Mat& image, const cv::Rect& r, const cv::Scalar& c) {
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      n += p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
    }
  return n;
}

TEST(PlotFigure, MapLegendShowsTheEstimateAndTheDashedTruthInsideThePlot) {
  const MapPlot plot = diagonal_map();
  const Figure fig = render_map(plot);
  ASSERT_GT(fig.legend.area(), 0);
  EXPECT_EQ(fig.legend & fig.main.area, fig.legend) << "the legend sits inside the map's plot area";
  const cv::Rect top_row(fig.legend.x + 6, fig.legend.y + 4, 36, 20), bottom_row(fig.legend.x + 6, fig.legend.y + 24, 36, 20);
  const int estimate_top = count_colour(fig.image, top_row, plot.style.estimate_colour);
  const int truth_bottom = count_colour(fig.image, bottom_row, plot.style.truth_colour);
  EXPECT_GE(estimate_top, 34 * plot.style.line_thickness) << "a full estimate sample on the first row";
  EXPECT_GT(truth_bottom, 10) << "a truth sample on the second row";
  EXPECT_LT(truth_bottom, estimate_top * 0.85) << "dashed: gaps in the truth sample (8 px on, 6 off)";
  // The names are written beside the samples (dark text pixels right of them).
  cv::Mat grey;
  cv::cvtColor(fig.image(cv::Rect(fig.legend.x + 44, fig.legend.y + 2, fig.legend.width - 46, fig.legend.height - 4)), grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(grey < 100), 40);

  MapPlot no_truth = plot;
  no_truth.ground_truth.clear();
  const Figure one = render_map(no_truth);
  EXPECT_EQ(one.legend.height, fig.legend.height - 20) << "one entry: no truth, no truth entry";
  MapPlot no_lines = no_truth;
  no_lines.estimate.clear();
  EXPECT_EQ(render_map(no_lines).legend.area(), 0);
}

TEST(PlotFigure, GreyBarRunsFromTheDarkestCellAtTheTopToTheLightestAtTheBottom) {
  MapPlot plot = diagonal_map();
  const Figure fig = render_map(plot);
  ASSERT_GT(fig.grey_bar.area(), 0);
  EXPECT_GT(fig.grey_bar.x, fig.main.area.x + fig.main.area.width) << "right of the map";
  EXPECT_LE(fig.grey_bar.x + fig.grey_bar.width + 60, fig.image.cols) << "its labels fit in the figure";
  EXPECT_EQ(fig.grey_bar.y, fig.main.area.y);
  EXPECT_EQ(fig.grey_bar.height, fig.main.area.height);
  const int x = fig.grey_bar.x + fig.grey_bar.width / 2;
  auto grey_at = [&](const Figure& f, int y) {
    const cv::Vec3b p = f.image.at<cv::Vec3b>(y, x);
    EXPECT_TRUE(p[0] == p[1] && p[1] == p[2]) << "grey at row " << y;
    return static_cast<int>(p[0]);
  };
  EXPECT_EQ(grey_at(fig, fig.grey_bar.y), 30) << "highest value: the darkest grey of the cells";
  EXPECT_EQ(grey_at(fig, fig.grey_bar.y + fig.grey_bar.height - 1), 245) << "lowest value: the lightest grey";
  for (int y = fig.grey_bar.y + 1; y < fig.grey_bar.y + fig.grey_bar.height; ++y)
    ASSERT_GE(grey_at(fig, y), grey_at(fig, y - 1)) << "a gradient without steps back, row " << y;
  // The cells use the bar's greys: the darkest cell of the map is the bar's top.
  double lo = 0;
  cv::Mat cells;
  cv::cvtColor(fig.image(fig.main.area), cells, cv::COLOR_BGR2GRAY);
  cv::minMaxLoc(cells, &lo);
  EXPECT_LE(lo, 30) << "(lines are darker still)";

  plot.higher_is_darker = false;
  const Figure inverted = render_map(plot);
  EXPECT_EQ(grey_at(inverted, inverted.grey_bar.y), 245);
  EXPECT_EQ(grey_at(inverted, inverted.grey_bar.y + inverted.grey_bar.height - 1), 30);
  plot.grey_bar = false;
  const Figure bare = render_map(plot);
  EXPECT_EQ(bare.grey_bar.area(), 0);
  EXPECT_GT(bare.main.area.width, fig.main.area.width) << "the map takes the bar's room";
}

TEST(PlotFigure, EveryMapAxisAndErrorPanelNamesItsUnit) {
  const MapPlot sim = similarity_map_defaults(), shift = shift_map_defaults();
  EXPECT_EQ(sim.x_label, "repeat image (J index)");
  EXPECT_EQ(sim.y_label, "teach image (J index)");
  EXPECT_EQ(sim.error_label, "pairing error (teach images)");
  EXPECT_EQ(shift.x_label, "repeat image (J index)");
  EXPECT_EQ(shift.y_label, "shift (J px)");
  EXPECT_EQ(shift.error_label, "shift error (J px)");
}

// ---- SVG ----

struct SvgDocument {
  bool well_formed = false;
  std::string error, root;
  std::map<std::string, std::string> root_attributes;
  std::map<std::string, int> elements;  // element name -> count
  std::vector<std::string> texts;       // the character data of each <text>
  std::vector<std::string> strokes;     // stroke colours of <line>s
};

SvgDocument parse_svg(const std::string& text) {
  SvgDocument doc;
  struct State {
    SvgDocument* doc;
    bool in_text = false;
  } state{&doc};
  XML_Parser p = XML_ParserCreate("UTF-8");
  XML_SetUserData(p, &state);
  XML_SetElementHandler(
      p,
      [](void* data, const XML_Char* name, const XML_Char** attributes) {
        auto& s = *static_cast<State*>(data);
        const std::string n = name;
        if (s.doc->root.empty()) {
          s.doc->root = n;
          for (int i = 0; attributes[i]; i += 2) s.doc->root_attributes[attributes[i]] = attributes[i + 1];
        }
        ++s.doc->elements[n];
        if (n == "text") s.doc->texts.emplace_back(), s.in_text = true;
        if (n == "line")
          for (int i = 0; attributes[i]; i += 2)
            if (std::string(attributes[i]) == "stroke") s.doc->strokes.push_back(attributes[i + 1]);
      },
      [](void* data, const XML_Char* name) {
        if (std::string(name) == "text") static_cast<State*>(data)->in_text = false;
      });
  XML_SetCharacterDataHandler(p, [](void* data, const XML_Char* s, int len) {
    auto& st = *static_cast<State*>(data);
    if (st.in_text) st.doc->texts.back().append(s, static_cast<std::size_t>(len));
  });
  doc.well_formed = XML_Parse(p, text.data(), static_cast<int>(text.size()), 1) == XML_STATUS_OK;
  if (!doc.well_formed)
    doc.error = std::string(XML_ErrorString(XML_GetErrorCode(p))) + " at line " + std::to_string(XML_GetCurrentLineNumber(p));
  XML_ParserFree(p);
  return doc;
}

bool has_text(const SvgDocument& d, const std::string& t) { return std::find(d.texts.begin(), d.texts.end(), t) != d.texts.end(); }

TEST(PlotSvg, MapIsWellFormedSvgWithTheSameSizeLegendUnitsAndBar) {
  const MapPlot plot = diagonal_map();
  const Figure png = render_map(plot);
  const SvgDocument d = parse_svg(render_map_svg(plot));
  ASSERT_TRUE(d.well_formed) << d.error;
  EXPECT_EQ(d.root, "svg");
  EXPECT_EQ(d.root_attributes.at("xmlns"), "http://www.w3.org/2000/svg");
  EXPECT_EQ(d.root_attributes.at("width"), std::to_string(png.image.cols));
  EXPECT_EQ(d.root_attributes.at("height"), std::to_string(png.image.rows));
  EXPECT_TRUE(has_text(d, "diagonal <&> map: similarity map") || has_text(d, "diagonal <&> map")) << "title, escaped and read back";
  for (const char* t : {"estimate", "ground truth", "repeat image (J index)", "teach image (J index)", "pairing error (teach images)",
                        "high", "low", "similarity (per column)"})
    EXPECT_TRUE(has_text(d, t)) << "no text '" << t << "'";
  EXPECT_EQ(d.elements.at("image"), 2) << "the map's cells and the grey bar as embedded images";
  EXPECT_GE(d.elements.at("clipPath"), 2) << "lines clipped to the map and to the error panel";
  const auto red = std::count(d.strokes.begin(), d.strokes.end(), "#dc0000");
  const auto blue = std::count(d.strokes.begin(), d.strokes.end(), "#005ac8");
  EXPECT_GE(red, 39 + 1) << "the estimate's segments and its legend sample";
  EXPECT_GT(blue, 10) << "the truth's dashes";
}

TEST(PlotSvg, PathAndLinePlotsAreWellFormedWithTheirLabels) {
  PathPlot path;
  path.title = "path";
  for (int i = 0; i <= 20; ++i) path.teach.emplace_back(i * 0.5, 0), path.repeat.emplace_back(i * 0.5, 0.2 * std::exp(-i / 5.0));
  const SvgDocument p = parse_svg(render_path_svg(path));
  ASSERT_TRUE(p.well_formed) << p.error;
  for (const char* t : {"x (m)", "y (m)", "teach", "repeat"}) EXPECT_TRUE(has_text(p, t)) << t;

  LinePlot lines;
  lines.x_label = "distance travelled (m)";
  lines.y_label = "lateral error (m)";
  lines.x_categories = {"a\"b", "c & d"};
  lines.series.push_back({"lateral", {{0, 0.1}, {1, 0.05}}});
  const SvgDocument l = parse_svg(render_lines_svg(lines));
  ASSERT_TRUE(l.well_formed) << l.error;
  for (const char* t : {"distance travelled (m)", "lateral error (m)", "lateral", "a\"b", "c & d"}) EXPECT_TRUE(has_text(l, t)) << t;
  EXPECT_EQ(l.elements.at("circle"), 2) << "one marker per point";
}

TEST(PlotSvg, SaveWritesThePngAndOnRequestTheSvgBesideIt) {
  const auto dir = std::filesystem::temp_directory_path() / ("plot_svg_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const MapPlot plot = diagonal_map();
  save((dir / "a.png").string(), plot);
  EXPECT_TRUE(std::filesystem::exists(dir / "a.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.svg")) << "SVG only when asked";
  save((dir / "b.png").string(), plot, true);
  const cv::Mat b = cv::imread((dir / "b.png").string());
  EXPECT_EQ(b.cols, plot.width);
  std::ifstream in(dir / "b.svg");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_TRUE(parse_svg(text.str()).well_formed);
  save((dir / "c.svg").string(), plot);
  EXPECT_TRUE(std::filesystem::exists(dir / "c.svg"));
  EXPECT_FALSE(std::filesystem::exists(dir / "c.png"));
  EXPECT_THROW(save("/nonexistent-dir/x.svg", plot), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dichflow::plot
