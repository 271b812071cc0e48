#include "sim/texture.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "rng.hpp"

namespace dichflow::sim {

namespace {

bool is_pow2(int v) { return v > 0 && (v & (v - 1)) == 0; }

}  // namespace

Texture Texture::from_image(const cv::Mat& img, std::string name) {
  if (img.empty() || img.depth() != CV_8U || (img.channels() != 3 && img.channels() != 4))
    throw std::invalid_argument("Texture '" + name + "': expected a BGR or BGRA 8-bit image");
  if (!is_pow2(img.cols) || !is_pow2(img.rows))
    throw std::invalid_argument("Texture '" + name + "': size " + std::to_string(img.cols) + "x" +
                                std::to_string(img.rows) + " is not a power of two per side");
  Texture t;
  t.name_ = std::move(name);
  cv::Mat cur;
  if (img.channels() == 3)
    cv::cvtColor(img, cur, cv::COLOR_BGR2BGRA);
  else
    cur = img.clone();
  for (int r = 0; r < cur.rows && !t.has_alpha_; ++r)
    for (int c = 0; c < cur.cols; ++c)
      if (cur.at<cv::Vec4b>(r, c)[3] != 255) {
        t.has_alpha_ = true;
        break;
      }
  for (;;) {
    TextureLevel L;
    L.width = cur.cols;
    L.height = cur.rows;
    L.texels.resize(static_cast<std::size_t>(L.width) * L.height);
    for (int r = 0; r < cur.rows; ++r) {
      const cv::Vec4b* row = cur.ptr<cv::Vec4b>(r);
      for (int c = 0; c < cur.cols; ++c)
        L.texels[static_cast<std::size_t>(c) * L.height + r] = Texel{row[c][0], row[c][1], row[c][2], row[c][3]};
    }
    t.levels_.push_back(std::move(L));
    if (cur.cols == 1 && cur.rows == 1) break;
    // Box-filter halving; tiles wrap, so the area average of a power-of-two image stays seamless.
    cv::Mat next;
    cv::resize(cur, next, cv::Size(std::max(1, cur.cols / 2), std::max(1, cur.rows / 2)), 0, 0,
               cv::INTER_AREA);
    cur = next;
  }
  return t;
}

cv::Mat Texture::to_mat(int level) const {
  const TextureLevel& L = levels_.at(static_cast<std::size_t>(level));
  cv::Mat m(L.height, L.width, CV_8UC4);
  for (int r = 0; r < L.height; ++r)
    for (int c = 0; c < L.width; ++c) {
      const Texel& t = L.at(c, r);
      m.at<cv::Vec4b>(r, c) = cv::Vec4b(t.b, t.g, t.r, t.a);
    }
  return m;
}

const std::vector<std::string>& texture_types() {
  static const std::vector<std::string> types = {"solid", "plaster", "brick",  "tiles",   "checker",
                                                 "wood",  "crate",   "poster", "door",    "window",
                                                 "ceiling", "facade", "bark",  "foliage", "asphalt",
                                                 "grass", "person"};
  return types;
}

namespace {

using Rgb = std::array<int, 3>;

cv::Scalar bgr(const Rgb& c, double gain = 1.0) {
  return {std::clamp(c[2] * gain, 0.0, 255.0), std::clamp(c[1] * gain, 0.0, 255.0),
          std::clamp(c[0] * gain, 0.0, 255.0), 255.0};
}

struct Gen {
  const TextureSpec& spec;
  Xoshiro256 rng;
  int W, H;
  cv::Mat img;  // BGR or BGRA

  explicit Gen(const TextureSpec& s) : spec(s), rng(mix_seed(s.seed, 0x7E57ULL)), W(s.width), H(s.height) {
    img = cv::Mat(H, W, CV_8UC3, bgr(s.color));
  }

  double jit() { return 1.0 + spec.variation * rng.uniform(-1.0, 1.0); }

  // Smooth periodic noise in [-1, 1]: a random grid tiled 3x3, upsampled bicubically, centre cut out,
  // so the result wraps seamlessly.
  cv::Mat smooth_noise(int gx, int gy) {
    gx = std::max(gx, 2);
    gy = std::max(gy, 2);
    cv::Mat g(gy, gx, CV_32F);
    for (int r = 0; r < gy; ++r)
      for (int c = 0; c < gx; ++c) g.at<float>(r, c) = static_cast<float>(rng.uniform(-1.0, 1.0));
    cv::Mat big;
    cv::repeat(g, 3, 3, big);
    cv::Mat up;
    cv::resize(big, up, cv::Size(3 * W, 3 * H), 0, 0, cv::INTER_CUBIC);
    return up(cv::Rect(W, H, W, H)).clone();
  }

  cv::Mat octave_noise(int base, int octaves, double falloff = 0.5) {
    cv::Mat acc = cv::Mat::zeros(H, W, CV_32F);
    double amp = 1.0, total = 0.0;
    int gx = base, gy = std::max(2, base * H / W);
    for (int o = 0; o < octaves; ++o) {
      acc += smooth_noise(gx, gy) * amp;
      total += amp;
      amp *= falloff;
      gx *= 2;
      gy *= 2;
    }
    return acc / total;
  }

  // Multiplies the image by (1 + amount * noise).
  void modulate(const cv::Mat& noise, double amount) {
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c) {
        const double k = 1.0 + amount * noise.at<float>(r, c);
        if (img.channels() == 3) {
          auto& p = img.at<cv::Vec3b>(r, c);
          for (int i = 0; i < 3; ++i) p[i] = cv::saturate_cast<uchar>(p[i] * k);
        } else {
          auto& p = img.at<cv::Vec4b>(r, c);
          for (int i = 0; i < 3; ++i) p[i] = cv::saturate_cast<uchar>(p[i] * k);
        }
      }
  }

  // Draws with wrap-around so tiling textures stay seamless.
  void wrapped(const std::function<void(cv::Point)>& draw) {
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) draw(cv::Point(dx * W, dy * H));
  }

  std::string random_word(int len) {
    static const char* letters = "ABCDEFGHIJKLMNOPRSTUVWXYZ0123456789";
    std::string s;
    for (int i = 0; i < len; ++i) s.push_back(letters[rng.below(35)]);
    return s;
  }

  void text_line(const std::string& s, cv::Rect box, const cv::Scalar& color, int thickness) {
    int base = 0;
    const cv::Size sz = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, 1.0, thickness, &base);
    const double scale = std::min(box.width / static_cast<double>(sz.width), box.height / static_cast<double>(sz.height));
    cv::putText(img, s, cv::Point(box.x, box.y + static_cast<int>(sz.height * scale)), cv::FONT_HERSHEY_SIMPLEX,
                scale, color, std::max(1, static_cast<int>(thickness * scale)), cv::LINE_AA);
  }

  // ---- types ----
  void solid() { modulate(octave_noise(4, 3), spec.variation * 0.5); }

  void plaster() {
    modulate(octave_noise(3, 4), spec.variation);
    const int marks = 6 + rng.below(8);
    for (int i = 0; i < marks; ++i) {
      const cv::Point p(rng.below(W), rng.below(H));
      const cv::Point q(static_cast<int>(rng.uniform(-0.08, 0.08) * W), static_cast<int>(rng.uniform(-0.03, 0.03) * H));
      const cv::Scalar col = bgr(spec.color, rng.uniform(0.55, 0.8));
      const int th = 1 + rng.below(3);
      wrapped([&](cv::Point o) { cv::line(img, p + o, p + q + o, col, th, cv::LINE_AA); });
    }
  }

  void brick() {
    const int rows = spec.rows > 0 ? spec.rows : 8;
    const int cols = spec.cols > 0 ? spec.cols : 4;
    img.setTo(bgr(spec.color2));
    const double bh = H / static_cast<double>(rows), bw = W / static_cast<double>(cols);
    const int mortar = std::max(1, static_cast<int>(bh * 0.12));
    for (int r = 0; r < rows; ++r) {
      const double off = (r % 2) ? 0.5 * bw : 0.0;
      for (int c = -1; c < cols; ++c) {
        const cv::Scalar col = bgr(spec.color, jit());
        const int x0 = static_cast<int>(std::lround(off + c * bw)) + mortar / 2;
        const int x1 = static_cast<int>(std::lround(off + (c + 1) * bw)) - (mortar + 1) / 2;
        const int y0 = static_cast<int>(std::lround(r * bh)) + mortar / 2;
        const int y1 = static_cast<int>(std::lround((r + 1) * bh)) - (mortar + 1) / 2;
        wrapped([&](cv::Point o) {
          cv::rectangle(img, cv::Point(x0, y0) + o, cv::Point(x1 - 1, y1 - 1) + o, col, cv::FILLED);
        });
      }
    }
    modulate(octave_noise(8, 3), spec.variation * 0.6);
  }

  void tiles() {
    const int rows = spec.rows > 0 ? spec.rows : 4;
    const int cols = spec.cols > 0 ? spec.cols : 4;
    img.setTo(bgr(spec.color2));
    const double th = H / static_cast<double>(rows), tw = W / static_cast<double>(cols);
    const int grout = std::max(1, static_cast<int>(std::min(th, tw) * 0.06));
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const cv::Point p0(static_cast<int>(c * tw) + grout, static_cast<int>(r * th) + grout);
        const cv::Point p1(static_cast<int>((c + 1) * tw) - 1, static_cast<int>((r + 1) * th) - 1);
        cv::rectangle(img, p0, p1, bgr(spec.color, jit()), cv::FILLED);
      }
    // speckles: small darker blobs, like terrazzo / dirt
    const int n = W * H / 600;
    for (int i = 0; i < n; ++i) {
      const cv::Point p(rng.below(W), rng.below(H));
      const cv::Scalar col = bgr(spec.color, rng.uniform(0.7, 0.9));
      wrapped([&](cv::Point o) { cv::circle(img, p + o, 1 + rng.below(2), col, cv::FILLED); });
    }
    modulate(octave_noise(4, 3), spec.variation * 0.4);
  }

  void checker() {
    const int rows = spec.rows > 0 ? spec.rows : 2;
    const int cols = spec.cols > 0 ? spec.cols : 2;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const cv::Point p0(c * W / cols, r * H / rows), p1((c + 1) * W / cols - 1, (r + 1) * H / rows - 1);
        cv::rectangle(img, p0, p1, bgr((r + c) % 2 ? spec.color2 : spec.color), cv::FILLED);
      }
  }

  void grain(double amount) {
    // Wood grain: noise stretched along v.
    cv::Mat n = smooth_noise(std::max(8, W / 4), 4);
    modulate(n, amount);
  }

  void wood() {
    const int planks = spec.cols > 0 ? spec.cols : 4;
    const double pw = W / static_cast<double>(planks);
    for (int c = 0; c < planks; ++c)
      cv::rectangle(img, cv::Point(static_cast<int>(c * pw), 0), cv::Point(static_cast<int>((c + 1) * pw) - 1, H - 1),
                    bgr(spec.color, jit()), cv::FILLED);
    grain(spec.variation * 1.5);
    for (int c = 0; c < planks; ++c) {
      const int x = static_cast<int>(c * pw);
      cv::line(img, cv::Point(x, 0), cv::Point(x, H - 1), bgr(spec.color2), std::max(1, W / 128));
    }
  }

  void crate() {
    wood();
    const int b = std::max(2, W / 10);
    const cv::Scalar frame = bgr(spec.color, 0.75);
    cv::rectangle(img, cv::Rect(0, 0, W, H), frame, b * 2);
    cv::line(img, cv::Point(b, b), cv::Point(W - b, H - b), frame, b);
    cv::line(img, cv::Point(W - b, b), cv::Point(b, H - b), frame, b);
    cv::rectangle(img, cv::Rect(0, 0, W, H), bgr(spec.color2), std::max(1, W / 64));
  }

  void poster() {
    // Background, border, a title, a picture of blobs, and lines of small "text".
    const Rgb bgc = spec.color;
    img.setTo(bgr(bgc, jit()));
    const int m = std::max(2, std::min(W, H) / 16);
    const cv::Scalar ink = bgr(spec.color2);
    std::string title = spec.text.empty() ? random_word(3 + rng.below(4)) : spec.text;
    if (H * 2 < W) {  // a sign: just the lettering
      text_line(title, cv::Rect(m, m, W - 2 * m, H - 3 * m), ink, 3);
      cv::rectangle(img, cv::Rect(0, 0, W, H), bgr(bgc, 0.5), std::max(2, H / 16));
      return;
    }
    text_line(title, cv::Rect(m, m, W - 2 * m, H / 8), ink, 3);
    const int pic_y = H / 8 + 2 * m;
    const cv::Rect pic(m, pic_y, W - 2 * m, std::max(1, std::min(H * 2 / 5, H - pic_y - m)));
    cv::Mat picture = img(pic);  // drawing into the sub-image clips the blobs to the picture
    picture.setTo(bgr({rng.below(256), rng.below(256), rng.below(256)}));
    const int blobs = 5 + rng.below(5);
    for (int i = 0; i < blobs; ++i) {
      const cv::Point c(rng.below(pic.width), rng.below(pic.height));
      const int r = 4 + rng.below(std::max(5, pic.width / 4));
      cv::circle(picture, c, r, bgr({rng.below(256), rng.below(256), rng.below(256)}), cv::FILLED, cv::LINE_AA);
    }
    cv::rectangle(img, pic, ink, 2);
    int y = pic.y + pic.height + m;
    const int line_h = std::max(6, H / 24);
    while (y + line_h < H - m) {
      int x = m;
      while (x < W - m) {
        const int len = 2 + rng.below(7);
        const std::string w = random_word(len);
        int base = 0;
        const cv::Size sz = cv::getTextSize(w, cv::FONT_HERSHEY_PLAIN, 1.0, 1, &base);
        const double scale = line_h * 0.8 / sz.height;
        const int wpx = static_cast<int>(sz.width * scale);
        if (x + wpx > W - m) break;
        cv::putText(img, w, cv::Point(x, y + line_h), cv::FONT_HERSHEY_PLAIN, scale, ink, 1, cv::LINE_AA);
        x += wpx + line_h / 2;
      }
      y += line_h * 3 / 2;
    }
    cv::rectangle(img, cv::Rect(0, 0, W, H), bgr(bgc, 0.5), std::max(2, W / 48));
  }

  void door() {
    // Frame (color2), leaf with grain (color), two recessed panels, handle, kick plate, optional glass.
    img.setTo(bgr(spec.color2));
    const int fw = std::max(3, W / 12);
    const cv::Rect leaf(fw, fw, W - 2 * fw, H - fw);
    cv::Mat leaf_img = img(leaf);
    leaf_img.setTo(bgr(spec.color));
    grain(spec.variation);
    cv::rectangle(img, cv::Rect(0, 0, W, H), bgr(spec.color2), fw * 2);  // frame over grain
    const cv::Scalar dark = bgr(spec.color, 0.6), light = bgr(spec.color, 1.25);
    const int px = leaf.x + leaf.width / 7, pw = leaf.width * 5 / 7;
    const bool glass = spec.rows > 0;
    const cv::Rect upper(px, leaf.y + leaf.height / 12, pw, leaf.height * 5 / 12);
    const cv::Rect lower(px, leaf.y + leaf.height * 7 / 12, pw, leaf.height * 4 / 12 - leaf.height / 12);
    if (glass) {
      cv::rectangle(img, upper, cv::Scalar(200, 190, 170, 255), cv::FILLED);
      cv::line(img, upper.tl() + cv::Point(pw / 5, 0), upper.tl() + cv::Point(pw / 2, upper.height),
               cv::Scalar(235, 230, 220, 255), std::max(1, W / 40));
    }
    for (const cv::Rect& p : {upper, lower}) {
      cv::line(img, p.tl(), cv::Point(p.br().x, p.y), dark, std::max(1, W / 48));
      cv::line(img, p.tl(), cv::Point(p.x, p.br().y), dark, std::max(1, W / 48));
      cv::line(img, cv::Point(p.x, p.br().y), p.br(), light, std::max(1, W / 48));
      cv::line(img, cv::Point(p.br().x, p.y), p.br(), light, std::max(1, W / 48));
    }
    const int hx = leaf.x + leaf.width * 7 / 8, hy = leaf.y + leaf.height / 2;
    cv::rectangle(img, cv::Rect(hx - W / 40, hy - H / 90, W / 10, std::max(2, H / 45)), cv::Scalar(40, 40, 40, 255),
                  cv::FILLED);
    cv::rectangle(img, cv::Rect(leaf.x, H - H / 14, leaf.width, H / 14), cv::Scalar(150, 150, 155, 255), cv::FILLED);
    // a small room sign by the top
    cv::rectangle(img, cv::Rect(px + pw / 4, leaf.y + leaf.height / 40, pw / 2, leaf.height / 30),
                  cv::Scalar(240, 240, 240, 255), cv::FILLED);
    text_line(random_word(3), cv::Rect(px + pw / 4 + 2, leaf.y + leaf.height / 40 + 1, pw / 2 - 4, leaf.height / 34),
              cv::Scalar(30, 30, 30, 255), 1);
  }

  void window() {
    // Frame (color2) and panes showing a bright blurred "outside" (color = sky tint).
    const int rows = spec.rows > 0 ? spec.rows : 2;
    const int cols = spec.cols > 0 ? spec.cols : 2;
    img.setTo(bgr(spec.color));
    for (int r = 0; r < H; ++r) {
      const double k = 1.1 - 0.35 * r / H;
      img.row(r).setTo(bgr(spec.color, k));
    }
    // blurry outside shapes: tree blobs and a building block
    cv::Mat outside = img.clone();
    for (int i = 0; i < 6; ++i)
      cv::circle(outside, cv::Point(rng.below(W), H / 2 + rng.below(H / 2)), W / 8 + rng.below(W / 5),
                 cv::Scalar(60 + rng.below(40), 110 + rng.below(50), 60 + rng.below(40)), cv::FILLED);
    cv::rectangle(outside, cv::Rect(rng.below(W / 2), H / 3, W / 3, H), cv::Scalar(150, 160, 170), cv::FILLED);
    cv::GaussianBlur(outside, img, cv::Size(0, 0), W / 40.0);
    const int fw = std::max(3, W / 14), mw = std::max(2, W / 28);
    cv::rectangle(img, cv::Rect(0, 0, W, H), bgr(spec.color2), 2 * fw);
    for (int c = 1; c < cols; ++c)
      cv::rectangle(img, cv::Rect(c * W / cols - mw / 2, 0, mw, H), bgr(spec.color2), cv::FILLED);
    for (int r = 1; r < rows; ++r)
      cv::rectangle(img, cv::Rect(0, r * H / rows - mw / 2, W, mw), bgr(spec.color2), cv::FILLED);
    cv::rectangle(img, cv::Rect(0, H - 2 * fw, W, 2 * fw), bgr(spec.color2, 0.85), cv::FILLED);  // sill
  }

  void ceiling() {
    // Acoustic panels in a grid (grout color2) with one lamp per texture tile.
    const int rows = spec.rows > 0 ? spec.rows : 2;
    const int cols = spec.cols > 0 ? spec.cols : 2;
    img.setTo(bgr(spec.color2));
    const int g = std::max(1, W / 64);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        cv::rectangle(img, cv::Rect(c * W / cols + g, r * H / rows + g, W / cols - 2 * g, H / rows - 2 * g),
                      bgr(spec.color, jit()), cv::FILLED);
    cv::Mat n = octave_noise(16, 2);
    modulate(n, spec.variation * 0.5);
    cv::rectangle(img, cv::Rect(W / 2 - W / 8, H / 2 - H / 5, W / 4, 2 * H / 5), cv::Scalar(250, 252, 255), cv::FILLED);
    cv::rectangle(img, cv::Rect(W / 2 - W / 8, H / 2 - H / 5, W / 4, 2 * H / 5), cv::Scalar(140, 140, 140), g * 2);
    for (int i = 1; i < 4; ++i)
      cv::line(img, cv::Point(W / 2 - W / 8, H / 2 - H / 5 + i * H / 10), cv::Point(W / 2 + W / 8, H / 2 - H / 5 + i * H / 10),
               cv::Scalar(200, 200, 200), g);
  }

  void facade() {
    // Storeys (rows) of windows (cols): dark glass (color2) with light frames, band between storeys.
    const int rows = spec.rows > 0 ? spec.rows : 3;
    const int cols = spec.cols > 0 ? spec.cols : 3;
    modulate(octave_noise(4, 3), spec.variation * 0.5);
    const double sh = H / static_cast<double>(rows), sw = W / static_cast<double>(cols);
    for (int r = 0; r < rows; ++r) {
      cv::rectangle(img, cv::Rect(0, static_cast<int>(r * sh), W, std::max(2, static_cast<int>(sh * 0.08))),
                    bgr(spec.color, 0.8), cv::FILLED);
      for (int c = 0; c < cols; ++c) {
        const cv::Rect win(static_cast<int>(c * sw + sw * 0.2), static_cast<int>(r * sh + sh * 0.25),
                           static_cast<int>(sw * 0.6), static_cast<int>(sh * 0.5));
        cv::rectangle(img, win, bgr(spec.color2, jit()), cv::FILLED);
        if (rng.uniform() < 0.4)  // half-drawn blind
          cv::rectangle(img, cv::Rect(win.x, win.y, win.width, static_cast<int>(win.height * rng.uniform(0.2, 0.7))),
                        cv::Scalar(200, 205, 210), cv::FILLED);
        cv::rectangle(img, win, cv::Scalar(230, 230, 230), std::max(1, W / 100));
        cv::line(img, cv::Point(win.x + win.width / 2, win.y), cv::Point(win.x + win.width / 2, win.br().y),
                 cv::Scalar(230, 230, 230), std::max(1, W / 150));
      }
    }
  }

  void bark() {
    modulate(smooth_noise(std::max(8, W / 6), 6), spec.variation * 2.0);
    for (int i = 0; i < 10; ++i) {
      const int x = rng.below(W);
      const int y = rng.below(H), len = H / 6 + rng.below(H / 3);
      wrapped([&](cv::Point o) {
        cv::line(img, cv::Point(x, y) + o, cv::Point(x + rng.below(5) - 2, y + len) + o, bgr(spec.color2),
                 1 + rng.below(2));
      });
    }
  }

  void foliage() {
    img.setTo(bgr(spec.color2));
    const int n = W * H / 150;
    for (int i = 0; i < n; ++i) {
      const cv::Point p(rng.below(W), rng.below(H));
      const int r = 2 + rng.below(std::max(3, W / 24));
      const double mix = rng.uniform();
      Rgb c;
      for (int k = 0; k < 3; ++k)
        c[static_cast<std::size_t>(k)] = static_cast<int>(spec.color[static_cast<std::size_t>(k)] * mix +
                                                          spec.color2[static_cast<std::size_t>(k)] * (1 - mix));
      const cv::Scalar col = bgr(c, jit());
      wrapped([&](cv::Point o) { cv::circle(img, p + o, r, col, cv::FILLED, cv::LINE_AA); });
    }
  }

  void asphalt() {
    modulate(octave_noise(4, 5, 0.6), spec.variation);
    const int n = W * H / 200;
    for (int i = 0; i < n; ++i) {
      const cv::Point p(rng.below(W), rng.below(H));
      const cv::Scalar col = bgr(spec.color, rng.uniform(0.6, 1.4));
      wrapped([&](cv::Point o) { cv::circle(img, p + o, 1, col, cv::FILLED); });
    }
    // painted lines (parking bays) across u: `cols` stripes of color2
    for (int c = 0; c < spec.cols; ++c) {
      const int x = c * W / spec.cols;
      cv::rectangle(img, cv::Rect(x, 0, std::max(2, W / 40), H), bgr(spec.color2), cv::FILLED);
    }
    // a couple of cracks
    for (int i = 0; i < 3; ++i) {
      cv::Point p(rng.below(W), rng.below(H));
      for (int k = 0; k < 8; ++k) {
        const cv::Point q = p + cv::Point(rng.below(W / 12 + 1) - W / 24, rng.below(H / 12 + 1) - H / 24);
        wrapped([&](cv::Point o) { cv::line(img, p + o, q + o, bgr(spec.color, 0.5), 1, cv::LINE_AA); });
        p = q;
      }
    }
  }

  void grass() {
    modulate(octave_noise(4, 4, 0.6), spec.variation);
    const int n = W * H / 60;
    for (int i = 0; i < n; ++i) {
      const cv::Point p(rng.below(W), rng.below(H));
      const cv::Point q(rng.below(5) - 2, -2 - rng.below(4));
      const cv::Scalar col = bgr(rng.uniform() < 0.5 ? spec.color : spec.color2, jit());
      wrapped([&](cv::Point o) { cv::line(img, p + o, p + q + o, col, 1); });
    }
  }

  void person() {
    // Silhouette on transparent background: head, torso (color), legs (color2), arms.
    cv::Mat rgba(H, W, CV_8UC4, cv::Scalar(0, 0, 0, 0));
    const Rgb skin{static_cast<int>(rng.uniform(120, 230)), static_cast<int>(rng.uniform(90, 180)),
                   static_cast<int>(rng.uniform(70, 150))};
    const double u = W / 64.0, v = H / 256.0;
    auto R = [&](double x, double y, double w, double h) {
      return cv::Rect(static_cast<int>(x * u), static_cast<int>(y * v), static_cast<int>(w * u), static_cast<int>(h * v));
    };
    cv::ellipse(rgba, cv::Point(static_cast<int>(32 * u), static_cast<int>(18 * v)),
                cv::Size(static_cast<int>(9 * u), static_cast<int>(15 * v)), 0, 0, 360, bgr(skin), cv::FILLED);
    cv::ellipse(rgba, cv::Point(static_cast<int>(32 * u), static_cast<int>(10 * v)),
                cv::Size(static_cast<int>(9 * u), static_cast<int>(8 * v)), 0, 180, 360, cv::Scalar(30, 40, 60, 255),
                cv::FILLED);  // hair
    cv::rectangle(rgba, R(16, 34, 32, 94), bgr(spec.color), cv::FILLED);     // torso
    cv::rectangle(rgba, R(6, 38, 10, 80), bgr(spec.color, 0.85), cv::FILLED);  // arms
    cv::rectangle(rgba, R(48, 38, 10, 80), bgr(spec.color, 0.85), cv::FILLED);
    cv::rectangle(rgba, R(18, 126, 12, 124), bgr(spec.color2), cv::FILLED);  // legs
    cv::rectangle(rgba, R(34, 126, 12, 124), bgr(spec.color2), cv::FILLED);
    cv::rectangle(rgba, R(16, 244, 15, 12), cv::Scalar(20, 20, 20, 255), cv::FILLED);  // shoes
    cv::rectangle(rgba, R(33, 244, 15, 12), cv::Scalar(20, 20, 20, 255), cv::FILLED);
    if (spec.text.empty() ? rng.uniform() < 0.5 : true)  // print on the shirt
      cv::rectangle(rgba, R(24, 50, 16, 14), bgr(spec.color2, 1.3), cv::FILLED);
    img = rgba;
  }
};

}  // namespace

Texture generate_texture(const TextureSpec& spec) {
  if (!is_pow2(spec.width) || !is_pow2(spec.height) || spec.width < 8 || spec.height < 8 || spec.width > 2048 ||
      spec.height > 2048)
    throw std::invalid_argument("texture '" + spec.name + "': size " + std::to_string(spec.width) + "x" +
                                std::to_string(spec.height) + " must be powers of two in [8, 2048]");
  Gen g(spec);
  const std::string& t = spec.type;
  if (t == "solid") g.solid();
  else if (t == "plaster") g.plaster();
  else if (t == "brick") g.brick();
  else if (t == "tiles") g.tiles();
  else if (t == "checker") g.checker();
  else if (t == "wood") g.wood();
  else if (t == "crate") g.crate();
  else if (t == "poster") g.poster();
  else if (t == "door") g.door();
  else if (t == "window") g.window();
  else if (t == "ceiling") g.ceiling();
  else if (t == "facade") g.facade();
  else if (t == "bark") g.bark();
  else if (t == "foliage") g.foliage();
  else if (t == "asphalt") g.asphalt();
  else if (t == "grass") g.grass();
  else if (t == "person") g.person();
  else
    throw std::invalid_argument("texture '" + spec.name + "': unknown type '" + t + "'");
  return Texture::from_image(g.img, spec.name);
}

}  // namespace dichflow::sim
