// The background stages (every stage not on the control path) run on the TBB workers: one
// tbb::flow::function_node per stage (serial, or unlimited when the stage is concurrent) in a flow graph inside a
// task_arena that uses every core. Nodes are not linked: the data path (run_dataflow.cpp) puts one token per ready
// frame into the stage's node, which calls run_one().
#include <pthread.h>
#include <tbb/flow_graph.h>
#include <tbb/task_arena.h>
#include <tbb/task_scheduler_observer.h>

#include <string_view>

#include "run_state.hpp"
#include "thread_priority.hpp"

namespace dichflow {

namespace {

// TBB starts its workers lazily, from whichever thread first asks for them: possibly a control-path thread, whose
// nice value and name a new thread inherits. A thread entering the background arena takes the engine thread's back,
// so that background stages never run ahead of other processes by accident.
class BackgroundThreads : public tbb::task_scheduler_observer {
 public:
  BackgroundThreads(tbb::task_arena& arena, int nice) : tbb::task_scheduler_observer(arena), nice_(nice) {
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

struct Graph::Running::Background {
  Background(int cores, int normal_nice) : arena(cores, 0), threads(arena, normal_nice) {}
  tbb::task_arena arena;
  BackgroundThreads threads;
  // Declared after the graph so that they are destroyed before it: each function_node unlinks itself from the
  // graph's node list in its destructor, so the graph must still exist then.
  std::unique_ptr<tbb::flow::graph> flow;
  std::vector<std::unique_ptr<tbb::flow::function_node<int>>> nodes;  // by stage index; null: source or lane
};

void Graph::Running::BackgroundDeleter::operator()(Background* b) const { delete b; }

void Graph::Running::start_background() { background.reset(new Background(cores, normal_nice)); }

void Graph::Running::make_background_nodes() {
  background->nodes.resize(stages.size());
  background->arena.execute([&] {
    background->flow = std::make_unique<tbb::flow::graph>();
    for (auto& s : stages) {
      if (s->kind == StageKind::Source || s->lane) continue;
      StageRt* sp = s.get();
      const std::size_t conc = s->rs->spec->is_concurrent() ? tbb::flow::unlimited : tbb::flow::serial;
      background->nodes[s->index] = std::make_unique<tbb::flow::function_node<int>>(*background->flow, conc, [this, sp](int) {
        run_one(*sp);
        return tbb::flow::continue_msg();
      });
    }
  });
}

void Graph::Running::wake_background(StageRt& s) { background->nodes[s.index]->try_put(0); }

void Graph::Running::wait_background() {
  background->arena.execute([&] { background->flow->wait_for_all(); });
}

}  // namespace dichflow
