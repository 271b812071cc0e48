#pragma once

#include "map_columns.hpp"

#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <dichflow/stage.hpp>

#include "dich/evaluation.hpp"

namespace dich::stages {

class TeachMemoryResource;

// One row of route ground truth, in camera frames of the two records.
struct GroundTruthRow {
  double repeat_frame = 0;
  double teach_first = 0, teach_last = 0;  // equal unless the truth is a range
  bool range = false;
  std::optional<double> shift;         // J pixels
  std::optional<double> camera_width;  // camera pixels of the image the shift was measured in (tool format)
};
// What a ground-truth file's shift column means (for the summary): "given" (the ground-truth tool's format) or
// "heading only" (the simulator's: it leaves out the parallax of a lateral offset); "" = no shift column.
std::vector<GroundTruthRow> load_route_ground_truth(const std::string& file, int j_width, std::string* shift_truth = nullptr);

struct ReportSummary {
  std::size_t repeat_images = 0, localized = 0, lost = 0, with_truth = 0;
  std::size_t pairing_correct = 0, pairing_evaluated = 0, shift_correct = 0, shift_evaluated = 0;
  double pairing_mae = NAN, shift_mae = NAN, pairing_fraction = NAN, shift_fraction = NAN;
  // In camera units (docs/accuracy.md): pairing error in teach camera frames, shift error in camera pixels.
  double frame_tolerance = 5;
  dich::TrackingMetrics tracking;  // per difference image, error in teach camera frames
  std::size_t shift_px_evaluated = 0;
  double shift_px_mae = NAN, shift_px_max = NAN;
  // Per ground-truth row ("query"): each row's repeat frame q is scored by the difference image whose frames
  // (first, last] contain it (the first frame of the repeat has none: wrong); for ranges right = the paired
  // image's frames overlap the range, for frames |error| <= frame_tolerance.
  std::size_t query_rows = 0, query_right = 0;
  double query_fraction = NAN;
};

class ReportSink : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec();
  void configure(const dichflow::Config& c) override;
  void start() override;
  void process(dichflow::ProcessContext& ctx) override;
  void stop() override;
  void save_plots();  // similarity_map.png, shift_map.png
  ReportSummary summarize() const;

 private:
  struct Row {
    double j = 0, teach_index = -1, teach_first = 0, teach_last = 0, shift = NAN;
    bool localized = false, guess = false, lost = false, has_shift = false, has_gt = false, gt_range = false;
    double gt_index = NAN, gt_first = NAN, gt_last = NAN, gt_shift = NAN;
    double pairing_error = NAN;  // teach images from the truth (a range: 0 inside, else to its nearer end)
    double pairing_error_frames = NAN;  // the same in teach camera frames (paired J's middle frame; ranges: its frames)
    double shift_error_px = NAN;        // camera pixels (truth with an image width only)
    double repeat_mid = 0;  // middle camera frame of the repeat J
    double repeat_first = 0, repeat_last = 0;  // camera frames of the repeat J
  };
  double teach_index_of_frame(double frame) const;
  std::optional<GroundTruthRow> truth_at(double repeat_frame) const;
  void attach_truth();  // loads the ground truth and fills the rows' truth; writes evaluation.csv

  std::shared_ptr<TeachMemoryResource> memory_;
  std::string out_dir_, gt_file_, title_;
  std::string shift_truth_;  // load_route_ground_truth's kind of shift truth
  bool truth_is_ranges() const { return !gt_.empty() && gt_.front().range; }  // a file has one kind of rows
  double pair_tol_ = 2, shift_tol_ = 4, frame_tol_ = 5;
  bool plots_ = true, svg_ = false;
  std::vector<GroundTruthRow> gt_;
  std::vector<Row> rows_;
  MapColumns sim_columns_, shift_columns_;
  std::ofstream csv_;
};

}  // namespace dich::stages
