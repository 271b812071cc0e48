// Waypoint strings and files, teach pose tables.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "sim/route_io.hpp"

using namespace dichflow::sim;
namespace fs = std::filesystem;

namespace {

fs::path temp_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("sim_route_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(RouteIo, ParsesWaypointStrings) {
  auto w = parse_waypoints(" 1.5,0; 21.5 , -0.25;3e1,1;");
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0], (Vec2{1.5, 0}));
  EXPECT_EQ(w[1], (Vec2{21.5, -0.25}));
  EXPECT_EQ(w[2], (Vec2{30, 1}));
  EXPECT_EQ(error_of([] { parse_waypoints("1,2; 3,x"); }), "waypoint 2 ('3,x'): 'x' is not a number");
  EXPECT_EQ(error_of([] { parse_waypoints("1,2; 3"); }), "waypoint 2 ('3'): expected 'x,y' (items are separated by ';')");
  EXPECT_EQ(error_of([] { parse_waypoints("  "); }), "no waypoints given; expected 'x1,y1; x2,y2; ...'");
}

TEST(RouteIo, LoadsWaypointFiles) {
  auto csv = temp_file("route.csv", "# a route\nx,y\n1.5, 0\n\n10,0.5 # bend\n");
  auto w = load_waypoints(csv.string());
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[1], (Vec2{10, 0.5}));
  auto yaml = temp_file("route.yaml", "waypoints:\n  - [1.5, 0]\n  - [5, 0]\n  - [8, 1]\n");
  EXPECT_EQ(load_waypoints(yaml.string()).size(), 3u);
  auto bare = temp_file("bare.yml", "[[0, 0], [1, 1]]\n");
  EXPECT_EQ(load_waypoints(bare.string())[1], (Vec2{1, 1}));
  auto bad = temp_file("bad.csv", "1,2\n3;4\n");
  EXPECT_EQ(error_of([&] { load_waypoints(bad.string()); }), bad.string() + ":2: expected 'x,y' (two numbers), got '3;4'");
  auto bad_yaml = temp_file("bad.yaml", "waypoints:\n  - [1, 2]\n  - [3, abc]\n");
  EXPECT_EQ(error_of([&] { load_waypoints(bad_yaml.string()); }), bad_yaml.string() + ":3: waypoint 2: 'abc' is not a number");
  EXPECT_NE(error_of([] { load_waypoints("/nonexistent/route.csv"); }).find("cannot open"), std::string::npos);
}

TEST(RouteIo, LoadsTeachPosesFromPlainAndRecordTables) {
  auto plain = temp_file("teach.csv", "frame,x,y,theta\n0,1.5,0,0\n1,1.6,0.01,0.02\n");
  auto t = load_teach_poses(plain.string());
  ASSERT_EQ(t.poses.size(), 2u);
  EXPECT_EQ(t.columns, "x,y,theta");
  EXPECT_EQ(t.frames, (std::vector<std::int64_t>{0, 1}));
  EXPECT_EQ(t.poses[1], (Pose2D{1.6, 0.01, 0.02}));

  // A teach record's frames.csv (record plugin format, extra columns after the fixed ones), given as the directory.
  const fs::path rec = plain.parent_path() / "rec";
  fs::create_directories(rec);
  std::ofstream(rec / "frames.csv") << "frame_number,timestamp,v,omega,odom_x,odom_y,odom_theta,true_x,true_y,true_theta\n"
                                       "5,0.1,0.3,0,1.0,0.0,0.0,1.1,0.2,0.3\n"
                                       "6,0.2,0.3,0,1.2,0.0,0.0,1.3,0.2,0.3\n";
  auto r = load_teach_poses(rec.string());
  EXPECT_EQ(r.columns, "true_x,true_y,true_theta") << "auto prefers the ground truth over odometry";
  EXPECT_EQ(r.frames, (std::vector<std::int64_t>{5, 6}));
  EXPECT_EQ(r.poses[0], (Pose2D{1.1, 0.2, 0.3}));
  auto o = load_teach_poses(rec.string(), "odom");
  EXPECT_EQ(o.columns, "odom_x,odom_y,odom_theta");
  EXPECT_EQ(o.poses[1], (Pose2D{1.2, 0.0, 0.0}));

  // io.csv's quoting: a text column holding a comma or a line break before the pose columns.
  auto quoted = temp_file("quoted.csv", "frame,stamp,label,x,y,theta\n0,0,\"left, then right\",1.5,0,0\n1,0.1,\"two\nlines\",1.6,0.01,0.02\n");
  auto q = load_teach_poses(quoted.string());
  ASSERT_EQ(q.poses.size(), 2u);
  EXPECT_EQ(q.poses[0], (Pose2D{1.5, 0, 0}));
  EXPECT_EQ(q.poses[1], (Pose2D{1.6, 0.01, 0.02}));

  auto missing = temp_file("nopose.csv", "frame,a,b\n0,1,2\n");
  EXPECT_NE(error_of([&] { load_teach_poses(missing.string()); }).find("no pose columns"), std::string::npos);
  EXPECT_NE(error_of([&] { load_teach_poses(missing.string()); }).find("'frame,a,b'"), std::string::npos);
  auto nan = temp_file("nan.csv", "x,y,theta\n1,2,3\n1,zz,3\n");
  EXPECT_EQ(error_of([&] { load_teach_poses(nan.string()); }), nan.string() + ":3: column 'y': 'zz' is not a number");
  auto empty = temp_file("empty.csv", "x,y,theta\n");
  EXPECT_NE(error_of([&] { load_teach_poses(empty.string()); }).find("no rows"), std::string::npos);
  EXPECT_NE(error_of([&] { load_teach_poses(plain.string(), "odom"); }).find("for columns=odom"), std::string::npos);
}

}  // namespace
