// Converting between teach records and ordinary video files / image folders.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "dichflow/record/record.hpp"

namespace dichflow::record {

struct ImportOptions {
  Metadata meta;              // camera, software_version, parameters, storage; size/type/fps filled in
  WriterOptions writer;       // overwrite, sync
  std::size_t max_frames = 0; // 0 = all
  double fps = 0.0;           // image import: required (> 0); video import: overrides the container's rate
};

// Decodes a video (cv::VideoCapture, FFmpeg back end) into a record. Frame numbers count from 0;
// timestamps are frame_number / fps (the container's pts are not trusted: many webcam files carry junk).
// Returns the number of frames written. Throws RecordError(BadInput) if the video cannot be opened.
std::size_t import_video(const std::string& video_path, const std::string& record_dir,
                         const ImportOptions& options);

// Lists the images a directory or glob pattern names, in natural order ("img2" before "img10").
// A directory yields its files with an image extension (png jpg jpeg bmp tif tiff pgm ppm webp).
std::vector<std::string> list_images(const std::string& dir_or_glob);

// Imports the images list_images() names; all must have the same size and type. Timestamps are
// frame_number / options.fps.
std::size_t import_images(const std::string& dir_or_glob, const std::string& record_dir,
                          const ImportOptions& options);

struct ExportOptions {
  std::string fourcc = "MJPG";  // 4 characters, as cv::VideoWriter::fourcc takes them
  double fps = 0.0;             // 0 = record's fps (or 30 when the record does not know it)
};

// Writes the record's frames to a video file for viewing (lossy unless the codec is lossless).
// Returns the number of frames written.
std::size_t export_video(const std::string& record_dir, const std::string& video_path,
                         const ExportOptions& options = {});

}  // namespace dichflow::record
