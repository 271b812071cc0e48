// The control path: stages marked `control_path: true` and every stage they wait for run on threads of their
// own (lanes) at settings.control_nice, not on the TBB workers that background stages may all hold.
#include <pthread.h>
#include <tbb/task_arena.h>
#include <tbb/task_scheduler_observer.h>

#include <optional>
#include <system_error>

#include "dichflow/log.hpp"
#include "run_state.hpp"
#include "thread_priority.hpp"

namespace dichflow {

namespace {

// A TBB worker helping a control-path stage (the pairing's parallel_for) works at the control path's priority
// while it is in the stage's arena, and at the normal one again when it leaves: otherwise the stage would wait
// for a helper that other processes preempt. Without the privilege the helper just stays at the normal priority
// (the lane has warned).
class ControlHelpers : public tbb::task_scheduler_observer {
 public:
  ControlHelpers(tbb::task_arena& arena, int control_nice, int normal_nice)
      : tbb::task_scheduler_observer(arena), control_nice_(control_nice), normal_nice_(normal_nice) {
    observe(true);
  }
  ~ControlHelpers() override { observe(false); }
  void on_scheduler_entry(bool worker) override {
    if (worker) (void)set_this_thread_nice(control_nice_);
  }
  void on_scheduler_exit(bool worker) override {
    if (worker) (void)set_this_thread_nice(normal_nice_);
  }

 private:
  const int control_nice_, normal_nice_;
};

}  // namespace

// Marks the control path: the stages marked in the graph and, upstream, every stage whose results a marked
// stage waits for (joined inputs; a sampled input or a back edge is not waited for). Stages are in
// topological order, so one pass from the end finds them all.
void Graph::Running::mark_control_path() {
  for (auto it = stages.rbegin(); it != stages.rend(); ++it) {
    StageRt& s = **it;
    s.on_control_path = s.rs->decl->control_path;
    for (auto& port : s.outputs)
      for (Conn* c : port) s.on_control_path = s.on_control_path || (c->to->on_control_path && !c->to->in_sampled[c->to_port]);
  }
}

// Called on every control-path thread (lanes and control sources) as it starts: ahead of the other processes
// when the system allows it, else a warning (once per run) and on at the normal priority.
void Graph::Running::raise_control_priority() {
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
void Graph::Running::name_control_thread(const StageRt& s) {
  pthread_setname_np(pthread_self(), ("ctl:" + s.name).substr(0, 15).c_str());
}

// Before the TBB nodes are made: a stage whose lane cannot get a thread runs on the workers instead.
void Graph::Running::start_lanes() {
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

void Graph::Running::lane_loop(StageRt& s) {
  raise_control_priority();
  name_control_thread(s);
  // TBB workers help this arena before the normal-priority one of the background stages.
  tbb::task_arena arena(cores, 1, tbb::task_arena::priority::high);
  std::optional<ControlHelpers> helpers;
  if (g.decl.settings.control_nice != 0) helpers.emplace(arena, g.decl.settings.control_nice, normal_nice);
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
void Graph::Running::end_lanes(bool join) {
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

}  // namespace dichflow
