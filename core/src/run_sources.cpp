// Sources run on threads of their own: a source blocked on a device never holds a TBB worker, and interrupt()
// can wake it. Each waits for a free frame slot (settings.max_frames_in_flight), produces, paces (pace:
// recorded) and hands its frame to the data path.
#include <system_error>

#include "run_state.hpp"

namespace dichflow {

// One thread per source; counts the sources that keep the graph alive first.
std::vector<std::thread> Graph::Running::start_sources() {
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
  return source_threads;
}

void Graph::Running::source_loop(StageRt& s) {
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

}  // namespace dichflow
