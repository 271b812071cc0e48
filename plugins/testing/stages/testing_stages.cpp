// Stages for testing graphs and the engine itself. Each is small and deterministic.
#include <dichflow/log.hpp>
#include <dichflow/msgs/robot.hpp>
#include <dichflow/plugin.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <unistd.h>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

namespace {

using dichflow::Config;
using dichflow::ProcessContext;
using dichflow::StageSpec;
using dichflow::msgs::Scalar;

// A fixed amount of arithmetic, not a wall-clock wait: it occupies a core like real processing does and takes
// as long as the CPU it gets, so throughput measurements mean something on a shared machine too.
double work_units(std::uint64_t n) {
  double x = 1.0;
  for (std::uint64_t i = 0; i < n; ++i) x = x * 1.0000001 + 1e-9;
  return x;
}

// Work units per microsecond on this machine, measured once (best of a few short runs, to skip interference).
double units_per_us() {
  static const double rate = [] {
    double best = 0;
    for (int rep = 0; rep < 5; ++rep) {
      const std::uint64_t n = 200000;
      auto t0 = std::chrono::steady_clock::now();
      volatile double sink = work_units(n);
      (void)sink;
      double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      best = std::max(best, n / std::max(us, 1e-3));
    }
    return best;
  }();
  return rate;
}

void spin_for(std::chrono::microseconds d) {
  volatile double sink = work_units(static_cast<std::uint64_t>(d.count() * units_per_us()));
  (void)sink;
}

class Counter : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.counter", "Emits value = start, start+step, ... as frames 0..count-1");
    s.source().output<Scalar>("value", "the count");
    s.param<std::int64_t>("count", 10, "number of frames; 0 = until stopped").min(0);
    s.param<double>("start", 0.0, "first value");
    s.param<double>("step", 1.0, "increment per frame");
    s.param<double>("period", 0.0, "seconds between frames (sleeping, interruptible); also the stamp step").min(0).unit("s");
    return s;
  }
  void configure(const Config& c) override {
    count_ = c.get<std::int64_t>("count");
    value_ = c.get<double>("start");
    step_ = c.get<double>("step");
    period_ = c.get<double>("period");
  }
  bool produce(ProcessContext& ctx) override {
    if (count_ > 0 && i_ >= count_) return false;
    if (period_ > 0 && i_ > 0) {
      std::unique_lock lk(mu_);
      cv_.wait_for(lk, std::chrono::duration<double>(period_), [&] { return interrupted_; });
      if (interrupted_) return false;
    }
    ctx.set_stamp(static_cast<double>(i_) * (period_ > 0 ? period_ : 1.0 / 30));
    ctx.out("value", Scalar{value_});
    value_ += step_;
    ++i_;
    return true;
  }
  void interrupt() override {
    std::lock_guard lk(mu_);
    interrupted_ = true;
    cv_.notify_all();
  }

 private:
  std::int64_t count_ = 0, i_ = 0;
  double value_ = 0, step_ = 1, period_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
};

// A source that blocks in produce() like a camera waiting for a frame, until interrupt() is called.
class Blocking : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.blocking_source", "Emits `count` frames, then blocks in produce() until the graph stops (like a camera)");
    s.source().output<Scalar>("value", "frame index");
    s.param<std::int64_t>("count", 1, "frames before blocking").min(0);
    return s;
  }
  void configure(const Config& c) override { count_ = c.get<std::int64_t>("count"); }
  bool produce(ProcessContext& ctx) override {
    if (i_ < count_) {
      ctx.out("value", Scalar{static_cast<double>(i_++)});
      return true;
    }
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return interrupted_; });
    return false;
  }
  void interrupt() override {
    std::lock_guard lk(mu_);
    interrupted_ = true;
    cv_.notify_all();
  }

 private:
  std::int64_t count_ = 1, i_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
};

template <bool Concurrent>
class Work : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s(Concurrent ? "test.work_parallel" : "test.work",
                Concurrent ? "value*factor after `busy` microseconds of CPU work; frames processed in parallel"
                           : "value*factor after `busy` microseconds of CPU work (serial)");
    s.transform().concurrent(Concurrent).input<Scalar>("value", "input").output<Scalar>("value", "input times factor");
    s.param<double>("factor", 1.0, "multiplier");
    s.param<std::int64_t>("busy", 0, "CPU work per frame, in microseconds of an unloaded core (a fixed amount of arithmetic)").min(0).unit("us");
    s.param<std::int64_t>("sleep", 0, "sleep per frame (not CPU)").min(0).unit("ms");
    return s;
  }
  void configure(const Config& c) override {
    factor_ = c.get<double>("factor");
    busy_ = std::chrono::microseconds(c.get<std::int64_t>("busy"));
    sleep_ = std::chrono::milliseconds(c.get<std::int64_t>("sleep"));
  }
  void process(ProcessContext& ctx) override {
    if (busy_.count()) spin_for(busy_);
    if (sleep_.count()) std::this_thread::sleep_for(sleep_);
    ctx.out("value", Scalar{ctx.in<Scalar>("value").value * factor_});
  }

 private:
  double factor_ = 1;
  std::chrono::microseconds busy_{0};
  std::chrono::milliseconds sleep_{0};
};

class Skip : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.skip", "Passes values through, but produces no result for frames with frame % every == phase");
    s.transform().input<Scalar>("value", "input").output<Scalar>("value", "input, or nothing");
    s.param<std::int64_t>("every", 2, "period").min(1);
    s.param<std::int64_t>("phase", 1, "which frames of each period produce nothing").min(0);
    return s;
  }
  void configure(const Config& c) override {
    every_ = c.get<std::int64_t>("every");
    phase_ = c.get<std::int64_t>("phase");
  }
  void process(ProcessContext& ctx) override {
    if (static_cast<std::int64_t>(ctx.header().frame % every_) == phase_) return;
    ctx.out("value", ctx.in<Scalar>("value"));
  }

 private:
  std::int64_t every_ = 2, phase_ = 1;
};

template <bool OptionalB>
class Add : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s(OptionalB ? "test.add_optional" : "test.add",
                OptionalB ? "a + b, joined by frame; b may be missing (then a alone)" : "a + b, joined by frame");
    s.transform().input<Scalar>("a", "first addend");
    if (OptionalB) s.optional_input<Scalar>("b", "second addend (may be absent)");
    else s.input<Scalar>("b", "second addend");
    s.output<Scalar>("sum", "a + b");
    return s;
  }
  void process(ProcessContext& ctx) override {
    double sum = ctx.in<Scalar>("a").value;
    if (auto* b = ctx.maybe<Scalar>("b")) sum += b->value;
    ctx.out("sum", Scalar{sum});
  }
};

class Sampler : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.sample", "value + the latest `side` value received (0 before any)");
    s.transform().input<Scalar>("value", "joined input").sampled_input<Scalar>("side", "latest value, any rate, any source");
    s.output<Scalar>("value", "value + latest side");
    return s;
  }
  void process(ProcessContext& ctx) override {
    const Scalar* side = ctx.maybe<Scalar>("side");
    ctx.out("value", Scalar{ctx.in<Scalar>("value").value + (side ? side->value : 0.0)});
  }
};

class Fail : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.fail", "Passes values through; throws at frame `at` (or in configure/start/stop, for lifecycle tests)");
    s.transform().input<Scalar>("value", "input").output<Scalar>("value", "input");
    s.param<std::int64_t>("at", 3, "frame at which process() throws; -1 never").min(-1);
    s.param<std::string>("phase", "process", "where to throw").choices({"process", "configure", "start", "stop"});
    return s;
  }
  void configure(const Config& c) override {
    at_ = c.get<std::int64_t>("at");
    phase_ = c.get<std::string>("phase");
    if (phase_ == "configure") throw std::runtime_error("configured to fail in configure()");
  }
  void start() override {
    if (phase_ == "start") throw std::runtime_error("configured to fail in start()");
  }
  void stop() override {
    if (phase_ == "stop") throw std::runtime_error("configured to fail in stop()");
  }
  void process(ProcessContext& ctx) override {
    if (phase_ == "process" && at_ >= 0 && ctx.header().frame == static_cast<std::uint64_t>(at_))
      throw std::runtime_error("deliberate failure at frame " + std::to_string(at_));
    ctx.out("value", ctx.in<Scalar>("value"));
  }

 private:
  std::int64_t at_ = 3;
  std::string phase_;
};

// Writes any message's declared fields as one text line per frame, and keeps the line's tokens with the
// numbers behind them, so that a golden comparison can apply a tolerance to real numbers (not to integers, text
// or the frame number).
struct Token {
  std::string text;      // "name=value" (one space-separated piece of the line)
  bool number = false;   // a FieldSink::number(): compared with the tolerance
  double value = 0;
};

class FieldLine : public dichflow::FieldSink {
 public:
  void number(std::string_view n, double v) override {
    std::ostringstream s;
    s.precision(9);
    s << v;
    const std::string text = std::string(n) + "=" + s.str();
    if (text.find(' ') == std::string::npos) tokens.push_back({text, true, v});
    else put_text(text);
    append(text);
  }
  void integer(std::string_view n, std::int64_t v) override {
    const std::string text = std::string(n) + "=" + std::to_string(v);
    put_text(text);
    append(text);
  }
  void text(std::string_view n, std::string_view v) override {
    const std::string text = std::string(n) + "=" + std::string(v);
    put_text(text);
    append(text);
  }
  std::string line;
  std::vector<Token> tokens;

  void put_text(const std::string& text) {
    std::stringstream ss(text);
    for (std::string piece; std::getline(ss, piece, ' ');) tokens.push_back({piece});
  }

 private:
  void append(const std::string& text) { line += (line.empty() ? "" : " ") + text; }
};

FieldLine describe_fields(const ProcessContext& ctx, const dichflow::Message& m) {
  FieldLine f;
  f.put_text("frame=" + std::to_string(ctx.header().frame));
  if (m.type() && m.type()->fields) m.type()->fields(f, m.raw());
  else {
    f.line = "(" + std::string(m.type_name()) + " declares no fields)";
    f.put_text(f.line);
  }
  f.line = "frame=" + std::to_string(ctx.header().frame) + " " + f.line;
  return f;
}

std::string describe(const ProcessContext& ctx, const dichflow::Message& m) { return describe_fields(ctx, m).line; }

// True when the environment asks for golden files to be written (DICHFLOW_UPDATE_GOLDENS=1; `dichflow run
// --update-goldens` sets it), as snapshot-testing tools do with an "update" switch.
bool update_goldens_from_environment() {
  const char* v = std::getenv("DICHFLOW_UPDATE_GOLDENS");
  return v && *v && std::string(v) != "0" && std::string(v) != "false" && std::string(v) != "off";
}

// Golden-file check (like gst-validate's validateflow): compares each frame's fields with the expectation file
// line by line and fails at the first difference, naming both lines. A missing file fails: it is written only when
// an update is asked for, and then only from a run whose sources ended by themselves (a failed or stopped run
// would leave a truncated expectation), atomically (a temporary file renamed over the old one).
class Golden : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.golden",
                "Compares each frame's fields with a golden file; fails when it is missing unless an update is asked for "
                "(update: true, DICHFLOW_UPDATE_GOLDENS=1 or dichflow run --update-goldens)");
    s.sink().any_input("in", "any message type that declares fields");
    s.required<std::string>("file", "golden file: one line per frame, compared token by token").path();
    s.param<bool>("update", false, "write the golden file from this run instead of comparing (also DICHFLOW_UPDATE_GOLDENS=1)");
    s.param<double>("tolerance", 0.0, "absolute tolerance for real-valued fields (integers, text and frame numbers are exact)").min(0);
    s.param<double>("relative_tolerance", 0.0, "relative tolerance for real-valued fields, times |expected|, added to `tolerance`").min(0);
    return s;
  }
  void configure(const Config& c) override {
    file_ = c.get<std::string>("file");
    tolerance_ = c.get<double>("tolerance");
    relative_ = c.get<double>("relative_tolerance");
    writing_ = c.get<bool>("update") || update_goldens_from_environment();
    if (writing_) return;
    std::error_code ec;
    if (!std::filesystem::exists(file_, ec))
      throw std::runtime_error("golden file " + file_ + " does not exist; to write it from this run: dichflow run GRAPH --update-goldens "
                               "(or DICHFLOW_UPDATE_GOLDENS=1, or --set " + c.name() + ".update=true), then review and commit it");
    std::ifstream in(file_);
    if (!in) throw std::runtime_error("golden file " + file_ + " cannot be read");
    std::string line;
    while (std::getline(in, line)) expected_.push_back(line);
  }
  void process(ProcessContext& ctx) override {
    FieldLine actual = describe_fields(ctx, ctx.input("in"));
    if (writing_) {
      lines_.push_back(actual.line);
      return;
    }
    if (n_ >= expected_.size())
      throw std::runtime_error("golden file " + file_ + " has " + std::to_string(expected_.size()) + " lines, but more frames arrived: " + actual.line);
    if (const std::string why = differs(expected_[n_], actual); !why.empty())
      throw std::runtime_error("golden mismatch at line " + std::to_string(n_ + 1) + " of " + file_ + ": " + why + "\n  expected: " + expected_[n_] +
                               "\n  actual:   " + actual.line + "\n  (run with --update-goldens to accept the new output)");
    ++n_;
  }
  void halt() override { halted_ = true; }
  void stop() override {
    if (writing_) {
      if (halted_) {
        dichflow::log_warn("test.golden: " + file_ + " not written: the run was stopped before its sources ended (a failure, a signal or a "
                           "stop request), and " + std::to_string(lines_.size()) + " frames would be a truncated expectation");
        return;
      }
      write_atomically();
      dichflow::log_warn("test.golden: wrote " + std::to_string(lines_.size()) + " lines to " + file_ + "; review and commit it");
    } else if (n_ != expected_.size()) {
      throw std::runtime_error("golden file " + file_ + " expects " + std::to_string(expected_.size()) + " frames, got " + std::to_string(n_));
    }
  }

 private:
  // "" when the lines match: the same tokens, real numbers within the tolerance; otherwise what differs.
  std::string differs(const std::string& expected_line, const FieldLine& actual) const {
    if (expected_line == actual.line) return {};
    std::vector<std::string> expected;
    {
      std::stringstream ss(expected_line);
      for (std::string piece; std::getline(ss, piece, ' ');) expected.push_back(piece);
    }
    if (expected.size() != actual.tokens.size())
      return std::to_string(expected.size()) + " fields expected, " + std::to_string(actual.tokens.size()) + " found";
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const Token& a = actual.tokens[i];
      if (expected[i] == a.text) continue;
      const auto eq = a.text.find('=');
      if (a.number && expected[i].compare(0, eq + 1, a.text, 0, eq + 1) == 0) {
        const std::string e_text = expected[i].substr(eq + 1);
        char* end = nullptr;
        const double e = std::strtod(e_text.c_str(), &end);
        if (!e_text.empty() && *end == '\0') {
          const double allowed = tolerance_ + relative_ * std::abs(e);
          if (std::abs(a.value - e) <= allowed) continue;
          std::ostringstream why;
          why.precision(9);
          why << a.text.substr(0, eq) << " differs by " << std::abs(a.value - e) << " (allowed " << allowed << ")";
          return why.str();
        }
      }
      return "'" + a.text + "' instead of '" + expected[i] + "'";
    }
    return {};
  }

  void write_atomically() const {
    namespace fs = std::filesystem;
    const fs::path target(file_);
    const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    fs::create_directories(dir);
    const fs::path temp = dir / ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()));
    {
      std::ofstream out(temp, std::ios::trunc);
      for (auto& l : lines_) out << l << "\n";
      out.flush();
      if (!out) {
        std::error_code ec;
        fs::remove(temp, ec);
        throw std::runtime_error("golden file " + file_ + ": cannot write " + temp.string());
      }
    }
    std::error_code ec;
    fs::rename(temp, target, ec);
    if (ec) {
      fs::remove(temp, ec);
      throw std::runtime_error("golden file " + file_ + ": cannot replace it: " + ec.message());
    }
  }

  std::string file_;
  double tolerance_ = 0, relative_ = 0;
  bool writing_ = false;
  std::atomic<bool> halted_{false};
  std::vector<std::string> expected_, lines_;
  std::size_t n_ = 0;
};

class Print : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.print", "Prints each frame's fields to standard output");
    s.sink().any_input("in", "any message type");
    return s;
  }
  void process(ProcessContext& ctx) override {
    std::lock_guard lk(mu_);
    std::cout << describe(ctx, ctx.input("in")) << "\n" << std::flush;
  }

 private:
  std::mutex mu_;
};

class ExpectCount : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.expect_count", "Fails the run at stop() unless exactly `count` messages arrived");
    s.sink().any_input("in", "any message type");
    s.required<std::int64_t>("count", "expected number of messages").min(0);
    return s;
  }
  void configure(const Config& c) override { expected_ = c.get<std::int64_t>("count"); }
  void process(ProcessContext&) override { ++n_; }
  void stop() override {
    if (n_ != expected_)
      throw std::runtime_error("expected " + std::to_string(expected_) + " messages, received " + std::to_string(n_));
  }

 private:
  std::int64_t expected_ = 0, n_ = 0;
};

class StopAt : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.stop_at", "Passes values through and asks the graph to stop at frame `at` (like an end of route)");
    s.transform().input<Scalar>("value", "input").output<Scalar>("value", "input");
    s.required<std::int64_t>("at", "frame at which to request the stop").min(0);
    return s;
  }
  void configure(const Config& c) override { at_ = c.get<std::int64_t>("at"); }
  void process(ProcessContext& ctx) override {
    ctx.out("value", ctx.in<Scalar>("value"));
    if (ctx.header().frame == static_cast<std::uint64_t>(at_)) ctx.request_stop();
  }

 private:
  std::int64_t at_ = 0;
};

// A motion command source for tests of motor sinks (the real-coordinator tests of tfrog): a constant command at
// `rate`, optionally stalling like a camera that stopped delivering. Says when it stalls, on stderr, so that a
// test can time what follows.
class Velocity : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.velocity", "Emits VelocityCommand{v, omega} at `rate` for `count` frames (0 = for ever); can stall after `stall_after`");
    s.source().output<dichflow::msgs::VelocityCommand>("command", "the constant command");
    s.param<double>("v", 0.2, "linear velocity").unit("m/s");
    s.param<double>("omega", 0.0, "angular velocity").unit("rad/s");
    s.param<double>("rate", 20.0, "commands per second").range(0.1, 1000.0).unit("Hz");
    s.param<std::int64_t>("count", 0, "frames, then the stream ends (0 = never ends)").min(0);
    s.param<std::int64_t>("stall_after", -1, "after this many frames, block in produce() until the graph stops (-1 = never)").min(-1);
    return s;
  }
  void configure(const Config& c) override {
    cmd_ = {c.get<double>("v"), c.get<double>("omega"), false};
    period_ = std::chrono::duration<double>(1.0 / c.get<double>("rate"));
    count_ = c.get<std::int64_t>("count");
    stall_after_ = c.get<std::int64_t>("stall_after");
  }
  bool produce(ProcessContext& ctx) override {
    if (count_ > 0 && n_ >= count_) {
      std::cerr << "test.velocity: end of stream after " << n_ << " frames" << std::endl;
      return false;
    }
    std::unique_lock lk(mu_);
    if (stall_after_ >= 0 && n_ >= stall_after_) {
      std::cerr << "test.velocity: stalled after frame " << n_ << std::endl;
      cv_.wait(lk, [&] { return interrupted_; });
      return false;
    }
    if (n_ > 0) cv_.wait_for(lk, period_, [&] { return interrupted_; });
    if (interrupted_) return false;
    ++n_;
    ctx.out("command", cmd_);
    return true;
  }
  void interrupt() override {
    std::lock_guard lk(mu_);
    interrupted_ = true;
    cv_.notify_all();
  }

 private:
  dichflow::msgs::VelocityCommand cmd_;
  std::chrono::duration<double> period_{0.05};
  std::int64_t count_ = 0, stall_after_ = -1, n_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
};

// Passes motion commands through; gets stuck in process() at frame `at` (a deadlocked or runaway stage).
class Hold : public dichflow::Stage {
 public:
  static StageSpec spec() {
    StageSpec s("test.hold", "Passes VelocityCommands through; sleeps `sleep` ms inside process() at frame `at` (a stuck stage)");
    s.transform().input<dichflow::msgs::VelocityCommand>("command", "in").output<dichflow::msgs::VelocityCommand>("command", "out");
    s.param<std::int64_t>("at", -1, "frame at which to get stuck (-1 = never)").min(-1);
    s.param<std::int64_t>("sleep", 60000, "how long to stay stuck").min(0).unit("ms");
    return s;
  }
  void configure(const Config& c) override {
    at_ = c.get<std::int64_t>("at");
    sleep_ = std::chrono::milliseconds(c.get<std::int64_t>("sleep"));
  }
  void process(ProcessContext& ctx) override {
    if (ctx.header().frame == static_cast<std::uint64_t>(at_)) {
      std::cerr << "test.hold: stuck in process() at frame " << at_ << std::endl;
      std::this_thread::sleep_for(sleep_);
    }
    ctx.out("command", ctx.in<dichflow::msgs::VelocityCommand>("command"));
  }

 private:
  std::int64_t at_ = -1;
  std::chrono::milliseconds sleep_{60000};
};

}  // namespace

DICHFLOW_PLUGIN(registry, "testing", "1.0.0", "Stages for graph-level tests: counters, workers, joins, failures, golden files") {
  registry.stage<Counter>();
  registry.stage<Blocking>();
  registry.stage<Work<false>>();
  registry.stage<Work<true>>();
  registry.stage<Skip>();
  registry.stage<Add<false>>();
  registry.stage<Add<true>>();
  registry.stage<Sampler>();
  registry.stage<Fail>();
  registry.stage<Golden>();
  registry.stage<Print>();
  registry.stage<ExpectCount>();
  registry.stage<StopAt>();
  registry.stage<Velocity>();
  registry.stage<Hold>();
}
