// A video file read in place of a record (no import step): the offline repeat and the teach memory take either.
//
// Opening indexes the file once (no decoding) to count its frames, take their timestamps and positions, and digest
// their bytes (the identity a teach cache is keyed by): an MJPEG AVI by walking its RIFF chunks, without loading
// FFmpeg at all; anything else with one demux pass of FFmpeg (~40 ms for 1200 640x480 frames), which is loaded with
// dlopen when first needed. Decoding:
//  - an all-intra MJPEG stream (what cameras and cv::VideoWriter's MJPG write) is decoded with libjpeg-turbo,
//    straight to luminance when asked (its Y component: no chroma IDCT, no colour conversion; ~2x faster than
//    FFmpeg's decoder to BGR), from any frame in any order and from several threads at once: each frame is read
//    with pread at the position the demuxer found;
//  - any other stream FFmpeg decodes is decoded in order by libavcodec and converted by libswscale (to 8-bit grey
//    or BGR): frame(i) must then be called with i increasing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

namespace dichflow::record {

/// True when `path` is a regular file (not a record directory): what the readers then open as a video.
bool is_video_file(const std::string& path);

class VideoReader {
 public:
  enum class Pixels { luminance, bgr };

  /// Throws RecordError(MissingFile) when the file is absent, RecordError(BadInput) when FFmpeg cannot read it as a
  /// video (the message says why), RecordError(CorruptFrame) when its first frame does not decode.
  static VideoReader open(const std::string& path);
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;
  ~VideoReader();

  const std::string& path() const;
  std::size_t size() const;  ///< frames (video packets) in the file
  int width() const;
  int height() const;
  double fps() const;        ///< the stream's rate (30 when the container gives none)
  /// Seconds from the stream's start (its presentation time; i / fps when the container gives none).
  double stamp(std::size_t i) const;
  /// "mjpeg (libjpeg-turbo, random access)" or "h264 (libavcodec, in order)": for the log.
  std::string decoder() const;
  /// True when frame() may be called for any i, from several threads at once (an all-intra MJPEG stream).
  bool random_access() const;
  /// Frame i as 8-bit grey (CV_8UC1) or BGR (CV_8UC3), into `out` (its buffer reused when the size fits).
  /// Without random access i must not go backwards (RecordError(BadInput) otherwise); a frame that does not decode
  /// throws RecordError(CorruptFrame) naming the file and the frame.
  void frame(std::size_t i, cv::Mat& out, Pixels pixels) const;
  /// 64-bit digest of every frame's bytes, in order.
  std::uint64_t content_digest() const;
  /// Stable text naming this content: canonical path, file size, modification time (ns), frame count and digest.
  /// A teach cache is keyed by it, so an edited or replaced video is never matched with an old cache.
  std::string identity() const;

 private:
  VideoReader();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dichflow::record
