// The DICH stages through the engine: perception subgraph on synthetic video, report outputs, errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <yaml-cpp/yaml.h>

#include <dichflow/msgs/image.hpp>
#include <dichflow/msgs/route.hpp>
#include <dichflow/testing.hpp>

#include "dich/messages.hpp"
#include "dich/synthetic.hpp"
#include "map_columns.hpp"
#include "dichflow/record/record.hpp"

namespace fs = std::filesystem;
using dichflow::msgs::Image;
using dichflow::msgs::LocalizationEstimate;

namespace {

const std::string kPerception = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/dich/perception.yaml";

class DichStages : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("dich_stages_" + std::to_string(::getpid()));
  dich::SyntheticScene scene{320, 240, 4000, 7};
  void SetUp() override {
    fs::create_directories(dir / "teach");
    dich::SyntheticSequence teach(scene, 241, 0, 6);
    for (size_t i = 0; i < teach.size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%06zu.png", i);
      cv::imwrite((dir / "teach" / name).string(), teach.frame(i));
    }
  }
  void TearDown() override { fs::remove_all(dir); }

  std::vector<Image> repeat(size_t frames, int start, int speed, int lateral) {
    dich::SyntheticSequence seq(scene, frames, start, speed, lateral);
    std::vector<Image> out;
    for (size_t i = 0; i < seq.size(); ++i) out.push_back({seq.frame(i), i, i / 30.0});
    return out;
  }

  std::string graph(const std::string& extra_with = "") {
    return "resources:\n  teach_memory:\n    type: dich.teach_memory\n    params: {record: " + (dir / "teach").string() +
           ", tau: 5, width: 160, height: 120}\n"
           "include:\n  - file: " + kPerception + "\n    as: dich\n    with: {tau: 5, width: 160, height: 120, alpha: 8, beta: 8, w_t: 20, w_r: 10" +
           extra_with + "}\n"
           "stages:\n  frames: {type: t.frames}\n  out: {type: t.estimates}\n"
           "  report: {type: dich.report, params: {memory: teach_memory, output: " + (dir / "report").string() + "}}\n"
           "connections:\n  - frames.out -> dich.image\n  - dich.estimate -> out.in\n  - dich.pairing -> report.pairing\n  - dich.shift -> report.shift\n";
  }
};

TEST_F(DichStages, RepeatEqualsTeachPairsOnTheDiagonalWithZeroShift) {
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(241, 0, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  auto r = h.run_string(graph());
  ASSERT_TRUE(r.ok()) << r.error;
  auto est = h.collected<LocalizationEstimate>("out");
  ASSERT_EQ(est.size(), 48u) << "one estimate per difference image: 240 differences / tau 5";
  int on_diagonal = 0;
  for (size_t j = 0; j < est.size(); ++j) {
    EXPECT_EQ(est[j].teach_count, 48);
    if (!est[j].lost && std::abs(est[j].teach_index - static_cast<std::int64_t>(j)) <= 1) ++on_diagonal;
  }
  EXPECT_GE(on_diagonal, 45);
  EXPECT_NEAR(est.back().shift_px, 0.0, 1.0);
  // The report wrote its files.
  EXPECT_TRUE(fs::exists(dir / "report" / "estimates.csv"));
  EXPECT_TRUE(fs::exists(dir / "report" / "similarity_map.png"));
  EXPECT_TRUE(fs::exists(dir / "report" / "shift_map.png"));
  std::ifstream csv(dir / "report" / "estimates.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, 49);
}

// Ground truth given as ranges of right answers (query_index,first_ref_index,last_ref_index, as the corridor
// data): a pairing that overlaps the range is correct with error 0, one outside is off by its distance to the
// nearer end, in teach images. Repeat = teach pairs J k with J k (frames 5k..5k+5, centre 5k+2.5).
TEST_F(DichStages, RangeGroundTruthScoresTheDistanceToTheRange) {
  auto run_with_ranges = [&](int from, int to) {
    const fs::path gt = dir / ("ranges_" + std::to_string(from) + ".csv");
    {
      std::ofstream f(gt);
      f << "query_index,first_ref_index,last_ref_index\n";
      for (int q = 0; q <= 240; ++q) f << q << ',' << std::max(0, q + from) << ',' << q + to << '\n';
    }
    dichflow::testing::GraphHarness h;
    h.source<Image>("t.frames", repeat(241, 0, 6, 0));
    h.sink<LocalizationEstimate>("t.estimates");
    std::string g = graph();
    const std::string out = "output: " + (dir / "report").string();
    g.replace(g.find(out), out.size(), out + ", ground_truth: " + gt.string());
    auto r = h.run_string(g);
    EXPECT_TRUE(r.ok()) << r.error;
    std::map<std::string, double> summary;
    std::ifstream y(dir / "report" / "summary.yaml");
    for (std::string line; std::getline(y, line);) {
      const auto colon = line.find(": ");
      if (line[0] != '#' && colon != std::string::npos) {
        try {
          summary[line.substr(0, colon)] = std::stod(line.substr(colon + 2));
        } catch (const std::exception&) {
        }
      }
    }
    return summary;
  };
  // Truth around the same frames: every pairing overlaps its range.
  auto inside = run_with_ranges(-2, 2);
  EXPECT_EQ(inside["with_truth"], 48);
  EXPECT_GE(inside["pairing_fraction"], 45.0 / 48);
  EXPECT_LE(inside["pairing_mae"], 0.1);
  // Truth 15..20 frames ahead: J k (frames 5k..5k+5, centre 5k+2.5) takes the range of query frame 5k+2,
  // [5k+17, 5k+22], whose first frame is teach J k+2.9: error 2.9 images, none correct.
  auto behind = run_with_ranges(15, 20);
  EXPECT_EQ(behind["with_truth"], 48);
  EXPECT_LE(behind["pairing_fraction"], 3.0 / 48);
  EXPECT_NEAR(behind["pairing_mae"], 2.9, 0.2);
}

// Issue 14: the truth file is read with the shared CSV reader (comment lines, quoted header names) and the
// summary is written with YAML::Emitter: a file name with a quote in it stays valid YAML, read back as given.
TEST_F(DichStages, QuotedGroundTruthAndItsNameSurviveIntoTheSummary) {
  const fs::path gt = dir / "ranges \"quoted\".csv";
  {
    std::ofstream f(gt);
    f << "# ranges of right answers, written by hand\n\"query_index\",first_ref_index,\"last_ref_index\"\n";
    for (int q = 0; q <= 240; ++q) f << q << ',' << std::max(0, q - 2) << ',' << q + 2 << '\n';
  }
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(241, 0, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  std::string g = graph();
  const std::string out = "output: " + (dir / "report").string();
  g.replace(g.find(out), out.size(), out + ", ground_truth: '" + gt.string() + "', svg: true");
  auto r = h.run_string(g);
  ASSERT_TRUE(r.ok()) << r.error;
  for (const char* f : {"similarity_map.png", "similarity_map.svg", "shift_map.png", "shift_map.svg"})
    EXPECT_TRUE(fs::exists(dir / "report" / f)) << f << " (svg: true writes the maps as SVG too)";
  std::ifstream svg(dir / "report" / "similarity_map.svg");
  std::stringstream svg_text;
  svg_text << svg.rdbuf();
  EXPECT_NE(svg_text.str().find(">ground truth</text>"), std::string::npos) << "the legend names the truth";
  YAML::Node summary;
  ASSERT_NO_THROW(summary = YAML::LoadFile((dir / "report" / "summary.yaml").string()));
  EXPECT_EQ(summary["ground_truth"].as<std::string>(), gt.string());
  EXPECT_EQ(summary["pairing_truth"].as<std::string>(), "ranges");
  EXPECT_EQ(summary["with_truth"].as<int>(), 48);
  EXPECT_GE(summary["pairing_fraction"].as<double>(), 45.0 / 48);
}

TEST_F(DichStages, AMissingGroundTruthFileIsAnErrorBeforeTheRun) {
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(31, 0, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  std::string g = graph();
  const std::string out = "output: " + (dir / "report").string();
  g.replace(g.find(out), out.size(), out + ", ground_truth: " + (dir / "no-such-gt.csv").string());
  auto r = h.run_string(g);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error.find("ground truth " + (dir / "no-such-gt.csv").string() + ": no such file"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("configuration"), std::string::npos) << "refused at start-up, not after the run: " << r.error;
  EXPECT_FALSE(fs::exists(dir / "report" / "estimates.csv"));
}

// Issue 13: ground truth that cannot be right was accepted (image_width 0, NaN, reversed ranges, shift_px in
// unknown pixels), and truth matching no repeat image reported "pairing within 2: nan" and exited 0.
TEST_F(DichStages, ImpossibleGroundTruthIsRefusedNamingFileAndLine) {
  auto run_with = [&](const std::string& name, const std::string& csv, size_t frames = 31) {
    const fs::path gt = dir / name;
    std::ofstream(gt) << csv;
    dichflow::testing::GraphHarness h;
    h.source<Image>("t.frames", repeat(frames, 0, 6, 0));
    h.sink<LocalizationEstimate>("t.estimates");
    std::string g = graph();
    const std::string out = "output: " + (dir / "report").string();
    g.replace(g.find(out), out.size(), out + ", ground_truth: " + gt.string());
    auto r = h.run_string(g);
    EXPECT_FALSE(r.ok()) << name << " was accepted";
    return r.error;
  };
  std::string e = run_with("width0.csv", "teach_frame,repeat_frame,shift_px,image_width\n0,0,3,640\n5,5,2,0\n");
  EXPECT_NE(e.find("width0.csv:3: image_width is 0; it must be a width in pixels"), std::string::npos) << e;
  e = run_with("nan.csv", "teach_frame,repeat_frame,shift_px,image_width\n0,0,3,640\nnan,5,2,640\n");
  EXPECT_NE(e.find("nan.csv:3: teach_frame is 'nan', not a finite number"), std::string::npos) << e;
  e = run_with("inf.csv", "teach_frame,repeat_frame,shift_px,image_width\n0,0,inf,640\n");
  EXPECT_NE(e.find("inf.csv:2: shift_px is 'inf', not a finite number"), std::string::npos) << e;
  e = run_with("reversed.csv", "query_index,first_ref_index,last_ref_index\n0,10,4\n");
  EXPECT_NE(e.find("reversed.csv:2: reversed range: first_ref_index 10 > last_ref_index 4"), std::string::npos) << e;
  e = run_with("nowidth.csv", "teach_frame,repeat_frame,shift_px\n0,0,3\n");
  EXPECT_NE(e.find("a shift_px column without image_width"), std::string::npos) << e;
  // Truth of frames this run never reaches (repeat frames 0..30): nothing to evaluate, so the run fails.
  e = run_with("elsewhere.csv", "teach_frame,repeat_frame,shift_px,image_width\n900,900,0,640\n950,950,0,640\n");
  EXPECT_NE(e.find("covers repeat frames 900 to 950, but none of this run's"), std::string::npos) << e;
}

// The teach network's cache: written to the user cache folder when the run ends; a cache that cannot be written is a
// warning, never a failed teach run.
TEST_F(DichStages, TeachCacheIsWrittenAndItsProblemsNeverStopTheTeachRun) {
  auto teach_run = [&](const std::string& record, const std::string& cache_dir) {
    dichflow::testing::GraphHarness h;
    h.source<Image>("t.frames", repeat(31, 0, 6, 0));
    return h.run_string("stages:\n  frames: {type: t.frames}\n  rec: {type: record.writer, params: {path: " + record +
                        "}}\n  cache: {type: dich.teach_cache, params: {record: " + record + ", cache_dir: '" + cache_dir +
                        "', tau: 5, width: 160, height: 120}}\nconnections: [frames.out -> rec.image, rec.recorded -> cache.image]\n");
  };
  const std::string good = (dir / "rec_good").string();
  // The default: the user cache folder (DICHFLOW_CACHE_DIR/dich here), never inside the record.
  const std::string saved_cache_dir = std::getenv("DICHFLOW_CACHE_DIR") ? std::getenv("DICHFLOW_CACHE_DIR") : "";
  ::setenv("DICHFLOW_CACHE_DIR", (dir / "user-cache").c_str(), 1);
  auto r = teach_run(good, "");
  ::setenv("DICHFLOW_CACHE_DIR", saved_cache_dir.c_str(), 1);
  ASSERT_TRUE(r.ok()) << r.error;
  std::size_t caches = 0;
  for (auto& e : fs::directory_iterator(dir / "user-cache" / "dich")) caches += e.path().extension() == ".bin";
  EXPECT_EQ(caches, 1u);
  EXPECT_FALSE(fs::exists(dir / "rec_good" / "dich-cache"));

  const std::string bad = (dir / "rec_bad").string();
  r = teach_run(bad, "/proc/self/no-cache-here");
  EXPECT_TRUE(r.ok()) << "a cache problem must not fail the teach run: " << r.error;
  EXPECT_TRUE(fs::exists(dir / "rec_bad" / "record.yaml"));

  // `record` naming another record than the writer's: the frames do not match it, so no cache is written for it.
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(26, 0, 6, 0));
  r = h.run_string("stages:\n  frames: {type: t.frames}\n  rec: {type: record.writer, params: {path: " + (dir / "rec_other").string() +
                   "}}\n  cache: {type: dich.teach_cache, params: {record: " + good + ", cache_dir: " + (dir / "wrong-cache").string() +
                   ", tau: 5, width: 160, height: 120}}\nconnections: [frames.out -> rec.image, rec.recorded -> cache.image]\n");
  EXPECT_TRUE(r.ok()) << r.error;
  EXPECT_TRUE(fs::is_empty(dir / "wrong-cache")) << "a cache keyed to a record whose frames it was not made from";
}

TEST_F(DichStages, LateralOffsetGivesShiftOfTheRightSign) {
  dichflow::testing::GraphHarness h;
  // lateral +20 camera px: content appears 20 px to the right = 10 J px at 160/320.
  h.source<Image>("t.frames", repeat(241, 0, 6, 20));
  h.sink<LocalizationEstimate>("t.estimates");
  auto r = h.run_string(graph());
  ASSERT_TRUE(r.ok()) << r.error;
  auto est = h.collected<LocalizationEstimate>("out");
  ASSERT_FALSE(est.empty());
  EXPECT_NEAR(est.back().shift_px, 10.0, 1.5);
}

TEST_F(DichStages, GlobalSearchFindsAStartInTheMiddle) {
  dichflow::testing::GraphHarness h;
  // The repeat run starts 100 camera frames (20 teach J's) into the route.
  h.source<Image>("t.frames", repeat(121, 600, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  auto r = h.run_string(graph(", initial: global_search"));
  ASSERT_TRUE(r.ok()) << r.error;
  auto est = h.collected<LocalizationEstimate>("out");
  ASSERT_EQ(est.size(), 24u);
  const auto& last = est.back();
  EXPECT_FALSE(last.lost);
  EXPECT_NEAR(static_cast<double>(last.teach_index), 20.0 + 23.0, 2.0);
  // The first two J's are the search's guesses (no place may be confirmed on fewer than 3 images): they carry a
  // teach index for the report, but the steering must see them as lost.
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_TRUE(est[k].lost) << "a guess of the global search was handed to the steering as a pose, J " << k;
    EXPECT_GE(est[k].teach_index, 0) << k;
  }
  EXPECT_FALSE(est[2].lost);
}

TEST_F(DichStages, DifferenceViewShadesChangesDarker) {
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(31, 0, 6, 0));
  h.sink<Image>("t.images");
  auto r = h.run_string("stages:\n  frames: {type: t.frames}\n  diff: {type: dich.difference_image, params: {tau: 5, width: 160, height: 120}}\n"
                        "  view: {type: dich.difference_view, params: {scale: 2}}\n  out: {type: t.images}\n"
                        "connections: [frames.out -> diff.image, diff.difference -> view.difference, view.image -> out.in]\n");
  ASSERT_TRUE(r.ok()) << r.error;
  auto imgs = h.collected<Image>("out");
  ASSERT_EQ(imgs.size(), 6u);
  const cv::Mat& v = imgs.back().image;
  EXPECT_EQ(v.cols, 320);
  EXPECT_EQ(v.rows, 240);
  EXPECT_EQ(v.type(), CV_8UC1);
  double lo = 0, hi = 0;
  cv::minMaxLoc(v, &lo, &hi);
  EXPECT_EQ(hi, 255.0) << "no change is white";
  EXPECT_EQ(lo, 0.0) << "the most changed pixel is black";
  EXPECT_EQ(imgs.back().frame, 30u) << "frame = the J's last camera frame";
}

// Issue 11, "contrast 0.8": dich.difference_image with the teach memory matches a faded repeat's contrast to the
// teach's; a repeat of the teach's contrast, contrast_match: false, and preset: thesis leave the frames as they are.
TEST_F(DichStages, ContrastMatchRestoresAFadedRepeatAndPresetThesisTurnsItOff) {
  const std::vector<Image> plain = repeat(61, 0, 6, 0);  // the teach's own frames
  std::vector<Image> faded;
  for (const Image& im : plain) {  // Eq. 5.1 at c = 0.8, per channel
    const cv::Scalar m = cv::mean(im.image);
    cv::Mat f;
    im.image.convertTo(f, CV_32FC3, 0.2);
    f += cv::Scalar(0.8 * m[0], 0.8 * m[1], 0.8 * m[2]);
    Image out = im;
    out.image = cv::Mat();  // a buffer of its own (the copy shares plain's)
    f.convertTo(out.image, CV_8UC3);
    faded.push_back(out);
  }
  auto js = [&](const std::vector<Image>& frames, const std::string& params) {
    dichflow::testing::GraphHarness h;
    h.source<Image>("t.frames", frames);
    h.sink<dich::msg::Difference>("t.differences");
    auto r = h.run_string("resources:\n  teach_memory:\n    type: dich.teach_memory\n    params: {record: " + (dir / "teach").string() +
                          ", tau: 5, width: 160, height: 120}\n"
                          "stages:\n  frames: {type: t.frames}\n"
                          "  diff: {type: dich.difference_image, params: {tau: 5, width: 160, height: 120, memory: teach_memory" + params + "}}\n"
                          "  out: {type: t.differences}\n"
                          "connections: [frames.out -> diff.image, diff.difference -> out.in]\n");
    EXPECT_TRUE(r.ok()) << r.error;
    std::vector<cv::Mat> out;
    for (auto& d : h.collected<dich::msg::Difference>("out")) out.push_back(d.j.image);
    EXPECT_EQ(out.size(), 12u);
    return out;
  };
  auto distance = [](const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b) {
    double d = 0;
    for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) d += cv::norm(a[k], b[k], cv::NORM_L1);
    return d;
  };
  const auto teach = js(plain, ", contrast_match: false");
  EXPECT_EQ(distance(js(plain, ", contrast_match: true"), teach), 0.0) << "the teach's own contrast: bit-identical";
  const auto off = js(faded, ", contrast_match: false"), on = js(faded, ", contrast_match: true");
  EXPECT_EQ(distance(js(faded, ", contrast_match: true, preset: thesis"), off), 0.0) << "preset: thesis differences the frames as they are";
  EXPECT_LT(distance(on, teach), 0.5 * distance(off, teach)) << "matched " << distance(on, teach) << ", unmatched " << distance(off, teach);
}

TEST_F(DichStages, MismatchedDifferenceParametersAreRefused) {
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(30, 0, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  std::string g = graph();
  g.replace(g.find("with: {tau: 5"), 13, "with: {tau: 4");
  // Caught when the graph is loaded (the difference stage names the teach memory), not on the first frames.
  try {
    h.run_string(g);
    ADD_FAILURE() << "a graph whose difference parameters differ from the teach memory's loaded";
  } catch (const dichflow::GraphError& e) {
    const std::string text = e.diagnostics().str();
    EXPECT_NE(text.find("stage 'dich/difference' (dich.difference_image): parameter 'tau' is 4, but resource 'teach_memory' (dich.teach_memory)"),
              std::string::npos) << text;
    EXPECT_NE(text.find("add --set teach_memory.tau=4 (or --set dich/difference.tau=5)"), std::string::npos) << text;
  }
  // A difference stage that does not name the memory is still refused, by the pairing on its first image.
  dichflow::testing::GraphHarness h2;
  h2.source<Image>("t.frames", repeat(30, 0, 6, 0));
  h2.sink<LocalizationEstimate>("t.estimates");
  auto r = h2.run_string(g, {{"dich/difference.memory", ""}});
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error.find("give dich.difference_image and dich.teach_memory the same parameters"), std::string::npos) << r.error;
}

TEST_F(DichStages, MissingTeachRecordNamesIt) {
  dichflow::testing::GraphHarness h;
  h.source<Image>("t.frames", repeat(10, 0, 6, 0));
  h.sink<LocalizationEstimate>("t.estimates");
  std::string g = graph();
  g.replace(g.find((dir / "teach").string()), (dir / "teach").string().size(), (dir / "nope").string());
  auto r = h.run_string(g);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error.find("resource 'teach_memory' (dich.teach_memory) failed to load: teach record " + (dir / "nope").string() + " does not exist"),
            std::string::npos) << r.error;
}

// The real corridor data through the engine (graphs/corridor/localize.yaml): the fraction of query difference
// images whose paired teach image shows the same place (ground-truth ranges). Best single-image method: 0.901.
TEST(CorridorGraph, BeatsTheBestSingleImageMethod) {
  const fs::path data = fs::path(DICHFLOW_SHARED_DATA_DIR) / "corridor";
  if (!fs::exists(data / "ground_truth.csv")) GTEST_SKIP() << "corridor data not found at " << data << " (../shared/data is absent)";
  const fs::path out = fs::temp_directory_path() / ("dich_corridor_" + std::to_string(::getpid()));
  auto fraction = [&](const std::string& initial, const std::string& key = "pairing_fraction") {
    dichflow::Engine e;
    auto r = e.load_file(std::string(DICHFLOW_SOURCE_DIR) + "/graphs/corridor/localize.yaml",
                         {{"data", data.string()}, {"output", (out / initial).string()}, {"initial", initial}})
                 .run();
    EXPECT_TRUE(r.ok()) << r.error;
    std::ifstream in(out / initial / "summary.yaml");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind(key + ": ", 0) == 0) return std::stod(line.substr(key.size() + 2));
    ADD_FAILURE() << "no " << key << " in " << (out / initial / "summary.yaml");
    return 0.0;
  };
  const double start = fraction("start_of_route");
  const double global = fraction("global_search");
  std::cout << "corridor through the engine: start of route " << start << ", global search " << global << "\n";
  EXPECT_GT(start, 0.901);   // measured 1.0 (110 of 110 difference images)
  EXPECT_GE(global, 0.95);   // measured 1.0 since the appearance joined the search (0.882 before)
  // Issue 11's count: all 111 query frames, query 0 (no difference image yet) wrong. Measured 110/111 = 0.991 in
  // both modes; with start of route it is 0.991 at every neighbouring beta, w_r and w_t of the preset
  // (scripts/corridor-robustness.sh), so it is held here at the 0.99; global search at its 0.95.
  EXPECT_GE(fraction("start_of_route", "query_fraction"), 0.99);
  const double global_queries = fraction("global_search", "query_fraction");
  EXPECT_GE(global_queries, 0.95);
  fs::remove_all(out);
}

TEST(DichInspect, EveryParameterHasADoc) {
  dichflow::Engine e;
  e.load_search_path();
  for (auto type : {"dich.difference_image", "dich.arois", "dich.pairing", "dich.shift", "dich.report"}) {
    const auto* s = e.find_stage(type);
    ASSERT_NE(s, nullptr) << type;
    for (auto& p : s->params()) EXPECT_FALSE(p.doc.empty()) << type << "." << p.name;
  }
  const auto* m = e.find_resource("dich.teach_memory");
  ASSERT_NE(m, nullptr);
  EXPECT_NE(m->find_param("tau"), nullptr);
  std::string text = dichflow::describe_stage(*e.find_stage("dich.pairing"), false);
  EXPECT_NE(text.find("w_t (int)  default: 50"), std::string::npos) << text;
  EXPECT_NE(text.find("lambda (double)  default: 0.98"), std::string::npos) << text;
}

}  // namespace

// Videos straight in (issue 15): graphs/repeat_offline.yaml from two MJPG AVI files written here with OpenCV's
// VideoWriter gives the same estimates as from the same videos imported as records (graphs/tools/import_video.yaml:
// colour frames, converted to luminance by DICH). Read directly, a video is decoded straight to luminance (the
// JPEG's Y), which differs from the luminance of the decoded colour only where a colour channel clipped.
TEST(OfflineRepeatFromVideos, SameEstimatesAsFromImportedRecords) {
#ifndef DICHFLOW_HAVE_SIM_PLUGIN
  GTEST_SKIP() << "the sim plugin is not part of this build (DICHFLOW_PLUGIN_FILTER): no footage to write the videos from";
#endif
  const fs::path dir = fs::temp_directory_path() / ("dich_videos_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Real-looking footage with a real lateral offset: the simulated corridor (graphs/sim/teach.yaml), 320x240, a teach
  // drive of 3 m and a repeat 10 cm to the side at 80 % light; their frames written as MJPG AVI by OpenCV.
  const std::string sim = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/sim/teach.yaml";
  auto simulate = [&](const std::string& name, const std::string& route, const std::string& light, const std::string& seed) {
    dichflow::Engine e;
    auto r = e.load_file(sim, {{"record", (dir / ("sim-" + name)).string()}, {"route", route}, {"light", light}, {"seed", seed},
                               {"camera_width", "320"}, {"camera_height", "240"}})
                 .run();
    ASSERT_TRUE(r.ok()) << r.error;
    auto rec = dichflow::record::Reader::open((dir / ("sim-" + name)).string());
    cv::VideoWriter w((dir / (name + ".avi")).string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, cv::Size(320, 240), true);
    ASSERT_TRUE(w.isOpened()) << "OpenCV cannot write MJPG AVI here";
    cv::Mat f;
    for (size_t i = 0; i < rec.size(); ++i) {
      rec.frame(i, f);
      w.write(f);
    }
  };
  simulate("teach", "1.5,0; 5,0", "1.0", "1");
  simulate("repeat", "1.5,0.1; 4.5,0.1", "0.8", "5");
  const std::string tools = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/tools/import_video.yaml";
  const std::string offline = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml";
  for (const char* name : {"teach", "repeat"}) {
    dichflow::Engine e;
    auto r = e.load_file(tools, {{"input", (dir / (std::string(name) + ".avi")).string()}, {"output", (dir / name).string()}}).run();
    ASSERT_TRUE(r.ok()) << r.error;
  }
  struct Row {
    std::string pairing;  // repeat_index, status, teach_index
    double shift = 0;
    std::string shift_valid;
  };
  // The video teach's cache goes to the folder given (the records' into the record, as always).
  auto run = [&](const std::string& teach, const std::string& repeat, const std::string& out, const std::string& cache_dir) {
    dichflow::Engine e;
    auto r = e.load_file(offline, {{"teach", teach}, {"repeat", repeat}, {"output", (dir / out).string()}, {"teach_cache_dir", cache_dir}}).run();
    EXPECT_TRUE(r.ok()) << r.error;
    std::vector<Row> rows;
    std::ifstream csv(dir / out / "estimates.csv");
    std::string line;
    std::getline(csv, line);
    auto split = [](const std::string& text) {
      std::vector<std::string> f;
      std::stringstream ss(text);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      if (!text.empty() && text.back() == ',') f.emplace_back();
      return f;
    };
    const auto cols = split(line);
    std::map<std::string, size_t> at;
    for (size_t i = 0; i < cols.size(); ++i) at[cols[i]] = i;
    for (const char* c : {"repeat_index", "status", "teach_index", "shift_px", "shift_valid"})
      if (!at.count(c)) ADD_FAILURE() << "estimates.csv has no column " << c;
    while (std::getline(csv, line)) {
      const auto f = split(line);
      rows.push_back({f.at(at["repeat_index"]) + " " + f.at(at["status"]) + " teach " + f.at(at["teach_index"]),
                      std::stod(f.at(at["shift_px"])), f.at(at["shift_valid"])});
    }
    return rows;
  };
  auto expect_same = [](const std::vector<Row>& a, const std::vector<Row>& b, const char* what) {
    ASSERT_EQ(a.size(), b.size()) << what;
    double worst = 0, sum = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].pairing, b[i].pairing) << what << ", row " << i;
      EXPECT_EQ(a[i].shift_valid, b[i].shift_valid) << what << ", row " << i;
      const double d = std::abs(a[i].shift - b[i].shift);
      worst = std::max(worst, d);
      sum += d;
    }
    // The shift is interpolated to a fraction of a J pixel, which the few clipped pixels move a little: measured
    // 0.011 px on average, 0.06 at worst (the evaluation counts a shift within 4 px as right).
    std::cout << what << ": shifts differ by " << sum / static_cast<double>(a.size()) << " J px on average, " << worst << " at worst\n";
    EXPECT_LE(worst, 0.25) << what;
    EXPECT_LE(sum / static_cast<double>(a.size()), 0.02) << what;
  };
  const std::string video_cache = (dir / "video-cache").string();
  const auto from_records = run((dir / "teach").string(), (dir / "repeat").string(), "from-records", "");
  const auto from_videos = run((dir / "teach.avi").string(), (dir / "repeat.avi").string(), "from-videos", video_cache);
  ASSERT_GE(from_records.size(), 50u) << "about 300 repeat frames / tau 5";
  expect_same(from_videos, from_records, "videos against imported records");
  // The video teach got its cache (keyed by the video) in the folder given; a second run reads it and agrees.
  size_t caches = 0;
  for (const auto& f : fs::directory_iterator(video_cache)) caches += f.path().extension() == ".bin";
  EXPECT_EQ(caches, 1u);
  expect_same(run((dir / "teach.avi").string(), (dir / "repeat.avi").string(), "from-videos-warm", video_cache), from_videos,
              "warm cache against cold");
  // The pairing tracks the repeat, so the equality above compares real estimates, not two runs that both lost the route.
  int tracked = 0;
  for (const auto& r : from_videos) tracked += r.pairing.find(" tracking ") != std::string::npos;
  EXPECT_GE(tracked, static_cast<int>(from_videos.size()) * 2 / 3) << "of " << from_videos.size();
  fs::remove_all(dir);
}

// dich.report's map columns stay bounded in a long run (issue 15): 10 000 repeat images into a store of 64
// columns keep at most 64, each the weighted mean of the images it stands for, evenly spaced over the whole run.
TEST(ReportMapColumns, ALongRunIsMergedNotDropped) {
  dich::stages::MapColumns store(64), moving(64);
  for (int j = 0; j < 10000; ++j) {
    const float v[3] = {static_cast<float>(j), static_cast<float>(j), static_cast<float>(j)};
    store.add(j, 0, v, 3);
    moving.add(j, j / 2, v, 3);  // a window that moves with j, as the pairing's does
  }
  const auto& cols = store.columns();
  ASSERT_LE(cols.size(), 64u);
  ASSERT_GE(cols.size(), 32u);
  EXPECT_EQ(store.images_per_column(), 256u);  // 10 000 / 64 rounded up to a power of two
  std::size_t images = 0;
  for (size_t i = 0; i < cols.size(); ++i) {
    images += cols[i].images;
    EXPECT_DOUBLE_EQ(cols[i].first_x, 256.0 * static_cast<double>(i)) << "column " << i;
    EXPECT_DOUBLE_EQ(store.centre(cols[i]), 256.0 * static_cast<double>(i) + 127.5);
    // Every value = the mean of the j's of the images it stands for.
    const double mean_j = cols[i].first_x + (static_cast<double>(cols[i].images) - 1) / 2;
    ASSERT_EQ(cols[i].values.size(), 3u);
    for (float v : cols[i].values) EXPECT_NEAR(v, mean_j, 1e-3 * mean_j + 1e-3) << "column " << i;
  }
  // The moving window's merged columns span the rows of all their images.
  for (const auto& c : moving.columns()) {
    EXPECT_DOUBLE_EQ(c.first_y, std::floor(c.first_x / 2));
    EXPECT_DOUBLE_EQ(c.first_y + static_cast<double>(c.values.size()), std::floor((c.first_x + static_cast<double>(c.images) - 1) / 2) + 3);
  }
  EXPECT_EQ(images, 10000u) << "every image is in some column";
  dich::stages::MapColumns unbounded(0);
  for (int j = 0; j < 3000; ++j) unbounded.add(j, 0, nullptr, 0);
  EXPECT_EQ(unbounded.columns().size(), 3000u);
}
