// Registration functions of the io stages, one per source file.
#pragma once

#include <dichflow/plugin.hpp>

namespace dichflow::io {
void register_video(PluginRegistrar& r);        // io.video, io.video_writer
void register_images(PluginRegistrar& r);       // io.images, io.image_writer
void register_camera(PluginRegistrar& r);       // io.camera
void register_csv(PluginRegistrar& r);          // io.csv
void register_display(PluginRegistrar& r);      // io.display
void register_test_pattern(PluginRegistrar& r); // io.test_pattern
}  // namespace dichflow::io
