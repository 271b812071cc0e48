// Registration functions of the sim plugin's stage files (one per file, called from plugin.cpp).
#pragma once

#include "dichflow/plugin.hpp"

namespace dichflow::sim::stages {

void register_camera(dichflow::PluginRegistrar& r);
void register_drive(dichflow::PluginRegistrar& r);
void register_route_driver(dichflow::PluginRegistrar& r);
void register_ground_truth(dichflow::PluginRegistrar& r);
void register_route_report(dichflow::PluginRegistrar& r);  // needs plot_core (libs/plot)

}  // namespace dichflow::sim::stages
