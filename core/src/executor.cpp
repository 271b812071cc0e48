// The course of one run (docs/architecture.md, "How the engine runs a graph"): set up, start the sources, wait for
// the end of the streams or a stop, halt, drain the frames in flight (bounded after an asked stop), stop every
// stage. The parts live beside it (run_state.hpp lists them).
#include <tbb/global_control.h>
#include <tbb/info.h>

#include "run_state.hpp"
#include "thread_priority.hpp"

namespace dichflow {

Graph::Running::~Running() {
  if (abandoned) {
    // A stage is stuck inside process(); destroying the graph would wait for it for ever.
    (void)background.release();
    for (auto& s : stages) (void)s->impl.release();
  }
}

void Graph::Running::fail(const std::string& stage, const std::string& message) {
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
void Graph::Running::request_stop() {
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
void Graph::Running::halt_all() {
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

RunResult Graph::Running::execute() {
  RunResult result;
  t0 = Clock::now();
  // Workers for both cores even though this thread only waits: TBB's default leaves one slot to the caller.
  cores = tbb::info::default_concurrency();
  normal_nice = this_thread_nice();
  tbb::global_control workers(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(cores) + 1);
  start_background();

  const std::string setup_error = set_up();
  if (!setup_error.empty()) {
    stop_all();
    result.status = RunResult::Status::Failed;
    result.error = setup_error;
    result.error_stage = error_stage;
    collect(result);
    return result;
  }

  start_lanes();
  make_background_nodes();

  std::vector<std::thread> source_threads = start_sources();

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
    wait_background();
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

// stop() for every started stage, sources first, whatever happened before.
void Graph::Running::stop_all() {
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

}  // namespace dichflow
