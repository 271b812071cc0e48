// Every way open() can refuse a record, and every way it can warn and carry on.
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace dichflow::record
