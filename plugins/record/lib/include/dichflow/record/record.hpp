// Teach records: a directory holding record.yaml (metadata), frames.bin (append-only frame chunks) and
// frames.csv (one row per frame). The full format is specified in plugins/record/README.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace dichflow::record {

inline constexpr int kFormatVersion = 1;
inline constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();

// What went wrong, so callers (and tests) can branch without parsing messages.
enum class ErrorKind {
  Exists,          // create(): target already holds a record and overwrite was not requested
  MissingFile,     // a required file of the record is absent
  BadMetadata,     // record.yaml unreadable or a field missing / of the wrong type
  UnknownVersion,  // record.yaml format_version is not one this library reads
  TruncatedTable,  // frames.csv has no header, or a row (other than a crash-cut last one) lacks fields
  BadTable,        // frames.csv has an unparsable value or a wrong header
  CorruptFrame,    // a frame chunk failed its CRC / decode when read
  CountMismatch,   // frames.csv and frames.bin disagree beyond what a crash can explain
  BadInput,        // caller error: wrong frame size/type, non-increasing frame number, bad column value
  Io,              // an operating-system level read/write failure
};

class RecordError : public std::runtime_error {
public:
  RecordError(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

private:
  ErrorKind kind_;
};

// The default is raw: camera pixels compress unevenly with a general-purpose LZ codec (x1.08 with sensor noise,
// x1.5 on defocused images, x2.4 on smooth footage) and zstd decoding costs ~1 ms per 640x480 frame against
// ~0.1 ms for raw; docs/record-format.md "Size" has the measurements.
enum class FrameStorage {
  ChunksRaw,   // frames.bin, payload raw pixels ("chunks-raw")
  ChunksZstd,  // frames.bin, payload zstd-compressed raw pixels ("chunks-zstd"), for archiving
};
std::string to_string(FrameStorage storage);
FrameStorage frame_storage_from_string(const std::string& text);  // throws RecordError(BadMetadata)

struct Metadata {
  int format_version = kFormatVersion;
  std::string created;           // ISO 8601 UTC; the writer fills it in when empty
  std::string camera;            // free text, e.g. "Logitech C920 /dev/video0"
  int width = 0;                 // 0 = take from the first frame
  int height = 0;
  int pixel_type = -1;           // OpenCV type (CV_8UC3 ...); -1 = take from the first frame
  double fps = 0.0;              // nominal camera rate; 0 = unknown
  std::string software_version;  // given by the caller
  std::map<std::string, std::string> parameters;  // parameters in force while recording
  FrameStorage frames_storage = FrameStorage::ChunksRaw;
  int compression_level = 1;     // zstd level (ChunksZstd only; negative = zstd "fast" levels)
};

// One line of frames.csv. NaN means "unknown" and is written as an empty field.
struct FrameRow {
  std::int64_t frame_number = -1;  // camera frame number; -1 = writer uses the previous one + 1 (from 0)
  double timestamp = kUnknown;     // seconds; epoch is the source's (camera clock / video position)
  double v = kUnknown;             // commanded linear velocity, m/s
  double omega = kUnknown;         // commanded angular velocity, rad/s
  double odom_x = kUnknown;        // odometry pose, m, m, rad
  double odom_y = kUnknown;
  double odom_theta = kUnknown;
  std::map<std::string, std::string> extra;  // extra columns declared at create(); missing = empty
};

struct WriterOptions {
  bool overwrite = false;                 // replace an existing record at the target directory
  bool sync_each_frame = false;           // fdatasync both files after every frame (power-loss safety)
  std::vector<std::string> extra_columns; // names of extra frames.csv columns, in order
};

// Appends frames to a new record. Each append() leaves both files flushed to the OS, so a process killed
// at any point (kill -9) leaves a record readable up to its last complete frame.
class Writer {
public:
  static Writer create(const std::string& dir, const Metadata& meta, const WriterOptions& options = {});
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;
  ~Writer();  // closes; errors at that point are swallowed (call close() to see them)

  void append(const cv::Mat& frame, const FrameRow& row);
  void close();
  std::size_t size() const;            // frames appended so far
  const Metadata& metadata() const;    // with created / width / height / pixel_type filled in

private:
  struct Impl;
  explicit Writer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct OpenOptions {
  bool strict = false;       // turn every warning (crash-cut tail, dropped row) into a RecordError
  bool verify_crc = true;    // check each payload's CRC32 in frame(); ~0.2 ms per 640x480 colour frame
};

// Read-only, random-access view of a record. frame() and row() are safe to call concurrently.
class Reader {
public:
  static Reader open(const std::string& dir, const OpenOptions& options = {});
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  ~Reader();

  std::size_t size() const;
  const Metadata& metadata() const;
  const std::vector<std::string>& extra_columns() const;
  // Problems that did not stop the record from opening (e.g. the tail cut by a crash). Empty when clean.
  const std::vector<std::string>& warnings() const;

  cv::Mat frame(std::size_t index) const;           // a fresh Mat
  void frame(std::size_t index, cv::Mat& out) const; // reuses out's buffer when size/type match
  const FrameRow& row(std::size_t index) const;
  const std::string& directory() const;
  // A 64-bit digest of every frame's chunk header, each of which holds its frame number, time stamp, size,
  // type and the CRC32 of its pixels: records with the same digest hold the same frames, with near certainty.
  // Computed at open from the headers only (no pixel is read). Derived data (the DICH teach cache) is keyed by it.
  std::uint64_t frames_digest() const;

private:
  struct Impl;
  explicit Reader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// True when dir contains a record.yaml (does not validate it).
bool is_record(const std::string& dir);

// The luminance of a BGR frame (CV_8UC3) into grey (CV_8UC1, reusing its buffer): the values of
// cv::cvtColor(COLOR_BGR2GRAY), (3735 B + 19235 G + 9798 R + 2^14) >> 15, 16 pixels a step with AVX-512 VBMI
// where the CPU has it (a quarter of cvtColor's time; a record replay converts every frame).
void bgr_to_luminance(const cv::Mat& bgr, cv::Mat& grey);

}  // namespace dichflow::record
