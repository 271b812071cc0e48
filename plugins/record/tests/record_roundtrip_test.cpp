#include <cmath>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <regex>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "dichflow/record/record.hpp"
#include "test_util.hpp"

namespace dichflow::record {
namespace {

using test::pattern_frame;
using test::same_pixels;
using test::TempDir;

bool same_value(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

Metadata sample_meta(FrameStorage storage) {
  Metadata meta;
  meta.camera = "test camera: C920";
  meta.fps = 29.97;
  meta.software_version = "1.0";  // looks like a number: must come back as the same string
  meta.parameters = {{"delta", "0.1"}, {"tau", "5"}, {"note", "key: with colon"}};
  meta.frames_storage = storage;
  return meta;
}

class RoundTrip : public ::testing::TestWithParam<FrameStorage> {};

TEST_P(RoundTrip, PixelsRowsAndMetadataComeBackIdentical) {
  TempDir tmp;
  const std::string dir = tmp / "rec";
  std::vector<cv::Mat> frames;
  std::vector<FrameRow> rows;
  {
    WriterOptions options;
    options.extra_columns = {"label", "score"};
    Writer writer = Writer::create(dir, sample_meta(GetParam()), options);
    for (int i = 0; i < 12; ++i) {
      FrameRow row;
      row.frame_number = 3 * i + 1;  // gaps, as when the teach recorder skips frames while standing still
      row.timestamp = 1700000000.0 + i / 29.97;
      row.v = i % 3 == 0 ? kUnknown : 0.3;
      row.omega = -0.1 * i;
      row.odom_x = 0.1 + i * 0.01;
      row.odom_y = i % 2 ? kUnknown : 1e-17;
      row.odom_theta = std::nextafter(1.0, 2.0);  // needs all 17 digits to round-trip
      if (i % 2 == 0) row.extra["label"] = "frame" + std::to_string(i);
      row.extra["score"] = std::to_string(i * 7);
      frames.push_back(pattern_frame(i));
      writer.append(frames.back(), row);
      rows.push_back(row);
    }
    EXPECT_EQ(writer.size(), 12u);
    writer.close();
  }
  const Reader reader = Reader::open(dir);
  EXPECT_TRUE(reader.warnings().empty());
  ASSERT_EQ(reader.size(), frames.size());
  const Metadata& meta = reader.metadata();
  EXPECT_EQ(meta.format_version, 1);
  EXPECT_EQ(meta.camera, "test camera: C920");
  EXPECT_EQ(meta.width, 64);
  EXPECT_EQ(meta.height, 48);
  EXPECT_EQ(meta.pixel_type, CV_8UC3);
  EXPECT_DOUBLE_EQ(meta.fps, 29.97);
  EXPECT_EQ(meta.software_version, "1.0");
  EXPECT_EQ(meta.parameters, sample_meta(GetParam()).parameters);
  EXPECT_EQ(meta.frames_storage, GetParam());
  EXPECT_TRUE(std::regex_match(meta.created, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)"))) << meta.created;
  EXPECT_EQ(reader.extra_columns(), (std::vector<std::string>{"label", "score"}));
  // Read out of order: the index makes every frame directly addressable.
  for (std::size_t i : {11u, 0u, 5u, 6u, 1u, 10u, 2u, 3u, 4u, 7u, 8u, 9u}) {
    EXPECT_TRUE(same_pixels(reader.frame(i), frames[i])) << "frame " << i;
    const FrameRow& got = reader.row(i);
    const FrameRow& want = rows[i];
    EXPECT_EQ(got.frame_number, want.frame_number);
    EXPECT_TRUE(same_value(got.timestamp, want.timestamp)) << i;
    EXPECT_TRUE(same_value(got.v, want.v)) << i;
    EXPECT_TRUE(same_value(got.omega, want.omega)) << i;
    EXPECT_TRUE(same_value(got.odom_x, want.odom_x)) << i;
    EXPECT_TRUE(same_value(got.odom_y, want.odom_y)) << i;
    EXPECT_TRUE(same_value(got.odom_theta, want.odom_theta)) << i;
    EXPECT_EQ(got.extra.at("score"), want.extra.at("score"));
    EXPECT_EQ(got.extra.at("label"), i % 2 == 0 ? want.extra.at("label") : std::string());
  }
  // The buffer-reusing overload gives the same pixels.
  cv::Mat reused;
  reader.frame(4, reused);
  const uchar* buffer = reused.data;
  reader.frame(7, reused);
  EXPECT_EQ(reused.data, buffer);
  EXPECT_TRUE(same_pixels(reused, frames[7]));
}

INSTANTIATE_TEST_SUITE_P(Storage, RoundTrip, ::testing::Values(FrameStorage::ChunksZstd, FrameStorage::ChunksRaw),
                         [](const auto& info) { return info.param == FrameStorage::ChunksZstd ? "zstd" : "raw"; });

TEST(Record, OtherPixelTypesRoundTrip) {
  for (int type : {CV_8UC1, CV_16UC1, CV_32FC1, CV_8UC4}) {
    TempDir tmp;
    Writer writer = Writer::create(tmp / "rec", Metadata{});
    std::vector<cv::Mat> frames;
    for (int i = 0; i < 3; ++i) {
      frames.push_back(pattern_frame(i, 33, 17, type));  // odd sizes on purpose
      writer.append(frames.back(), FrameRow{});
    }
    writer.close();
    const Reader reader = Reader::open(tmp / "rec");
    ASSERT_EQ(reader.size(), 3u);
    EXPECT_EQ(reader.metadata().pixel_type, type);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_TRUE(same_pixels(reader.frame(i), frames[i])) << cv::typeToString(type);
      EXPECT_EQ(reader.row(i).frame_number, static_cast<std::int64_t>(i));  // assigned by the writer
    }
  }
}

TEST(Record, NonContinuousInputIsStoredCorrectly) {
  TempDir tmp;
  const cv::Mat big = pattern_frame(1, 100, 80);
  const cv::Mat roi = big(cv::Rect(10, 5, 64, 48));
  ASSERT_FALSE(roi.isContinuous());
  Writer writer = Writer::create(tmp / "rec", Metadata{});
  writer.append(roi, FrameRow{});
  writer.close();
  EXPECT_TRUE(same_pixels(Reader::open(tmp / "rec").frame(0), roi));
}

TEST(Record, EmptyRecordOpens) {
  TempDir tmp;
  Writer::create(tmp / "rec", Metadata{}).close();
  const Reader reader = Reader::open(tmp / "rec");
  EXPECT_EQ(reader.size(), 0u);
  EXPECT_TRUE(reader.warnings().empty());
  EXPECT_THROW(reader.frame(0), std::out_of_range);
}

TEST(Record, RefusesToOverwriteUnlessAsked) {
  TempDir tmp;
  const std::string dir = tmp / "rec";
  {
    Writer writer = Writer::create(dir, Metadata{});
    writer.append(pattern_frame(0), FrameRow{});
  }
  test::write_text(tmp / "rec/notes.txt", "keep me");
  try {
    Writer::create(dir, Metadata{});
    FAIL() << "expected RecordError";
  } catch (const RecordError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Exists);
    EXPECT_NE(std::string(e.what()).find("refusing to overwrite"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
  EXPECT_EQ(Reader::open(dir).size(), 1u);  // the refused create() did not touch it
  WriterOptions options;
  options.overwrite = true;
  Writer::create(dir, Metadata{}, options).close();
  EXPECT_EQ(Reader::open(dir).size(), 0u);
  EXPECT_EQ(test::read_text(tmp / "rec/notes.txt"), "keep me");
}

TEST(Record, RejectsBadAppendsWithoutDamagingTheRecord) {
  TempDir tmp;
  WriterOptions options;
  options.extra_columns = {"tag"};
  Writer writer = Writer::create(tmp / "rec", Metadata{}, options);
  FrameRow row;
  row.frame_number = 10;
  writer.append(pattern_frame(0), row);
  auto expect_bad = [&](const cv::Mat& frame, const FrameRow& r, const std::string& needle) {
    try {
      writer.append(frame, r);
      ADD_FAILURE() << "expected RecordError containing '" << needle << "'";
    } catch (const RecordError& e) {
      EXPECT_EQ(e.kind(), ErrorKind::BadInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_bad(pattern_frame(1, 32, 48), FrameRow{}, "does not match");
  expect_bad(pattern_frame(1, 64, 48, CV_8UC1), FrameRow{}, "does not match");
  row.frame_number = 10;
  expect_bad(pattern_frame(1), row, "not greater");
  FrameRow undeclared;
  undeclared.extra["nope"] = "1";
  expect_bad(pattern_frame(1), undeclared, "not declared");
  FrameRow comma;
  comma.extra["tag"] = "a,b";
  expect_bad(pattern_frame(1), comma, "contains");
  expect_bad(cv::Mat(), FrameRow{}, "empty");
  writer.append(pattern_frame(2), FrameRow{});  // -1: continues from 10
  writer.close();
  const Reader reader = Reader::open(tmp / "rec");
  EXPECT_TRUE(reader.warnings().empty());
  ASSERT_EQ(reader.size(), 2u);
  EXPECT_EQ(reader.row(1).frame_number, 11);
  EXPECT_TRUE(same_pixels(reader.frame(1), pattern_frame(2)));
}

// A child process records frames as fast as it can and is killed with SIGKILL at an arbitrary moment. Everything
// complete at that moment must read back; the frame being written may be lost, nothing else.
TEST(Record, SurvivesKillNineMidRecord) {
  for (int attempt = 0; attempt < 4; ++attempt) {
    TempDir tmp;
    const std::string dir = tmp / "rec";
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        Metadata meta;
        meta.frames_storage = attempt % 2 ? FrameStorage::ChunksRaw : FrameStorage::ChunksZstd;
        Writer writer = Writer::create(dir, meta);
        for (std::int64_t i = 0;; ++i) {
          FrameRow row;
          row.frame_number = i;
          row.timestamp = static_cast<double>(i);
          writer.append(pattern_frame(i, 320, 240), row);
        }
      } catch (...) {
        ::_exit(3);
      }
    }
    // Wait until a few dozen frames are in, then kill at a moment that varies between attempts.
    const std::string csv = tmp / "rec/frames.csv";
    for (int spins = 0; spins < 2000; ++spins) {
      const std::string text = test::read_text(csv);
      if (std::count(text.begin(), text.end(), '\n') > 20 + 7 * attempt) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(300 * attempt));
    ASSERT_EQ(::kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited by itself with status " << WEXITSTATUS(status);

    const Reader reader = Reader::open(dir);
    ASSERT_GE(reader.size(), 20u);
    const std::string table = test::read_text(csv);
    const auto complete_rows = static_cast<std::size_t>(std::count(table.begin(), table.end(), '\n')) - 1;
    EXPECT_EQ(reader.size(), complete_rows);  // every row that made it to disk has its frame
    for (std::size_t i = 0; i < reader.size(); ++i) {
      ASSERT_EQ(reader.row(i).frame_number, static_cast<std::int64_t>(i));
      ASSERT_TRUE(same_pixels(reader.frame(i), pattern_frame(static_cast<std::int64_t>(i), 320, 240))) << i;
    }
    // What a crash leaves is at most one partial frame; all of it is reported as warnings, never fatal.
    EXPECT_LE(reader.warnings().size(), 2u);
    for (const auto& w : reader.warnings()) std::cout << "  [attempt " << attempt << "] warning: " << w << "\n";
  }
}

}  // namespace
}  // namespace dichflow::record
