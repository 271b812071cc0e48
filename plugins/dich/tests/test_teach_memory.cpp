// TeachMemory: equality with the streaming builder, cache file round trip, keys, compactness, concurrency.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <atomic>
#include <thread>

#include <opencv2/core.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "dich/synthetic.hpp"
#include "dich/teach_memory.hpp"

using namespace dich;

namespace {

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("dich_tm_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d.string();
}

// A sequence that forbids concurrent reads, to exercise the sequential build.
class SerialSequence : public SyntheticSequence {
 public:
  using SyntheticSequence::SyntheticSequence;
  bool concurrent_frames() const override { return false; }
};

}  // namespace

TEST(TeachMemory, EqualsStreamingBuilderAndRoundTripsThroughTheCache) {
  const SyntheticScene scene(320, 240, 800, 5);
  SyntheticSequence seq(scene, 52, 0, 3, 0, 1.0, 1, "tm");  // 52 frames, tau 5 -> 10 J's (frame 51 unused)
  DifferenceParams p;
  const std::string dir = temp_dir("roundtrip");
  auto built = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  ASSERT_EQ(built->size(), 10u);
  EXPECT_FALSE(built->from_cache());
  EXPECT_TRUE(std::filesystem::exists(built->path()));
  EXPECT_EQ(std::filesystem::path(built->path()).filename().string(), TeachMemory::cache_file_name(seq, p));
  EXPECT_LE(built->bytes_per_image(), 64u * 1024u);

  DifferenceImageBuilder b(p);
  std::vector<DifferenceImage> ref;
  for (size_t f = 0; f < seq.size(); ++f)
    if (auto J = b.push(seq.frame(f), seq.frame_number(f), seq.stamp(f))) ref.push_back(*J);
  ASSERT_EQ(ref.size(), 10u);

  auto loaded = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  EXPECT_TRUE(loaded->from_cache());
  SerialSequence serial(scene, 52, 0, 3, 0, 1.0, 1, "tm");
  auto sequential = TeachMemory::open(serial, p);  // in memory, one stream
  for (size_t k = 0; k < ref.size(); ++k) {
    for (const TeachMemory* m : {built.get(), loaded.get(), sequential.get()}) {
      EXPECT_EQ(cv::countNonZero(m->image(k) != ref[k].image), 0) << k;
      const TeachImageInfo inf = m->info(k);
      EXPECT_EQ(inf.index, k);
      EXPECT_EQ(inf.first_frame, 5 * k);
      EXPECT_EQ(inf.last_frame, 5 * k + 5);
      EXPECT_DOUBLE_EQ(inf.last_stamp, seq.stamp(5 * k + 5));
      EXPECT_EQ(inf.nonzero, static_cast<std::uint32_t>(cv::countNonZero(ref[k].image)));
      std::vector<float> coarse;
      coarse_descriptor(ref[k].image, coarse);
      ASSERT_EQ(coarse.size(), size_t(m->coarse_width() * m->coarse_height()));
      for (size_t c = 0; c < coarse.size(); ++c) ASSERT_EQ(m->coarse(k)[c], coarse[c]);
      std::vector<float> appearance(static_cast<size_t>(kAppearanceWidth) * kAppearanceHeight);
      appearance_descriptor(ref[k].appearance, appearance.data());
      ASSERT_FALSE(ref[k].appearance.empty());
      for (size_t c = 0; c < appearance.size(); ++c) ASSERT_EQ(m->appearance(k)[c], appearance[c]) << k << " " << c;
    }
  }
  EXPECT_THROW(loaded->image(10), InputError);

  // Other parameters: another file; a corrupt file is rebuilt, not trusted.
  DifferenceParams p2 = p;
  p2.delta = 0.2;
  EXPECT_NE(TeachMemory::cache_file_name(seq, p2), TeachMemory::cache_file_name(seq, p));
  EXPECT_FALSE(TeachMemory::open(seq, p2, TeachMemoryOptions{dir})->from_cache());
  {
    FILE* f = std::fopen(built->path().c_str(), "r+b");
    ASSERT_TRUE(f);
    std::fputs("garbage!", f);
    std::fclose(f);
  }
  auto rebuilt = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  EXPECT_FALSE(rebuilt->from_cache());
  EXPECT_EQ(cv::countNonZero(rebuilt->image(3) != ref[3].image), 0);
  std::filesystem::remove_all(dir);
}

TEST(TeachMemory, ConcurrentReadersSeeTheSameData) {
  const SyntheticScene scene(256, 192, 600, 6);
  SyntheticSequence seq(scene, 101, 0, 2, 0, 0.0, 0, "tm-conc");
  auto m = TeachMemory::open(seq, DifferenceParams{});
  std::vector<std::int64_t> sums(m->size());
  for (size_t k = 0; k < m->size(); ++k) sums[k] = static_cast<std::int64_t>(cv::sum(m->image(k))[0]);
  std::vector<std::thread> th;
  std::atomic<int> bad{0};
  for (int t = 0; t < 4; ++t)
    th.emplace_back([&] {
      for (int rep = 0; rep < 20; ++rep)
        for (size_t k = 0; k < m->size(); ++k)
          if (static_cast<std::int64_t>(cv::sum(m->image(k))[0]) != sums[k] || m->info(k).index != k) ++bad;
    });
  for (auto& t : th) t.join();
  EXPECT_EQ(bad.load(), 0);
}

TEST(TeachMemory, FromImagesChecksSizes) {
  std::vector<DifferenceImage> v(2);
  v[0].image = cv::Mat::zeros(192, 256, CV_8UC1);
  v[1].image = cv::Mat::zeros(100, 256, CV_8UC1);
  EXPECT_THROW(TeachMemory::from_images(v, DifferenceParams{}), InputError);
  v.pop_back();
  EXPECT_EQ(TeachMemory::from_images(v, DifferenceParams{})->size(), 1u);
}

// The teach network writes the cache while recording: the file TeachMemoryWriter leaves is the one open() would
// have computed, found by open() without computing anything.
TEST(TeachMemoryWriter, WritesTheCacheFileOpenWouldHaveBuilt) {
  const SyntheticScene scene(320, 240, 800, 9);
  SyntheticSequence seq(scene, 53, 0, 3, 0, 1.0, 4, "tmw");  // 53 frames, tau 5 -> 10 J's
  DifferenceParams p;
  const std::string dir = temp_dir("writer");
  {
    TeachMemoryWriter w(dir, p);
    DifferenceImageBuilder b(p);
    for (size_t f = 0; f < seq.size(); ++f)
      if (auto J = b.push(seq.frame(f), seq.frame_number(f), seq.stamp(f))) w.add(*J);
    ASSERT_EQ(w.size(), 10u);
    EXPECT_THROW(w.finish(seq.identity(), 60), InputError) << "60 frames make 11 J's, not 10";
    const std::string path = w.finish(seq.identity(), seq.size());
    EXPECT_EQ(std::filesystem::path(path).filename().string(), TeachMemory::cache_file_name(seq, p));
  }
  auto loaded = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  EXPECT_TRUE(loaded->from_cache());
  auto computed = TeachMemory::open(seq, p);  // in memory
  ASSERT_EQ(loaded->size(), computed->size());
  for (size_t k = 0; k < computed->size(); ++k) {
    EXPECT_EQ(cv::countNonZero(loaded->image(k) != computed->image(k)), 0) << k;
    const auto a = loaded->info(k), b = computed->info(k);
    EXPECT_EQ(a.first_frame, b.first_frame);
    EXPECT_EQ(a.last_frame, b.last_frame);
    EXPECT_EQ(a.nonzero, b.nonzero);
    EXPECT_EQ(a.last_stamp, b.last_stamp);
    EXPECT_EQ(a.luminance_mean, b.luminance_mean) << k;
    EXPECT_EQ(a.luminance_sd, b.luminance_sd) << k;
    EXPECT_GT(b.luminance_sd, 0.0) << k;
    EXPECT_EQ(std::memcmp(loaded->coarse(k), computed->coarse(k), sizeof(float) * loaded->coarse_width() * loaded->coarse_height()), 0);
    EXPECT_EQ(std::memcmp(loaded->appearance(k), computed->appearance(k), sizeof(float) * kAppearanceWidth * kAppearanceHeight), 0) << k;
  }
  // The teach's contrast for the repeat's contrast match, the same from the file.
  EXPECT_GT(computed->contrast(), 0.0);
  EXPECT_EQ(loaded->contrast(), computed->contrast());
  // Only the cache file is left: the spool is gone.
  size_t files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().extension(), ".bin") << e.path();
  }
  EXPECT_EQ(files, 1u);
  std::filesystem::remove_all(dir);
}

TEST(TeachMemoryWriter, AnUnfinishedWriterLeavesNothingAndOutOfOrderJsAreRefused) {
  const SyntheticScene scene(320, 240, 800, 9);
  SyntheticSequence seq(scene, 21, 0, 3, 0, 1.0, 4, "tmw2");
  DifferenceParams p;
  const std::string dir = temp_dir("writer_unfinished");
  {
    TeachMemoryWriter w(dir, p);
    DifferenceImageBuilder b(p);
    std::vector<DifferenceImage> js;
    for (size_t f = 0; f < seq.size(); ++f)
      if (auto J = b.push(seq.frame(f), seq.frame_number(f), seq.stamp(f))) js.push_back(*J);
    ASSERT_EQ(js.size(), 4u);
    EXPECT_THROW(w.add(js[1]), InputError);
    w.add(js[0]);
    EXPECT_THROW(w.add(js[0]), InputError);
  }  // a run that failed before finish()
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  auto m = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  EXPECT_FALSE(m->from_cache());
  std::filesystem::remove_all(dir);
}

// A teach run killed with -9 leaves its spool file; the next writer in that folder removes it (its process is
// gone) but never one of a process still running.
TEST(TeachMemoryWriter, RemovesTheSpoolOfAKilledRun) {
  const std::string dir = temp_dir("writer_spool");
  std::filesystem::create_directories(dir);
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);  // now a pid of no process
  const auto dead = std::filesystem::path(dir) / ("spool." + std::to_string(child) + ".1.tmp");
  const auto alive = std::filesystem::path(dir) / ("spool." + std::to_string(::getppid()) + ".1.tmp");
  std::ofstream(dead) << "x";
  std::ofstream(alive) << "x";
  { TeachMemoryWriter w(dir, DifferenceParams{}); }
  EXPECT_FALSE(std::filesystem::exists(dead));
  EXPECT_TRUE(std::filesystem::exists(alive));
  std::filesystem::remove_all(dir);
}

// Issue 13: the cache had no checksum over its data: 13 000 flipped bytes in the J's were used as they were,
// and changed the estimates without a word. A damaged header, key or index is now recomputed at open; a damaged
// J or coarse descriptor is refused, naming the file, on its first use (checked lazily, so that a cache larger
// than RAM is still read only where a run looks).
TEST(TeachMemory, ADamagedCacheIsNeverUsed) {
  const SyntheticScene scene(320, 240, 800, 5);
  SyntheticSequence seq(scene, 52, 0, 3, 0, 1.0, 1, "tm-damage");
  DifferenceParams p;
  const std::string dir = temp_dir("damage");
  auto built = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
  ASSERT_FALSE(built->from_cache());
  ASSERT_EQ(built->size(), 10u);
  const cv::Mat j3 = built->image(3).clone();
  const std::string path = built->path();
  const long size = static_cast<long>(std::filesystem::file_size(path));
  // Layout (teach_memory.cpp): header, key, entries, descriptors (coarse then appearance, per J), then the J's,
  // each block 64-byte aligned.
  const long stride = (static_cast<long>(built->width()) * built->height() + 63) / 64 * 64;
  const long appearance_bytes = static_cast<long>(kAppearanceWidth) * kAppearanceHeight * 4;
  const long coarse_bytes = static_cast<long>(built->coarse_width()) * built->coarse_height() * 4 + appearance_bytes;
  const long images = size - 10 * stride;
  auto flip = [&](long offset) {
    FILE* f = std::fopen(path.c_str(), "r+b");
    ASSERT_TRUE(f);
    std::fseek(f, offset, SEEK_SET);
    const int c = std::fgetc(f);
    std::fseek(f, offset, SEEK_SET);
    std::fputc(c ^ 0x10, f);
    std::fclose(f);
  };
  built.reset();

  flip(images + 3 * stride + 1000);  // a pixel of J 3
  {
    auto m = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
    EXPECT_TRUE(m->from_cache());
    EXPECT_EQ(cv::countNonZero(m->image(2) != m->image(2)), 0);  // the others are fine
    try {
      (void)m->image(3);
      ADD_FAILURE() << "a damaged J was handed out";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("teach image 3 in the cache file " + path + " is damaged"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW((void)m->coarse(3));  // its descriptors are checked apart (a search reads them, not the J's)
  }
  flip(images + 3 * stride + 1000);  // repaired
  flip(images - (10 - 7) * coarse_bytes + 8);  // the coarse descriptor of J 7
  {
    auto m = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
    EXPECT_NO_THROW((void)m->image(3));
    EXPECT_NO_THROW((void)m->image(7));
    try {
      (void)m->coarse(7);
      ADD_FAILURE() << "a damaged descriptor was handed out";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("teach image 7's descriptors in the cache file " + path + " is damaged"), std::string::npos) << e.what();
    }
  }
  flip(images - (10 - 7) * coarse_bytes + 8);
  flip(images - (10 - 5) * coarse_bytes - 20);  // the appearance of J 4 (the last floats of its block)
  {
    auto m = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
    EXPECT_NO_THROW((void)m->coarse(5));
    EXPECT_THROW((void)m->appearance(4), Error);
  }
  flip(images - (10 - 5) * coarse_bytes - 20);
  // The entry table (10 entries of 64 bytes, 64-aligned, just before the coarse descriptors), then the key.
  for (const long offset : {images - 10 * coarse_bytes - 512 + 20, 200L}) {
    flip(offset);
    auto m = TeachMemory::open(seq, p, TeachMemoryOptions{dir});
    EXPECT_FALSE(m->from_cache()) << offset;
    EXPECT_NE(m->cache_note().find("recomputed"), std::string::npos) << offset << ": " << m->cache_note();
    EXPECT_EQ(cv::countNonZero(m->image(3) != j3), 0);
  }
  auto clean = TeachMemory::open(seq, p, TeachMemoryOptions{dir});  // the recomputed file is whole again
  EXPECT_TRUE(clean->from_cache());
  EXPECT_EQ(clean->cache_note(), "");
  for (size_t k = 0; k < clean->size(); ++k) EXPECT_NO_THROW((void)clean->image(k));
  std::filesystem::remove_all(dir);
}
