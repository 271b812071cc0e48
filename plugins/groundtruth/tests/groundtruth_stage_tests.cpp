// groundtruth.tool in graphs, driven by scripted keys (headless, or in a window when a display is reachable).
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "dichflow/groundtruth/groundtruth.hpp"
#include "dichflow/record/record.hpp"
#include "dichflow/testing.hpp"
#include "groundtruth/messages.hpp"

namespace fs = std::filesystem;
namespace rec = dichflow::record;
using dichflow::msgs::GroundTruthMatch;
using dichflow::testing::GraphHarness;

namespace {

// Each test works in a directory of its own.
struct TempDir : dichflow::testing::TempDir {
  TempDir() : dichflow::testing::TempDir("groundtruth_stage_test"), path(dichflow::testing::TempDir::path()) {}
  const fs::path path;
};

cv::Mat scene(int i) {
  cv::Mat m(40, 80, CV_8UC3);
  cv::RNG rng(1000 + i);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

// teach: 12 frames; repeat: 15 frames, repeat j shows teach j-2 with its content moved 3 px to the right.
void make_records(const TempDir& tmp) {
  auto t = rec::Writer::create(tmp / "teach", rec::Metadata{});
  for (int i = 0; i < 12; ++i) t.append(scene(i), rec::FrameRow{});
  t.close();
  auto r = rec::Writer::create(tmp / "repeat", rec::Metadata{});
  for (int j = 0; j < 15; ++j) {
    cv::Mat s = scene(std::max(0, j - 2)), moved(s.size(), s.type(), cv::Scalar::all(0));
    s.colRange(0, s.cols - 3).copyTo(moved.colRange(3, s.cols));
    r.append(moved, rec::FrameRow{});
  }
  r.close();
}

std::vector<std::string> lines_of(const std::string& p) {
  std::ifstream f(p);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(f, l)) out.push_back(l);
  return out;
}

std::string graph_file() { return std::string(DICHFLOW_SOURCE_DIR) + "/graphs/ground_truth.yaml"; }

struct EnvGuard {
  std::string saved;
  bool had;
  EnvGuard() : had(std::getenv("DISPLAY") != nullptr) {
    if (had) saved = std::getenv("DISPLAY");
  }
  ~EnvGuard() {
    if (had) setenv("DISPLAY", saved.c_str(), 1);
    else unsetenv("DISPLAY");
  }
};

// The expected matches of kKeys on the records above: anchor 0 -> repeat 2 slid 3 px left (content +3 px
// right), anchor 5 -> repeat 7 with the slide kept, anchor 10 skipped, which ends the session.
const char* kKeys =
    "# scripted session\n"
    "up*2 left left left enter   # anchor 0\n"
    "up*5 65293                 # anchor 5, Enter as Qt's XK_Return\n"
    "skip\n"
    "q                           # ignored: the session is over\n";

TEST(GroundTruthStage, ScriptedKeysProduceTheExpectedFile) {
  TempDir tmp;
  make_records(tmp);
  std::ofstream(tmp / "keys.txt") << kKeys;
  EnvGuard env;
  unsetenv("DISPLAY");  // headless: window auto + scripted keys
  // graphs/ground_truth.yaml as it is; a second run below checks the emitted messages with a graph string.
  GraphHarness h;
  auto r = h.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}, {"keys", tmp / "keys.txt"},
                                     {"snapshot", tmp / "last.png"}});
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(lines_of(tmp / "gt.csv"), (std::vector<std::string>{"teach_frame,repeat_frame,shift_px,image_width", "0,2,3,80", "5,7,3,80"}));
  auto back = dichflow::groundtruth::read_ground_truth(tmp / "gt.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].repeat_frame, 7);
  cv::Mat snap = cv::imread(tmp / "last.png");
  ASSERT_FALSE(snap.empty()) << "snapshot written";
  EXPECT_EQ(snap.cols, 80);
  EXPECT_GT(snap.rows, 40) << "overlay plus key legend";

  // The stage's `match` output carries the same matches; output appended to (same header).
  GraphHarness h2;
  h2.sink<GroundTruthMatch>("t.matches");
  r = h2.run_string("stages:\n  tool: {type: groundtruth.tool, params: {teach: \"" + (tmp / "teach") + "\", repeat: \"" + (tmp / "repeat") +
                    "\", output: \"" + (tmp / "gt.csv") + "\", keys: \"" + (tmp / "keys.txt") + "\", window: off, console: false}}\n"
                    "  m: {type: t.matches}\nconnections: [tool.match -> m.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto m = h2.collected<GroundTruthMatch>("m");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].teach_frame, 0);
  EXPECT_EQ(m[0].repeat_frame, 2);
  EXPECT_EQ(m[0].shift_px, 3);
  EXPECT_EQ(m[1].teach_frame, 5);
  EXPECT_EQ(lines_of(tmp / "gt.csv").size(), 5u) << "appended to the existing file";
}

TEST(GroundTruthStage, QuitStopsTheGraphAndZoomKeepsCameraPixels) {
  TempDir tmp;
  make_records(tmp);
  std::ofstream(tmp / "keys.txt") << "up up right*8 enter esc up enter\n";  // zoom 4: 8 zoomed px = 2 camera px
  EnvGuard env;
  unsetenv("DISPLAY");
  GraphHarness h;
  auto r = h.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}, {"keys", tmp / "keys.txt"},
                                     {"zoom", "4"}});
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(lines_of(tmp / "gt.csv"), (std::vector<std::string>{"teach_frame,repeat_frame,shift_px,image_width", "0,2,-2,80"}));
}

TEST(GroundTruthStage, NoDisplayWithoutScriptedKeysSaysWhatToDo) {
  TempDir tmp;
  make_records(tmp);
  EnvGuard env;
  unsetenv("DISPLAY");
  GraphHarness h;
  auto r = h.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("cannot open a window: $DISPLAY is not set"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("Xvfb"), std::string::npos) << r.error;
  setenv("DISPLAY", ":97531", 1);
  GraphHarness h2;
  r = h2.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}, {"window", "on"}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("no X server listens there"), std::string::npos) << r.error;
}

TEST(GroundTruthStage, BadKeyFileNamesFileAndLine) {
  TempDir tmp;
  make_records(tmp);
  std::ofstream(tmp / "keys.txt") << "up\nup sideways\n";
  GraphHarness h;
  auto r = h.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}, {"keys", tmp / "keys.txt"},
                                     {"window", "off"}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find(tmp / "keys.txt" + ":2: unknown key 'sideways'"), std::string::npos) << r.error;
}

// In a real window when an X server is reachable (e.g. under Xvfb); skipped otherwise.
TEST(GroundTruthStage, RunsInARealWindowWhenADisplayIsThere) {
  const char* d = std::getenv("DISPLAY");
  struct stat st {};
  if (!d || !*d || (d[0] == ':' && ::stat((std::string("/tmp/.X11-unix/X") + (d + 1)).c_str(), &st) != 0))
    GTEST_SKIP() << "no X display (run under Xvfb: Xvfb :99 & DISPLAY=:99)";
  TempDir tmp;
  make_records(tmp);
  std::ofstream(tmp / "keys.txt") << kKeys;
  GraphHarness h;
  auto r = h.run_file(graph_file(), {{"teach", tmp / "teach"}, {"repeat", tmp / "repeat"}, {"output", tmp / "gt.csv"}, {"keys", tmp / "keys.txt"},
                                     {"window", "on"}});
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(lines_of(tmp / "gt.csv").size(), 3u);
}

}  // namespace
