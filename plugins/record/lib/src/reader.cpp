#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <zstd.h>

#include "dichflow/record/record.hpp"
#include "format.hpp"

namespace dichflow::record {

namespace fs = std::filesystem;
using namespace detail;

namespace {

struct IndexEntry {
  std::size_t payload_offset = 0;
  ChunkHeader header;
};

// frames.bin stays open for the payload reads (see Reader::frame).
struct FileHandle {
  int fd = -1;
  ~FileHandle() {
    if (fd >= 0) ::close(fd);
  }
};

// Reads exactly `size` bytes at `offset`; false on an I/O error (errno set) or when the file ends first (errno 0).
bool read_at(int fd, unsigned char* out, std::size_t size, std::size_t offset) {
  while (size > 0) {
    const ssize_t n = ::pread(fd, out, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n == 0) errno = 0;
    if (n <= 0) return false;
    out += n;
    size -= static_cast<std::size_t>(n);
    offset += static_cast<std::size_t>(n);
  }
  return true;
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string::npos) {
      fields.push_back(line.substr(start));
      break;
    }
    fields.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
  return fields;
}

bool parse_double(const std::string& text, double& out) {
  if (text.empty() || text == "nan" || text == "NaN") {
    out = kUnknown;
    return true;
  }
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, out);
  return result.ec == std::errc() && result.ptr == end;
}

bool parse_int64(const std::string& text, std::int64_t& out) {
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, out);
  return !text.empty() && result.ec == std::errc() && result.ptr == end;
}

ZSTD_DCtx* thread_dctx() {
  // One decompression context per thread: frame() stays lock-free and allocation-free.
  struct Holder {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    ~Holder() { ZSTD_freeDCtx(ctx); }
  };
  thread_local Holder holder;
  return holder.ctx;
}

}  // namespace

struct Reader::Impl {
  std::string dir;
  OpenOptions options;
  Metadata meta;
  std::vector<std::string> extra_columns;
  std::vector<std::string> warnings;
  std::vector<FrameRow> rows;
  std::vector<IndexEntry> index;
  FileHandle file; // payloads are read with pread
  std::uint64_t digest = 0;  // frames_digest()

  // A problem the record survives; strict mode makes it fatal.
  void warn(ErrorKind kind, const std::string& message) {
    if (options.strict) throw RecordError(kind, message);
    warnings.push_back(message);
  }

  // Returns true when the scan stopped at a damaged chunk.
  // Reads the chunk headers with pread, not through a mapping: each fault on a mapped file maps the pages around it
  // too (the kernel's fault-around, 64 KiB), so touching one header per frame made the peak RSS grow by ~64 MB per
  // 1000 640x480 frames while the record was opened (the largest part of an offline repeat's peak).
  bool scan_chunks(const std::string& path, int fd, std::size_t file_size) {
    std::size_t offset = 0;
    unsigned char header[kChunkHeaderSize];
    while (offset < file_size) {
      const std::string where = path + ": chunk " + std::to_string(index.size()) + " at byte " + std::to_string(offset);
      const std::string keep = "; the record is readable up to frame index " +
                               (index.empty() ? std::string("(none)") : std::to_string(index.size() - 1));
      if (file_size - offset < kChunkHeaderSize) {
        warn(ErrorKind::CorruptFrame, where + " is truncated (header cut short, " +
                                          std::to_string(file_size - offset) + " bytes)" + keep);
        return true;
      }
      if (!read_at(fd, header, kChunkHeaderSize, offset)) throw_errno("cannot read " + path);
      ChunkHeader h;
      if (!decode_header(header, h)) {
        warn(ErrorKind::CorruptFrame, where + " is corrupt (bad magic or header CRC)" + keep);
        return true;
      }
      // A header with a valid CRC can still be nonsense (crafted, or written by a bug): bound every field
      // before it decides an allocation or an offset.
      if (!valid_cv_type(h.cv_type) || h.width == 0 || h.height == 0 || h.width > kMaxDimension || h.height > kMaxDimension) {
        warn(ErrorKind::CorruptFrame, where + " is corrupt (frame " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                                          " of OpenCV type " + std::to_string(h.cv_type) + ")" + keep);
        return true;
      }
      const std::uint64_t expected_raw = static_cast<std::uint64_t>(h.width) * h.height *
                                         CV_ELEM_SIZE(static_cast<int>(h.cv_type));
      if ((h.codec != kCodecRaw && h.codec != kCodecZstd) || h.raw_size != expected_raw || expected_raw > kMaxFrameBytes ||
          (h.codec == kCodecRaw && h.payload_size != h.raw_size)) {
        warn(ErrorKind::CorruptFrame, where + " is corrupt (inconsistent codec/size fields)" + keep);
        return true;
      }
      const std::size_t payload_offset = offset + kChunkHeaderSize;
      if (h.payload_size > file_size - payload_offset) {
        warn(ErrorKind::CorruptFrame, where + " is truncated (payload has " +
                                          std::to_string(file_size - payload_offset) + " of " +
                                          std::to_string(h.payload_size) + " bytes)" + keep);
        return true;
      }
      index.push_back({payload_offset, h});
      offset = payload_offset + h.payload_size;
    }
    // A power cut can leave a well-formed tail with garbage pixels; checking only the last payload is cheap
    // and catches it without reading the whole file at open.
    if (!index.empty()) {
      const IndexEntry& last = index.back();
      std::vector<unsigned char> payload(last.header.payload_size);
      if (!read_at(fd, payload.data(), payload.size(), last.payload_offset)) throw_errno("cannot read " + path);
      if (crc32(payload.data(), payload.size()) != last.header.payload_crc) {
        index.pop_back();
        warn(ErrorKind::CorruptFrame, path + ": last chunk (frame index " + std::to_string(index.size()) +
                                          ") fails its CRC; dropped");
        return true;
      }
    }
    return false;
  }

  void parse_table(const std::string& path) {
    // A row is under 200 bytes: 4 GiB is ~20 million frames, a week at 30 fps.
    const std::string text = read_regular(path, dir, 4ull << 30);
    if (text.empty()) throw RecordError(ErrorKind::TruncatedTable, path + " is empty (no header line)");
    std::size_t pos = text.find('\n');
    if (pos == std::string::npos) throw RecordError(ErrorKind::TruncatedTable, path + ": header line is cut short");
    std::string header_line = text.substr(0, pos);
    if (!header_line.empty() && header_line.back() == '\r') header_line.pop_back();
    const auto header = split_fields(header_line);
    if (header.size() < kStandardColumnCount) {
      throw RecordError(ErrorKind::BadTable, path + ": header has " + std::to_string(header.size()) +
                                                 " columns, expected at least the " +
                                                 std::to_string(kStandardColumnCount) + " standard ones");
    }
    for (std::size_t i = 0; i < kStandardColumnCount; ++i) {
      if (header[i] != kStandardColumns[i]) {
        throw RecordError(ErrorKind::BadTable, path + ": header column " + std::to_string(i + 1) + " is '" +
                                                   header[i] + "', expected '" + kStandardColumns[i] + "'");
      }
    }
    extra_columns.assign(header.begin() + kStandardColumnCount, header.end());

    std::size_t line_no = 1;
    std::size_t start = pos + 1;
    while (start < text.size()) {
      ++line_no;
      const std::size_t end = text.find('\n', start);
      if (end == std::string::npos) {
        // Only a crash leaves a row without its newline: drop it.
        warn(ErrorKind::TruncatedTable, path + ": last line " + std::to_string(line_no) +
                                            " is cut short (no newline); dropped");
        break;
      }
      std::string line = text.substr(start, end - start);
      start = end + 1;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const auto fields = split_fields(line);
      const std::string where = path + " line " + std::to_string(line_no);
      if (fields.size() != header.size()) {
        throw RecordError(ErrorKind::TruncatedTable, where + " has " + std::to_string(fields.size()) +
                                                         " fields, the header has " + std::to_string(header.size()));
      }
      FrameRow row;
      if (!parse_int64(fields[0], row.frame_number)) {
        throw RecordError(ErrorKind::BadTable, where + ": frame_number '" + fields[0] + "' is not an integer");
      }
      double* targets[] = {&row.timestamp, &row.v, &row.omega, &row.odom_x, &row.odom_y, &row.odom_theta};
      for (std::size_t i = 0; i < 6; ++i) {
        if (!parse_double(fields[i + 1], *targets[i])) {
          throw RecordError(ErrorKind::BadTable, where + ": " + kStandardColumns[i + 1] + " '" + fields[i + 1] +
                                                     "' is not a number");
        }
      }
      for (std::size_t i = 0; i < extra_columns.size(); ++i) {
        row.extra[extra_columns[i]] = fields[kStandardColumnCount + i];
      }
      rows.push_back(std::move(row));
    }
  }
};

Reader::Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;
Reader::~Reader() = default;

Reader Reader::open(const std::string& dir, const OpenOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    // A video or image file given where a record is expected is a common slip: say how to make a record of it.
    const bool is_file = fs::is_regular_file(dir, ec);
    throw RecordError(ErrorKind::MissingFile,
                      "record '" + dir + "' " + (is_file ? "is a file, not a record directory" : "does not exist or is not a directory") +
                          (is_file ? " (a video? import it first: dichflow run graphs/tools/import_video.yaml --set input=" + dir +
                                         " --set output=RECORD)"
                                   : ""));
  }
  auto impl = std::make_unique<Impl>();
  Impl& s = *impl;
  s.dir = dir;
  s.options = options;
  s.meta = read_metadata_file(dir);
  const std::string bin_path = join_path(dir, kFramesFile);
  const std::string csv_path = join_path(dir, kTableFile);
  for (const std::string& p : {bin_path, csv_path}) {
    if (!fs::exists(p, ec)) {
      throw RecordError(ErrorKind::MissingFile, "record '" + dir + "': " + fs::path(p).filename().string() + " is missing");
    }
  }

  std::uint64_t bin_size = 0;
  const int fd = open_regular(bin_path, dir, 0, &bin_size);
  struct stat st{};
  st.st_size = static_cast<off_t>(bin_size);
  s.file.fd = fd;  // kept open for the payload reads

  const bool damaged = s.scan_chunks(bin_path, fd, static_cast<std::size_t>(st.st_size));
  s.parse_table(csv_path);

  const std::size_t nb = s.index.size();
  const std::size_t nr = s.rows.size();
  if (nb == nr + 1) {
    // The writer puts the chunk before its row, so a crash in between leaves exactly this.
    s.index.pop_back();
    s.warn(ErrorKind::CountMismatch, "frames.bin holds one frame more than frames.csv (writer interrupted "
                                     "between the two); the extra frame is ignored");
  } else if (damaged && nr > nb) {
    s.rows.resize(nb);
    s.warn(ErrorKind::CountMismatch, "frames.csv rows from index " + std::to_string(nb) +
                                         " on are ignored: their frames are damaged");
  } else if (nb != nr) {
    throw RecordError(ErrorKind::CountMismatch, "record '" + dir + "': frame count mismatch: frames.bin holds " +
                                                    std::to_string(nb) + " complete frames but frames.csv has " +
                                                    std::to_string(nr) + " rows");
  }
  for (std::size_t i = 0; i < s.index.size(); ++i) {
    const ChunkHeader& h = s.index[i].header;
    // Every frame must be what record.yaml says (the writer fills size and type in before the first frame):
    // a reader that trusted the first chunk would hand out frames of another size or type mid-stream.
    if (s.meta.width == 0 || s.meta.pixel_type < 0) {
      throw RecordError(ErrorKind::BadMetadata, "record '" + dir + "': record.yaml gives no frame size or pixel_type (" +
                                                    std::to_string(s.meta.width) + "x" + std::to_string(s.meta.height) +
                                                    "), but frames.bin holds frames");
    }
    if (static_cast<int>(h.cv_type) != s.meta.pixel_type) {
      throw RecordError(ErrorKind::BadMetadata, "record '" + dir + "': frame index " + std::to_string(i) + " is of type " +
                                                    cv::typeToString(static_cast<int>(h.cv_type)) + " but record.yaml says pixel_type " +
                                                    cv::typeToString(s.meta.pixel_type));
    }
    if (h.frame_number != s.rows[i].frame_number) {
      throw RecordError(ErrorKind::CountMismatch, "record '" + dir + "': index " + std::to_string(i) +
                                                      ": frames.csv says frame_number " +
                                                      std::to_string(s.rows[i].frame_number) + ", frames.bin says " +
                                                      std::to_string(h.frame_number));
    }
    if (s.meta.width > 0 && (static_cast<int>(h.width) != s.meta.width || static_cast<int>(h.height) != s.meta.height)) {
      throw RecordError(ErrorKind::BadMetadata, "record '" + dir + "': frame index " + std::to_string(i) + " is " +
                                                    std::to_string(h.width) + "x" + std::to_string(h.height) +
                                                    " but record.yaml says " + std::to_string(s.meta.width) + "x" +
                                                    std::to_string(s.meta.height));
    }
  }
  // FNV-1a over each header's CRC (which covers frame number, stamp, size, type and the payload's CRC).
  std::uint64_t digest = 0xcbf29ce484222325ULL;
  for (const IndexEntry& e : s.index)
    for (int b = 0; b < 4; ++b) {
      digest ^= (e.header.header_crc >> (8 * b)) & 0xffu;
      digest *= 0x100000001b3ULL;
    }
  s.digest = digest;
  return Reader(std::move(impl));
}

std::uint64_t Reader::frames_digest() const { return impl_->digest; }

std::size_t Reader::size() const { return impl_->index.size(); }
const Metadata& Reader::metadata() const { return impl_->meta; }
const std::vector<std::string>& Reader::extra_columns() const { return impl_->extra_columns; }
const std::vector<std::string>& Reader::warnings() const { return impl_->warnings; }
const std::string& Reader::directory() const { return impl_->dir; }

const FrameRow& Reader::row(std::size_t index) const {
  if (index >= impl_->rows.size()) {
    throw std::out_of_range("Reader::row(" + std::to_string(index) + "): record has " +
                            std::to_string(impl_->rows.size()) + " frames");
  }
  return impl_->rows[index];
}

cv::Mat Reader::frame(std::size_t index) const {
  cv::Mat out;
  frame(index, out);
  return out;
}

void Reader::frame(std::size_t index, cv::Mat& out) const {
  const Impl& s = *impl_;
  if (index >= s.index.size()) {
    throw std::out_of_range("Reader::frame(" + std::to_string(index) + "): record has " +
                            std::to_string(s.index.size()) + " frames");
  }
  const IndexEntry& e = s.index[index];
  const ChunkHeader& h = e.header;
  const std::string where = s.dir + ": frame index " + std::to_string(index);
  out.create(static_cast<int>(h.height), static_cast<int>(h.width), static_cast<int>(h.cv_type));
  if (!out.isContinuous()) out = cv::Mat(static_cast<int>(h.height), static_cast<int>(h.width), static_cast<int>(h.cv_type));
  // Payloads are read with pread, not copied out of the mapping: a frame is read once per replay, and touching
  // the mapped pages cost a page fault per 4 KiB (a third of an offline run's CPU time), then an madvise to
  // give them back. pread copies from the page cache without mapping anything, so the process does not grow
  // with the file either.
  thread_local std::vector<unsigned char> packed;
  unsigned char* payload = out.data;
  if (h.codec != kCodecRaw) {
    packed.resize(h.payload_size);
    payload = packed.data();
  }
  if (!read_at(s.file.fd, payload, h.payload_size, e.payload_offset)) {
    const std::string why = errno ? std::strerror(errno) : "the file ends before them: truncated since it was opened?";
    throw RecordError(ErrorKind::CorruptFrame,
                      where + ": cannot read its " + std::to_string(h.payload_size) + " bytes from frames.bin (" + why + ")");
  }
  if (s.options.verify_crc && crc32(payload, h.payload_size) != h.payload_crc) {
    throw RecordError(ErrorKind::CorruptFrame, where + " fails its CRC check (frames.bin damaged)");
  }
  if (h.codec == kCodecRaw) return;
  const std::size_t n = ZSTD_decompressDCtx(thread_dctx(), out.data, h.raw_size, payload, h.payload_size);
  if (ZSTD_isError(n) || n != h.raw_size) {
    throw RecordError(ErrorKind::CorruptFrame, where + " does not decompress: " +
                                                   (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "wrong size"));
  }
}

}  // namespace dichflow::record
