// Timing samples and what a run reports: per-stage calls, connections (delivered, dropped), end-to-end latency.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "run_state.hpp"

namespace dichflow {

void Samples::add(double v) {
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

void Samples::summarize(std::uint64_t& count, double& mean, double& p50, double& p99, double& max) {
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

void Graph::Running::collect(RunResult& r) {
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
