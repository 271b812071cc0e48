#pragma once
// Procedural textures with precomputed mip levels. Texels are stored column-major because the renderer
// walks wall textures down one texture column per screen column.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace cv {
class Mat;
}

namespace dichflow::sim {

struct Texel {
  std::uint8_t b = 0, g = 0, r = 0, a = 255;
};

/// One mip level; width and height are powers of two so wrapping is a bit mask.
struct TextureLevel {
  int width = 0;
  int height = 0;
  std::vector<Texel> texels;  // column-major: texels[u * height + v], v = 0 is the top row

  const Texel& at(int u, int v) const { return texels[static_cast<std::size_t>(u) * height + v]; }
};

class Texture {
 public:
  Texture() = default;
  /// Builds a texture (and its mips, each halving both sides down to 1x1) from a BGR or BGRA 8-bit image
  /// whose sides are powers of two. Throws std::invalid_argument otherwise.
  static Texture from_image(const cv::Mat& bgr_or_bgra, std::string name = {});

  const std::string& name() const { return name_; }
  int levels() const { return static_cast<int>(levels_.size()); }
  const TextureLevel& level(int i) const { return levels_[static_cast<std::size_t>(i)]; }
  int width() const { return levels_.empty() ? 0 : levels_[0].width; }
  int height() const { return levels_.empty() ? 0 : levels_[0].height; }
  /// Whether any texel is (partly) transparent; opaque textures take the faster path.
  bool has_alpha() const { return has_alpha_; }
  /// Level `i` as a BGRA cv::Mat (for inspection and figures).
  cv::Mat to_mat(int level = 0) const;

 private:
  std::string name_;
  std::vector<TextureLevel> levels_;
  bool has_alpha_ = false;
};

/// What to generate. Colours are RGB 0..255 (as written in YAML); the generator is deterministic in `seed`.
struct TextureSpec {
  std::string name;
  std::string type = "plaster";  // see texture_types()
  std::uint64_t seed = 1;
  std::array<int, 3> color{180, 180, 180};
  std::array<int, 3> color2{90, 90, 90};
  int width = 256;
  int height = 256;
  double tile_w = 1.0;  // metres of surface covered by one texture repeat (horizontal)
  double tile_h = 1.0;  // ... vertical (or along y for floors)
  int rows = 0;         // type-specific count (brick rows, tile rows, facade storeys, ...); 0 = type default
  int cols = 0;         // type-specific count (bricks per row, tiles per row, window columns, ...)
  double variation = 0.15;  // 0..1 per-element colour jitter / blob contrast
  std::string text;         // poster/sign lettering; empty = random letters
};

/// Known `type` values, in documentation order.
const std::vector<std::string>& texture_types();

/// Generates the texture; throws std::invalid_argument for an unknown type or a size that is not a power of
/// two in [8, 2048].
Texture generate_texture(const TextureSpec& spec);

}  // namespace dichflow::sim
