#pragma once
// A 2.5D world: vertical surfaces extruded from 2D segments and circles, a floor plane, an optional
// ceiling plane (otherwise a sky), light, and pedestrians walking polylines. Loaded from YAML; see
// plugins/sim/README.md for the format.

#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/geometry.hpp"
#include "sim/texture.hpp"

namespace dichflow::sim {

/// Bad world description. what() = "file:line:column: what is wrong; what would be right".
class WorldError : public std::runtime_error {
 public:
  WorldError(const std::string& file, int line, int column, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }      // 1-based, 0 if unknown
  int column() const { return column_; }  // 1-based, 0 if unknown

 private:
  std::string file_;
  int line_;
  int column_;
};

/// How a texture is laid onto a surface: texture u spans tile_w metres horizontally, v spans tile_h
/// metres vertically; u_offset/v_offset shift the pattern (metres).
struct TextureMapping {
  int texture = -1;  // index into World::textures
  double tile_w = 1.0;
  double tile_h = 1.0;
  double u_offset = 0.0;
  double v_offset = 0.0;
};

/// A rectangle drawn onto a wall (door, poster, window, sign): covers arc length [s0, s1] of its
/// segment (metres from the segment start) and heights [z0, z1]; its texture is stretched over it once.
struct Decal {
  std::string kind;
  int texture = -1;
  double s0 = 0.0, s1 = 0.0;
  double z0 = 0.0, z1 = 0.0;
};

/// Vertical quad between ground points a and b, from height z0 to z1; visible from both sides.
struct WallSegment {
  Vec2 a, b;
  double z0 = 0.0, z1 = 2.5;
  TextureMapping map;  // u measured from a towards b (plus map.u_offset)
  std::vector<Decal> decals;
};

/// Vertical cylinder (pillars, tree trunks, tree crowns); u runs around the circumference.
struct Cylinder {
  Vec2 center;
  double radius = 0.2;
  double z0 = 0.0, z1 = 3.0;
  TextureMapping map;
};

/// Billboard occluder that always faces the camera and walks along `path` at `speed`.
struct Pedestrian {
  std::vector<Vec2> path;  // >= 2 points
  double speed = 1.2;      // m/s
  double width = 0.5, height = 1.7;
  bool loop = false;       // false: walk back and forth; true: jump back to the start (or close if ends meet)
  double start = 0.0;      // metres along the path at t = 0
  int texture = -1;

  /// Where the pedestrian is at simulated time t (seconds).
  Vec2 position_at(double t) const;
  double path_length() const;
};

struct Plane {
  TextureMapping map;
  double height = 0.0;  // floor: 0; ceiling: its height
};

struct Light {
  double level = 1.0;  // scalar gain applied to every surface
  std::array<double, 3> direction{0.3, 0.2, -1.0};  // direction the light travels (normalised on load)
  double ambient = 0.55;
  double diffuse = 0.45;
  /// Shade factor for a surface with unit normal n: level * (ambient + diffuse * max(0, -n . direction)).
  double shade(double nx, double ny, double nz) const;
};

struct Sky {
  std::array<int, 3> zenith{110, 150, 210};   // RGB
  std::array<int, 3> horizon{200, 215, 230};  // RGB
};

struct World {
  std::string name;
  std::string source;  // file the world came from (for messages)
  std::vector<Texture> textures;
  std::vector<TextureSpec> texture_specs;  // same order as textures
  std::vector<WallSegment> walls;          // includes box faces
  std::vector<Cylinder> cylinders;         // includes tree trunks and crowns
  std::vector<Pedestrian> pedestrians;
  Plane floor;
  std::optional<Plane> ceiling;  // absent: sky above the horizon
  Sky sky;
  Light light;
  std::optional<Pose2D> start;  // suggested start pose, if the file gives one

  /// Index of the texture called `name`, or -1.
  int texture_index(const std::string& name) const;
};

/// Loads a world file. Throws WorldError (file:line:column) for any problem, including unknown keys.
World load_world(const std::string& path);
/// Parses YAML text; `source_name` is used in error messages in place of a file name.
World parse_world(const std::string& yaml_text, const std::string& source_name = "<string>");

}  // namespace dichflow::sim
