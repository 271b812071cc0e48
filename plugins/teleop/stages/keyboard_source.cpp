// teleop.keyboard: velocity commands from the keyboard (teach step) or from a key script (tests).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plugin.hpp>

#include "dichflow/teleop/keys.hpp"
#include "dichflow/teleop/script.hpp"
#include "dichflow/teleop/terminal.hpp"

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
using dichflow::msgs::VelocityCommand;
namespace tp = dichflow::teleop;
using Clock = std::chrono::steady_clock;

class Keyboard : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("teleop.keyboard",
                "Keyboard teleoperation: w/q/e/a/d/s and arrows drive, Esc or Ctrl-D quits (a final stop, then the "
                "graph stops); commands are re-sent at `rate` for the drive's watchdog");
    s.source().output<VelocityCommand>("command", "the current command; stop=true once, on quit");
    s.param<std::string>("mode", "terminal", "terminal: raw keys from stdin (a tty); script: keys from `script`")
        .choices({"terminal", "script"});
    s.param<std::string>("script", "",
                         "script mode: key script file, one `TOKEN [HOLD_SECONDS]` per line (plugins/teleop/README.md); "
                         "the end of the script quits")
        .path();
    s.param<std::string>("pace", "realtime",
                         "script mode: realtime waits out the holds; fast emits the same frames at once, stamped "
                         "with the script time")
        .choices({"realtime", "fast"});
    s.param<double>("v", 0.3, "forward speed (thesis Table 5.1)").range(0.0, 5.0).unit("m/s");
    s.param<double>("omega", 0.3, "turn rate while driving forward-left / forward-right").range(0.0, 10.0).unit("rad/s");
    s.param<double>("spin_omega", 0.5, "turn rate when spinning in place").range(0.0, 10.0).unit("rad/s");
    s.param<double>("hold_timeout", 0.0,
                    "0 = latched (a key holds until another key); > 0 = dead-man: stop this long after the last "
                    "key (hold the key; terminal auto-repeat starts after ~0.5 s, so use >= 0.6)")
        .range(0.0, 60.0).unit("s");
    s.param<double>("rate", 10.0, "re-send the current command this often, so the drive's watchdog stays fed (0 = only on changes)")
        .range(0.0, 1000.0).unit("Hz");
    return s;
  }

  void configure(const Config& c) override {
    name_ = c.name();
    script_mode_ = c.get<std::string>("mode") == "script";
    fast_ = c.get<std::string>("pace") == "fast";
    params_.v = c.get<double>("v");
    params_.turn_omega = c.get<double>("omega");
    params_.spin_omega = c.get<double>("spin_omega");
    params_.hold_timeout_s = c.get<double>("hold_timeout");
    const double rate = c.get<double>("rate");
    resend_s_ = rate > 0 ? 1.0 / rate : std::numeric_limits<double>::infinity();
    const std::string file = c.get<std::string>("script");
    if (script_mode_) {
      if (file.empty()) throw std::invalid_argument("mode script needs the `script` parameter (a key script file)");
      script_ = tp::parse_script_file(file);  // errors name the line
      script_file_ = file;
    } else if (c.was_set("script") || c.was_set("pace")) {
      throw std::invalid_argument("`script` and `pace` apply to mode: script");
    }
  }

  void start() override {
    state_ = tp::TeleopState(params_);
    last_sent_.reset();
    next_resend_ = 0;
    last_press_ = -1;
    done_ = false;
    vnow_ = 0;
    if (!script_mode_) {
      if (!isatty(STDIN_FILENO))
        throw std::runtime_error("teleop.keyboard needs a terminal (stdin is not a tty); use mode: script");
      // The terminal comes back on every exit path: stop(), the destructor (RawTerminal), the second-Ctrl-C
      // emergency exit (hook below) and a plain exit() (atexit).
      tp::RawTerminal::install_atexit();
      source_ = std::make_unique<tp::TerminalKeySource>(STDIN_FILENO);
      hook_ = dichflow::add_emergency_hook([] { tp::RawTerminal::restore_active(); });
      std::cerr << tp::help_text(params_) << "Esc or Ctrl-D: stop and quit; Ctrl-C: stop the graph\n" << std::flush;
    } else {
      timeline_ = tp::script_timeline(script_);
      end_s_ = tp::script_duration(script_);
      next_key_ = 0;
      if (!fast_) source_ = std::make_unique<tp::ScriptedKeySource>(script_);
      std::cerr << tp::help_text(params_) << "teleop.keyboard '" << name_ << "': playing key script " << script_file_
                << (fast_ ? " (fast)" : " (real time)") << "\n" << std::flush;
    }
    t0_ = Clock::now();
  }

  bool produce(ProcessContext& ctx) override {
    if (done_) return false;
    std::vector<tp::Key> keys;
    double now = 0;
    bool finished = false;
    if (fast_) {
      // Discrete events in script time: the next key, the next re-send, the hold expiry, the script's end.
      double t = end_s_;
      if (next_key_ < timeline_.size()) t = std::min(t, timeline_[next_key_].t_s);
      if (last_sent_) t = std::min(t, next_resend_);
      if (params_.hold_timeout_s > 0 && last_press_ >= 0 && state_.current(vnow_) != tp::Velocity{})
        t = std::min(t, last_press_ + params_.hold_timeout_s + 1e-9);
      now = vnow_ = std::max(vnow_, t);
      // Events closer than 1 ns are one event (re-send times accumulate rounding errors).
      while (next_key_ < timeline_.size() && timeline_[next_key_].t_s <= now + 1e-9) keys.push_back(timeline_[next_key_++].key);
      finished = next_key_ >= timeline_.size() && now >= end_s_ - 1e-9;
      ctx.set_stamp(now);
    } else {
      // Never wait longer than 100 ms (the source contract), nor past the next re-send.
      const double until_resend = last_sent_ ? next_resend_ - elapsed() : 0.0;
      const auto wait = std::chrono::milliseconds(
          static_cast<long>(std::clamp(until_resend, 0.0, 0.1) * 1000.0));
      keys = source_->poll(wait);
      now = elapsed();
      finished = source_->finished();
    }
    bool pressed = false;
    for (const auto& k : keys) {
      if (state_.press(k, now)) {
        pressed = true;
        last_press_ = now;
      }
      if (state_.quit_requested()) break;
    }
    if (state_.quit_requested() || finished) {
      // A final explicit stop, then the graph stops (the drive sees this frame before its stop()).
      ctx.out("command", VelocityCommand{0.0, 0.0, true});
      dichflow::log_info("teleop.keyboard '" + name_ + "': " + (finished && !state_.quit_requested()
                                                                    ? std::string(script_mode_ ? "end of key script" : "terminal closed")
                                                                    : std::string("quit key")) +
                         ": stop");
      ctx.request_stop();
      done_ = true;
      return true;  // outputs of a produce() that returns false are not delivered
    }
    const tp::Velocity cmd = state_.current(now);
    if (pressed || !last_sent_ || cmd != *last_sent_ || now >= next_resend_) {
      ctx.out("command", VelocityCommand{cmd.v, cmd.omega, false});
      last_sent_ = cmd;
      next_resend_ = now + resend_s_;
    }
    return true;
  }

  void stop() override { release_terminal(); }
  ~Keyboard() override { release_terminal(); }

 private:
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }
  void release_terminal() noexcept {
    if (hook_ >= 0) {
      dichflow::remove_emergency_hook(hook_);
      hook_ = -1;
    }
    source_.reset();  // TerminalKeySource's RawTerminal restores the saved settings
  }

  std::string name_, script_file_;
  bool script_mode_ = false, fast_ = false;
  tp::TeleopParams params_;
  double resend_s_ = 0.1;
  tp::Script script_;
  std::vector<tp::TimedKey> timeline_;
  std::size_t next_key_ = 0;
  double end_s_ = 0, vnow_ = 0;
  std::unique_ptr<tp::KeySource> source_;
  tp::TeleopState state_;
  std::optional<tp::Velocity> last_sent_;
  double next_resend_ = 0, last_press_ = -1;
  bool done_ = false;
  int hook_ = -1;
  Clock::time_point t0_;
};

}  // namespace

DICHFLOW_PLUGIN(registry, "teleop", "1.0.0", "Keyboard teleoperation (terminal or key scripts)") {
  registry.stage<Keyboard>();
}
