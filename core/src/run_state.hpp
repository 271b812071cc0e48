// Internal: the state of one run of a resolved graph (Graph::Running), shared by the files that run it:
//   executor.cpp        the run's course: start, wait for the end, stop, drain, halt
//   run_setup.cpp       resources, stage runtimes and connections made, stages configured and started
//   run_dataflow.cpp    joins, `latest` queues, process() calls, the reorder buffer, the frames in flight
//   run_sources.cpp     the source threads
//   run_background.cpp  the TBB arena and flow graph the background stages run on
//   run_control_path.cpp the control path's own threads and priority
//   run_stats.cpp       timing samples, the RunResult statistics and their table
//   graph.cpp           dichflow::Graph over it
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
//
// No TBB header here (<tbb/flow_graph.h> is heavy): only run_background.cpp and run_control_path.cpp see TBB.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "graph_model.hpp"

namespace dichflow {

using Clock = std::chrono::steady_clock;

// Timing samples with bounded memory: count, mean and max are exact; percentiles come from a uniform
// reservoir of at most kCap samples, so a robot running for days does not grow without bound.
struct Samples {
  static constexpr std::size_t kCap = 100000;
  std::mutex mu;
  std::vector<float> reservoir;
  std::uint64_t n = 0;
  double sum = 0, max_seen = 0;
  std::uint64_t rng = 0x9e3779b97f4a7c15ull;
  void add(double v);
  void summarize(std::uint64_t& count, double& mean, double& p50, double& p99, double& max);
};

struct Graph::Running {
  struct Conn;
  struct StageRt;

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

    bool on_control_path = false;
    // Control-path stages: threads of their own (one, or one per core for a concurrent stage) that take the
    // stage's ready frames, each with a high-priority arena for the TBB algorithms the stage runs inside.
    // The other stages run on the TBB workers (run_background.cpp).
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
  };

  // The view a stage has of one frame (process()) or of the frame it produces (produce()).
  class Context : public ProcessContext {
   public:
    Context(Running& r, StageRt& s, Header& h, std::vector<Message>* in, std::vector<Message>* out)
        : r_(r), s_(s), h_(h), in_(in), out_(out) {}
    const Header& header() const override { return h_; }
    const Message& input(std::string_view port) const override;
    void emit(std::string_view port, Message m) override;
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

  // The TBB arena, flow graph and nodes of the background stages (run_background.cpp).
  struct Background;
  struct BackgroundDeleter {
    void operator()(Background* b) const;
  };

  const ResolvedGraph& g;
  // Keeps `g` alive as long as this run: a run abandoned with a stuck stage outlives its Graph, and the stage,
  // when it returns, still reads its specs and ports (ASan: heap-use-after-free once the Graph was destroyed).
  std::shared_ptr<const ResolvedGraph> g_owner;
  RunOptions options;
  // Declared before the stages so that it is destroyed after them.
  std::unique_ptr<Background, BackgroundDeleter> background;
  std::vector<std::unique_ptr<StageRt>> stages;
  std::vector<std::unique_ptr<Conn>> conns;
  std::map<std::string, std::shared_ptr<Resource>> resources;
  Tracker tracker;
  std::atomic<bool> stop_requested{false}, stop_asked{false}, failed{false};
  std::atomic<bool> user_stop{false};
  bool halted = false;  // execute() thread only
  std::mutex state_mu;
  std::condition_variable state_cv;
  std::string first_error, error_stage;
  std::size_t sources_running = 0;
  std::size_t keep_alive_running = 0;  // sources that keep the graph alive (see StageSpec::auxiliary)
  std::atomic<std::uint64_t> frames{0};
  Clock::time_point t0;
  int cores = 1;
  int normal_nice = 0;  // the engine thread's: what background threads, and control helpers leaving, get
  std::atomic<bool> priority_warned{false};
  bool abandoned = false;  // a stage never returned: the TBB graph cannot be destroyed safely
  bool drain_failure_only = false;  // the run failed only because the drain timed out
  std::atomic<bool> stats_ready{false};

  explicit Running(const ResolvedGraph& graph) : g(graph) {}
  ~Running();

  // executor.cpp: the run's course.
  RunResult execute();
  void fail(const std::string& stage, const std::string& message);
  void request_stop();
  void halt_all();
  void stop_all();

  // run_setup.cpp
  std::string set_up();  // "" or the error that ends the run before any frame

  // run_dataflow.cpp
  void deliver(Conn* c, const Header& h, const Message& m);
  void offer(StageRt& s, std::size_t port, Conn* via, const Header& h, const Message& m);
  void wake(StageRt& s);
  void run_one(StageRt& s);
  void finish(StageRt& s, std::uint64_t seq, Result r);

  // run_sources.cpp
  std::vector<std::thread> start_sources();
  void source_loop(StageRt& s);

  // run_background.cpp
  void start_background();  // the arena, before anything runs
  void make_background_nodes();
  void wake_background(StageRt& s);
  void wait_background();

  // run_control_path.cpp
  void mark_control_path();
  void raise_control_priority();
  static void name_control_thread(const StageRt& s);
  void start_lanes();
  void lane_loop(StageRt& s);
  void end_lanes(bool join);

  // run_stats.cpp
  void collect(RunResult& r);
};

}  // namespace dichflow
