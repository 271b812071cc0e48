#include "sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "rng.hpp"

namespace dichflow::sim {

namespace {

std::string format_location(const std::string& file, int line, int column) {
  std::ostringstream os;
  os << file;
  if (line > 0) os << ':' << line << ':' << column;
  return os.str();
}

}  // namespace

WorldError::WorldError(const std::string& file, int line, int column, const std::string& message)
    : std::runtime_error(format_location(file, line, column) + ": " + message),
      file_(file),
      line_(line),
      column_(column) {}

double Light::shade(double nx, double ny, double nz) const {
  const double lambert = std::max(0.0, -(nx * direction[0] + ny * direction[1] + nz * direction[2]));
  return level * (ambient + diffuse * lambert);
}

double Pedestrian::path_length() const {
  double L = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) L += norm(path[i] - path[i - 1]);
  return L;
}

Vec2 Pedestrian::position_at(double t) const {
  if (path.empty()) return {};
  const double L = path_length();
  if (L <= 0.0) return path.front();
  double m = start + speed * t;
  if (loop) {
    m = std::fmod(m, L);
    if (m < 0) m += L;
  } else {
    m = std::fmod(m, 2.0 * L);
    if (m < 0) m += 2.0 * L;
    if (m > L) m = 2.0 * L - m;
  }
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double seg = norm(path[i] - path[i - 1]);
    if (m <= seg || i + 1 == path.size()) {
      const double a = seg > 0 ? std::clamp(m / seg, 0.0, 1.0) : 0.0;
      return path[i - 1] + a * (path[i] - path[i - 1]);
    }
    m -= seg;
  }
  return path.back();
}

int World::texture_index(const std::string& n) const {
  for (std::size_t i = 0; i < textures.size(); ++i)
    if (textures[i].name() == n) return static_cast<int>(i);
  return -1;
}

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string did_you_mean(const std::string& got, const std::vector<std::string>& options) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& o : options) {
    const std::size_t d = edit_distance(got, o);
    if (d < best_d) {
      best_d = d;
      best = o;
    }
  }
  if (!best.empty() && best_d <= std::max<std::size_t>(2, got.size() / 3)) return "; did you mean '" + best + "'?";
  return "";
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Validating accessors that report file:line:column.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Mark& m, const std::string& msg) const {
    if (m.is_null()) throw WorldError(file_, 0, 0, msg);
    throw WorldError(file_, m.line + 1, m.column + 1, msg);
  }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& msg) const { fail(n.Mark(), msg); }

  void require_map(const YAML::Node& n, const std::string& what) const {
    if (!n.IsMap()) fail(n, what + " must be a mapping (key: value pairs)");
  }
  void require_seq(const YAML::Node& n, const std::string& what) const {
    if (!n.IsSequence()) fail(n, what + " must be a list");
  }

  void check_keys(const YAML::Node& n, std::initializer_list<const char*> allowed, const std::string& what) const {
    require_map(n, what);
    const std::vector<std::string> opts(allowed.begin(), allowed.end());
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.as<std::string>();
      if (std::find(opts.begin(), opts.end(), k) == opts.end())
        fail(it->first, "unknown key '" + k + "' in " + what + did_you_mean(k, opts) + " (allowed: " + join(opts) +
                            ")");
    }
  }

  double number(const YAML::Node& v, const std::string& what) const {
    if (!v.IsScalar()) fail(v, what + " must be a number");
    try {
      return v.as<double>();
    } catch (const YAML::Exception&) {
      fail(v, what + " must be a number, got '" + v.Scalar() + "'");
    }
  }

  double number(const YAML::Node& parent, const char* key, const std::string& what, std::optional<double> def,
                double lo = -1e300, double hi = 1e300) const {
    const YAML::Node v = parent[key];
    if (!v) {
      if (!def) fail(parent, what + ": missing required key '" + key + "'");
      return *def;
    }
    const double x = number(v, what + "." + key);
    if (!(x >= lo && x <= hi)) {
      std::ostringstream os;
      os << what << "." << key << " = " << x << " is out of range; expected ";
      if (hi >= 1e300)
        os << ">= " << lo;
      else
        os << "a value in [" << lo << ", " << hi << "]";
      fail(v, os.str());
    }
    return x;
  }

  int integer(const YAML::Node& parent, const char* key, const std::string& what, int def, int lo, int hi) const {
    const YAML::Node v = parent[key];
    if (!v) return def;
    long long x = 0;
    try {
      x = v.as<long long>();
    } catch (const YAML::Exception&) {
      fail(v, what + "." + key + " must be an integer, got '" + (v.IsScalar() ? v.Scalar() : "non-scalar") + "'");
    }
    if (x < lo || x > hi)
      fail(v, what + "." + key + " = " + std::to_string(x) + " is out of range; expected an integer in [" +
                  std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<int>(x);
  }

  std::uint64_t seed(const YAML::Node& parent, const char* key, const std::string& what, std::uint64_t def) const {
    const YAML::Node v = parent[key];
    if (!v) return def;
    try {
      return v.as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      fail(v, what + "." + key + " must be a non-negative integer");
    }
  }

  bool boolean(const YAML::Node& parent, const char* key, const std::string& what, bool def) const {
    const YAML::Node v = parent[key];
    if (!v) return def;
    try {
      return v.as<bool>();
    } catch (const YAML::Exception&) {
      fail(v, what + "." + key + " must be true or false");
    }
  }

  std::string string(const YAML::Node& parent, const char* key, const std::string& what,
                     std::optional<std::string> def) const {
    const YAML::Node v = parent[key];
    if (!v) {
      if (!def) fail(parent, what + ": missing required key '" + key + "'");
      return *def;
    }
    if (!v.IsScalar()) fail(v, what + "." + key + " must be a string");
    return v.Scalar();
  }

  std::vector<double> numbers(const YAML::Node& v, const std::string& what, std::size_t n) const {
    if (!v.IsSequence() || v.size() != n)
      fail(v, what + " must be a list of " + std::to_string(n) + " numbers, e.g. [" +
                  (n == 2 ? "1.0, 2.0" : "1.0, 2.0, 3.0") + "]");
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i) out.push_back(number(v[i], what + "[" + std::to_string(i) + "]"));
    return out;
  }

  Vec2 vec2(const YAML::Node& v, const std::string& what) const {
    const auto xs = numbers(v, what, 2);
    return {xs[0], xs[1]};
  }

  std::optional<Vec2> opt_vec2(const YAML::Node& parent, const char* key, const std::string& what) const {
    const YAML::Node v = parent[key];
    if (!v) return std::nullopt;
    return vec2(v, what + "." + key);
  }

  std::array<int, 3> color(const YAML::Node& parent, const char* key, const std::string& what,
                           std::array<int, 3> def) const {
    const YAML::Node v = parent[key];
    if (!v) return def;
    const auto xs = numbers(v, what + "." + key, 3);
    std::array<int, 3> c{};
    for (std::size_t i = 0; i < 3; ++i) {
      if (xs[i] < 0 || xs[i] > 255) fail(v[i], what + "." + key + ": colour channels must be in [0, 255] (RGB)");
      c[i] = static_cast<int>(std::lround(xs[i]));
    }
    return c;
  }

  std::vector<Vec2> points(const YAML::Node& parent, const char* key, const std::string& what,
                           std::size_t min_count) const {
    const YAML::Node v = parent[key];
    if (!v) fail(parent, what + ": missing required key '" + key + "' (a list of [x, y] points)");
    if (!v.IsSequence() || v.size() < min_count)
      fail(v, what + "." + key + " must be a list of at least " + std::to_string(min_count) +
                  " [x, y] points, e.g. [[0, 0], [5, 0]]");
    std::vector<Vec2> out;
    for (std::size_t i = 0; i < v.size(); ++i) out.push_back(vec2(v[i], what + "." + key + "[" + std::to_string(i) + "]"));
    return out;
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

class Loader {
 public:
  Loader(const Reader& r, World& w) : R(r), W(w) {}

  void load(const YAML::Node& root) {
    if (!root || root.IsNull()) R.fail(YAML::Mark::null_mark(), "the world file is empty; expected a mapping");
    R.check_keys(root,
                 {"name", "seed", "light", "sky", "floor", "ceiling", "textures", "walls", "boxes", "cylinders", "trees",
                  "pedestrians", "start"},
                 "world");
    W.name = R.string(root, "name", "world", std::string("unnamed"));
    {
      auto& v = W.light.direction;  // the default direction is stored unnormalised
      const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      v = {v[0] / n, v[1] / n, v[2] / n};
    }
    world_seed_ = R.seed(root, "seed", "world", 1);
    if (const YAML::Node t = root["textures"]) textures(t);
    else R.fail(root, "world: missing required key 'textures' (a mapping name -> texture spec)");
    if (const YAML::Node l = root["light"]) light(l);
    if (const YAML::Node s = root["sky"]) {
      R.check_keys(s, {"zenith", "horizon"}, "sky");
      W.sky.zenith = R.color(s, "zenith", "sky", W.sky.zenith);
      W.sky.horizon = R.color(s, "horizon", "sky", W.sky.horizon);
    }
    if (const YAML::Node f = root["floor"]) {
      R.check_keys(f, {"texture", "tile", "offset"}, "floor");
      W.floor.map = mapping(f, "floor");
    } else {
      R.fail(root, "world: missing required key 'floor' (e.g. floor: {texture: floor_tiles})");
    }
    if (const YAML::Node c = root["ceiling"]) {
      R.check_keys(c, {"texture", "tile", "offset", "height"}, "ceiling");
      Plane p;
      p.map = mapping(c, "ceiling");
      p.height = R.number(c, "height", "ceiling", std::nullopt, 0.1, 1000.0);
      W.ceiling = p;
    }
    if (const YAML::Node s = root["start"]) {
      R.check_keys(s, {"x", "y", "theta_deg"}, "start");
      W.start = Pose2D{R.number(s, "x", "start", std::nullopt), R.number(s, "y", "start", std::nullopt),
                       deg2rad(R.number(s, "theta_deg", "start", 0.0))};
    }
    list(root, "walls", [&](const YAML::Node& n, const std::string& what) { wall(n, what); });
    list(root, "boxes", [&](const YAML::Node& n, const std::string& what) { box(n, what); });
    list(root, "cylinders", [&](const YAML::Node& n, const std::string& what) { cylinder(n, what); });
    list(root, "trees", [&](const YAML::Node& n, const std::string& what) { tree(n, what); });
    list(root, "pedestrians", [&](const YAML::Node& n, const std::string& what) { pedestrian(n, what); });
  }

 private:
  const Reader& R;
  World& W;
  std::uint64_t world_seed_ = 1;

  template <class F>
  void list(const YAML::Node& root, const char* key, F&& each) {
    const YAML::Node v = root[key];
    if (!v) return;
    R.require_seq(v, key);
    for (std::size_t i = 0; i < v.size(); ++i) each(v[i], std::string(key) + "[" + std::to_string(i) + "]");
  }

  std::vector<std::string> texture_names() const {
    std::vector<std::string> n;
    for (const auto& t : W.textures) n.push_back(t.name());
    return n;
  }

  int texture_ref(const YAML::Node& parent, const char* key, const std::string& what) {
    const YAML::Node v = parent[key];
    if (!v) R.fail(parent, what + ": missing required key '" + key + "' (name of an entry under 'textures')");
    if (!v.IsScalar()) R.fail(v, what + "." + key + " must be a texture name");
    const int idx = W.texture_index(v.Scalar());
    if (idx < 0)
      R.fail(v, what + "." + key + ": no texture named '" + v.Scalar() + "'" + did_you_mean(v.Scalar(), texture_names()) +
                    " (defined: " + join(texture_names()) + ")");
    return idx;
  }

  TextureMapping mapping(const YAML::Node& n, const std::string& what) {
    TextureMapping m;
    m.texture = texture_ref(n, "texture", what);
    const TextureSpec& spec = W.texture_specs[static_cast<std::size_t>(m.texture)];
    m.tile_w = spec.tile_w;
    m.tile_h = spec.tile_h;
    if (const YAML::Node t = n["tile"]) {
      const Vec2 v = R.vec2(t, what + ".tile");
      if (!(v.x > 0 && v.y > 0)) R.fail(t, what + ".tile must be two positive sizes in metres, e.g. [1.0, 1.0]");
      m.tile_w = v.x;
      m.tile_h = v.y;
    }
    if (const auto o = R.opt_vec2(n, "offset", what)) {
      m.u_offset = o->x;
      m.v_offset = o->y;
    }
    return m;
  }

  void textures(const YAML::Node& t) {
    R.require_map(t, "textures");
    std::uint64_t index = 0;
    for (auto it = t.begin(); it != t.end(); ++it, ++index) {
      const std::string name = it->first.as<std::string>();
      const std::string what = "textures." + name;
      const YAML::Node n = it->second;
      R.check_keys(n, {"type", "seed", "color", "color2", "size", "tile", "rows", "cols", "variation", "text"}, what);
      TextureSpec s;
      s.name = name;
      s.type = R.string(n, "type", what, std::nullopt);
      const auto& types = texture_types();
      if (std::find(types.begin(), types.end(), s.type) == types.end())
        R.fail(n["type"], what + ".type: unknown texture type '" + s.type + "'" + did_you_mean(s.type, types) +
                              " (known: " + join(types) + ")");
      s.seed = R.seed(n, "seed", what, mix_seed(world_seed_, index + 1));
      s.color = R.color(n, "color", what, s.color);
      s.color2 = R.color(n, "color2", what, s.color2);
      if (const YAML::Node sz = n["size"]) {
        const Vec2 v = R.vec2(sz, what + ".size");
        auto ok = [](double x) {
          const int i = static_cast<int>(x);
          return x == i && i >= 8 && i <= 2048 && (i & (i - 1)) == 0;
        };
        if (!ok(v.x) || !ok(v.y))
          R.fail(sz, what + ".size must be [width, height] in texels, each a power of two in [8, 2048], e.g. [256, 256]");
        s.width = static_cast<int>(v.x);
        s.height = static_cast<int>(v.y);
      }
      if (const YAML::Node tl = n["tile"]) {
        const Vec2 v = R.vec2(tl, what + ".tile");
        if (!(v.x > 0 && v.y > 0)) R.fail(tl, what + ".tile must be two positive sizes in metres, e.g. [1.0, 1.0]");
        s.tile_w = v.x;
        s.tile_h = v.y;
      }
      s.rows = R.integer(n, "rows", what, 0, 0, 256);
      s.cols = R.integer(n, "cols", what, 0, 0, 256);
      s.variation = R.number(n, "variation", what, s.variation, 0.0, 1.0);
      s.text = R.string(n, "text", what, std::string());
      try {
        W.textures.push_back(generate_texture(s));
      } catch (const std::invalid_argument& e) {
        R.fail(n, e.what());
      }
      W.texture_specs.push_back(s);
    }
    if (W.textures.empty()) R.fail(t, "textures: at least one texture is needed");
  }

  void light(const YAML::Node& l) {
    R.check_keys(l, {"level", "direction", "ambient", "diffuse"}, "light");
    W.light.level = R.number(l, "level", "light", 1.0, 0.0, 100.0);
    W.light.ambient = R.number(l, "ambient", "light", W.light.ambient, 0.0, 10.0);
    W.light.diffuse = R.number(l, "diffuse", "light", W.light.diffuse, 0.0, 10.0);
    if (const YAML::Node d = l["direction"]) {
      const auto v = R.numbers(d, "light.direction", 3);
      const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      if (n < 1e-9) R.fail(d, "light.direction must be a non-zero vector [x, y, z] (the way the light travels)");
      W.light.direction = {v[0] / n, v[1] / n, v[2] / n};
    }
  }

  void heights(const YAML::Node& n, const std::string& what, double def_height, double& z0, double& z1) {
    z0 = R.number(n, "base", what, 0.0, -100.0, 1000.0);
    const double h = R.number(n, "height", what, def_height, 1e-3, 1000.0);
    z1 = z0 + h;
  }

  void wall(const YAML::Node& n, const std::string& what) {
    R.check_keys(n, {"name", "points", "closed", "height", "base", "texture", "tile", "offset", "decals"}, what);
    std::vector<Vec2> pts = R.points(n, "points", what, 2);
    if (R.boolean(n, "closed", what, false)) pts.push_back(pts.front());
    double z0 = 0, z1 = 0;
    heights(n, what, 2.5, z0, z1);
    const TextureMapping map = mapping(n, what);
    const std::size_t first = W.walls.size();
    double s = 0.0;
    for (std::size_t i = 1; i < pts.size(); ++i) {
      const double len = norm(pts[i] - pts[i - 1]);
      if (len < 1e-6) R.fail(n["points"][i % n["points"].size()], what + ".points: consecutive points coincide");
      WallSegment w;
      w.a = pts[i - 1];
      w.b = pts[i];
      w.z0 = z0;
      w.z1 = z1;
      w.map = map;
      w.map.u_offset = map.u_offset + s;  // texture continues around corners
      W.walls.push_back(w);
      s += len;
    }
    const double total = s;
    if (const YAML::Node ds = n["decals"]) {
      R.require_seq(ds, what + ".decals");
      for (std::size_t k = 0; k < ds.size(); ++k) {
        const YAML::Node d = ds[k];
        const std::string dw = what + ".decals[" + std::to_string(k) + "]";
        R.check_keys(d, {"type", "texture", "at", "width", "bottom", "height"}, dw);
        const std::string kind = R.string(d, "type", dw, std::string("poster"));
        static const std::vector<std::string> kinds = {"door", "poster", "window", "sign"};
        if (std::find(kinds.begin(), kinds.end(), kind) == kinds.end())
          R.fail(d["type"], dw + ".type: unknown decal type '" + kind + "'" + did_you_mean(kind, kinds) +
                                " (known: " + join(kinds) + ")");
        const int tex = texture_ref(d, "texture", dw);
        const double at = R.number(d, "at", dw, std::nullopt, 0.0);
        const double width = R.number(d, "width", dw, std::nullopt, 1e-3);
        const double bottom = R.number(d, "bottom", dw, kind == "door" ? z0 : z0 + 1.0);
        const double height = R.number(d, "height", dw, std::nullopt, 1e-3);
        if (at + width > total + 1e-9) {
          std::ostringstream os;
          os << dw << ": at + width = " << at + width << " m runs past the end of the wall (length " << total
             << " m); expected at + width <= " << total;
          R.fail(d, os.str());
        }
        if (bottom < z0 - 1e-9 || bottom + height > z1 + 1e-9) {
          std::ostringstream os;
          os << dw << ": spans heights [" << bottom << ", " << bottom + height << "] m, outside the wall's [" << z0
             << ", " << z1 << "] m";
          R.fail(d, os.str());
        }
        // Split over the polyline's segments (a decal may wrap a corner).
        double s0 = 0.0;
        for (std::size_t i = first; i < W.walls.size(); ++i) {
          WallSegment& w = W.walls[i];
          const double len = norm(w.b - w.a);
          const double a = std::max(at, s0), b = std::min(at + width, s0 + len);
          if (b > a) {
            // Decal texture coordinates must stay those of the whole decal: keep its full extent relative
            // to this segment and let the renderer clip by s.
            Decal dc;
            dc.kind = kind;
            dc.texture = tex;
            dc.s0 = at - s0;
            dc.s1 = at + width - s0;
            dc.z0 = bottom;
            dc.z1 = bottom + height;
            w.decals.push_back(dc);
          }
          s0 += len;
        }
      }
    }
  }

  void box(const YAML::Node& n, const std::string& what) {
    R.check_keys(n, {"center", "size", "yaw_deg", "height", "base", "texture", "tile", "offset"}, what);
    const YAML::Node cn = n["center"];
    if (!cn) R.fail(n, what + ": missing required key 'center'");
    const Vec2 c = R.vec2(cn, what + ".center");
    const YAML::Node szn = n["size"];
    if (!szn) R.fail(n, what + ": missing required key 'size' ([length_x, length_y] in metres)");
    const Vec2 sz = R.vec2(szn, what + ".size");
    if (!(sz.x > 0 && sz.y > 0)) R.fail(szn, what + ".size must be two positive lengths in metres");
    const double yaw = deg2rad(R.number(n, "yaw_deg", what, 0.0));
    double z0 = 0, z1 = 0;
    heights(n, what, 1.0, z0, z1);
    const TextureMapping map = mapping(n, what);
    const double cs = std::cos(yaw), sn = std::sin(yaw);
    auto P = [&](double lx, double ly) { return Vec2{c.x + cs * lx - sn * ly, c.y + sn * lx + cs * ly}; };
    const Vec2 corners[5] = {P(-sz.x / 2, -sz.y / 2), P(sz.x / 2, -sz.y / 2), P(sz.x / 2, sz.y / 2),
                             P(-sz.x / 2, sz.y / 2), P(-sz.x / 2, -sz.y / 2)};
    double s = 0.0;
    for (int i = 0; i < 4; ++i) {
      WallSegment w;
      w.a = corners[i];
      w.b = corners[i + 1];
      w.z0 = z0;
      w.z1 = z1;
      w.map = map;
      w.map.u_offset = map.u_offset + s;
      s += norm(w.b - w.a);
      W.walls.push_back(w);
    }
  }

  void add_cylinder(Vec2 c, double r, double z0, double z1, TextureMapping map) {
    // Whole number of texture repeats around the circumference, so there is no seam.
    const double circ = 2.0 * std::numbers::pi * r;
    const double reps = std::max(1.0, std::round(circ / map.tile_w));
    map.tile_w = circ / reps;
    W.cylinders.push_back(Cylinder{c, r, z0, z1, map});
  }

  void cylinder(const YAML::Node& n, const std::string& what) {
    R.check_keys(n, {"center", "radius", "height", "base", "texture", "tile", "offset"}, what);
    const YAML::Node cn = n["center"];
    if (!cn) R.fail(n, what + ": missing required key 'center'");
    const Vec2 c = R.vec2(cn, what + ".center");
    const double r = R.number(n, "radius", what, std::nullopt, 1e-3, 1000.0);
    double z0 = 0, z1 = 0;
    heights(n, what, 3.0, z0, z1);
    add_cylinder(c, r, z0, z1, mapping(n, what));
  }

  void tree(const YAML::Node& n, const std::string& what) {
    R.check_keys(n,
                 {"at", "trunk_radius", "trunk_height", "crown_radius", "crown_base", "crown_height", "trunk_texture",
                  "crown_texture"},
                 what);
    const YAML::Node an = n["at"];
    if (!an) R.fail(n, what + ": missing required key 'at' ([x, y])");
    const Vec2 c = R.vec2(an, what + ".at");
    const double tr = R.number(n, "trunk_radius", what, 0.15, 1e-3, 100.0);
    const double th = R.number(n, "trunk_height", what, 2.5, 1e-3, 100.0);
    const double cr = R.number(n, "crown_radius", what, 1.2, 1e-3, 100.0);
    const double cb = R.number(n, "crown_base", what, 1.8, 0.0, 100.0);
    const double ch = R.number(n, "crown_height", what, 2.5, 1e-3, 100.0);
    if (cr <= tr) R.fail(n, what + ": crown_radius must be larger than trunk_radius");
    TextureMapping tm, cm;
    tm.texture = texture_ref(n, "trunk_texture", what);
    cm.texture = texture_ref(n, "crown_texture", what);
    for (TextureMapping* m : {&tm, &cm}) {
      const TextureSpec& s = W.texture_specs[static_cast<std::size_t>(m->texture)];
      m->tile_w = s.tile_w;
      m->tile_h = s.tile_h;
    }
    add_cylinder(c, tr, 0.0, th, tm);
    add_cylinder(c, cr, cb, cb + ch, cm);
  }

  void pedestrian(const YAML::Node& n, const std::string& what) {
    R.check_keys(n, {"path", "speed", "width", "height", "loop", "start", "texture"}, what);
    Pedestrian p;
    p.path = R.points(n, "path", what, 2);
    p.speed = R.number(n, "speed", what, 1.2, 0.0, 20.0);
    p.width = R.number(n, "width", what, 0.5, 0.05, 5.0);
    p.height = R.number(n, "height", what, 1.7, 0.1, 5.0);
    p.loop = R.boolean(n, "loop", what, false);
    p.start = R.number(n, "start", what, 0.0, 0.0);
    p.texture = texture_ref(n, "texture", what);
    if (p.path_length() < 1e-6) R.fail(n["path"], what + ".path has zero length; expected distinct points");
    W.pedestrians.push_back(std::move(p));
  }
};

World parse_impl(const std::string& text, const std::string& source) {
  const Reader reader(source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    reader.fail(e.mark, "YAML syntax error: " + e.msg);
  }
  World w;
  w.source = source;
  try {
    Loader(reader, w).load(root);
  } catch (const YAML::Exception& e) {  // e.g. a key that is not a string
    reader.fail(e.mark, e.msg);
  }
  return w;
}

}  // namespace

World parse_world(const std::string& yaml_text, const std::string& source_name) {
  return parse_impl(yaml_text, source_name);
}

World load_world(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw WorldError(path, 0, 0, "cannot open the world file; check the path");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_impl(ss.str(), path);
}

}  // namespace dichflow::sim
