// The `sim.world` resource: one simulated world, robot and camera shared by the sim stages of a graph.
// Internal to the plugin (the stages reach it through Config::resource<SimWorld>()).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "dichflow/msgs/robot.hpp"
#include "dichflow/stage.hpp"
#include "sim/clock.hpp"
#include "sim/drive.hpp"
#include "sim/renderer.hpp"
#include "sim/world.hpp"

namespace dichflow::sim::stages {

inline msgs::Pose2D to_msg(const Pose2D& p) { return {p.x, p.y, p.theta}; }
inline Pose2D from_msg(const msgs::Pose2D& p) { return {p.x, p.y, p.theta}; }

class SimWorld : public dichflow::Resource {
 public:
  static dichflow::ResourceSpec spec();
  void configure(const dichflow::Config& config) override;

  // One simulated frame: the state after `frame` periods of driving.
  struct Frame {
    std::int64_t frame = 0;
    double time = 0.0;  // frame * period
    Pose2D truth, odometry;
    DriveCommand velocity;  // current (acceleration-limited) velocities
  };

  // The camera source claims the world (a second camera on the same world is a graph error: two sources
  // would both advance one robot).
  void attach_camera(const std::string& stage_name);
  // Advances the robot one period with the current command, except for the very first call (frame 0 is the
  // start pose at t = 0). Returns nothing once the run is over (a stop command was obeyed and the robot is at
  // rest, with end_on_stop).
  std::optional<Frame> advance(std::uint32_t source_id);
  // Renders the camera view of `f` (call from the camera source only; not concurrently with itself).
  cv::Mat render(const Frame& f);

  // From sim.drive. `header` is the command's frame (to detect a graph not in lockstep). stop=true sets (0, 0); with end_on_stop the run ends once the robot is at rest.
  void set_command(const msgs::VelocityCommand& cmd, const Header& header, bool end_on_stop);

  bool run_over() const;
  double period() const { return period_; }
  const CameraConfig& camera() const { return camera_; }
  const World& world() const { return *world_; }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  std::shared_ptr<const World> world_;
  CameraConfig camera_;
  double period_ = 1.0 / 30;

  mutable std::mutex mu_;  // guards everything below
  std::unique_ptr<DiffDrive> drive_;
  SimClock clock_;
  bool started_ = false;
  bool stop_pending_ = false;
  bool run_over_ = false;
  bool warned_lockstep_ = false;
  std::int64_t latest_frame_ = -1;
  std::uint32_t camera_source_ = 0;
  bool warned_other_source_ = false;
  std::string camera_stage_;

  std::mutex render_mu_;  // the renderer is not thread-safe; only the camera uses it
  std::unique_ptr<Renderer> renderer_;
};

}  // namespace dichflow::sim::stages
