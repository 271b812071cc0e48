// Graph-level tests of record.reader / record.writer and of the graphs/tools importer/exporter graphs.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <yaml-cpp/yaml.h>

#include "dichflow/msgs/image.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/record/record.hpp"
#include "dichflow/testing.hpp"
#include "dichflow/version.hpp"
#include "record/messages.hpp"
#ifdef DICHFLOW_HAVE_IO_PLUGIN
#include "io/test_pattern.hpp"
#endif

namespace fs = std::filesystem;
namespace msgs = dichflow::msgs;
namespace rec = dichflow::record;
using dichflow::testing::GraphHarness;

namespace {

// Each test works in a directory of its own.
struct TempDir : dichflow::testing::TempDir {
  TempDir() : dichflow::testing::TempDir("record_stage_test"), path(dichflow::testing::TempDir::path()) {}
  const fs::path path;
};

cv::Mat noise_image(std::uint64_t frame, int w = 40, int h = 30) {
  cv::Mat m(h, w, CV_8UC3);
  cv::RNG rng(frame * 7919 + 1);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

// The drive schedule of the tests: per frame the command in force and the odometry.
struct Step {
  double v, omega;
  bool stop;
};
const std::vector<Step> kSchedule = {
    {0, 0, false},       // 0 standing
    {0.0005, 0, false},  // 1 below eps: standing
    {0, 0, false},       // 2
    {0.3, 0, false},     // 3 moving
    {0.3, 0.1, false},   // 4
    {-0.2, 0, false},    // 5 backwards counts as moving
    {0.3, 0, false},     // 6
    {0.3, 0, true},      // 7 a stop command: not moving whatever its v
    {0, 0.4, false},     // 8 turning on the spot
    {0, -0.002, false},  // 9 slow turn, above eps
    {0, 0, false},       // 10
    {0, 0, false},       // 11
};
const std::set<std::uint64_t> kMovingFrames = {3, 4, 5, 6, 8, 9};

// One source emitting, per frame, the command and odometry (declared first, so that they are delivered to
// sampled inputs before the image fires the join) and a noise image.
class DriveSource : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("t.drive", "test: commands, odometry and images per the schedule");
    s.source().output<msgs::VelocityCommand>("command", "").output<msgs::Odometry>("odometry", "").output<msgs::Image>("image", "");
    s.param<bool>("with_command", true, "emit commands");
    return s;
  }
  void configure(const dichflow::Config& c) override { with_command_ = c.get<bool>("with_command"); }
  bool produce(dichflow::ProcessContext& ctx) override {
    if (i_ >= kSchedule.size()) return false;
    const auto& st = kSchedule[i_];
    ctx.set_frame(10 + 2 * i_);  // camera frame numbers with gaps, not indices
    ctx.set_stamp(100.0 + 0.25 * static_cast<double>(i_));
    if (with_command_) ctx.out("command", msgs::VelocityCommand{st.v, st.omega, st.stop});
    ctx.out("odometry", msgs::Odometry{{0.1 * static_cast<double>(i_), -0.05, 0.01 * static_cast<double>(i_)}, st.v, st.omega, 0});
    ctx.out("image", msgs::Image{noise_image(i_), 10 + 2 * i_, 100.0 + 0.25 * static_cast<double>(i_)});
    ++i_;
    return true;
  }

 private:
  std::size_t i_ = 0;
  bool with_command_ = true;
};

void add_drive(GraphHarness& h) {
  auto s = DriveSource::spec();
  s.factory<DriveSource>();
  h.engine().add_stage(s);
}

// max_frames_in_flight 1: the writer handles frame i before the source makes frame i+1, so "latest command"
// is exactly the command of the frame (a deterministic test; live graphs sample whatever arrived last).
std::string writer_graph(const std::string& path, const std::string& extra_params = "", bool odometry = true, bool command = true) {
  std::string g = "settings: {max_frames_in_flight: 1}\nstages:\n  d: {type: t.drive, params: {with_command: " + std::string(command ? "true" : "false") +
                  "}}\n  w: {type: record.writer, params: {path: \"" + path + "\"" + extra_params + "}}\n"
                  "connections:\n  - d.image -> w.image\n  - d.command -> w.command\n";
  if (odometry) g += "  - d.odometry -> w.odometry\n";
  return g;
}

TEST(RecordStages, WriterReaderRoundTrip) {
  TempDir tmp;
  const std::string path = tmp / "rec";
  {
    GraphHarness h;
    add_drive(h);
    auto r = h.run_string(writer_graph(path, ", camera: testcam, fps: 4, metadata: \"route=lab;tau=5\""));
    ASSERT_TRUE(r.ok()) << r.error;
  }
  // The record as record_core reads it.
  auto rd = rec::Reader::open(path);
  EXPECT_TRUE(rd.warnings().empty());
  ASSERT_EQ(rd.size(), kSchedule.size());
  EXPECT_EQ(rd.metadata().camera, "testcam");
  EXPECT_EQ(rd.metadata().fps, 4.0);
  EXPECT_EQ(rd.metadata().software_version, std::string("dichflow ") + DICHFLOW_VERSION_STRING);
  auto& p = rd.metadata().parameters;
  EXPECT_EQ(p.at("writer.only_while_moving"), "false");
  EXPECT_EQ(p.at("writer.path"), path);
  EXPECT_EQ(p.at("route"), "lab");
  EXPECT_EQ(p.at("tau"), "5");
  EXPECT_EQ(p.at("stage"), "w");
  for (std::size_t i = 0; i < rd.size(); ++i) {
    const auto& row = rd.row(i);
    EXPECT_EQ(row.frame_number, static_cast<std::int64_t>(10 + 2 * i));
    EXPECT_DOUBLE_EQ(row.timestamp, 100.0 + 0.25 * i);
    EXPECT_DOUBLE_EQ(row.v, kSchedule[i].v);
    EXPECT_DOUBLE_EQ(row.omega, kSchedule[i].omega);
    EXPECT_DOUBLE_EQ(row.odom_x, 0.1 * i);
    EXPECT_DOUBLE_EQ(row.odom_y, -0.05);
    EXPECT_DOUBLE_EQ(row.odom_theta, 0.01 * i);
    EXPECT_EQ(cv::norm(rd.frame(i), noise_image(i), cv::NORM_INF), 0) << i;
  }

  // ... and through record.reader in a graph: identical pixels, rows, frame numbers and stamps.
  GraphHarness h;
  h.sink<msgs::Image>("t.images");
  h.sink<msgs::RecordRow>("t.rows");
  auto r = h.run_string("stages:\n  r: {type: record.reader, params: {path: \"" + path + "\"}}\n  img: {type: t.images}\n  row: {type: t.rows}\n"
                        "connections: [r.image -> img.in, r.row -> row.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto imgs = h.collected<msgs::Image>("img");
  auto rows = h.collected<msgs::RecordRow>("row");
  auto hdrs = h.collected_messages("img");
  ASSERT_EQ(imgs.size(), kSchedule.size());
  ASSERT_EQ(rows.size(), kSchedule.size());
  for (std::size_t i = 0; i < imgs.size(); ++i) {
    EXPECT_EQ(cv::norm(imgs[i].image, noise_image(i), cv::NORM_INF), 0) << i;
    EXPECT_EQ(imgs[i].frame, 10 + 2 * i);
    EXPECT_EQ(hdrs[i].header.frame, 10 + 2 * i);
    EXPECT_DOUBLE_EQ(hdrs[i].header.stamp, 100.0 + 0.25 * i);
    EXPECT_EQ(rows[i].index, i);
    EXPECT_EQ(rows[i].frame_number, static_cast<std::int64_t>(10 + 2 * i));
    EXPECT_DOUBLE_EQ(rows[i].timestamp, 100.0 + 0.25 * i);
    EXPECT_TRUE(rows[i].has_command);
    EXPECT_DOUBLE_EQ(rows[i].v, kSchedule[i].v);
    EXPECT_DOUBLE_EQ(rows[i].omega, kSchedule[i].omega);
    EXPECT_TRUE(rows[i].has_odom);
    EXPECT_DOUBLE_EQ(rows[i].odom_x, 0.1 * i);
  }

  // start / count / step select by record index.
  GraphHarness h2;
  h2.sink<msgs::RecordRow>("t.rows");
  r = h2.run_string("stages:\n  r: {type: record.reader, params: {path: \"" + path + "\", start: 2, count: 3, step: 4}}\n  row: {type: t.rows}\n"
                    "connections: [r.row -> row.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto sel = h2.collected<msgs::RecordRow>("row");
  ASSERT_EQ(sel.size(), 3u);
  EXPECT_EQ(sel[0].index, 2u);
  EXPECT_EQ(sel[1].index, 6u);
  EXPECT_EQ(sel[2].index, 10u);
}

TEST(RecordStages, WithoutCommandAndOdometryRowsAreUnknown) {
  TempDir tmp;
  const std::string path = tmp / "rec";
  GraphHarness h;
  add_drive(h);
  auto r = h.run_string(writer_graph(path, "", /*odometry=*/false, /*command=*/false));
  ASSERT_TRUE(r.ok()) << r.error;
  auto rd = rec::Reader::open(path);
  ASSERT_EQ(rd.size(), kSchedule.size());
  EXPECT_TRUE(std::isnan(rd.row(0).v));
  EXPECT_TRUE(std::isnan(rd.row(0).odom_x));
  GraphHarness h2;
  h2.sink<msgs::RecordRow>("t.rows");
  r = h2.run_string("stages:\n  r: {type: record.reader, params: {path: \"" + path + "\"}}\n  row: {type: t.rows}\nconnections: [r.row -> row.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto rows = h2.collected<msgs::RecordRow>("row");
  ASSERT_FALSE(rows.empty());
  EXPECT_FALSE(rows[0].has_command);
  EXPECT_FALSE(rows[0].has_odom);
}

TEST(RecordStages, OnlyWhileMovingKeepsExactlyTheMovingFrames) {
  TempDir tmp;
  const std::string path = tmp / "rec";
  GraphHarness h;
  add_drive(h);
  auto r = h.run_string(writer_graph(path, ", only_while_moving: true"));
  ASSERT_TRUE(r.ok()) << r.error;
  auto rd = rec::Reader::open(path);
  ASSERT_EQ(rd.size(), kMovingFrames.size());
  std::size_t k = 0;
  for (std::uint64_t i : kMovingFrames) {
    EXPECT_EQ(rd.row(k).frame_number, static_cast<std::int64_t>(10 + 2 * i));
    EXPECT_DOUBLE_EQ(rd.row(k).v, kSchedule[i].v);
    EXPECT_EQ(cv::norm(rd.frame(k), noise_image(i), cv::NORM_INF), 0);
    ++k;
  }
}

TEST(RecordStages, RefusesToOverwriteUnlessAsked) {
  TempDir tmp;
  const std::string path = tmp / "rec";
  {
    GraphHarness h;
    add_drive(h);
    ASSERT_TRUE(h.run_string(writer_graph(path, ", only_while_moving: true")).ok());
  }
  GraphHarness h;
  add_drive(h);
  auto r = h.run_string(writer_graph(path));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("record " + path + " already exists; refusing to overwrite it"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("overwrite: true"), std::string::npos) << r.error;
  EXPECT_EQ(rec::Reader::open(path).size(), kMovingFrames.size()) << "the refused run must leave the old record alone";

  GraphHarness h2;
  add_drive(h2);
  r = h2.run_string(writer_graph(path, ", overwrite: true"));
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(rec::Reader::open(path).size(), kSchedule.size());
}

TEST(RecordStages, ReaderErrorNamesTheRecord) {
  TempDir tmp;
  GraphHarness h;
  h.sink_any("t.any");
  auto r = h.run_string("stages:\n  r: {type: record.reader, params: {path: \"" + (tmp / "none") + "\"}}\n  o: {type: t.any}\nconnections: [r.image -> o.in]\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find(tmp / "none"), std::string::npos) << r.error;
}

#ifdef DICHFLOW_HAVE_IO_PLUGIN

// kill -9 of a real `dichflow run` writing a record: every frame complete at the kill reads back intact.
TEST(RecordStages, CrashSafetyUnderKill9OfTheEngine) {
  TempDir tmp;
  const std::string path = tmp / "rec";
  const std::string graph = tmp / "writer.yaml";
  std::ofstream(graph) << "dichflow: 1\nstages:\n"
                          "  src: {type: io.test_pattern, params: {count: 0, width: 64, height: 48, pattern: noise, period: 0.002}}\n"
                          "  w: {type: record.writer, params: {path: \"" + path + "\"}}\n"
                          "connections: [src.image -> w.image]\n";
  const std::string exe = std::string(DICHFLOW_BINARY_DIR) + "/bin/dichflow";
  ASSERT_TRUE(fs::exists(exe)) << exe;
  for (int run = 0; run < 3; ++run) {
    fs::remove_all(path);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      execl(exe.c_str(), exe.c_str(), "run", graph.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Wait until the table has grown past a threshold that differs per run, then kill mid-stream.
    const std::size_t want = 30 + 25 * static_cast<std::size_t>(run);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    std::size_t lines = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      std::ifstream f(path + "/frames.csv");
      lines = 0;
      std::string l;
      while (std::getline(f, l)) ++lines;
      if (lines > want) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_EQ(kill(pid, SIGKILL), 0);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the engine ended before it was killed (status " << status << ")";
    ASSERT_GT(lines, want) << "the writer did not get going within 30 s";

    auto rd = rec::Reader::open(path);  // must open: nothing needed for reading is written at stop()
    ASSERT_GE(rd.size(), want) << "run " << run;
    for (std::size_t i = 0; i < rd.size(); ++i) {
      ASSERT_EQ(rd.row(i).frame_number, static_cast<std::int64_t>(i)) << "run " << run;
      ASSERT_EQ(cv::norm(rd.frame(i), dichflow::io::test_pattern(i, 64, 48, 3, "noise"), cv::NORM_INF), 0) << "run " << run << " frame " << i;
    }
    for (auto& w : rd.warnings()) std::cout << "  run " << run << " (" << rd.size() << " frames) reader warning: " << w << "\n";
  }
}

std::string tool(const std::string& name) { return std::string(DICHFLOW_SOURCE_DIR) + "/graphs/tools/" + name; }

TEST(RecordTools, ImportImagesOnTheCorridorData) {
  const std::string ref = std::string(DICHFLOW_SHARED_DATA_DIR) + "/corridor/ref";
  if (!fs::is_directory(ref)) GTEST_SKIP() << ref << " is absent";
  TempDir tmp;
  const std::string out = tmp / "ref";
  GraphHarness h;
  auto r = h.run_file(tool("import_images.yaml"), {{"input", ref}, {"output", out}, {"fps", "10"}});
  ASSERT_TRUE(r.ok()) << r.error;
  auto rd = rec::Reader::open(out);
  ASSERT_EQ(rd.size(), 111u);
  EXPECT_EQ(rd.metadata().fps, 10.0);
  EXPECT_EQ(rd.metadata().width, 160);
  EXPECT_EQ(rd.metadata().parameters.at("source"), ref);
  for (std::size_t i : {std::size_t{0}, std::size_t{7}, std::size_t{110}}) {
    char name[32];
    std::snprintf(name, sizeof name, "/%07zu.jpg", i);
    cv::Mat expect = cv::imread(ref + name, cv::IMREAD_ANYCOLOR);
    EXPECT_EQ(cv::norm(rd.frame(i), expect, cv::NORM_INF), 0) << i;
    EXPECT_EQ(rd.row(i).frame_number, static_cast<std::int64_t>(i));
    EXPECT_DOUBLE_EQ(rd.row(i).timestamp, i / 10.0);
  }

  // ... and back out as a video through export_video.yaml, then in again through import_video.yaml.
  const std::string video = tmp / "ref.avi";
  GraphHarness h2;
  r = h2.run_file(tool("export_video.yaml"), {{"input", out}, {"output", video}, {"fps", "10"}});
  ASSERT_TRUE(r.ok()) << r.error;
  cv::VideoCapture cap(video);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)), 111);
  const std::string back = tmp / "back";
  GraphHarness h3;
  r = h3.run_file(tool("import_video.yaml"), {{"input", video}, {"output", back}, {"fps", "10"}});
  ASSERT_TRUE(r.ok()) << r.error;
  auto rb = rec::Reader::open(back);
  ASSERT_EQ(rb.size(), 111u);
  EXPECT_NEAR(rb.row(50).timestamp, 5.0, 1e-3);
  // MJPG round trip: close to the original frames.
  const double mad = cv::norm(rb.frame(50), rd.frame(50), cv::NORM_L1) / (160.0 * 120 * 3);
  EXPECT_LT(mad, 6.0);
}

TEST(RecordTools, AFailedStartLeavesNoRecordBehind) {
  TempDir tmp;
  GraphHarness h;
  auto r = h.run_file(tool("import_video.yaml"), {{"input", tmp / "missing.mp4"}, {"output", tmp / "rec"}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("cannot open video " + (tmp / "missing.mp4") + ": no such file"), std::string::npos) << r.error;
  EXPECT_FALSE(fs::exists(tmp / "rec")) << "an empty record would make the corrected rerun refuse to overwrite it";
}

TEST(RecordTools, ImporterRefusesAnExistingRecord) {
  TempDir tmp;
  for (int i = 0; i < 3; ++i) cv::imwrite(tmp / ("img" + std::to_string(i) + ".png"), noise_image(i));
  const std::string out = tmp / "rec";
  GraphHarness h;
  ASSERT_TRUE(h.run_file(tool("import_images.yaml"), {{"input", tmp / "*.png"}, {"output", out}}).ok());
  EXPECT_EQ(rec::Reader::open(out).size(), 3u);
  EXPECT_EQ(cv::norm(rec::Reader::open(out).frame(2), noise_image(2), cv::NORM_INF), 0);
  GraphHarness h2;
  auto r = h2.run_file(tool("import_images.yaml"), {{"input", tmp / "*.png"}, {"output", out}});
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error.find("already exists"), std::string::npos) << r.error;
}

#endif

}  // namespace

namespace {

// Issue 14: raw records are large (0.92 MB a 640x480 colour frame), so every shipped graph that records offers
// the zstd storage as a variable, says the size where it is declared, and passes it to each record.writer.
TEST(RecordGraphs, EveryGraphThatRecordsOffersZstdStorageAndSaysTheSize) {
  int graphs = 0;
  for (const auto& entry : fs::recursive_directory_iterator(fs::path(DICHFLOW_SOURCE_DIR) / "graphs")) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    if (text.str().find("type: record.writer") == std::string::npos) continue;
    ++graphs;
    SCOPED_TRACE(entry.path().string());
    const YAML::Node root = YAML::LoadFile(entry.path().string());
    ASSERT_TRUE(root["variables"]["storage"]) << "no `storage` variable";
    EXPECT_EQ(root["variables"]["storage"].as<std::string>(), "raw");
    std::string declaration;
    for (std::string line; std::getline(text, line);)
      if (line.rfind("  storage:", 0) == 0) declaration = line;
    EXPECT_NE(declaration.find("0.92 MB per 640x480 colour frame"), std::string::npos) << declaration;
    EXPECT_NE(declaration.find("zstd"), std::string::npos) << declaration;
    int writers = 0;
    for (const auto& stage : root["stages"]) {
      if (stage.second["type"].as<std::string>() != "record.writer") continue;
      ++writers;
      EXPECT_EQ(stage.second["params"]["storage"].as<std::string>(""), "${storage}") << stage.first.as<std::string>();
    }
    EXPECT_GT(writers, 0);
  }
  EXPECT_GE(graphs, 10) << "teach, repeat_online, sim, ros and tools graphs record";
}

}  // namespace
