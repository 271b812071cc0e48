// sim.route_driver: scripted teach drives. Follows a waypoint polyline with pure pursuit (sim_core) from the
// robot's true pose, and sends a stop command once the route is done.
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "dichflow/log.hpp"
#include "sim/route.hpp"
#include "sim/route_io.hpp"
#include "sim_world.hpp"
#include "stages.hpp"

namespace dichflow::sim::stages {

namespace {

class RouteDriver : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("sim.route_driver",
                          "Scripted drive: pure pursuit along waypoints from the true pose; stop command (stop=true) at the end of the route");
    s.transform()
        .input<msgs::Pose2D>("pose", "robot pose to steer from (sim.camera `pose`, the ground truth)")
        .output<msgs::VelocityCommand>("command", "velocity command for sim.drive (or a real robot's sink); stop=true once finished");
    s.param<std::string>("waypoints", "", "route as 'x1,y1; x2,y2; ...' in metres (world frame); give this or waypoints_file");
    s.param<std::string>("waypoints_file", "",
                         "route file instead: .yaml/.yml = list of [x, y] (or {waypoints: [...]}); otherwise CSV lines 'x,y' "
                         "(optional header 'x,y', '#' comments)")
        .path();
    s.param<double>("v", 0.3, "forward speed").min(1e-3).unit("m/s");
    s.param<double>("lookahead", 0.6, "pure-pursuit lookahead distance along the path").min(1e-3).unit("m");
    s.param<double>("max_omega", 1.0, "turn-rate clamp of the commands").min(1e-3).unit("rad/s");
    s.param<double>("decel", 0.4,
                    "slow down towards the end of the route at this deceleration (v <= sqrt(2 decel remaining), at least "
                    "min_v), so the robot stops at the last waypoint; 0 = full speed to the end")
        .min(0)
        .unit("m/s^2");
    s.param<double>("min_v", 0.05, "lowest speed while slowing down for the goal").min(1e-3).unit("m/s");
    s.param<double>("goal_tolerance", 0.05, "the route is finished within this distance of the last waypoint (or past it)").min(1e-4).unit("m");
    return s;
  }
  void configure(const dichflow::Config& c) override {
    const auto text = c.get<std::string>("waypoints");
    const auto file = c.get<std::string>("waypoints_file");
    if (text.empty() == file.empty())
      throw std::invalid_argument(text.empty() ? "give the route: waypoints: 'x1,y1; x2,y2; ...' or waypoints_file: FILE"
                                               : "give either waypoints or waypoints_file, not both");
    std::vector<Vec2> pts = text.empty() ? load_waypoints(file) : parse_waypoints(text);
    PurePursuitConfig cfg;
    cfg.v = c.get<double>("v");
    cfg.lookahead = c.get<double>("lookahead");
    cfg.max_omega = c.get<double>("max_omega");
    cfg.goal_tolerance = c.get<double>("goal_tolerance");
    decel_ = c.get<double>("decel");
    min_v_ = std::min(c.get<double>("min_v"), cfg.v);
    name_ = c.name();
    pursuit_ = std::make_unique<PurePursuit>(std::move(pts), cfg);
  }
  void process(dichflow::ProcessContext& ctx) override {
    const DriveCommand cmd = pursuit_->update(from_msg(ctx.in<msgs::Pose2D>("pose")));
    if (pursuit_->finished()) {
      if (!announced_) {
        announced_ = true;
        log_info("sim.route_driver '" + name_ + "': route finished at frame " + std::to_string(ctx.header().frame) + " (" +
                 std::to_string(pursuit_->length()) + " m)");
      }
      ctx.out("command", msgs::VelocityCommand{0.0, 0.0, true});
      return;
    }
    double scale = 1.0;
    if (decel_ > 0 && cmd.v > 0) {
      // Scaling v and omega together keeps the pursuit's curvature, so only the speed along the path changes.
      const double remaining = std::max(0.0, pursuit_->length() - pursuit_->progress());
      scale = std::clamp(std::sqrt(2.0 * decel_ * remaining), min_v_, cmd.v) / cmd.v;
    }
    ctx.out("command", msgs::VelocityCommand{cmd.v * scale, cmd.omega * scale, false});
  }

 private:
  std::string name_;
  std::unique_ptr<PurePursuit> pursuit_;
  double decel_ = 0.4, min_v_ = 0.05;
  bool announced_ = false;
};

}  // namespace

void register_route_driver(dichflow::PluginRegistrar& r) { r.stage<RouteDriver>(); }

}  // namespace dichflow::sim::stages
