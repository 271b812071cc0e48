#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <vector>

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <zstd.h>

#include "dichflow/record/record.hpp"
#include "format.hpp"

namespace dichflow::record {

namespace fs = std::filesystem;
using namespace detail;

namespace {

// Writes everything or throws; a single writev per frame keeps the chunk contiguous even when another
// process tails the file.
void write_all(int fd, struct iovec* iov, int count, const std::string& path) {
  while (count > 0) {
    const ssize_t n = ::writev(fd, iov, count);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw_errno("cannot write " + path);
    }
    auto done = static_cast<std::size_t>(n);
    while (count > 0 && done >= iov->iov_len) {
      done -= iov->iov_len;
      ++iov;
      --count;
    }
    if (count > 0) {
      iov->iov_base = static_cast<char*>(iov->iov_base) + done;
      iov->iov_len -= done;
    }
  }
}

bool valid_extra_value(const std::string& value) {
  return value.find_first_of(",\n\r\"") == std::string::npos;
}

}  // namespace

struct Writer::Impl {
  std::string dir;
  Metadata meta;
  WriterOptions options;
  int bin_fd = -1;
  int csv_fd = -1;
  std::size_t count = 0;
  std::int64_t last_frame_number = -1;
  std::vector<unsigned char> compressed;
  ZSTD_CCtx* cctx = nullptr;

  ~Impl() {
    if (bin_fd >= 0) ::close(bin_fd);
    if (csv_fd >= 0) ::close(csv_fd);
    if (cctx != nullptr) ZSTD_freeCCtx(cctx);
  }

  std::string bin_path() const { return join_path(dir, kFramesFile); }
  std::string csv_path() const { return join_path(dir, kTableFile); }

  void write_string(int fd, const std::string& text, const std::string& path) {
    struct iovec iov{const_cast<char*>(text.data()), text.size()};
    write_all(fd, &iov, 1, path);
  }

  void sync_if_asked() {
    if (!options.sync_each_frame) return;
    if (::fdatasync(bin_fd) != 0) throw_errno("cannot sync " + bin_path());
    if (::fdatasync(csv_fd) != 0) throw_errno("cannot sync " + csv_path());
  }
};

Writer::Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&&) noexcept = default;
Writer::~Writer() {
  try {
    close();
  } catch (...) {
  }
}

Writer Writer::create(const std::string& dir, const Metadata& meta_in, const WriterOptions& options) {
  if (meta_in.format_version != kFormatVersion) {
    throw RecordError(ErrorKind::BadInput, "Writer::create: only format_version " +
                                               std::to_string(kFormatVersion) + " can be written");
  }
  std::error_code ec;
  const bool has_record = fs::exists(join_path(dir, kMetaFile), ec) ||
                          fs::exists(join_path(dir, kFramesFile), ec) ||
                          fs::exists(join_path(dir, kTableFile), ec);
  if (has_record && !options.overwrite) {
    throw RecordError(ErrorKind::Exists, "record directory '" + dir +
                                             "' already holds a record; refusing to overwrite it "
                                             "(set overwrite to replace it)");
  }
  fs::create_directories(dir, ec);
  if (ec) throw RecordError(ErrorKind::Io, "cannot create directory '" + dir + "': " + ec.message());
  if (has_record) {
    // Only our own files go; anything else the user keeps in the folder is left alone.
    for (const char* name : {kMetaFile, kFramesFile, kTableFile}) fs::remove(join_path(dir, name), ec);
  }
  for (const auto& name : options.extra_columns) {
    if (name.empty() || !valid_extra_value(name)) {
      throw RecordError(ErrorKind::BadInput, "extra column name '" + name + "' is empty or contains , \" or a newline");
    }
    for (const char* standard : kStandardColumns) {
      if (name == standard) throw RecordError(ErrorKind::BadInput, "extra column '" + name + "' duplicates a standard column");
    }
  }

  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  impl->meta = meta_in;
  impl->options = options;
  if (impl->meta.created.empty()) impl->meta.created = iso8601_now_utc();
  if (impl->meta.frames_storage == FrameStorage::ChunksZstd) {
    impl->cctx = ZSTD_createCCtx();
    if (impl->cctx == nullptr) throw RecordError(ErrorKind::Io, "ZSTD_createCCtx failed");
    ZSTD_CCtx_setParameter(impl->cctx, ZSTD_c_compressionLevel, impl->meta.compression_level);
  }

  // record.yaml first: a record killed before its first frame is still a valid, empty record.
  write_metadata_file(dir, impl->meta);
  impl->bin_fd = ::open(impl->bin_path().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (impl->bin_fd < 0) throw_errno("cannot create " + impl->bin_path());
  impl->csv_fd = ::open(impl->csv_path().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (impl->csv_fd < 0) throw_errno("cannot create " + impl->csv_path());
  std::string header;
  for (std::size_t i = 0; i < kStandardColumnCount; ++i) {
    if (i > 0) header += ',';
    header += kStandardColumns[i];
  }
  for (const auto& name : options.extra_columns) header += "," + name;
  header += '\n';
  impl->write_string(impl->csv_fd, header, impl->csv_path());
  if (options.sync_each_frame) impl->sync_if_asked();
  return Writer(std::move(impl));
}

void Writer::append(const cv::Mat& frame_in, const FrameRow& row) {
  if (!impl_ || impl_->bin_fd < 0) throw RecordError(ErrorKind::BadInput, "Writer::append on a closed writer");
  Impl& s = *impl_;
  if (frame_in.empty()) throw RecordError(ErrorKind::BadInput, "Writer::append: empty frame");
  if (frame_in.dims != 2) throw RecordError(ErrorKind::BadInput, "Writer::append: frame is not 2-D");

  const bool first = s.count == 0;
  if (first && (s.meta.width == 0 || s.meta.height == 0 || s.meta.pixel_type < 0)) {
    if (s.meta.width == 0) s.meta.width = frame_in.cols;
    if (s.meta.height == 0) s.meta.height = frame_in.rows;
    if (s.meta.pixel_type < 0) s.meta.pixel_type = frame_in.type();
    // Rewritten before the first chunk lands, so record.yaml never disagrees with a stored frame.
    write_metadata_file(s.dir, s.meta);
  }
  if (frame_in.cols != s.meta.width || frame_in.rows != s.meta.height || frame_in.type() != s.meta.pixel_type) {
    throw RecordError(ErrorKind::BadInput,
                      "Writer::append: frame " + std::to_string(frame_in.cols) + "x" + std::to_string(frame_in.rows) +
                          " " + cv::typeToString(frame_in.type()) + " does not match the record's " +
                          std::to_string(s.meta.width) + "x" + std::to_string(s.meta.height) + " " +
                          cv::typeToString(s.meta.pixel_type));
  }
  const std::int64_t number = row.frame_number >= 0 ? row.frame_number : s.last_frame_number + 1;
  if (number <= s.last_frame_number) {
    throw RecordError(ErrorKind::BadInput, "Writer::append: frame_number " + std::to_string(number) +
                                               " is not greater than the previous one (" +
                                               std::to_string(s.last_frame_number) + ")");
  }
  for (const auto& [name, value] : row.extra) {
    if (std::find(s.options.extra_columns.begin(), s.options.extra_columns.end(), name) ==
        s.options.extra_columns.end()) {
      throw RecordError(ErrorKind::BadInput, "Writer::append: extra column '" + name + "' was not declared at create()");
    }
    if (!valid_extra_value(value)) {
      throw RecordError(ErrorKind::BadInput, "Writer::append: value of column '" + name + "' contains , \" or a newline");
    }
  }

  // Build the CSV row before touching the files, so a bad value cannot leave a chunk without its row.
  std::string line = std::to_string(number);
  for (double value : {row.timestamp, row.v, row.omega, row.odom_x, row.odom_y, row.odom_theta}) {
    line += ',';
    line += format_double(value);
  }
  for (const auto& name : s.options.extra_columns) {
    line += ',';
    if (auto it = row.extra.find(name); it != row.extra.end()) line += it->second;
  }
  line += '\n';

  const cv::Mat frame = frame_in.isContinuous() ? frame_in : frame_in.clone();
  const std::size_t raw_size = frame.total() * frame.elemSize();
  const void* payload = frame.data;
  std::size_t payload_size = raw_size;
  ChunkHeader h;
  h.codec = kCodecRaw;
  if (s.meta.frames_storage == FrameStorage::ChunksZstd) {
    s.compressed.resize(ZSTD_compressBound(raw_size));
    const std::size_t n = ZSTD_compress2(s.cctx, s.compressed.data(), s.compressed.size(), frame.data, raw_size);
    if (ZSTD_isError(n)) throw RecordError(ErrorKind::Io, std::string("zstd compression failed: ") + ZSTD_getErrorName(n));
    h.codec = kCodecZstd;
    payload = s.compressed.data();
    payload_size = n;
  }
  h.frame_number = number;
  h.timestamp = row.timestamp;
  h.width = static_cast<std::uint32_t>(frame.cols);
  h.height = static_cast<std::uint32_t>(frame.rows);
  h.cv_type = static_cast<std::uint32_t>(frame.type());
  h.payload_size = payload_size;
  h.raw_size = raw_size;
  h.payload_crc = crc32(payload, payload_size);
  unsigned char header[kChunkHeaderSize];
  encode_header(h, header);

  // Chunk before row: after a crash frames.bin holds at most one frame more than frames.csv, which the
  // reader recognises and drops.
  struct iovec iov[2] = {{header, kChunkHeaderSize}, {const_cast<void*>(payload), payload_size}};
  write_all(s.bin_fd, iov, 2, s.bin_path());
  s.write_string(s.csv_fd, line, s.csv_path());
  s.sync_if_asked();
  s.last_frame_number = number;
  ++s.count;
}

void Writer::close() {
  if (!impl_) return;
  Impl& s = *impl_;
  int failed = 0;
  std::string what;
  for (int* fd : {&s.bin_fd, &s.csv_fd}) {
    if (*fd < 0) continue;
    if (::fsync(*fd) != 0 && failed == 0) { failed = errno; what = "sync"; }
    if (::close(*fd) != 0 && failed == 0) { failed = errno; what = "close"; }
    *fd = -1;
  }
  if (failed != 0) {
    errno = failed;
    throw_errno("cannot " + what + " record '" + s.dir + "'");
  }
}

std::size_t Writer::size() const { return impl_ ? impl_->count : 0; }
const Metadata& Writer::metadata() const { return impl_->meta; }

bool is_record(const std::string& dir) {
  std::error_code ec;
  return fs::exists(join_path(dir, kMetaFile), ec);
}

}  // namespace dichflow::record
