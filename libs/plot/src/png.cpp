// Figure files: PNG through libpng rather than cv::imwrite (OpenCV's imgcodecs pulls in ~80 libraries - GDAL,
// GDCM, poppler... - whose loading alone was a third of an offline repeat's peak RSS, docs/performance.md; PNG
// is all plots need), and SVG text.
#include <csetjmp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <png.h>

#include "canvas.hpp"
#include "dichflow/plot/plot.hpp"

namespace dichflow::plot {

namespace {

struct PngWriter {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWriter() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
  }
};

[[noreturn]] void png_fail(png_structp png, png_const_charp message) {
  auto* why = static_cast<std::string*>(png_get_error_ptr(png));
  *why = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void png_quiet(png_structp, png_const_charp) {}
void png_append(png_structp png, png_bytep data, png_size_t size) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), size);
}
void png_no_flush(png_structp) {}

void write_file(const std::string& path, const std::string& bytes, const char* who) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error(std::string(who) + ": cannot write '" + path + "': " + std::strerror(errno));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() && std::fflush(f) == 0;
  const int saved = errno;
  std::fclose(f);
  if (!ok) throw std::runtime_error(std::string(who) + ": cannot write '" + path + "': " + std::strerror(saved));
}

}  // namespace

namespace detail {

std::string encode_png(const cv::Mat& image, const std::string& what) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4))
    throw std::runtime_error(what + ": only 8-bit grey, BGR or BGRA images (got " +
                             (image.empty() ? std::string("an empty image") : cv::typeToString(image.type())) + ")");
  std::string bytes, why;
  PngWriter w;
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &why, png_fail, png_quiet);
  if (w.png) w.info = png_create_info_struct(w.png);
  if (!w.png || !w.info) throw std::runtime_error(what + ": out of memory");
  // Nothing with a destructor is made between setjmp and the last libpng call.
  if (setjmp(png_jmpbuf(w.png))) throw std::runtime_error(what + ": " + why);
  png_set_write_fn(w.png, &bytes, png_append, png_no_flush);
  png_set_compression_level(w.png, 3);  // as cv::imwrite's default: fast, plots compress well anyway
  png_set_IHDR(w.png, w.info, static_cast<png_uint_32>(image.cols), static_cast<png_uint_32>(image.rows), 8,
               image.channels() == 1 ? PNG_COLOR_TYPE_GRAY : image.channels() == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(w.png, w.info);
  if (image.channels() > 1) png_set_bgr(w.png);
  for (int r = 0; r < image.rows; ++r) png_write_row(w.png, const_cast<png_bytep>(image.ptr<png_byte>(r)));
  png_write_end(w.png, nullptr);
  return bytes;
}

}  // namespace detail

void save_png(const std::string& path, const cv::Mat& image) {
  write_file(path, detail::encode_png(image, "save_png: cannot write '" + path + "'"), "save_png");
}

void save_svg(const std::string& path, const std::string& svg) { write_file(path, svg, "save_svg"); }

}  // namespace dichflow::plot
