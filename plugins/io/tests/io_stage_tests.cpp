// Graph-level tests of the io stages (GraphHarness loads the built plugins from <build>/plugins).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dichflow/csv.hpp"
#include "dichflow/msgs/image.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/testing.hpp"
#include "io/test_pattern.hpp"
#include "io/io_util.hpp"

namespace fs = std::filesystem;
using dichflow::msgs::Image;
using dichflow::testing::GraphHarness;

namespace {

// Each test works in a directory of its own.
struct TempDir : dichflow::testing::TempDir {
  TempDir() : dichflow::testing::TempDir("io_stage_test"), path(dichflow::testing::TempDir::path()) {}
  const fs::path path;
};

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total() * a.channels()); }

std::vector<std::string> lines_of(const std::string& p) {
  std::ifstream f(p);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(f, l)) out.push_back(l);
  return out;
}

// ---- plain helpers ----

TEST(IoUtil, NaturalOrder) {
  std::vector<std::string> v{"img10.png", "img2.png", "img1.png", "img02.png", "a.png", "img9.png", "img100.png"};
  std::sort(v.begin(), v.end(), dichflow::io::natural_less);
  EXPECT_EQ(v, (std::vector<std::string>{"a.png", "img1.png", "img02.png", "img2.png", "img9.png", "img10.png", "img100.png"}));
}

TEST(IoUtil, FilePatterns) {
  EXPECT_EQ(dichflow::io::format_pattern("frame_%06d.png", 42), "frame_000042.png");
  EXPECT_EQ(dichflow::io::format_pattern("%d.jpg", 7), "7.jpg");
  EXPECT_EQ(dichflow::io::format_pattern("100%%_%3d.png", 5), "100%_  5.png");
  EXPECT_THROW(dichflow::io::validate_pattern("frame.png"), std::invalid_argument);
  EXPECT_THROW(dichflow::io::validate_pattern("%d_%d.png"), std::invalid_argument);
  EXPECT_THROW(dichflow::io::validate_pattern("%s.png"), std::invalid_argument);
}

// ---- video ----

TEST(IoVideo, RoundTripThroughWriterAndReader) {
  TempDir tmp;
  const std::string video = tmp / "clip.avi";
  {
    GraphHarness h;
    auto r = h.run_string(R"(
stages:
  src: {type: io.test_pattern, params: {count: 25, width: 96, height: 64, pattern: gradient}}
  out: {type: io.video_writer, params: {path: ")" + video + R"(", fourcc: MJPG, fps: 25}}
connections: [src.image -> out.image]
)");
    ASSERT_TRUE(r.ok()) << r.error;
  }
  ASSERT_TRUE(fs::exists(video));
  GraphHarness h;
  h.sink<Image>("t.collect");
  auto r = h.run_string(R"(
stages:
  vid: {type: io.video, params: {path: ")" + video + R"("}}
  out: {type: t.collect}
connections: [vid.image -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto frames = h.collected<Image>("out");
  auto headers = h.collected_messages("out");
  ASSERT_EQ(frames.size(), 25u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].frame, i);
    EXPECT_EQ(headers[i].header.frame, i);
    EXPECT_NEAR(frames[i].stamp, i / 25.0, 1e-3) << i;
    EXPECT_DOUBLE_EQ(headers[i].header.stamp, frames[i].stamp);
    ASSERT_EQ(frames[i].image.size(), cv::Size(96, 64));
    ASSERT_EQ(frames[i].image.type(), CV_8UC3);
    // MJPG is lossy: the content must be close to the frame written and closer to it than to its neighbours
    // (consecutive frames differ by 4 grey levels everywhere).
    const double own = mean_abs_diff(frames[i].image, dichflow::io::test_pattern(i, 96, 64, 3));
    EXPECT_LT(own, 2.5) << "frame " << i;
    if (i > 0) {
      EXPECT_LT(own, mean_abs_diff(frames[i].image, dichflow::io::test_pattern(i - 1, 96, 64, 3))) << i;
    }
    if (i + 1 < frames.size()) {
      EXPECT_LT(own, mean_abs_diff(frames[i].image, dichflow::io::test_pattern(i + 1, 96, 64, 3))) << i;
    }
  }

  // start / count / step select frames by their index in the file, and frame numbers say which.
  GraphHarness h2;
  h2.sink<Image>("t.collect");
  r = h2.run_string(R"(
stages:
  vid: {type: io.video, params: {path: ")" + video + R"(", start: 5, count: 4, step: 3}}
  out: {type: t.collect}
connections: [vid.image -> out.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(h2.collected_frames("out"), (std::vector<std::uint64_t>{5, 8, 11, 14}));
  auto sel = h2.collected<Image>("out");
  ASSERT_EQ(sel.size(), 4u);
  EXPECT_LT(mean_abs_diff(sel[2].image, dichflow::io::test_pattern(11, 96, 64, 3)), 2.5);
}

std::string run_error(const std::string& yaml) {
  GraphHarness h;
  h.sink_any("t.any");
  auto r = h.run_string(yaml);
  EXPECT_FALSE(r.ok());
  return r.error;
}

TEST(IoVideo, ErrorsNameTheFileAndWhy) {
  TempDir tmp;
  const std::string missing = tmp / "nope.mp4";
  std::string e = run_error("stages:\n  v: {type: io.video, params: {path: \"" + missing + "\"}}\n  o: {type: t.any}\nconnections: [v.image -> o.in]\n");
  EXPECT_NE(e.find("cannot open video " + missing + ": no such file"), std::string::npos) << e;

  const std::string text = tmp / "notes.avi";
  std::ofstream(text) << "this is not a video file, just some text\n" << std::string(4096, 'x');
  e = run_error("stages:\n  v: {type: io.video, params: {path: \"" + text + "\"}}\n  o: {type: t.any}\nconnections: [v.image -> o.in]\n");
  EXPECT_NE(e.find("cannot open video " + text + ": not a video"), std::string::npos) << e;

  const std::string empty = tmp / "empty.mp4";
  std::ofstream{empty};
  e = run_error("stages:\n  v: {type: io.video, params: {path: \"" + empty + "\"}}\n  o: {type: t.any}\nconnections: [v.image -> o.in]\n");
  EXPECT_NE(e.find("cannot open video " + empty + ": the file is empty"), std::string::npos) << e;

  e = run_error("stages:\n  v: {type: io.video, params: {path: \"" + tmp.path.string() + "\"}}\n  o: {type: t.any}\nconnections: [v.image -> o.in]\n");
  EXPECT_NE(e.find("is a directory"), std::string::npos) << e;
}

// ---- images ----

TEST(IoImages, NaturalOrderAndFpsStamps) {
  TempDir tmp;
  // Written in a scrambled order; content = the number in the name, so the order read back is checkable.
  for (int n : {10, 2, 1, 9, 100}) cv::imwrite(tmp / ("img" + std::to_string(n) + ".png"), dichflow::io::test_pattern(n, 8, 6, 3, "frame"));
  std::ofstream(tmp / "readme.txt") << "not an image";
  for (const std::string& path : {tmp.path.string(), tmp / "img*.png"}) {
    GraphHarness h;
    h.sink<Image>("t.collect");
    auto r = h.run_string("stages:\n  i: {type: io.images, params: {path: \"" + path + "\", fps: 10}}\n  o: {type: t.collect}\nconnections: [i.image -> o.in]\n");
    ASSERT_TRUE(r.ok()) << r.error;
    auto imgs = h.collected<Image>("o");
    ASSERT_EQ(imgs.size(), 5u) << path;
    const int expected[] = {1, 2, 9, 10, 100};
    for (std::size_t i = 0; i < imgs.size(); ++i) {
      EXPECT_EQ(imgs[i].image.at<cv::Vec3b>(0, 0)[0], expected[i]) << path << " #" << i;
      EXPECT_EQ(imgs[i].frame, i);
      EXPECT_DOUBLE_EQ(imgs[i].stamp, i / 10.0);
      EXPECT_DOUBLE_EQ(h.collected_messages("o")[i].header.stamp, i / 10.0);
    }
  }
  // start / count / step
  GraphHarness h;
  h.sink<Image>("t.collect");
  auto r = h.run_string("stages:\n  i: {type: io.images, params: {path: \"" + tmp.path.string() + "\", fps: 4, start: 1, step: 2}}\n  o: {type: t.collect}\nconnections: [i.image -> o.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(h.collected_frames("o"), (std::vector<std::uint64_t>{1, 3}));
  EXPECT_DOUBLE_EQ(h.collected<Image>("o")[1].stamp, 0.75);
}

TEST(IoImages, NothingMatchesNamesThePattern) {
  TempDir tmp;
  const std::string pattern = tmp / "*.png";
  std::string e = run_error("stages:\n  i: {type: io.images, params: {path: \"" + pattern + "\"}}\n  o: {type: t.any}\nconnections: [i.image -> o.in]\n");
  EXPECT_NE(e.find("no files match the pattern '" + pattern + "'"), std::string::npos) << e;
  e = run_error("stages:\n  i: {type: io.images, params: {path: \"" + tmp.path.string() + "\"}}\n  o: {type: t.any}\nconnections: [i.image -> o.in]\n");
  EXPECT_NE(e.find("no images in directory '" + tmp.path.string() + "'"), std::string::npos) << e;
  e = run_error("stages:\n  i: {type: io.images, params: {path: \"" + (tmp / "absent/*.jpg") + "\"}}\n  o: {type: t.any}\nconnections: [i.image -> o.in]\n");
  EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
}

TEST(IoImages, ImageWriterWritesNumberedFilesLosslessly) {
  TempDir tmp;
  GraphHarness h;
  auto r = h.run_string("stages:\n  s: {type: io.test_pattern, params: {count: 3, width: 16, height: 8, pattern: noise}}\n"
                        "  w: {type: io.image_writer, params: {directory: \"" + (tmp / "out") + "\", pattern: \"f_%04d.png\"}}\n"
                        "connections: [s.image -> w.image]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  for (int i = 0; i < 3; ++i) {
    cv::Mat m = cv::imread(tmp / ("out/f_000" + std::to_string(i) + ".png"), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(m.empty()) << i;
    EXPECT_EQ(cv::norm(m, dichflow::io::test_pattern(i, 16, 8, 3, "noise"), cv::NORM_INF), 0) << i;
  }
  GraphHarness bad;
  r = bad.run_string("stages:\n  s: {type: io.test_pattern}\n  w: {type: io.image_writer, params: {directory: \"" + (tmp / "x") +
                     "\", pattern: \"frame.png\"}}\nconnections: [s.image -> w.image]\n");
  ASSERT_FALSE(r.ok()) << "a pattern without a number conversion must be refused";
  EXPECT_NE(r.error.find("must contain exactly one number conversion"), std::string::npos) << r.error;
}

// ---- camera ----

TEST(IoCamera, AbsentDeviceIsAClearError) {
  for (const std::string dev : {"/dev/video_nonexistent_42", "97"}) {
    const std::string e = run_error("stages:\n  c: {type: io.camera, params: {device: \"" + dev + "\"}}\n  o: {type: t.any}\nconnections: [c.image -> o.in]\n");
    const std::string path = dev[0] == '/' ? dev : "/dev/video" + dev;
    EXPECT_NE(e.find("camera " + path + " does not exist"), std::string::npos) << e;
  }
}

// ---- csv ----

TEST(IoCsv, ColumnsAreFrameStampThenDeclaredFields) {
  TempDir tmp;
  GraphHarness h;
  std::vector<dichflow::msgs::Odometry> odo(3);
  for (int i = 0; i < 3; ++i) odo[i] = {{0.5 * i, -1.25, 0.1}, 0.3, 0.01 * i, 100.0 + i};
  h.source<dichflow::msgs::Odometry>("t.odo", odo, 0.5);
  auto r = h.run_string("stages:\n  s: {type: t.odo}\n  c: {type: io.csv, params: {path: \"" + (tmp / "sub/odo.csv") + "\"}}\nconnections: [s.out -> c.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto l = lines_of(tmp / "sub/odo.csv");
  ASSERT_EQ(l.size(), 4u);
  EXPECT_EQ(l[0], "frame,stamp,x,y,theta,v,omega,msg_stamp");
  EXPECT_EQ(l[1], "0,0,0,-1.25,0.1,0.3,0,100");
  EXPECT_EQ(l[3], "2,1,1,-1.25,0.1,0.3,0.02,102");

  // Images declare frame/stamp fields of their own: they get the msg_ prefix.
  GraphHarness h2;
  r = h2.run_string("stages:\n  s: {type: io.test_pattern, params: {count: 2, width: 5, height: 4, channels: 1}}\n"
                    "  c: {type: io.csv, params: {path: \"" + (tmp / "img.csv") + "\"}}\nconnections: [s.image -> c.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  l = lines_of(tmp / "img.csv");
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0], "frame,stamp,msg_frame,msg_stamp,width,height,channels");
  EXPECT_EQ(l[2], "1,0.03333333333333333,1,0.03333333333333333,5,4,1");
}

struct NoFields {
  int x = 0;
};

// Free text next to numbers: what a hand-split CSV line gets wrong.
struct Note {
  std::string label;
  double value = 0;
  std::string comment;
};

}  // namespace

template <>
struct dichflow::MessageTraits<Note> {
  static constexpr std::string_view name = "test.Note";
  static void fields(FieldSink& f, const Note& n) {
    f("label", n.label);
    f("value", n.value);
    f("comment", n.comment);
  }
};

template <>
struct dichflow::MessageTraits<NoFields> {
  static constexpr std::string_view name = "test.NoFields";
};

namespace {

// What io.csv writes, dichflow::csv::Reader reads back field for field: commas, quotes, line breaks (LF and
// CRLF), blanks at the ends and a leading '#' inside text fields, under the options the project's readers use.
TEST(IoCsv, TextFieldsRoundTripThroughTheSharedReader) {
  TempDir tmp;
  const std::vector<Note> notes = {{"plain", 1.5, ""},
                                   {"a,b", -2, "say \"hi\", twice"},
                                   {"two\nlines", 0.25, "crlf\r\nhere"},
                                   {"  padded ", 3, "#not a comment"},
                                   {"\"", 4, ",,"}};
  GraphHarness h;
  h.source<Note>("t.note", notes, 0.5);
  auto r = h.run_string("stages:\n  s: {type: t.note}\n  c: {type: io.csv, params: {path: \"" + (tmp / "n.csv") + "\"}}\nconnections: [s.out -> c.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  for (bool trim : {false, true}) {
    auto reader = dichflow::csv::Reader::open(tmp / "n.csv", {.comments = true, .trim = trim});
    std::vector<std::string> f;
    ASSERT_TRUE(reader.next(f));
    EXPECT_EQ(f, (std::vector<std::string>{"frame", "stamp", "label", "value", "comment"}));
    for (std::size_t i = 0; i < notes.size(); ++i) {
      ASSERT_TRUE(reader.next(f)) << "row " << i;
      ASSERT_EQ(f.size(), 5u) << reader.where();
      EXPECT_EQ(f[0], std::to_string(i));
      EXPECT_EQ(f[2], notes[i].label) << reader.where();
      EXPECT_EQ(std::stod(f[3]), notes[i].value) << reader.where();
      EXPECT_EQ(f[4], notes[i].comment) << reader.where();
    }
    EXPECT_FALSE(reader.next(f));
  }
}

TEST(IoCsv, TypeWithoutFieldsIsRefusedByName) {
  TempDir tmp;
  GraphHarness h;
  h.source<NoFields>("t.nf", {NoFields{}});
  auto r = h.run_string("stages:\n  s: {type: t.nf}\n  c: {type: io.csv, params: {path: \"" + (tmp / "x.csv") + "\"}}\nconnections: [s.out -> c.in]\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("test.NoFields declares no fields"), std::string::npos) << r.error;
}

// ---- display ----

TEST(IoDisplay, NoDisplayNeverFailsTheGraph) {
  const char* old = std::getenv("DISPLAY");
  const std::string saved = old ? old : "";
  unsetenv("DISPLAY");
  for (const std::string mode : {"auto", "on", "off"}) {
    GraphHarness h;
    auto r = h.run_string("stages:\n  s: {type: io.test_pattern, params: {count: 3}}\n  d: {type: io.display, params: {enabled: " + mode +
                          "}}\nconnections: [s.image -> d.image]\n");
    EXPECT_TRUE(r.ok()) << mode << ": " << r.error;
  }
  setenv("DISPLAY", ":98765", 1);  // set, but no X server there: must not be tried (Qt would abort)
  GraphHarness h;
  auto r = h.run_string("stages:\n  s: {type: io.test_pattern, params: {count: 3}}\n  d: {type: io.display, params: {enabled: on}}\nconnections: [s.image -> d.image]\n");
  EXPECT_TRUE(r.ok()) << r.error;
  if (old) setenv("DISPLAY", saved.c_str(), 1);
  else unsetenv("DISPLAY");
}

}  // namespace
