#pragma once

#include <memory>
#include <string>

#include <dichflow/stage.hpp>

#include "dich/difference_image.hpp"
#include "dich/pairing.hpp"
#include "dich/shift.hpp"

namespace dich::stages {

class TeachMemoryResource;

class DifferenceStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;

 private:
  dich::DifferenceParams params_;
  std::unique_ptr<dich::DifferenceImageBuilder> builder_;
  std::string described_;
  bool stretching_ = false;  // the contrast match acted on the last J (logged when that changes)
};

class AroiStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;

 private:
  dich::AroiParams params_;
};

class PairingStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;

 private:
  std::shared_ptr<TeachMemoryResource> memory_;
  dich::SimilarityParams similarity_;
  dich::PairingParams pairing_;
  std::unique_ptr<dich::PairingTracker> tracker_;
  dich::AroiParams aroi_params_;  // the tracker's (those of the first aROIs it got)
  // Status changes are logged (found, lost, tracking again), never every image.
  dich::PairingStatus last_status_ = dich::PairingStatus::warming_up;
  bool said_searching_ = false;
  void report_status(const dich::PairingResult& r);
  void observe_odometry(dichflow::ProcessContext& ctx, const dich::DifferenceImage& repeat);
  std::int64_t last_teach_index_ = -1;  // where the previous J was paired (the odometry's teach speed is taken there)
};

class ShiftStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;

 private:
  std::shared_ptr<TeachMemoryResource> memory_;
  std::unique_ptr<dich::ShiftEstimator> estimator_;
};

class DifferenceViewStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void process(dichflow::ProcessContext& ctx) override;

 private:
  double gain_ = 0;
  int scale_ = 2;
};

}  // namespace dich::stages
