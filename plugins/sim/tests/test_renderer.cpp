#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/renderer.hpp"
#include "sim/route.hpp"
#include "sim/world.hpp"

using namespace dichflow::sim;

namespace {

std::shared_ptr<const World> world(const char* file) {
  static std::map<std::string, std::shared_ptr<const World>> cache;
  auto& w = cache[file];
  if (!w) w = std::make_shared<const World>(load_world(std::string(DICHFLOW_SIM_WORLDS_DIR) + "/" + file));
  return w;
}

const Pose2D kCorridorStart{1.5, 0.0, 0.0};

cv::Mat gray_f(const cv::Mat& bgr) {
  cv::Mat g, f;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

// DICH-style difference: |log(I1 + 1) - log(I0 + 1)| > delta on luminance.
cv::Mat log_difference(const cv::Mat& a, const cv::Mat& b, double delta) {
  cv::Mat la, lb;
  cv::log(gray_f(a) + 1.0f, la);
  cv::log(gray_f(b) + 1.0f, lb);
  cv::Mat d = cv::abs(la - lb);
  return d > delta;
}

cv::Mat sobel_magnitude(const cv::Mat& gray) {
  cv::Mat gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  return mag;
}

double fraction_above(const cv::Mat& m, double t) {
  return static_cast<double>(cv::countNonZero(m > t)) / static_cast<double>(m.total());
}

// Integer horizontal shift s minimising the mean |teach(c) - repeat(c + s)| over a central window.
int estimate_shift(const cv::Mat& teach, const cv::Mat& repeat, int half_cols, int half_rows, int max_shift) {
  const cv::Mat t = gray_f(teach), r = gray_f(repeat);
  const int cx = t.cols / 2, cy = t.rows / 2;
  const cv::Rect win(cx - half_cols, cy - half_rows, 2 * half_cols, 2 * half_rows);
  double best = 1e30;
  int best_s = 0;
  for (int s = -max_shift; s <= max_shift; ++s) {
    const double e = cv::norm(t(win), r(win + cv::Point(s, 0)), cv::NORM_L1);
    if (e < best) {
      best = e;
      best_s = s;
    }
  }
  return best_s;
}

}  // namespace

TEST(Renderer, OutputFormatAndFocal) {
  Renderer r(world("corridor.yaml"));
  const cv::Mat img = r.render(kCorridorStart);
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);
  EXPECT_EQ(img.type(), CV_8UC3);
  EXPECT_NEAR(focal_length_px(r.config()), 320.0 / std::tan(deg2rad(30.0)), 1e-9);
  const Pose2D c = r.camera_pose({1.0, 2.0, std::numbers::pi / 2});
  EXPECT_NEAR(c.x, 1.0, 1e-12);
  EXPECT_NEAR(c.y, 2.2, 1e-12);  // 0.2 m forward offset
}

TEST(Renderer, RejectsBadCamera) {
  CameraConfig c;
  c.hfov_deg = 0.0;
  EXPECT_THROW(Renderer(world("corridor.yaml"), c), std::invalid_argument);
  c = {};
  c.height_m = 3.0;  // above the 2.7 m ceiling
  EXPECT_THROW(Renderer(world("corridor.yaml"), c), std::invalid_argument);
}

TEST(Renderer, DeterministicForSameSeed) {
  CameraConfig c;
  c.noise_sigma = 3.0;
  c.noise_seed = 42;
  Renderer a(world("corridor.yaml"), c), b(world("corridor.yaml"), c);
  for (int k = 0; k < 3; ++k) {
    const Pose2D p{2.0 + 0.01 * k, 0.1, 0.02};
    EXPECT_EQ(cv::norm(a.render(p, k / 30.0), b.render(p, k / 30.0), cv::NORM_INF), 0.0) << "frame " << k;
  }
  c.noise_seed = 43;
  Renderer other(world("corridor.yaml"), c);
  a.reseed_noise(42);
  EXPECT_GT(cv::norm(a.render(kCorridorStart), other.render(kCorridorStart), cv::NORM_INF), 0.0);
  // Re-seeding restarts the stream.
  a.reseed_noise(7);
  const cv::Mat x = a.render(kCorridorStart);
  a.reseed_noise(7);
  EXPECT_EQ(cv::norm(x, a.render(kCorridorStart), cv::NORM_INF), 0.0);
}

TEST(Renderer, SensorNoiseHasRequestedSigma) {
  CameraConfig c;
  Renderer clean(world("corridor.yaml"), c);
  c.noise_sigma = 2.0;
  Renderer noisy(world("corridor.yaml"), c);
  cv::Mat a, b, d;
  clean.render(kCorridorStart).convertTo(a, CV_32F);
  noisy.render(kCorridorStart).convertTo(b, CV_32F);
  cv::Scalar mean, sd;
  const cv::Mat diff = b - a;
  cv::meanStdDev(diff.reshape(1), mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 0.05);
  EXPECT_NEAR(sd[0], 2.0, 0.1);
}

TEST(Renderer, ImagesHaveEdgesWellAboveSensorNoise) {
  // Threshold: what Sobel reports on pure sensor noise (sigma 2 around mid-grey), 99.9th percentile.
  cv::Mat noise(480, 640, CV_32F);
  cv::RNG rng(1);
  rng.fill(noise, cv::RNG::NORMAL, 128.0, 2.0);
  cv::Mat nmag = sobel_magnitude(noise);
  cv::Mat sorted;
  cv::sort(nmag.reshape(1, 1), sorted, cv::SORT_ASCENDING);
  const double t = sorted.at<float>(0, static_cast<int>(sorted.total() * 0.999));
  for (const char* f : {"corridor.yaml", "open_area.yaml"}) {
    Renderer r(world(f));
    const Pose2D p = world(f)->start.value();
    const cv::Mat mag = sobel_magnitude(gray_f(r.render(p)));
    const double frac = fraction_above(mag, t);
    EXPECT_GT(frac, 0.05) << f << ": only " << frac << " of pixels have edges above " << t;
    EXPECT_GT(cv::mean(mag)[0], 3.0 * cv::mean(nmag)[0]) << f;
  }
}

TEST(Renderer, ConsecutiveFrameDifferenceIsStructured) {
  // 1/30 s apart at 0.3 m/s = 1 cm of forward motion.
  for (const char* f : {"corridor.yaml", "open_area.yaml"}) {
    CameraConfig c;
    c.noise_sigma = 1.0;  // a little sensor noise, as a real camera has
    Renderer r(world(f), c);
    Pose2D p = world(f)->start.value();
    p.x += 2.0;
    const cv::Mat a = r.render(p, 0.0);
    p.x += 0.3 / 30.0;
    const cv::Mat b = r.render(p, 1.0 / 30.0);
    const cv::Mat set = log_difference(a, b, 0.1);
    const double frac = static_cast<double>(cv::countNonZero(set)) / static_cast<double>(set.total());
    EXPECT_GT(frac, 0.005) << f;
    EXPECT_LT(frac, 0.15) << f;
    // Structured: set pixels come in connected runs (edges), not isolated specks.
    cv::Mat set8, neigh;
    set.convertTo(set8, CV_32F, 1.0 / 255.0);
    cv::boxFilter(set8, neigh, CV_32F, cv::Size(3, 3), cv::Point(-1, -1), false);
    const double with_neighbours =
        static_cast<double>(cv::countNonZero((neigh >= 3.0f) & set)) / std::max(1, cv::countNonZero(set));
    EXPECT_GT(with_neighbours, 0.6) << f;
    // The same pose twice differs only by sensor noise: almost nothing is set.
    p.x -= 0.3 / 30.0;
    const cv::Mat a2 = r.render(p, 0.0);
    const double noise_frac =
        static_cast<double>(cv::countNonZero(log_difference(a, a2, 0.1))) / static_cast<double>(set.total());
    EXPECT_LT(noise_frac, frac / 10.0) << f;
    std::printf("[          ] %s: %.2f %% of pixels set, %.0f %% with >= 2 set neighbours, noise-only %.3f %%\n", f,
                100 * frac, 100 * with_neighbours, 100 * noise_frac);
  }
}

TEST(Renderer, RotationShiftsContentInDocumentedDirection) {
  CameraConfig c;
  c.forward_offset = 0.0;  // pure rotation about the optical centre
  for (const char* f : {"corridor.yaml", "open_area.yaml"}) {
    Renderer r(world(f), c);
    const Pose2D p = world(f)->start.value();
    const cv::Mat teach = r.render(p);
    for (double deg : {3.0, -2.0, 5.0}) {
      Pose2D q = p;
      q.theta += deg2rad(deg);
      const cv::Mat repeat = r.render(q);
      const double expected = heading_to_image_shift_px(deg2rad(deg), deg2rad(c.hfov_deg), c.width);
      const int got = estimate_shift(teach, repeat, 60, 100, 80);
      EXPECT_NEAR(got, expected, 2.0) << f << " yaw " << deg << " deg";
      if (deg > 0) {
        EXPECT_GT(got, 0) << "yawed left must move content right";
      }
    }
  }
}

TEST(Renderer, LightLevelScalesIntensity) {
  auto w = world("open_area.yaml");
  Renderer full(w), half(w);
  half.light().level = 0.5;
  cv::Mat a, b;
  full.render(w->start.value()).convertTo(a, CV_32F);
  half.render(w->start.value()).convertTo(b, CV_32F);
  const double ratio = cv::mean(b)[0] / cv::mean(a)[0];
  EXPECT_NEAR(ratio, 0.5, 0.02);
  // Per pixel where nothing saturated: within rounding of the 8.8 fixed-point shade.
  const cv::Mat unsat = a.reshape(1) < 250.0f;
  cv::Mat err = cv::abs(b.reshape(1) - 0.5 * a.reshape(1));
  double maxerr = 0;
  cv::minMaxLoc(err, nullptr, &maxerr, nullptr, nullptr, unsat);
  EXPECT_LE(maxerr, 1.5);
  // Exposure gain is the same operation.
  Renderer exp(w);
  exp.set_exposure(0.5);
  cv::Mat e;
  exp.render(w->start.value()).convertTo(e, CV_32F);
  EXPECT_EQ(cv::norm(e, b, cv::NORM_INF), 0.0);
}

TEST(Renderer, LightDirectionShadesByNormal) {
  auto w = world("corridor.yaml");
  // Left wall (y = +1.25) faces -y; light travelling towards +y strikes it, light towards -y misses it.
  Renderer to_left(w), to_right(w);
  to_left.light().direction = {0.0, std::sqrt(0.5), -std::sqrt(0.5)};
  to_right.light().direction = {0.0, -std::sqrt(0.5), -std::sqrt(0.5)};
  const Pose2D p{3.0, 0.0, 0.0};
  const cv::Mat a = gray_f(to_left.render(p)), b = gray_f(to_right.render(p));
  const cv::Rect left_wall(0, 180, 60, 60), right_wall(580, 180, 60, 60);
  EXPECT_GT(cv::mean(a(left_wall))[0], 1.2 * cv::mean(b(left_wall))[0]);
  EXPECT_GT(cv::mean(b(right_wall))[0], 1.2 * cv::mean(a(right_wall))[0]);
  // The floor faces up: both lights strike it equally.
  const cv::Rect floor(280, 440, 80, 40);
  EXPECT_NEAR(cv::mean(a(floor))[0], cv::mean(b(floor))[0], 1.0);
}

TEST(Renderer, PedestriansMoveWithTime) {
  auto w = world("corridor.yaml");
  Renderer r(w);
  const cv::Mat t0 = r.render(kCorridorStart, 0.0), t1 = r.render(kCorridorStart, 2.0);
  EXPECT_GT(cv::countNonZero(log_difference(t0, t1, 0.1)), 200);
  World empty = *w;
  empty.pedestrians.clear();
  Renderer still(std::move(empty));
  EXPECT_EQ(cv::norm(still.render(kCorridorStart, 0.0), still.render(kCorridorStart, 2.0), cv::NORM_INF), 0.0);
}
