// The ros plugin against the real thing: a real roscore on a private port, this test process as a real roscpp
// peer (camera images, teleop commands, odometry out; /cmd_vel and /dich/status recorded), the real `dichflow`
// command running the shipped graphs/ros/*.yaml, and the real `rosbag record`. Everything started here is
// stopped by PID. Skipped with a message when roscore is not installed.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <optional>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <dichflow/record/record.hpp>

#include "dichflow/csv.hpp"
#include "ros_test_support.hpp"

namespace fs = std::filesystem;
using rostest::Child;
using rostest::poll;

namespace {

const std::string kCli = DICHFLOW_CLI;
const std::string kGraphs = std::string(DICHFLOW_SOURCE_DIR) + "/graphs";

fs::path g_dir;
std::unique_ptr<rostest::Roscore> g_core;
std::string g_skip;

class RosEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    g_dir = fs::temp_directory_path() / ("dichflow-ros-tests-" + std::to_string(::getpid()));
    fs::remove_all(g_dir);
    fs::create_directories(g_dir);
    // roscpp's and roscore's log files go to the test's folder, not to ~/.ros.
    ::setenv("ROS_HOME", g_dir.c_str(), 1);
    ::setenv("ROS_LOG_DIR", g_dir.c_str(), 1);
    g_core = rostest::Roscore::start(g_dir.string(), g_skip);
    if (g_core) rostest::init_node(g_core->uri());
  }
  void TearDown() override {
    rostest::shutdown_node();
    g_core.reset();  // SIGINT to roscore, by PID
    fs::remove_all(g_dir);
  }
};
const auto* const g_env = ::testing::AddGlobalTestEnvironment(new RosEnvironment);

#define REQUIRE_ROSCORE() \
  if (!g_core) GTEST_SKIP() << "no roscore: " << g_skip

#ifdef DICHFLOW_ROS_GRAPH_PLUGINS
#define REQUIRE_GRAPH_PLUGINS()
#else
#define REQUIRE_GRAPH_PLUGINS() GTEST_SKIP() << "the dich, steering, record, io or teleop plugin is not part of this build"
#endif

// Publishes scene frames at `fps` on a thread of its own until stopped; frame i is scene_frame(first + i).
class Camera {
 public:
  Camera(const std::string& topic, double fps, int first = 0, int count = -1, bool compressed = false)
      : pub_(topic, compressed), fps_(fps), first_(first), count_(count) {}
  ~Camera() { stop(); }
  void start() {
    thread_ = std::thread([this] {
      const auto period = std::chrono::duration<double>(1.0 / fps_);
      auto next = std::chrono::steady_clock::now();
      for (int i = 0; !quit_ && (count_ < 0 || i < count_); ++i) {
        if (malformed_at_ == i) {
          malformed_time_ = rostest::now();
          pub_.publish_malformed(malformed_time_);
        } else {
          if (on_frame_) on_frame_(i);
          pub_.publish(rostest::scene_frame(first_ + i), rostest::now(), static_cast<std::uint32_t>(i));
        }
        last_publish_ = rostest::now();
        published_ = i + 1;
        next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
        std::this_thread::sleep_until(next);
      }
      done_ = true;
    });
  }
  void stop() {
    quit_ = true;
    if (thread_.joinable()) thread_.join();
  }
  bool wait_subscribed(double timeout_s) { return poll([&] { return pub_.subscribers() > 0; }, timeout_s); }
  double last_publish() const { return last_publish_; }
  int published() const { return published_; }
  bool done() const { return done_; }
  int malformed_at_ = -1;                  // publish a broken image instead of frame i
  std::atomic<double> malformed_time_{0};
  std::function<void(int)> on_frame_;      // called before frame i goes out (the command and odometry in force at it)

 private:
  rostest::ImagePublisher pub_;
  double fps_;
  int first_, count_;
  std::thread thread_;
  std::atomic<bool> quit_{false}, done_{false};
  std::atomic<double> last_publish_{0};
  std::atomic<int> published_{0};
};

std::vector<std::string> env_for_dichflow() {
  return {"ROS_MASTER_URI=" + g_core->uri(), "ROS_HOSTNAME=127.0.0.1", "ROS_HOME=" + g_dir.string(), "ROS_LOG_DIR=" + g_dir.string(),
          "DICHFLOW_CACHE_DIR=" + std::string(DICHFLOW_TEST_CACHE_DIR)};
}

std::unique_ptr<Child> dichflow(const std::string& name, std::vector<std::string> args) {
  args.insert(args.begin(), kCli);
  return std::make_unique<Child>(args, (g_dir / (name + ".out")).string(), (g_dir / (name + ".err")).string(), env_for_dichflow());
}

// The teach record every repeat test uses, made once by graphs/ros/teach.yaml from 150 frames at 30 fps with a
// teleop publishing 0.3 m/s on /cmd_vel and odometry on /odom, ended by end_after.
const fs::path& teach_record(std::string& failure) {
  static fs::path record;
  static std::string why;
  if (!record.empty() || !why.empty()) {
    failure = why;
    return record;
  }
  const fs::path dir = g_dir / "teach";
  rostest::TwistPublisher teleop("/cmd_vel");
  rostest::OdometryPublisher odom("/odom");
  auto run = dichflow("teach", {"run", kGraphs + "/ros/teach.yaml", "--set", "record=" + dir.string(), "--set", "end_after=1.5",
                                "--set", "display=off"});
  Camera cam("/camera/image_raw", 30, 0, 150);
  cam.on_frame_ = [&](int i) {
    teleop.publish(0.3, 0.0);
    odom.publish(0.01 * i, 0, 0, 0.3, 0, rostest::now());
  };
  if (!cam.wait_subscribed(30) || !poll([&] { return teleop.subscribers() > 0 && odom.subscribers() > 0; }, 30)) {
    why = "the teach graph did not subscribe to the topics: " + run->err();
  } else {
    cam.start();
    const int rc = run->wait(60);
    if (rc != 0) why = "graphs/ros/teach.yaml exited " + std::to_string(rc) + ": " + run->err();
    else record = dir;
  }
  failure = why;
  return record;
}

// ---- teach ----------------------------------------------------------------------------------------------

TEST(RosGraphs, TeachRecordsTheImagesWithTheTeleopCommandsAndOdometry) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& rec = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  auto r = dichflow::record::Reader::open(rec.string());
  // Frames are kept once the first command arrived (only_while_moving): nearly all 150.
  EXPECT_GE(r.size(), 120u);
  EXPECT_LE(r.size(), 150u);
  for (std::size_t i = 0; i < r.size(); ++i) {
    const auto& row = r.row(i);
    EXPECT_NEAR(row.v, 0.3, 1e-9) << "frame " << i;
    EXPECT_FALSE(std::isnan(row.odom_x)) << "frame " << i;
  }
  // Each stored frame is one the camera published, pixel for pixel: frame_number = index on the topic.
  for (std::size_t i : {std::size_t{0}, r.size() / 2, r.size() - 1}) {
    const cv::Mat expected = rostest::scene_frame(static_cast<int>(r.row(i).frame_number));
    EXPECT_EQ(cv::norm(r.frame(i), expected, cv::NORM_INF), 0) << "frame " << i;
  }
  EXPECT_TRUE(fs::exists(rec / "record.yaml"));
}

// A teach on a robot ends with Ctrl-C: the record and its difference images are complete all the same.
TEST(RosGraphs, TeachEndedWithCtrlCKeepsTheRecordAndItsDifferenceImages) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  const fs::path dir = g_dir / "teach-sigint";
  rostest::TwistPublisher teleop("/cmd_vel");
  auto run = dichflow("teach-sigint", {"run", kGraphs + "/ros/teach.yaml", "--set", "record=" + dir.string(), "--set", "display=off"});
  Camera cam("/camera/image_raw", 30, 0, 60);
  cam.on_frame_ = [&](int) { teleop.publish(0.3, 0.0); };
  ASSERT_TRUE(cam.wait_subscribed(30)) << run->err();
  ASSERT_TRUE(poll([&] { return teleop.subscribers() > 0; }, 30)) << run->err();
  cam.start();
  ASSERT_TRUE(poll([&] { return cam.done(); }, 30));
  run->signal(SIGINT);
  EXPECT_EQ(run->wait(60), 130) << run->err();
  auto r = dichflow::record::Reader::open(dir.string());
  EXPECT_GE(r.size(), 40u);
  EXPECT_TRUE(r.warnings().empty());
  // The teach cache lives in the user cache folder (never beside the record); the teach run names its file.
  const std::string err = run->err();
  const std::string said = "teach difference images ready for the repeat (";
  const auto at = err.find(said);
  ASSERT_NE(at, std::string::npos) << err;
  const auto end = err.find(".bin)", at);
  ASSERT_NE(end, std::string::npos) << err;
  const fs::path cache = err.substr(at + said.size(), end + 4 - at - said.size());
  EXPECT_TRUE(fs::is_regular_file(cache)) << cache;
  EXPECT_FALSE(fs::exists(dir / "dich-cache")) << "a cache written into the record";
}

// ---- repeat: /cmd_vel and its safety ------------------------------------------------------------------

struct RepeatRun {
  std::unique_ptr<Child> run;
  std::unique_ptr<rostest::TwistRecorder> cmd;
  std::unique_ptr<Camera> cam;
};

RepeatRun start_repeat(const std::string& name, const fs::path& teach, int count = -1, std::vector<std::string> extra = {}) {
  RepeatRun r;
  r.cmd = std::make_unique<rostest::TwistRecorder>("/cmd_vel");
  std::vector<std::string> args{"run", kGraphs + "/ros/repeat_online.yaml", "--set", "teach=" + teach.string(),
                                "--set", "record=" + (g_dir / (name + "-record")).string(), "--set", "output=" + (g_dir / (name + "-out")).string(),
                                "--set", "display=off"};
  args.insert(args.end(), extra.begin(), extra.end());
  r.run = dichflow(name, args);
  r.cam = std::make_unique<Camera>("/camera/image_raw", 30, 0, count);
  return r;
}

bool moving(const rostest::TwistSample& s) { return s.v != 0 || s.omega != 0; }

// Waits until dichflow drives (nonzero commands on /cmd_vel) while the camera publishes.
::testing::AssertionResult drives(RepeatRun& r) {
  if (!r.cam->wait_subscribed(30)) return ::testing::AssertionFailure() << "no subscriber on the image topic: " << r.run->err();
  if (!poll([&] { return r.cmd->publishers() > 0; }, 30)) return ::testing::AssertionFailure() << "no publisher on /cmd_vel: " << r.run->err();
  r.cam->start();
  if (!poll([&] {
        auto s = r.cmd->samples();
        return std::count_if(s.begin(), s.end(), moving) >= 10;
      }, 30))
    return ::testing::AssertionFailure() << "no motion command on /cmd_vel: " << r.run->err();
  return ::testing::AssertionSuccess();
}

// The first zero after time t, and whether anything moving came after it.
std::optional<rostest::TwistSample> first_zero_after(const std::vector<rostest::TwistSample>& s, double t, bool& moved_after) {
  moved_after = false;
  std::optional<rostest::TwistSample> zero;
  for (const auto& x : s) {
    if (x.received < t) continue;
    if (!zero && !moving(x)) zero = x;
    else if (zero && moving(x)) moved_after = true;
  }
  return zero;
}

TEST(RosTwist, ZeroWithinTheCommandTimeoutWhenImagesStop) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& teach = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  auto r = start_repeat("stall", teach, -1, {"--set", "command_timeout=0.3"});
  ASSERT_TRUE(drives(r));
  r.cam->stop();  // the camera node hangs: no more images
  const double stalled = r.cam->last_publish();
  bool moved_after = false;
  std::optional<rostest::TwistSample> zero;
  ASSERT_TRUE(poll([&] { return (zero = first_zero_after(r.cmd->samples(), stalled, moved_after)).has_value(); }, 10))
      << "no zero on /cmd_vel after the images stopped\n" << r.run->err();
  // command_timeout 0.3 s after the last command, which followed the last image: at most 0.3 s + the last frame's
  // processing + scheduling under load; the bound is generous, the figure is printed.
  const double delay = zero->received - stalled;
  std::printf("zero on /cmd_vel %.1f ms after the last image (command_timeout 300 ms)\n", delay * 1e3);
  EXPECT_GE(delay, 0.25);
  EXPECT_LT(delay, 1.0);
  EXPECT_FALSE(moved_after);
  EXPECT_TRUE(r.run->running()) << "the repeat keeps waiting for images: " << r.run->err();
  r.run->signal(SIGINT);
  EXPECT_EQ(r.run->wait(30), 130) << r.run->err();
}

TEST(RosTwist, ZeroOnCtrlC) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& teach = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  auto r = start_repeat("sigint", teach);
  ASSERT_TRUE(drives(r));
  const double at = rostest::now();
  r.run->signal(SIGINT);  // images keep coming: only the signal can stop the robot
  bool moved_after = false;
  std::optional<rostest::TwistSample> zero;
  ASSERT_TRUE(poll([&] { return (zero = first_zero_after(r.cmd->samples(), at, moved_after)).has_value(); }, 10))
      << "no zero on /cmd_vel after SIGINT\n" << r.run->err();
  std::printf("zero on /cmd_vel %.1f ms after SIGINT\n", (zero->received - at) * 1e3);
  EXPECT_LT(zero->received - at, 1.0);
  EXPECT_EQ(r.run->wait(30), 130) << r.run->err();
  r.cam->stop();
  const auto s = r.cmd->samples();
  ASSERT_FALSE(s.empty());
  EXPECT_FALSE(moving(s.back())) << "the last command on /cmd_vel must be a zero";
  first_zero_after(s, at, moved_after);
  EXPECT_FALSE(moved_after) << "a motion command after the zero";
}

TEST(RosTwist, ZeroOnAGraphError) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& teach = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  auto r = start_repeat("error", teach);
  r.cam->malformed_at_ = 60;  // 2 s in: the camera driver sends a broken image; frames go on after it
  ASSERT_TRUE(drives(r));
  ASSERT_TRUE(poll([&] { return r.cam->published() > 61; }, 30));
  const double at = r.cam->malformed_time_;
  const int rc = r.run->wait(30);
  EXPECT_EQ(rc, 1) << r.run->err();
  EXPECT_NE(r.run->err().find("needs 230400 bytes of data but has 1000, received on /camera/image_raw"), std::string::npos) << r.run->err();
  r.cam->stop();
  const auto s = r.cmd->samples();
  ASSERT_FALSE(s.empty());
  EXPECT_FALSE(moving(s.back())) << "the last command on /cmd_vel must be a zero after the error";
  bool moved_after = false;
  const auto zero = first_zero_after(s, at, moved_after);
  ASSERT_TRUE(zero.has_value()) << "no zero after the broken image";
  std::printf("zero on /cmd_vel %.1f ms after the broken image was published\n", (zero->received - at) * 1e3);
  EXPECT_LT(zero->received - at, 1.0);
  EXPECT_FALSE(moved_after) << "a motion command after the zero";
}

TEST(RosGraphs, RepeatLocalisesPublishesTheStatusAndStopsAtTheEndOfTheRoute) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& teach = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  rostest::StringRecorder status("/dich/status");
  auto r = start_repeat("route", teach, 170);  // the taught frames, and a little more
  ASSERT_TRUE(drives(r));
  const int rc = r.run->wait(60);
  EXPECT_EQ(rc, 0) << "steering.dich stops the run at the end of the route\n" << r.run->err();
  const auto values = status.values();
  EXPECT_NE(std::find(values.begin(), values.end(), "tracking"), values.end());
  EXPECT_NE(std::find(values.begin(), values.end(), "end_of_route"), values.end());
  const auto s = r.cmd->samples();
  ASSERT_FALSE(s.empty());
  EXPECT_FALSE(moving(s.back())) << "zero at the end of the route";
  EXPECT_LT(r.cam->published(), 170) << "the route ended before the camera did";
}

// ---- master problems ----------------------------------------------------------------------------------

TEST(RosTwist, AnUnreachableMasterIsAClearError) {
  REQUIRE_ROSCORE();
  std::vector<std::string> env = env_for_dichflow();
  env[0] = "ROS_MASTER_URI=http://127.0.0.1:9";  // discard port: nothing answers
  const std::string graph = (g_dir / "twist.yaml").string();
  {
    std::ofstream f(graph);
    f << "dichflow: 1\nstages:\n  v: {type: test.velocity, params: {count: 5}}\n  drive: {type: ros.twist, params: {master_timeout: 0.3}}\n"
         "connections:\n  - v.command -> drive.command\n";
  }
  Child run({kCli, "run", graph}, (g_dir / "master.out").string(), (g_dir / "master.err").string(), env);
  EXPECT_NE(run.wait(30), 0);
  EXPECT_NE(run.err().find("the ROS master at http://127.0.0.1:9"), std::string::npos) << run.err();
  EXPECT_NE(run.err().find("does not answer"), std::string::npos) << run.err();
}

TEST(RosTwist, ClampsToTheLimitsAndPublishesZeroAtTheEndOfTheStream) {
  REQUIRE_ROSCORE();
  const std::string graph = (g_dir / "limits.yaml").string();
  {
    std::ofstream f(graph);
    f << "dichflow: 1\nstages:\n  v: {type: test.velocity, params: {v: 2.0, omega: -3.0, rate: 20, count: 40}}\n"
         "  drive: {type: ros.twist, params: {topic: /limits_cmd, max_v: 0.5, max_omega: 1.0}}\nconnections:\n  - v.command -> drive.command\n";
  }
  rostest::TwistRecorder cmd("/limits_cmd");
  auto run = dichflow("limits", {"run", graph});
  EXPECT_EQ(run->wait(60), 0) << run->err();
  ASSERT_TRUE(poll([&] { return cmd.count() > 0 && !moving(cmd.samples().back()); }, 5)) << "no zero at the end\n" << run->err();
  const auto s = cmd.samples();
  const auto moving_count = std::count_if(s.begin(), s.end(), moving);
  EXPECT_GE(moving_count, 10) << "commands published before the recorder connected are lost; most of the 2 s must arrive";
  for (const auto& x : s)
    if (moving(x)) {
      EXPECT_EQ(x.v, 0.5);
      EXPECT_EQ(x.omega, -1.0);
    }
}

// ---- bags ---------------------------------------------------------------------------------------------

TEST(RosBags, ARosbagRecordBagImportsWithTheSameFrames) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  const fs::path bag = g_dir / "drive.bag";
  Child recorder({"rosbag", "record", "-O", bag.string(), "/camera/image_raw", "/cmd_vel", "/odom"}, (g_dir / "rosbag.out").string(),
                 (g_dir / "rosbag.err").string(), env_for_dichflow());
  rostest::TwistPublisher teleop("/cmd_vel");
  rostest::OdometryPublisher odom("/odom");
  Camera cam("/camera/image_raw", 30, 0, 60);
  cam.on_frame_ = [&](int i) {
    teleop.publish(0.25, i < 30 ? 0.0 : 0.1);
    odom.publish(0.01 * i, 0.002 * i, 0.001 * i, 0.25, 0, rostest::now());
  };
  ASSERT_TRUE(cam.wait_subscribed(30)) << recorder.err();
  ASSERT_TRUE(poll([&] { return teleop.subscribers() > 0 && odom.subscribers() > 0; }, 30)) << recorder.err();
  // The teleop and the odometry run before the camera does, as on a robot: the first image has a command in
  // force (each topic is its own connection to the recorder, so a command published just before an image can
  // still be recorded just after it).
  for (int k = 0; k < 10; ++k) {
    teleop.publish(0.25, 0.0);
    odom.publish(0, 0, 0, 0.25, 0, rostest::now());
    std::this_thread::sleep_for(std::chrono::milliseconds(33));
  }
  cam.start();
  ASSERT_TRUE(poll([&] { return cam.done(); }, 30));
  cam.stop();
  // rosbag record writes from its own queue: give it until the file stops growing, then Ctrl-C its group
  // (as a terminal does: `rosbag record` is a Python wrapper around the recorder).
  const fs::path active = bag.string() + ".active";
  std::uintmax_t last = 0;
  int stable = 0;
  poll([&] {
    const std::uintmax_t now = fs::exists(active) ? fs::file_size(active) : 0;
    stable = now == last && now > 0 ? stable + 1 : 0;
    last = now;
    return stable >= 5;
  }, 10, 0.1);
  ::kill(-recorder.pid(), SIGINT);
  EXPECT_GE(recorder.wait(30), 0) << recorder.err();
  ASSERT_TRUE(poll([&] { return fs::exists(bag); }, 10)) << "rosbag record left no " << bag << "\n" << recorder.err();

  const fs::path rec = g_dir / "bag-record";
  auto run = dichflow("import", {"run", kGraphs + "/tools/import_rosbag.yaml", "--set", "input=" + bag.string(), "--set", "output=" + rec.string()});
  ASSERT_EQ(run->wait(60), 0) << run->err();
  auto r = dichflow::record::Reader::open(rec.string());
  ASSERT_EQ(r.size(), 60u) << "every published frame is in the bag and in the record";
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r.row(i).frame_number, static_cast<std::int64_t>(i));
    EXPECT_EQ(cv::norm(r.frame(i), rostest::scene_frame(static_cast<int>(i)), cv::NORM_INF), 0) << "frame " << i;
    EXPECT_NEAR(r.row(i).v, 0.25, 1e-12) << "frame " << i;
    if (i > 0) {
      EXPECT_GT(r.row(i).timestamp, r.row(i - 1).timestamp);
    }
  }
  // Commands are those in force when each image was recorded: the turn starts at about frame 30.
  EXPECT_EQ(r.row(10).omega, 0.0);
  EXPECT_NEAR(r.row(50).omega, 0.1, 1e-12);
  EXPECT_FALSE(std::isnan(r.row(59).odom_x));

  // And back: the record exported as a bag, imported again, is the same frames.
  const fs::path bag2 = g_dir / "again.bag";
  auto ex = dichflow("export", {"run", kGraphs + "/tools/export_rosbag.yaml", "--set", "input=" + rec.string(), "--set", "output=" + bag2.string()});
  ASSERT_EQ(ex->wait(60), 0) << ex->err();
  const fs::path rec2 = g_dir / "bag-record-again";
  auto im = dichflow("import2", {"run", kGraphs + "/tools/import_rosbag.yaml", "--set", "input=" + bag2.string(), "--set", "output=" + rec2.string()});
  ASSERT_EQ(im->wait(60), 0) << im->err();
  auto r2 = dichflow::record::Reader::open(rec2.string());
  ASSERT_EQ(r2.size(), r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(cv::norm(r2.frame(i), r.frame(i), cv::NORM_INF), 0) << "frame " << i;
    EXPECT_NEAR(r2.row(i).timestamp, r.row(i).timestamp, 1e-6);
    EXPECT_FALSE(std::isnan(r.row(i).omega) || std::isnan(r.row(i).odom_theta)) << "frame " << i << ": command and odometry in force";
    EXPECT_NEAR(r2.row(i).omega, r.row(i).omega, 1e-12) << "frame " << i;
    EXPECT_NEAR(r2.row(i).odom_theta, r.row(i).odom_theta, 1e-9) << "frame " << i;
  }
}

// The "done when": a bag recorded with `rosbag record` repeats offline with the same figures as the same
// frames imported from image files (graphs/tools/import_images.yaml), against the teach record made through ROS.
TEST(RosBags, ABagRepeatsOfflineWithTheSameFiguresAsTheSameFramesFromImages) {
  REQUIRE_ROSCORE();
  REQUIRE_GRAPH_PLUGINS();
  std::string why;
  const fs::path& teach = teach_record(why);
  ASSERT_TRUE(why.empty()) << why;
  const fs::path bag = g_dir / "repeat.bag";
  Child recorder({"rosbag", "record", "-O", bag.string(), "/camera/image_raw"}, (g_dir / "rosbag2.out").string(), (g_dir / "rosbag2.err").string(),
                 env_for_dichflow());
  Camera cam("/camera/image_raw", 30, 0, 120);
  ASSERT_TRUE(cam.wait_subscribed(30)) << recorder.err();
  cam.start();
  ASSERT_TRUE(poll([&] { return cam.done(); }, 30));
  cam.stop();
  const fs::path active = bag.string() + ".active";
  std::uintmax_t last = 0;
  int stable = 0;
  poll([&] {
    const std::uintmax_t now = fs::exists(active) ? fs::file_size(active) : 0;
    stable = now == last && now > 0 ? stable + 1 : 0;
    last = now;
    return stable >= 5;
  }, 10, 0.1);
  ::kill(-recorder.pid(), SIGINT);
  EXPECT_GE(recorder.wait(30), 0) << recorder.err();
  ASSERT_TRUE(poll([&] { return fs::exists(bag); }, 10)) << recorder.err();

  const fs::path from_bag = g_dir / "offline-bag", from_images = g_dir / "offline-images", pngs = g_dir / "pngs";
  auto im = dichflow("import-bag", {"run", kGraphs + "/tools/import_rosbag.yaml", "--set", "input=" + bag.string(), "--set", "output=" + from_bag.string()});
  ASSERT_EQ(im->wait(60), 0) << im->err();
  fs::create_directories(pngs);
  for (int i = 0; i < 120; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame%03d.png", i);
    ASSERT_TRUE(cv::imwrite((pngs / name).string(), rostest::scene_frame(i)));
  }
  auto ii = dichflow("import-images", {"run", kGraphs + "/tools/import_images.yaml", "--set", "input=" + pngs.string(), "--set", "output=" + from_images.string()});
  ASSERT_EQ(ii->wait(60), 0) << ii->err();
  auto repeat = [&](const fs::path& rec, const std::string& name) {
    const fs::path out = g_dir / (name + "-out");
    auto run = dichflow(name, {"run", kGraphs + "/repeat_offline.yaml", "--set", "teach=" + teach.string(), "--set", "repeat=" + rec.string(), "--set",
                               "output=" + out.string()});
    EXPECT_EQ(run->wait(120), 0) << run->err();
    return out;
  };
  const fs::path a = repeat(from_bag, "offline-from-bag"), b = repeat(from_images, "offline-from-images");
  // Columns that are figures (pairing, shift, confidence, status): the stamps differ by design (the bag's are
  // the publisher's clock, the images' index / fps), and so do the columns derived from them.
  auto table = [](const fs::path& csv) {
    auto reader = dichflow::csv::Reader::open(csv.string());
    std::vector<std::vector<std::string>> rows;
    for (std::vector<std::string> cells; reader.next(cells);) rows.push_back(cells);
    return rows;
  };
  const auto ta = table(a / "estimates.csv"), tb = table(b / "estimates.csv");
  ASSERT_GT(ta.size(), 10u) << "no estimates in " << a;
  ASSERT_EQ(ta.size(), tb.size());
  const auto& header = ta[0];
  int compared = 0;
  for (std::size_t c = 0; c < header.size(); ++c) {
    if (header[c].find("stamp") != std::string::npos || header[c].find("time") != std::string::npos) continue;
    for (std::size_t r = 1; r < ta.size(); ++r) {
      ASSERT_LT(c, ta[r].size());
      ASSERT_LT(c, tb[r].size());
      EXPECT_EQ(ta[r][c], tb[r][c]) << header[c] << " at row " << r;
    }
    ++compared;
  }
  EXPECT_GE(compared, 5);
  std::printf("offline repeat: %zu estimates, %d columns identical from the bag and from the image files\n", ta.size() - 1, compared);
}

}  // namespace
