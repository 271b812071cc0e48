// sim.camera: the source of a simulated run. Each frame advances the robot of a sim.world by one period with
// the command sim.drive last set, then renders what the camera sees.
#include "dichflow/msgs/image.hpp"
#include "sim_world.hpp"
#include "stages.hpp"

namespace dichflow::sim::stages {

namespace {

class CameraSource : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("sim.camera",
                          "Simulated robot camera: per frame, drives the sim.world robot one period with the current command and renders "
                          "the view (simulated time, no sleeping; run with settings: {max_frames_in_flight: 1} for lockstep)");
    s.source()
        .output<msgs::Image>("image", "rendered camera view, BGR 8-bit; frame number = simulated frame, stamp = simulated time (s)")
        .output<msgs::Pose2D>("pose", "ground-truth robot pose at the image's time (rotation centre, world frame)")
        .output<msgs::Odometry>("odometry", "drifting wheel odometry (starts at the start pose), current velocities, stamp");
    s.resource("world", "sim.world", "the simulated world this camera looks at and whose robot it advances");
    s.param<std::int64_t>("frames", 0, "frames to produce, then end; 0 = until the world's run is over (sim.drive end_on_stop) or the graph stops").min(0);
    s.param<bool>("render", true, "render images; false emits only pose and odometry (fast route tests)");
    return s;
  }
  void configure(const dichflow::Config& c) override {
    world_ = c.resource<SimWorld>("world");
    world_->attach_camera(c.name());
    frames_ = c.get<std::int64_t>("frames");
    render_ = c.get<bool>("render");
  }
  bool produce(dichflow::ProcessContext& ctx) override {
    if (frames_ > 0 && produced_ >= frames_) return false;
    auto f = world_->advance(ctx.header().source);
    if (!f) return false;
    ++produced_;
    ctx.set_frame(static_cast<std::uint64_t>(f->frame));
    ctx.set_stamp(f->time);
    if (render_) ctx.out("image", msgs::Image{world_->render(*f), static_cast<std::uint64_t>(f->frame), f->time});
    ctx.out("pose", to_msg(f->truth));
    ctx.out("odometry", msgs::Odometry{to_msg(f->odometry), f->velocity.v, f->velocity.omega, f->time});
    return true;
  }

 private:
  std::shared_ptr<SimWorld> world_;
  std::int64_t frames_ = 0, produced_ = 0;
  bool render_ = true;
};

}  // namespace

void register_camera(dichflow::PluginRegistrar& r) { r.stage<CameraSource>(); }

}  // namespace dichflow::sim::stages
