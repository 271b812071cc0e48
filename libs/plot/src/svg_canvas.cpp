// The SVG side of a figure: lines, text and frames as vector elements (scalable, editable for papers); pixel
// data (a map's grey cells, the grey bar) as embedded PNG images drawn without smoothing.
#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "canvas.hpp"

namespace dichflow::plot::detail {

namespace {

// OpenCV's Hershey simplex font at scale 1 is ~22 px from baseline to cap; a sans-serif's cap is ~0.72 em.
constexpr double kFontPxPerScale = 30.0;
constexpr double kCapHeight = 0.72;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  std::string s = b;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

std::string colour_of(const cv::Scalar& bgr) {
  char b[8];
  auto c = [](double v) { return static_cast<unsigned>(std::clamp(v, 0.0, 255.0) + 0.5); };
  std::snprintf(b, sizeof b, "#%02x%02x%02x", c(bgr[2]), c(bgr[1]), c(bgr[0]));
  return b;
}

std::string escaped(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned a = static_cast<unsigned char>(bytes[i]);
    const unsigned b = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const unsigned c = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const unsigned n = (a << 16) | (b << 8) | c;
    out += digits[(n >> 18) & 63];
    out += digits[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? digits[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? digits[n & 63] : '=';
  }
  return out;
}

// Raster pixel centres sit at integer coordinates; in the SVG they are at +0.5.
double at(double v) { return v + 0.5; }

}  // namespace

void SvgCanvas::begin(cv::Size size) {
  const std::string w = std::to_string(size.width), h = std::to_string(size.height);
  out_ = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" version=\"1.1\" width=\"" + w +
         "\" height=\"" + h + "\" viewBox=\"0 0 " + w + " " + h +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n"
         "<rect x=\"0\" y=\"0\" width=\"" + w + "\" height=\"" + h + "\" fill=\"#ffffff\"/>\n";
}

void SvgCanvas::line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, int thickness) {
  out_ += "<line x1=\"" + num(at(a.x)) + "\" y1=\"" + num(at(a.y)) + "\" x2=\"" + num(at(b.x)) + "\" y2=\"" + num(at(b.y)) +
          "\" stroke=\"" + colour_of(colour) + "\" stroke-width=\"" + std::to_string(thickness) + "\" stroke-linecap=\"square\"/>\n";
}

void SvgCanvas::fill(const cv::Rect& r, const cv::Scalar& colour) {
  out_ += "<rect x=\"" + std::to_string(r.x) + "\" y=\"" + std::to_string(r.y) + "\" width=\"" + std::to_string(r.width) +
          "\" height=\"" + std::to_string(r.height) + "\" fill=\"" + colour_of(colour) + "\"/>\n";
}

void SvgCanvas::outline(const cv::Rect& r, const cv::Scalar& colour) {
  out_ += "<rect x=\"" + num(at(r.x)) + "\" y=\"" + num(at(r.y)) + "\" width=\"" + std::to_string(r.width - 1) + "\" height=\"" +
          std::to_string(r.height - 1) + "\" fill=\"none\" stroke=\"" + colour_of(colour) + "\" stroke-width=\"1\"/>\n";
}

void SvgCanvas::dot(cv::Point2d centre, int radius, const cv::Scalar& colour) {
  out_ += "<circle cx=\"" + num(at(centre.x)) + "\" cy=\"" + num(at(centre.y)) + "\" r=\"" + std::to_string(radius) + "\" fill=\"" +
          colour_of(colour) + "\"/>\n";
}

void SvgCanvas::text(const std::string& s, cv::Point anchor, double scale, int align_x, int align_y, const cv::Scalar& colour) {
  if (s.empty()) return;
  const double size = kFontPxPerScale * scale, cap = kCapHeight * size;
  const double y = anchor.y + (align_y < 0 ? cap : align_y == 0 ? cap / 2 : 0);
  const char* anchor_kind = align_x < 0 ? "start" : align_x == 0 ? "middle" : "end";
  out_ += "<text x=\"" + num(anchor.x) + "\" y=\"" + num(y) + "\" font-size=\"" + num(size) + "\" text-anchor=\"" + anchor_kind +
          "\" fill=\"" + colour_of(colour) + "\">" + escaped(s) + "</text>\n";
}

void SvgCanvas::vertical_text(const std::string& s, cv::Point centre, double scale) {
  if (s.empty()) return;
  const double size = kFontPxPerScale * scale;
  out_ += "<text transform=\"translate(" + num(centre.x) + " " + num(centre.y) + ") rotate(-90)\" y=\"" + num(kCapHeight * size / 2) +
          "\" font-size=\"" + num(size) + "\" text-anchor=\"middle\" fill=\"#000000\">" + escaped(s) + "</text>\n";
}

void SvgCanvas::pixels(const cv::Rect& where, const cv::Mat& bgr) {
  out_ += "<image x=\"" + std::to_string(where.x) + "\" y=\"" + std::to_string(where.y) + "\" width=\"" + std::to_string(where.width) +
          "\" height=\"" + std::to_string(where.height) +
          "\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" xlink:href=\"data:image/png;base64," +
          base64(encode_png(bgr, "SVG image")) + "\"/>\n";
}

void SvgCanvas::clip(const cv::Rect& area) {
  if (open_group_) unclip();
  const std::string id = "clip" + std::to_string(++clips_);
  out_ += "<clipPath id=\"" + id + "\"><rect x=\"" + std::to_string(area.x) + "\" y=\"" + std::to_string(area.y) + "\" width=\"" +
          std::to_string(area.width) + "\" height=\"" + std::to_string(area.height) + "\"/></clipPath>\n<g clip-path=\"url(#" + id +
          ")\">\n";
  open_group_ = true;
}

void SvgCanvas::unclip() {
  if (open_group_) out_ += "</g>\n";
  open_group_ = false;
}

std::string SvgCanvas::finish() {
  unclip();
  return out_ + "</svg>\n";
}

}  // namespace dichflow::plot::detail
