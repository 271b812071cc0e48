// The data path of a run: a frame's envelopes joined per stage, `latest` queues dropping whole frames, one
// process() call per frame, results released in arrival order, and the counts of frames in flight.
#include <optional>

#include "run_state.hpp"

namespace dichflow {

void Graph::Running::deliver(Conn* c, const Header& h, const Message& m) {
  tracker.add(h, 1);
  c->delivered.fetch_add(1, std::memory_order_relaxed);
  offer(*c->to, c->to_port, c, h, m);
}

void Graph::Running::offer(StageRt& s, std::size_t port, Conn* via, const Header& h, const Message& m) {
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
void Graph::Running::wake(StageRt& s) {
  if (!s.lane) {
    wake_background(s);
    return;
  }
  {
    std::lock_guard lk(s.lane->mu);
    ++s.lane->tickets;
  }
  s.lane->cv.notify_one();
}

void Graph::Running::run_one(StageRt& s) {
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
void Graph::Running::finish(StageRt& s, std::uint64_t seq, Result r) {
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

const Message& Graph::Running::Context::input(std::string_view port) const {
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

void Graph::Running::Context::emit(std::string_view port, Message m) {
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

}  // namespace dichflow
