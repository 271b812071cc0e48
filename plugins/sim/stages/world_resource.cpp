#include <cmath>
#include <limits>
#include <stdexcept>

#include "dichflow/log.hpp"
#include "sim_world.hpp"

namespace dichflow::sim::stages {

dichflow::ResourceSpec SimWorld::spec() {
  dichflow::ResourceSpec r("sim.world",
                           "Simulated world, differential-drive robot and camera in simulated time (shared by sim.camera, sim.drive)");
  r.required<std::string>("world", "world YAML file (bundled: plugins/sim/worlds/corridor.yaml, open_area.yaml)").path();
  r.param<double>("light", 1.0, "multiplies the world's light level (0.5 = 'evening')").min(0);
  r.param<std::int64_t>("seed", 1, "seed of the wheel noise; the camera noise uses a stream derived from it").min(0);
  r.param<double>("start_x", 0.0, "start x; default: the world's start pose (0 if it has none)").unit("m");
  r.param<double>("start_y", 0.0, "start y; default: the world's start pose (0 if it has none)").unit("m");
  r.param<double>("start_theta_deg", 0.0, "start heading, CCW; default: the world's start pose (0 if it has none)").unit("deg");
  r.param<double>("period", 1.0 / 30, "simulated time per camera frame").range(1e-4, 10).unit("s");
  // Drive.
  r.param<double>("max_v", 1.0, "speed limit |v|").min(1e-6).unit("m/s");
  r.param<double>("max_omega", 1.5, "turn rate limit |omega|").min(1e-6).unit("rad/s");
  r.param<double>("max_accel", 0.5, "linear acceleration limit; 0 = none (velocity jumps)").min(0).unit("m/s^2");
  r.param<double>("max_alpha", 2.0, "angular acceleration limit; 0 = none").min(0).unit("rad/s^2");
  r.param<double>("wheel_distance", 0.4, "distance between the wheels (odometry noise model)").min(1e-3).unit("m");
  r.param<double>("noise_scale_left", 0.002, "odometry: constant calibration error of the left encoder (0.01 = reads 1 % long)").range(-0.5, 0.5);
  r.param<double>("noise_scale_right", 0.0015, "odometry: constant calibration error of the right encoder").range(-0.5, 0.5);
  r.param<double>("noise_mult", 0.01, "odometry: per-step relative wheel travel error (slip), sigma").min(0);
  r.param<double>("noise_add", 0.0005, "odometry: per-wheel random walk while moving, sigma").min(0).unit("m/sqrt(s)");
  r.param<double>("drive_scale_left", 0.0, "TRUE motion disturbance: the left wheel really travels this fraction more than commanded (odometry does not see it); 0 for teach runs").range(-0.5, 0.5);
  r.param<double>("drive_scale_right", 0.0, "TRUE motion disturbance of the right wheel; right - left = 0.01 curves the robot left at 0.0075 rad/s at 0.3 m/s (wheel_distance 0.4 m)").range(-0.5, 0.5);
  // Camera.
  r.param<std::int64_t>("width", 640, "image width").range(8, 8192).unit("px");
  r.param<std::int64_t>("height", 480, "image height").range(8, 8192).unit("px");
  r.param<double>("fov", 60.0, "horizontal field of view").range(1.001, 169.999).unit("deg");
  r.param<double>("camera_height", 0.8, "optical centre above the floor").min(0.01).unit("m");
  r.param<double>("camera_forward", 0.2, "optical centre ahead of the robot's rotation centre").unit("m");
  r.param<double>("noise", 0.0, "Gaussian sensor noise sigma; 0 = none").min(0).unit("8-bit levels");
  r.param<double>("exposure", 1.0, "gain on every pixel (auto-exposure stand-in)").min(0);
  return r;
}

void SimWorld::configure(const dichflow::Config& c) {
  name_ = c.name();
  world_ = std::make_shared<const World>(load_world(c.get<std::string>("world")));
  period_ = c.get<double>("period");
  clock_ = SimClock(period_);

  camera_.width = static_cast<int>(c.get<std::int64_t>("width"));
  camera_.height = static_cast<int>(c.get<std::int64_t>("height"));
  camera_.hfov_deg = c.get<double>("fov");
  camera_.height_m = c.get<double>("camera_height");
  camera_.forward_offset = c.get<double>("camera_forward");
  camera_.noise_sigma = c.get<double>("noise");
  camera_.exposure = c.get<double>("exposure");
  const auto seed = static_cast<std::uint64_t>(c.get<std::int64_t>("seed"));
  // A different stream than the wheels', so that changing the camera noise leaves the odometry unchanged.
  camera_.noise_seed = seed * 0x9E3779B97F4A7C15ull + 0x5151;
  if (world_->ceiling && camera_.height_m >= world_->ceiling->height)
    throw std::invalid_argument("camera_height " + std::to_string(camera_.height_m) + " m is not below the ceiling of world '" +
                                world_->name + "' (" + std::to_string(world_->ceiling->height) + " m)");
  renderer_ = std::make_unique<Renderer>(world_, camera_);
  renderer_->light().level = world_->light.level * c.get<double>("light");

  DiffDriveConfig d;
  auto limit = [](double x) { return x > 0 ? x : std::numeric_limits<double>::infinity(); };
  d.max_v = c.get<double>("max_v");
  d.max_omega = c.get<double>("max_omega");
  d.max_accel = limit(c.get<double>("max_accel"));
  d.max_alpha = limit(c.get<double>("max_alpha"));
  d.wheel_distance = c.get<double>("wheel_distance");
  d.noise.scale_left = c.get<double>("noise_scale_left");
  d.noise.scale_right = c.get<double>("noise_scale_right");
  d.noise.mult_sigma = c.get<double>("noise_mult");
  d.noise.add_sigma = c.get<double>("noise_add");
  d.disturbance.scale_left = c.get<double>("drive_scale_left");
  d.disturbance.scale_right = c.get<double>("drive_scale_right");
  d.seed = seed;

  Pose2D start = world_->start.value_or(Pose2D{});
  if (c.was_set("start_x")) start.x = c.get<double>("start_x");
  if (c.was_set("start_y")) start.y = c.get<double>("start_y");
  if (c.was_set("start_theta_deg")) start.theta = deg2rad(c.get<double>("start_theta_deg"));
  drive_ = std::make_unique<DiffDrive>(d, start);
}

void SimWorld::attach_camera(const std::string& stage_name) {
  std::lock_guard lk(mu_);
  if (!camera_stage_.empty() && camera_stage_ != stage_name)
    throw std::invalid_argument("world '" + name_ + "' already has the camera source '" + camera_stage_ +
                                "'; each sim.world takes one sim.camera (two would both advance the robot)");
  camera_stage_ = stage_name;
}

std::optional<SimWorld::Frame> SimWorld::advance(std::uint32_t source_id) {
  std::lock_guard lk(mu_);
  camera_source_ = source_id;
  if (run_over_) return std::nullopt;
  if (started_) {
    drive_->step(period_);
    clock_.tick();
  }
  started_ = true;
  latest_frame_ = clock_.frame();
  Frame f;
  f.frame = clock_.frame();
  f.time = clock_.now();
  f.truth = drive_->true_pose();
  f.odometry = drive_->odometry();
  f.velocity = drive_->velocity();
  // The frame at which the robot comes to rest after a stop is still delivered; the next call ends the run.
  // (A ramp can end a rounding error short of zero, hence the tolerance.)
  if (stop_pending_ && std::abs(f.velocity.v) < 1e-9 && std::abs(f.velocity.omega) < 1e-9) run_over_ = true;
  return f;
}

cv::Mat SimWorld::render(const Frame& f) {
  std::lock_guard lk(render_mu_);
  return renderer_->render(f.truth, f.time);
}

void SimWorld::set_command(const msgs::VelocityCommand& cmd, const Header& header, bool end_on_stop) {
  std::lock_guard lk(mu_);
  const auto frame = header.frame;
  if (header.source != camera_source_) {
    // Commands from another source (a keyboard, a joystick) are fine, but they come at their own pace.
    if (!warned_other_source_) {
      warned_other_source_ = true;
      log_info("sim.world '" + name_ + "': velocity commands come from another source than the camera; the run follows "
               "wall-clock timing and is not reproducible frame by frame");
    }
  } else if (!warned_lockstep_ && static_cast<std::int64_t>(frame) < latest_frame_) {
    // In lockstep (max_frames_in_flight: 1) the command computed from frame k arrives before frame k+1 is
    // produced. Later than that, the result depends on thread timing.
    warned_lockstep_ = true;
    log_warn("sim.world '" + name_ + "': the command of frame " + std::to_string(frame) + " arrived after frame " +
             std::to_string(latest_frame_) + " was simulated; runs are not reproducible. Set `settings: {max_frames_in_flight: 1}` "
             "so that the camera waits for each frame's command (lockstep)");
  }
  if (cmd.stop) {
    drive_->command({0.0, 0.0});
    if (end_on_stop) stop_pending_ = true;
  } else {
    drive_->command({cmd.v, cmd.omega});
    stop_pending_ = false;  // a new motion command (e.g. from a human) cancels a pending end of run
  }
}

bool SimWorld::run_over() const {
  std::lock_guard lk(mu_);
  return run_over_;
}

}  // namespace dichflow::sim::stages
