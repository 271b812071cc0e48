// dich.teach_cache: the teach network's side of the teach memory. It computes the difference images of the
// frames as they are recorded and, when the run ends, leaves the cache file the repeat network's
// dich.teach_memory would otherwise compute at its first start (thesis 4.2.1: teach, then repeat at once).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <dichflow/stage.hpp>

#include "dich/difference_image.hpp"
#include "dich/teach_memory.hpp"

namespace dich::stages {

class TeachCacheSink : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;
  void stop() override;

 private:
  void give_up(const std::string& why);

  dich::DifferenceParams params_;
  std::string record_, cache_dir_;
  std::unique_ptr<dich::DifferenceImageBuilder> builder_;
  std::unique_ptr<dich::TeachMemoryWriter> writer_;  // made with the first frame, when the record exists
  std::vector<std::uint64_t> frame_numbers_;  // of the frames seen, checked against the record at the end
  bool failed_ = false;
};

}  // namespace dich::stages
