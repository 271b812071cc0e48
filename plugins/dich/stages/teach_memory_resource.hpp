// The teach memory resource: one teach record loaded once, its difference images computed once (and cached
// next to the record), shared by the pairing and shift stages.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <dichflow/stage.hpp>

#include "dich/teach_memory.hpp"

namespace dichflow::record {
class Reader;
}

namespace dich::stages {

/// The identity a teach record's cache is keyed by (path, frame count, creation time, digest of the frames' CRCs): shared by the resource
/// that reads the cache and dich.teach_cache, which writes it during the teach run.
std::string record_identity(const std::string& dir, const dichflow::record::Reader& reader);
/// The user cache folder for teach memories: ${DICHFLOW_CACHE_DIR:-${XDG_CACHE_HOME:-~/.cache}/dichflow}/dich (not created).
std::string default_cache_dir();

class TeachMemoryResource : public dichflow::Resource {
 public:
  static dichflow::ResourceSpec spec();
  void configure(const dichflow::Config& c) override;
  const std::shared_ptr<const dich::TeachMemory>& memory() const { return memory_; }
  const dich::DifferenceParams& params() const { return params_; }
  const std::string& source() const { return source_; }
  // Mean commanded (v, omega) over the camera frames of teach image k; NaN when the record has none.
  std::pair<double, double> teach_command(std::size_t k) const {
    return k < commands_.size() ? commands_[k] : std::pair<double, double>{NAN, NAN};
  }
  // Distance the teach robot's odometry travelled over the camera frames of teach image k (m); NaN when the record
  // has no odometry.
  double teach_travel(std::size_t k) const { return k < travels_.size() ? travels_[k] : NAN; }

 private:
  std::shared_ptr<const dich::TeachMemory> memory_;
  dich::DifferenceParams params_;
  std::string source_;
  std::vector<std::pair<double, double>> commands_;
  std::vector<double> travels_;
};

}  // namespace dich::stages
