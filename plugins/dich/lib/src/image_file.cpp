// JPEG and PNG files to 8-bit BGR, as cv::imread(IMREAD_COLOR) gives them (libjpeg-turbo with its default IDCT and
// upsampling, the decoder OpenCV uses on Debian; libpng with 16-bit samples cut to 8, palettes expanded, grey
// replicated, alpha dropped), without OpenCV's imgcodecs: loading it maps ~80 libraries (GDAL, GDCM, poppler...),
// a third of an offline repeat's peak RSS, for the two formats an image-folder teach reads.
#include "image_file.hpp"

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include <jpeglib.h>
#include <png.h>

namespace dich {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char text[JMSG_LENGTH_MAX];
};
void jpeg_error_exit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->text);
  std::longjmp(err->jump, 1);
}
void jpeg_quiet(j_common_ptr, int) {}

std::string read_jpeg(std::FILE* file, cv::Mat& out) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  err.mgr.emit_message = jpeg_quiet;
  err.text[0] = '\0';
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return err.text;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_stdio_src(&cinfo, file);
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_EXT_BGR;
  jpeg_start_decompress(&cinfo);
  out.create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width), CV_8UC3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out.ptr<std::uint8_t>(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return "";
}

[[noreturn]] void png_fail(png_structp png, png_const_charp message) {
  auto* why = static_cast<std::string*>(png_get_error_ptr(png));
  *why = message ? message : "libpng error";
  png_longjmp(png, 1);
}
void png_quiet(png_structp, png_const_charp) {}

std::string read_png(std::FILE* file, cv::Mat& out) {
  std::string why;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &why, png_fail, png_quiet);
  if (!png) return "out of memory";
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return "out of memory";
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return why;
  }
  png_init_io(png, file);
  png_read_info(png, info);
  const png_byte colour = png_get_color_type(png, info);
  if (png_get_bit_depth(png, info) == 16) png_set_strip_16(png);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (colour == PNG_COLOR_TYPE_GRAY || colour == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  if (colour & PNG_COLOR_MASK_ALPHA) png_set_strip_alpha(png);
  png_set_bgr(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  out.create(static_cast<int>(png_get_image_height(png, info)), static_cast<int>(png_get_image_width(png, info)), CV_8UC3);
  if (png_get_rowbytes(png, info) != static_cast<png_size_t>(out.cols) * 3) {
    png_destroy_read_struct(&png, &info, nullptr);
    return "unsupported PNG layout";
  }
  std::vector<png_bytep> rows(static_cast<size_t>(out.rows));
  for (int r = 0; r < out.rows; ++r) rows[static_cast<size_t>(r)] = out.ptr<png_byte>(r);
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return "";
}

}  // namespace

cv::Mat read_image_file(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) throw InputError("image folder: cannot open " + path + ": " + std::strerror(errno));
  unsigned char magic[8] = {};
  const size_t n = std::fread(magic, 1, sizeof magic, file.get());
  std::rewind(file.get());
  cv::Mat out;
  std::string why;
  if (n >= 3 && magic[0] == 0xFF && magic[1] == 0xD8 && magic[2] == 0xFF) why = read_jpeg(file.get(), out);
  else if (n == 8 && png_sig_cmp(magic, 0, 8) == 0) why = read_png(file.get(), out);
  else why = "neither a JPEG nor a PNG file (by its first bytes)";
  if (!why.empty()) throw InputError("image folder: cannot read " + path + ": " + why);
  return out;
}

}  // namespace dich
