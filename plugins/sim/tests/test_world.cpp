#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include <opencv2/core.hpp>

#include "sim/world.hpp"

using namespace dichflow::sim;

namespace {

std::string worlds_dir() { return DICHFLOW_SIM_WORLDS_DIR; }

// Minimal valid world; tests splice errors into it.
const char* kMinimal = R"(name: tiny
textures:
  plaster: {type: plaster}
  floor: {type: tiles}
floor: {texture: floor}
walls:
  - points: [[0, 1], [5, 1]]
    height: 2.5
    texture: plaster
)";

std::string error_of(const std::string& yaml) {
  try {
    parse_world(yaml, "test.yaml");
  } catch (const WorldError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(World, LoadsCorridor) {
  const World w = load_world(worlds_dir() + "/corridor.yaml");
  EXPECT_EQ(w.name, "corridor");
  ASSERT_TRUE(w.ceiling.has_value());
  EXPECT_DOUBLE_EQ(w.ceiling->height, 2.7);
  double ymin = 1e9, ymax = -1e9, xmin = 1e9, xmax = -1e9;
  std::size_t doors = 0, posters = 0, windows = 0;
  for (const auto& s : w.walls) {
    for (const Vec2 p : {s.a, s.b}) {
      ymin = std::min(ymin, p.y);
      ymax = std::max(ymax, p.y);
      xmin = std::min(xmin, p.x);
      xmax = std::max(xmax, p.x);
    }
    for (const auto& d : s.decals) {
      doors += d.kind == "door";
      posters += d.kind == "poster";
      windows += d.kind == "window";
    }
  }
  EXPECT_NEAR(ymax - ymin, 2.5, 1e-9);  // 2.5 m wide
  EXPECT_NEAR(xmax - xmin, 30.0, 1e-9);  // 30 m long
  EXPECT_GE(doors, 8u);
  EXPECT_GE(posters, 8u);
  EXPECT_GE(windows, 4u);
  EXPECT_GE(w.pedestrians.size(), 1u);
  ASSERT_TRUE(w.start.has_value());
}

TEST(World, LoadsOpenArea) {
  const World w = load_world(worlds_dir() + "/open_area.yaml");
  EXPECT_FALSE(w.ceiling.has_value());
  EXPECT_GE(w.cylinders.size(), 10u);  // pillars + trunk and crown per tree
  EXPECT_GE(w.walls.size(), 20u);      // facades + box faces
  EXPECT_GE(w.pedestrians.size(), 2u);
}

TEST(World, MinimalParsesWithDefaults) {
  const World w = parse_world(kMinimal, "mini");
  ASSERT_EQ(w.walls.size(), 1u);
  EXPECT_DOUBLE_EQ(w.walls[0].z1, 2.5);
  EXPECT_DOUBLE_EQ(w.light.level, 1.0);
  const auto& d = w.light.direction;
  EXPECT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 1e-12);  // normalised
}

TEST(World, UnknownKeyNamesLineColumnAndSuggestion) {
  std::string y = kMinimal;
  y.replace(y.find("    height: 2.5"), 15, "    heigth: 2.5");
  const std::string e = error_of(y);
  EXPECT_NE(e.find("test.yaml:8:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'heigth'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'height'"), std::string::npos) << e;
}

TEST(World, UnknownTopLevelKey) {
  const std::string e = error_of(std::string(kMinimal) + "pedestrains: []\n");
  EXPECT_NE(e.find("test.yaml:10:1:"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'pedestrians'"), std::string::npos) << e;
}

TEST(World, UnknownTextureReference) {
  std::string y = kMinimal;
  y.replace(y.find("texture: plaster"), 16, "texture: plaser");
  const std::string e = error_of(y);
  EXPECT_NE(e.find("test.yaml:9:14:"), std::string::npos) << e;
  EXPECT_NE(e.find("no texture named 'plaser'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'plaster'"), std::string::npos) << e;
}

TEST(World, BadNumberAndRange) {
  std::string y = kMinimal;
  y.replace(y.find("height: 2.5"), 11, "height: abc");
  std::string e = error_of(y);
  EXPECT_NE(e.find("test.yaml:8:13:"), std::string::npos) << e;
  EXPECT_NE(e.find("must be a number, got 'abc'"), std::string::npos) << e;
  y = kMinimal;
  y.replace(y.find("height: 2.5"), 11, "height: -1");
  e = error_of(y);
  EXPECT_NE(e.find("out of range"), std::string::npos) << e;
}

TEST(World, BadTextureTypeAndSize) {
  std::string y = kMinimal;
  y.replace(y.find("{type: plaster}"), 15, "{type: plastr}");
  std::string e = error_of(y);
  EXPECT_NE(e.find("test.yaml:3:19:"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'plaster'"), std::string::npos) << e;
  y = kMinimal;
  y.replace(y.find("{type: plaster}"), 15, "{type: plaster, size: [300, 256]}");
  e = error_of(y);
  EXPECT_NE(e.find("power of two"), std::string::npos) << e;
}

TEST(World, DecalPastWallEndRejected) {
  const std::string y = std::string(kMinimal) +
                        "    decals:\n      - {type: door, texture: plaster, at: 4.5, width: 0.9, height: 2.0}\n";
  const std::string e = error_of(y);
  EXPECT_NE(e.find("test.yaml:11:9:"), std::string::npos) << e;
  EXPECT_NE(e.find("runs past the end of the wall"), std::string::npos) << e;
}

TEST(World, YamlSyntaxErrorHasLocation) {
  const std::string e = error_of("name: x\ntextures: {a: [1, 2\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
}

TEST(World, MissingFileAndMissingKeys) {
  EXPECT_THROW(load_world("/nonexistent/world.yaml"), WorldError);
  const std::string e = error_of("name: x\ntextures: {a: {type: solid}}\n");
  EXPECT_NE(e.find("missing required key 'floor'"), std::string::npos) << e;
}

TEST(World, ErrorCarriesLineAndColumn) {
  std::string y = kMinimal;
  y.replace(y.find("    height: 2.5"), 15, "    heigth: 2.5");
  try {
    parse_world(y, "t.yaml");
    FAIL() << "expected WorldError";
  } catch (const WorldError& e) {
    EXPECT_EQ(e.file(), "t.yaml");
    EXPECT_EQ(e.line(), 8);
    EXPECT_EQ(e.column(), 5);
  }
}

TEST(World, PedestrianWalksBackAndForth) {
  Pedestrian p;
  p.path = {{0, 0}, {4, 0}};
  p.speed = 1.0;
  EXPECT_NEAR(p.position_at(1.0).x, 1.0, 1e-12);
  EXPECT_NEAR(p.position_at(5.0).x, 3.0, 1e-12);  // turned around at 4 m
  p.loop = true;
  EXPECT_NEAR(p.position_at(5.0).x, 1.0, 1e-12);
}

TEST(Texture, DeterministicInSeedAndStructured) {
  TextureSpec s;
  s.type = "brick";
  s.seed = 5;
  const Texture a = generate_texture(s), b = generate_texture(s);
  s.seed = 6;
  const Texture c = generate_texture(s);
  EXPECT_EQ(cv::norm(a.to_mat(), b.to_mat(), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.to_mat(), c.to_mat(), cv::NORM_L1), 0.0);
  EXPECT_EQ(a.levels(), 9);  // 256 -> 1
  EXPECT_EQ(a.level(8).width, 1);
  for (const auto& type : texture_types()) {
    TextureSpec t;
    t.type = type;
    t.name = type;
    const Texture tex = generate_texture(t);
    cv::Scalar mean, sd;
    cv::meanStdDev(tex.to_mat(), mean, sd);
    EXPECT_GT(sd[0] + sd[1] + sd[2], 3.0) << type << " is (nearly) flat";
  }
}
