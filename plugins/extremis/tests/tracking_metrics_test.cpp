// dich::tracking_metrics (plugins/dich/lib/src/evaluation.cpp), the recovery and first-localization figures of the
// accuracy matrix (docs/accuracy.md "Metrics"): fraction, first localization, recovery episodes.
#include <gtest/gtest.h>

#include "dich/evaluation.hpp"

namespace dich {
namespace {

// 'r' right, 'w' wrong (localized, error 9), 'u' unlocalized with truth, '-' unlocalized without truth,
// 'n' localized without truth. Errors in camera frames, tolerance 5.
std::vector<ImageOutcome> seq(const std::string& s) {
  std::vector<ImageOutcome> v;
  for (char c : s) {
    switch (c) {
      case 'r': v.push_back({true, true, -3.0}); break;
      case 'w': v.push_back({true, true, 9.0}); break;
      case 'u': v.push_back({true, false, 0.0}); break;
      case '-': v.push_back({false, false, 0.0}); break;
      case 'n': v.push_back({false, true, 0.0}); break;
      case 'g': v.push_back({true, true, -3.0, true}); break;  // a right guess of the global search
      case 'G': v.push_back({true, true, 9.0, true}); break;   // a wrong guess
    }
  }
  return v;
}

TEST(TrackingMetrics, FractionCountsUnlocalizedImagesAsWrong) {
  const auto m = tracking_metrics(seq("uurrrwr-"), 5);
  EXPECT_EQ(m.images, 8u);
  EXPECT_EQ(m.with_truth, 7u);
  EXPECT_EQ(m.right, 4u);
  EXPECT_DOUBLE_EQ(m.fraction, 4.0 / 7);
  EXPECT_DOUBLE_EQ(m.error_mae, (3 + 3 + 3 + 9 + 3) / 5.0);  // localized images only
  EXPECT_DOUBLE_EQ(m.error_max, 9.0);
  EXPECT_EQ(m.first_localized, 3u);
  EXPECT_EQ(m.first_right, 3u);
}

TEST(TrackingMetrics, ToleranceIsInclusive) {
  std::vector<ImageOutcome> v{{true, true, 5.0}, {true, true, -5.0}, {true, true, 5.0001}};
  const auto m = tracking_metrics(v, 5);
  EXPECT_EQ(m.right, 2u);
}

TEST(TrackingMetrics, RecoveryEpisodesCountImagesUntilRightAgain) {
  // Right, then a jump for 3 images (one of them lost), right, a single wrong image, right to the end.
  const auto m = tracking_metrics(seq("rrwuwrrwrr"), 5);
  EXPECT_EQ(m.episodes, 2u);
  EXPECT_EQ(m.recover_max, 3u);
  EXPECT_DOUBLE_EQ(m.recover_mean, 2.0);
  EXPECT_FALSE(m.unrecovered);
}

TEST(TrackingMetrics, LockOntoAWrongPlaceFromTheStartIsAnEpisode) {
  // Searching (no estimate) does not count as recovery time; a first estimate that is wrong does.
  const auto m = tracking_metrics(seq("uuuwwwwrr"), 5);
  EXPECT_EQ(m.first_localized, 4u);
  EXPECT_EQ(m.first_right, 8u);
  EXPECT_EQ(m.episodes, 1u);
  EXPECT_EQ(m.recover_max, 4u);
  EXPECT_FALSE(m.unrecovered);
}

TEST(TrackingMetrics, AnEpisodeOpenAtTheEndIsUnrecovered) {
  const auto m = tracking_metrics(seq("rrrwww"), 5);
  EXPECT_EQ(m.episodes, 1u);
  EXPECT_EQ(m.recover_max, 3u);
  EXPECT_TRUE(m.unrecovered);
  const auto never = tracking_metrics(seq("uuuu"), 5);
  EXPECT_EQ(never.first_localized, 0u);
  EXPECT_EQ(never.first_right, 0u);
  EXPECT_EQ(never.episodes, 0u);
  EXPECT_DOUBLE_EQ(never.fraction, 0.0);
  EXPECT_TRUE(std::isnan(never.error_mae));
}

TEST(TrackingMetrics, ImagesWithoutTruthNeitherHelpNorHurt) {
  const auto m = tracking_metrics(seq("rn-wn-r"), 5);
  EXPECT_EQ(m.with_truth, 3u);
  EXPECT_EQ(m.episodes, 1u);
  EXPECT_EQ(m.recover_max, 1u);  // only the wrong image with truth counts
  EXPECT_EQ(m.first_localized, 1u);
  EXPECT_TRUE(std::isnan(tracking_metrics({}, 5).fraction));
}

// Guesses (the global search's unconfirmed candidate) are scored like any estimate, but the time to first
// localization and the recovery count from the first confirmed place.
TEST(TrackingMetrics, GuessesAreScoredButNotConfirmedPlaces) {
  TrackingMetrics m = tracking_metrics(seq("gGrrwr"), 5.0);
  EXPECT_EQ(m.right, 4u);
  EXPECT_EQ(m.guesses, 2u);
  EXPECT_EQ(m.first_localized, 3u);
  EXPECT_EQ(m.first_right, 1u);
  EXPECT_EQ(m.episodes, 1u);  // the wrong image after the first confirmed one; not the wrong guess before it
  EXPECT_EQ(m.recover_max, 1u);
  m = tracking_metrics(seq("GGG"), 5.0);
  EXPECT_EQ(m.first_localized, 0u);
  EXPECT_EQ(m.episodes, 0u);
  EXPECT_EQ(m.right, 0u);
}
}  // namespace
}  // namespace dich

