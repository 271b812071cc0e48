#include "dich/teach_memory.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace dich {
namespace {

constexpr char kMagic[8] = {'D', 'I', 'C', 'H', 'T', 'M', '0', '1'};
// Version 2 added the checks, version 3 fixed their handling of a block's last bytes, version 4 added the
// appearance descriptor after each coarse descriptor, version 5 checked a J and its descriptors apart (a global
// search reads every descriptor and only a few J's; one check over both read the whole file), version 6 adds the
// luminance mean and sd of each J's last frame to its entry (the teach's contrast, for the repeat's contrast
// match); files of other versions are not read (the key text changes with the version, so they are simply not
// found) and are rebuilt.
constexpr std::uint32_t kVersion = 6;
// Floats per teach image after its coarse descriptor: the standardised appearance thumbnail.
constexpr size_t kAppearanceFloats = static_cast<size_t>(kAppearanceWidth) * kAppearanceHeight;

struct Header {
  char magic[8];
  std::uint32_t version;
  std::uint32_t width, height, coarse_w, coarse_h;
  std::uint32_t appearance_floats;  // after each coarse descriptor (kAppearanceFloats)
  std::uint64_t count;
  std::uint64_t key_hash;
  std::uint64_t key_offset, key_len;
  std::uint64_t entries_offset, coarse_offset, images_offset, image_stride, file_size;
  std::uint64_t checksum;  // of the header (this field zero), the key and the entry table: checked at open
};

struct Entry {
  std::uint64_t index, first_frame, last_frame;
  double first_stamp, last_stamp;
  std::uint32_t nonzero;
  std::uint32_t image_check;       // image_check() of this J: checked on its first use
  std::uint32_t descriptor_check;  // descriptor_check() of its descriptors: checked on their first use
  float luminance_mean;  // DifferenceImage::luminance_mean and _sd (sd 0 = not known)
  float luminance_sd;
  std::uint32_t reserved;
};
static_assert(sizeof(Entry) == 64);

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

size_t align64(size_t x) { return (x + 63) & ~size_t(63); }

// A checksum of the whole store: four independent multiply-rotate lanes over 8-byte words, ~8 GB/s, so checking a
// cache at open costs a few ms per 100 MB. Guards against damage on disk (a flipped byte would otherwise become a
// wrong J and silently different estimates), not against an adversary.
std::uint64_t store_checksum(const std::uint8_t* base, size_t size) {
  constexpr std::uint64_t kMul = 0x9E3779B97F4A7C15ULL;
  auto mix = [](std::uint64_t acc, std::uint64_t w) {
    acc ^= w * 0xC2B2AE3D27D4EB4FULL;
    acc = (acc << 31) | (acc >> 33);
    return acc * kMul;
  };
  std::uint64_t a = 1, b = 2, c = 3, d = 4;
  size_t i = 0;
  for (; i + 32 <= size; i += 32) {
    std::uint64_t w[4];
    std::memcpy(w, base + i, 32);
    a = mix(a, w[0]);
    b = mix(b, w[1]);
    c = mix(c, w[2]);
    d = mix(d, w[3]);
  }
  // The last size % 32 bytes one by one, each with its position (OR-ing them into one word let one byte mask
  // a flip in another).
  std::uint64_t h = mix(mix(mix(mix(static_cast<std::uint64_t>(size), a), b), c), d);
  for (size_t k = 0; i + k < size; ++k) h = mix(h, static_cast<std::uint64_t>(base[i + k]) | (static_cast<std::uint64_t>(k) << 8));
  return h;
}

// The checksum of a store's header (its checksum field taken as zero), key and entry table. Checked at every
// open: they decide where everything else is read. The J's themselves are checked one by one on first use
// (image_check, descriptor_check), so that opening a cache larger than RAM still reads only the pages a run uses.
std::uint64_t header_checksum(const std::uint8_t* base, const Header& stored) {
  Header h = stored;
  h.checksum = 0;
  const std::uint64_t head = store_checksum(reinterpret_cast<const std::uint8_t*>(&h), sizeof h);
  const size_t table_end = h.entries_offset + h.count * sizeof(Entry);
  const std::uint64_t rest = store_checksum(base + sizeof h, table_end - sizeof h);
  return head ^ (rest * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL);
}

// Bytes per teach image of the descriptor block: the coarse descriptor, then the appearance.
size_t descriptor_bytes(const Header& h) {
  return (static_cast<size_t>(h.coarse_w) * h.coarse_h + h.appearance_floats) * sizeof(float);
}

// 32-bit checks of teach image k: of its J bytes, and of its descriptors (the index mixed in, so that a block
// copied to another place does not pass).
std::uint32_t fold_check(std::uint64_t sum, size_t k, std::uint64_t salt) {
  const std::uint64_t x = (sum * 0x9E3779B97F4A7C15ULL) ^ k ^ salt;
  return static_cast<std::uint32_t>(x ^ (x >> 32));
}
std::uint32_t image_check(const std::uint8_t* base, const Header& h, size_t k) {
  return fold_check(store_checksum(base + h.images_offset + k * h.image_stride, static_cast<size_t>(h.width) * h.height), k, 0);
}
std::uint32_t descriptor_check(const std::uint8_t* base, const Header& h, size_t k) {
  const size_t bytes = descriptor_bytes(h);
  return fold_check(store_checksum(base + h.coarse_offset + k * bytes, bytes), k, 0xD35C000000000000ULL);
}

// Fills in every entry's image check, then the header's checksum (the header must already be in place).
void seal(std::uint8_t* base, const Header& h) {
  for (size_t k = 0; k < h.count; ++k) {
    Entry e;
    std::memcpy(&e, base + h.entries_offset + k * sizeof(Entry), sizeof e);
    e.image_check = image_check(base, h, k);
    e.descriptor_check = descriptor_check(base, h, k);
    e.reserved = 0;
    std::memcpy(base + h.entries_offset + k * sizeof(Entry), &e, sizeof e);
  }
  Header sealed = h;
  sealed.checksum = header_checksum(base, h);
  std::memcpy(base, &sealed, sizeof sealed);
}

std::string key_text(const std::string& identity, const DifferenceParams& p, size_t frames) {
  return "dich-teach-v6|" + identity + "|" + p.describe() + "|frames=" + std::to_string(frames);
}

struct Layout {
  Header h{};
  size_t total = 0;
};

Layout make_layout(size_t count, const DifferenceParams& p, const std::string& key) {
  Layout L;
  Header& h = L.h;
  std::memcpy(h.magic, kMagic, 8);
  h.version = kVersion;
  h.width = static_cast<std::uint32_t>(p.width);
  h.height = static_cast<std::uint32_t>(p.height);
  h.coarse_w = static_cast<std::uint32_t>((p.width + TeachMemory::kCoarseBlock - 1) / TeachMemory::kCoarseBlock);
  h.coarse_h = static_cast<std::uint32_t>((p.height + TeachMemory::kCoarseBlock - 1) / TeachMemory::kCoarseBlock);
  h.appearance_floats = static_cast<std::uint32_t>(kAppearanceFloats);
  h.count = count;
  h.key_hash = fnv1a(key);
  h.key_offset = align64(sizeof(Header));
  h.key_len = key.size();
  h.entries_offset = align64(h.key_offset + key.size());
  h.coarse_offset = align64(h.entries_offset + count * sizeof(Entry));
  h.image_stride = align64(static_cast<size_t>(p.width) * p.height);
  h.images_offset = align64(h.coarse_offset + count * descriptor_bytes(h));
  h.file_size = h.images_offset + count * h.image_stride;
  L.total = h.file_size;
  return L;
}

// The table entry of J as teach image k.
Entry make_entry(const DifferenceImage& J, size_t k) {
  std::uint32_t nz = 0;
  for (int r = 0; r < J.image.rows; ++r) {
    const std::uint8_t* p = J.image.ptr<std::uint8_t>(r);
    for (int c = 0; c < J.image.cols; ++c) nz += p[c] != 0;
  }
  Entry e{};
  e.index = k;
  e.first_frame = J.first_frame;
  e.last_frame = J.last_frame;
  e.first_stamp = J.first_stamp;
  e.last_stamp = J.last_stamp;
  e.nonzero = nz;
  const bool known = std::isfinite(J.luminance_sd) && J.luminance_sd > 0.0 && std::isfinite(J.luminance_mean);
  e.luminance_mean = known ? static_cast<float>(J.luminance_mean) : 0.0f;
  e.luminance_sd = known ? static_cast<float>(J.luminance_sd) : 0.0f;
  return e;
}

// The descriptors of J stored after its entry: coarse, then appearance (zeros when J carries none).
std::vector<float> descriptors(const DifferenceImage& J) {
  std::vector<float> d;
  coarse_descriptor(J.image, d);
  const size_t c = d.size();
  d.resize(c + kAppearanceFloats);
  appearance_descriptor(J.appearance, d.data() + c);
  return d;
}

// Stores J as teach image k into the store slots (image, entry, descriptors).
void fill_slot(const DifferenceImage& J, std::uint8_t* base, const Header& h, size_t k) {
  std::uint8_t* img = base + h.images_offset + k * h.image_stride;
  for (int r = 0; r < J.image.rows; ++r)
    std::memcpy(img + static_cast<size_t>(r) * J.image.cols, J.image.ptr<std::uint8_t>(r), J.image.cols);
  const Entry e = make_entry(J, k);
  std::memcpy(base + h.entries_offset + k * sizeof(Entry), &e, sizeof e);
  const std::vector<float> d = descriptors(J);
  std::memcpy(base + h.coarse_offset + k * descriptor_bytes(h), d.data(), d.size() * sizeof(float));
}

void compute_all(const FrameSequence& seq, const DifferenceParams& p, size_t count, std::uint8_t* base,
                 const Header& h, bool parallel) {
  const size_t tau = static_cast<size_t>(p.tau);
  auto check = [&](const DifferenceImage& J) {
    if (J.image.cols != p.width || J.image.rows != p.height) throw InputError("teach memory: bad J size");
  };
  // Teach images first .. last-1 as one stream: frames tau*first ... tau*last, each read once into one buffer.
  auto build_range = [&](size_t first, size_t last) {
    DifferenceImageBuilder b(p);
    cv::Mat frame;
    for (size_t f = tau * first; f <= tau * last; ++f) {
      seq.read(f, frame);
      if (auto J = b.push(frame, seq.frame_number(f), seq.stamp(f))) {
        check(*J);
        J->index = first + J->index;
        fill_slot(*J, base, h, J->index);
      }
    }
  };
  if (parallel && seq.concurrent_frames() && count > 1) {
    // J_k depends only on frames tau*k ... tau*k+tau, so runs of teach images are independent tasks. Runs of 8
    // read the frame shared by two neighbours once in 8 instead of twice, and leave enough tasks to balance.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 8),
                      [&](const tbb::blocked_range<size_t>& r) { build_range(r.begin(), r.end()); });
  } else {
    build_range(0, count);
  }
}

std::string errno_text() { return std::strerror(errno); }

// Writes a complete store to `path`: through a writable mapping of a temporary file, the header last, synced,
// then renamed into place, so a crash never leaves a half-written file that looks valid.
void write_store(const std::string& path, const Layout& L, const std::string& key,
                 const std::function<void(std::uint8_t*)>& fill_slots) {
  std::error_code ec;
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("teach memory: cannot create " + tmp + ": " + errno_text());
  if (ftruncate(fd, static_cast<off_t>(L.total)) != 0) {
    const std::string err = errno_text();
    ::close(fd);
    std::filesystem::remove(tmp, ec);
    throw Error("teach memory: cannot size " + tmp + ": " + err);
  }
  void* addr = mmap(nullptr, L.total, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  if (addr == MAP_FAILED) {
    std::filesystem::remove(tmp, ec);
    throw Error("teach memory: cannot map " + tmp + ": " + errno_text());
  }
  auto* base = static_cast<std::uint8_t*>(addr);
  try {
    std::memcpy(base + L.h.key_offset, key.data(), key.size());
    fill_slots(base);
    std::memcpy(base, &L.h, sizeof L.h);
    seal(base, L.h);
    if (msync(addr, L.total, MS_SYNC) != 0) throw Error("teach memory: cannot write " + tmp + ": " + errno_text());
  } catch (...) {
    munmap(addr, L.total);
    std::filesystem::remove(tmp, ec);
    throw;
  }
  munmap(addr, L.total);
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error("teach memory: cannot rename " + tmp + " to " + path);
  }
}

}  // namespace

void coarse_descriptor(const cv::Mat& J, std::vector<float>& out) {
  CV_Assert(J.type() == CV_8UC1);
  const int B = TeachMemory::kCoarseBlock;
  const int cw = (J.cols + B - 1) / B, ch = (J.rows + B - 1) / B;
  out.assign(static_cast<size_t>(cw) * ch, 0.0f);
  for (int r = 0; r < J.rows; ++r) {
    const std::uint8_t* p = J.ptr<std::uint8_t>(r);
    float* o = out.data() + static_cast<size_t>(r / B) * cw;
    for (int c = 0; c < J.cols; ++c) o[c / B] += p[c];
  }
}

std::string TeachMemory::cache_file_name(const FrameSequence& seq, const DifferenceParams& p) {
  return cache_file_name(seq.identity(), seq.size(), p);
}

std::string TeachMemory::cache_file_name(const std::string& identity, size_t frames, const DifferenceParams& p) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx.bin", static_cast<unsigned long long>(fnv1a(key_text(identity, p, frames))));
  return buf;
}

TeachMemory::~TeachMemory() {
  if (map_) munmap(map_, map_size_);
}

void TeachMemory::attach(const std::uint8_t* base, size_t size) {
  Header h;
  if (size < sizeof h) throw Error("teach memory: store too small");
  std::memcpy(&h, base, sizeof h);
  if (std::memcmp(h.magic, kMagic, 8) != 0 || h.version != kVersion || h.file_size != size)
    throw Error("teach memory: not a complete version-1 store");
  base_ = base;
  size_ = size;
  count_ = h.count;
  width_ = static_cast<int>(h.width);
  height_ = static_cast<int>(h.height);
  coarse_w_ = static_cast<int>(h.coarse_w);
  coarse_h_ = static_cast<int>(h.coarse_h);
  descriptor_floats_ = descriptor_bytes(h) / sizeof(float);
  image_stride_ = h.image_stride;
  entries_ = base + h.entries_offset;
  coarse_ = reinterpret_cast<const float*>(base + h.coarse_offset);
  images_ = base + h.images_offset;
  verified_ = std::make_unique<std::atomic<std::uint8_t>[]>(count_);  // all 0: not checked yet
  // The teach's contrast: the median relative contrast of the teach images' last frames where known (the entry
  // table is checked at every open).
  std::vector<double> rc;
  rc.reserve(count_);
  for (size_t k = 0; k < count_; ++k) {
    Entry e;
    std::memcpy(&e, entries_ + k * sizeof(Entry), sizeof e);
    const double c = relative_contrast(e.luminance_mean, e.luminance_sd, params_.log_offset);
    if (c > 0.0) rc.push_back(c);
  }
  contrast_ = 0.0;
  if (!rc.empty()) {
    const auto mid = rc.begin() + static_cast<std::ptrdiff_t>(rc.size() / 2);
    std::nth_element(rc.begin(), mid, rc.end());
    contrast_ = rc.size() % 2 == 1 ? *mid : 0.5 * (*mid + *std::max_element(rc.begin(), mid));
  }
}

void TeachMemory::mark_all_verified() {
  for (size_t k = 0; k < count_; ++k) verified_[k].store(kImageVerified | kDescriptorsVerified, std::memory_order_relaxed);
}

void TeachMemory::verify(size_t k, std::uint8_t part) const {
  if (verified_[k].load(std::memory_order_acquire) & part) return;
  Header h;
  std::memcpy(&h, base_, sizeof h);
  Entry e;
  std::memcpy(&e, entries_ + k * sizeof(Entry), sizeof e);
  // Two threads may both check the same image the first time: harmless, both get the same answer.
  const bool ok = part == kImageVerified ? image_check(base_, h, k) == e.image_check : descriptor_check(base_, h, k) == e.descriptor_check;
  if (!ok)
    throw Error("teach memory: teach image " + std::to_string(k) + (part == kImageVerified ? "" : "'s descriptors") + " in the cache file " +
                (path_.empty() ? std::string("(memory)") : path_) +
                " is damaged (its check does not match): delete the file, or set rebuild: true on the teach memory, to recompute it");
  verified_[k].fetch_or(part, std::memory_order_acq_rel);
}

cv::Mat TeachMemory::image(size_t k) const {
  if (k >= count_) throw InputError("teach memory: image " + std::to_string(k) + " of " + std::to_string(count_));
  verify(k, kImageVerified);
  return cv::Mat(height_, width_, CV_8UC1, const_cast<std::uint8_t*>(images_ + k * image_stride_));
}

TeachImageInfo TeachMemory::info(size_t k) const {
  if (k >= count_) throw InputError("teach memory: info " + std::to_string(k) + " of " + std::to_string(count_));
  Entry e;
  std::memcpy(&e, entries_ + k * sizeof(Entry), sizeof e);
  return TeachImageInfo{e.index, e.first_frame, e.last_frame, e.first_stamp, e.last_stamp, e.nonzero, e.luminance_mean, e.luminance_sd};
}

const float* TeachMemory::coarse(size_t k) const {
  if (k >= count_) throw InputError("teach memory: coarse " + std::to_string(k) + " of " + std::to_string(count_));
  verify(k, kDescriptorsVerified);
  return coarse_ + k * descriptor_floats_;
}

const float* TeachMemory::appearance(size_t k) const {
  return coarse(k) + static_cast<size_t>(coarse_w_) * coarse_h_;
}

size_t TeachMemory::bytes_per_image() const { return image_stride_ + descriptor_floats_ * sizeof(float) + sizeof(Entry); }

std::shared_ptr<const TeachMemory> TeachMemory::from_images(const std::vector<DifferenceImage>& images,
                                                            const DifferenceParams& p) {
  p.validate();
  std::shared_ptr<TeachMemory> m(new TeachMemory());
  m->params_ = p;
  const Layout L = make_layout(images.size(), p, "in-memory");
  m->owned_.assign(L.total, 0);
  std::uint8_t* base = m->owned_.data();
  std::memcpy(base + L.h.key_offset, "in-memory", 9);
  for (size_t k = 0; k < images.size(); ++k) {
    const cv::Mat& J = images[k].image;
    if (J.type() != CV_8UC1 || J.cols != p.width || J.rows != p.height)
      throw InputError("teach memory: image " + std::to_string(k) + " must be CV_8UC1 " + std::to_string(p.width) +
                       "x" + std::to_string(p.height));
    DifferenceImage d = images[k];
    fill_slot(d, base, L.h, k);
  }
  std::memcpy(base, &L.h, sizeof L.h);
  m->attach(base, L.total);
  m->mark_all_verified();  // made here, from the images given
  return m;
}

std::shared_ptr<const TeachMemory> TeachMemory::open(const FrameSequence& seq, const DifferenceParams& p,
                                                     const TeachMemoryOptions& opt) {
  p.validate();
  const size_t frames = seq.size();
  const size_t count = frames >= 1 ? (frames - 1) / static_cast<size_t>(p.tau) : 0;
  const std::string key = key_text(seq.identity(), p, frames);
  const Layout L = make_layout(count, p, key);
  std::shared_ptr<TeachMemory> m(new TeachMemory());
  m->params_ = p;

  if (opt.cache_dir.empty()) {
    m->owned_.assign(L.total, 0);
    std::uint8_t* base = m->owned_.data();
    std::memcpy(base + L.h.key_offset, key.data(), key.size());
    compute_all(seq, p, count, base, L.h, opt.parallel);
    std::memcpy(base, &L.h, sizeof L.h);
    m->attach(base, L.total);
    m->mark_all_verified();  // computed just now, never stored
    return m;
  }

  std::error_code ec;
  std::filesystem::create_directories(opt.cache_dir, ec);
  if (ec) throw Error("teach memory: cannot create cache folder " + opt.cache_dir + ": " + ec.message());
  const std::string path = (std::filesystem::path(opt.cache_dir) / cache_file_name(seq, p)).string();
  m->path_ = path;

  auto map_file = [&](const std::string& file) -> bool {
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    struct stat st {};
    if (fstat(fd, &st) != 0 || static_cast<size_t>(st.st_size) != L.total) {
      ::close(fd);
      return false;
    }
    void* addr = mmap(nullptr, L.total, PROT_READ, MAP_SHARED, fd, 0);
    ::close(fd);
    if (addr == MAP_FAILED) return false;
    const auto* base = static_cast<const std::uint8_t*>(addr);
    Header h;
    std::memcpy(&h, base, sizeof h);
    // Every layout field must be the one these parameters give (not only the size): the offsets decide where
    // images are read from.
    Header expected = L.h;
    expected.checksum = h.checksum;
    const bool ok = std::memcmp(&h, &expected, sizeof h) == 0 && std::memcmp(base + h.key_offset, key.data(), key.size()) == 0;
    if (!ok) {
      // Same name, other content: a damaged file, a hash collision or a format from another version.
      if (std::memcmp(h.magic, kMagic, 8) == 0 && h.version == kVersion)
        m->note_ = "cache file " + file + " does not match this record and these parameters (damaged?): recomputed";
      munmap(addr, L.total);
      return false;
    }
    if (header_checksum(base, h) != h.checksum) {
      munmap(addr, L.total);
      m->note_ = "cache file " + file + " is damaged (the checksum of its header and index does not match): recomputed";
      return false;
    }
    m->map_ = addr;
    m->map_size_ = L.total;
    m->attach(base, L.total);
    return true;
  };

  if (!opt.rebuild && map_file(path)) {
    m->from_cache_ = true;
    return m;
  }

  write_store(path, L, key, [&](std::uint8_t* base) { compute_all(seq, p, count, base, L.h, opt.parallel); });
  if (!map_file(path)) throw Error("teach memory: cannot map the cache file just written: " + path);
  m->mark_all_verified();  // computed just now
  return m;
}

struct TeachMemoryWriter::Spool {
  std::vector<Entry> entries;
  std::vector<float> coarse;
  std::string images_path;  // the J's, width*height bytes each, in order
  int fd = -1;
};

TeachMemoryWriter::TeachMemoryWriter(std::string cache_dir, const DifferenceParams& params)
    : cache_dir_(std::move(cache_dir)), params_(params), spool_(std::make_unique<Spool>()) {
  params_.validate();
  std::error_code ec;
  std::filesystem::create_directories(cache_dir_, ec);
  if (ec) throw Error("teach memory: cannot create cache folder " + cache_dir_ + ": " + ec.message());
  // A teach run killed with -9 leaves its spool behind: remove those of processes that no longer exist.
  for (const auto& e : std::filesystem::directory_iterator(cache_dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("spool.", 0) != 0 || e.path().extension() != ".tmp") continue;
    const long pid = std::strtol(name.c_str() + 6, nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) std::filesystem::remove(e.path(), ec);
  }
  spool_->images_path = (std::filesystem::path(cache_dir_) / ("spool." + std::to_string(::getpid()) + "." +
                                                               std::to_string(reinterpret_cast<std::uintptr_t>(this)) + ".tmp")).string();
  spool_->fd = ::open(spool_->images_path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (spool_->fd < 0) throw Error("teach memory: cannot create " + spool_->images_path + ": " + errno_text());
}

TeachMemoryWriter::~TeachMemoryWriter() {
  if (spool_->fd >= 0) ::close(spool_->fd);
  std::error_code ec;
  std::filesystem::remove(spool_->images_path, ec);
}

size_t TeachMemoryWriter::size() const { return spool_->entries.size(); }

void TeachMemoryWriter::add(const DifferenceImage& J) {
  const size_t k = size();
  if (J.index != k) throw InputError("teach memory writer: J " + std::to_string(J.index) + " where J " + std::to_string(k) + " was due");
  if (J.image.type() != CV_8UC1 || J.image.cols != params_.width || J.image.rows != params_.height || !J.image.isContinuous())
    throw InputError("teach memory writer: J must be a continuous CV_8UC1 " + std::to_string(params_.width) + "x" +
                     std::to_string(params_.height));
  const size_t bytes = static_cast<size_t>(params_.width) * params_.height;
  if (::pwrite(spool_->fd, J.image.data, bytes, static_cast<off_t>(k * bytes)) != static_cast<ssize_t>(bytes))
    throw Error("teach memory writer: cannot write " + spool_->images_path + ": " + errno_text());
  spool_->entries.push_back(make_entry(J, k));
  const std::vector<float> d = descriptors(J);
  spool_->coarse.insert(spool_->coarse.end(), d.begin(), d.end());
}

std::string TeachMemoryWriter::finish(const std::string& identity, size_t frames) {
  const size_t count = frames >= 1 ? (frames - 1) / static_cast<size_t>(params_.tau) : 0;
  if (count != size())
    throw InputError("teach memory writer: " + std::to_string(frames) + " frames make " + std::to_string(count) +
                     " teach images at tau " + std::to_string(params_.tau) + ", but " + std::to_string(size()) + " were added");
  const std::string key = key_text(identity, params_, frames);
  const Layout L = make_layout(count, params_, key);
  const std::string path = (std::filesystem::path(cache_dir_) / TeachMemory::cache_file_name(identity, frames, params_)).string();
  const size_t bytes = static_cast<size_t>(params_.width) * params_.height;
  write_store(path, L, key, [&](std::uint8_t* base) {
    if (count == 0) return;
    std::memcpy(base + L.h.entries_offset, spool_->entries.data(), count * sizeof(Entry));
    std::memcpy(base + L.h.coarse_offset, spool_->coarse.data(), spool_->coarse.size() * sizeof(float));
    for (size_t k = 0; k < count; ++k)
      if (::pread(spool_->fd, base + L.h.images_offset + k * L.h.image_stride, bytes, static_cast<off_t>(k * bytes)) !=
          static_cast<ssize_t>(bytes))
        throw Error("teach memory writer: cannot read back " + spool_->images_path + ": " + errno_text());
  });
  return path;
}

}  // namespace dich
