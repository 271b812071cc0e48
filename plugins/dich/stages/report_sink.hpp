#pragma once

#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <dichflow/stage.hpp>

namespace dich::stages {

class TeachMemoryResource;

// One row of route ground truth, in camera frames of the two records.
struct GroundTruthRow {
  double repeat_frame = 0;
  double teach_first = 0, teach_last = 0;  // equal unless the truth is a range
  bool range = false;
  std::optional<double> shift;  // J pixels
};
// What a ground-truth file's shift column means (for the summary): "given" (the ground-truth tool's format) or
// "heading only" (the simulator's: it leaves out the parallax of a lateral offset); "" = no shift column.
std::vector<GroundTruthRow> load_route_ground_truth(const std::string& file, int j_width, std::string* shift_truth = nullptr);

struct ReportSummary {
  std::size_t repeat_images = 0, localized = 0, lost = 0, with_truth = 0;
  std::size_t pairing_correct = 0, pairing_evaluated = 0, shift_correct = 0, shift_evaluated = 0;
  double pairing_mae = NAN, shift_mae = NAN, pairing_fraction = NAN, shift_fraction = NAN;
};

class ReportSink : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void start() override;
  void process(dichflow::ProcessContext& ctx) override;
  void stop() override;
  ReportSummary summarize() const;

 private:
  struct Row {
    double j = 0, teach_index = -1, teach_first = 0, teach_last = 0, shift = NAN;
    bool localized = false, lost = false, has_shift = false, has_gt = false, gt_range = false;
    double gt_index = NAN, gt_first = NAN, gt_last = NAN, gt_shift = NAN;
    double pairing_error = NAN;  // teach images from the truth (a range: 0 inside, else to its nearer end)
    double repeat_mid = 0;  // middle camera frame of the repeat J
  };
  struct MapColumnData {
    double x = 0, first_y = 0;
    std::vector<float> values;
  };
  double teach_index_of_frame(double frame) const;
  std::optional<GroundTruthRow> truth_at(double repeat_frame) const;
  void attach_truth();  // loads the ground truth and fills the rows' truth; writes evaluation.csv

  std::shared_ptr<TeachMemoryResource> memory_;
  std::string out_dir_, gt_file_, title_;
  std::string shift_truth_;  // load_route_ground_truth's kind of shift truth
  bool truth_is_ranges() const { return !gt_.empty() && gt_.front().range; }  // a file has one kind of rows
  double pair_tol_ = 2, shift_tol_ = 4;
  bool plots_ = true;
  std::vector<GroundTruthRow> gt_;
  std::vector<Row> rows_;
  std::vector<MapColumnData> sim_columns_, shift_columns_;
  std::ofstream csv_;
};

}  // namespace dich::stages
