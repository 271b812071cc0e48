// dichflow::Graph: a resolved graph and its run (run_state.hpp), stoppable from any thread.
#include "run_state.hpp"

namespace dichflow {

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

}  // namespace dichflow
