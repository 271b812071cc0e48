#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dichflow/record/convert.hpp"
#include "test_util.hpp"

namespace dichflow::record {
namespace {

namespace fs = std::filesystem;
using test::pattern_frame;
using test::same_pixels;
using test::TempDir;

// Smooth content that survives MJPG without large errors, distinct per frame.
cv::Mat smooth_frame(int i, int width = 160, int height = 120) {
  cv::Mat m(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>((x + 4 * i) % 256), static_cast<uchar>(y * 2),
                                        static_cast<uchar>(40 + 10 * i));
    }
  }
  return m;
}

// bgr_to_luminance gives cvtColor's grey for every one of the 2^24 colours, at every row width (the vector loop's
// tail) and for a view into a larger image.
TEST(RecordLuminance, EqualsCvtColorForEveryColour) {
  cv::Mat all(4096, 4096, CV_8UC3);
  for (int i = 0; i < 4096 * 4096; ++i) {
    all.data[3 * i] = static_cast<uchar>(i);
    all.data[3 * i + 1] = static_cast<uchar>(i >> 8);
    all.data[3 * i + 2] = static_cast<uchar>(i >> 16);
  }
  cv::Mat ref, got;
  cv::cvtColor(all, ref, cv::COLOR_BGR2GRAY);
  bgr_to_luminance(all, got);
  ASSERT_EQ(got.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(got != ref), 0);
  for (int width = 1; width <= 40; ++width) {
    const cv::Mat view = all(cv::Rect(7 * width, 3, width, 5));  // not continuous
    cv::cvtColor(view, ref, cv::COLOR_BGR2GRAY);
    bgr_to_luminance(view, got);
    ASSERT_EQ(cv::countNonZero(got != ref), 0) << "width " << width;
  }
}

TEST(RecordConvert, ImportsAVideoFile) {
  TempDir tmp;
  const std::string video = tmp / "clip.avi";
  constexpr int kFrames = 20;
  {
    cv::VideoWriter writer(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(160, 120), true);
    ASSERT_TRUE(writer.isOpened()) << "OpenCV cannot write MJPG/avi here";
    for (int i = 0; i < kFrames; ++i) writer.write(smooth_frame(i));
  }
  ImportOptions options;
  options.meta.camera = "clip.avi";
  options.meta.software_version = "test";
  EXPECT_EQ(import_video(video, tmp / "rec", options), static_cast<std::size_t>(kFrames));
  const Reader reader = Reader::open(tmp / "rec");
  ASSERT_EQ(reader.size(), static_cast<std::size_t>(kFrames));
  EXPECT_EQ(reader.metadata().width, 160);
  EXPECT_EQ(reader.metadata().height, 120);
  EXPECT_EQ(reader.metadata().pixel_type, CV_8UC3);
  EXPECT_DOUBLE_EQ(reader.metadata().fps, 10.0);
  EXPECT_EQ(reader.metadata().camera, "clip.avi");
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(reader.row(i).frame_number, i);
    EXPECT_DOUBLE_EQ(reader.row(i).timestamp, i / 10.0);
    // MJPG is lossy: compare on average, and check each frame is closer to its own source than to a neighbour's.
    const double own = cv::norm(reader.frame(i), smooth_frame(i), cv::NORM_L1) / (160.0 * 120 * 3);
    const double other = cv::norm(reader.frame(i), smooth_frame((i + 5) % kFrames), cv::NORM_L1) / (160.0 * 120 * 3);
    EXPECT_LT(own, 4.0) << i;
    EXPECT_LT(own, other) << i;
  }

  ImportOptions limited = options;
  limited.max_frames = 7;
  limited.fps = 25.0;
  EXPECT_EQ(import_video(video, tmp / "rec7", limited), 7u);
  EXPECT_DOUBLE_EQ(Reader::open(tmp / "rec7").metadata().fps, 25.0);
  EXPECT_THROW(import_video(video, tmp / "rec", options), RecordError);  // exists
}

TEST(RecordConvert, ExportsAVideoFile) {
  TempDir tmp;
  {
    Metadata meta;
    meta.fps = 15.0;
    Writer writer = Writer::create(tmp / "rec", meta);
    for (int i = 0; i < 9; ++i) writer.append(smooth_frame(i), FrameRow{});
  }
  EXPECT_EQ(export_video(tmp / "rec", tmp / "out.avi"), 9u);
  cv::VideoCapture capture(tmp / "out.avi");
  ASSERT_TRUE(capture.isOpened());
  EXPECT_NEAR(capture.get(cv::CAP_PROP_FPS), 15.0, 1e-6);
  cv::Mat image;
  int count = 0;
  while (capture.read(image)) {
    EXPECT_LT(cv::norm(image, smooth_frame(count), cv::NORM_L1) / (160.0 * 120 * 3), 4.0) << count;
    ++count;
  }
  EXPECT_EQ(count, 9);
}

TEST(RecordConvert, ImportsAnImageDirectoryInNaturalOrder) {
  TempDir tmp;
  fs::create_directories(tmp / "images");
  // img1 .. img12: plain string sorting would put img10 before img2.
  for (int i = 1; i <= 12; ++i) {
    cv::imwrite(tmp / ("images/img" + std::to_string(i) + ".png"), pattern_frame(i));
  }
  test::write_text(tmp / "images/readme.txt", "not an image");
  const auto listed = list_images(tmp / "images");
  ASSERT_EQ(listed.size(), 12u);
  EXPECT_EQ(fs::path(listed[1]).filename(), "img2.png");
  EXPECT_EQ(fs::path(listed[11]).filename(), "img12.png");

  ImportOptions options;
  options.fps = 5.0;
  EXPECT_EQ(import_images(tmp / "images", tmp / "rec", options), 12u);
  const Reader reader = Reader::open(tmp / "rec");
  ASSERT_EQ(reader.size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_TRUE(same_pixels(reader.frame(i), pattern_frame(static_cast<std::int64_t>(i) + 1))) << i;  // PNG is lossless
    EXPECT_DOUBLE_EQ(reader.row(i).timestamp, static_cast<double>(i) / 5.0);
  }

  // The same through a glob pattern, which here selects a subset.
  EXPECT_EQ(import_images(tmp / "images/img1*.png", tmp / "rec-glob", options), 4u);  // 1, 10, 11, 12
  const Reader globbed = Reader::open(tmp / "rec-glob");
  EXPECT_TRUE(same_pixels(globbed.frame(1), pattern_frame(10)));
}

TEST(RecordConvert, ImportErrorsNameTheProblem) {
  TempDir tmp;
  fs::create_directories(tmp / "images");
  cv::imwrite(tmp / "images/a1.png", pattern_frame(1));
  cv::imwrite(tmp / "images/a2.png", pattern_frame(2, 32, 32));
  ImportOptions options;
  try {
    import_images(tmp / "images", tmp / "rec", options);
    ADD_FAILURE();
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("fps must be > 0"), std::string::npos) << e.what();
  }
  options.fps = 10;
  try {
    import_images(tmp / "images", tmp / "rec", options);
    ADD_FAILURE();
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("a2.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not match"), std::string::npos) << e.what();
  }
  EXPECT_THROW(import_images(tmp / "empty-*.png", tmp / "rec2", options), RecordError);
  try {
    import_video(tmp / "missing.avi", tmp / "rec3", options);
    ADD_FAILURE();
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(RecordConvert, ImportsTheSharedCorridorImages) {
  const std::string ref = std::string(DICHFLOW_SHARED_DATA_DIR) + "/corridor/ref";
  if (!fs::is_directory(ref)) GTEST_SKIP() << "shared data not found at " << ref;
  TempDir tmp;
  ImportOptions options;
  options.fps = 1.0;
  options.meta.camera = "corridor/ref (Milford 2013)";
  EXPECT_EQ(import_images(ref, tmp / "rec", options), 111u);
  const Reader reader = Reader::open(tmp / "rec");
  EXPECT_EQ(reader.metadata().width, 160);
  EXPECT_EQ(reader.metadata().height, 120);
  EXPECT_TRUE(same_pixels(reader.frame(57), cv::imread(ref + "/0000057.jpg", cv::IMREAD_UNCHANGED)));
}

}  // namespace
}  // namespace dichflow::record
