#pragma once
// Pinhole camera renderer for a 2.5D World by column raycasting (one ray per image column against all
// 2D segments and circles, vertical spans drawn front to back, floor/ceiling/sky filling the rest).
// The camera is level (no pitch/roll); pixels are square; the principal point is the image centre.

#include <cstdint>
#include <memory>

#include <opencv2/core/mat.hpp>

#include "sim/geometry.hpp"
#include "sim/world.hpp"

namespace dichflow::sim {

struct CameraConfig {
  int width = 640;
  int height = 480;
  double hfov_deg = 60.0;       // horizontal field of view (a typical webcam)
  double height_m = 0.8;        // optical centre above the floor
  double forward_offset = 0.2;  // optical centre ahead of the robot's rotation centre
  double exposure = 1.0;        // gain on every pixel after lighting (auto-exposure stand-in)
  double noise_sigma = 0.0;     // Gaussian sensor noise, standard deviation in 8-bit levels; 0 = off
  std::uint64_t noise_seed = 1;
  double near_clip = 0.05;      // surfaces closer than this (metres, depth) are not drawn
  double mip_bias = 0.0;        // added to the log2 mip level: > 0 blurrier, < 0 sharper (more aliasing)
};

/// Focal length in pixels: (width / 2) / tan(hfov / 2).
double focal_length_px(const CameraConfig& cfg);

class Renderer {
 public:
  /// Throws std::invalid_argument for a nonsensical camera (size < 8, fov outside (1, 170) deg, ...).
  Renderer(std::shared_ptr<const World> world, const CameraConfig& cfg = {});
  Renderer(World world, const CameraConfig& cfg = {});
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  /// Renders what the camera on a robot at `robot_pose` sees at simulated time `time_s` (pedestrians move
  /// with time). Returns a new BGR 8-bit image of cfg.height x cfg.width.
  cv::Mat render(const Pose2D& robot_pose, double time_s = 0.0);
  /// Same, into `out` (reallocated only if its size/type differ).
  void render(const Pose2D& robot_pose, double time_s, cv::Mat& out);

  /// Camera optical centre and heading for a robot pose.
  Pose2D camera_pose(const Pose2D& robot_pose) const;

  const CameraConfig& config() const;
  const World& world() const;
  /// Per-renderer light (starts as the world's): change level/direction for "evening" style variations.
  Light& light();
  void set_exposure(double gain);
  /// Restarts the sensor-noise stream (each render() call consumes the next noise frame).
  void reseed_noise(std::uint64_t seed);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dichflow::sim
