// Small helpers shared by the io stages (no engine types here: plain std/OpenCV, unit-testable).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dichflow::io {

// "img2.png" < "img10.png": digit runs compare by value, the rest byte-wise; ties fall back to plain order.
bool natural_less(const std::string& a, const std::string& b);

// The image files a directory (extensions png jpg jpeg bmp tif tiff pgm ppm pbm webp, any case) or a glob
// pattern (* ? [..] in the file name part) names, in natural order. Throws std::runtime_error naming the
// pattern when nothing matches, the directory is missing, or a glob names a missing directory.
std::vector<std::string> list_images(const std::string& dir_or_glob);

// printf-like file name patterns with exactly one integer conversion: %d, %6d, %06d (and %% for '%').
// validate_pattern throws std::invalid_argument saying what is wrong; format_pattern fills the number in.
void validate_pattern(const std::string& pattern);
std::string format_pattern(const std::string& pattern, std::int64_t n);

// Whether an X display can be reached, judged without connecting (a HighGUI back end such as Qt aborts the
// process when it cannot connect, so it must not be tried blindly): $DISPLAY set, and for a local display
// (":N", "unix:N") its socket /tmp/.X11-unix/XN exists. `why` says what is missing.
bool display_reachable(std::string* why = nullptr);

// Shortest text that reads back as the same double ("nan" for NaN, "inf"/"-inf").
std::string format_number(double v);

}  // namespace dichflow::io
