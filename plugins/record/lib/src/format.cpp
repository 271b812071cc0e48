#include "format.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <libdeflate.h>

#include "dichflow/record/record.hpp"

namespace dichflow::record {

std::string to_string(FrameStorage storage) {
  switch (storage) {
    case FrameStorage::ChunksZstd: return "chunks-zstd";
    case FrameStorage::ChunksRaw: return "chunks-raw";
  }
  return "?";
}

FrameStorage frame_storage_from_string(const std::string& text) {
  if (text == "chunks-zstd") return FrameStorage::ChunksZstd;
  if (text == "chunks-raw") return FrameStorage::ChunksRaw;
  throw RecordError(ErrorKind::BadMetadata,
                    "unknown frames_storage '" + text + "' (expected chunks-zstd or chunks-raw)");
}

namespace detail {

std::uint32_t crc32(const void* data, std::size_t size) {
  // The CRC-32 of zlib and gzip, computed by libdeflate: carry-less multiplication where the CPU has it, ~10x
  // zlib 1.2's table loop, which was 7 % of an offline repeat's CPU time (a 640x480 frame checked per read).
  return libdeflate_crc32(0, data, size);
}

namespace {
template <typename T>
void put(unsigned char* out, T value) {
  static_assert(sizeof(T) == 4 || sizeof(T) == 8);
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) out[i] = static_cast<unsigned char>(bits >> (8 * i));
}
template <typename T>
T get(const unsigned char* in) {
  static_assert(sizeof(T) == 4 || sizeof(T) == 8);
  std::uint64_t bits = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) bits |= static_cast<std::uint64_t>(in[i]) << (8 * i);
  T value;
  if constexpr (sizeof(T) == 4) {
    const auto b32 = static_cast<std::uint32_t>(bits);
    std::memcpy(&value, &b32, 4);
  } else {
    std::memcpy(&value, &bits, 8);
  }
  return value;
}
}  // namespace

void encode_header(const ChunkHeader& h, unsigned char out[kChunkHeaderSize]) {
  put(out + 0, h.magic);
  put(out + 4, h.codec);
  put(out + 8, h.frame_number);
  put(out + 16, h.timestamp);
  put(out + 24, h.width);
  put(out + 28, h.height);
  put(out + 32, h.cv_type);
  put(out + 36, h.payload_crc);
  put(out + 40, h.payload_size);
  put(out + 48, h.raw_size);
  put(out + 56, crc32(out, 56));
  put(out + 60, std::uint32_t{0});
}

bool decode_header(const unsigned char in[kChunkHeaderSize], ChunkHeader& h) {
  h.magic = get<std::uint32_t>(in + 0);
  if (h.magic != kChunkMagic) return false;
  h.header_crc = get<std::uint32_t>(in + 56);
  if (h.header_crc != crc32(in, 56)) return false;
  h.codec = get<std::uint32_t>(in + 4);
  h.frame_number = get<std::int64_t>(in + 8);
  h.timestamp = get<double>(in + 16);
  h.width = get<std::uint32_t>(in + 24);
  h.height = get<std::uint32_t>(in + 28);
  h.cv_type = get<std::uint32_t>(in + 32);
  h.payload_crc = get<std::uint32_t>(in + 36);
  h.payload_size = get<std::uint64_t>(in + 40);
  h.raw_size = get<std::uint64_t>(in + 48);
  h.reserved = get<std::uint32_t>(in + 60);
  return true;
}

std::string format_double(double value) {
  if (std::isnan(value)) return {};
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, result.ptr);
}

std::string join_path(const std::string& dir, const char* file) {
  if (dir.empty() || dir.back() == '/') return dir + file;
  return dir + "/" + file;
}

}  // namespace detail
}  // namespace dichflow::record
