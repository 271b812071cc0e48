// Long-term memory of the teach step: the teach difference images J_0 ... J_{n-1}, computed once from the
// teach record and kept in a cache file that is memory-mapped on later start-ups.
//
// Storage per teach J: the 8-bit J itself (49152 bytes at 256x192), a coarse descriptor of 8x8 block sums
// (32x24 floats, 3 KB, used by the global search), the appearance of its newest camera frame (16x12 floats,
// 768 bytes, also for the global search) and a 56-byte entry (index, frames, stamps, the luminance mean and sd
// of its newest camera frame): ~53 KB, against
// ~1.5 MB of the 2016 code. Nothing else is stored: integral images and padded copies are derived on demand
// (TeachFeatureCache) for the few teach images a pairing window needs.
//
// Cache file: <cache_dir>/<16 hex digits>.bin, the FNV-1a hash of the sequence identity, the
// DifferenceParams and the frame count; the full key text is stored in the header and compared on open, so a
// hash collision cannot hand back the wrong record. A record's identity includes the digest of its frames'
// CRCs, so a record rewritten in place (same path, frame count and creation time) gets a cache of its own. A
// checksum over the header, key and entry table is checked at every open (a damaged one is recomputed;
// cache_note() says so), and each teach image's own check (in its entry) on its first use: a damaged J fails the
// run, naming the file, and is never used. Checking lazily keeps a cache larger than RAM paged in only as used. Files are written to a temporary name and renamed when
// complete, so a crash never leaves a half-written cache that looks valid. The file is mapped read-only and
// pages come in as used, so a record larger than RAM works (the build writes through a mapping too).
//
// Thread safety: after construction every accessor is const and safe for any number of concurrent readers.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "dich/difference_image.hpp"
#include "dich/params.hpp"

namespace dich {

/// A record of camera frames (a teach or repeat video, a folder of images...).
class FrameSequence {
 public:
  virtual ~FrameSequence() = default;
  /// Number of camera frames.
  virtual size_t size() const = 0;
  /// Frame i (CV_8UC3 BGR or CV_8UC1), 0 <= i < size().
  virtual cv::Mat frame(size_t i) const = 0;
  /// Frame i into `out`, reusing its buffer where the source can (the teach memory build reads thousands of
  /// frames; fresh buffers cost page faults). Default: out = frame(i).
  virtual void read(size_t i, cv::Mat& out) const { out = frame(i); }
  /// Camera frame number of frame i (carried into DifferenceImage::first_frame/last_frame).
  virtual std::uint64_t frame_number(size_t i) const = 0;
  /// Timestamp of frame i in seconds.
  virtual double stamp(size_t i) const = 0;
  /// Stable text that identifies the content (path + size + mtime, a content hash...): the cache key.
  virtual std::string identity() const = 0;
  /// True when frame() may be called from several threads at once (enables the parallel build).
  virtual bool concurrent_frames() const { return false; }
};

/// Where a teach J came from.
struct TeachImageInfo {
  std::uint64_t index = 0;
  std::uint64_t first_frame = 0;
  std::uint64_t last_frame = 0;
  double first_stamp = 0.0;
  double last_stamp = 0.0;
  std::uint32_t nonzero = 0;  ///< number of non-zero pixels of J
  double luminance_mean = 0.0;  ///< DifferenceImage::luminance_mean of J
  double luminance_sd = 0.0;    ///< DifferenceImage::luminance_sd of J (0 = not known)
};

struct TeachMemoryOptions {
  /// Folder of cache files (created if missing); empty = keep everything in memory, no file.
  std::string cache_dir;
  /// Build with TBB (both cores) when the sequence allows concurrent frame() calls.
  bool parallel = true;
  /// Ignore (and overwrite) an existing cache file.
  bool rebuild = false;
};

/// Coarse descriptor of a J: sums of kCoarseBlock x kCoarseBlock blocks (edge blocks partial), row-major.
void coarse_descriptor(const cv::Mat& J, std::vector<float>& out);

class TeachMemory {
 public:
  static constexpr int kCoarseBlock = 8;

  /// Loads the cache file for (sequence, params) if present and valid, otherwise computes the teach J's
  /// (J_k from frames tau*k ... tau*k+tau; floor((frames-1)/tau) of them) and writes the cache file.
  /// Throws ParameterError / InputError / Error (I/O, with the path) on failure.
  static std::shared_ptr<const TeachMemory> open(const FrameSequence& sequence, const DifferenceParams& params,
                                                 const TeachMemoryOptions& options = {});
  /// An in-memory teach memory from ready-made J's (all CV_8UC1 of params.width x params.height).
  static std::shared_ptr<const TeachMemory> from_images(const std::vector<DifferenceImage>& images,
                                                        const DifferenceParams& params);
  /// File name (without folder) that open() uses for this sequence and these parameters.
  static std::string cache_file_name(const FrameSequence& sequence, const DifferenceParams& params);
  /// The same for a sequence of this identity and frame count.
  static std::string cache_file_name(const std::string& identity, size_t frames, const DifferenceParams& params);

  ~TeachMemory();
  TeachMemory(const TeachMemory&) = delete;
  TeachMemory& operator=(const TeachMemory&) = delete;

  size_t size() const { return count_; }
  int width() const { return width_; }
  int height() const { return height_; }
  /// Teach J number k: a CV_8UC1 header over the stored bytes. READ ONLY (a mapped page faults on write);
  /// valid as long as this TeachMemory lives.
  cv::Mat image(size_t k) const;
  TeachImageInfo info(size_t k) const;
  /// Coarse descriptor of J_k: coarse_height() x coarse_width() floats.
  const float* coarse(size_t k) const;
  int coarse_width() const { return coarse_w_; }
  int coarse_height() const { return coarse_h_; }
  /// Appearance descriptor of J_k (appearance_descriptor() of its thumbnail): kAppearanceWidth x
  /// kAppearanceHeight floats, all 0 when the J carried no thumbnail.
  const float* appearance(size_t k) const;
  const DifferenceParams& params() const { return params_; }
  /// The teach's contrast: the median relative_contrast() of the teach images' last camera frames (from
  /// TeachImageInfo::luminance_mean, _sd), for the repeat's contrast match; 0 when none is known (J's made by hand
  /// without it).
  double contrast() const { return contrast_; }
  /// True when open() found a valid cache file instead of computing.
  bool from_cache() const { return from_cache_; }
  /// What open() found wrong with an existing cache file and did about it ("" when nothing): for the log.
  const std::string& cache_note() const { return note_; }
  /// Cache file path ("" when in memory).
  const std::string& path() const { return path_; }
  /// Stored bytes per teach J (image + coarse descriptor + entry).
  size_t bytes_per_image() const;
  /// Whole store size in bytes (header included).
  size_t total_bytes() const { return size_; }

 private:
  TeachMemory() = default;
  void attach(const std::uint8_t* base, size_t size);  // parse + validate header of a complete store
  // Throws Error when a part of teach image k of a cache file fails its check: its J, or its descriptors.
  static constexpr std::uint8_t kImageVerified = 1, kDescriptorsVerified = 2;
  void verify(size_t k, std::uint8_t part) const;
  void mark_all_verified();     // a store computed in this process needs no check

  DifferenceParams params_;
  std::string path_;
  bool from_cache_ = false;
  std::string note_;
  size_t count_ = 0;
  double contrast_ = 0.0;
  int width_ = 0, height_ = 0, coarse_w_ = 0, coarse_h_ = 0;
  size_t image_stride_ = 0;
  size_t descriptor_floats_ = 0;  // coarse + appearance floats per teach image
  const std::uint8_t* base_ = nullptr;
  size_t size_ = 0;
  const std::uint8_t* entries_ = nullptr;
  const float* coarse_ = nullptr;
  const std::uint8_t* images_ = nullptr;
  std::vector<std::uint8_t> owned_;  // in-memory store
  void* map_ = nullptr;              // mmap'd store
  // Per teach image: checked against its entry's check yet (once, on first use; cache files only).
  std::unique_ptr<std::atomic<std::uint8_t>[]> verified_;
  size_t map_size_ = 0;
};

/// Writes a teach memory's cache file while its record is being made: the teach network computes each J as the
/// frames arrive (add), and finish() stores them under the record's final identity and frame count, exactly
/// where and as TeachMemory::open would, so the first repeat run starts without computing anything. The J's
/// are spooled to a scratch file in the cache folder (a teach run can be long), removed by the destructor; a
/// writer destroyed without finish() (a crashed or failed run) leaves no cache file, and open() computes it.
class TeachMemoryWriter {
 public:
  /// Throws Error when the folder cannot be created or written, ParameterError on bad parameters.
  TeachMemoryWriter(std::string cache_dir, const DifferenceParams& params);
  ~TeachMemoryWriter();
  TeachMemoryWriter(const TeachMemoryWriter&) = delete;
  TeachMemoryWriter& operator=(const TeachMemoryWriter&) = delete;

  /// Appends J (J.index must be size(): the J's of one stream, in order). Throws InputError otherwise.
  void add(const DifferenceImage& J);
  size_t size() const;
  /// Writes the cache file for a sequence with this identity and `frames` camera frames (which must make exactly
  /// size() J's at tau) and returns its path. Throws InputError on a count mismatch, Error on I/O failure.
  std::string finish(const std::string& identity, size_t frames);

 private:
  struct Spool;
  std::string cache_dir_;
  DifferenceParams params_;
  std::unique_ptr<Spool> spool_;
};

}  // namespace dich
