// The PNG side of a figure: OpenCV drawing into a CV_8UC3 image.
#include <opencv2/imgproc.hpp>

#include "canvas.hpp"

namespace dichflow::plot::detail {

namespace {
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
cv::Point rounded(cv::Point2d p) { return {cvRound(p.x), cvRound(p.y)}; }
}  // namespace

void RasterCanvas::begin(cv::Size size) { image_ = cv::Mat(size, CV_8UC3, cv::Scalar(255, 255, 255)); }

cv::Mat RasterCanvas::target() const { return clipped_ ? image_(clip_) : image_; }

void RasterCanvas::line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, int thickness) {
  cv::Mat t = target();
  cv::line(t, rounded(a - offset()), rounded(b - offset()), colour, thickness, cv::LINE_8);
}

void RasterCanvas::fill(const cv::Rect& r, const cv::Scalar& colour) {
  const cv::Rect c = (r - cv::Point(clip_.x, clip_.y)) & cv::Rect(0, 0, target().cols, target().rows);
  if (c.area() > 0) target()(c).setTo(colour);
}

void RasterCanvas::outline(const cv::Rect& r, const cv::Scalar& colour) {
  cv::Mat t = target();
  cv::rectangle(t, r - cv::Point(clip_.x, clip_.y), colour, 1);
}

void RasterCanvas::dot(cv::Point2d centre, int radius, const cv::Scalar& colour) {
  cv::Mat t = target();
  cv::circle(t, rounded(centre - offset()), radius, colour, cv::FILLED, cv::LINE_8);
}

void RasterCanvas::text(const std::string& s, cv::Point anchor, double scale, int align_x, int align_y, const cv::Scalar& colour) {
  if (s.empty()) return;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(s, kFont, scale, 1, &baseline);
  const int x = anchor.x - (align_x == 0 ? size.width / 2 : align_x > 0 ? size.width : 0);
  const int y = anchor.y + (align_y == 0 ? size.height / 2 : align_y < 0 ? size.height : 0);
  cv::Mat t = target();
  cv::putText(t, s, cv::Point(x, y) - cv::Point(clip_.x, clip_.y), kFont, scale, colour, 1, cv::LINE_AA);
}

void RasterCanvas::vertical_text(const std::string& s, cv::Point centre, double scale) {
  if (s.empty()) return;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(s, kFont, scale, 1, &baseline);
  cv::Mat strip(size.height + baseline + 4, size.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(strip, s, cv::Point(2, size.height + 2), kFont, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  pixels(cv::Rect(centre.x - rotated.cols / 2, centre.y - rotated.rows / 2, rotated.cols, rotated.rows), rotated);
}

void RasterCanvas::pixels(const cv::Rect& where, const cv::Mat& bgr) {
  const cv::Rect local = where - cv::Point(clip_.x, clip_.y);
  const cv::Rect c = local & cv::Rect(0, 0, target().cols, target().rows);
  if (c.area() == 0) return;
  bgr(cv::Rect(c.x - local.x, c.y - local.y, c.width, c.height)).copyTo(target()(c));
}

void RasterCanvas::clip(const cv::Rect& area) {
  clip_ = area & cv::Rect(0, 0, image_.cols, image_.rows);
  clipped_ = true;
}

void RasterCanvas::unclip() {
  clip_ = cv::Rect();
  clipped_ = false;
}

}  // namespace dichflow::plot::detail
