// Constructed localization cases on synthetic structured video (a textured scene seen by a camera moving
// down it): repeat = teach, lateral offset, twice the speed, kidnapped start, blank input.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "dich/localizer.hpp"
#include "dich/presets.hpp"
#include "dich/synthetic.hpp"
#include "dich/teach_memory.hpp"

using namespace dich;

namespace {

constexpr int kCamW = 320, kCamH = 240;

DifferenceParams test_difference() {
  DifferenceParams p;
  p.tau = 2;  // short tests; the J-level behaviour is what is under test
  return p;
}

std::vector<DifferenceImage> repeat_images(const FrameSequence& seq, const DifferenceParams& p) {
  DifferenceImageBuilder b(p);
  std::vector<DifferenceImage> out;
  for (size_t f = 0; f < seq.size(); ++f)
    if (auto J = b.push(seq.frame(f), seq.frame_number(f), seq.stamp(f))) out.push_back(*J);
  return out;
}

const SyntheticScene& scene() {
  static const SyntheticScene s(kCamW, kCamH, 4000, 77);
  return s;
}

// A teach memory of a drive down the scene (3 px per frame, on the centre line) and a repeat's difference images
// (repeat_speed px per frame, lateral px to the side), each with its own sensor-noise seed.
struct SyntheticPair {
  std::shared_ptr<const TeachMemory> memory;
  std::vector<DifferenceImage> repeat;
};
SyntheticPair synthetic_pair(size_t teach_frames, size_t repeat_frames, int repeat_speed, int lateral, std::uint64_t seed,
                             const std::string& name) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), teach_frames, 0, 3, 0, 1.0, seed, name + "-teach");
  SyntheticSequence repeat(scene(), repeat_frames, 0, repeat_speed, lateral, 1.0, seed + 1, name + "-repeat");
  return {TeachMemory::open(teach, dp), repeat_images(repeat, dp)};
}

}  // namespace

TEST(Pairing, RepeatEqualsTeachPairsOnTheDiagonal) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 161, 0, 3, 0, 1.0, 1, "diag-teach");
  SyntheticSequence repeat(scene(), 161, 0, 3, 0, 1.0, 2, "diag-repeat");  // other sensor noise
  auto mem = TeachMemory::open(teach, dp);
  ASSERT_EQ(mem->size(), 80u);
  Localizer loc(mem, LocalizerParams{});
  int checked = 0;
  for (const auto& J : repeat_images(repeat, dp)) {
    const auto r = loc.push(J);
    ASSERT_TRUE(r.pairing.localized);
    EXPECT_GT(r.pairing.arois, 10u);
    if (J.index >= 5) {
      EXPECT_EQ(r.pairing.status, PairingStatus::tracking) << J.index;
      EXPECT_LE(std::abs(r.pairing.teach_index - static_cast<std::int64_t>(J.index)), 1) << J.index;
      // the similarity column peaks on the diagonal
      const auto& s = r.pairing.similarity;
      const auto peak = r.pairing.window_first + (std::max_element(s.begin(), s.end()) - s.begin());
      EXPECT_LE(std::abs(peak - static_cast<std::int64_t>(J.index)), 1) << J.index;
      EXPECT_NEAR(r.pairing.m_fit, 1.0, 0.15);
      ++checked;
    }
    ASSERT_TRUE(r.has_shift);
    if (J.index >= 5) {
      EXPECT_NEAR(r.shift.h, 0.0, 1.0);
    }
  }
  EXPECT_EQ(checked, 75);
}

// The whole localizer (difference images, teach memory, aROIs, NCC kernel, pairing, shift) on a route short
// enough for an emulated CPU: scripts/arm64-test.sh runs it under qemu-aarch64 (the tests above take minutes
// there). Repeat 10 camera px to the side: pairs on the diagonal, shift 8 J px to the right.
TEST(Localizer, ShortRouteWithLateralOffset) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 61, 0, 3, 0, 1.0, 6, "short-teach");
  SyntheticSequence repeat(scene(), 61, 0, 3, 10, 1.0, 7, "short-repeat");
  auto mem = TeachMemory::open(teach, dp);
  ASSERT_EQ(mem->size(), 30u);
  Localizer loc(mem, LocalizerParams{});
  int checked = 0;
  LocalizationResult last;
  for (const auto& J : repeat_images(repeat, dp)) {
    last = loc.push(J);
    ASSERT_TRUE(last.pairing.localized) << J.index;
    EXPECT_GT(last.pairing.arois, 10u);
    if (J.index >= 5) {
      EXPECT_EQ(last.pairing.status, PairingStatus::tracking) << J.index;
      EXPECT_LE(std::abs(last.pairing.teach_index - static_cast<std::int64_t>(J.index)), 1) << J.index;
      EXPECT_NEAR(last.pairing.m_fit, 1.0, 0.15) << J.index;
      ASSERT_TRUE(last.has_shift);
      EXPECT_NEAR(last.shift.h, 10 * 256.0 / kCamW, 1.0) << J.index;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 25);
  EXPECT_TRUE(last.shift.valid);
}

TEST(Shift, LateralOffsetGivesShiftInJPixelsWithSign) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 121, 0, 3, 0, 1.0, 3, "lat-teach");
  auto mem = TeachMemory::open(teach, dp);
  for (int lateral_cam : {10, -10}) {
    // lateral > 0: repeat content appears shifted RIGHT by lateral camera pixels = lateral*256/320 J pixels
    SyntheticSequence repeat(scene(), 121, 0, 3, lateral_cam, 1.0, 4, "lat-repeat");
    const double expected = lateral_cam * 256.0 / kCamW;
    Localizer loc(mem, LocalizerParams{});
    LocalizationResult last;
    for (const auto& J : repeat_images(repeat, dp)) {
      last = loc.push(J);
      if (J.index >= 25) {
        EXPECT_LE(std::abs(last.pairing.teach_index - static_cast<std::int64_t>(J.index)), 1) << J.index;
        EXPECT_NEAR(last.shift.h, expected, 1.0) << "lateral " << lateral_cam << " J " << J.index;
      }
    }
    EXPECT_TRUE(last.shift.valid);
  }
  // A shift larger than beta (the aROI search) still comes out of Eq. 3.15-3.17 given the right pairs.
  SyntheticSequence far(scene(), 41, 0, 3, 40, 1.0, 5, "far");  // 40 camera px = 32 J px
  const auto rep = repeat_images(far, dp);
  ShiftEstimator est(ShiftParams{});
  ShiftResult r;
  for (const auto& J : rep) r = est.push(mem->image(J.index), J.image);
  EXPECT_NEAR(r.h, 32.0, 1.0);
}

// A repeat 40 camera px (32 J px) to the side, beyond the aROI search of +-beta = 12: the neighbourhoods follow
// the heading and it pairs on the diagonal; Eq. 3.6 as written (follow_heading off) cannot see the matches.
TEST(Pairing, FollowsAHeadingBeyondTheNeighbourhood) {
  const auto [mem, rep] = synthetic_pair(81, 81, 3, 40, 8, "yaw");
  double mean_s[2] = {0, 0};
  for (bool follow : {true, false}) {
    LocalizerParams lp;
    lp.pairing.follow_heading = follow;
    Localizer loc(mem, lp);
    int on_diagonal = 0, moved = 0;
    double similarity_at_truth = 0;
    for (const auto& J : rep) {
      const auto r = loc.push(J);
      ASSERT_TRUE(r.pairing.localized);
      if (J.index < 5) continue;
      on_diagonal += std::abs(r.pairing.teach_index - static_cast<std::int64_t>(J.index)) <= 1;
      moved += r.pairing.neighbourhood_dx == -32;
      const auto at = static_cast<std::int64_t>(J.index) - r.pairing.window_first;
      if (at >= 0 && at < static_cast<std::int64_t>(r.pairing.similarity.size())) similarity_at_truth += r.pairing.similarity[at];
      if (follow) {
        // The stage's shift reuses the pairing's Eq. 3.15 vector: it must be the one of the paired teach image.
        ASSERT_EQ(r.pairing.shift_likelihood_w_c, lp.shift.w_c);
        EXPECT_EQ(r.pairing.shift_likelihood, shift_likelihood(mem->image(static_cast<size_t>(r.pairing.teach_index)), J.image, lp.shift.w_c));
        EXPECT_NEAR(r.shift.h, 32.0, 1.5) << J.index;
      } else {
        EXPECT_TRUE(r.pairing.shift_likelihood.empty());
      }
    }
    const int n = static_cast<int>(rep.size()) - 5;
    mean_s[follow] = similarity_at_truth / n;
    if (follow) {
      EXPECT_EQ(on_diagonal, n);
      EXPECT_EQ(moved, n);
    } else {
      EXPECT_EQ(moved, 0);
      EXPECT_LT(on_diagonal, n / 2);
    }
    std::printf("follow_heading %d: %d of %d on the diagonal, mean S at the truth %.1f\n", follow, on_diagonal, n, mean_s[follow]);
  }
  EXPECT_GT(mean_s[1], 2 * mean_s[0]);  // the aROIs find their matches only where the neighbourhoods reach them
}

TEST(Pairing, TwiceTheSpeedGivesSlopeTwo) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 641, 0, 3, 0, 1.0, 6, "fast-teach");
  SyntheticSequence repeat(scene(), 301, 0, 6, 0, 1.0, 7, "fast-repeat");
  auto mem = TeachMemory::open(teach, dp);
  // Default trend (Kalman over position and rate): it follows the start's m = 1 to 2 within a few images. The
  // thesis' lambda blend needs ~150 repeat images for that (Eq. 3.12, lambda 0.98).
  Localizer loc(mem, LocalizerParams{});
  PairingResult last;
  std::vector<double> fits, trend;
  for (const auto& J : repeat_images(repeat, dp)) {
    last = loc.push(J).pairing;
    if (J.index >= 10) {
      EXPECT_LE(std::abs(last.teach_index - 2 * static_cast<std::int64_t>(J.index)), 8) << J.index;
    }
    if (J.index >= 100) trend.push_back(last.m);
    if (J.index >= 100 && last.fit_ok) fits.push_back(last.m_fit);
    if (J.index >= 100) {
      EXPECT_LE(std::abs(last.teach_index - 2 * static_cast<std::int64_t>(J.index)), 8) << J.index;
    }
  }
  ASSERT_EQ(last.repeat_index, 149u);
  EXPECT_EQ(last.status, PairingStatus::tracking);
  ASSERT_GE(fits.size(), 40u);
  std::sort(fits.begin(), fits.end());
  std::sort(trend.begin(), trend.end());
  std::printf("twice the speed: over the last 50 J's immediate slope min %.2f median %.2f max %.2f; trend rate min %.2f "
              "median %.2f max %.2f\n", fits.front(), fits[fits.size() / 2], fits.back(), trend.front(), trend[trend.size() / 2],
              trend.back());
  EXPECT_NEAR(fits[fits.size() / 2], 2.0, 0.15);   // immediate trend (each single fit is noisy)
  EXPECT_NEAR(trend[trend.size() / 2], 2.0, 0.1);  // the filter's rate, from the m = 1 start
  EXPECT_LE(std::abs(last.teach_index - 298), 3);
}

// Odometry is evidence of the rate (observe_rate): a repeat at twice the teach's speed, told so by its wheels,
// has the rate from its first images; evidence that contradicts a rate the images have established is gated.
TEST(Pairing, OdometryRateIsEvidenceOfTheTrendsRate) {
  const auto [mem, rep] = synthetic_pair(321, 121, 6, 0, 6, "odo");
  const LocalizerParams lp;
  double early_error[2] = {0, 0};  // mean |m - 2| over the first 4 images, without / with odometry
  for (int with : {0, 1}) {
    PairingTracker tracker(mem, lp.aroi, lp.similarity, lp.pairing);
    for (size_t j = 0; j < rep.size(); ++j) {
      // At J 40, when the images have long established the rate, the wheels say 1 (a slipping or lifted wheel):
      // the gate keeps that out.
      const bool contradicting = j == 40;
      if (with) tracker.observe_rate(contradicting ? 1.0 : 2.0);
      const PairingResult r = tracker.push(rep[j]);
      if (j >= 1 && with) {
        EXPECT_EQ(r.rate_observed, !contradicting) << j;
      }
      if (contradicting) {
        EXPECT_NEAR(r.m, 2.0, 0.25);
      }
      if (j < 4) early_error[with] += std::abs(r.m - 2.0) / 4;
      if (j >= 10) {
        EXPECT_LE(std::abs(r.teach_index - 2 * static_cast<std::int64_t>(j)), 3) << "odometry " << with << ", J " << j;
      }
    }
  }
  std::printf("rate error over the first 4 images: %.3f without odometry, %.3f with\n", early_error[0], early_error[1]);
  EXPECT_LT(early_error[1], 0.5 * early_error[0]);
  EXPECT_LT(early_error[1], 0.2);
}

TEST(Pairing, GlobalSearchFindsAKidnappedStart) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 601, 0, 3, 0, 1.0, 8, "kid-teach");
  // The repeat starts at teach J 170 (travel 170 * tau * speed) and goes on at the same speed.
  SyntheticSequence repeat(scene(), 81, 170 * 2 * 3, 3, 0, 1.0, 9, "kid-repeat");
  auto mem = TeachMemory::open(teach, dp);
  LocalizerParams lp;
  lp.pairing.initial = InitialMode::global_search;
  Localizer loc(mem, lp);
  int first_found = -1, guesses = 0;
  for (const auto& J : repeat_images(repeat, dp)) {
    const auto r = loc.push(J);
    // Before min_columns images a place may not be confirmed: the search's best candidate is a guess, reported
    // with status searching and no shift (nothing to steer by).
    ASSERT_TRUE(r.pairing.localized) << J.index;
    if (r.pairing.guess) {
      EXPECT_EQ(r.pairing.status, PairingStatus::searching) << J.index;
      EXPECT_FALSE(r.has_shift) << J.index;
      EXPECT_LT(static_cast<int>(J.index), lp.pairing.global.min_columns) << "a guess after a place could be confirmed";
      ++guesses;
      EXPECT_LE(std::abs(r.pairing.teach_index - (170 + static_cast<std::int64_t>(J.index))), 2) << "guess at " << J.index;
      continue;
    }
    if (first_found < 0) {
      first_found = static_cast<int>(J.index);
      EXPECT_TRUE(r.pairing.global_search_ran);
      EXPECT_GE(r.pairing.confidence, lp.pairing.global.min_confidence);
    }
    EXPECT_NE(r.pairing.status, PairingStatus::searching) << J.index;
    EXPECT_LE(std::abs(r.pairing.teach_index - (170 + static_cast<std::int64_t>(J.index))), 2) << J.index;
  }
  EXPECT_EQ(first_found, lp.pairing.global.min_columns - 1);  // confirmed as soon as it may be
  EXPECT_EQ(guesses, lp.pairing.global.min_columns - 1);

  // The thesis reports nothing while searching.
  Localizer thesis(mem, [&] {
    LocalizerParams t = thesis_localizer_params();
    t.pairing.initial = InitialMode::global_search;
    return t;
  }());
  for (const auto& J : repeat_images(repeat, dp)) {
    const auto r = thesis.push(J);
    if (static_cast<int>(J.index) >= 9) break;
    EXPECT_FALSE(r.pairing.localized) << J.index;
    EXPECT_FALSE(r.pairing.guess) << J.index;
  }
}

// Start of route is an assumption: a robot set down a good part of the way along the route is found on its first
// images (the start check searches the whole record beside the start), and a robot that does start at the start
// keeps its start-of-route pairing throughout. Without the check (thesis) the part-way start is paired wrong.
TEST(Pairing, StartOfRouteIsCheckedAgainstTheWholeRecord) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 601, 0, 3, 0, 1.0, 8, "start-teach");
  SyntheticSequence part_way(scene(), 81, 170 * 2 * 3, 3, 0, 1.0, 9, "start-partway");
  SyntheticSequence at_start(scene(), 81, 0, 3, 0, 1.0, 10, "start-atstart");
  auto mem = TeachMemory::open(teach, dp);
  const auto wrong_images = [&](const LocalizerParams& lp, SyntheticSequence& repeat, std::int64_t start, int& searched) {
    Localizer loc(mem, lp);
    int wrong = 0;
    searched = 0;
    for (const auto& J : repeat_images(repeat, dp)) {
      const auto r = loc.push(J);
      searched += r.pairing.global_search_ran;
      wrong += !r.pairing.localized || std::abs(r.pairing.teach_index - (start + static_cast<std::int64_t>(J.index))) > 2;
    }
    return wrong;
  };
  LocalizerParams lp;  // start_of_route, the start check on (default)
  ASSERT_EQ(lp.pairing.initial, InitialMode::start_of_route);
  ASSERT_GT(lp.pairing.global.start_check, 0);
  int searched = 0;
  EXPECT_LE(wrong_images(lp, part_way, 170, searched), 1) << "a part-way start found on the first images";
  EXPECT_EQ(wrong_images(lp, at_start, 0, searched), 0) << "a true start kept";
  EXPECT_LE(searched, lp.pairing.global.start_check) << "the check ends once the start is confirmed";
  LocalizerParams off = lp;
  off.pairing.global.start_check = 0;
  const int wrong_without = wrong_images(off, part_way, 170, searched);
  std::printf("part-way start, start of route: %d of 81 images wrong without the start check (%d searches)\n", wrong_without, searched);
  EXPECT_GE(wrong_without, 5) << "without the check the start is trusted for a while";
}

// Bytes of `file` mapped into this process (the Rss of its mappings in /proc/self/smaps).
std::size_t resident_bytes_of_mapping(const std::string& file) {
  std::ifstream smaps("/proc/self/smaps");
  std::size_t kb = 0;
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    const bool header = !line.empty() && std::isxdigit(static_cast<unsigned char>(line[0])) && line.find('-') < 17;
    if (header) inside = line.size() >= file.size() && line.compare(line.size() - file.size(), file.size(), file) == 0;
    else if (inside && line.rfind("Rss:", 0) == 0) kb += std::stoul(line.substr(4));
  }
  return kb * 1024;
}

// "A record much longer than memory should still work": the teach memory is a read-only mapping of its cache
// file, and tracking reads only the teach images its window needs. A 600-image record (31 MB) tracked over
// its first 60 images must leave most of the file unread by this process.
TEST(Pairing, ALongRecordIsOnlyReadWhereTheWindowIs) {
  const DifferenceParams dp = test_difference();
  const auto dir = std::filesystem::temp_directory_path() / ("dich_long_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  SyntheticSequence teach(scene(), 1201, 0, 3, 0, 1.0, 11, "long-teach");
  TeachMemory::open(teach, dp, TeachMemoryOptions{dir.string()});  // build the cache file, then let it go
  auto mem = TeachMemory::open(teach, dp, TeachMemoryOptions{dir.string()});
  ASSERT_TRUE(mem->from_cache());
  ASSERT_EQ(mem->size(), 600u);
  const std::size_t file_bytes = std::filesystem::file_size(mem->path());
  EXPECT_GT(file_bytes, 30000000u);

  SyntheticSequence repeat(scene(), 121, 0, 3, 0, 1.0, 12, "long-repeat");
  const auto track = [&](const LocalizerParams& lp) {
    auto m = TeachMemory::open(teach, dp, TeachMemoryOptions{dir.string()});  // a mapping of its own
    Localizer loc(m, lp);
    int on_diagonal = 0;
    for (const auto& J : repeat_images(repeat, dp)) {
      const auto r = loc.push(J);
      if (std::abs(r.pairing.teach_index - static_cast<std::int64_t>(J.index)) <= 1) ++on_diagonal;
    }
    EXPECT_GE(on_diagonal, 55);
    return resident_bytes_of_mapping(m->path());
  };
  LocalizerParams no_check;
  no_check.pairing.global.start_check = 0;
  const std::size_t tracking = track(no_check);
  const std::size_t checked = track(LocalizerParams{});
  std::printf("teach cache file %zu bytes, %zu mapped in after tracking 60 images, %zu with the start check\n", file_bytes,
              tracking, checked);
  // The window covers teach images 0..~110 (w_t = 50 ahead of the prediction) plus page fault-around: a
  // quarter of the file is a generous bound; reading everything would give 100 %.
  EXPECT_GT(tracking, 0u) << "the teach images must be read through the mapping of " << mem->path();
  EXPECT_LT(tracking, file_bytes / 4);
  // The start check reads every J's descriptors (a few KB each) and the verified bands around its candidates on
  // its first images: bounded by the check, not by the record's length. (Checking the J's and their descriptors
  // together, teach cache v4, read the whole file here.)
  const std::size_t descriptors = mem->size() * (mem->bytes_per_image() - static_cast<std::size_t>(mem->width()) * mem->height());
  const GlobalSearchParams g;
  const std::size_t bands = static_cast<std::size_t>(g.start_check) * (g.candidates + 1) * (2 * g.margin + 1) *
                            static_cast<std::size_t>(mem->width()) * mem->height();
  EXPECT_LT(checked, file_bytes / 4 + descriptors + bands);
  EXPECT_LT(checked, file_bytes / 2);
  std::filesystem::remove_all(dir);
}

// A repeat whose difference images show next to nothing of the teach's changes (a hazy or covered view) is never
// reported as tracking, and its confidence drops with the evidence; the estimate itself is made as before.
TEST(Pairing, NextToNoEvidenceIsReportedUncertain) {
  const auto [mem, rep] = synthetic_pair(161, 161, 3, 0, 21, "faint");
  std::vector<DifferenceImage> faint = rep;
  for (auto& J : faint) {
    J.image = J.image.clone();
    for (int y = 0; y < J.image.rows; ++y)
      if (y % 20 != 0) J.image.row(y).setTo(0);  // 1 row in 20 kept: 5 % of the changes
  }
  LocalizerParams lp;
  PairingTracker full(mem, lp.aroi, lp.similarity, lp.pairing), weak(mem, lp.aroi, lp.similarity, lp.pairing);
  lp.pairing.weak_evidence = 0.0;
  PairingTracker off(mem, lp.aroi, lp.similarity, lp.pairing);
  int checked = 0;
  for (size_t k = 0; k < rep.size(); ++k) {
    const auto a = full.push(rep[k]);
    const auto b = weak.push(faint[k]);
    const auto c = off.push(faint[k]);
    if (k < 5 || !a.localized || !b.localized) continue;
    ++checked;
    EXPECT_FALSE(a.weak_evidence) << k;
    EXPECT_GT(a.evidence, 0.6) << k;
    EXPECT_LT(a.evidence, 1.6) << k;
    EXPECT_TRUE(b.weak_evidence) << k;
    EXPECT_LT(b.evidence, 0.1) << k;
    EXPECT_NE(b.status, PairingStatus::tracking) << k;
    EXPECT_LE(b.confidence, c.confidence * b.evidence / 0.15 + 1e-12) << k;
    EXPECT_FALSE(c.weak_evidence) << k;
    // Reporting only: the estimate is the one made without the flag.
    EXPECT_EQ(b.teach_index, c.teach_index) << k;
    EXPECT_DOUBLE_EQ(b.m, c.m) << k;
  }
  EXPECT_GT(checked, 50);
}

TEST(Pairing, BlankImagesGiveNoAroisAndLostWithoutCrashing) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 101, 0, 3, 0, 1.0, 10, "blank-teach");
  auto mem = TeachMemory::open(teach, dp);
  const cv::Mat gray(kCamH, kCamW, CV_8UC3, cv::Scalar::all(128));
  for (auto mode : {InitialMode::start_of_route, InitialMode::global_search}) {
    LocalizerParams lp;
    lp.pairing.initial = mode;
    Localizer loc(mem, lp);
    DifferenceImageBuilder b(dp);
    LocalizationResult r;
    for (int f = 0; f < 60; ++f)
      if (auto J = b.push(gray, f, f)) {
        r = loc.push(*J);
        EXPECT_EQ(r.pairing.arois, 0u);
        if (mode == InitialMode::global_search) {
          EXPECT_FALSE(r.pairing.localized);
        } else if (J->index >= 5) {
          EXPECT_TRUE(r.pairing.lost);
          EXPECT_EQ(r.pairing.status, PairingStatus::lost);
          EXPECT_DOUBLE_EQ(r.pairing.m, 1.0);  // previous trend kept, not dragged to zero
          EXPECT_DOUBLE_EQ(r.pairing.b, 0.0);
          EXPECT_EQ(r.pairing.teach_index, static_cast<std::int64_t>(J->index));
        }
      }
  }
  // A blank teach record: nothing to match, still no crash.
  std::vector<DifferenceImage> blank(30);
  for (auto& d : blank) d.image = cv::Mat::zeros(192, 256, CV_8UC1);
  auto empty_mem = TeachMemory::from_images(blank, dp);
  Localizer loc(empty_mem, LocalizerParams{});
  SyntheticSequence repeat(scene(), 41, 0, 3, 0, 1.0, 11, "blank-repeat");
  for (const auto& J : repeat_images(repeat, dp)) {
    const auto r = loc.push(J);
    if (J.index >= 5) {
      EXPECT_TRUE(r.pairing.lost);
    }
    EXPECT_FALSE(r.shift.valid);
  }
}

TEST(Pairing, RejectsBadParametersAndInput) {
  const DifferenceParams dp = test_difference();
  SyntheticSequence teach(scene(), 21, 0, 3, 0, 0.0, 0, "bad");
  auto mem = TeachMemory::open(teach, dp);
  LocalizerParams lp;
  lp.pairing.lambda = 1.0;
  EXPECT_THROW(Localizer(mem, lp), ParameterError);
  lp = LocalizerParams{};
  lp.pairing.min_columns = 50;
  EXPECT_THROW(Localizer(mem, lp), ParameterError);
  Localizer loc(mem, LocalizerParams{});
  DifferenceImage wrong;
  wrong.image = cv::Mat::zeros(100, 100, CV_8UC1);
  EXPECT_THROW(loc.push(wrong), InputError);
}
