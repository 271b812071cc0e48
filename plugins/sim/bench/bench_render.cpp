// Render throughput at 640x480 on one core for the bundled worlds. Plain chrono timing (each frame is
// milliseconds, so no framework needed). Usage: sim_render_bench [frames] [--save DIR]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sim/renderer.hpp"
#include "sim/world.hpp"

using namespace dichflow::sim;

int main(int argc, char** argv) {
  int frames = 600;
  std::string save_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--save" && i + 1 < argc)
      save_dir = argv[++i];
    else
      frames = std::max(1, std::atoi(argv[i]));
  }
  cv::setNumThreads(1);  // the renderer itself is single-threaded; keep OpenCV helpers on this core too
  struct Case {
    const char* file;
    Pose2D start;
  };
  const std::vector<Case> cases = {{"corridor.yaml", {1.5, 0.0, 0.0}}, {"open_area.yaml", {4.0, 8.0, 0.0}}};
  for (const Case& c : cases) {
    const std::string path = std::string(DICHFLOW_SIM_WORLDS_DIR) + "/" + c.file;
    const auto t_load0 = std::chrono::steady_clock::now();
    World world = load_world(path);
    const double load_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_load0).count();
    for (double noise : {0.0, 2.0}) {
      CameraConfig cam;
      cam.noise_sigma = noise;
      Renderer r(world, cam);
      cv::Mat img;
      r.render(c.start, 0.0, img);  // warm-up
      const double dt = 1.0 / 30.0;
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < frames; ++k) {
        // Drive forward at 0.3 m/s with a gentle weave so every frame differs.
        const double t = k * dt;
        const Pose2D p{c.start.x + 0.3 * t, c.start.y + 0.2 * std::sin(0.2 * t), 0.05 * std::sin(0.3 * t)};
        r.render(p, t, img);
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("%-15s 640x480 noise_sigma=%.0f: %5d frames in %.3f s = %7.1f fps (%.2f ms/frame; world load %.0f ms)\n",
                  c.file, noise, frames, s, frames / s, 1000.0 * s / frames, load_ms);
      if (!save_dir.empty() && noise == 0.0) {
        const std::string base = save_dir + "/" + world.name;
        cv::imwrite(base + "_start.png", r.render(c.start, 0.0));
        cv::imwrite(base + "_turned.png", r.render({c.start.x + 3.0, c.start.y, 0.6}, 3.0));
      }
    }
  }
  return 0;
}
