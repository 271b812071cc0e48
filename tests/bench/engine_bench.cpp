// Engine benchmark: per-hop overhead and parallel speed-up, printed as figures (not a pass/fail test).
//   build/bin/engine_bench [frames=20000]
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "dichflow/engine.hpp"

namespace {

double run_seconds(dichflow::Engine& e, const std::string& yaml, std::uint64_t* frames = nullptr, double* p50_latency = nullptr) {
  auto g = e.load_string(yaml);
  dichflow::RunOptions o;
  o.collect_stats = p50_latency != nullptr;
  auto t0 = std::chrono::steady_clock::now();
  auto r = g.run(o);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!r.ok()) {
    std::fprintf(stderr, "run failed: %s\n", r.error.c_str());
    std::exit(1);
  }
  if (frames) *frames = r.frames;
  if (p50_latency && !r.latencies.empty()) *p50_latency = r.latencies.front().p50_ms;
  return s;
}

std::string chain(int hops, long frames, int in_flight) {
  std::string y = "settings: {max_frames_in_flight: " + std::to_string(in_flight) + "}\nstages:\n  c: {type: test.counter, params: {count: " +
                  std::to_string(frames) + "}}\n";
  for (int i = 0; i < hops; ++i) y += "  w" + std::to_string(i) + ": {type: test.work}\n";
  y += "  k: {type: test.expect_count, params: {count: " + std::to_string(frames) + "}}\nconnections:\n";
  std::string prev = "c.value";
  for (int i = 0; i < hops; ++i) {
    y += "  - " + prev + " -> w" + std::to_string(i) + ".value\n";
    prev = "w" + std::to_string(i) + ".value";
  }
  y += "  - " + prev + " -> k.in\n";
  return y;
}

std::string worker(const std::string& type, long frames, int busy_us, int copies) {
  std::string y = "stages:\n  c: {type: test.counter, params: {count: " + std::to_string(frames) + "}}\n";
  std::string prev = "c.value";
  std::string conns;
  for (int i = 0; i < copies; ++i) {
    y += "  w" + std::to_string(i) + ": {type: " + type + ", params: {busy: " + std::to_string(busy_us / copies) + "}}\n";
    conns += "  - " + prev + " -> w" + std::to_string(i) + ".value\n";
    prev = "w" + std::to_string(i) + ".value";
  }
  y += "  k: {type: test.expect_count, params: {count: " + std::to_string(frames) + "}}\nconnections:\n" + conns + "  - " + prev + " -> k.in\n";
  return y;
}

}  // namespace

int main(int argc, char** argv) {
  const long frames = argc > 1 ? std::stol(argv[1]) : 20000;
  dichflow::Engine e;
  std::printf("dichflow engine benchmark — %u hardware threads\n\n", std::thread::hardware_concurrency());

  // Per-hop overhead: the cost a pass-through stage adds per frame, from the difference between a chain of
  // 17 stages and a chain of 1, in throughput mode (16 frames in flight) and latency mode (1 in flight).
  for (int in_flight : {16, 1}) {
    run_seconds(e, chain(1, 2000, in_flight));  // warm up
    double best = 1e9;
    for (int rep = 0; rep < 3; ++rep) {
      double t1 = run_seconds(e, chain(1, frames, in_flight));
      double t17 = run_seconds(e, chain(17, frames, in_flight));
      best = std::min(best, (t17 - t1) / (16.0 * frames) * 1e6);
    }
    std::printf("per-hop overhead, %2d frame(s) in flight: %.2f us per message hop (best of 3; %ld frames, 17 vs 1 stages)\n", in_flight,
                best, frames);
  }

  // Parallel speed-up on CPU-bound work of 2 ms per frame.
  const long work_frames = 1000;
  const int busy = 2000;
  double serial = run_seconds(e, worker("test.work", work_frames, busy, 1));
  double parallel = run_seconds(e, worker("test.work_parallel", work_frames, busy, 1));
  double pipeline = run_seconds(e, worker("test.work", work_frames, busy, 2));
  std::printf("\nCPU-bound stage, %d us per frame, %ld frames:\n", busy, work_frames);
  std::printf("  one serial stage:                     %7.1f frames/s\n", work_frames / serial);
  std::printf("  one concurrent stage (2 frames at once): %7.1f frames/s  = %.2fx\n", work_frames / parallel, serial / parallel);
  std::printf("  two serial stages, half the work each (pipeline): %7.1f frames/s  = %.2fx\n", work_frames / pipeline, serial / pipeline);
  return 0;
}
