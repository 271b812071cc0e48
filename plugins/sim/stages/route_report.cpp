// sim.route_report: how well a repeat run followed the taught path — the x-y plot of teach (dashed) and
// repeat (full) paths (thesis Fig 5.14), lateral error along the route, and a summary with the figures the
// navigation experiments are judged by (convergence distance, maximum error after it, end of route reached).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plot/plot.hpp>

#include "sim/messages.hpp"
#include "sim/route_io.hpp"
#include "stages.hpp"

namespace fs = std::filesystem;

namespace dichflow::sim::stages {

namespace {

class RouteReport : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("sim.route_report",
                "Repeat-run path report: x-y plot of teach (dashed) and repeat (full) paths, lateral error along the route, navigation.yaml");
    s.sink()
        .input<msgs::Pose2D>("pose", "true repeat pose (sim.camera.pose)")
        .input<GroundTruth>("ground_truth", "the pose against the teach path (sim.ground_truth)");
    s.required<std::string>("teach", "teach poses: CSV with x,y,theta (or a teach record: its odometry)").path();
    s.required<std::string>("output", "output directory: path.png, lateral_error.png, navigation.yaml (or `summary`), repeat_path.csv").path();
    // Not summary.yaml: a repeat graph's dich.report writes that into the same output directory.
    s.param<std::string>("summary", "navigation.yaml", "file name of the summary in `output`");
    s.param<double>("threshold", 0.10, "lateral error counted as 'on the route'").min(0).unit("m");
    s.param<std::string>("title", "", "figure title (default: the output directory's name)");
    s.param<bool>("svg", false, "also write every figure as SVG beside its PNG (path.svg, lateral_error.svg: vector, for papers)");
    return s;
  }
  void configure(const Config& c) override {
    teach_ = load_teach_poses(c.get<std::string>("teach"), "auto");
    out_ = c.get<std::string>("output");
    threshold_ = c.get<double>("threshold");
    title_ = c.get<std::string>("title");
    summary_ = c.get<std::string>("summary");
    svg_ = c.get<bool>("svg");
    if (summary_.empty() || fs::path(summary_).has_parent_path())
      throw std::invalid_argument("summary must be a plain file name (it is written into `output`), got '" + summary_ + "'");
    if (title_.empty()) title_ = fs::path(out_).filename().string();
  }
  void start() override { fs::create_directories(out_); }
  void process(ProcessContext& ctx) override {
    const auto& p = ctx.in<msgs::Pose2D>("pose");
    const auto& g = ctx.in<GroundTruth>("ground_truth");
    if (!samples_.empty()) travelled_ += std::hypot(p.x - samples_.back().x, p.y - samples_.back().y);
    samples_.push_back({p.x, p.y, p.theta, g.lateral_error, g.heading_error, g.arc_length, g.along_error, travelled_, ctx.header().stamp});
  }
  void stop() override {
    if (samples_.empty()) return;
    // Convergence: the travelled distance after which |lateral error| stays below the threshold to the end.
    // "After" is by sample, not by distance: a robot standing at the last sample outside the threshold has the
    // same travelled distance at the first one inside it.
    double converged_at = NAN;
    std::size_t first_after = samples_.size();
    for (std::size_t i = samples_.size(); i-- > 0;) {
      if (std::abs(samples_[i].lateral) >= threshold_) {
        if (i + 1 < samples_.size()) {
          first_after = i + 1;
          converged_at = samples_[first_after].travelled;
        }
        break;
      }
      if (i == 0) {
        first_after = 0;
        converged_at = 0;
      }
    }
    double max_after = 0, max_all = 0, sum_after = 0;
    std::size_t n_after = 0;
    for (std::size_t i = 0; i < samples_.size(); ++i) {
      const auto& s = samples_[i];
      max_all = std::max(max_all, std::abs(s.lateral));
      if (i >= first_after) {
        max_after = std::max(max_after, std::abs(s.lateral));
        sum_after += std::abs(s.lateral);
        ++n_after;
      }
    }
    double teach_length = 0;
    for (std::size_t i = 1; i < teach_.poses.size(); ++i)
      teach_length += std::hypot(teach_.poses[i].x - teach_.poses[i - 1].x, teach_.poses[i].y - teach_.poses[i - 1].y);
    const auto& last = samples_.back();
    YAML::Emitter y;
    y.SetDoublePrecision(5);
    auto put = [&y](const char* key, const auto& value) { y << YAML::Key << key << YAML::Value << value; };
    y << YAML::Comment("sim.route_report: metres; lateral error > 0 = left of the teach path") << YAML::BeginMap;
    put("frames", samples_.size());
    put("travelled", travelled_);
    put("teach_length", teach_length);
    put("threshold", threshold_);
    put("initial_lateral_error", samples_.front().lateral);
    put("converged", !std::isnan(converged_at));
    if (!std::isnan(converged_at)) {
      put("converged_after", converged_at);
      // Round-trip digits for the figure that is compared with the threshold (5 digits printed 0.0999996 as 0.1).
      y << YAML::Key << "max_lateral_error_after" << YAML::Value << YAML::DoublePrecision(std::numeric_limits<double>::max_digits10) << max_after;
      put("mean_lateral_error_after", n_after ? sum_after / n_after : 0.0);
    }
    put("max_lateral_error", max_all);
    put("final_lateral_error", last.lateral);
    put("final_heading_error_deg", last.heading * 180 / M_PI);
    put("final_arc_length", last.arc);
    put("remaining_to_end", std::max(0.0, teach_length - last.arc));
    y << YAML::EndMap;
    std::ofstream(fs::path(out_) / summary_) << y.c_str() << '\n';
    {
      std::ofstream csv(fs::path(out_) / "repeat_path.csv");
      csv << "stamp,x,y,theta,lateral_error,heading_error,arc_length,travelled\n" << std::setprecision(7);
      for (auto& s : samples_)
        csv << s.stamp << ',' << s.x << ',' << s.y << ',' << s.theta << ',' << s.lateral << ',' << s.heading << ',' << s.arc << ',' << s.travelled << '\n';
    }
    namespace plot = dichflow::plot;
    plot::PathPlot pp;
    pp.title = title_ + ": teach (dashed) and repeat (full) paths";
    for (auto& t : teach_.poses) pp.teach.push_back({t.x, t.y});
    for (auto& s : samples_) pp.repeat.push_back({s.x, s.y});
    plot::save((fs::path(out_) / "path.png").string(), pp, svg_);
    plot::LinePlot lp;
    lp.title = title_ + ": lateral error along the route";
    lp.x_label = "distance travelled (m)";
    lp.y_label = "lateral error (m)";
    plot::Series err{"lateral error", {}, {-1, -1, -1, -1}, false, false};
    plot::Series hi{"+threshold", {{0, threshold_}, {travelled_, threshold_}}, {160, 160, 160, 0}, true, false};
    plot::Series lo{"-threshold", {{0, -threshold_}, {travelled_, -threshold_}}, {160, 160, 160, 0}, true, false};
    for (auto& s : samples_) err.points.push_back({s.travelled, s.lateral});
    lp.series = {err, hi, lo};
    lp.legend = plot::Corner::TopRight;
    plot::save((fs::path(out_) / "lateral_error.png").string(), lp, svg_);
    std::ostringstream msg;
    msg << std::setprecision(3) << "sim.route_report: " << travelled_ << " m travelled, lateral error " << samples_.front().lateral << " -> "
        << last.lateral << " m, " << (std::isnan(converged_at) ? std::string("never within ") + std::to_string(threshold_).substr(0, 4) + " m"
                                                              : "within " + std::to_string(threshold_).substr(0, 4) + " m after " +
                                                                    std::to_string(converged_at).substr(0, 5) + " m")
        << " -> " << out_;
    dichflow::log_info(msg.str());
  }

 private:
  struct Sample {
    double x, y, theta, lateral, heading, arc, along, travelled, stamp;
  };
  TeachPoses teach_;
  std::string out_, title_, summary_;
  bool svg_ = false;
  double threshold_ = 0.1, travelled_ = 0;
  std::vector<Sample> samples_;
};

}  // namespace

void register_route_report(dichflow::PluginRegistrar& r) { r.stage<RouteReport>(); }

}  // namespace dichflow::sim::stages
