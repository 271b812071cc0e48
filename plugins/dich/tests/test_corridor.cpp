// Real data: /work/shared/data/corridor (two traversals of an office corridor, 160x120 JPEGs). The frames
// are far apart in time (a slow camera, ~0.9 correlation between neighbours), so tau = 1: one J per
// consecutive pair; with tau = 5 a J would span five ground-truth places and only 22 J's would exist.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "dich/evaluation.hpp"

using namespace dich;

namespace {

std::string corridor_dir() { return std::string(DICHFLOW_SHARED_DATA_DIR) + "/corridor"; }

DifferenceParams corridor_difference() {
  DifferenceParams p;
  p.tau = 1;
  return p;
}

LocalizerParams corridor_localizer(InitialMode mode) {
  LocalizerParams lp;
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

  const auto global = evaluate_pairing(ref, query, truth, corridor_difference(), corridor_localizer(InitialMode::global_search));
  const auto start = evaluate_pairing(ref, query, truth, corridor_difference(), corridor_localizer(InitialMode::start_of_route));
  const auto single = evaluate_single_image(ref, query, truth, corridor_difference(), corridor_localizer(InitialMode::start_of_route));
  std::printf("corridor: global search %zu/%zu = %.3f (estimated %zu), start-of-route %zu/%zu = %.3f, "
              "single-image argmax S %zu/%zu = %.3f\n",
              global.correct, global.frames, global.fraction, global.estimated, start.correct, start.frames,
              start.fraction, single.correct, single.frames, single.fraction);
  // Regression guards at the figures measured when this was written (global 11/111, start 23/111, single
  // 21/111; see plugins/dich/README.md). DICH does NOT reach the 0.901 of the best single-image method here.
  EXPECT_GE(global.correct, 10u);
  EXPECT_GE(start.correct, 21u);
  EXPECT_GE(single.correct, 19u);
  EXPECT_EQ(global.frames, 111u);
}
