// sim.ground_truth: per frame, where the repeat robot truly is with respect to the taught path.
#include <algorithm>
#include <memory>

#include "dichflow/log.hpp"
#include "sim/messages.hpp"
#include "sim/route.hpp"
#include "sim/route_io.hpp"
#include "sim_world.hpp"
#include "stages.hpp"

namespace dichflow::sim::stages {

namespace {

class GroundTruthStage : public dichflow::Stage {
 public:
  static dichflow::StageSpec spec() {
    dichflow::StageSpec s("sim.ground_truth",
                          "Ground truth of a repeat pose against the teach path: nearest teach index, lateral and heading error, "
                          "expected image shift");
    s.transform()
        .input<msgs::Pose2D>("pose", "true repeat pose (sim.camera `pose`)")
        .output<GroundTruth>("ground_truth", "teach_index, teach_frame, lateral_error (m, left > 0), heading_error (rad, CCW > 0), "
                                             "expected_shift_px, arc_length, along_error");
    s.required<std::string>("teach",
                            "teach poses: a CSV with a header (frame or frame_number optional; pose columns see `columns`), or a "
                            "teach record directory (its frames.csv)")
        .path();
    s.param<std::string>("columns", "auto",
                         "pose columns: plain = x,y,theta; true = true_x,...; gt = gt_x,...; odom = odom_x,odom_y,odom_theta "
                         "(a record's drifting odometry); auto = the first of these present")
        .choices({"auto", "plain", "true", "gt", "odom"});
    s.param<double>("fov", 60.0, "horizontal field of view of the camera the shift refers to").range(1.001, 169.999).unit("deg");
    s.param<std::int64_t>("shift_width", 256, "image width the expected shift is given for (the J image width)").min(1).unit("px");
    s.param<std::int64_t>("window", 0,
                          "search only teach segments within this many indices of the previous frame's (for routes that pass "
                          "near themselves); 0 = the whole path")
        .min(0);
    return s;
  }
  void configure(const dichflow::Config& c) override {
    TeachPoses t = load_teach_poses(c.get<std::string>("teach"), c.get<std::string>("columns"));
    log_info("sim.ground_truth '" + c.name() + "': " + std::to_string(t.poses.size()) + " teach poses from columns " + t.columns);
    frames_ = std::move(t.frames);
    path_ = std::make_unique<TeachPath>(std::move(t.poses));
    hfov_ = deg2rad(c.get<double>("fov"));
    width_ = static_cast<int>(c.get<std::int64_t>("shift_width"));
    window_ = static_cast<std::size_t>(c.get<std::int64_t>("window"));
  }
  void process(dichflow::ProcessContext& ctx) override {
    const Pose2D p = from_msg(ctx.in<msgs::Pose2D>("pose"));
    std::size_t first = 0, last = TeachPath::npos;
    if (window_ > 0 && have_last_) {
      first = last_segment_ > window_ ? last_segment_ - window_ : 0;
      last = last_segment_ + window_ + 1;
    }
    const PathGroundTruth g = path_->locate(p, first, last);
    have_last_ = true;
    last_segment_ = g.segment;
    GroundTruth out;
    out.teach_index = static_cast<std::int64_t>(g.nearest_index);
    out.teach_frame = frames_[g.nearest_index];
    out.lateral_error = g.lateral_error;
    out.heading_error = g.heading_error;
    out.expected_shift_px = heading_to_image_shift_px(g.heading_error, hfov_, width_);
    out.arc_length = g.arc_length;
    out.along_error = g.along_error;
    ctx.out("ground_truth", out);
  }

 private:
  std::unique_ptr<TeachPath> path_;
  std::vector<std::int64_t> frames_;
  double hfov_ = 0;
  int width_ = 256;
  std::size_t window_ = 0, last_segment_ = 0;
  bool have_last_ = false;
};

}  // namespace

void register_ground_truth(dichflow::PluginRegistrar& r) { r.stage<GroundTruthStage>(); }

}  // namespace dichflow::sim::stages
