// Internal: the byte layout of frames.bin chunks and helpers shared by the writer and the reader.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace dichflow::record::detail {

inline constexpr std::uint32_t kChunkMagic = 0x31524644u;  // bytes "DFR1" in file order
inline constexpr std::size_t kChunkHeaderSize = 64;
inline constexpr std::uint32_t kCodecRaw = 0;
inline constexpr std::uint32_t kCodecZstd = 1;

inline constexpr const char* kMetaFile = "record.yaml";
inline constexpr const char* kFramesFile = "frames.bin";
inline constexpr const char* kTableFile = "frames.csv";
inline constexpr const char* kStandardColumns[] = {"frame_number", "timestamp", "v",     "omega",
                                                   "odom_x",       "odom_y",    "odom_theta"};
inline constexpr std::size_t kStandardColumnCount = 7;

// All fields little-endian; see README.md "frames.bin".
struct ChunkHeader {
  std::uint32_t magic = kChunkMagic;
  std::uint32_t codec = kCodecRaw;
  std::int64_t frame_number = 0;
  double timestamp = 0.0;
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t cv_type = 0;
  std::uint32_t payload_crc = 0;
  std::uint64_t payload_size = 0;
  std::uint64_t raw_size = 0;
  std::uint32_t header_crc = 0;  // CRC32 of bytes 0..55
  std::uint32_t reserved = 0;
};

std::uint32_t crc32(const void* data, std::size_t size);

void encode_header(const ChunkHeader& h, unsigned char out[kChunkHeaderSize]);  // computes header_crc
// Returns false when the magic or the header CRC is wrong.
bool decode_header(const unsigned char in[kChunkHeaderSize], ChunkHeader& h);

std::string format_double(double value);  // shortest round-trip text; NaN -> ""
std::string join_path(const std::string& dir, const char* file);
std::string iso8601_now_utc();
[[noreturn]] void throw_errno(const std::string& what);  // RecordError(Io) with strerror(errno)

// Opens a file of a record for reading, refusing anything but a regular file: a FIFO would block the open or
// the read for ever, a device (/dev/zero) never ends, a directory cannot be read. Opened non-blocking and checked
// on the descriptor, so nothing swapped in between can block. `max_bytes` (0 = no limit) bounds what may be read
// whole. Throws RecordError (MissingFile, BadMetadata for the wrong kind of file, Io).
int open_regular(const std::string& path, const std::string& record_dir, std::uint64_t max_bytes, std::uint64_t* size_out);
// The whole content of a regular file (open_regular's checks and limit).
std::string read_regular(const std::string& path, const std::string& record_dir, std::uint64_t max_bytes);

// Limits on chunk header fields that a valid writer never exceeds; beyond them a header (even with a valid
// CRC: crafted, or a bug) is refused instead of allocating what it claims.
inline constexpr std::uint32_t kMaxDimension = 1u << 15;           // 32768 pixels
inline constexpr std::uint64_t kMaxFrameBytes = 1ull << 30;        // 1 GiB of pixels
bool valid_cv_type(std::uint32_t type);  // depth 8U..16F, 1..4 channels

}  // namespace dichflow::record::detail

namespace dichflow::record {
struct Metadata;
}

namespace dichflow::record::detail {

// record.yaml: written atomically (temporary file, fsync, rename) so a crash never leaves half of it.
void write_metadata_file(const std::string& dir, const Metadata& meta);
Metadata read_metadata_file(const std::string& dir);

}  // namespace dichflow::record::detail
