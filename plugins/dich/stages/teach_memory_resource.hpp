// The teach memory resource: one teach record loaded once, its difference images computed once (and cached
// next to the record), shared by the pairing and shift stages.
#pragma once

#include <memory>

#include <dichflow/stage.hpp>

#include "dich/teach_memory.hpp"

namespace dich::stages {

class TeachMemoryResource : public dichflow::Resource {
 public:
  static dichflow::ResourceSpec spec();
  void configure(const dichflow::Config& c) override;
  const std::shared_ptr<const dich::TeachMemory>& memory() const { return memory_; }
  const dich::DifferenceParams& params() const { return params_; }
  const std::string& source() const { return source_; }

 private:
  std::shared_ptr<const dich::TeachMemory> memory_;
  dich::DifferenceParams params_;
  std::string source_;
};

}  // namespace dich::stages
