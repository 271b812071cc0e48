// Self-description (like gst-inspect): stage and resource specs as text or JSON; the resolved graph as
// YAML (`dichflow expand`) and Graphviz (`dichflow dot`).
#include <sstream>

#include "graph_model.hpp"

namespace dichflow {

namespace {

std::string json_escape(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else o += c;
    }
  }
  return o + "\"";
}

std::string json_value(const ParamValue& v) {
  if (auto s = std::get_if<std::string>(&v)) return json_escape(*s);
  return to_string(v);
}

std::string params_json(const std::vector<ParamSpec>& params) {
  std::ostringstream o;
  o << "[";
  for (std::size_t i = 0; i < params.size(); ++i) {
    const auto& p = params[i];
    o << (i ? "," : "") << "\n    {\"name\": " << json_escape(p.name) << ", \"type\": " << json_escape(to_string(p.type))
      << ", \"required\": " << (p.required() ? "true" : "false");
    if (p.default_value) o << ", \"default\": " << json_value(*p.default_value);
    if (p.min) o << ", \"min\": " << *p.min;
    if (p.max) o << ", \"max\": " << *p.max;
    if (!p.choices.empty()) {
      o << ", \"choices\": [";
      for (std::size_t c = 0; c < p.choices.size(); ++c) o << (c ? ", " : "") << json_escape(p.choices[c]);
      o << "]";
    }
    if (!p.unit.empty()) o << ", \"unit\": " << json_escape(p.unit);
    if (!p.resource_type.empty()) o << ", \"resource_type\": " << json_escape(p.resource_type);
    o << ", \"doc\": " << json_escape(p.doc) << "}";
  }
  o << (params.empty() ? "]" : "\n  ]");
  return o.str();
}

std::string params_text(const std::vector<ParamSpec>& params) {
  std::ostringstream o;
  o << "Parameters:\n";
  if (params.empty()) o << "  (none)\n";
  for (auto& p : params) {
    o << "  " << p.name << " (" << to_string(p.type) << (p.unit.empty() ? "" : ", " + p.unit) << ")";
    if (p.required()) o << "  required";
    else o << "  default: " << to_string(*p.default_value);
    if (p.min || p.max)
      o << "  range: [" << (p.min ? to_string(ParamValue(*p.min)) : "-inf") << ", " << (p.max ? to_string(ParamValue(*p.max)) : "inf") << "]";
    if (!p.choices.empty()) {
      o << "  one of:";
      for (auto& c : p.choices) o << " " << c;
    }
    if (!p.resource_type.empty()) o << "  resource type: " << p.resource_type;
    o << "\n      " << p.doc << "\n";
  }
  return o.str();
}

std::string port_type(const PortSpec& p) { return p.type ? std::string(p.type->name) : std::string("any"); }

}  // namespace

std::string describe_stage(const StageSpec& s, bool json) {
  std::ostringstream o;
  if (json) {
    auto ports = [&](const std::vector<PortSpec>& v, bool in) {
      std::ostringstream p;
      p << "[";
      for (std::size_t i = 0; i < v.size(); ++i) {
        p << (i ? "," : "") << "\n    {\"name\": " << json_escape(v[i].name) << ", \"type\": " << json_escape(port_type(v[i]));
        if (in) p << ", \"optional\": " << (v[i].optional ? "true" : "false") << ", \"sampled\": " << (v[i].sampled ? "true" : "false");
        p << ", \"doc\": " << json_escape(v[i].doc) << "}";
      }
      p << (v.empty() ? "]" : "\n  ]");
      return p.str();
    };
    o << "{\n  \"type\": " << json_escape(s.type()) << ",\n  \"kind\": " << json_escape(to_string(s.kind()))
      << ",\n  \"doc\": " << json_escape(s.doc()) << ",\n  \"plugin\": " << json_escape(s.plugin)
      << ",\n  \"concurrent\": " << (s.is_concurrent() ? "true" : "false") << ",\n  \"inputs\": " << ports(s.inputs(), true)
      << ",\n  \"outputs\": " << ports(s.outputs(), false) << ",\n  \"params\": " << params_json(s.params()) << "\n}\n";
    return o.str();
  }
  o << s.type() << " — " << s.doc() << "\n\n";
  o << "Kind: " << to_string(s.kind()) << (s.is_concurrent() ? ", concurrent (frames may be processed in parallel)" : ", serial")
    << (s.kind() == StageKind::Source && s.is_auxiliary() ? ", auxiliary (does not keep the graph alive; `keep_alive: true` to change)" : "")
    << "\n";
  o << "Plugin: " << s.plugin << "\n\nInputs:\n";
  if (s.inputs().empty()) o << "  (none)\n";
  for (auto& p : s.inputs())
    o << "  " << p.name << " : " << port_type(p) << (p.sampled ? "  (sampled: latest value, not joined)" : p.optional ? "  (optional)" : "")
      << "\n      " << p.doc << "\n";
  o << "Outputs:\n";
  if (s.outputs().empty()) o << "  (none)\n";
  for (auto& p : s.outputs()) o << "  " << p.name << " : " << port_type(p) << "\n      " << p.doc << "\n";
  o << params_text(s.params());
  return o.str();
}

std::string describe_resource(const ResourceSpec& r, bool json) {
  if (json) {
    std::ostringstream o;
    o << "{\n  \"type\": " << json_escape(r.type()) << ",\n  \"kind\": \"resource\",\n  \"doc\": " << json_escape(r.doc())
      << ",\n  \"plugin\": " << json_escape(r.plugin) << ",\n  \"params\": " << params_json(r.params()) << "\n}\n";
    return o.str();
  }
  return r.type() + " — " + r.doc() + "\n\nKind: resource (shared object declared under resources:)\nPlugin: " + r.plugin + "\n\n" +
         params_text(r.params());
}

namespace {
std::string yaml_scalar(const std::string& s) {
  bool plain = !s.empty() && s.find_first_of(":#{}[],&*!|>'\"%@`\n") == std::string::npos && s.front() != ' ' && s.back() != ' ' &&
               s.front() != '-' && s.front() != '?';
  if (plain) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') { o += "\\n"; continue; }
    o += c;
  }
  return o + "\"";
}
}  // namespace

std::string describe_variables(const std::string& file, const std::vector<GraphVariable>& variables) {
  std::ostringstream o;
  o << "# Variables of " << file << ": defaults as written (${cwd} is the current directory), docs after '#'.\n"
    << "# Set them with --set NAME=VALUE, or save this, edit it and give it with --params FILE.yaml.\n";
  if (variables.empty()) o << "# (none: stage parameters are set with --set STAGE.PARAM=VALUE)\n";
  std::size_t width = 0;
  std::vector<std::string> lines;
  for (auto& v : variables) {
    lines.push_back(v.name + ":" + (v.has_default ? " " + yaml_scalar(v.default_value) : std::string()));
    width = std::max(width, lines.back().size());
  }
  for (std::size_t i = 0; i < variables.size(); ++i) {
    const auto& v = variables[i];
    std::string doc = v.doc;
    if (!v.has_default) doc = "required (no default)" + (doc.empty() ? std::string() : ": " + doc);
    o << lines[i];
    if (!doc.empty()) o << std::string(width - lines[i].size() + 2, ' ') << "# " << doc;
    o << "\n";
  }
  return o.str();
}

std::string expand_yaml(const ResolvedGraph& g) {
  std::ostringstream o;
  o << "# resolved from " << g.decl.file << " (includes, variables and --set applied; defaults shown)\n";
  o << "dichflow: 1\n";
  if (!g.decl.name.empty()) o << "name: " << yaml_scalar(g.decl.name) << "\n";
  if (!g.decl.variables.empty()) {
    o << "variables:\n";
    for (auto& [k, v] : g.decl.variables) {
      o << "  " << k << ": " << yaml_scalar(v);
      if (auto d = g.decl.variable_docs.find(k); d != g.decl.variable_docs.end()) o << "  # " << d->second;
      o << "\n";
    }
  }
  o << "settings:\n  max_frames_in_flight: " << g.decl.settings.max_frames_in_flight
    << "\n  drain_timeout: " << g.decl.settings.drain_timeout.count() / 1000.0
    << "\n  control_nice: " << g.decl.settings.control_nice << "\n";
  if (!g.resources.empty()) {
    o << "resources:\n";
    for (auto& r : g.resources) {
      o << "  " << yaml_scalar(r.decl->name) << ":\n    type: " << r.decl->type << "\n";
      if (!r.params.empty()) {
        o << "    params:\n";
        for (auto& [k, p] : r.params) o << "      " << k << ": " << yaml_scalar(to_string(p.value)) << (p.was_set ? "" : "  # default") << "\n";
      }
    }
  }
  o << "stages:\n";
  for (auto& s : g.stages) {
    o << "  " << yaml_scalar(s.decl->name) << ":\n    type: " << s.decl->type << "\n";
    if (!s.decl->pace.empty()) o << "    pace: " << s.decl->pace << "\n";
    if (s.decl->keep_alive >= 0) o << "    keep_alive: " << (s.decl->keep_alive ? "true" : "false") << "\n";
    if (s.decl->control_path) o << "    control_path: true\n";
    if (!s.params.empty()) {
      o << "    params:\n";
      for (auto& [k, p] : s.params) o << "      " << k << ": " << yaml_scalar(to_string(p.value)) << (p.was_set ? "" : "  # default") << "\n";
    }
  }
  o << "connections:\n";
  for (auto& c : g.connections) {
    const auto& d = *c.decl;
    if (d.policy == QueuePolicy::Block && !d.back_edge) {
      o << "  - " << yaml_scalar(d.from.str() + " -> " + d.to.str()) << "\n";
    } else {
      o << "  - {from: " << yaml_scalar(d.from.str()) << ", to: " << yaml_scalar(d.to.str());
      if (d.policy == QueuePolicy::Latest) o << ", queue: latest, capacity: " << d.capacity;
      if (d.back_edge) o << ", back_edge: true";
      o << "}\n";
    }
  }
  return o.str();
}

std::string to_dot(const ResolvedGraph& g) {
  std::ostringstream o;
  auto id = [](const std::string& n) { return "\"" + n + "\""; };
  o << "digraph " << id(g.decl.name.empty() ? "dichflow" : g.decl.name) << " {\n  rankdir=LR;\n  node [shape=record, fontname=\"Helvetica\"];\n";
  // Group stages of each included subgraph in a cluster.
  std::map<std::string, std::vector<const ResolvedStage*>> clusters;
  for (auto& s : g.stages) {
    auto slash = s.decl->name.rfind('/');
    clusters[slash == std::string::npos ? "" : s.decl->name.substr(0, slash)].push_back(&s);
  }
  int k = 0;
  for (auto& [prefix, list] : clusters) {
    if (!prefix.empty()) o << "  subgraph cluster_" << k++ << " {\n    label=" << id(prefix) << ";\n    style=dashed;\n";
    for (auto* s : list) {
      std::string ins, outs;
      for (auto& p : s->spec->inputs()) ins += (ins.empty() ? "" : "|") + std::string("<i_") + p.name + "> " + p.name;
      for (auto& p : s->spec->outputs()) outs += (outs.empty() ? "" : "|") + std::string("<o_") + p.name + "> " + p.name;
      o << (prefix.empty() ? "  " : "    ") << id(s->decl->name) << " [label=\"{" << (ins.empty() ? "" : "{" + ins + "}|") << s->decl->name
        << "\\n(" << s->decl->type << ")" << (outs.empty() ? "" : "|{" + outs + "}") << "}\""
        << (s->spec->kind() == StageKind::Source ? ", style=filled, fillcolor=\"#dde8f5\"" : s->spec->kind() == StageKind::Sink ? ", style=filled, fillcolor=\"#f5e6dd\"" : "")
        << "];\n";
    }
    if (!prefix.empty()) o << "  }\n";
  }
  for (auto& c : g.connections) {
    const auto& d = *c.decl;
    const auto& from = g.stages[c.from_stage];
    const auto& port = from.spec->outputs()[c.from_port];
    o << "  " << id(d.from.stage) << ":o_" << d.from.port << " -> " << id(d.to.stage) << ":i_" << d.to.port << " [label=" << id(std::string(port.type->name))
      << (d.policy == QueuePolicy::Latest ? ", color=orange, xlabel=\"latest(" + std::to_string(d.capacity) + ")\"" : "")
      << (d.back_edge ? ", style=dashed, constraint=false" : "") << "];\n";
  }
  o << "}\n";
  return o.str();
}

}  // namespace dichflow
