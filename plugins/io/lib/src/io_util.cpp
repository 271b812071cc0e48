#include "io/io_util.hpp"

#include <glob.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace fs = std::filesystem;

namespace dichflow::io {

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])), db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare by value without overflow: skip leading zeros, then longer is larger, then lexicographic.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((i < a.size()) != (j < b.size())) return i >= a.size();
  return a < b;  // equal under natural order ("01" vs "1"): keep a total order
}

namespace {
bool has_image_extension(const fs::path& p) {
  static const std::array<const char*, 11> exts{".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".pbm", ".webp", ".jp2"};
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return std::find(exts.begin(), exts.end(), e) != exts.end();
}
}  // namespace

std::vector<std::string> list_images(const std::string& dir_or_glob) {
  std::vector<std::string> files;
  const bool is_glob = dir_or_glob.find_first_of("*?[") != std::string::npos;
  std::error_code ec;
  if (!is_glob) {
    if (!fs::exists(dir_or_glob, ec))
      throw std::runtime_error("no images: '" + dir_or_glob + "' does not exist (give a directory of images or a glob such as dir/*.png)");
    if (!fs::is_directory(dir_or_glob, ec)) {
      files.push_back(dir_or_glob);  // a single image file
      return files;
    }
    for (const auto& e : fs::directory_iterator(dir_or_glob, ec))
      if (e.is_regular_file(ec) && has_image_extension(e.path())) files.push_back(e.path().string());
    if (ec) throw std::runtime_error("cannot list directory '" + dir_or_glob + "': " + ec.message());
    if (files.empty())
      throw std::runtime_error("no images in directory '" + dir_or_glob + "' (looked for png jpg jpeg bmp tif tiff pgm ppm pbm webp jp2 files)");
  } else {
    glob_t g{};
    const int rc = ::glob(dir_or_glob.c_str(), GLOB_NOSORT, nullptr, &g);
    if (rc == 0)
      for (std::size_t i = 0; i < g.gl_pathc; ++i)
        if (fs::is_regular_file(g.gl_pathv[i], ec)) files.push_back(g.gl_pathv[i]);
    globfree(&g);
    if (rc == GLOB_NOSPACE || rc == GLOB_ABORTED) throw std::runtime_error("cannot expand '" + dir_or_glob + "' (read error or out of memory)");
    if (files.empty()) {
      const fs::path parent = fs::path(dir_or_glob).parent_path();
      std::string why = "no files match the pattern '" + dir_or_glob + "'";
      if (!parent.empty() && !fs::is_directory(parent, ec)) why += " (directory " + parent.string() + " does not exist)";
      throw std::runtime_error(why);
    }
  }
  std::sort(files.begin(), files.end(), natural_less);
  return files;
}

namespace {
// Finds the single %[0][width]d conversion; returns its [begin, end) and the zero/width flags.
struct Conversion {
  std::size_t begin = 0, end = 0;
  bool zero = false;
  int width = 0;
};
Conversion find_conversion(const std::string& p) {
  Conversion found;
  int count = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] != '%') continue;
    if (i + 1 < p.size() && p[i + 1] == '%') { ++i; continue; }
    std::size_t k = i + 1;
    Conversion c;
    c.begin = i;
    if (k < p.size() && p[k] == '0') { c.zero = true; ++k; }
    while (k < p.size() && std::isdigit(static_cast<unsigned char>(p[k]))) c.width = c.width * 10 + (p[k++] - '0');
    if (k >= p.size() || (p[k] != 'd' && p[k] != 'i' && p[k] != 'u'))
      throw std::invalid_argument("pattern '" + p + "': only %d, %Nd or %0Nd conversions are allowed (write %% for a literal %)");
    if (c.width > 20) throw std::invalid_argument("pattern '" + p + "': width above 20");
    c.end = k + 1;
    found = c;
    ++count;
    i = k;
  }
  if (count != 1)
    throw std::invalid_argument("pattern '" + p + "' must contain exactly one number conversion such as %06d (found " + std::to_string(count) + ")");
  return found;
}
std::string unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    out += s[i];
    if (s[i] == '%' && i + 1 < s.size() && s[i + 1] == '%') ++i;
  }
  return out;
}
}  // namespace

void validate_pattern(const std::string& pattern) { (void)find_conversion(pattern); }

std::string format_pattern(const std::string& pattern, std::int64_t n) {
  const Conversion c = find_conversion(pattern);
  std::string digits = std::to_string(n < 0 ? -n : n);
  const std::size_t sign = n < 0 ? 1 : 0;
  if (digits.size() + sign < static_cast<std::size_t>(c.width))
    digits.insert(0, static_cast<std::size_t>(c.width) - digits.size() - sign, c.zero ? '0' : ' ');
  if (n < 0) digits.insert(c.zero ? 0 : digits.find_first_not_of(' '), "-");
  return unescape(pattern.substr(0, c.begin)) + digits + unescape(pattern.substr(c.end));
}

bool display_reachable(std::string* why) {
  const char* d = std::getenv("DISPLAY");
  if (!d || !*d) {
    if (why) *why = "$DISPLAY is not set";
    return false;
  }
  std::string s(d);
  std::string host;
  if (auto colon = s.rfind(':'); colon != std::string::npos) {
    host = s.substr(0, colon);
    std::string num = s.substr(colon + 1);
    num = num.substr(0, num.find('.'));
    if (host.empty() || host == "unix") {
      const std::string sock = "/tmp/.X11-unix/X" + num;
      struct stat st {};
      if (::stat(sock.c_str(), &st) != 0) {
        if (why) *why = "DISPLAY=" + s + " but no X server listens there (" + sock + " is missing)";
        return false;
      }
    }
  }
  return true;
}

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace dichflow::io
