// Graph-level tests of the sim plugin: scripted drives through the engine in lockstep, determinism, the
// camera's images, ground truth against a teach path, self-description and configuration errors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <numbers>

#include <opencv2/core.hpp>

#include "dichflow/msgs/image.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/plugin.hpp"
#include "dichflow/testing.hpp"
#include "sim/messages.hpp"

using dichflow::RunResult;
using dichflow::StageSpec;
using dichflow::msgs::Image;
using dichflow::msgs::Odometry;
using dichflow::msgs::Pose2D;
using dichflow::msgs::VelocityCommand;
using dichflow::testing::GraphHarness;
namespace fs = std::filesystem;

namespace {

const std::string kCorridor = DICHFLOW_SIM_WORLDS_DIR "/corridor.yaml";

// Summary of one image, recorded instead of the 900 KB image itself.
struct ImageInfo {
  std::uint64_t header_frame = 0, frame = 0;
  double header_stamp = 0, stamp = 0;
  int rows = 0, cols = 0, type = 0;
  std::uint64_t checksum = 0;  // FNV-1a over the pixels
  double stddev = 0;
  bool operator==(const ImageInfo&) const = default;
};

std::uint64_t fnv1a(const cv::Mat& m) {
  std::uint64_t h = 1469598103934665603ull;
  for (int r = 0; r < m.rows; ++r) {
    const auto* p = m.ptr<unsigned char>(r);
    for (std::size_t i = 0; i < m.cols * m.elemSize(); ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  return h;
}

struct ImageStore {
  std::mutex mu;
  std::map<std::string, std::vector<ImageInfo>> by_stage;
};

class ImageSummarySink : public dichflow::Stage {
 public:
  explicit ImageSummarySink(std::shared_ptr<ImageStore> s) : store_(std::move(s)) {}
  void configure(const dichflow::Config& c) override { name_ = c.name(); }
  void process(dichflow::ProcessContext& ctx) override {
    const auto& im = ctx.in<Image>("in");
    ImageInfo i;
    i.header_frame = ctx.header().frame;
    i.header_stamp = ctx.header().stamp;
    i.frame = im.frame;
    i.stamp = im.stamp;
    i.rows = im.image.rows;
    i.cols = im.image.cols;
    i.type = im.image.type();
    i.checksum = fnv1a(im.image);
    cv::Scalar mean, sd;
    cv::meanStdDev(im.image, mean, sd);
    i.stddev = sd[0];
    std::lock_guard lk(store_->mu);
    store_->by_stage[name_].push_back(i);
  }

 private:
  std::shared_ptr<ImageStore> store_;
  std::string name_;
};

// A harness with collecting sinks for every sim message type and an image summariser.
struct SimHarness {
  GraphHarness h;
  std::shared_ptr<ImageStore> images = std::make_shared<ImageStore>();
  SimHarness() {
    h.sink<Pose2D>("t.poses");
    h.sink<Odometry>("t.odometry");
    h.sink<VelocityCommand>("t.commands");
    h.sink<dichflow::sim::GroundTruth>("t.truth");
    StageSpec s("t.images", "records a summary (size, type, checksum) of each image");
    auto store = images;
    s.sink().input<Image>("in", "images").factory([store] { return std::unique_ptr<dichflow::Stage>(new ImageSummarySink(store)); });
    h.engine().add_stage(s, "(test)");
  }
  RunResult run(const std::string& yaml) {
    {
      std::lock_guard lk(images->mu);
      images->by_stage.clear();
    }
    return h.run_string(yaml);
  }
  std::vector<ImageInfo> image_infos(const std::string& stage) {
    std::lock_guard lk(images->mu);
    return images->by_stage[stage];
  }
};

// A scripted drive graph in lockstep: camera -> route_driver -> drive, with everything collected.
std::string drive_graph(const std::string& route, const std::string& world_params, const std::string& camera_params = "",
                        const std::string& route_params = "") {
  return "settings: {max_frames_in_flight: 1}\n"
         "resources:\n"
         "  w: {type: sim.world, params: {world: '" + kCorridor + "'" + world_params + "}}\n"
         "stages:\n"
         "  cam: {type: sim.camera, params: {world: w" + (camera_params.find("frames") == std::string::npos ? ", frames: 3000" : "") +
         camera_params + "}}\n"
         "  route: {type: sim.route_driver, params: {waypoints: '" + route + "'" + route_params + "}}\n"
         "  drive: {type: sim.drive, params: {world: w}}\n"
         "  poses: {type: t.poses}\n"
         "  odom: {type: t.odometry}\n"
         "  cmds: {type: t.commands}\n"
         "  images: {type: t.images}\n"
         "connections:\n"
         "  - cam.pose -> route.pose\n"
         "  - route.command -> drive.command\n"
         "  - cam.pose -> poses.in\n"
         "  - cam.odometry -> odom.in\n"
         "  - cam.image -> images.in\n"
         "  - route.command -> cmds.in\n";
}

// Distance from p to the polyline through `pts`.
double distance_to_polyline(const Pose2D& p, const std::vector<std::pair<double, double>>& pts) {
  double best = 1e9;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const double ax = pts[i].first, ay = pts[i].second, ex = pts[i + 1].first - ax, ey = pts[i + 1].second - ay;
    const double t = std::clamp(((p.x - ax) * ex + (p.y - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
    best = std::min(best, std::hypot(p.x - (ax + t * ex), p.y - (ay + t * ey)));
  }
  return best;
}

TEST(SimStages, StraightRouteIsFollowedAndTheGraphEndsAtItsEnd) {
  SimHarness s;
  // Start 15 cm left of a 6 m straight route along the corridor: pure pursuit must converge onto it.
  auto r = s.run(drive_graph("1.5,0; 7.5,0", ", start_y: 0.15", ", render: false", ", v: 0.5"));
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.status, RunResult::Status::Completed) << "the run ends by itself (stop -> at rest -> camera ends)";
  auto poses = s.h.collected<Pose2D>("poses");
  ASSERT_GT(poses.size(), 300u);
  EXPECT_LT(poses.size(), 3000u) << "ended by the route, not by the frame cap";
  EXPECT_DOUBLE_EQ(poses.front().y, 0.15);
  double max_y_late = 0, min_y = 1;
  for (auto& p : poses) {
    min_y = std::min(min_y, p.y);
    if (p.x > 4.0) max_y_late = std::max(max_y_late, std::abs(p.y));
  }
  EXPECT_LT(max_y_late, 0.05) << "lateral error on the second half of the straight route";
  EXPECT_GT(min_y, -0.05) << "no large overshoot to the other side";
  const Pose2D end = poses.back();
  EXPECT_LT(std::hypot(end.x - 7.5, end.y), 0.06) << "end " << end.x << ", " << end.y;
  EXPECT_LT(std::abs(end.theta), 0.05);
  auto cmds = s.h.collected<VelocityCommand>("cmds");
  ASSERT_EQ(cmds.size(), poses.size());
  EXPECT_TRUE(cmds.back().stop);
  EXPECT_FALSE(cmds.front().stop);
  // Frame numbers and stamps are simulated: frame k at k/30 s.
  auto frames = s.h.collected_frames("poses");
  for (std::size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i], i);
  auto od = s.h.collected<Odometry>("odom");
  ASSERT_EQ(od.size(), poses.size());
  EXPECT_NEAR(od.back().stamp, (poses.size() - 1) / 30.0, 1e-9);
  EXPECT_NEAR(od.back().v, 0.0, 1e-9) << "the last frame is the one at which the robot came to rest";
  EXPECT_GT(od[od.size() - 2].v, 0.0) << "... and the run ended right then";
  // Odometry starts at the truth and drifts from it (default wheel noise).
  EXPECT_EQ(od.front().pose.x, poses.front().x);
  const double drift = std::hypot(od.back().pose.x - end.x, od.back().pose.y - end.y);
  EXPECT_GT(drift, 1e-4);
  EXPECT_LT(drift, 0.3);
  std::printf("straight 6 m route: %zu frames, |y| <= %.4f m after x = 4, end (%.4f, %.4f), odometry drift %.4f m\n", poses.size(),
              max_y_late, end.x, end.y, drift);
}

TEST(SimStages, DoglegRouteIsFollowed) {
  SimHarness s;
  const std::vector<std::pair<double, double>> route{{1.5, 0}, {5, 0}, {7, 0.6}, {11, 0.6}};
  auto r = s.run(drive_graph("1.5,0; 5,0; 7,0.6; 11,0.6", "", ", render: false"));
  ASSERT_TRUE(r.ok()) << r.error;
  auto poses = s.h.collected<Pose2D>("poses");
  ASSERT_GT(poses.size(), 100u);
  double worst = 0;
  for (auto& p : poses) worst = std::max(worst, distance_to_polyline(p, route));
  // Pure pursuit cuts the corners (lookahead 0.6 m) but stays close to the path.
  EXPECT_LT(worst, 0.06);
  EXPECT_LT(std::hypot(poses.back().x - 11, poses.back().y - 0.6), 0.06);
  std::printf("dogleg route: %zu frames, max distance to the polyline %.4f m\n", poses.size(), worst);
}

TEST(SimStages, RunsAreDeterministicAndSeedsMatter) {
  // With sensor noise and wheel noise: same seed, identical poses, odometry and images.
  const std::string route = "1.5,0; 4,0; 5,0.3";
  auto graph = [&](int seed) { return drive_graph(route, ", noise: 2, seed: " + std::to_string(seed), ", frames: 150"); };
  SimHarness a, b, c;
  ASSERT_TRUE(a.run(graph(7)).ok());
  ASSERT_TRUE(b.run(graph(7)).ok());
  ASSERT_TRUE(c.run(graph(8)).ok());
  auto pa = a.h.collected<Pose2D>("poses"), pb = b.h.collected<Pose2D>("poses"), pc = c.h.collected<Pose2D>("poses");
  ASSERT_EQ(pa.size(), 150u);
  ASSERT_EQ(pb.size(), pa.size());
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ASSERT_EQ(pa[i].x, pb[i].x) << i;
    ASSERT_EQ(pa[i].y, pb[i].y) << i;
    ASSERT_EQ(pa[i].theta, pb[i].theta) << i;
  }
  auto oa = a.h.collected<Odometry>("odom"), ob = b.h.collected<Odometry>("odom"), oc = c.h.collected<Odometry>("odom");
  for (std::size_t i = 0; i < oa.size(); ++i) ASSERT_EQ(oa[i].pose.x, ob[i].pose.x) << i;
  auto ia = a.image_infos("images"), ib = b.image_infos("images"), ic = c.image_infos("images");
  ASSERT_EQ(ia.size(), 150u);
  EXPECT_EQ(ia, ib) << "identical image checksums";
  // Another seed: the truth is steered from the truth, so it is identical; odometry and sensor noise differ.
  ASSERT_EQ(pc.size(), pa.size());
  for (std::size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].x, pc[i].x) << i;
  EXPECT_NE(oa.back().pose.x, oc.back().pose.x);
  std::size_t same = 0;
  for (std::size_t i = 0; i < ia.size(); ++i) same += ia[i].checksum == ic[i].checksum;
  EXPECT_EQ(same, 0u);
}

TEST(SimStages, CameraRenders640x480BgrWithSimulatedFrameAndStamp) {
  SimHarness s;
  auto r = s.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"('}}
stages:
  cam: {type: sim.camera, params: {world: w, frames: 5}}
  images: {type: t.images}
  poses: {type: t.poses}
connections: [cam.image -> images.in, cam.pose -> poses.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto im = s.image_infos("images");
  ASSERT_EQ(im.size(), 5u);
  for (std::size_t i = 0; i < im.size(); ++i) {
    EXPECT_EQ(im[i].cols, 640);
    EXPECT_EQ(im[i].rows, 480);
    EXPECT_EQ(im[i].type, CV_8UC3);
    EXPECT_EQ(im[i].frame, i);
    EXPECT_EQ(im[i].header_frame, i);
    EXPECT_DOUBLE_EQ(im[i].stamp, i / 30.0);
    EXPECT_DOUBLE_EQ(im[i].header_stamp, i / 30.0);
    EXPECT_GT(im[i].stddev, 10.0) << "a textured corridor, not a flat image";
  }
  // No drive: the robot stays at the world's start pose (1.5, 0, 0) (the view still changes: a pedestrian walks).
  for (auto& p : s.h.collected<Pose2D>("poses")) {
    EXPECT_EQ(p.x, 1.5);
    EXPECT_EQ(p.y, 0.0);
    EXPECT_EQ(p.theta, 0.0);
  }
  // Camera parameters of the world: size, and light scaling the image.
  SimHarness dark;
  ASSERT_TRUE(dark.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"(', width: 320, height: 240, light: 0.5}}
stages:
  cam: {type: sim.camera, params: {world: w, frames: 1}}
  images: {type: t.images}
connections: [cam.image -> images.in]
)").ok());
  auto d = dark.image_infos("images");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cols, 320);
  EXPECT_EQ(d[0].rows, 240);
  EXPECT_LT(d[0].stddev, im[0].stddev * 0.7) << "half the light, about half the contrast";
}

TEST(SimStages, StopWithoutEndOnStopHaltsButKeepsRunning) {
  SimHarness s;
  std::string g = drive_graph("1.5,0; 2.0,0", "", ", render: false, frames: 200");
  const std::string plain = "drive: {type: sim.drive, params: {world: w}}";
  g.replace(g.find(plain), plain.size(), "drive: {type: sim.drive, params: {world: w, end_on_stop: false}}");
  auto r = s.run(g);
  ASSERT_TRUE(r.ok()) << r.error;
  auto poses = s.h.collected<Pose2D>("poses");
  EXPECT_EQ(poses.size(), 200u) << "ended by the frame cap only";
  EXPECT_NEAR(poses.back().x, 2.0, 0.06);
  EXPECT_EQ(poses[150].x, poses.back().x) << "at rest after the stop";
}

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("sim_stage_tests_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TEST(SimStages, GroundTruthAgainstATeachPath) {
  // Teach path: straight along y = 0 from x = 1 to 12, 1 cm apart, frames numbered from 100.
  const fs::path teach = temp_dir() / "teach.csv";
  {
    std::ofstream t(teach);
    t << "frame,x,y,theta\n";
    for (int i = 0; i <= 1100; ++i) t << 100 + i << "," << 1.0 + 0.01 * i << ",0,0\n";
  }
  SimHarness s;
  // Repeat 20 cm to the left of it, from a waypoint file.
  const fs::path route = temp_dir() / "route.yaml";
  std::ofstream(route) << "waypoints: [[1.5, 0.2], [6, 0.2]]\n";
  auto r = s.run(R"(
settings: {max_frames_in_flight: 1}
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"(', start_y: 0.2}}
stages:
  cam: {type: sim.camera, params: {world: w, render: false}}
  route: {type: sim.route_driver, params: {waypoints_file: ')" + route.string() + R"('}}
  drive: {type: sim.drive, params: {world: w}}
  gt: {type: sim.ground_truth, params: {teach: ')" + teach.string() + R"('}}
  truth: {type: t.truth}
  poses: {type: t.poses}
connections: [cam.pose -> route.pose, route.command -> drive.command, cam.pose -> gt.pose, gt.ground_truth -> truth.in, cam.pose -> poses.in]
)");
  ASSERT_TRUE(r.ok()) << r.error;
  auto gt = s.h.collected<dichflow::sim::GroundTruth>("truth");
  auto poses = s.h.collected<Pose2D>("poses");
  ASSERT_EQ(gt.size(), poses.size());
  ASSERT_GT(gt.size(), 100u);
  for (std::size_t i = 0; i < gt.size(); ++i) {
    ASSERT_NEAR(gt[i].lateral_error, 0.2, 1e-9) << i;
    ASSERT_NEAR(gt[i].heading_error, 0.0, 1e-9) << i;
    ASSERT_EQ(gt[i].teach_index, std::lround((poses[i].x - 1.0) / 0.01)) << i;
    ASSERT_EQ(gt[i].teach_frame, gt[i].teach_index + 100) << i;
    ASSERT_NEAR(gt[i].arc_length, poses[i].x - 1.0, 1e-9) << i;
    ASSERT_EQ(gt[i].along_error, 0.0);
    if (i > 0) {
      ASSERT_GE(gt[i].teach_index, gt[i - 1].teach_index);
    }
  }

  // A teach record directory (frames.csv with odometry columns) and a yawed robot at rest: heading error and
  // the shift it causes in a 256 px wide image with a 60 degree field of view.
  const fs::path rec = temp_dir() / "rec";
  fs::create_directories(rec);
  {
    std::ofstream f(rec / "frames.csv");
    f << "frame_number,timestamp,v,omega,odom_x,odom_y,odom_theta\n";
    for (int i = 0; i <= 100; ++i) f << i << "," << i / 30.0 << ",0.3,0," << 1.0 + 0.01 * i << ",0,0\n";
  }
  SimHarness y;
  ASSERT_TRUE(y.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"(', start_x: 1.5, start_y: -0.1, start_theta_deg: 3}}
stages:
  cam: {type: sim.camera, params: {world: w, frames: 2, render: false}}
  gt: {type: sim.ground_truth, params: {teach: ')" + rec.string() + R"('}}
  truth: {type: t.truth}
connections: [cam.pose -> gt.pose, gt.ground_truth -> truth.in]
)").ok());
  auto g2 = y.h.collected<dichflow::sim::GroundTruth>("truth");
  ASSERT_EQ(g2.size(), 2u);
  const double dtheta = 3 * std::numbers::pi / 180;
  EXPECT_NEAR(g2[0].heading_error, dtheta, 1e-12);
  EXPECT_NEAR(g2[0].lateral_error, -0.1, 1e-12);
  EXPECT_EQ(g2[0].teach_index, 50);
  EXPECT_NEAR(g2[0].expected_shift_px, 128.0 / std::tan(std::numbers::pi / 6) * std::tan(dtheta), 1e-9);
  EXPECT_NEAR(g2[0].expected_shift_px, 11.62, 0.01) << "positive: yawed left, content moves right";
}

TEST(SimStages, InspectDescribesEveryParameterAndPort) {
  dichflow::Engine e;
  e.load_search_path();
  for (const char* type : {"sim.camera", "sim.drive", "sim.route_driver", "sim.ground_truth"}) {
    const StageSpec* s = e.find_stage(type);
    ASSERT_NE(s, nullptr) << type << " not found; plugins found: " << e.plugins().size();
    const std::string text = dichflow::describe_stage(*s, false);
    EXPECT_FALSE(s->doc().empty());
    EXPECT_GE(s->params().size(), 1u);
    for (auto& p : s->params()) {
      EXPECT_FALSE(p.doc.empty()) << type << "." << p.name;
      EXPECT_NE(text.find(p.name), std::string::npos) << type << "." << p.name;
      EXPECT_NE(text.find(p.doc), std::string::npos) << type << "." << p.name;
    }
    for (auto* ports : {&s->inputs(), &s->outputs()})
      for (auto& p : *ports) {
        EXPECT_FALSE(p.doc.empty()) << type << "." << p.name;
        EXPECT_NE(text.find(p.name + " : " + std::string(p.type->name)), std::string::npos) << text;
      }
  }
  const auto* w = e.find_resource("sim.world");
  ASSERT_NE(w, nullptr);
  const std::string text = dichflow::describe_resource(*w, false);
  for (auto& p : w->params()) {
    EXPECT_FALSE(p.doc.empty()) << p.name;
    EXPECT_NE(text.find(p.doc), std::string::npos) << p.name;
  }
  for (const char* name : {"world", "light", "seed", "start_x", "start_y", "start_theta_deg", "max_v", "max_omega", "max_accel",
                           "wheel_distance", "width", "height", "fov", "noise", "exposure", "period"})
    EXPECT_NE(w->find_param(name), nullptr) << name;
  // Ports other plugins wire to.
  EXPECT_NE(e.find_stage("sim.camera")->find_output("image"), nullptr);
  EXPECT_NE(e.find_stage("sim.camera")->find_output("pose"), nullptr);
  EXPECT_NE(e.find_stage("sim.camera")->find_output("odometry"), nullptr);
  EXPECT_EQ(e.find_stage("sim.drive")->find_input("command")->type->name, "dichflow.VelocityCommand");
}

TEST(SimStages, ConfigurationErrorsAreClear) {
  SimHarness s;
  auto no_route = s.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"('}}
stages:
  cam: {type: sim.camera, params: {world: w, frames: 2, render: false}}
  route: {type: sim.route_driver}
  drive: {type: sim.drive, params: {world: w}}
connections: [cam.pose -> route.pose, route.command -> drive.command]
)");
  EXPECT_FALSE(no_route.ok());
  EXPECT_NE(no_route.error.find("give the route: waypoints: 'x1,y1; x2,y2; ...' or waypoints_file: FILE"), std::string::npos) << no_route.error;

  auto bad_route = s.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"('}}
stages:
  cam: {type: sim.camera, params: {world: w, frames: 2, render: false}}
  route: {type: sim.route_driver, params: {waypoints: '1,0; 2,zero'}}
  drive: {type: sim.drive, params: {world: w}}
connections: [cam.pose -> route.pose, route.command -> drive.command]
)");
  EXPECT_NE(bad_route.error.find("waypoint 2 ('2,zero'): 'zero' is not a number"), std::string::npos) << bad_route.error;

  auto two_cameras = s.run(R"(
resources:
  w: {type: sim.world, params: {world: ')" + kCorridor + R"('}}
stages:
  a: {type: sim.camera, params: {world: w, frames: 2}}
  b: {type: sim.camera, params: {world: w, frames: 2}}
  pa: {type: t.poses}
  pb: {type: t.poses}
connections: [a.pose -> pa.in, b.pose -> pb.in]
)");
  EXPECT_FALSE(two_cameras.ok());
  EXPECT_NE(two_cameras.error.find("each sim.world takes one sim.camera"), std::string::npos) << two_cameras.error;

  auto bad_world = s.run(R"(
resources:
  w: {type: sim.world, params: {world: /nonexistent/world.yaml}}
stages:
  a: {type: sim.camera, params: {world: w, frames: 2}}
  pa: {type: t.poses}
connections: [a.pose -> pa.in]
)");
  EXPECT_FALSE(bad_world.ok());
  EXPECT_NE(bad_world.error.find("resource 'w' (sim.world) failed to load"), std::string::npos) << bad_world.error;
  EXPECT_NE(bad_world.error.find("/nonexistent/world.yaml"), std::string::npos) << bad_world.error;
}

TEST(SimStages, DemoGraphRunsToTheEndOfItsRoute) {
  GraphHarness h;
  const std::string file = DICHFLOW_SOURCE_DIR "/graphs/sim/drive_demo.yaml";
  testing::internal::CaptureStdout();
  auto r = h.run_file(file);
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.status, RunResult::Status::Completed);
  const auto lines = std::count(out.begin(), out.end(), '\n');
  EXPECT_GT(lines, 290) << "about 10 s of simulated time at 30 frames/s";
  EXPECT_LT(lines, 360);
  EXPECT_NE(out.find("frame=0 x=1.5 y=0 theta=0"), std::string::npos) << out.substr(0, 200);
}

}  // namespace
