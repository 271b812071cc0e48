// steering.dich: localisation estimates -> velocity commands (thesis section 3.4), as an engine stage.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <dichflow/csv.hpp>
#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plugin.hpp>

#include "dichflow/steering/steering.hpp"
#include "steering/estimate_msg.hpp"
#ifdef DICHFLOW_STEERING_SHIFT_PEAK
#include "shift_peak_stage.hpp"
#endif

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
using dichflow::msgs::LocalizationEstimate;
namespace st = dichflow::steering;

// The teach record's commands: a CSV with a header naming (at least) teach_index, v, omega, in any order (e.g.
// io.csv's file of a record.reader stream: quoted text columns read as written).
std::map<std::int64_t, st::Twist> load_teach_commands(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open teach_commands file '" + path + "'");
  dichflow::csv::Reader csv(in, path, {.comments = true, .trim = true});
  std::map<std::int64_t, st::Twist> out;
  std::vector<std::string> cells;
  if (!csv.next(cells)) throw std::runtime_error("teach_commands file '" + path + "' is empty (expected a header teach_index,v,omega)");
  const int ci = dichflow::csv::column(cells, "teach_index"), cv = dichflow::csv::column(cells, "v"),
            cw = dichflow::csv::column(cells, "omega");
  if (ci < 0 || cv < 0 || cw < 0)
    throw std::runtime_error(csv.where() + ": the header must name the columns teach_index, v, omega (got '" +
                             dichflow::csv::join(cells) + "')");
  while (csv.next(cells)) {
    const std::string where = csv.where() + ": ";
    const int need = std::max({ci, cv, cw});
    if (static_cast<int>(cells.size()) <= need)
      throw std::runtime_error(where + "expected at least " + std::to_string(need + 1) + " columns, got " +
                               std::to_string(cells.size()));
    std::int64_t index = 0;
    double v = 0, w = 0;
    try {
      std::size_t used = 0;
      index = std::stoll(cells[ci], &used);
      if (used != cells[ci].size()) throw std::invalid_argument("index");
      v = std::stod(cells[cv]);
      w = std::stod(cells[cw]);
    } catch (const std::exception&) {
      throw std::runtime_error(where + "not numbers: '" + dichflow::csv::join(cells) + "'");
    }
    if (index < 0) throw std::runtime_error(where + "teach_index must be >= 0");
    if (!std::isfinite(v) || !std::isfinite(w)) throw std::runtime_error(where + "v and omega must be finite");
    if (!out.emplace(index, st::Twist{v, w}).second)
      throw std::runtime_error(where + "teach_index " + std::to_string(index) + " appears twice");
  }
  return out;
}

class SteeringStage : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("steering.dich",
                "DICH steering (thesis 3.4): turns each localisation estimate into a velocity command; stops at the "
                "end of the route, when lost, and when estimates stop coming");
    s.transform()
        .optional_input<LocalizationEstimate>(
            "estimate",
            "the DICH localiser's estimate, joined per camera frame; a frame without one counts towards lost_timeout")
        .output<dichflow::msgs::VelocityCommand>("command", "(v, omega); stop=true at the end of the route and when lost")
        .output<dichflow::msgs::WheelSpeeds>("wheels", "the same command as wheel speeds (Eq. 3.18-3.19)");
    s.param<std::string>("mode", "thesis",
                         "thesis: constant v, omega = -sign(shift) * omega (Eq. 3.20-3.21); teach_replay: the teach "
                         "record's own (v, omega) at the paired image plus a correction")
        .choices({"thesis", "teach_replay"});
    s.param<double>("v", 0.3, "linear velocity in thesis mode (Table 5.1)").range(-2.0, 2.0).unit("m/s");
    s.param<double>("omega", 0.1, "turn rate in thesis mode and magnitude of the sign correction (Table 5.1)")
        .range(0.0, 5.0).unit("rad/s");
    s.param<double>("dead_zone", 2.0, "|shift| <= this: no turn / no correction (0 = the thesis' exact rule)")
        .range(0.0, 256.0).unit("px");
    s.param<std::int64_t>("end_margin", 3, "stop for good once the paired teach index >= last index - this")
        .range(0, 1000000).unit("images");
    s.param<double>("startup", 3.0, "before the first usable estimate, drive straight at v for at most this long (difference images need motion); 0 = wait stopped")
        .min(0)
        .unit("s");
    s.param<double>("lost_timeout", 1.0, "stop when no usable estimate (none, or lost) arrived for longer than this; until then keep the last command (frame time stamps)")
        .range(0.001, 3600.0).unit("s");
    s.param<double>("min_confidence", 0.0, "estimates with a lower confidence count as lost (0 = off)").range(0.0, 1.0);
    s.param<double>("wheel_distance", 0.32, "distance between the wheels l, for the wheels output (YP-Spur's TREAD)")
        .range(0.01, 10.0).unit("m");
    s.param<std::string>("correction", "sign",
                         "teach_replay: sign = -sign(shift) * omega; proportional = -gain * shift")
        .choices({"sign", "proportional"});
    s.param<double>("gain", 0.01, "teach_replay proportional correction gain").range(0.0, 10.0).unit("rad/s/px");
    s.param<bool>("correct_only_when_straight", false,
                  "teach_replay: correct only where the recorded omega is ~0 (as the thesis author's 2016 code did)");
    s.param<double>("max_omega", 0.0, "clamp |omega| of the output (0 = no clamp)").range(0.0, 20.0).unit("rad/s");
    s.param<std::string>("teach_commands", "",
                         "teach_replay: CSV with a header and columns teach_index,v,omega, one row per teach image (other columns ignored, "
                         "'#' comments allowed); empty = the command each estimate carries (dich.shift takes it from the teach record)")
        .path();
    s.param<bool>("stop_graph_at_end", true, "ask the graph to stop at the end of the route, after emitting the stop command");
    return s;
  }

  void configure(const Config& c) override {
    name_ = c.name();
    p_.mode = c.get<std::string>("mode") == "teach_replay" ? st::Mode::TeachReplay : st::Mode::Thesis;
    p_.v = c.get<double>("v");
    p_.omega0 = c.get<double>("omega");
    p_.dead_zone_px = c.get<double>("dead_zone");
    p_.end_margin = static_cast<std::size_t>(c.get<std::int64_t>("end_margin"));
    p_.lost_timeout_s = c.get<double>("lost_timeout");
    p_.startup_s = c.get<double>("startup");
    p_.correction = c.get<std::string>("correction") == "proportional" ? st::Correction::Proportional : st::Correction::Sign;
    p_.gain = c.get<double>("gain");
    p_.correct_only_when_straight = c.get<bool>("correct_only_when_straight");
    p_.max_omega = c.get<double>("max_omega");
    min_confidence_ = c.get<double>("min_confidence");
    wheel_distance_ = c.get<double>("wheel_distance");
    stop_graph_at_end_ = c.get<bool>("stop_graph_at_end");
    const std::string file = c.get<std::string>("teach_commands");
    if (p_.mode == st::Mode::TeachReplay) {
      // Without a file, each estimate must carry the teach run's command (dich.shift takes it from the teach
      // record through the teach memory).
      if (!file.empty()) {
        teach_commands_ = load_teach_commands(file);
        teach_commands_file_ = file;
      }
    } else if (!file.empty()) {
      dichflow::log_warn("steering.dich '" + name_ + "': teach_commands is ignored in thesis mode");
    }
  }

  void start() override {
    steering_.reset();
    count_ = 0;
    stop_requested_ = false;
    last_reason_.reset();
    first_stamp_.reset();
  }

  void process(ProcessContext& ctx) override {
    const double now = ctx.header().stamp;
    st::Decision d;
    if (const auto* e = ctx.maybe<LocalizationEstimate>("estimate")) {
      if (!steering_) make_steering(*e);
      if (e->teach_count != count_)
        throw std::runtime_error("teach_count changed from " + std::to_string(count_) + " to " +
                                 std::to_string(e->teach_count) + " during the run");
      const bool lost = e->lost || e->confidence < min_confidence_;
      st::Estimate est{now, static_cast<long>(e->teach_index), e->shift_px, lost, std::nullopt};
      if (e->has_teach_command()) est.teach_command = st::Twist{e->teach_v, e->teach_omega};
      d = steering_->update(est);
    } else if (steering_) {
      d = steering_->tick(now);
    } else {
      // No estimate yet, so no teach record length: the startup rule alone (drive straight to give the
      // camera the motion its difference images need).
      if (!first_stamp_) first_stamp_ = now;
      if (p_.startup_s > 0.0 && now - *first_stamp_ <= p_.startup_s) d = st::Decision{st::Twist{p_.v, 0.0}, st::Reason::Startup};
    }
    if (!last_reason_ || (d.stopped() != last_stopped_) || (d.stopped() && d.reason != *last_reason_))
      report(d, ctx.header().frame);
    last_reason_ = d.reason;
    last_stopped_ = d.stopped();

    ctx.out("command", dichflow::msgs::VelocityCommand{d.cmd.v, d.cmd.omega, d.stopped()});
    const st::WheelSpeeds w = st::wheel_speeds(d.cmd, wheel_distance_);
    ctx.out("wheels", dichflow::msgs::WheelSpeeds{w.left, w.right});
    if (d.reason == st::Reason::EndOfRoute && stop_graph_at_end_ && !stop_requested_) {
      stop_requested_ = true;
      ctx.request_stop();  // after the stop command was emitted: it still reaches the drive
    }
  }

 private:
  void make_steering(const LocalizationEstimate& e) {
    if (e.teach_count <= 0)
      throw std::runtime_error("estimate teach_count must be > 0, got " + std::to_string(e.teach_count));
    count_ = e.teach_count;
    std::vector<st::Twist> cmds;
    if (p_.mode == st::Mode::TeachReplay && !teach_commands_file_.empty()) {
      for (std::int64_t i = 0; i < count_; ++i) {
        auto it = teach_commands_.find(i);
        if (it == teach_commands_.end())
          throw std::runtime_error("teach_commands file '" + teach_commands_file_ + "' has no row for teach_index " +
                                   std::to_string(i) + " (the teach record has " + std::to_string(count_) + " images)");
        cmds.push_back(it->second);
      }
      if (static_cast<std::int64_t>(teach_commands_.size()) > count_)
        dichflow::log_warn("steering.dich '" + name_ + "': teach_commands has " + std::to_string(teach_commands_.size()) +
                           " rows for " + std::to_string(count_) + " teach images; the extra rows are ignored");
    }
    steering_ = std::make_unique<st::Steering>(p_, static_cast<std::size_t>(count_), std::move(cmds));
  }

  void report(const st::Decision& d, std::uint64_t frame) {
    const std::string head = "steering.dich '" + name_ + "' frame " + std::to_string(frame) + ": ";
    if (!d.stopped()) {
      if (last_reason_) dichflow::log_info(head + "driving");
      return;
    }
    const std::string why = st::to_string(d.reason);
    if (d.reason == st::Reason::EndOfRoute) dichflow::log_info(head + "end of route: stop");
    else if (d.reason != st::Reason::NoEstimate) dichflow::log_warn(head + "stop (" + why + ")");
  }

  std::string name_;
  st::SteeringParams p_;
  double min_confidence_ = 0, wheel_distance_ = 0.32;
  bool stop_graph_at_end_ = true;
  std::map<std::int64_t, st::Twist> teach_commands_;
  std::string teach_commands_file_;
  std::unique_ptr<st::Steering> steering_;
  std::int64_t count_ = 0;
  bool stop_requested_ = false;
  std::optional<st::Reason> last_reason_;
  std::optional<double> first_stamp_;  // stamp of the first frame, for the startup rule before any estimate
  bool last_stopped_ = false;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "steering", "1.0.0", "DICH steering: localisation estimates to velocity commands") {
  registry.stage<SteeringStage>();
#ifdef DICHFLOW_STEERING_SHIFT_PEAK
  dichflow::steering::stages::register_shift_peak(registry);
#endif
}
