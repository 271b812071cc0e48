// Thin adapters from the engine to dich_algo: difference images, aROIs, pairing, shift.
#include "localization_stages.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include <dichflow/log.hpp>
#include <dichflow/msgs/image.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/msgs/route.hpp>

#include "dich/difference_image.hpp"
#include "dich/localizer.hpp"
#include "dich/messages.hpp"
#include "dich_params.hpp"
#include "teach_memory_resource.hpp"

namespace dich::stages {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;

// ---------------------------------------------------------------------------------------------------------
dichflow::StageSpec DifferenceStage::spec() {
  StageSpec s("dich.difference_image",
              "Camera frames -> difference images J (Eq. 3.1-3.3): luminance, log ratio, threshold delta, tau maps summed, scaled to J size");
  s.transform()
      .input<dichflow::msgs::Image>("image", "camera frames (8-bit BGR or grey)")
      .output<dich::msg::Difference>("difference", "one J per tau camera-frame differences (frames tau*k ... tau*k+tau); no result in between");
  declare_difference(s);
  declare_contrast_match(s);
  // The repeat's difference images are compared with the teach memory's: naming it makes a graph whose two sets of
  // difference parameters differ an error when it is loaded (dichflow check), not at the first difference image.
  s.resource("memory", "dich.teach_memory", "optional: the teach memory these difference images are compared with; its difference "
             "parameters must be these, and its contrast is the contrast match's reference")
      .optional()
      .must_agree(difference_param_names());
  return s;
}

void DifferenceStage::configure(const Config& c) {
  params_ = read_difference(c);
  builder_ = std::make_unique<dich::DifferenceImageBuilder>(params_);
  described_ = params_.describe();
  const dich::ContrastMatchParams match = read_contrast_match(c);
  // The match needs the teach's contrast: without a memory (a teach network) there is nothing to match.
  if (match.enabled && !c.get<std::string>("memory").empty()) {
    const double teach = c.resource<TeachMemoryResource>("memory")->memory()->contrast();
    builder_->match_contrast(match, teach);
    if (teach <= 0.0) dichflow::log_warn(c.name() + ": the teach memory knows no contrast: no contrast match");
  }
}

void DifferenceStage::process(ProcessContext& ctx) {
  const auto& img = ctx.in<dichflow::msgs::Image>("image");
  auto j = builder_->push(img.image, img.frame, img.stamp);
  if (!j) return;
  if (const auto* m = builder_->contrast_matcher(); m && (builder_->contrast_gain() != 1.0) != stretching_) {
    // Said when the match starts or stops acting, never every image.
    stretching_ = !stretching_;
    std::ostringstream o;
    o << std::fixed << std::setprecision(3) << "dich.difference_image: at repeat image " << j->index
      << " the repeat's contrast (luminance sd / mean " << m->repeat_contrast() << ", median of the last " << m->params().frames
      << " frames) is " << (stretching_ ? "below " : "back at or above ") << std::setprecision(2) << m->params().ratio
      << " x the teach's (" << std::setprecision(3) << m->teach_contrast() << "): ";
    if (stretching_) o << "its frames are stretched by " << std::setprecision(2) << builder_->contrast_gain() << " (contrast match)";
    else o << "its frames are differenced as they are";
    dichflow::log_info(o.str());
  }
  dich::msg::Difference out;
  out.j = std::move(*j);
  out.params = described_;
  out.camera_width = img.image.cols;
  out.camera_height = img.image.rows;
  ctx.out("difference", std::move(out));
}

// ---------------------------------------------------------------------------------------------------------
dichflow::StageSpec AroiStage::spec() {
  StageSpec s("dich.arois", "Algorithm 1: disjoint regions of interest of highest saliency, in linear time (bucket sort)");
  s.transform()
      .input<dich::msg::Difference>("difference", "repeat difference images")
      .output<dich::msg::Arois>("arois", "the difference image with its aROIs, most salient first");
  declare_aroi(s);
  return s;
}

void AroiStage::configure(const Config& c) { params_ = read_aroi(c); }

void AroiStage::process(ProcessContext& ctx) {
  auto diff = ctx.input("difference").shared<dich::msg::Difference>();
  dich::msg::Arois out;
  out.arois = dich::select_arois(diff->j.image, params_);
  out.difference = std::move(diff);
  out.params = params_;
  ctx.out("arois", std::move(out));
}

// ---------------------------------------------------------------------------------------------------------
dichflow::StageSpec PairingStage::spec() {
  StageSpec s("dich.pairing",
              "Pairs each repeat J with a teach J: aROI similarity (Eq. 3.7-3.8) over a teach window x the last w_r repeat images, "
              "robust trend (RANSAC + refit, Eq. 3.12-3.14)");
  s.transform()
      .input<dich::msg::Arois>("arois", "repeat difference images with their aROIs")
      .sampled_input<dichflow::msgs::Odometry>("odometry", "latest odometry of the repeat robot (optional): its distance per J over the "
                                               "teach's at the paired place is evidence of the trend's rate")
      .output<dich::msg::Pairing>("pairing", "paired teach image, trend (m, b), confidence, lost flag, similarity column");
  s.resource("memory", "dich.teach_memory", "the teach record's difference images");
  declare_pairing(s);
  return s;
}

void PairingStage::configure(const Config& c) {
  memory_ = c.resource<TeachMemoryResource>("memory");
  read_pairing(c, similarity_, pairing_);
}

void PairingStage::process(ProcessContext& ctx) {
  const auto& in = ctx.in<dich::msg::Arois>("arois");
  if (!tracker_) {
    if (in.difference->params != memory_->params().describe())
      throw std::runtime_error("repeat difference images were made with [" + in.difference->params +
                               "] but the teach memory with [" + memory_->params().describe() +
                               "]: give dich.difference_image and dich.teach_memory the same parameters");
    tracker_ = std::make_unique<dich::PairingTracker>(memory_->memory(), in.params, similarity_, pairing_);
    aroi_params_ = in.params;
  }
  // The aROIs dich.arois selected are the tracker's own when made with the same parameters (the tracker was made
  // with the first message's): not selected a second time.
  const bool same = in.params.alpha == aroi_params_.alpha && in.params.max_count == aroi_params_.max_count &&
                    in.params.cutoff == aroi_params_.cutoff;
  observe_odometry(ctx, in.difference->j);
  dich::msg::Pairing out;
  out.result = tracker_->push(in.difference->j, same ? &in.arois : nullptr);
  report_status(out.result);
  last_teach_index_ = out.result.localized ? out.result.teach_index : -1;
  out.repeat = in.difference;
  out.teach_count = static_cast<std::int64_t>(memory_->memory()->size());
  ctx.out("pairing", std::move(out));
}

// The rate in teach images per repeat image is the distance the repeat covers during its J over the distance the
// teach covered during the paired teach J: the repeat's from its odometry's speed and the J's duration (the two
// cameras may run at different rates), the teach's from its record's odometry (its commands where it has none: a
// command is not the speed while the robot accelerates). Only while both move.
void PairingStage::observe_odometry(ProcessContext& ctx, const dich::DifferenceImage& repeat) {
  const auto* odometry = ctx.maybe<dichflow::msgs::Odometry>("odometry");
  if (!odometry || last_teach_index_ < 0) return;
  const auto i = static_cast<std::size_t>(last_teach_index_);
  double teach_distance = memory_->teach_travel(i);
  if (std::isnan(teach_distance)) {
    const dich::TeachImageInfo t = memory_->memory()->info(i);
    teach_distance = std::abs(memory_->teach_command(i).first) * (t.last_stamp - t.first_stamp);
  }
  const double repeat_distance = std::abs(odometry->v) * (repeat.last_stamp - repeat.first_stamp);
  constexpr double kMoving = 1e-3;  // metres per J: below, one of them stands (or a record has no commands: NaN)
  if (teach_distance > kMoving && repeat_distance > kMoving) tracker_->observe_rate(repeat_distance / teach_distance);
}

void PairingStage::report_status(const dich::PairingResult& r) {
  using dich::PairingStatus;
  const bool unsure = r.status == PairingStatus::searching && r.global_search_ran && !said_searching_;
  if (!unsure && r.status == last_status_) return;  // the usual case: nothing to say, nothing built
  const std::string at = "repeat image " + std::to_string(r.repeat_index);
  auto fixed = [](double v, int digits) {
    std::ostringstream o;
    o << std::fixed << std::setprecision(digits) << v;
    return o.str();
  };
  if (unsure) {
    said_searching_ = true;
    dichflow::log_info("dich.pairing: global search not sure yet at " + at + " (confidence " + fixed(r.confidence, 2) + " < " +
                       fixed(pairing_.global.min_confidence, 2) + "); searching again with every new image");
  }
  if (r.status != last_status_) {
    const std::string where = "teach image " + std::to_string(r.teach_index) + " (m " + fixed(r.m, 3) + ", b " + fixed(r.b, 1) + ")";
    if (r.status == PairingStatus::tracking && last_status_ == PairingStatus::searching)
      dichflow::log_info("dich.pairing: global search found the place at " + at + ": " + where + ", confidence " + fixed(r.confidence, 2));
    else if (r.status == PairingStatus::tracking && last_status_ == PairingStatus::lost)
      dichflow::log_info("dich.pairing: tracking again at " + at + ": " + where);
    else if (r.status == PairingStatus::tracking && last_status_ == PairingStatus::uncertain)
      dichflow::log_info("dich.pairing: the evidence agrees with the trend again at " + at + ": " + where);
    else if (r.status == PairingStatus::uncertain && r.weak_evidence)
      dichflow::log_warn("dich.pairing: uncertain at " + at + " (its difference image shows " + fixed(100 * r.evidence, 0) +
                         " % of the changes of the paired teach image, under weak_evidence " + fixed(100 * pairing_.weak_evidence, 0) +
                         " %: a hazy, dim or covered view?; confidence " + fixed(r.confidence, 2) + "); pairing " + where);
    else if (r.status == PairingStatus::uncertain)
      dichflow::log_warn("dich.pairing: uncertain at " + at + " (the immediate fit disagrees with the trend; confidence " +
                         fixed(r.confidence, 2) + "); keeping " + where + " until the evidence confirms or replaces it");
    else if (r.status == PairingStatus::lost)
      dichflow::log_warn("dich.pairing: lost at " + at + " (no consensus in the similarity map); extrapolating the trend from " + where);
  }
  last_status_ = r.status;
}

// ---------------------------------------------------------------------------------------------------------
dichflow::StageSpec ShiftStage::spec() {
  StageSpec s("dich.shift",
              "Horizontal shift between paired teach and repeat J's (Eq. 3.15-3.17): column NCC summed over the last w_r pairs, windowed weighted mean");
  s.transform()
      .input<dich::msg::Pairing>("pairing", "pairings from dich.pairing")
      .output<dich::msg::Shift>("shift", "shift h in J pixels (+ = repeat content to the right) and its likelihood vector; none while not localized")
      .output<dichflow::msgs::LocalizationEstimate>("estimate", "teach index, shift, confidence and lost flag, for steering (every J)");
  s.resource("memory", "dich.teach_memory", "the teach record's difference images");
  declare_shift(s);
  return s;
}

void ShiftStage::configure(const Config& c) {
  memory_ = c.resource<TeachMemoryResource>("memory");
  estimator_ = std::make_unique<dich::ShiftEstimator>(read_shift(c));
}

void ShiftStage::process(ProcessContext& ctx) {
  const auto& p = ctx.in<dich::msg::Pairing>("pairing");
  dichflow::msgs::LocalizationEstimate est;
  est.teach_index = p.result.teach_index;
  est.teach_count = p.teach_count;
  est.confidence = p.result.confidence;
  est.stamp = p.repeat->j.last_stamp;
  // Uncertain (the evidence contradicts the trend) is not lost: its lower confidence tells the steering
  // (steering.dich's min_confidence). Stopping on it would be a trap: a standing camera makes no difference
  // images, so nothing could ever confirm the trend again (measured: the simulated converge run stopped after 1 m).
  // A guess of the global search (not yet confirmed) is shown and scored, but counts as lost for the steering,
  // and it has no heading: the shift's history is built from confirmed pairs only.
  est.lost = p.result.lost || !p.result.localized || p.result.guess;
  if (p.result.localized) std::tie(est.teach_v, est.teach_omega) = memory_->teach_command(static_cast<std::size_t>(p.result.teach_index));
  if (p.result.localized && !p.result.guess) {
    dich::msg::Shift s;
    s.result = dich::shift_for_pairing(*estimator_, p.result, *memory_->memory(), p.repeat->j.image);
    s.repeat_index = p.result.repeat_index;
    s.teach_index = p.result.teach_index;
    est.shift_px = s.result.h;
    ctx.out("shift", std::move(s));
  }
  ctx.out("estimate", est);
}

// ---------------------------------------------------------------------------------------------------------
dichflow::StageSpec DifferenceViewStage::spec() {
  StageSpec s("dich.difference_view", "Difference images as viewable images (thesis Fig 3.2 shading: darker = more change), for io.display or writers");
  s.transform()
      .concurrent()
      .input<dich::msg::Difference>("difference", "difference images")
      .output<dichflow::msgs::Image>("image", "8-bit grey image of J, frame = the J's last camera frame");
  s.param<double>("gain", 0.0, "grey levels per change count; 0 = scale the largest possible count (tau * area levels) to black").min(0);
  s.param<std::int64_t>("scale", 2, "enlargement factor for viewing").range(1, 8);
  return s;
}

void DifferenceViewStage::configure(const Config& c) {
  gain_ = c.get<double>("gain");
  scale_ = c.get<int>("scale");
}

void DifferenceViewStage::process(ProcessContext& ctx) {
  const auto& d = ctx.in<dich::msg::Difference>("difference");
  double max_value = 0;
  cv::minMaxLoc(d.j.image, nullptr, &max_value);
  const double gain = gain_ > 0 ? gain_ : 255.0 / std::max(1.0, max_value);
  cv::Mat grey;
  d.j.image.convertTo(grey, CV_8U, -gain, 255.0);  // 0 changes -> white, many -> black
  if (scale_ > 1) cv::resize(grey, grey, cv::Size(), scale_, scale_, cv::INTER_NEAREST);
  ctx.out("image", dichflow::msgs::Image{grey, d.j.last_frame, d.j.last_stamp});
}

}  // namespace dich::stages
