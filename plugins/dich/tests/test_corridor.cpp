// Real data: /work/shared/data/corridor (two traversals of an office corridor, 160x120 JPEG fisheye frames).
// The frames are far apart in time (a slow camera, ~0.9 correlation between neighbours), so tau = 1: repeat
// J_k = frames (k, k+1) estimates query frame k+1; a query frame counts as correct when the paired teach J's
// frames (i, i+1) intersect its ground-truth range, over all 111 frames (frames without an estimate are wrong).
// Parameters: dich/presets.hpp corridor_difference_params() + corridor_localizer_params(); the reasons for each
// value and what else was tried are in plugins/dich/README.md ("Corridor").
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <filesystem>

#include "dich/evaluation.hpp"
#include "dich/presets.hpp"

using namespace dich;

namespace {

std::string corridor_dir() { return std::string(DICHFLOW_SHARED_DATA_DIR) + "/corridor"; }

LocalizerParams corridor_localizer(InitialMode mode) {
  LocalizerParams lp = corridor_localizer_params();
  lp.pairing.initial = mode;
  return lp;
}

}  // namespace

TEST(Corridor, PairingAgainstGroundTruth) {
  const std::string dir = corridor_dir();
  if (!std::filesystem::exists(dir + "/ground_truth.csv"))
    GTEST_SKIP() << "corridor data set not found at " << dir << " (DICHFLOW_SHARED_DATA_DIR)";
  const ImageFolderSequence ref(dir + "/ref"), query(dir + "/query");
  const auto truth = load_ground_truth_csv(dir + "/ground_truth.csv");
  ASSERT_EQ(truth.size(), 111u);
  ASSERT_EQ(ref.size(), 111u);

  const DifferenceParams dp = corridor_difference_params();
  const auto global = evaluate_pairing(ref, query, truth, dp, corridor_localizer(InitialMode::global_search));
  const auto start = evaluate_pairing(ref, query, truth, dp, corridor_localizer(InitialMode::start_of_route));
  const auto single = evaluate_single_image(ref, query, truth, dp, corridor_localizer(InitialMode::start_of_route));
  // The global search on the difference images alone (no appearance thumbnails), for comparison.
  LocalizerParams no_appearance = corridor_localizer(InitialMode::global_search);
  no_appearance.pairing.global.appearance_weight = 0.0;
  const auto global_j = evaluate_pairing(ref, query, truth, dp, no_appearance);
  // Table 5.1 localizer on the same J's (only tau = 1), for comparison.
  const auto thesis = evaluate_pairing(ref, query, truth, dp, LocalizerParams{});
  std::printf("corridor preset: global search %zu/%zu = %.3f (estimated %zu), start of route %zu/%zu = %.3f, "
              "single-image argmax S %zu/%zu = %.3f; Table 5.1 localizer start of route %zu/%zu = %.3f\n",
              global.correct, global.frames, global.fraction, global.estimated, start.correct, start.frames,
              start.fraction, single.correct, single.frames, single.fraction, thesis.correct, thesis.frames,
              thesis.fraction);
  std::printf("global search without the appearance: %zu/%zu = %.3f\n", global_j.correct, global_j.frames, global_j.fraction);
  EXPECT_EQ(global.frames, 111u);
  // Measured when this was written: start of route 110/111 (lambda blend) and 108/111 (Kalman trend, the
  // default since 2026-12-16), global search 86/111 and 92/111 (localized from query frame 14 on; before that
  // "searching" counts as wrong), single image 31/111, Table 5.1 localizer 22/111 or so.
  // The best single-image method on this data (HybridNet, VPR-Bench) reaches 100/111 = 0.901.
  EXPECT_GT(start.fraction, 0.901);
  EXPECT_GE(start.correct, 108u);
  // Global search with the camera frames' appearance beside the difference images (2026-12-22): 108/111, every
  // image estimated from the first difference image on (guesses until a place is confirmed, the 10th), against
  // 93/111 from the difference images alone. Issue 11's target: 0.95 over the 111 queries.
  EXPECT_GE(global.correct, 106u);
  EXPECT_GE(global.estimated, 110u);
  EXPECT_GT(global.correct, global_j.correct + 5);
  EXPECT_GE(single.correct, 28u);
  // Sequence matching is what carries DICH here: both sequence variants beat the single-image argmax by far.
  EXPECT_GT(start.correct, single.correct + 50);
  EXPECT_GT(global.correct, single.correct + 40);
}

// Image-folder teaches are read with libjpeg/libpng (image_file.cpp), not imgcodecs: the same pixels as
// cv::imread(IMREAD_COLOR) for the formats the folder takes, grey and 16-bit PNGs included.
TEST(ImageFolderSequence, ReadsThePixelsImreadReads) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("dich_folder_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  cv::Mat colour(48, 64, CV_8UC3), grey(48, 64, CV_8UC1), deep(48, 64, CV_16UC1);
  cv::randu(colour, 0, 256);
  cv::randu(grey, 0, 256);
  cv::randu(deep, 0, 65536);
  cv::imwrite((dir / "a.jpg").string(), colour);
  cv::imwrite((dir / "b.png").string(), colour);
  cv::imwrite((dir / "c.png").string(), grey);
  cv::imwrite((dir / "d.png").string(), deep);
  cv::imwrite((dir / "e.jpeg").string(), grey);
  dich::ImageFolderSequence seq(dir.string());
  ASSERT_EQ(seq.size(), 5u);
  for (size_t i = 0; i < seq.size(); ++i) {
    const cv::Mat expected = cv::imread((dir / std::string(1, static_cast<char>('a' + i))).string() + (i == 0 ? ".jpg" : i == 4 ? ".jpeg" : ".png"),
                                        cv::IMREAD_COLOR);
    const cv::Mat got = seq.frame(i);
    ASSERT_EQ(got.type(), CV_8UC3) << i;
    ASSERT_EQ(got.size(), expected.size()) << i;
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0) << "file " << i;
  }
  std::ofstream(dir / "f.png") << "not a png";
  dich::ImageFolderSequence bad(dir.string());
  try {
    bad.frame(5);
    FAIL() << "a text file read as a PNG";
  } catch (const dich::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.png"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}
