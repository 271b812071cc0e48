// The offline repeat graph end to end on small simulated records with known ground truth: teach and repeat
// runs are recorded with graphs/sim/teach.yaml (the repeat 8 cm to the side, darker), the ground truth is the
// nearest teach pose of every repeat pose, and graphs/repeat_offline.yaml must pair them.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "dichflow/csv.hpp"
#include "dichflow/engine.hpp"

namespace fs = std::filesystem;

namespace {

// Figures this implementation reaches (measured; measured on this machine, 2026-12-12); a regression fails the test.
constexpr double kMinFraction = 0.9;  // measured 1.0
constexpr double kMaxMae = 2.0;       // measured 1.2 to 1.7 teach images

const std::string kGraphs = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/";

struct PathRow {
  long frame;
  double x, y;
};

// The records of a CSV file after its header, read as the plugins read them (dichflow/csv.hpp).
std::vector<std::vector<std::string>> csv_rows(const fs::path& csv) {
  auto reader = dichflow::csv::Reader::open(csv.string());
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> fields;
  if (!reader.next(fields)) return rows;  // the header
  while (reader.next(fields)) rows.push_back(fields);
  return rows;
}

std::vector<PathRow> read_path(const fs::path& csv) {
  std::vector<PathRow> rows;
  for (const auto& f : csv_rows(csv)) rows.push_back({std::stol(f.at(0)), std::stod(f.at(2)), std::stod(f.at(3))});  // frame,stamp,x,y,theta
  return rows;
}

class OfflineRepeat : public ::testing::Test {
 protected:
  fs::path dir = fs::path(DICHFLOW_BINARY_DIR) / "test-work" / "offline_repeat";
  std::string saved_cache_dir;
  void SetUp() override {
    fs::remove_all(dir);
    fs::create_directories(dir);
    // The teach memories' user cache folder (DICHFLOW_CACHE_DIR/dich) of this test alone, to look into.
    saved_cache_dir = std::getenv("DICHFLOW_CACHE_DIR") ? std::getenv("DICHFLOW_CACHE_DIR") : "";
    ::setenv("DICHFLOW_CACHE_DIR", (dir / "cache").c_str(), 1);
  }
  void TearDown() override {
    ::setenv("DICHFLOW_CACHE_DIR", saved_cache_dir.c_str(), 1);
    if (!HasFailure() && !std::getenv("DICHFLOW_KEEP_TEST_OUTPUT")) fs::remove_all(dir);
  }
  void run(const std::string& graph, std::vector<dichflow::Override> o) {
    dichflow::Engine e;
    auto r = e.load_file(kGraphs + graph, o).run();
    ASSERT_TRUE(r.ok()) << graph << ": " << r.error;
  }
};

TEST_F(OfflineRepeat, PairsASimulatedRepeatRecordWithItsTeachRecord) {
  const std::vector<dichflow::Override> small{{"camera_width", "320"}, {"camera_height", "240"}};
  auto teach = small, repeat = small;
  teach.insert(teach.end(), {{"record", (dir / "teach").string()}, {"route", "1.5,0; 7.5,0"}});
  repeat.insert(repeat.end(), {{"record", (dir / "repeat").string()}, {"route", "1.5,0.08; 7.5,0.08"}, {"light", "0.8"}, {"seed", "7"}});
  run("sim/teach.yaml", teach);
  run("sim/teach.yaml", repeat);

  // Ground truth in the ground-truth tool's format: the teach frame nearest (along x) to every 5th repeat frame.
  const auto t = read_path(dir / "teach-path.csv");
  const auto rp = read_path(dir / "repeat-path.csv");
  ASSERT_GT(t.size(), 500u);
  {
    std::ofstream gt(dir / "gt.csv");
    gt << "teach_frame,repeat_frame,shift_px,image_width\n";
    for (std::size_t i = 20; i < rp.size(); i += 5) {
      auto best = std::min_element(t.begin(), t.end(), [&](auto& a, auto& b) { return std::abs(a.x - rp[i].x) < std::abs(b.x - rp[i].x); });
      gt << best->frame << ',' << rp[i].frame << ",,320\n";
    }
  }
  run("repeat_offline.yaml", {{"teach", (dir / "teach").string()}, {"repeat", (dir / "repeat").string()},
                              {"output", (dir / "out").string()}, {"ground_truth", (dir / "gt.csv").string()},
                              {"teach_memory.cache_dir", (dir / "recomputed").string()}});
  // The teach run left (dich.teach_cache, in the user cache folder) the very cache file the repeat computes from the record: byte for byte.
  auto only_file = [](const fs::path& d) {
    std::vector<fs::path> files;
    for (auto& e : fs::directory_iterator(d)) files.push_back(e.path());
    EXPECT_EQ(files.size(), 1u) << d;
    return files.empty() ? fs::path() : files.front();
  };
  // In the user cache folder, never inside the record (input data of the repeat).
  EXPECT_FALSE(fs::exists(dir / "teach" / "dich-cache"));
  // Both records were made by the teach graph, so the folder holds two caches; the file name says the record.
  const fs::path recomputed = only_file(dir / "recomputed");
  ASSERT_FALSE(recomputed.empty());
  const fs::path taught = dir / "cache" / "dich" / recomputed.filename();
  ASSERT_TRUE(fs::exists(taught)) << "no cache of the teach record from the teach run in " << (dir / "cache" / "dich");
  auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string a = bytes(taught), b = bytes(recomputed);
  EXPECT_GT(a.size(), 50000u);
  EXPECT_TRUE(a == b) << "the cache written while teaching differs from the one computed from the record";
  for (auto f : {"estimates.csv", "evaluation.csv", "similarity_map.png", "shift_map.png", "summary.yaml"})
    EXPECT_TRUE(fs::exists(dir / "out" / f)) << f;
  YAML::Node s = YAML::LoadFile((dir / "out" / "summary.yaml").string());
  const double fraction = s["pairing_fraction"].as<double>();
  const double mae = s["pairing_mae"].as<double>();
  std::cout << "offline repeat, simulated corridor 6 m: pairing within 2 teach images " << fraction << ", MAE " << mae << " images\n";
  EXPECT_GT(s["with_truth"].as<int>(), 100);
  EXPECT_GE(fraction, kMinFraction);
  EXPECT_LE(mae, kMaxMae);

  // Kidnapped robot: the repeat replayed from its frame 250 (2.5 m along), global search. The corridor repeats
  // (floor tiles every 1.2 m, doors every ~4 m), so the search must wait until it is sure rather than lock onto
  // a look-alike place: every image it localizes must be paired right.
  run("repeat_offline.yaml", {{"teach", (dir / "teach").string()}, {"repeat", (dir / "repeat").string()},
                              {"output", (dir / "global").string()}, {"ground_truth", (dir / "gt.csv").string()},
                              {"initial", "global_search"}, {"repeat.start", "250"}});
  int rows = 0, localized = 0, right = 0;
  for (const auto& f : csv_rows(dir / "global" / "evaluation.csv")) {  // repeat_index,teach_index,gt_teach_index,pairing_error,...
    ++rows;
    if (f.at(1) == "nan") continue;
    ++localized;
    if (std::abs(std::stod(f.at(3))) <= 2.0) ++right;
  }
  std::cout << "global search from repeat frame 250: " << localized << " of " << rows << " images localized, " << right
            << " within 2 teach images\n";
  EXPECT_GT(rows, 40);
  EXPECT_GE(localized, rows / 2) << "the search never became sure";
  EXPECT_GE(right, localized * 9 / 10) << "localized at a look-alike place";

  // Issue 13: the graph read the repeat record with verify_crc: false, so damaged frames were analysed as if they
  // were pixels (75 of 105 frames of noise: exit 0, "tracking"). One flipped byte in one frame's pixels (its
  // chunk header intact) must now fail the run, naming the frame.
  {
    const std::size_t chunk = 64 + 320 * 240 * 3;  // raw 320x240 BGR chunks, all of one size
    std::fstream f(dir / "repeat" / "frames.bin", std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(100 * chunk + 64 + 1000));
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x20);
    f.seekp(static_cast<std::streamoff>(100 * chunk + 64 + 1000));
    f.write(&c, 1);
  }
  dichflow::Engine e;
  auto damaged = e.load_file(kGraphs + "repeat_offline.yaml", {{"teach", (dir / "teach").string()}, {"repeat", (dir / "repeat").string()},
                                                                {"output", (dir / "damaged").string()}}).run();
  EXPECT_FALSE(damaged.ok()) << "a damaged repeat frame was used";
  EXPECT_NE(damaged.error.find("frame index 100 fails its CRC check"), std::string::npos) << damaged.error;
}

}  // namespace
