// graphs/tools/derive_repeat.yaml end to end on real camera content (the dashcam drive in ../shared/data;
// skipped with a message when it is absent): every generated repeat frame is checked against the video frame
// its ground truth names, cropped and downscaled here independently of extremis_core, and against the teach
// frame it claims, moved by the claimed shift (which fixes the sign: + = repeat content to the right). Then DICH
// (graphs/repeat_offline.yaml) must see a constant shift with the sign and size the truth gives.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "dichflow/csv.hpp"
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "dichflow/record/record.hpp"
#include "dichflow/testing.hpp"

namespace fs = std::filesystem;
using dichflow::testing::GraphHarness;
using dichflow::testing::TempDir;

namespace {

const std::string kDashcam = std::string(DICHFLOW_SHARED_DATA_DIR) + "/dashcam/solidWhiteRight.mp4";
const std::string kDerive = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/tools/derive_repeat.yaml";

struct TruthRow {
  double teach_frame;
  long repeat_frame;
  int shift_px, image_width;
  long source_frame;
  double speed;
};

// A CSV file's records, header first, read as the plugins read them (dichflow/csv.hpp).
std::vector<std::vector<std::string>> csv_records(const fs::path& file) {
  auto reader = dichflow::csv::Reader::open(file.string());
  std::vector<std::vector<std::string>> records;
  for (std::vector<std::string> f; reader.next(f);) records.push_back(f);
  EXPECT_FALSE(records.empty()) << file;
  return records;
}

std::vector<TruthRow> read_truth(const std::string& file) {
  const auto records = csv_records(file);
  if (records.empty()) return {};
  EXPECT_EQ(dichflow::csv::join(records[0]).rfind("teach_frame,repeat_frame,shift_px,image_width", 0), 0u) << dichflow::csv::join(records[0]);
  std::vector<TruthRow> rows;
  for (std::size_t i = 1; i < records.size(); ++i) {
    const auto& f = records[i];
    if (f.size() < 6) continue;
    rows.push_back({std::stod(f[0]), std::stol(f[1]), std::stoi(f[2]), std::stoi(f[3]), std::stol(f[4]), std::stod(f[5])});
  }
  return rows;
}

// The documented geometry for a 960x540 source, crop 0.75, downscale 2: a 720x540 window at x0 = 120 - 2 s,
// area-averaged to 360x270.
cv::Mat expected_view(const cv::Mat& video_frame, int shift) {
  cv::Mat out;
  cv::resize(video_frame(cv::Rect(120 - 2 * shift, 0, 720, 540)), out, cv::Size(360, 270), 0, 0, cv::INTER_AREA);
  return out;
}

std::map<long, cv::Mat> decode(const std::set<long>& wanted) {
  std::map<long, cv::Mat> frames;
  cv::VideoCapture video(kDashcam);
  cv::Mat f;
  for (long i = 0; !wanted.empty() && i <= *wanted.rbegin() && video.read(f); ++i)
    if (wanted.count(i)) frames[i] = f.clone();
  return frames;
}

double summary_value(const fs::path& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ": ", 0) == 0) return std::stod(line.substr(key.size() + 2));
  ADD_FAILURE() << "no " << key << " in " << file;
  return NAN;
}

class DeriveDashcam : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kDashcam)) GTEST_SKIP() << kDashcam << " not found (the shared data set): derived-repeat tests skipped";
  }
  dichflow::RunResult derive(const fs::path& out, std::vector<dichflow::Override> extra) {
    std::vector<dichflow::Override> o = {{"source", kDashcam}, {"output", out.string()}, {"downscale", "2"}, {"crop", "0.75"}};
    o.insert(o.end(), extra.begin(), extra.end());
    GraphHarness h;
    return h.run_file(kDerive, o);
  }
};

TEST_F(DeriveDashcam, EveryRepeatFrameIsTheVideoFrameAndShiftItsTruthNames) {
  TempDir tmp("derive_dashcam");
  const fs::path out = tmp.path() / "pair";
  // A ramp from half to double speed with a weaving window, no sensor noise: every pixel is predictable.
  auto r = derive(out, {{"speed", "0.5..2:24,2"}, {"weave_amplitude", "14"}, {"weave_period", "40"}, {"noise", "0"}});
  ASSERT_TRUE(r.ok()) << r.error;
  const auto truth = read_truth((out / "gt.csv").string());
  const auto teach = dichflow::record::Reader::open((out / "teach").string());
  const auto repeat = dichflow::record::Reader::open((out / "repeat").string());
  ASSERT_EQ(teach.size(), 111u);  // 221 video frames, every 2nd
  ASSERT_EQ(repeat.size(), truth.size());
  ASSERT_GT(truth.size(), 40u);

  std::set<long> wanted;
  for (const auto& t : truth) wanted.insert(t.source_frame);
  for (std::size_t k = 0; k < teach.size(); ++k) wanted.insert(2 * static_cast<long>(k));
  const auto video = decode(wanted);

  int exact_teach_matches = 0, fractional = 0, shifted = 0;
  std::set<int> signs;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const TruthRow& t = truth[i];
    SCOPED_TRACE("repeat frame " + std::to_string(t.repeat_frame));
    ASSERT_EQ(t.repeat_frame, static_cast<long>(i));
    ASSERT_EQ(repeat.row(i).frame_number, t.repeat_frame);  // camera frames of the repeat record = truth's repeat_frame
    ASSERT_EQ(t.image_width, 360);
    EXPECT_DOUBLE_EQ(t.teach_frame, t.source_frame / 2.0);
    EXPECT_EQ(t.shift_px, static_cast<int>(std::lround(14 * std::sin(2 * M_PI * t.repeat_frame / 40.0))));
    const cv::Mat rep = repeat.frame(i);
    ASSERT_EQ(rep.size(), cv::Size(360, 270));
    ASSERT_TRUE(video.count(t.source_frame));
    EXPECT_EQ(cv::norm(rep, expected_view(video.at(t.source_frame), t.shift_px), cv::NORM_INF), 0.0);
    if (t.shift_px != 0) signs.insert(t.shift_px > 0 ? 1 : -1);
    if (t.teach_frame != std::floor(t.teach_frame)) {
      ++fractional;
      continue;
    }
    // The teach frame the truth names, moved right by shift_px, is the repeat frame where both see the scene.
    const cv::Mat tf = teach.frame(static_cast<std::size_t>(t.teach_frame));
    const int s = t.shift_px, w = 360 - std::abs(s);
    const cv::Rect in_repeat(std::max(0, s), 0, w, 270), in_teach(std::max(0, -s), 0, w, 270);
    EXPECT_EQ(cv::norm(rep(in_repeat), tf(in_teach), cv::NORM_INF), 0.0);
    shifted += s != 0;
    if (std::abs(s) >= 5) {
      // The opposite sign does not fit: real content is not that uniform over 2 |s| pixels.
      const cv::Rect wrong_repeat(std::max(0, -s), 0, w, 270), wrong_teach(std::max(0, s), 0, w, 270);
      EXPECT_GT(cv::norm(rep(wrong_repeat), tf(wrong_teach), cv::NORM_L1) / (w * 270 * 3), 2.0);
    }
    ++exact_teach_matches;
  }
  EXPECT_GT(fractional, 5) << "the half-speed start shows frames between teach frames";
  EXPECT_GT(exact_teach_matches, 10);
  EXPECT_GT(shifted, 8);
  EXPECT_EQ(signs.size(), 2u) << "weaving goes both ways";
  // The ramp: half speed first (1 source frame per repeat frame), double at the end (4).
  EXPECT_EQ(truth[1].source_frame - truth[0].source_frame, 1);
  EXPECT_EQ(truth.back().source_frame - truth[truth.size() - 2].source_frame, 4);
}

TEST_F(DeriveDashcam, StopAndGoStandsWithSensorNoiseAndDegradationsApply) {
  TempDir tmp("derive_stop");
  const fs::path out = tmp.path() / "pair";
  auto r = derive(out, {{"speed", "1:6,0:8,cycle"}, {"noise", "1.5"}, {"start", "20"}, {"gain", "0.7"}, {"w", "0.5"}});
  ASSERT_TRUE(r.ok()) << r.error;
  const auto truth = read_truth((out / "gt.csv").string());
  const auto repeat = dichflow::record::Reader::open((out / "repeat").string());
  ASSERT_EQ(repeat.size(), truth.size());
  ASSERT_EQ(truth.front().teach_frame, 20.0);  // the start part-way along the route
  EXPECT_EQ(truth.back().source_frame, 220);   // to the end of the video
  int standing = 0;
  for (std::size_t i = 1; i < truth.size(); ++i) {
    if (truth[i].source_frame != truth[i - 1].source_frame) continue;
    ++standing;
    const cv::Mat a = repeat.frame(i - 1), b = repeat.frame(i);
    // Standing still: the same view, but never bit-identical (sensor noise), and only a little apart.
    const double diff = cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total() * a.channels());
    EXPECT_GT(diff, 0.3);
    EXPECT_LT(diff, 3.0);
  }
  EXPECT_GT(standing, 30);
  // The centred half of the width is static noise (occlusion 0.5) and the rest 0.7 x the teach's brightness.
  std::set<long> wanted{truth[0].source_frame};
  const cv::Mat src = expected_view(decode(wanted).at(truth[0].source_frame), 0);
  const cv::Mat rep = repeat.frame(0);
  const cv::Rect left(0, 0, 80, 270);
  EXPECT_NEAR(cv::mean(rep(left))[0], 0.7 * cv::mean(src(left))[0], 1.5);
  const cv::Rect band(90, 0, 180, 270);
  EXPECT_NEAR(cv::mean(rep(band))[1], 127.5, 4.0);
}

// A start past the end of the route is an error that says so, not a run that ends with no repeat record.
TEST_F(DeriveDashcam, AStartPastTheRouteIsAnErrorNamingIt) {
  TempDir tmp("derive_past");
  const fs::path out = tmp.path() / "pair";
  auto r = derive(out, {{"start", "1200"}});  // the video has 221 frames: 111 teach frames at base_step 2
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("source frame 2400"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("start 1200 teach frames"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("lies past the end of"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("inside the route"), std::string::npos) << r.error;
  // A start inside the route still derives.
  ASSERT_TRUE(derive(out, {{"start", "100"}, {"overwrite", "true"}}).ok());
}

// The generator's sign convention and DICH's agree: a repeat whose content lies 18 camera px to the right of
// the teach's is estimated positive, near 18 px (report in camera px).
TEST_F(DeriveDashcam, DichSeesTheShiftWithTheTruthsSign) {
  TempDir tmp("derive_dich");
  const fs::path out = tmp.path() / "pair";
  for (int shift : {18, -18}) {
    const fs::path pair = out / std::to_string(shift);
    ASSERT_TRUE(derive(pair, {{"shift", std::to_string(shift)}}).ok());
    GraphHarness h;
    auto r = h.run_file(std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml",
                        {{"teach", (pair / "teach").string()}, {"repeat", (pair / "repeat").string()},
                         {"ground_truth", (pair / "gt.csv").string()}, {"output", (pair / "dich").string()}, {"report.plots", "false"}});
    ASSERT_TRUE(r.ok()) << r.error;
    // Mean estimated shift over the localized images, from estimates.csv (J px) -> camera px.
    const auto estimates = csv_records(pair / "dich" / "estimates.csv");
    double sum = 0;
    int n = 0;
    for (std::size_t i = 1; i < estimates.size(); ++i) {
      const auto& f = estimates[i];
      if (f.size() >= 15 && f[14] == "1") {
        sum += std::stod(f[13]) * 360.0 / 256.0;
        ++n;
      }
    }
    ASSERT_GT(n, 10);
    EXPECT_NEAR(sum / n, shift, 0.5 * std::abs(shift)) << "shift " << shift;
    EXPECT_LT(summary_value(pair / "dich" / "summary.yaml", "shift_error_px_mae"), 0.5 * std::abs(shift));
  }
}

std::vector<std::vector<double>> evaluation_columns(const fs::path& file) {
  const auto records = csv_records(file);
  if (records.empty()) return {};
  EXPECT_NE(dichflow::csv::join(records[0]).find("pairing_error_frames,shift_error_camera_px"), std::string::npos);
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 1; i < records.size(); ++i) {
    std::vector<double> r;
    for (const auto& x : records[i]) r.push_back(x.empty() ? NAN : std::stod(x));
    rows.push_back(r);
  }
  return rows;
}

// dich.report's camera units, whatever the localization does: moving the truth by +10 teach frames and +7
// camera px moves every image's pairing error by exactly -10 frames and shift error by exactly -7 px.
TEST_F(DeriveDashcam, ReportErrorsAreInTeachCameraFramesAndCameraPixels) {
  TempDir tmp("derive_units");
  const fs::path pair = tmp.path() / "pair";
  ASSERT_TRUE(derive(pair, {{"shift", "6"}, {"speed", "0.5"}}).ok());
  {
    const auto truth = csv_records(pair / "gt.csv");
    std::ofstream moved(pair / "gt-moved.csv");
    moved << dichflow::csv::join(truth.at(0)) << "\n";
    for (std::size_t i = 1; i < truth.size(); ++i) {
      const auto& f = truth[i];
      moved << std::stod(f.at(0)) + 10 << "," << f.at(1) << "," << std::stod(f.at(2)) + 7 << "," << f.at(3) << ",0,0\n";
    }
  }
  for (const char* gt : {"gt.csv", "gt-moved.csv"}) {
    GraphHarness h;
    auto r = h.run_file(std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml",
                        {{"teach", (pair / "teach").string()}, {"repeat", (pair / "repeat").string()},
                         {"ground_truth", (pair / gt).string()}, {"output", (pair / gt).string() + ".out"}, {"report.plots", "false"}});
    ASSERT_TRUE(r.ok()) << r.error;
  }
  const auto a = evaluation_columns(pair / "gt.csv.out" / "evaluation.csv");
  const auto b = evaluation_columns(pair / "gt-moved.csv.out" / "evaluation.csv");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 30u);
  int compared = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), 10u);
    if (std::isnan(a[i][8])) continue;  // not localized
    EXPECT_NEAR(b[i][7] - a[i][7], 10.0, 1e-9);   // gt_teach_frame
    EXPECT_NEAR(b[i][8] - a[i][8], -10.0, 1e-9);  // pairing_error_frames
    if (!std::isnan(a[i][9])) {
      EXPECT_NEAR(b[i][9] - a[i][9], -7.0, 1e-4);  // shift_error_camera_px (6 significant digits in the file)
    }
    ++compared;
  }
  EXPECT_GT(compared, 20);
  // At half speed, repeat J k (frames 5k..5k+5, middle 5k+2.5) shows teach frames around (5k+2.5)/2.
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i][7], (5.0 * a[i][0] + 2.5) / 2, 1e-9) << "image " << i;
  EXPECT_NEAR(summary_value(pair / "gt-moved.csv.out" / "summary.yaml", "query_rows"), static_cast<double>(a.size() * 5 + 1), 5);
}

}  // namespace
