#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "dichflow/groundtruth/groundtruth.hpp"

namespace dichflow::groundtruth {
namespace {

namespace fs = std::filesystem;

std::string temp_path(const std::string& name) {
  return (fs::temp_directory_path() / ("dichflow-gt-" + std::to_string(::getpid()) + "-" + name)).string();
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A wide random texture; frame i of a record is a 160x120 window of it starting at column 4 i + offset, so
// consecutive frames look like a camera panning, and a record with another offset is "shifted".
cv::Mat texture() {
  static const cv::Mat t = [] {
    cv::Mat m(120, 800, CV_8UC3);
    cv::RNG rng(99);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    return m;
  }();
  return t;
}

FrameSource panning_record(std::size_t count, int offset) {
  return {count, [offset](std::size_t i) { return texture()(cv::Rect(40 + 4 * static_cast<int>(i) + offset, 0, 160, 120)).clone(); }, {}};
}

TEST(GroundTruthKeys, NormalisesTheUsualBackEnds) {
  // GTK / Qt on X11 (keysyms), with and without NumLock (GTK sets bit 4 of the state, i.e. 0x100000).
  EXPECT_EQ(normalise_key(65362), Key::Up);
  EXPECT_EQ(normalise_key(65364), Key::Down);
  EXPECT_EQ(normalise_key(65361), Key::Left);
  EXPECT_EQ(normalise_key(65363), Key::Right);
  EXPECT_EQ(normalise_key(0x10FF52), Key::Up);
  EXPECT_EQ(normalise_key(0x10FF53), Key::Right);
  EXPECT_EQ(normalise_key(65365), Key::PageUp);
  EXPECT_EQ(normalise_key(65366), Key::PageDown);
  EXPECT_EQ(normalise_key(65293), Key::Enter);  // Qt: XK_Return via nativeVirtualKey
  EXPECT_EQ(normalise_key(65421), Key::Enter);  // keypad Enter
  EXPECT_EQ(normalise_key(65307), Key::Quit);   // Qt: XK_Escape
  // Win32
  EXPECT_EQ(normalise_key(2490368), Key::Up);
  EXPECT_EQ(normalise_key(2621440), Key::Down);
  EXPECT_EQ(normalise_key(2424832), Key::Left);
  EXPECT_EQ(normalise_key(2555904), Key::Right);
  // Cocoa
  EXPECT_EQ(normalise_key(63232), Key::Up);
  EXPECT_EQ(normalise_key(63235), Key::Right);
  // ASCII
  EXPECT_EQ(normalise_key(10), Key::Enter);
  EXPECT_EQ(normalise_key(13), Key::Enter);
  EXPECT_EQ(normalise_key(27), Key::Quit);
  EXPECT_EQ(normalise_key('q'), Key::Quit);
  EXPECT_EQ(normalise_key('w'), Key::Up);
  EXPECT_EQ(normalise_key('s'), Key::Down);
  EXPECT_EQ(normalise_key('a'), Key::Left);
  EXPECT_EQ(normalise_key('d'), Key::Right);
  EXPECT_EQ(normalise_key('D'), Key::FastRight);
  EXPECT_EQ(normalise_key('n'), Key::Skip);
  EXPECT_EQ(normalise_key(-1), Key::None);  // waitKey timeout
  EXPECT_EQ(normalise_key('x'), Key::None);
}

TEST(GroundTruthSession, ScriptedKeysProduceTheExpectedFile) {
  const std::string path = temp_path("scripted.csv");
  fs::remove(path);
  std::ostringstream console;
  {
    MatchWriter writer(path, &console);
    SessionOptions options;
    options.tau = 5;
    options.shift_step_px = 2;
    Session session(panning_record(12, 0), panning_record(20, 3), options, writer.sink());
    // Raw codes as different back ends deliver them.
    const int script[] = {
        65362, 65362, 'w',      // repeat 0 -> 3
        65361, 65361,           // slide -4 px -> shift +4
        13,                     // record (teach 0, repeat 3, +4); anchor -> 5
        2490368, 2490368, 'w', 'w', 'w',  // repeat 3 -> 8
        2555904,                // slide -2 px -> shift +2
        65293,                  // record (5, 8, +2); anchor -> 10
        'x', -1,                // ignored
        65364, 'D',             // repeat 7, slide +18 -> shift -18
        0x10FF0D,               // Return keysym with GTK NumLock bit -> Enter; record (10, 7, -18)
        'q'};                   // (already finished: 15 >= 12)
    bool running = true;
    for (int code : script) running = session.handle(normalise_key(code));
    EXPECT_FALSE(running);
    EXPECT_TRUE(session.finished());
    EXPECT_EQ(session.recorded(), 3u);
  }
  EXPECT_EQ(read_text(path),
            "teach_frame,repeat_frame,shift_px,image_width\n"
            "0,3,4,160\n"
            "5,8,2,160\n"
            "10,7,-18,160\n");
  EXPECT_EQ(console.str(),
            "match: teach 0  repeat 3  shift 4 px (image width 160)\n"
            "match: teach 5  repeat 8  shift 2 px (image width 160)\n"
            "match: teach 10  repeat 7  shift -18 px (image width 160)\n");
  const auto matches = read_ground_truth(path);
  ASSERT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches[1], (Match{5, 8, 2, 160}));
  EXPECT_DOUBLE_EQ(matches[2].shift_scaled(256), -18.0 * 256 / 160);
  fs::remove(path);
}

// Records taken only while moving skip camera frames: a match names the frames' numbers, not their positions,
// because the offline evaluation reads camera frame numbers.
TEST(GroundTruthSession, MatchesNameCameraFrameNumbers) {
  FrameSource teach = panning_record(12, 0), repeat = panning_record(20, 3);
  teach.number = [](std::size_t i) { return static_cast<std::int64_t>(40 + 2 * i); };  // started late, every other frame
  repeat.number = [](std::size_t i) { return static_cast<std::int64_t>(7 + i); };
  std::vector<Match> got;
  SessionOptions options;
  options.tau = 5;
  Session session(teach, repeat, options, [&](const Match& m) { got.push_back(m); });
  for (int code : {65362, 65362, 13, 65362, 13}) session.handle(normalise_key(code));  // (0, 2), then (5, 3)
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].teach_frame, 40);
  EXPECT_EQ(got[0].repeat_frame, 9);
  EXPECT_EQ(got[1].teach_frame, 50);
  EXPECT_EQ(got[1].repeat_frame, 10);
}

TEST(GroundTruthSession, AlignedOverlayGivesTheShiftOfTheContent) {
  // Repeat frame i shows the teach frame i's content moved 7 px to the right.
  const FrameSource teach = panning_record(10, 0);
  const FrameSource repeat{10, [](std::size_t i) {
                             cv::Mat m(120, 160, CV_8UC3, cv::Scalar::all(0));
                             texture()(cv::Rect(40 + 4 * static_cast<int>(i), 0, 153, 120)).copyTo(m(cv::Rect(7, 0, 153, 120)));
                             return m;
                           }, {}};
  SessionOptions options;
  options.legend = false;
  Session session(teach, repeat, options, nullptr);
  // Slide the repeat frame until the overlay is sharpest (= equals the teach frame where they overlap).
  const cv::Mat base = teach.frame(0);
  int best = 0;
  double best_err = 1e300;
  for (int i = 0; i < 12; ++i) session.handle(Key::Left);
  for (int d = -12; d <= 12; ++d) {
    ASSERT_EQ(session.slide_px(), d);
    const cv::Mat view = session.compose();
    ASSERT_EQ(view.size(), base.size());
    const cv::Rect inner(20, 0, 120, 120);  // inside the overlap for every tried slide
    const double err = cv::norm(view(inner), base(inner), cv::NORM_L1);
    if (err < best_err) {
      best_err = err;
      best = d;
    }
    session.handle(Key::Right);
  }
  EXPECT_EQ(best, -7);
  EXPECT_LE(best_err, 120.0 * 120 * 3 * 0.5);  // rounding of the 50 % blend only
  while (session.slide_px() != best) session.handle(Key::Left);
  EXPECT_EQ(session.current_match().shift_px, 7);  // repeat content lies 7 px to the right
}

TEST(GroundTruthSession, RepeatAsAnchorSwapsRolesNotSign) {
  SessionOptions options;
  options.anchor_is_teach = false;
  options.tau = 3;
  std::vector<Match> got;
  Session session(panning_record(30, 0), panning_record(7, 0), options, [&](const Match& m) { got.push_back(m); });
  session.handle(Key::PageUp);  // teach 10
  session.handle(Key::Left);    // the teach image slides left: repeat content lies left -> negative
  session.handle(Key::Enter);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], (Match{10, 0, -1, 160}));
  EXPECT_EQ(session.anchor_index(), 3u);
  session.handle(Key::Skip);
  session.handle(Key::Enter);   // repeat 6 = last anchor
  EXPECT_TRUE(session.finished());
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[1].repeat_frame, 6);
}

TEST(GroundTruthSession, ClampsAndFinishes) {
  SessionOptions options;
  options.tau = 100;
  Session session(panning_record(5, 0), panning_record(4, 0), options, nullptr);
  session.handle(Key::Down);
  EXPECT_EQ(session.other_index(), 0u);
  for (int i = 0; i < 3; ++i) session.handle(Key::PageUp);
  EXPECT_EQ(session.other_index(), 3u);
  for (int i = 0; i < 30; ++i) session.handle(Key::FastRight);
  EXPECT_EQ(session.slide_px(), 159);
  const cv::Mat view = session.compose();
  EXPECT_EQ(view.cols, 160);
  EXPECT_GT(view.rows, 120);  // legend strip under the overlay
  EXPECT_FALSE(session.handle(Key::Quit));
  EXPECT_FALSE(session.handle(Key::Enter));  // ignored once finished
  EXPECT_EQ(session.recorded(), 0u);
  EXPECT_NO_THROW(session.compose());
}

TEST(GroundTruthSession, GreyFramesAndBadSources) {
  const FrameSource grey{3, [](std::size_t) { return cv::Mat(48, 64, CV_8UC1, cv::Scalar(100)); }, {}};
  Session session(grey, grey, SessionOptions{}, nullptr);
  EXPECT_EQ(session.compose().type(), CV_8UC3);
  EXPECT_THROW(Session(grey, FrameSource{0, grey.frame, {}}, SessionOptions{}, nullptr), GroundTruthError);
  SessionOptions zero_tau;
  zero_tau.tau = 0;
  EXPECT_THROW(Session(grey, grey, zero_tau, nullptr), GroundTruthError);
  const FrameSource other_size{3, [](std::size_t) { return cv::Mat(48, 32, CV_8UC1, cv::Scalar(1)); }, {}};
  Session mismatched(grey, other_size, SessionOptions{}, nullptr);
  EXPECT_THROW(mismatched.compose(), GroundTruthError);
}

TEST(GroundTruthFile, WriterAppendsAndReaderValidates) {
  const std::string path = temp_path("append.csv");
  fs::remove(path);
  {
    MatchWriter writer(path);
    writer.write({0, 1, 2, 640});
  }
  {
    MatchWriter writer(path);  // resumed session: no second header
    writer.write({5, 6, -3, 640});
  }
  EXPECT_EQ(read_text(path), "teach_frame,repeat_frame,shift_px,image_width\n0,1,2,640\n5,6,-3,640\n");
  EXPECT_EQ(read_ground_truth(path).size(), 2u);

  auto expect_read_error = [&](const std::string& text, const std::string& needle) {
    std::ofstream(path, std::ios::trunc) << text;
    try {
      read_ground_truth(path);
      ADD_FAILURE() << "expected an error for: " << text;
    } catch (const GroundTruthError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_read_error("", "is empty");
  expect_read_error("a,b,c\n", "line 1 is 'a,b,c'");
  expect_read_error("teach_frame,repeat_frame,shift_px,image_width\n1,2,3\n", "line 2: expected 4 integers");
  expect_read_error("teach_frame,repeat_frame,shift_px,image_width\n1,2,3,640,9\n", "line 2: expected 4 integers");
  expect_read_error("teach_frame,repeat_frame,shift_px,image_width\n1,2,3,0\n", "image_width must be positive");
  expect_read_error("teach_frame,repeat_frame,shift_px,image_width\n-1,2,3,640\n", "negative frame index");
  std::ofstream(path, std::ios::trunc) << "something,else\n";
  EXPECT_THROW(MatchWriter{path}, GroundTruthError);  // never appends to a foreign file
  // CRLF files (edited on Windows) read fine.
  std::ofstream(path, std::ios::trunc) << "teach_frame,repeat_frame,shift_px,image_width\r\n3,4,5,640\r\n";
  EXPECT_EQ(read_ground_truth(path).at(0), (Match{3, 4, 5, 640}));
  fs::remove(path);
}

}  // namespace
}  // namespace dichflow::groundtruth
