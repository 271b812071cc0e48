#include "dich/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dich/similarity.hpp"
#include "image_file.hpp"

namespace dich {

ImageFolderSequence::ImageFolderSequence(const std::string& folder, double fps) : fps_(fps) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw InputError("image folder not found: " + folder);
  for (const auto& e : fs::directory_iterator(folder)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png")) files_.push_back(e.path().string());
  }
  std::sort(files_.begin(), files_.end());
  std::ostringstream id;
  id << "folder:" << fs::absolute(folder).string();
  for (const auto& f : files_)
    id << "|" << fs::path(f).filename().string() << ":" << fs::file_size(f, ec) << ":"
       << fs::last_write_time(f, ec).time_since_epoch().count();
  identity_ = id.str();
}

cv::Mat ImageFolderSequence::frame(size_t i) const {
  if (i >= files_.size()) throw InputError("image folder: frame " + std::to_string(i) + " of " + std::to_string(files_.size()));
  return read_image_file(files_[i]);
}

std::vector<GroundTruthRange> load_ground_truth_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("ground truth: cannot open " + path);
  std::vector<GroundTruthRange> out;
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    GroundTruthRange g;
    if (!(ls >> g.query_frame >> g.first_ref_frame >> g.last_ref_frame)) {
      if (n == 1) continue;  // header
      throw InputError("ground truth: bad line " + std::to_string(n) + " in " + path);
    }
    out.push_back(g);
  }
  return out;
}

namespace {

std::int64_t map_frame(std::uint64_t q, std::uint64_t rf, std::uint64_t rl, const TeachImageInfo& t) {
  if (rl == rf) return static_cast<std::int64_t>(t.last_frame);
  const double f = double(q - rf) / double(rl - rf);
  return static_cast<std::int64_t>(t.first_frame) + std::llround(f * double(t.last_frame - t.first_frame));
}

struct Estimate {
  std::uint64_t first, last;
  bool localized;
  TeachImageInfo teach;
  PairingStatus status;
};

PairingEvaluation score(const std::vector<Estimate>& est, const std::vector<GroundTruthRange>& truth) {
  PairingEvaluation ev;
  ev.frames = truth.size();
  for (const auto& g : truth) {
    FramePairing fp;
    fp.query_frame = g.query_frame;
    for (const Estimate& e : est)
      if (g.query_frame > e.first && g.query_frame <= e.last) {
        fp.status = e.status;
        if (e.localized) {
          fp.estimated = true;
          fp.ref_frame = map_frame(g.query_frame, e.first, e.last, e.teach);
          // Correct when the paired teach J's frame span [first, last] intersects the ground-truth range: the J
          // is made of all those frames, so none of them is a better guess than another.
          fp.correct = e.teach.first_frame <= g.last_ref_frame && e.teach.last_frame >= g.first_ref_frame;
        }
        break;
      }
    ev.estimated += fp.estimated;
    ev.correct += fp.correct;
    ev.per_frame.push_back(fp);
  }
  ev.fraction = ev.frames ? double(ev.correct) / ev.frames : 0.0;
  return ev;
}

}  // namespace

PairingEvaluation evaluate_pairing(const FrameSequence& teach, const FrameSequence& repeat,
                                   const std::vector<GroundTruthRange>& truth, const DifferenceParams& difference,
                                   const LocalizerParams& params, const TeachMemoryOptions& memory) {
  const auto t0 = std::chrono::steady_clock::now();
  auto mem = TeachMemory::open(teach, difference, memory);
  Localizer loc(mem, params);
  DifferenceImageBuilder builder(difference);
  std::vector<Estimate> est;
  for (size_t f = 0; f < repeat.size(); ++f)
    if (auto J = builder.push(repeat.frame(f), repeat.frame_number(f), repeat.stamp(f))) {
      const LocalizationResult r = loc.push(*J);
      est.push_back(Estimate{J->first_frame, J->last_frame, r.pairing.localized, r.pairing.teach, r.pairing.status});
    }
  PairingEvaluation ev = score(est, truth);
  ev.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ev;
}

PairingEvaluation evaluate_single_image(const FrameSequence& teach, const FrameSequence& repeat,
                                        const std::vector<GroundTruthRange>& truth,
                                        const DifferenceParams& difference, const LocalizerParams& params) {
  params.validate();
  const auto t0 = std::chrono::steady_clock::now();
  auto mem = TeachMemory::open(teach, difference);
  std::vector<TeachFeatures> tf;
  for (size_t i = 0; i < mem->size(); ++i) tf.emplace_back(mem->image(i), params.aroi.side(), params.similarity.beta);
  DifferenceImageBuilder builder(difference);
  std::vector<Estimate> est;
  for (size_t f = 0; f < repeat.size(); ++f)
    if (auto J = builder.push(repeat.frame(f), repeat.frame_number(f), repeat.stamp(f))) {
      const RepeatFeatures rf = make_repeat_features(J->image, params.aroi);
      size_t best = 0;
      double bs = -1e300;
      for (size_t i = 0; i < tf.size(); ++i) {
        const double s = similarity(tf[i], rf, params.similarity.border);
        if (s > bs) {
          bs = s;
          best = i;
        }
      }
      est.push_back(Estimate{J->first_frame, J->last_frame, !rf.templates.empty(), mem->info(best), PairingStatus::tracking});
    }
  PairingEvaluation ev = score(est, truth);
  ev.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ev;
}

TrackingMetrics tracking_metrics(const std::vector<ImageOutcome>& images, double tolerance) {
  TrackingMetrics m;
  m.images = images.size();
  double abs_sum = 0;
  std::size_t evaluated = 0, recover_sum = 0;
  bool started = false;      // the first localized image has been seen
  bool in_episode = false;
  std::size_t episode_length = 0;
  for (std::size_t k = 0; k < images.size(); ++k) {
    const ImageOutcome& im = images[k];
    if (im.localized && !im.guess && !m.first_localized) m.first_localized = k + 1;
    if (im.localized && im.guess) ++m.guesses;
    if (im.localized && !im.guess) started = true;  // recovery counts from the first confirmed place
    if (!im.has_truth) continue;
    ++m.with_truth;
    const bool right = im.localized && std::abs(im.error_frames) <= tolerance;
    if (im.localized) {
      abs_sum += std::abs(im.error_frames);
      m.error_max = evaluated ? std::max(m.error_max, std::abs(im.error_frames)) : std::abs(im.error_frames);
      ++evaluated;
    }
    if (right) {
      ++m.right;
      if (!m.first_right) m.first_right = k + 1;
    }
    if (!started) continue;  // before the first localization: that is time to first localization, not recovery
    if (right) {
      if (in_episode) {
        ++m.episodes;
        m.recover_max = std::max(m.recover_max, episode_length);
        recover_sum += episode_length;
        in_episode = false;
      }
    } else {
      if (!in_episode) {
        in_episode = true;
        episode_length = 0;
      }
      ++episode_length;
    }
  }
  if (in_episode) {
    ++m.episodes;
    m.recover_max = std::max(m.recover_max, episode_length);
    recover_sum += episode_length;
    m.unrecovered = true;
  }
  m.fraction = m.with_truth ? static_cast<double>(m.right) / static_cast<double>(m.with_truth) : NAN;
  m.error_mae = evaluated ? abs_sum / static_cast<double>(evaluated) : NAN;
  m.recover_mean = m.episodes ? static_cast<double>(recover_sum) / static_cast<double>(m.episodes) : NAN;
  return m;
}

}  // namespace dich
