// Every way open() can refuse a record, and every way it can warn and carry on.
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <future>

#include "../lib/src/format.hpp"  // to craft chunk headers with valid CRCs
#include "dichflow/record/record.hpp"
#include "test_util.hpp"

namespace dichflow::record {
namespace {

namespace fs = std::filesystem;
using test::pattern_frame;
using test::read_text;
using test::TempDir;
using test::write_text;

constexpr int kFrames = 6;

// Writes a kFrames-frame record and returns its directory.
std::string make_record(const TempDir& tmp, FrameStorage storage = FrameStorage::ChunksZstd) {
  const std::string dir = tmp / "rec";
  Metadata meta;
  meta.frames_storage = storage;
  Writer writer = Writer::create(dir, meta);
  for (int i = 0; i < kFrames; ++i) writer.append(pattern_frame(i), FrameRow{});
  writer.close();
  return dir;
}

// Byte offset of chunk i in frames.bin (all chunks of a raw record have the same size).
std::size_t raw_chunk_offset(int i) { return static_cast<std::size_t>(i) * (64 + 64 * 48 * 3); }

void expect_open_error(const std::string& dir, ErrorKind kind, const std::string& needle,
                       const OpenOptions& options = {}) {
  try {
    Reader::open(dir, options);
    ADD_FAILURE() << "expected RecordError containing '" << needle << "'";
  } catch (const RecordError& e) {
    EXPECT_EQ(static_cast<int>(e.kind()), static_cast<int>(kind)) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

std::string replace_once(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) throw std::runtime_error("'" + from + "' not in text");
  return text.replace(pos, from.size(), to);
}

void flip_byte(const std::string& path, std::size_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(&c, 1);
}

TEST(RecordErrors, MissingDirectory) {
  TempDir tmp;
  expect_open_error(tmp / "nothing-here", ErrorKind::MissingFile, "does not exist");
  // A video given instead of a record: the message says how to make a record of it.
  std::ofstream(tmp / "clip.mp4") << "not a record";
  expect_open_error(tmp / "clip.mp4", ErrorKind::MissingFile, "is a file, not a record directory (a video? import it first: dichflow run graphs/tools/import_video.yaml");
}

TEST(RecordErrors, MissingFiles) {
  for (const char* file : {"record.yaml", "frames.bin", "frames.csv"}) {
    TempDir tmp;
    const std::string dir = make_record(tmp);
    fs::remove(dir + "/" + file);
    expect_open_error(dir, ErrorKind::MissingFile, std::string(file) + " is missing");
  }
}

TEST(RecordErrors, UnknownVersion) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  write_text(dir + "/record.yaml", replace_once(read_text(dir + "/record.yaml"), "format_version: 1", "format_version: 2"));
  expect_open_error(dir, ErrorKind::UnknownVersion, "format_version 2 is not supported");
}

TEST(RecordErrors, BadMetadata) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  const std::string yaml = read_text(dir + "/record.yaml");
  write_text(dir + "/record.yaml", replace_once(yaml, "width:", "breadth:"));
  expect_open_error(dir, ErrorKind::BadMetadata, "field 'width' is missing");
  write_text(dir + "/record.yaml", replace_once(yaml, "frames_storage: chunks-zstd", "frames_storage: tape"));
  expect_open_error(dir, ErrorKind::BadMetadata, "unknown frames_storage 'tape'");
  write_text(dir + "/record.yaml", "format_version: [1\n");
  expect_open_error(dir, ErrorKind::BadMetadata, "not valid YAML");
  write_text(dir + "/record.yaml", replace_once(yaml, "width: 64", "width: 65"));
  expect_open_error(dir, ErrorKind::BadMetadata, "record.yaml says 65x48");
}

TEST(RecordErrors, EmptyTable) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  write_text(dir + "/frames.csv", "");
  expect_open_error(dir, ErrorKind::TruncatedTable, "no header line");
}

TEST(RecordErrors, TruncatedRowInTheMiddle) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  const std::string csv = read_text(dir + "/frames.csv");
  // Line 3 (frame 1) loses its last four fields.
  write_text(dir + "/frames.csv", replace_once(csv, "\n1,,,,,,\n", "\n1,,\n"));
  expect_open_error(dir, ErrorKind::TruncatedTable, "frames.csv line 3 has 3 fields, the header has 7");
}

TEST(RecordErrors, WrongHeaderAndBadValues) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  const std::string csv = read_text(dir + "/frames.csv");
  write_text(dir + "/frames.csv", replace_once(csv, "frame_number,timestamp", "frame,timestamp"));
  expect_open_error(dir, ErrorKind::BadTable, "header column 1 is 'frame', expected 'frame_number'");
  write_text(dir + "/frames.csv", replace_once(csv, "\n2,,,", "\n2,,fast,"));
  expect_open_error(dir, ErrorKind::BadTable, "line 4: v 'fast' is not a number");
  write_text(dir + "/frames.csv", replace_once(csv, "\n2,,,", "\nx2,,,"));
  expect_open_error(dir, ErrorKind::BadTable, "frame_number 'x2' is not an integer");
}

TEST(RecordErrors, CountMismatch) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  const std::string csv = read_text(dir + "/frames.csv");
  write_text(dir + "/frames.csv", replace_once(replace_once(csv, "\n4,,,,,,", ""), "\n5,,,,,,", ""));
  expect_open_error(dir, ErrorKind::CountMismatch, "frames.bin holds 6 complete frames but frames.csv has 4 rows");
  write_text(dir + "/frames.csv", csv + "6,,,,,,\n");
  expect_open_error(dir, ErrorKind::CountMismatch, "frames.bin holds 6 complete frames but frames.csv has 7 rows");
  write_text(dir + "/frames.csv", replace_once(csv, "\n3,,,", "\n33,,,"));
  expect_open_error(dir, ErrorKind::CountMismatch, "index 3: frames.csv says frame_number 33, frames.bin says 3");
}

TEST(RecordErrors, RowCutByCrashIsDroppedWithWarning) {
  TempDir tmp;
  const std::string dir = make_record(tmp);
  std::string csv = read_text(dir + "/frames.csv");
  csv.resize(csv.size() - 3);  // "5,,,," without its newline
  write_text(dir + "/frames.csv", csv);
  const Reader reader = Reader::open(dir);
  EXPECT_EQ(reader.size(), kFrames - 1u);
  ASSERT_EQ(reader.warnings().size(), 2u);  // the cut row, and the frame left without a row
  EXPECT_NE(reader.warnings()[0].find("cut short"), std::string::npos) << reader.warnings()[0];
  EXPECT_NE(reader.warnings()[1].find("one frame more"), std::string::npos) << reader.warnings()[1];
  OpenOptions strict;
  strict.strict = true;
  expect_open_error(dir, ErrorKind::TruncatedTable, "cut short", strict);
}

// A crash can cut frames.bin at any byte of the chunk being written.
TEST(RecordErrors, ChunkCutAtAnyByteKeepsTheCompleteFrames) {
  const std::size_t last = raw_chunk_offset(kFrames - 1);
  const std::size_t full = raw_chunk_offset(kFrames);
  for (std::size_t cut : {last + 1, last + 30, last + 63, last + 64, last + 65, last + 5000, full - 1}) {
    TempDir tmp;
    const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
    const std::string bin = dir + "/frames.bin";
    ASSERT_EQ(fs::file_size(bin), full);
    fs::resize_file(bin, cut);
    const Reader reader = Reader::open(dir);
    EXPECT_EQ(reader.size(), kFrames - 1u) << "cut at " << cut;
    ASSERT_FALSE(reader.warnings().empty());
    EXPECT_NE(reader.warnings()[0].find("truncated"), std::string::npos) << reader.warnings()[0];
    EXPECT_NE(reader.warnings()[0].find("readable up to frame index 4"), std::string::npos) << reader.warnings()[0];
    EXPECT_TRUE(test::same_pixels(reader.frame(kFrames - 2), pattern_frame(kFrames - 2)));
    OpenOptions strict;
    strict.strict = true;
    expect_open_error(dir, ErrorKind::CorruptFrame, "truncated", strict);
  }
}

TEST(RecordErrors, CorruptHeaderInTheMiddleStopsThere) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  flip_byte(dir + "/frames.bin", raw_chunk_offset(3) + 26);  // chunk 3's width field
  const Reader reader = Reader::open(dir);
  EXPECT_EQ(reader.size(), 3u);
  ASSERT_FALSE(reader.warnings().empty());
  EXPECT_NE(reader.warnings()[0].find("chunk 3"), std::string::npos) << reader.warnings()[0];
  EXPECT_NE(reader.warnings()[0].find("corrupt"), std::string::npos) << reader.warnings()[0];
  EXPECT_TRUE(test::same_pixels(reader.frame(2), pattern_frame(2)));
}

TEST(RecordErrors, CorruptPayloadIsReportedWhenRead) {
  for (FrameStorage storage : {FrameStorage::ChunksRaw, FrameStorage::ChunksZstd}) {
    TempDir tmp;
    const std::string dir = make_record(tmp, storage);
    // Find chunk 2's payload by walking the headers (zstd chunks differ in size).
    const std::string bin = read_text(dir + "/frames.bin");
    std::size_t offset = 0;
    for (int i = 0; i < 2; ++i) {
      std::uint64_t payload = 0;
      std::memcpy(&payload, bin.data() + offset + 40, 8);
      offset += 64 + payload;
    }
    flip_byte(dir + "/frames.bin", offset + 64 + 10);
    const Reader reader = Reader::open(dir);  // only the last payload is checked at open
    EXPECT_EQ(reader.size(), static_cast<std::size_t>(kFrames));
    try {
      reader.frame(2);
      ADD_FAILURE() << "expected CorruptFrame";
    } catch (const RecordError& e) {
      EXPECT_EQ(e.kind(), ErrorKind::CorruptFrame);
      EXPECT_NE(std::string(e.what()).find("frame index 2 fails its CRC"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(reader.frame(3));
  }
}

TEST(RecordErrors, CorruptLastPayloadIsDroppedAtOpen) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  flip_byte(dir + "/frames.bin", raw_chunk_offset(kFrames) - 1);
  const Reader reader = Reader::open(dir);
  EXPECT_EQ(reader.size(), kFrames - 1u);
  ASSERT_FALSE(reader.warnings().empty());
  EXPECT_NE(reader.warnings()[0].find("fails its CRC"), std::string::npos) << reader.warnings()[0];
}

TEST(RecordErrors, OutOfRangeAccess) {
  TempDir tmp;
  const Reader reader = Reader::open(make_record(tmp));
  EXPECT_THROW(reader.frame(kFrames), std::out_of_range);
  EXPECT_THROW(reader.row(kFrames), std::out_of_range);
}

// ---- Hostile records (issue 13): each of these hung, crashed or was read as if valid before. ----

// Runs Reader::open in another thread and fails (instead of hanging the suite) when it takes over 10 s.
void expect_open_error_soon(const std::string& dir, ErrorKind kind, const std::string& needle) {
  auto done = std::async(std::launch::async, [&] { expect_open_error(dir, kind, needle); });
  if (done.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    ADD_FAILURE() << "Reader::open(" << dir << ") still running after 10 s";
    std::_Exit(1);  // the thread cannot be cancelled; leave rather than hang
  }
  done.get();
}

TEST(RecordHostile, TableThatIsADeviceIsRefused) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  fs::remove(dir + "/frames.csv");
  fs::create_symlink("/dev/zero", dir + "/frames.csv");  // read until memory ran out before
  expect_open_error_soon(dir, ErrorKind::BadMetadata, "frames.csv is a character device, not a regular file");
}

TEST(RecordHostile, FramesFileThatIsAFifoIsRefused) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  fs::remove(dir + "/frames.bin");
  ASSERT_EQ(::mkfifo((dir + "/frames.bin").c_str(), 0600), 0);  // open() blocked for ever before
  expect_open_error_soon(dir, ErrorKind::BadMetadata, "frames.bin is a FIFO (named pipe), not a regular file");
}

TEST(RecordHostile, MetadataThatIsAFifoIsRefused) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  fs::remove(dir + "/record.yaml");
  ASSERT_EQ(::mkfifo((dir + "/record.yaml").c_str(), 0600), 0);
  expect_open_error_soon(dir, ErrorKind::BadMetadata, "record.yaml is a FIFO (named pipe), not a regular file");
}

TEST(RecordHostile, FramesFileThatIsADirectorySaysSo) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  fs::remove(dir + "/frames.bin");
  fs::create_directory(dir + "/frames.bin");  // "No such device" (from mmap) before
  expect_open_error_soon(dir, ErrorKind::BadMetadata, "frames.bin is a directory, not a regular file");
}

TEST(RecordHostile, FormatFieldIsChecked) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  const std::string yaml = read_text(dir + "/record.yaml");
  write_text(dir + "/record.yaml", replace_once(yaml, "format: dichflow-record", "format: something-else"));
  expect_open_error(dir, ErrorKind::BadMetadata, "format is 'something-else', not 'dichflow-record'");
  write_text(dir + "/record.yaml", replace_once(yaml, "format: dichflow-record\n", ""));
  expect_open_error(dir, ErrorKind::BadMetadata, "field 'format' is missing");
}

TEST(RecordHostile, PixelTypeMustMatchTheFrames) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  write_text(dir + "/record.yaml", replace_once(read_text(dir + "/record.yaml"), "pixel_type: CV_8UC3", "pixel_type: CV_8UC1"));
  expect_open_error(dir, ErrorKind::BadMetadata, "frame index 0 is of type CV_8UC3 but record.yaml says pixel_type CV_8UC1");
}

TEST(RecordHostile, NonsenseMetadataValuesAreRefused) {
  TempDir tmp;
  const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
  const std::string yaml = read_text(dir + "/record.yaml");
  write_text(dir + "/record.yaml", replace_once(yaml, "fps: 0", "fps: .nan"));
  expect_open_error(dir, ErrorKind::BadMetadata, "is not a rate");
  write_text(dir + "/record.yaml", replace_once(yaml, "parameters:", "parameters:\n  nested: {a: 1}\nx:"));
  expect_open_error(dir, ErrorKind::BadMetadata, "'parameters' must map names to single values");
}

// A chunk header whose CRC is valid but whose fields are not (crafted, or a writer bug) is refused at open:
// before, its size decided an allocation (up to 2^64 bytes) and its type an OpenCV call.
TEST(RecordHostile, HeaderWithValidCrcButImpossibleFieldsIsRefused) {
  struct Case {
    const char* what;
    void (*edit)(detail::ChunkHeader&);
  };
  const Case cases[] = {
      {"type", [](detail::ChunkHeader& h) { h.cv_type = 4095; }},
      {"size", [](detail::ChunkHeader& h) {
         h.width = 1u << 31;
         h.height = 4;
         h.codec = detail::kCodecZstd;
         h.raw_size = static_cast<std::uint64_t>(h.width) * h.height * 3;
       }},
      {"zero", [](detail::ChunkHeader& h) { h.width = 0; h.raw_size = 0; h.payload_size = 0; }},
  };
  for (const Case& c : cases) {
    TempDir tmp;
    const std::string dir = make_record(tmp, FrameStorage::ChunksRaw);
    const std::string bin = dir + "/frames.bin";
    std::string bytes = read_text(bin);
    detail::ChunkHeader h;
    ASSERT_TRUE(detail::decode_header(reinterpret_cast<const unsigned char*>(bytes.data() + raw_chunk_offset(2)), h));
    c.edit(h);
    unsigned char raw[detail::kChunkHeaderSize];
    detail::encode_header(h, raw);
    bytes.replace(raw_chunk_offset(2), detail::kChunkHeaderSize, reinterpret_cast<const char*>(raw), detail::kChunkHeaderSize);
    write_text(bin, bytes);
    Reader r = Reader::open(dir);  // warns and ends the record before the bad chunk (its rows are dropped too)
    EXPECT_EQ(r.size(), 2u) << c.what;
    ASSERT_FALSE(r.warnings().empty()) << c.what;
    EXPECT_NE(r.warnings().front().find("chunk 2"), std::string::npos) << r.warnings().front();
    expect_open_error(dir, ErrorKind::CorruptFrame, "chunk 2", OpenOptions{.strict = true});
  }
}

TEST(RecordHostile, FramesDigestTellsContentsApart) {
  TempDir a, b;
  const std::string da = make_record(a, FrameStorage::ChunksRaw), db = make_record(b, FrameStorage::ChunksRaw);
  EXPECT_EQ(Reader::open(da).frames_digest(), Reader::open(db).frames_digest());  // same frames, same digest
  // One pixel of one frame changed (and its CRC with it, as a rewrite would): another digest.
  const std::string bin = db + "/frames.bin";
  std::string bytes = read_text(bin);
  detail::ChunkHeader h;
  ASSERT_TRUE(detail::decode_header(reinterpret_cast<const unsigned char*>(bytes.data() + raw_chunk_offset(3)), h));
  bytes[raw_chunk_offset(3) + 64 + 100] ^= 1;
  h.payload_crc = detail::crc32(bytes.data() + raw_chunk_offset(3) + 64, h.payload_size);
  unsigned char raw[detail::kChunkHeaderSize];
  detail::encode_header(h, raw);
  bytes.replace(raw_chunk_offset(3), detail::kChunkHeaderSize, reinterpret_cast<const char*>(raw), detail::kChunkHeaderSize);
  write_text(bin, bytes);
  EXPECT_NE(Reader::open(da).frames_digest(), Reader::open(db).frames_digest());
}

}  // namespace
}  // namespace dichflow::record
