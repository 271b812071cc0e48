// sim.drive: the simulated robot's motor driver; takes the same VelocityCommand a real robot's sink takes.
#include "sim_world.hpp"
#include "stages.hpp"

namespace dichflow::sim::stages {

namespace {

class DriveSink : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("sim.drive",
                          "Simulated motor driver: sets the sim.world robot's velocity command (applied from the next camera frame on)");
    s.sink().input<msgs::VelocityCommand>("command", "velocity command (v m/s, omega rad/s); stop=true means (0, 0)");
    s.resource("world", "sim.world", "the simulated world whose robot this drives");
    s.param<bool>("end_on_stop", true,
                  "after a stop command, end the run once the robot is at rest (sim.camera then ends the graph); "
                  "a later motion command cancels this");
    return s;
  }
  void configure(const dichflow::Config& c) override {
    world_ = c.resource<SimWorld>("world");
    end_on_stop_ = c.get<bool>("end_on_stop");
  }
  void process(dichflow::ProcessContext& ctx) override {
    world_->set_command(ctx.in<msgs::VelocityCommand>("command"), ctx.header(), end_on_stop_);
  }

 private:
  std::shared_ptr<SimWorld> world_;
  bool end_on_stop_ = true;
};

}  // namespace

void register_drive(dichflow::PluginRegistrar& r) { r.stage<DriveSink>(); }

}  // namespace dichflow::sim::stages
