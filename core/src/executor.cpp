// Running a resolved graph on a oneTBB flow graph.
//
// Every stage is one tbb::flow::function_node (serial, or unlimited when the stage is concurrent). Sources run
// on threads of their own, so a source blocked on a device never holds a TBB worker and can be interrupted.
// The control path (stages marked `control_path: true` and every stage they wait for) does not use the TBB
// workers: each of its stages has threads of its own (a lane), at a raised priority when the system allows it,
// so that background stages holding every worker, or other processes, do not hold back a motor command.
//
// Invariants that make joins never stall and memory stay bounded:
//  * Every edge carries exactly one envelope per frame of its source, in frame order. A stage that produces
//    nothing for a frame (or is skipped, or drops the frame under a `latest` queue) still sends an empty
//    envelope — "no result for frame N" — so a downstream join always completes.
//  * A stage's outputs leave through a reorder buffer keyed by arrival order, so concurrent stages and dropped
//    frames keep every edge in frame order.
//  * Each envelope in flight holds a count on its frame; a source waits while it has max_frames_in_flight
//    unfinished frames. With `block` queues nothing is lost; `latest` queues drop whole frames (counted).
#include <pthread.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <tbb/task_scheduler_observer.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include "dichflow/log.hpp"
#include "graph_model.hpp"
#include "registry.hpp"
#include "thread_priority.hpp"

namespace dichflow {

namespace {

using Clock = std::chrono::steady_clock;

class ConfigImpl : public Config {
 public:
  ConfigImpl(std::string name, std::string file, const std::map<std::string, ResolvedParam>& params,
             std::map<std::string, std::shared_ptr<Resource>> resources)
      : name_(std::move(name)), file_(std::move(file)), params_(params), resources_(std::move(resources)) {}
  const std::string& name() const override { return name_; }
  const std::string& graph_file() const override { return file_; }
  bool get_bool(const std::string& p) const override { return get_as<bool>(p, "bool"); }
  std::int64_t get_int(const std::string& p) const override { return get_as<std::int64_t>(p, "int"); }
  double get_double(const std::string& p) const override {
    const ParamValue& v = find(p).value;
    if (auto i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
    return get_as<double>(p, "double");
  }
  std::string get_string(const std::string& p) const override { return get_as<std::string>(p, "string"); }
  bool was_set(const std::string& p) const override { return find(p).was_set; }
  std::shared_ptr<Resource> get_resource(const std::string& p) const override {
    const ResolvedParam& rp = find(p);
    auto it = resources_.find(rp.resource);
    if (it == resources_.end() || !it->second) throw std::logic_error(name_ + ": resource '" + rp.resource + "' is not available");
    return it->second;
  }

 private:
  const ResolvedParam& find(const std::string& p) const {
    auto it = params_.find(p);
    if (it == params_.end())
      throw std::logic_error(name_ + ": the stage reads parameter '" + p + "', which its spec does not declare (a bug in the plugin)");
    return it->second;
  }
  template <class T>
  T get_as(const std::string& p, const char* what) const {
    const ParamValue& v = find(p).value;
    if (auto x = std::get_if<T>(&v)) return *x;
    throw std::logic_error(name_ + ": parameter '" + p + "' is not a " + what + " (a bug in the plugin: read it with its declared type)");
  }
  std::string name_, file_;
  const std::map<std::string, ResolvedParam>& params_;
  std::map<std::string, std::shared_ptr<Resource>> resources_;
};

// Timing samples with bounded memory: count, mean and max are exact; percentiles come from a uniform
// reservoir of at most kCap samples, so a robot running for days does not grow without bound.
struct Samples {
  static constexpr std::size_t kCap = 100000;
  std::mutex mu;
  std::vector<float> reservoir;
  std::uint64_t n = 0;
  double sum = 0, max_seen = 0;
  std::uint64_t rng = 0x9e3779b97f4a7c15ull;
  void add(double v) {
    std::lock_guard lk(mu);
    ++n;
    sum += v;
    max_seen = std::max(max_seen, v);
    if (reservoir.size() < kCap) {
      reservoir.push_back(static_cast<float>(v));
      return;
    }
    rng ^= rng << 13;  // xorshift64: cheap, and deterministic for a given sequence of calls
    rng ^= rng >> 7;
    rng ^= rng << 17;
    const std::uint64_t k = rng % n;
    if (k < kCap) reservoir[k] = static_cast<float>(v);
  }
  void summarize(std::uint64_t& count, double& mean, double& p50, double& p99, double& max) {
    std::lock_guard lk(mu);
    count = n;
    if (n == 0) return;
    std::vector<float> s = reservoir;
    std::sort(s.begin(), s.end());
    mean = sum / static_cast<double>(n);
    p50 = s[s.size() / 2];
    p99 = s[std::min(s.size() - 1, static_cast<std::size_t>(s.size() * 0.99))];
    max = max_seen;
  }
};

// TBB starts its workers lazily, from whichever thread first asks for them: possibly a control-path thread, whose
// nice value and name a new thread inherits. A thread entering the background arena takes the engine thread's back,
// so that background stages never run ahead of other processes by accident.
class BackgroundThreads : public tbb::task_scheduler_observer {
 public:
  explicit BackgroundThreads(tbb::task_arena& arena) : tbb::task_scheduler_observer(arena), nice_(this_thread_nice()) {
    pthread_getname_np(pthread_self(), name_, sizeof name_);
    observe(true);
  }
  ~BackgroundThreads() override { observe(false); }
  void on_scheduler_entry(bool) override {
    if (this_thread_nice() != nice_) (void)set_this_thread_nice(nice_);
    char name[sizeof name_] = {};
    pthread_getname_np(pthread_self(), name, sizeof name);
    if (std::string_view(name).starts_with("ctl:")) pthread_setname_np(pthread_self(), name_);
  }

 private:
  const int nice_;
  char name_[16] = {};
};

}  // namespace

struct Graph::Running {
  struct Conn;
  struct StageRt;

  struct Envelope {
    Header h;
    Message m;
  };

  struct Conn {
    const ResolvedConnection* rc = nullptr;
    StageRt* to = nullptr;
    std::size_t to_port = 0;
    std::atomic<std::uint64_t> delivered{0}, dropped{0};
  };

  struct Bundle {
    std::uint64_t seq = 0;
    Header h;
    std::vector<Message> inputs;
    int envelopes = 0;  // frame counts it holds
    int got = 0;
  };

  struct Result {
    Header h;
    std::vector<Message> outputs;
    int envelopes = 0;
  };

  struct StageRt {
    Running* run = nullptr;
    std::size_t index = 0;
    const ResolvedStage* rs = nullptr;
    std::string name;
    std::unique_ptr<Stage> impl;
    bool started = false;
    StageKind kind = StageKind::Transform;
    std::vector<bool> in_connected, in_sampled;
    std::size_t joined = 0;
    std::vector<std::vector<Conn*>> outputs;
    std::vector<Conn*> latest_conns;  // connections into this stage with a `latest` policy
    bool latest = false;
    std::size_t capacity = 1;

    std::mutex join_mu;
    std::map<std::uint64_t, Bundle> pending;
    std::deque<Bundle> ready;
    std::uint64_t next_seq = 0;
    std::vector<Message> sampled;  // latest value per sampled input

    std::mutex reorder_mu;
    std::map<std::uint64_t, Result> done;
    std::uint64_t next_release = 0;

    std::unique_ptr<tbb::flow::function_node<int>> node;  // background stages: run on the TBB workers
    bool on_control_path = false;
    // Control-path stages: threads of their own (one, or one per core for a concurrent stage) that take the
    // stage's ready frames, each with a high-priority arena for the TBB algorithms the stage runs inside.
    struct Lane {
      std::mutex mu;
      std::condition_variable cv;
      std::size_t tickets = 0;  // frames pushed to `ready` and not yet taken (some may have been dropped since)
      bool closing = false;
      std::vector<std::thread> threads;
    };
    std::unique_ptr<Lane> lane;
    Samples calls, latency;
    std::atomic<std::uint64_t> skipped{0};

    // Source state.
    std::uint32_t source_id = 0;
    std::uint64_t next_frame = 0;
    bool have_frame = false;
    std::uint64_t last_frame = 0;
    bool keeps_alive = true;

    // Stage::attach(): asynchronous failures and stop requests from the stage's own threads.
    struct Control : RunControl {
      StageRt* s = nullptr;
      void fail(const std::string& message) override {
        s->run->fail(s->name, "stage '" + s->name + "' (" + s->rs->spec->type() + ") failed: " + message);
      }
      void request_stop() override { s->run->request_stop(); }
    } control;
  };

  // Per-frame counts of envelopes in flight; the frame is finished when its count falls to zero.
  struct Tracker {
    std::mutex mu;
    std::condition_variable cv;
    std::map<std::pair<std::uint32_t, std::uint64_t>, long> counts;
    std::vector<std::size_t> in_flight;
    void begin(std::uint32_t s, std::uint64_t f) {
      std::lock_guard lk(mu);
      counts[{s, f}] = 1;
      ++in_flight[s];
    }
    void add(const Header& h, long n) {
      std::lock_guard lk(mu);
      counts[{h.source, h.frame}] += n;
    }
    void done(const Header& h, long n) {
      std::lock_guard lk(mu);
      auto it = counts.find({h.source, h.frame});
      if (it == counts.end()) return;
      if ((it->second -= n) <= 0) {
        counts.erase(it);
        --in_flight[h.source];
        cv.notify_all();
      }
    }
    std::size_t total() {
      std::lock_guard lk(mu);
      return counts.size();
    }
  };

  const ResolvedGraph& g;
  // Keeps `g` alive as long as this run: a run abandoned with a stuck stage outlives its Graph, and the stage,
  // when it returns, still reads its specs and ports (ASan: heap-use-after-free once the Graph was destroyed).
  std::shared_ptr<const ResolvedGraph> g_owner;
  RunOptions options;
  // Declared before the stages so that they are destroyed after them: each stage's function_node unlinks
  // itself from the graph's node list in its destructor, so the graph must still exist then.
  std::unique_ptr<tbb::task_arena> arena;
  std::unique_ptr<BackgroundThreads> background_threads;
  std::unique_ptr<tbb::flow::graph> flow;
  std::vector<std::unique_ptr<StageRt>> stages;
  std::vector<std::unique_ptr<Conn>> conns;
  std::map<std::string, std::shared_ptr<Resource>> resources;
  Tracker tracker;
  std::atomic<bool> stop_requested{false}, stop_asked{false}, failed{false};
  bool halted = false;  // execute() thread only
  std::mutex state_mu;
  std::condition_variable state_cv;
  std::string first_error, error_stage;
  std::size_t sources_running = 0;
  std::size_t keep_alive_running = 0;  // sources that keep the graph alive (see StageSpec::auxiliary)
  std::atomic<std::uint64_t> frames{0};
  Clock::time_point t0;
  int cores = 1;
  std::atomic<bool> priority_warned{false};
  bool abandoned = false;  // a stage never returned: the TBB graph cannot be destroyed safely
  bool drain_failure_only = false;  // the run failed only because the drain timed out
  std::atomic<bool> stats_ready{false};

  explicit Running(const ResolvedGraph& graph) : g(graph) {}

  ~Running() {
    if (abandoned) {
      // A stage is stuck inside process(); destroying the graph would wait for it for ever.
      (void)flow.release();
      (void)background_threads.release();
      (void)arena.release();
      for (auto& s : stages) (void)s->impl.release();
    }
  }

  void fail(const std::string& stage, const std::string& message) {
    {
      std::lock_guard lk(state_mu);
      if (first_error.empty()) {
        first_error = message;
        error_stage = stage;
      }
    }
    failed = true;
    request_stop();
  }

  // stop_requested also stops the sources when they have all ended by themselves; stop_asked is set only by a
  // real request (signal, Graph::stop(), a stage, a failure): it starts the drain timeout and halts the stages.
  void request_stop() {
    stop_asked = true;
    stop_requested = true;
    // Take each mutex once before notifying, so that a waiter between its predicate check and its wait cannot
    // miss the request (it may come from any thread).
    { std::lock_guard lk(state_mu); }
    state_cv.notify_all();
    { std::lock_guard lk(tracker.mu); }
    tracker.cv.notify_all();
  }

  // Stage::halt() for every started stage, once, as soon as a stop is asked: motor sinks stop the motors now,
  // not after the drain, even when another stage is stuck in process().
  void halt_all() {
    if (halted) return;
    halted = true;
    for (auto& s : stages) {
      if (!s->started || !s->impl) continue;
      try {
        s->impl->halt();
      } catch (const std::exception& e) {
        fail(s->name, "stage '" + s->name + "' (" + s->rs->spec->type() + ") failed to halt: " + e.what());
      }
    }
  }

  // ----- data path -----

  void deliver(Conn* c, const Header& h, const Message& m) {
    tracker.add(h, 1);
    c->delivered.fetch_add(1, std::memory_order_relaxed);
    offer(*c->to, c->to_port, c, h, m);
  }

  void offer(StageRt& s, std::size_t port, Conn* via, const Header& h, const Message& m) {
    if (s.in_sampled[port] || via->rc->decl->back_edge) {
      if (!m.empty()) {
        std::lock_guard lk(s.join_mu);
        s.sampled[port] = m;
      }
      tracker.done(h, 1);
      return;
    }
    std::optional<Bundle> victim;
    bool pushed = false;
    {
      std::lock_guard lk(s.join_mu);
      Bundle& b = s.pending[h.frame];
      if (b.inputs.empty()) b.inputs.resize(s.in_connected.size());
      b.h = h;
      b.inputs[port] = m;
      ++b.envelopes;
      if (++b.got == static_cast<int>(s.joined)) {
        Bundle ready = std::move(b);
        s.pending.erase(h.frame);
        ready.seq = s.next_seq++;
        s.ready.push_back(std::move(ready));
        pushed = true;
        if (s.latest && s.ready.size() > s.capacity) {
          victim = std::move(s.ready.front());
          s.ready.pop_front();
        }
      }
    }
    if (victim) {
      for (auto* c : s.latest_conns) c->dropped.fetch_add(1, std::memory_order_relaxed);
      Result r;
      r.h = victim->h;
      r.outputs.resize(s.outputs.size());
      r.envelopes = victim->envelopes;
      const std::uint64_t seq = victim->seq;
      victim.reset();  // free the dropped frame's messages before its slot is released
      finish(s, seq, std::move(r));
    }
    if (pushed) wake(s);
  }

  // One call of run_one() for a frame pushed to `ready`, on the stage's lane or on the TBB workers.
  void wake(StageRt& s) {
    if (!s.lane) {
      s.node->try_put(0);
      return;
    }
    {
      std::lock_guard lk(s.lane->mu);
      ++s.lane->tickets;
    }
    s.lane->cv.notify_one();
  }

  // ----- the control path -----

  // Marks the control path: the stages marked in the graph and, upstream, every stage whose results a marked
  // stage waits for (joined inputs; a sampled input or a back edge is not waited for). Stages are in
  // topological order, so one pass from the end finds them all.
  void mark_control_path() {
    for (auto it = stages.rbegin(); it != stages.rend(); ++it) {
      StageRt& s = **it;
      s.on_control_path = s.rs->decl->control_path;
      for (auto& port : s.outputs)
        for (Conn* c : port) s.on_control_path = s.on_control_path || (c->to->on_control_path && !c->to->in_sampled[c->to_port]);
    }
  }

  // Called on every control-path thread (lanes and control sources) as it starts: ahead of the other processes
  // when the system allows it, else a warning (once per run) and on at the normal priority.
  void raise_control_priority() {
    const int nice = g.decl.settings.control_nice;
    if (nice == 0) return;
    const std::string why = set_this_thread_nice(nice);
    if (why.empty() || priority_warned.exchange(true)) return;
    log_warn("control path: cannot raise its threads to nice " + std::to_string(nice) + " (" + why +
             "): they run at the normal priority, so other busy processes can delay motor commands. Allow it with "
             "CAP_SYS_NICE (setcap cap_sys_nice+ep on the dichflow binary) or a nice limit (limits.conf: "
             "'USER - nice " + std::to_string(nice) + "'), or set settings.control_nice: 0 to silence this");
  }

  // "ctl:STAGE" (first 15 bytes) in top -H, perf and gdb; tests recognise the control path by it.
  static void name_control_thread(const StageRt& s) {
    pthread_setname_np(pthread_self(), ("ctl:" + s.name).substr(0, 15).c_str());
  }

  // Before the TBB nodes are made: a stage whose lane cannot get a thread runs on the workers instead.
  void start_lanes() {
    for (auto& s : stages) {
      if (s->kind == StageKind::Source || !s->on_control_path) continue;
      s->lane = std::make_unique<StageRt::Lane>();
      const int threads = s->rs->spec->is_concurrent() ? cores : 1;
      try {
        for (int t = 0; t < threads; ++t) s->lane->threads.emplace_back([this, sp = s.get()] { lane_loop(*sp); });
      } catch (const std::system_error& e) {
        log_warn("control path: cannot start a thread for stage '" + s->name + "' (" + e.what() + ")" +
                 (s->lane->threads.empty() ? "; it runs with the background stages" : ""));
        if (s->lane->threads.empty()) s->lane.reset();
      }
    }
  }

  void lane_loop(StageRt& s) {
    raise_control_priority();
    name_control_thread(s);
    // TBB workers help this arena before the normal-priority one of the background stages.
    tbb::task_arena arena(cores, 1, tbb::task_arena::priority::high);
    StageRt::Lane& lane = *s.lane;
    for (;;) {
      {
        std::unique_lock lk(lane.mu);
        lane.cv.wait(lk, [&] { return lane.tickets > 0 || lane.closing; });
        if (lane.tickets == 0) return;
        --lane.tickets;
      }
      arena.execute([&] { run_one(s); });
    }
  }

  // After the drain (nothing left to run): join the lanes' threads; detach them when a stage never returned.
  void end_lanes(bool join) {
    for (auto& s : stages) {
      if (!s->lane) continue;
      {
        std::lock_guard lk(s->lane->mu);
        s->lane->closing = true;
      }
      s->lane->cv.notify_all();
      for (auto& t : s->lane->threads) join ? t.join() : t.detach();
    }
  }

  void run_one(StageRt& s) {
    Bundle b;
    {
      std::lock_guard lk(s.join_mu);
      if (s.ready.empty()) return;  // its frame was dropped under a `latest` queue
      b = std::move(s.ready.front());
      s.ready.pop_front();
    }
    Result r;
    r.h = b.h;
    r.outputs.resize(s.outputs.size());
    r.envelopes = b.envelopes;
    bool missing_required = false;
    const auto& ports = s.rs->spec->inputs();
    for (std::size_t i = 0; i < ports.size(); ++i)
      if (!ports[i].optional && !s.in_sampled[i] && b.inputs[i].empty()) missing_required = true;
    if (failed || missing_required) {
      if (missing_required) s.skipped.fetch_add(1, std::memory_order_relaxed);
    } else {
      {
        std::lock_guard lk(s.join_mu);
        for (std::size_t i = 0; i < ports.size(); ++i)
          if (s.in_sampled[i]) b.inputs[i] = s.sampled[i];
      }
      Context ctx(*this, s, b.h, &b.inputs, &r.outputs);
      const auto start = Clock::now();
      if (s.kind == StageKind::Sink && options.collect_stats)
        s.latency.add(std::chrono::duration<double, std::milli>(start - b.h.origin).count());
      try {
        s.impl->process(ctx);
      } catch (const std::exception& e) {
        fail(s.name, "stage '" + s.name + "' (" + s.rs->spec->type() + ") failed at frame " + std::to_string(b.h.frame) + ": " + e.what());
        std::fill(r.outputs.begin(), r.outputs.end(), Message());
      } catch (...) {
        fail(s.name, "stage '" + s.name + "' (" + s.rs->spec->type() + ") failed at frame " + std::to_string(b.h.frame) + ": unknown exception");
        std::fill(r.outputs.begin(), r.outputs.end(), Message());
      }
      if (options.collect_stats) s.calls.add(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    }
    // Free the inputs before the frame's slot is released, so that frames in flight bound memory exactly.
    b.inputs.clear();
    finish(s, b.seq, std::move(r));
  }

  // Releases results in arrival order, delivering outputs before releasing the inputs' counts.
  void finish(StageRt& s, std::uint64_t seq, Result r) {
    std::lock_guard lk(s.reorder_mu);
    s.done.emplace(seq, std::move(r));
    while (!s.done.empty() && s.done.begin()->first == s.next_release) {
      Result& x = s.done.begin()->second;
      for (std::size_t o = 0; o < s.outputs.size(); ++o)
        for (Conn* c : s.outputs[o]) deliver(c, x.h, x.outputs[o]);
      tracker.done(x.h, x.envelopes);
      s.done.erase(s.done.begin());
      ++s.next_release;
    }
  }

  class Context : public ProcessContext {
   public:
    Context(Running& r, StageRt& s, Header& h, std::vector<Message>* in, std::vector<Message>* out)
        : r_(r), s_(s), h_(h), in_(in), out_(out) {}
    const Header& header() const override { return h_; }
    const Message& input(std::string_view port) const override {
      static const Message none;
      const auto& ports = s_.rs->spec->inputs();
      for (std::size_t i = 0; i < ports.size(); ++i)
        if (ports[i].name == port) {
          const Message& m = (*in_)[i];
          if (!m.empty() && ports[i].type && !same_type(m.type(), ports[i].type))
            throw MessageTypeError("input '" + std::string(port) + "' received " + std::string(m.type_name()) + " but is declared as " +
                                   std::string(ports[i].type->name));
          return m;
        }
      throw std::logic_error("stage reads input '" + std::string(port) + "', which its spec does not declare (a bug in the plugin)");
      return none;
    }
    void emit(std::string_view port, Message m) override {
      const auto& ports = s_.rs->spec->outputs();
      for (std::size_t i = 0; i < ports.size(); ++i)
        if (ports[i].name == port) {
          if (!m.empty() && !same_type(m.type(), ports[i].type))
            throw MessageTypeError("output '" + std::string(port) + "' is declared as " + std::string(ports[i].type->name) +
                                   " but the stage emitted " + std::string(m.type_name()));
          (*out_)[i] = std::move(m);
          emitted_ = true;
          return;
        }
      throw std::logic_error("stage emits on output '" + std::string(port) + "', which its spec does not declare (a bug in the plugin)");
    }
    void set_stamp(double seconds) override { h_.stamp = seconds; }
    void set_frame(std::uint64_t frame) override { h_.frame = frame; frame_set_ = true; }
    void request_stop() override { r_.request_stop(); }
    bool stop_requested() const override { return r_.stop_requested.load(); }
    bool emitted() const { return emitted_; }
    bool frame_set() const { return frame_set_; }

   private:
    Running& r_;
    StageRt& s_;
    Header& h_;
    std::vector<Message>* in_;
    std::vector<Message>* out_;
    bool emitted_ = false, frame_set_ = false;
  };

  // ----- sources -----

  void source_loop(StageRt& s) {
    if (s.on_control_path) {
      raise_control_priority();
      name_control_thread(s);
    }
    const std::size_t limit = g.decl.settings.max_frames_in_flight;
    const bool paced = s.rs->decl->pace == "recorded";
    bool have_first = false;
    double first_stamp = 0;
    Clock::time_point first_wall;
    while (!stop_requested) {
      {
        std::unique_lock lk(tracker.mu);
        tracker.cv.wait(lk, [&] { return stop_requested || tracker.in_flight[s.source_id] < limit; });
      }
      if (stop_requested) break;
      Header h;
      h.source = s.source_id;
      h.frame = s.next_frame;
      h.stamp = std::chrono::duration<double>(Clock::now() - t0).count();
      std::vector<Message> outs(s.outputs.size());
      Context ctx(*this, s, h, nullptr, &outs);
      bool more = false;
      const auto start = Clock::now();
      try {
        more = s.impl->produce(ctx);
      } catch (const std::exception& e) {
        fail(s.name, "source '" + s.name + "' (" + s.rs->spec->type() + ") failed at frame " + std::to_string(h.frame) + ": " + e.what());
        break;
      }
      if (!more) break;
      if (!ctx.emitted()) continue;  // polled, nothing arrived
      if (options.collect_stats) s.calls.add(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      if (s.have_frame && h.frame <= s.last_frame) {
        fail(s.name, "source '" + s.name + "' (" + s.rs->spec->type() + ") set frame number " + std::to_string(h.frame) +
                         " after " + std::to_string(s.last_frame) + ": frame numbers must increase (a bug in the plugin)");
        break;
      }
      s.have_frame = true;
      s.last_frame = h.frame;
      s.next_frame = h.frame + 1;
      if (paced) {
        if (!have_first) {
          have_first = true;
          first_stamp = h.stamp;
          first_wall = Clock::now();
        } else {
          auto due = first_wall + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(h.stamp - first_stamp));
          std::unique_lock lk(state_mu);
          state_cv.wait_until(lk, due, [&] { return stop_requested.load(); });
          if (stop_requested) break;
        }
      }
      h.origin = Clock::now();
      tracker.begin(h.source, h.frame);
      for (std::size_t o = 0; o < s.outputs.size(); ++o)
        for (Conn* c : s.outputs[o]) deliver(c, h, outs[o]);
      tracker.done(h, 1);
      frames.fetch_add(1, std::memory_order_relaxed);
    }
    {
      std::lock_guard lk(state_mu);
      --sources_running;
      if (s.keeps_alive) --keep_alive_running;
    }
    state_cv.notify_all();
    { std::lock_guard lk(tracker.mu); }
    tracker.cv.notify_all();
  }

  // ----- lifecycle -----

  RunResult execute() {
    RunResult result;
    t0 = Clock::now();
    // Workers for both cores even though this thread only waits: TBB's default leaves one slot to the caller.
    cores = tbb::info::default_concurrency();
    tbb::global_control workers(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(cores) + 1);
    arena = std::make_unique<tbb::task_arena>(cores, 0);
    background_threads = std::make_unique<BackgroundThreads>(*arena);

    std::string setup_error;
    // Resources first: stages receive them in configure().
    for (auto& rr : g.resources) {
      if (!rr.spec) continue;
      try {
        auto res = rr.spec->create();
        ConfigImpl cfg(rr.decl->name, rr.decl->where.file, rr.params, {});
        const LogContext log_context = make_log_context(rr.spec->plugin, rr.spec->type(), rr.decl->name);  // stages: registry.cpp
        LogScope log_scope(&log_context);
        res->configure(cfg);
        resources[rr.decl->name] = std::move(res);
      } catch (const std::exception& e) {
        setup_error = "resource '" + rr.decl->name + "' (" + rr.spec->type() + ") failed to load: " + e.what();
        error_stage = rr.decl->name;
        break;
      }
    }
    for (std::size_t i = 0; i < g.stages.size() && setup_error.empty(); ++i) {
      auto s = std::make_unique<StageRt>();
      s->run = this;
      s->index = i;
      s->rs = &g.stages[i];
      s->name = s->rs->decl->name;
      s->kind = s->rs->spec->kind();
      const auto& spec = *s->rs->spec;
      s->in_connected.assign(spec.inputs().size(), false);
      s->in_sampled.assign(spec.inputs().size(), false);
      s->sampled.resize(spec.inputs().size());
      s->outputs.resize(spec.outputs().size());
      for (std::size_t p = 0; p < spec.inputs().size(); ++p) s->in_sampled[p] = spec.inputs()[p].sampled;
      stages.push_back(std::move(s));
    }
    if (setup_error.empty()) {
      std::uint32_t next_source = 0;
      for (auto& s : stages)
        if (s->kind == StageKind::Source) s->source_id = next_source++;
      tracker.in_flight.assign(next_source, 0);
      for (auto& rc : g.connections) {
        auto c = std::make_unique<Conn>();
        c->rc = &rc;
        c->to = stages[rc.to_stage].get();
        c->to_port = rc.to_port;
        StageRt& to = *stages[rc.to_stage];
        to.in_connected[rc.to_port] = true;
        if (rc.decl->back_edge) to.in_sampled[rc.to_port] = true;
        // A sampled input fed by the same source as the stage's joined inputs is joined by frame (as an
        // optional input): "the latest value" would otherwise depend on thread timing. From another source it
        // takes the latest value received.
        else if (to.in_sampled[rc.to_port] && g.stage_source[rc.from_stage] != SIZE_MAX &&
                 g.stage_source[rc.from_stage] == g.stage_source[rc.to_stage])
          to.in_sampled[rc.to_port] = false;
        if (rc.decl->policy == QueuePolicy::Latest) {
          to.latest = true;
          to.capacity = to.latest_conns.empty() ? rc.decl->capacity : std::min(to.capacity, rc.decl->capacity);
          to.latest_conns.push_back(c.get());
        }
        stages[rc.from_stage]->outputs[rc.from_port].push_back(c.get());
        conns.push_back(std::move(c));
      }
      for (auto& s : stages)
        for (std::size_t p = 0; p < s->in_connected.size(); ++p)
          if (s->in_connected[p] && !s->in_sampled[p]) ++s->joined;
      stats_ready = true;  // `stages` and `conns` are complete: Graph::live_stats() may read them from now on
      mark_control_path();
      // Create and configure.
      for (auto& s : stages) {
        try {
          s->impl = s->rs->spec->create();
          std::map<std::string, std::shared_ptr<Resource>> res;
          for (auto& [k, p] : s->rs->params)
            if (!p.resource.empty()) res[p.resource] = resources[p.resource];
          ConfigImpl cfg(s->name, s->rs->decl->file, s->rs->params, res);
          s->impl->configure(cfg);
        } catch (const std::exception& e) {
          setup_error = "stage '" + s->name + "' (" + s->rs->spec->type() + ") rejected its configuration: " + e.what();
          error_stage = s->name;
          break;
        }
      }
    }
    // Start sinks first, so that e.g. a motor driver is connected before any frame is produced.
    if (setup_error.empty()) {
      for (auto it = stages.rbegin(); it != stages.rend(); ++it) {
        StageRt& s = **it;
        s.started = true;
        try {
          s.control.s = &s;
          s.impl->attach(s.control);
          s.impl->start();
        } catch (const std::exception& e) {
          setup_error = "stage '" + s.name + "' (" + s.rs->spec->type() + ") failed to start: " + e.what();
          error_stage = s.name;
          break;
        }
      }
    }
    if (!setup_error.empty()) {
      stop_all();
      result.status = RunResult::Status::Failed;
      result.error = setup_error;
      result.error_stage = error_stage;
      collect(result);
      return result;
    }

    start_lanes();
    arena->execute([&] {
      flow = std::make_unique<tbb::flow::graph>();
      for (auto& s : stages) {
        if (s->kind == StageKind::Source || s->lane) continue;
        StageRt* sp = s.get();
        const std::size_t conc = s->rs->spec->is_concurrent() ? tbb::flow::unlimited : tbb::flow::serial;
        s->node = std::make_unique<tbb::flow::function_node<int>>(*flow, conc, [this, sp](int) {
          run_one(*sp);
          return tbb::flow::continue_msg();
        });
      }
    });

    std::vector<std::thread> source_threads;
    {
      std::lock_guard lk(state_mu);
      for (auto& s : stages)
        if (s->kind == StageKind::Source) {
          const int k = s->rs->decl->keep_alive;
          s->keeps_alive = k >= 0 ? k == 1 : !s->rs->spec->is_auxiliary();
          ++sources_running;
          if (s->keeps_alive) ++keep_alive_running;
        }
      // Only auxiliary sources: nothing else could end the run, so they keep it alive themselves.
      if (keep_alive_running == 0)
        for (auto& s : stages)
          if (s->kind == StageKind::Source) {
            s->keeps_alive = true;
            ++keep_alive_running;
          }
    }
    for (auto& s : stages) {
      if (s->kind != StageKind::Source) continue;
      try {
        source_threads.emplace_back([this, sp = s.get()] { source_loop(*sp); });
      } catch (const std::system_error& e) {
        // The process is out of threads or address space (each thread reserves a stack): name the cause and stop
        // the sources already running, instead of terminating on an uncaught exception.
        std::size_t not_started = 0;
        bool from_here = false;
        for (auto& t : stages)
          if (t->kind == StageKind::Source && (from_here = from_here || t.get() == s.get())) ++not_started;
        {
          std::lock_guard lk(state_mu);
          sources_running -= not_started;
        }
        fail(s->name, "cannot start a thread for source '" + s->name + "' (" + s->rs->spec->type() + "), source " +
                          std::to_string(source_threads.size() + 1) + " of " + std::to_string(source_threads.size() + not_started) +
                          ": " + e.what() + " — every source runs on a thread of its own; the process limits on threads "
                          "(ulimit -u) or virtual memory (ulimit -v) are too low for this many sources");
        break;
      }
    }

    // Wait for the end of the streams that keep the graph alive, a stop request or a failure.
    {
      std::unique_lock lk(state_mu);
      state_cv.wait(lk, [&] { return stop_asked.load() || keep_alive_running == 0; });
    }
    // The drain timeout bounds a stop that was asked for; a graph whose streams ended by themselves drains all
    // its frames, however slow its last stage (a stop asked during that drain starts the timeout then).
    const auto drain_timeout = std::min(options.drain_timeout, g.decl.settings.drain_timeout);
    auto deadline = Clock::time_point::max();
    auto on_stop_asked = [&] {
      if (deadline != Clock::time_point::max()) return;
      deadline = Clock::now() + drain_timeout;
      halt_all();
    };
    if (stop_asked) on_stop_asked();
    // Stop the sources (unblocking any waiting on a device; after a normal end, the auxiliary ones), then drain
    // what is in flight.
    stop_requested = true;
    { std::lock_guard lk(tracker.mu); }
    tracker.cv.notify_all();
    for (auto& s : stages)
      if (s->kind == StageKind::Source) {
        try { s->impl->interrupt(); } catch (...) {}
      }
    // Sources told to stop must return within the drain timeout, whether the stop was asked or not.
    const auto sources_deadline = std::min(deadline, Clock::now() + drain_timeout);
    bool drained = false;
    {
      std::unique_lock lk(state_mu);
      drained = state_cv.wait_until(lk, sources_deadline, [&] { return sources_running == 0; });
    }
    while (drained) {
      if (stop_asked) on_stop_asked();  // asked while the sources stopped or during an unbounded drain
      std::unique_lock lk(tracker.mu);
      const bool bounded = deadline != Clock::time_point::max();
      auto done_or_asked = [&] { return tracker.counts.empty() || (!bounded && stop_asked.load()); };
      if (bounded) {
        drained = tracker.cv.wait_until(lk, deadline, done_or_asked);
      } else {
        tracker.cv.wait(lk, done_or_asked);
      }
      if (drained && tracker.counts.empty()) break;
    }
    if (drained) {
      for (auto& t : source_threads) t.join();
      end_lanes(true);
      arena->execute([&] { flow->wait_for_all(); });
    } else {
      for (auto& t : source_threads) t.detach();
      end_lanes(false);
      abandoned = true;
      result.drain_timed_out = true;
      std::string busy;
      for (auto& s : stages) {
        std::lock_guard lk(s->reorder_mu);
        if (s->kind == StageKind::Source ? false : (!s->done.empty() || s->next_release < s->next_seq))
          busy += (busy.empty() ? "" : ", ") + s->name;
      }
      drain_failure_only = !failed;
      fail(busy, "the graph did not drain within " + std::to_string(drain_timeout.count()) +
                     " ms after stopping; stages still busy: " + (busy.empty() ? "a source blocked in produce()" : busy));
    }
    // A stop asked (a failure, a signal) as the last frames drained ended the wait above without its halt: every
    // stage still learns of it before stop(), so that e.g. a golden writer knows its run did not end normally.
    if (stop_asked) halt_all();
    stop_all();
    {
      std::lock_guard lk(state_mu);
      if (failed) {
        result.status = RunResult::Status::Failed;
        result.error = first_error;
        result.error_stage = error_stage;
        result.drain_failure_only = drain_failure_only;
      } else if (user_stop) {
        result.status = RunResult::Status::Stopped;
      }
    }
    collect(result);
    return result;
  }

  std::atomic<bool> user_stop{false};

  // stop() for every started stage, sources first, whatever happened before.
  void stop_all() {
    auto stop_one = [&](StageRt& s) {
      if (!s.started || !s.impl) return;
      s.started = false;
      try {
        s.impl->stop();
      } catch (const std::exception& e) {
        fail(s.name, "stage '" + s.name + "' (" + s.rs->spec->type() + ") failed to stop: " + e.what());
      }
    };
    for (auto& s : stages) if (s->kind == StageKind::Source) stop_one(*s);
    for (auto& s : stages) if (s->kind != StageKind::Source) stop_one(*s);
  }

  void collect(RunResult& r) {
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.frames = frames.load();
    for (auto& s : stages) {
      StageStats st;
      st.stage = s->name;
      st.type = s->rs->spec->type();
      double p50 = 0;
      s->calls.summarize(st.calls, st.mean_ms, p50, st.p99_ms, st.max_ms);
      st.skipped = s->skipped.load();
      r.stages.push_back(st);
      if (s->kind == StageKind::Sink) {
        LatencyStats l;
        l.sink = s->name;
        s->latency.summarize(l.count, l.mean_ms, l.p50_ms, l.p99_ms, l.max_ms);
        r.latencies.push_back(l);
      }
    }
    for (auto& c : conns) {
      ConnectionStats cs;
      cs.from = c->rc->decl->from.str();
      cs.to = c->rc->decl->to.str();
      cs.policy = c->rc->decl->policy == QueuePolicy::Latest ? "latest(" + std::to_string(c->rc->decl->capacity) + ")" : "block";
      cs.delivered = c->delivered.load();
      cs.dropped = c->dropped.load();
      r.connections.push_back(cs);
    }
  }
};

Graph::Graph() = default;
Graph::Graph(std::shared_ptr<const ResolvedGraph> g) : graph_(std::move(g)) {}
Graph::~Graph() = default;
Graph::Graph(Graph&&) noexcept = default;
Graph& Graph::operator=(Graph&&) noexcept = default;

const ResolvedGraph& Graph::resolved() const { return *graph_; }

RunResult Graph::run(const RunOptions& options) {
  if (!graph_) throw std::logic_error("Graph::run on an empty graph");
  auto r = std::make_shared<Running>(*graph_);
  r->g_owner = graph_;
  r->options = options;
  std::atomic_store(&running_, r);
  if (stop_pending_->load()) {  // stop() came before run(): honour it at once
    r->user_stop = true;
    r->request_stop();
  }
  RunResult result = r->execute();
  if (result.drain_timed_out) {
    // A stage is still inside process() and will touch this run's state when it returns: keep that state
    // alive for the rest of the process rather than free it under the stage's feet.
    static std::mutex mu;
    static auto* abandoned = new std::vector<std::shared_ptr<Running>>();
    std::lock_guard lk(mu);
    abandoned->push_back(r);
  }
  return result;
}

void Graph::stop() {
  stop_pending_->store(true);
  auto r = std::atomic_load(&running_);
  if (r) {
    r->user_stop = true;
    r->request_stop();
  }
}

RunResult Graph::live_stats() const {
  RunResult out;
  auto r = std::atomic_load(&running_);
  if (r && r->stats_ready) r->collect(out);
  return out;
}

const Diagnostics& Graph::warnings() const { return graph_->warnings; }
std::string Graph::expanded_yaml() const { return expand_yaml(*graph_); }
std::string Graph::dot() const { return to_dot(*graph_); }

std::string RunResult::stats_table() const {
  std::ostringstream out;
  char line[512];
  out << "stage                              calls    mean ms     p99 ms     max ms  skipped\n";
  for (auto& s : stages) {
    std::snprintf(line, sizeof line, "%-32s %7llu %10.3f %10.3f %10.3f %8llu\n", s.stage.c_str(),
                  static_cast<unsigned long long>(s.calls), s.mean_ms, s.p99_ms, s.max_ms, static_cast<unsigned long long>(s.skipped));
    out << line;
  }
  out << "\nconnection                                                  policy     delivered   dropped\n";
  for (auto& c : connections) {
    std::snprintf(line, sizeof line, "%-59s %-10s %9llu %9llu\n", (c.from + " -> " + c.to).c_str(), c.policy.c_str(),
                  static_cast<unsigned long long>(c.delivered), static_cast<unsigned long long>(c.dropped));
    out << line;
  }
  out << "\nend-to-end latency (source emit -> sink)   frames    mean ms     p50 ms     p99 ms     max ms\n";
  for (auto& l : latencies) {
    std::snprintf(line, sizeof line, "%-40s %8llu %10.3f %10.3f %10.3f %10.3f\n", l.sink.c_str(), static_cast<unsigned long long>(l.count),
                  l.mean_ms, l.p50_ms, l.p99_ms, l.max_ms);
    out << line;
  }
  std::snprintf(line, sizeof line, "\n%llu frames in %.3f s (%.1f frames/s)\n", static_cast<unsigned long long>(frames), seconds,
                seconds > 0 ? frames / seconds : 0.0);
  out << line;
  return out.str();
}

}  // namespace dichflow
