#include "sim_world.hpp"
#include "stages.hpp"

DICHFLOW_PLUGIN(registry, "sim", "1.0.0",
                "Robot-free simulator: rendered camera, differential drive with drifting odometry, scripted routes, ground truth") {
  registry.resource<dichflow::sim::stages::SimWorld>();
  dichflow::sim::stages::register_camera(registry);
  dichflow::sim::stages::register_drive(registry);
  dichflow::sim::stages::register_route_driver(registry);
  dichflow::sim::stages::register_ground_truth(registry);
#ifdef DICHFLOW_SIM_HAVE_PLOT
  dichflow::sim::stages::register_route_report(registry);
#endif
}
