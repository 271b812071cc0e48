#include "sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rng.hpp"

namespace dichflow::sim {

double focal_length_px(const CameraConfig& cfg) {
  return 0.5 * cfg.width / std::tan(0.5 * deg2rad(cfg.hfov_deg));
}

namespace {

// Fixed-point (8.8) shade factor so the pixel loop multiplies integers only.
int shade_fixed(double k) { return static_cast<int>(std::lround(std::clamp(k, 0.0, 64.0) * 256.0)); }

inline std::uint8_t scale_channel(int value, int k_fp) {
  const int s = (value * k_fp + 128) >> 8;
  return static_cast<std::uint8_t>(s > 255 ? 255 : s);
}

// floor() for texel coordinates without a libm call; valid for |x| < 2^30.
inline std::int64_t fast_floor(double x) {
  constexpr double offset = 1073741824.0;
  return static_cast<std::int64_t>(x + offset) - static_cast<std::int64_t>(offset);
}

int mip_for_footprint(double texels_per_pixel, double bias, int levels) {
  const double f = texels_per_pixel * std::exp2(bias);
  if (!(f >= 2.0)) return 0;
  const int l = std::ilogb(f);
  return std::min(l, levels - 1);
}

struct FrameSegment {
  Vec2 w;  // a - camera
  Vec2 e;  // b - a
  double length;
  Vec2 normal;  // unit normal on the camera's side
  int shade_fp;
  const WallSegment* wall;  // null for pedestrians
  int texture;
  double tile_w, tile_h, u_offset, v_offset;
  double z0, z1;
};

struct Hit {
  double t;         // depth along the camera's forward axis
  double s;         // metres along the surface from its u origin
  double cos_term;  // |d . n| for the mip footprint
  int shade_fp;
  int texture;
  double tile_w, tile_h, u_offset, v_offset;
  double z0, z1;
  const WallSegment* wall;
};

// Row-wise tables for the floor/ceiling: depth and the mip level chosen for that row.
struct PlaneRow {
  double depth = 0.0;
  const Texel* texels = nullptr;
  int wmask = 0, hmask = 0, hshift = 0;
  double su = 0.0, sv = 0.0;  // texels per metre at the chosen level
  bool bilinear = false;      // magnified (texel larger than a pixel): filter, or texels show as blocks
};

inline const Texel& texel_at(const PlaneRow& r, int u, int v) {
  return r.texels[(static_cast<std::size_t>(u & r.wmask) << r.hshift) | static_cast<std::size_t>(v & r.hmask)];
}

}  // namespace

struct Renderer::Impl {
  std::shared_ptr<const World> world;
  CameraConfig cfg;
  Light light;
  Light frame_light;  // `light` with a normalised direction, fixed for one render() call
  double f = 0, cx = 0, cy = 0;
  int W = 0, H = 0;
  std::vector<std::uint8_t> colbuf;  // column-major BGR: column c occupies H*3 bytes
  std::vector<std::uint8_t> covered;
  std::vector<FrameSegment> segs;
  std::vector<Hit> hits;
  std::vector<PlaneRow> floor_rows, ceil_rows;
  std::vector<std::array<std::uint8_t, 3>> sky_rows;
  std::vector<std::int16_t> noise_lut;
  Xoshiro256 noise_rng{1};

  Impl(std::shared_ptr<const World> w, const CameraConfig& c) : world(std::move(w)), cfg(c) {
    if (!world) throw std::invalid_argument("Renderer: world is null");
    if (cfg.width < 8 || cfg.height < 8 || cfg.width > 8192 || cfg.height > 8192)
      throw std::invalid_argument("Renderer: image size " + std::to_string(cfg.width) + "x" +
                                  std::to_string(cfg.height) + " out of range; expected 8..8192 per side");
    if (!(cfg.hfov_deg > 1.0 && cfg.hfov_deg < 170.0))
      throw std::invalid_argument("Renderer: hfov_deg " + std::to_string(cfg.hfov_deg) +
                                  " out of range; expected (1, 170)");
    if (!(cfg.height_m > 0.0)) throw std::invalid_argument("Renderer: camera height_m must be > 0");
    if (world->ceiling && !(world->ceiling->height > cfg.height_m))
      throw std::invalid_argument("Renderer: camera height " + std::to_string(cfg.height_m) +
                                  " m is not below the ceiling (" + std::to_string(world->ceiling->height) +
                                  " m)");
    if (!(cfg.exposure >= 0.0)) throw std::invalid_argument("Renderer: exposure must be >= 0");
    if (!(cfg.noise_sigma >= 0.0)) throw std::invalid_argument("Renderer: noise_sigma must be >= 0");
    light = world->light;
    W = cfg.width;
    H = cfg.height;
    f = focal_length_px(cfg);
    cx = 0.5 * W;
    cy = 0.5 * H;
    colbuf.assign(static_cast<std::size_t>(W) * H * 3, 0);
    covered.assign(static_cast<std::size_t>(H), 0);
    build_plane_rows();
    build_noise_lut();
    noise_rng = Xoshiro256(cfg.noise_seed);
  }

  void build_noise_lut() {
    noise_lut.clear();
    if (cfg.noise_sigma <= 0.0) return;
    // 65536 equally spaced quantiles of N(0, sigma): one 16-bit random number -> one Gaussian sample.
    noise_lut.resize(65536);
    for (int i = 0; i < 65536; ++i) {
      const double p = (i + 0.5) / 65536.0;
      const double z = inverse_normal_cdf(p) * cfg.noise_sigma;
      noise_lut[static_cast<std::size_t>(i)] =
          static_cast<std::int16_t>(std::clamp(std::lround(z), -255L, 255L));
    }
  }

  void fill_plane_row(PlaneRow& row, const Plane& plane, double depth, double vert_h) {
    row.depth = depth;
    const Texture& tex = world->textures[static_cast<std::size_t>(plane.map.texture)];
    // A pixel row on a horizontal plane spans depth^2 / (f * h) metres along the view, depth / f across it;
    // choosing the mip from the larger keeps the far floor from shimmering between frames.
    const double along = depth * depth / (f * vert_h);
    const double across = depth / f;
    const double tpm = std::max(tex.width() / plane.map.tile_w, tex.height() / plane.map.tile_h);
    const double footprint = std::max(along, across) * tpm;
    const int lvl = mip_for_footprint(footprint, cfg.mip_bias, tex.levels());
    row.bilinear = footprint * std::exp2(cfg.mip_bias) < 1.0;
    const TextureLevel& L = tex.level(lvl);
    row.texels = L.texels.data();
    row.wmask = L.width - 1;
    row.hmask = L.height - 1;
    row.hshift = std::ilogb(static_cast<double>(L.height));
    row.su = L.width / plane.map.tile_w;
    row.sv = L.height / plane.map.tile_h;
  }

  void build_plane_rows() {
    floor_rows.assign(static_cast<std::size_t>(H), PlaneRow{});
    ceil_rows.assign(static_cast<std::size_t>(H), PlaneRow{});
    const double hc = world->ceiling ? world->ceiling->height - cfg.height_m : 0.0;
    for (int i = 0; i < H; ++i) {
      const double dy = (i + 0.5) - cy;  // > 0 below the horizon
      if (dy > 0.0) {
        fill_plane_row(floor_rows[static_cast<std::size_t>(i)], world->floor, f * cfg.height_m / dy,
                       cfg.height_m);
      } else if (world->ceiling) {
        fill_plane_row(ceil_rows[static_cast<std::size_t>(i)], *world->ceiling, f * hc / (-dy), hc);
      }
    }
  }

  void build_sky_rows() {
    sky_rows.assign(static_cast<std::size_t>(H), {0, 0, 0});
    const double k = light.level * cfg.exposure;
    for (int i = 0; i < H; ++i) {
      const double elev = std::max(0.0, (cy - (i + 0.5)) / f);  // tan(elevation)
      const double a = std::clamp(std::atan(elev) / (0.5 * std::numbers::pi) * 2.5, 0.0, 1.0);
      for (int c = 0; c < 3; ++c) {
        const double rgb = world->sky.horizon[static_cast<std::size_t>(c)] * (1.0 - a) +
                           world->sky.zenith[static_cast<std::size_t>(c)] * a;
        // stored BGR
        sky_rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(2 - c)] =
            static_cast<std::uint8_t>(std::clamp(std::lround(rgb * k), 0L, 255L));
      }
    }
  }

  void add_segment(Vec2 a, Vec2 b, Vec2 cam, const WallSegment* wall, int texture, const TextureMapping& m,
                   double z0, double z1) {
    FrameSegment s{};
    s.w = a - cam;
    s.e = b - a;
    s.length = norm(s.e);
    if (s.length < 1e-9) return;
    Vec2 n{-s.e.y / s.length, s.e.x / s.length};  // left normal of a->b
    if (dot(n, cam - a) < 0.0) n = -1.0 * n;
    s.normal = n;
    s.shade_fp = shade_fixed(frame_light.shade(n.x, n.y, 0.0) * cfg.exposure);
    s.wall = wall;
    s.texture = texture;
    s.tile_w = m.tile_w;
    s.tile_h = m.tile_h;
    s.u_offset = m.u_offset;
    s.v_offset = m.v_offset;
    s.z0 = z0;
    s.z1 = z1;
    segs.push_back(s);
  }

  // Draws texture column `u` of `lvl` over rows where z0 <= z(row) < z1 at depth t; v = 0 at z = zref
  // and grows downward by tpm_v texels per metre. Returns how many pixels it newly covered.
  int draw_span(std::uint8_t* col, double t, double z0, double z1, const TextureLevel& lvl, int u, double zref,
                double tpm_v, int k_fp, bool alpha) {
    const double h = cfg.height_m;
    const double ft = f / t;
    int i0 = static_cast<int>(std::floor(cy - 0.5 - (z1 - h) * ft)) + 1;
    int i1 = static_cast<int>(std::floor(cy - 0.5 - (z0 - h) * ft));
    i0 = std::max(i0, 0);
    i1 = std::min(i1, H - 1);
    if (i0 > i1) return 0;
    const double z_first = h + (cy - (i0 + 0.5)) / ft;
    std::int64_t v_fp = fast_floor((zref - z_first) * tpm_v * 65536.0);
    const std::int64_t dv_fp = static_cast<std::int64_t>(tpm_v / ft * 65536.0);
    const Texel* tcol = lvl.texels.data() + static_cast<std::size_t>(u) * lvl.height;
    const int hmask = lvl.height - 1;
    std::uint8_t* cov = covered.data();
    int newly = 0;
    for (int i = i0; i <= i1; ++i, v_fp += dv_fp) {
      if (cov[i]) continue;
      const Texel& tx = tcol[(v_fp >> 16) & hmask];
      if (alpha && tx.a < 128) continue;
      std::uint8_t* p = col + 3 * i;
      p[0] = scale_channel(tx.b, k_fp);
      p[1] = scale_channel(tx.g, k_fp);
      p[2] = scale_channel(tx.r, k_fp);
      cov[i] = 1;
      ++newly;
    }
    return newly;
  }

  int draw_surface(std::uint8_t* col, const Hit& hit) {
    int newly = 0;
    const double pix_v = hit.t / f;                                    // metres per pixel vertically
    const double pix_u = hit.t / (f * std::max(hit.cos_term, 1e-3));  // metres per column along surface
    if (hit.wall && !hit.wall->decals.empty()) {
      for (const Decal& d : hit.wall->decals) {
        if (hit.s < d.s0 || hit.s >= d.s1) continue;
        const Texture& tex = world->textures[static_cast<std::size_t>(d.texture)];
        const double dw = d.s1 - d.s0, dh = d.z1 - d.z0;
        const int lvl_i = mip_for_footprint(std::max(pix_u * tex.width() / dw, pix_v * tex.height() / dh),
                                            cfg.mip_bias, tex.levels());
        const TextureLevel& L = tex.level(lvl_i);
        const int u = std::clamp(static_cast<int>((hit.s - d.s0) / dw * L.width), 0, L.width - 1);
        newly += draw_span(col, hit.t, d.z0, d.z1, L, u, d.z1, L.height / dh, hit.shade_fp, tex.has_alpha());
      }
    }
    const Texture& tex = world->textures[static_cast<std::size_t>(hit.texture)];
    const int lvl_i = mip_for_footprint(
        std::max(pix_u * tex.width() / hit.tile_w, pix_v * tex.height() / hit.tile_h), cfg.mip_bias,
        tex.levels());
    const TextureLevel& L = tex.level(lvl_i);
    const int u = static_cast<int>(fast_floor((hit.s + hit.u_offset) / hit.tile_w * L.width)) & (L.width - 1);
    newly += draw_span(col, hit.t, hit.z0, hit.z1, L, u, hit.z0 + hit.v_offset, L.height / hit.tile_h,
                       hit.shade_fp, tex.has_alpha());
    return newly;
  }

  void render(const Pose2D& robot, double time_s, cv::Mat& out) {
    const World& wd = *world;
    frame_light = light;
    {
      auto& d = frame_light.direction;
      const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (n > 1e-12) d = {d[0] / n, d[1] / n, d[2] / n};
    }
    const Pose2D camp = camera_pose(robot);
    const Vec2 cam{camp.x, camp.y};
    const Vec2 fwd{std::cos(camp.theta), std::sin(camp.theta)};
    const Vec2 right{fwd.y, -fwd.x};

    // Per-frame segment list: static walls plus camera-facing pedestrian billboards.
    segs.clear();
    for (const WallSegment& w : wd.walls) add_segment(w.a, w.b, cam, &w, w.map.texture, w.map, w.z0, w.z1);
    for (const Pedestrian& p : wd.pedestrians) {
      const Vec2 c = p.position_at(time_s);
      const Vec2 q = c - cam;
      const double qn = norm(q);
      if (qn < 1e-6) continue;
      const Vec2 left{-q.y / qn, q.x / qn};
      TextureMapping m;
      m.texture = p.texture;
      m.tile_w = p.width;
      m.tile_h = p.height;
      m.v_offset = p.height;  // texture top at the head
      add_segment(c + 0.5 * p.width * left, c - 0.5 * p.width * left, cam, nullptr, p.texture, m, 0.0,
                  p.height);
    }
    // Floor and ceiling shading is the same for every pixel.
    const int floor_k = shade_fixed(frame_light.shade(0, 0, 1) * cfg.exposure);
    const int ceil_k = shade_fixed(frame_light.shade(0, 0, -1) * cfg.exposure);
    build_sky_rows();

    const int horizon_row = static_cast<int>(std::ceil(cy - 0.5));  // first row with dy > 0
    for (int c = 0; c < W; ++c) {
      const double xc = ((c + 0.5) - cx) / f;
      const Vec2 d = fwd + xc * right;
      hits.clear();
      for (const FrameSegment& s : segs) {
        const double denom = cross(d, s.e);
        if (std::abs(denom) < 1e-12) continue;
        const double t = cross(s.w, s.e) / denom;
        if (t <= cfg.near_clip) continue;
        const double u = cross(s.w, d) / denom;
        if (u < 0.0 || u > 1.0) continue;
        hits.push_back(Hit{t, u * s.length, std::abs(dot(d, s.normal)), s.shade_fp, s.texture, s.tile_w,
                           s.tile_h, s.u_offset, s.v_offset, s.z0, s.z1, s.wall});
      }
      for (const Cylinder& cy_ : wd.cylinders) {
        const Vec2 oc = cam - cy_.center;
        const double a = dot(d, d);
        const double b = dot(oc, d);
        const double cc = dot(oc, oc) - cy_.radius * cy_.radius;
        const double disc = b * b - a * cc;
        if (disc < 0.0) continue;
        const double sq = std::sqrt(disc);
        double t = (-b - sq) / a;
        if (t <= cfg.near_clip) t = (-b + sq) / a;  // camera inside: see the inner wall
        if (t <= cfg.near_clip) continue;
        const Vec2 p = cam + t * d;
        Vec2 n = (1.0 / cy_.radius) * (p - cy_.center);
        if (cc < 0.0) n = -1.0 * n;
        const double s = (std::atan2(n.y, n.x) + std::numbers::pi) * cy_.radius;
        hits.push_back(Hit{t, s, std::abs(dot(d, n)), shade_fixed(frame_light.shade(n.x, n.y, 0.0) * cfg.exposure),
                           cy_.map.texture, cy_.map.tile_w, cy_.map.tile_h, cy_.map.u_offset, cy_.map.v_offset,
                           cy_.z0, cy_.z1, nullptr});
      }
      // Few hits per column: insertion sort beats std::sort here.
      for (std::size_t i = 1; i < hits.size(); ++i) {
        Hit h = hits[i];
        std::size_t j = i;
        for (; j > 0 && hits[j - 1].t > h.t; --j) hits[j] = hits[j - 1];
        hits[j] = h;
      }

      std::uint8_t* col = colbuf.data() + static_cast<std::size_t>(c) * H * 3;
      std::fill(covered.begin(), covered.end(), 0);
      int ncov = 0;
      for (const Hit& h : hits) {
        ncov += draw_surface(col, h);
        if (ncov >= H) break;
      }
      if (ncov >= H) continue;

      // Remaining pixels: ceiling or sky above the horizon, floor below.
      std::uint8_t* cov = covered.data();
      for (int i = 0; i < H; ++i) {
        if (cov[i]) continue;
        std::uint8_t* p = col + 3 * i;
        const PlaneRow* row = nullptr;
        int k = 0;
        if (i >= horizon_row) {
          row = &floor_rows[static_cast<std::size_t>(i)];
          k = floor_k;
        } else if (wd.ceiling) {
          row = &ceil_rows[static_cast<std::size_t>(i)];
          k = ceil_k;
        }
        if (!row) {
          const auto& s = sky_rows[static_cast<std::size_t>(i)];
          p[0] = s[0];
          p[1] = s[1];
          p[2] = s[2];
          continue;
        }
        const double px = cam.x + row->depth * d.x;
        const double py = cam.y + row->depth * d.y;
        if (row->bilinear) {
          // 8-bit fractions; texel centres at integer + 0.5.
          const std::int64_t uf = fast_floor((px * row->su - 0.5) * 256.0);
          const std::int64_t vf = fast_floor((-py * row->sv - 0.5) * 256.0);
          const int u0 = static_cast<int>(uf >> 8), v0 = static_cast<int>(vf >> 8);
          const int fu = static_cast<int>(uf & 255), fv = static_cast<int>(vf & 255);
          const Texel& t00 = texel_at(*row, u0, v0);
          const Texel& t10 = texel_at(*row, u0 + 1, v0);
          const Texel& t01 = texel_at(*row, u0, v0 + 1);
          const Texel& t11 = texel_at(*row, u0 + 1, v0 + 1);
          const int w00 = (256 - fu) * (256 - fv), w10 = fu * (256 - fv), w01 = (256 - fu) * fv, w11 = fu * fv;
          auto blend = [&](std::uint8_t Texel::*ch) {
            return (t00.*ch * w00 + t10.*ch * w10 + t01.*ch * w01 + t11.*ch * w11 + 32768) >> 16;
          };
          p[0] = scale_channel(blend(&Texel::b), k);
          p[1] = scale_channel(blend(&Texel::g), k);
          p[2] = scale_channel(blend(&Texel::r), k);
        } else {
          const Texel& tx = texel_at(*row, static_cast<int>(fast_floor(px * row->su)),
                                     static_cast<int>(fast_floor(-py * row->sv)));
          p[0] = scale_channel(tx.b, k);
          p[1] = scale_channel(tx.g, k);
          p[2] = scale_channel(tx.r, k);
        }
      }
    }

    // Column-major -> row-major in one pass (cv::transpose is cache-blocked).
    const cv::Mat colmat(W, H, CV_8UC3, colbuf.data());
    out.create(H, W, CV_8UC3);
    cv::transpose(colmat, out);
    if (!noise_lut.empty()) add_noise(out);
  }

  void add_noise(cv::Mat& img) {
    const std::int16_t* lut = noise_lut.data();
    for (int r = 0; r < img.rows; ++r) {
      std::uint8_t* p = img.ptr<std::uint8_t>(r);
      const int n = img.cols * 3;
      int i = 0;
      while (i < n) {
        std::uint64_t bits = noise_rng.next();
        for (int k = 0; k < 4 && i < n; ++k, ++i, bits >>= 16) {
          const int v = p[i] + lut[bits & 0xFFFF];
          p[i] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
        }
      }
    }
  }

  Pose2D camera_pose(const Pose2D& r) const {
    return {r.x + cfg.forward_offset * std::cos(r.theta), r.y + cfg.forward_offset * std::sin(r.theta),
            r.theta};
  }
};

Renderer::Renderer(std::shared_ptr<const World> world, const CameraConfig& cfg)
    : impl_(std::make_unique<Impl>(std::move(world), cfg)) {}
Renderer::Renderer(World world, const CameraConfig& cfg)
    : Renderer(std::make_shared<const World>(std::move(world)), cfg) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

cv::Mat Renderer::render(const Pose2D& robot_pose, double time_s) {
  cv::Mat out;
  impl_->render(robot_pose, time_s, out);
  return out;
}
void Renderer::render(const Pose2D& robot_pose, double time_s, cv::Mat& out) {
  impl_->render(robot_pose, time_s, out);
}
Pose2D Renderer::camera_pose(const Pose2D& robot_pose) const { return impl_->camera_pose(robot_pose); }
const CameraConfig& Renderer::config() const { return impl_->cfg; }
const World& Renderer::world() const { return *impl_->world; }
Light& Renderer::light() { return impl_->light; }
void Renderer::set_exposure(double gain) {
  if (!(gain >= 0.0)) throw std::invalid_argument("Renderer: exposure must be >= 0");
  impl_->cfg.exposure = gain;
}
void Renderer::reseed_noise(std::uint64_t seed) { impl_->noise_rng = Xoshiro256(seed); }

}  // namespace dichflow::sim
