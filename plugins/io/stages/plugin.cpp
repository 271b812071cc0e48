#include "stages.hpp"

DICHFLOW_PLUGIN(registry, "io", "1.0.0", "Video files, image folders, V4L2 cameras, video/image/CSV writers, a display window, test patterns") {
  dichflow::io::register_video(registry);
  dichflow::io::register_images(registry);
  dichflow::io::register_camera(registry);
  dichflow::io::register_csv(registry);
  dichflow::io::register_display(registry);
  dichflow::io::register_test_pattern(registry);
}
