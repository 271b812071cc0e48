// Reading the frames of an image-folder teach (ImageFolderSequence) without OpenCV's imgcodecs.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "dich/params.hpp"

namespace dich {

/// A JPEG or PNG file (told by its first bytes) as 8-bit BGR, as cv::imread(path, IMREAD_COLOR) reads it. Throws
/// InputError naming the file and why it cannot be read.
cv::Mat read_image_file(const std::string& path);

}  // namespace dich
