// Size, write and decode speed of frames.bin for 640x480 colour frames, per storage kind and content.
//   record_decode_bench [frames=300] [passes=4]
// Content: the shared dashcam video's frames scaled to 640x480 (a real camera: sensor noise, codec
// artefacts, motion), the shared corridor images upscaled to 640x480 (smooth, like a defocused webcam), the
// same plus Gaussian sensor noise (sigma 3), and uniform noise (incompressible worst case). Without the
// shared data the dashcam row is left out and a synthetic gradient scene stands in for the corridor images.
// write/s is frames stored per second (compression and the page-cache write included; 30 fps needs 30), write
// cpu the process CPU time per stored frame (user + system: what a teach run spends beside the camera).
#include <chrono>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dichflow/record/record.hpp"

using namespace dichflow::record;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

static double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

static std::vector<cv::Mat> scene_frames(int count, double noise_sigma, bool uniform_noise) {
  std::vector<cv::Mat> base;
  const std::string dir = std::string(DICHFLOW_SHARED_DATA_DIR) + "/corridor/ref";
  for (int i = 0; i < 111 && fs::is_directory(dir); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/%07d.jpg", i);
    cv::Mat image = cv::imread(dir + name, cv::IMREAD_COLOR);
    if (image.empty()) break;
    cv::resize(image, image, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
    base.push_back(image);
  }
  if (base.empty()) {
    for (int i = 0; i < 16; ++i) {
      cv::Mat image(480, 640, CV_8UC3);
      for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x)
          image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>((x + 8 * i) / 3), static_cast<uchar>(y / 2),
                                                static_cast<uchar>((x * y / 97 + i) % 256));
      base.push_back(image);
    }
  }
  std::vector<cv::Mat> frames;
  cv::RNG rng(12345);
  for (int i = 0; i < count; ++i) {
    cv::Mat frame;
    if (uniform_noise) {
      frame.create(480, 640, CV_8UC3);
      rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
    } else {
      frame = base[static_cast<std::size_t>(i) % base.size()].clone();
      if (noise_sigma > 0) {
        cv::Mat noise(frame.size(), CV_16SC3);
        rng.fill(noise, cv::RNG::NORMAL, 0, noise_sigma);
        cv::Mat sum;
        frame.convertTo(sum, CV_16SC3);
        sum += noise;
        sum.convertTo(frame, CV_8UC3);
      }
    }
    frames.push_back(frame);
  }
  return frames;
}

static std::vector<cv::Mat> dashcam_frames(int count) {
  std::vector<cv::Mat> frames;
  cv::VideoCapture video(std::string(DICHFLOW_SHARED_DATA_DIR) + "/dashcam/solidWhiteRight.mp4");
  cv::Mat frame;
  while (static_cast<int>(frames.size()) < count && video.read(frame)) {
    cv::resize(frame, frame, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    frames.push_back(frame.clone());
  }
  // The clip has 221 frames: more are asked for, it is played again from the start.
  for (std::size_t i = 0; !frames.empty() && static_cast<int>(frames.size()) < count; ++i) frames.push_back(frames[i]);
  return frames;
}

int main(int argc, char** argv) {
  const int count = argc > 1 ? std::atoi(argv[1]) : 300;
  const int passes = argc > 2 ? std::atoi(argv[2]) : 4;
  const fs::path root = fs::temp_directory_path() / ("dichflow-record-bench-" + std::to_string(::getpid()));
  fs::create_directories(root);
  std::printf("decode benchmark: %d frames 640x480 CV_8UC3, %d passes (%d decodes), hardware threads %u\n", count,
              passes, count * passes, std::thread::hardware_concurrency());
  std::printf("%-16s %-12s %9s %9s %12s %9s %10s %10s %10s\n", "content", "storage", "MB/frame", "write/s", "write cpu ms",
              "ratio", "ms/frame", "noCRC ms", "2thr fps");
  struct Content {
    const char* name;
    double sigma;
    bool uniform;
    bool dashcam = false;
  };
  struct Storage {
    const char* name;
    FrameStorage kind;
    int level;
  };
  for (const Content& content : {Content{"dashcam", 0, false, true}, Content{"corridor", 0, false},
                                 Content{"corridor+noise3", 3, false}, Content{"uniform noise", 0, true}}) {
    const auto frames = content.dashcam ? dashcam_frames(count) : scene_frames(count, content.sigma, content.uniform);
    if (frames.empty()) {
      std::printf("%-16s (skipped: not in the shared data)\n", content.name);
      continue;
    }
    for (const Storage& storage : {Storage{"raw", FrameStorage::ChunksRaw, 0}, Storage{"zstd 1", FrameStorage::ChunksZstd, 1},
                                   Storage{"zstd 3", FrameStorage::ChunksZstd, 3}, Storage{"zstd -3", FrameStorage::ChunksZstd, -3}}) {
      const fs::path dir = root / "rec";
      WriterOptions options;
      options.overwrite = true;
      Metadata meta;
      meta.frames_storage = storage.kind;
      meta.compression_level = storage.level;
      fs::remove_all(dir);  // before the clocks: freeing the previous record's pages is not this writer's cost
      auto t0 = Clock::now();
      const std::clock_t cpu0 = std::clock();
      {
        Writer writer = Writer::create(dir.string(), meta, options);
        for (const auto& frame : frames) writer.append(frame, FrameRow{});
        writer.close();
      }
      const double write_s = seconds_since(t0);
      const double write_cpu_ms = 1e3 * static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC / count;
      const double bytes = static_cast<double>(fs::file_size(dir / "frames.bin"));
      const double raw_bytes = 640.0 * 480 * 3 * count;

      auto run = [&](bool crc, int threads) {
        OpenOptions open_options;
        open_options.verify_crc = crc;
        const Reader reader = Reader::open(dir.string(), open_options);
        // Warm the page cache once, as a replayed benchmark would after the first pass.
        cv::Mat scratch;
        for (std::size_t i = 0; i < reader.size(); ++i) reader.frame(i, scratch);
        const auto start = Clock::now();
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t) {
          pool.emplace_back([&, t] {
            cv::Mat out;
            for (int p = 0; p < passes; ++p)
              for (std::size_t i = static_cast<std::size_t>(t); i < reader.size(); i += static_cast<std::size_t>(threads))
                reader.frame(i, out);
          });
        }
        for (auto& th : pool) th.join();
        return seconds_since(start) / (static_cast<double>(count) * passes);
      };
      const double ms = run(true, 1) * 1e3;
      const double ms_nocrc = run(false, 1) * 1e3;
      const double fps2 = 1.0 / run(true, 2);
      std::printf("%-16s %-12s %9.3f %9.0f %12.2f %9.2f %10.3f %10.3f %10.0f\n", content.name, storage.name,
                  bytes / count / 1e6, count / write_s, write_cpu_ms, raw_bytes / bytes, ms, ms_nocrc, fps2);
      std::fflush(stdout);
    }
  }
  fs::remove_all(root);
  return 0;
}
