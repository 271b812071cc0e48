// Throughput of the sim.camera source through the engine, against the bare sim_core loop it wraps.
//
//   sim_stage_bench [frames=600]
//
// Prints frames per second (wall clock) and process CPU time per frame (all threads) for: the sim_core loop alone (drive step + render), sim.camera into
// a sink with 16 and with 1 frame in flight, and the full lockstep teach loop (camera -> route_driver ->
// drive, plus an image sink), in the corridor world, 640x480, no sensor noise.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <string>

#include "dichflow/msgs/image.hpp"
#include "dichflow/testing.hpp"
#include "sim/clock.hpp"
#include "sim/drive.hpp"
#include "sim/renderer.hpp"
#include "sim/route.hpp"
#include "sim/world.hpp"

namespace {

const std::string kCorridor = DICHFLOW_SIM_WORLDS_DIR "/corridor.yaml";
using Clock = std::chrono::steady_clock;

class CountImages : public dichflow::Stage {
 public:
  explicit CountImages(std::shared_ptr<long> n) : n_(std::move(n)) {}
  void process(dichflow::ProcessContext& ctx) override {
    if (!ctx.in<dichflow::msgs::Image>("in").image.empty()) ++*n_;
  }

 private:
  std::shared_ptr<long> n_;
};

double run_graph(const std::string& yaml, long frames, const char* label) {
  dichflow::testing::GraphHarness h;
  auto count = std::make_shared<long>(0);
  dichflow::StageSpec s("bench.count_images", "counts images");
  s.sink().input<dichflow::msgs::Image>("in", "images").factory([count] { return std::unique_ptr<dichflow::Stage>(new CountImages(count)); });
  h.engine().add_stage(s);
  auto g = h.engine().load_string(yaml);
  const auto t0 = Clock::now();
  const std::clock_t c0 = std::clock();
  auto r = g.run();
  const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
  const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / static_cast<double>(frames);
  if (!r.ok() || *count != frames) {
    std::fprintf(stderr, "%s: run failed or wrong count (%ld of %ld): %s\n", label, *count, frames, r.error.c_str());
    std::exit(1);
  }
  // Run time includes world loading (texture generation, ~0.1 s), as a user sees it; report both.
  double camera_ms = 0;
  for (auto& st : r.stages)
    if (st.stage == "cam") camera_ms = st.mean_ms;
  std::printf("%-56s %6.1f frames/s  %5.2f ms CPU/frame  (%.2f s incl. world load; produce() mean %.2f ms)\n", label, frames / sec,
              cpu_ms, sec, camera_ms);
  return frames / sec;
}

}  // namespace

int main(int argc, char** argv) {
  const long frames = argc > 1 ? std::atol(argv[1]) : 600;
  std::printf("sim stage throughput, corridor world, 640x480, %ld frames\n", frames);

  {
    using namespace dichflow::sim;
    const auto t0 = Clock::now();
    const std::clock_t c0 = std::clock();
    auto world = std::make_shared<const World>(load_world(kCorridor));
    Renderer cam(world);
    DiffDrive robot({}, *world->start);
    SimClock clock;
    PurePursuit route({{1.5, 0}, {21.5, 0}});
    long n = 0;
    for (; n < frames; ++n) {
      robot.command(route.update(robot.true_pose()));
      robot.step(clock.period());
      clock.tick();
      cv::Mat frame = cam.render(robot.true_pose(), clock.now());
      if (frame.empty()) return 1;
    }
    const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / static_cast<double>(n);
    std::printf("%-56s %6.1f frames/s  %5.2f ms CPU/frame  (%.2f s incl. world load)\n", "sim_core loop (no engine)", n / sec, cpu_ms, sec);
  }

  const std::string world = "resources:\n  w: {type: sim.world, params: {world: '" + kCorridor + "'}}\n";
  const std::string f = std::to_string(frames);
  run_graph("settings: {max_frames_in_flight: 16}\n" + world + "stages:\n  cam: {type: sim.camera, params: {world: w, frames: " + f +
                "}}\n  out: {type: bench.count_images}\nconnections: [cam.image -> out.in]\n",
            frames, "sim.camera -> sink, 16 frames in flight");
  run_graph("settings: {max_frames_in_flight: 1}\n" + world + "stages:\n  cam: {type: sim.camera, params: {world: w, frames: " + f +
                "}}\n  out: {type: bench.count_images}\nconnections: [cam.image -> out.in]\n",
            frames, "sim.camera -> sink, 1 frame in flight");
  run_graph("settings: {max_frames_in_flight: 1}\n" + world + "stages:\n  cam: {type: sim.camera, params: {world: w, frames: " + f +
                "}}\n  route: {type: sim.route_driver, params: {waypoints: '1.5,0; 21.5,0'}}\n"
                "  drive: {type: sim.drive, params: {world: w}}\n  out: {type: bench.count_images}\n"
                "connections: [cam.pose -> route.pose, route.command -> drive.command, cam.image -> out.in]\n",
            frames, "lockstep teach loop (camera, route_driver, drive, sink)");
  return 0;
}
