#include <dichflow/plugin.hpp>

#include "stages.hpp"

DICHFLOW_PLUGIN(registry, "tfrog", "1.0.0", "T-Frog motor boards through YP-Spur: drive sink, odometry source, robot connection") {
  registry.resource<dichflow::tfrog::stages::RobotResource>();
  registry.stage<dichflow::tfrog::stages::Drive>();
  registry.stage<dichflow::tfrog::stages::Odometry>();
}
