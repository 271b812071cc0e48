// Where a figure is drawn. The layouts in plot.cpp make the same calls for the PNG (RasterCanvas: OpenCV pixels)
// and the SVG (SvgCanvas: vector elements), so the two files of a figure cannot drift apart. Coordinates are
// figure pixels, x right, y down; a raster pixel (i, j) covers [i, i+1) x [j, j+1) in the SVG.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

namespace dichflow::plot::detail {

class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void begin(cv::Size size) = 0;  // a white figure of this size
  virtual void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, int thickness) = 0;
  virtual void fill(const cv::Rect& r, const cv::Scalar& colour) = 0;
  virtual void outline(const cv::Rect& r, const cv::Scalar& colour) = 0;  // 1 px, on the rectangle's edge pixels
  virtual void dot(cv::Point2d centre, int radius, const cv::Scalar& colour) = 0;  // filled circle
  // align_x: -1 left of, 0 centred on, 1 right of anchor; align_y: -1 top, 0 middle, 1 baseline at anchor.
  virtual void text(const std::string& s, cv::Point anchor, double scale, int align_x, int align_y, const cv::Scalar& colour) = 0;
  virtual void vertical_text(const std::string& s, cv::Point centre, double scale) = 0;  // reading bottom-up
  virtual void pixels(const cv::Rect& where, const cv::Mat& bgr) = 0;  // an 8-bit BGR image placed 1:1 (map cells, grey bar)
  // Drawing between clip() and unclip() stays inside `area` (lines leaving a plot area end at its frame).
  virtual void clip(const cv::Rect& area) = 0;
  virtual void unclip() = 0;
};

class RasterCanvas final : public Canvas {
 public:
  explicit RasterCanvas(cv::Mat& image) : image_(image) {}
  void begin(cv::Size size) override;
  void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, int thickness) override;
  void fill(const cv::Rect& r, const cv::Scalar& colour) override;
  void outline(const cv::Rect& r, const cv::Scalar& colour) override;
  void dot(cv::Point2d centre, int radius, const cv::Scalar& colour) override;
  void text(const std::string& s, cv::Point anchor, double scale, int align_x, int align_y, const cv::Scalar& colour) override;
  void vertical_text(const std::string& s, cv::Point centre, double scale) override;
  void pixels(const cv::Rect& where, const cv::Mat& bgr) override;
  void clip(const cv::Rect& area) override;
  void unclip() override;

 private:
  cv::Mat target() const;  // the image, or its clip area
  cv::Point2d offset() const { return {static_cast<double>(clip_.x), static_cast<double>(clip_.y)}; }
  cv::Mat& image_;
  cv::Rect clip_;
  bool clipped_ = false;
};

class SvgCanvas final : public Canvas {
 public:
  void begin(cv::Size size) override;
  void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, int thickness) override;
  void fill(const cv::Rect& r, const cv::Scalar& colour) override;
  void outline(const cv::Rect& r, const cv::Scalar& colour) override;
  void dot(cv::Point2d centre, int radius, const cv::Scalar& colour) override;
  void text(const std::string& s, cv::Point anchor, double scale, int align_x, int align_y, const cv::Scalar& colour) override;
  void vertical_text(const std::string& s, cv::Point centre, double scale) override;
  void pixels(const cv::Rect& where, const cv::Mat& bgr) override;
  void clip(const cv::Rect& area) override;
  void unclip() override;
  std::string finish();  // the document

 private:
  std::string out_;
  int clips_ = 0;
  bool open_group_ = false;
};

// The PNG file's bytes (libpng); throws std::runtime_error starting with `what` on failure.
std::string encode_png(const cv::Mat& image, const std::string& what);

}  // namespace dichflow::plot::detail
