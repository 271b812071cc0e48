// Making a run: resources created and configured, a runtime per stage (ports, queues, sources numbered),
// connections wired, the control path marked, stages created, configured, then started sinks first.
#include "dichflow/log.hpp"
#include "run_state.hpp"

namespace dichflow {

namespace {

// A stage's (or resource's) checked parameters and the resources it names, as Stage::configure() reads them.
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

}  // namespace

std::string Graph::Running::set_up() {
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
  return setup_error;
}

}  // namespace dichflow
