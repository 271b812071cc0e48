// YAML graph files -> GraphDecl: includes, variables, overrides; every structural problem reported with its
// file:line:column. Type-level checks (stage types, parameters, ports) happen in resolve.cpp.
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <set>
#include <sstream>
#include <unordered_map>

#include "graph_model.hpp"

namespace fs = std::filesystem;

namespace dichflow {

namespace {

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  auto near = nearest_names(word, candidates);
  if (near.empty()) return candidates.empty() ? std::string() : "expected one of: " + join(candidates);
  return "did you mean '" + near.front() + "'? (expected one of: " + join(candidates) + ")";
}

struct Variable {
  std::string value;
  bool defined = false;  // has a default or was set
  SourceLocation where;
  // Where a relative path in the value is relative to: the directory of the file that wrote the value, or
  // the current directory for --set. A path parameter that starts with ${var} takes this base.
  fs::path base_dir;
};

struct GivenValue {
  std::string value;
  fs::path base_dir;
  SourceLocation where;  // of the `with:` key (empty for --set, which the top level checks)
};

// A graph is a few kB; 16 MB holds ~300 k stages. Anything larger is a mistake (a record, a video, /dev/zero)
// and would only exhaust memory before the first useful message.
constexpr std::size_t kMaxGraphFileBytes = 16u << 20;
// Stage, resource and include names: long enough for any real name, short enough to read in a message.
constexpr std::size_t kMaxNameLength = 200;

const char* file_kind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

// The whole text of a graph file, or nothing (the reason reported at `where`). Only regular files: a FIFO would
// block the load for ever and a device never ends. Opened non-blocking and checked on the descriptor, so that a
// FIFO put in place after a check cannot block either.
std::optional<std::string> read_graph_text(const fs::path& p, const SourceLocation& where, const std::string& what, Diagnostics& d) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    d.error(where, "cannot open " + what + " " + p.string() + ": " + std::strerror(err),
            err == ENOENT ? "no such file; paths are relative to the file that names them (--set and the command line: to the current directory)"
            : err == EACCES ? "check its permissions"
                            : "give a readable YAML file");
    return std::nullopt;
  }
  struct Closer { int fd; ~Closer() { ::close(fd); } } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    d.error(where, what + " " + p.string() + " is " + file_kind(st.st_mode) + ", not a regular file",
            S_ISDIR(st.st_mode) ? "name a .yaml file inside it" : "graph files are read whole before anything runs: save the text to a file and give that");
    return std::nullopt;
  }
  if (static_cast<std::uintmax_t>(st.st_size) > kMaxGraphFileBytes) {
    d.error(where, what + " " + p.string() + " has " + std::to_string(st.st_size) + " bytes, more than a graph file may have (" +
                       std::to_string(kMaxGraphFileBytes >> 20) + " MB)",
            "is this the right file? A graph of a thousand stages is about 100 kB");
    return std::nullopt;
  }
  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  // A regular file that grows while it is read is read up to the limit, then refused.
  while (true) {
    if (got == text.size()) {
      if (text.size() > kMaxGraphFileBytes) {
        d.error(where, what + " " + p.string() + " grew beyond " + std::to_string(kMaxGraphFileBytes >> 20) + " MB while it was read",
                "give a graph file that is not being written");
        return std::nullopt;
      }
      text.resize(text.size() + 4096);
    }
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      d.error(where, "cannot read " + what + " " + p.string() + ": " + std::strerror(errno));
      return std::nullopt;
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  text.resize(got);
  return text;
}

// Where each YAML document of a stream starts; nothing is built. Used instead of YAML::LoadAll, which loops
// for ever (allocating) on a stray ',' outside a flow collection in yaml-cpp 0.7 (jbeder/yaml-cpp#1040,
// fixed upstream by #1319, after the version Debian 12 ships): the parser then reports a new document at the
// same place again and again, which is how it is recognised here.
struct DocumentStarts final : YAML::EventHandler {
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& m) override { starts.push_back(m); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

// Parses one graph document. A second document (after `---`) is an error, not silently dropped.
std::optional<YAML::Node> parse_yaml(const std::string& text, const std::string& file, Diagnostics& d) {
  YAML::Node root;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    DocumentStarts seen;
    // Two documents are enough to know the file is wrong; a third is never parsed.
    while (seen.starts.size() < 2 && parser.HandleNextDocument(seen)) {
      const std::size_t n = seen.starts.size();
      if (n >= 2 && seen.starts[n - 1].pos == seen.starts[n - 2].pos) {
        const YAML::Mark m = seen.starts.back();
        const char c = m.pos >= 0 && static_cast<std::size_t>(m.pos) < text.size() ? text[static_cast<std::size_t>(m.pos)] : ' ';
        d.error({file, m.line + 1, m.column + 1},
                std::string("malformed YAML: unexpected '") + c + "' here",
                c == ','
                    ? "a ',' separates items only inside [ ] or { }; quote a value that starts with ','"
                    : "check indentation and quoting near this place");
        return std::nullopt;
      }
    }
    if (seen.starts.size() > 1) {
      const YAML::Mark m = seen.starts[1];
      d.error({file, m.line + 1, m.column + 1},
              "the file holds more than one YAML document (separated by ---); a graph file is one document",
              "remove the `---` line and what follows it, or merge it into the first document");
      return std::nullopt;
    }
    if (!seen.starts.empty()) root = YAML::Load(text);
  } catch (const YAML::DeepRecursion& e) {
    // yaml-cpp 0.7 gives this one the message "bad file".
    d.error({file, e.mark.line + 1, e.mark.column + 1}, "the YAML is nested too deeply (yaml-cpp stops at 2000 levels of maps and lists)",
            "a graph needs a handful of levels (stages: -> name: -> params: -> value); is this a generated or damaged file?");
    return std::nullopt;
  } catch (const YAML::Exception& e) {
    std::string hint = "check indentation and quoting near this place";
    if (e.msg == YAML::ErrorMsg::MAP_VALUE || e.msg == YAML::ErrorMsg::END_OF_MAP || e.msg == YAML::ErrorMsg::BLOCK_ENTRY) {
      // YAML allows a plain key on one line up to 1024 characters; a longer one ends the key early.
      std::size_t start = 0, line = 0;
      for (std::size_t i = 0; i < text.size() && line < static_cast<std::size_t>(std::max(e.mark.line, 0)); ++i)
        if (text[i] == '\n') { ++line; start = i + 1; }
      const std::size_t end = text.find('\n', start);
      if ((end == std::string::npos ? text.size() : end) - start > 1024)
        hint = "this line is longer than 1024 characters: YAML does not allow a key that long (a stage name has at most " +
               std::to_string(kMaxNameLength) + ")";
    }
    d.error({file, e.mark.line + 1, e.mark.column + 1}, "malformed YAML: " + e.msg, hint);
    return std::nullopt;
  }
  return root;
}

// A stage, resource or include name as written: characters allowed and length.
void check_name(const std::string& name, const std::string& what, const SourceLocation& where, Diagnostics& d) {
  if (name.empty())
    d.error(where, what + " name is empty", "give it a name of letters, digits, '_' and '-'");
  else if (name.size() > kMaxNameLength)
    d.error(where, what + " name is " + std::to_string(name.size()) + " characters long ('" + name.substr(0, 40) + "...')",
            "at most " + std::to_string(kMaxNameLength) + " characters");
  else if (name.find_first_of("./ ") != std::string::npos)
    d.error(where, what + " name '" + name + "' may not contain '.', '/' or spaces", "use letters, digits, '_' and '-'");
}

struct Interface {
  std::map<std::string, std::vector<Endpoint>> inputs;  // interface name -> inner endpoints (full names)
  std::map<std::string, Endpoint> outputs;
};

// The comment at the end of line `line` (1-based) of `text`, trimmed: a variable's doc in the short form
// `name: value   # what it is`. A '#' counts only outside quotes and after a blank, as in YAML.
std::string trailing_comment(const std::string& text, int line) {
  if (line <= 0) return {};
  std::size_t start = 0;
  for (int l = 1; l < line && start != std::string::npos; ++l) {
    start = text.find('\n', start);
    if (start != std::string::npos) ++start;
  }
  if (start == std::string::npos || start >= text.size()) return {};
  const std::size_t end = std::min(text.find('\n', start), text.size());
  char quote = 0;
  for (std::size_t i = start; i < end; ++i) {
    const char c = text[i];
    if (quote) {
      if (c == '\\' && quote == '"') ++i;
      else if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == start || text[i - 1] == ' ' || text[i - 1] == '\t')) {
      std::string doc = text.substr(i + 1, end - i - 1);
      const auto b = doc.find_first_not_of(" \t"), e = doc.find_last_not_of(" \t\r");
      return b == std::string::npos ? std::string() : doc.substr(b, e - b + 1);
    }
  }
  return {};
}

SourceLocation command_line() { return {"<command line>", 0, 0}; }

class Parser {
 public:
  Parser(Diagnostics& d, const std::vector<Override>& overrides, const std::string* top_text = nullptr)
      : diags_(d), overrides_(overrides), top_text_(top_text) {}

  GraphDecl parse_top(const YAML::Node& root, const std::string& file, const fs::path& base_dir) {
    std::error_code ec;
    if (fs::exists(file, ec)) include_stack_.push_back(fs::weakly_canonical(file, ec).string());
    GraphDecl g;
    g.file = file;
    g.base_dir = base_dir;
    std::map<std::string, GivenValue> var_overrides;
    for (auto& o : overrides_)
      if (o.key.find('.') == std::string::npos) var_overrides[o.key] = {o.value, fs::current_path(), o.where};
    parse_document(root, file, base_dir, "", var_overrides, g, /*top=*/true, nullptr);
    apply_stage_overrides(g);
    return g;
  }

 private:
  Diagnostics& diags_;
  const std::vector<Override>& overrides_;
  const std::string* top_text_;  // the top-level file's text: variable docs are its comments
  std::vector<std::string> include_stack_;
  std::map<std::string, Interface> interfaces_;  // include prefix (without '/') -> interface
  std::set<std::string> used_var_overrides_;
  std::unordered_map<std::string, std::size_t> stage_index_, resource_index_;  // full name -> position in the GraphDecl

  SourceLocation at(const std::string& file, const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    if (m.line < 0) return {file, 0, 0};
    return {file, m.line + 1, m.column + 1};
  }

  // Iterates a map, reporting unknown and duplicate keys. Returns false when `n` is not a map.
  template <class F>
  bool for_each_key(const YAML::Node& n, const std::string& file, const std::string& what,
                    const std::vector<std::string>& allowed, F&& f) {
    if (!n.IsMap()) {
      diags_.error(at(file, n), what + " must be a mapping (key: value lines), not a " + (n.IsSequence() ? "list" : n.IsNull() ? "null" : "single value"),
                   allowed.empty() ? "write one `key: value` per line, indented under it, or {key: value, ...}"
                                   : "keys: " + join(allowed));
      return false;
    }
    std::set<std::string> seen;
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string key = it->first.as<std::string>("");
      if (!seen.insert(key).second) {
        diags_.error(at(file, it->first), "duplicate key '" + key + "' in " + what,
                     "each key may appear once; remove or rename one of them");
        continue;
      }
      if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        diags_.error(at(file, it->first), "unknown key '" + key + "' in " + what, did_you_mean(key, allowed));
        continue;
      }
      f(key, it->first, it->second);
    }
    return true;
  }

  std::optional<std::string> scalar(const YAML::Node& n, const std::string& file, const std::string& what) {
    if (!n.IsScalar()) {
      diags_.error(at(file, n), what + " must be a single value, not a " + (n.IsMap() ? "mapping" : n.IsSequence() ? "list" : "null"),
                   n.IsNull() ? "write a value after the colon (quote it, e.g. \"\", for an empty string)"
                              : std::string("write it on one line after the colon; a value containing ") + (n.IsMap() ? "': ' or '{'" : "',' or '['") +
                                    " must be quoted");
      return std::nullopt;
    }
    return n.Scalar();
  }

  // ${name}, ${name:-default}, ${env:NAME}, ${env:NAME:-default}; "$$" is a literal '$'.
  std::string substitute(const std::string& text, const std::map<std::string, Variable>& vars, const SourceLocation& where,
                         fs::path* base_out = nullptr) {
    if (base_out && text.rfind("${", 0) == 0) {
      const auto close = text.find_first_of(":}", 2);
      auto it = close == std::string::npos ? vars.end() : vars.find(text.substr(2, close - 2));
      if (it != vars.end() && it->second.defined && !it->second.base_dir.empty()) *base_out = it->second.base_dir;
    }
    std::string out;
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] != '$') { out += text[i]; continue; }
      if (i + 1 < text.size() && text[i + 1] == '$') { out += '$'; ++i; continue; }
      if (i + 1 >= text.size() || text[i + 1] != '{') { out += '$'; continue; }
      const std::size_t close = text.find('}', i + 2);
      if (close == std::string::npos) {
        diags_.error(where, "unterminated variable reference in '" + text + "'", "write ${name} or ${name:-default}; a literal $ is $$");
        return text;
      }
      std::string expr = text.substr(i + 2, close - i - 2);
      std::optional<std::string> fallback;
      if (auto p = expr.find(":-"); p != std::string::npos) {
        fallback = expr.substr(p + 2);
        expr = expr.substr(0, p);
      }
      if (expr.rfind("env:", 0) == 0) {
        const std::string env = expr.substr(4);
        const char* v = std::getenv(env.c_str());
        if (v) out += v;
        else if (fallback) out += *fallback;
        else diags_.error(where, "environment variable " + env + " is not set", "set it, or give a default: ${env:" + env + ":-value}");
      } else if (expr == "cwd" && !vars.count("cwd")) {
        // The directory dichflow runs in: where default outputs go (a graph's own folder is the checkout).
        std::error_code ec;
        const fs::path cwd = fs::current_path(ec);
        if (ec) diags_.error(where, "${cwd}: the current directory is not accessible: " + ec.message(), "run dichflow from an existing directory");
        else out += cwd.string();
      } else {
        auto it = vars.find(expr);
        if (it != vars.end() && it->second.defined) out += it->second.value;
        else if (fallback) out += *fallback;
        else if (it != vars.end())
          diags_.error(where, "variable '" + expr + "' has no value", "give it with --set " + expr + "=VALUE (or `with:` when included)");
        else {
          std::vector<std::string> names;
          for (auto& [k, v] : vars) names.push_back(k);
          diags_.error(where, "unknown variable '" + expr + "'",
                       names.empty() ? "declare it under `variables:`" : did_you_mean(expr, names) + "; or declare it under `variables:`");
        }
      }
      i = close;
    }
    return out;
  }

  ScalarDecl scalar_decl(const YAML::Node& n, const std::string& file, const fs::path& base, const std::map<std::string, Variable>& vars,
                         const std::string& what) {
    ScalarDecl s;
    s.where = at(file, n);
    s.base_dir = base;
    // Counted by size (O(1)): what these report is always an error, and this runs once per value.
    const std::size_t before = diags_.all().size();
    if (auto v = scalar(n, file, what)) s.text = substitute(*v, vars, s.where, &s.base_dir);
    s.invalid = diags_.all().size() != before;
    return s;
  }

  void parse_params(const YAML::Node& n, const std::string& file, const fs::path& base, const std::map<std::string, Variable>& vars,
                    const std::string& owner, std::vector<std::pair<std::string, ScalarDecl>>& params,
                    std::map<std::string, SourceLocation>& key_where) {
    for_each_key(n, file, "params of " + owner, {}, [&](const std::string& key, const YAML::Node& k, const YAML::Node& v) {
      key_where[key] = at(file, k);
      params.emplace_back(key, scalar_decl(v, file, base, vars, "parameter '" + key + "' of " + owner));
    });
  }

  void parse_document(const YAML::Node& root, const std::string& file, const fs::path& base, const std::string& prefix,
                      const std::map<std::string, GivenValue>& given, GraphDecl& g, bool top, Interface* iface) {
    if (!root.IsDefined() || root.IsNull()) {
      diags_.error({file, 1, 1}, "the graph file is empty", "a graph has at least `stages:`; see docs/graph-format.md");
      return;
    }
    static const std::vector<std::string> top_keys{"dichflow", "name", "description", "variables", "settings", "plugin_path",
                                                   "include", "resources", "stages", "connections", "inputs", "outputs"};
    if (!root.IsMap()) {
      diags_.error(at(file, root), "a graph file must be a mapping with keys such as stages: and connections:",
                   "expected keys: " + join(top_keys));
      return;
    }
    std::map<std::string, YAML::Node> sections;
    std::map<std::string, YAML::Node> section_keys;
    for_each_key(root, file, "the graph file", top_keys, [&](const std::string& key, const YAML::Node& k, const YAML::Node& v) {
      sections[key] = v;
      section_keys[key] = k;
    });

    if (sections.count("dichflow")) {
      auto v = scalar(sections["dichflow"], file, "dichflow (format version)");
      if (v && *v != "1") diags_.error(at(file, sections["dichflow"]), "unsupported graph format version '" + *v + "'", "this dichflow reads format 1: write `dichflow: 1`");
    }

    // Variables: declared defaults, then what the includer (or the command line) gives.
    std::map<std::string, Variable> vars;
    if (sections.count("variables")) {
      for_each_key(sections["variables"], file, "variables", {}, [&](const std::string& key, const YAML::Node& k, const YAML::Node& v) {
        Variable var;
        var.where = at(file, k);
        var.base_dir = base;
        if (top && top_text_) {
          const std::string doc = trailing_comment(*top_text_, var.where.line);
          if (!doc.empty()) g.variable_docs[key] = doc;
        }
        if (v.IsMap()) {
          for_each_key(v, file, "variable '" + key + "'", {"default", "doc"}, [&](const std::string& vk, const YAML::Node&, const YAML::Node& vv) {
            if (vk == "default") {
              if (auto s = scalar(vv, file, "default of variable '" + key + "'")) { var.value = *s; var.defined = true; }
            } else if (vk == "doc" && top) {
              if (auto s = scalar(vv, file, "doc of variable '" + key + "'")) g.variable_docs[key] = *s;
            }
          });
        } else if (v.IsNull()) {
          var.defined = false;  // must be given
        } else if (auto s = scalar(v, file, "variable '" + key + "'")) {
          var.value = *s;
          var.defined = true;
        }
        vars[key] = var;
      });
    }
    for (auto& [k, v] : given) {
      auto it = vars.find(k);
      if (it == vars.end()) {
        std::vector<std::string> names;
        for (auto& [n, _] : vars) names.push_back(n);
        if (top) {
          const bool cli = v.where.file.empty();
          diags_.error(cli ? command_line() : v.where, (cli ? "--set " + k + "=...: " : k + ": ") + "the graph declares no variable '" + k + "'",
                       names.empty() ? "the graph has no variables; to set a stage parameter write --set STAGE.PARAM=VALUE"
                                     : did_you_mean(k, names) + "; to set a stage parameter write --set STAGE.PARAM=VALUE");
        } else {
          diags_.error(v.where, "with: " + k + ": the included file " + file + " declares no variable '" + k + "'",
                       names.empty() ? "it has no variables: remove " + k + " from with:"
                                     : did_you_mean(k, names) + "; only variables it declares under `variables:` can be given");
        }
        continue;
      }
      it->second.value = v.value;
      it->second.base_dir = v.base_dir;
      it->second.defined = true;
    }
    // Variable defaults may refer to the environment or to earlier variables.
    for (auto& [k, v] : vars)
      if (v.defined) v.value = substitute(v.value, vars, v.where, &v.base_dir);
    if (top)
      for (auto& [k, v] : vars) g.variables[k] = v.defined ? v.value : std::string("<unset>");

    if (top) {
      if (sections.count("name")) if (auto v = scalar(sections["name"], file, "name")) g.name = *v;
      if (sections.count("description")) if (auto v = scalar(sections["description"], file, "description")) g.description = *v;
    }

    if (sections.count("settings")) {
      if (!top) {
        diags_.error(at(file, section_keys["settings"]), "settings: belongs in the top-level graph, not in an included file",
                     "move it to the graph that includes this file");
      } else {
        for_each_key(sections["settings"], file, "settings", {"max_frames_in_flight", "drain_timeout", "control_nice"},
                     [&](const std::string& key, const YAML::Node&, const YAML::Node& v) {
                       auto s = scalar_decl(v, file, base, vars, key);
                       try {
                         std::size_t used = 0;
                         if (key == "max_frames_in_flight") {
                           long n = std::stol(s.text, &used);
                           if (used != s.text.size() || n < 1 || n > 100000) throw std::invalid_argument("");
                           g.settings.max_frames_in_flight = static_cast<std::size_t>(n);
                         } else if (key == "control_nice") {
                           long n = std::stol(s.text, &used);
                           if (used != s.text.size() || n < -20 || n > 0) throw std::invalid_argument("");
                           g.settings.control_nice = static_cast<int>(n);
                         } else {
                           double sec = std::stod(s.text, &used);
                           if (used != s.text.size() || sec <= 0 || sec > 3600) throw std::invalid_argument("");
                           g.settings.drain_timeout = std::chrono::milliseconds(static_cast<long>(sec * 1000));
                         }
                       } catch (const std::exception&) {
                         diags_.error(s.where, "settings." + key + ": '" + s.text + "' is not valid",
                                      key == "max_frames_in_flight" ? "an integer from 1 to 100000"
                                      : key == "control_nice"       ? "a nice value from -20 (most ahead) to 0 (leave the threads as they are)"
                                                                    : "seconds, a number above 0 (e.g. 5 or 0.5)");
                       }
                     });
      }
    }

    if (sections.count("plugin_path")) {
      const YAML::Node& pp = sections["plugin_path"];
      std::vector<YAML::Node> items;
      if (pp.IsSequence()) for (auto x : pp) items.push_back(x);
      else items.push_back(pp);
      for (auto& item : items) {
        auto s = scalar_decl(item, file, base, vars, "plugin_path entry");
        fs::path p(s.text);
        if (p.is_relative()) p = base / p;
        g.plugin_dirs.emplace_back(p.lexically_normal(), s.where);
      }
    }

    if (sections.count("resources")) {
      for_each_key(sections["resources"], file, "resources", {}, [&](const std::string& key, const YAML::Node& k, const YAML::Node& v) {
        ResourceDecl r;
        r.name = prefix + key;
        r.where = at(file, k);
        r.scope = prefix;
        check_name(key, "resource", r.where, diags_);
        if (auto [it, fresh] = resource_index_.emplace(r.name, g.resources.size()); !fresh)
          diags_.error(r.where, "duplicate resource name '" + r.name + "'", "first declared at " + g.resources[it->second].where.str());
        bool has_type = false;
        for_each_key(v, file, "resource '" + key + "'", {"type", "params", "doc"}, [&](const std::string& rk, const YAML::Node&, const YAML::Node& rv) {
          if (rk == "type") {
            if (auto s = scalar(rv, file, "type")) { r.type = *s; r.type_where = at(file, rv); has_type = true; }
          } else if (rk == "params") {
            parse_params(rv, file, base, vars, "resource '" + r.name + "'", r.params, r.param_key_where);
          }
        });
        if (!has_type && v.IsMap()) diags_.error(r.where, "resource '" + key + "' has no type", "add `type: PLUGIN.TYPE` (see `dichflow plugins`)");
        g.resources.push_back(std::move(r));
      });
    }

    if (sections.count("stages")) {
      for_each_key(sections["stages"], file, "stages", {}, [&](const std::string& key, const YAML::Node& k, const YAML::Node& v) {
        StageDecl s;
        s.name = prefix + key;
        s.where = at(file, k);
        s.file = file;
        check_name(key, "stage", s.where, diags_);
        // Indexed, not searched: a generated graph may have 100 000s of stages.
        if (auto [it, fresh] = stage_index_.emplace(s.name, g.stages.size()); !fresh)
          diags_.error(s.where, "duplicate stage name '" + s.name + "'", "first declared at " + g.stages[it->second].where.str());
        bool has_type = false;
        for_each_key(v, file, "stage '" + key + "'", {"type", "params", "pace", "keep_alive", "control_path", "doc"}, [&](const std::string& sk, const YAML::Node&, const YAML::Node& sv) {
          if (sk == "type") {
            if (auto t = scalar(sv, file, "type")) { s.type = *t; s.type_where = at(file, sv); has_type = true; }
          } else if (sk == "params") {
            parse_params(sv, file, base, vars, "stage '" + s.name + "'", s.params, s.param_key_where);
          } else if (sk == "pace") {
            auto p = scalar_decl(sv, file, base, vars, "pace");
            s.pace_where = p.where;
            if (p.text != "recorded" && p.text != "max")
              diags_.error(p.where, "pace: '" + p.text + "' is not a pacing mode", "use `recorded` (replay at the recorded rate) or `max` (as fast as possible)");
            else s.pace = p.text;
          } else if (sk == "keep_alive") {
            auto p = scalar_decl(sv, file, base, vars, "keep_alive");
            s.keep_alive_where = p.where;
            if (p.text == "true") s.keep_alive = 1;
            else if (p.text == "false") s.keep_alive = 0;
            else diags_.error(p.where, "keep_alive: '" + p.text + "' is not true or false",
                              "`false` makes a source auxiliary: the graph ends when its other sources have ended");
          } else if (sk == "control_path") {
            auto p = scalar_decl(sv, file, base, vars, "control_path");
            s.control_path_where = p.where;
            if (p.text == "true") s.control_path = true;
            else if (p.text != "false")
              diags_.error(p.where, "control_path: '" + p.text + "' is not true or false",
                           "`true` runs this stage and every stage it waits for ahead of the rest (e.g. on a motor sink)");
          }
        });
        if (!has_type && v.IsMap()) diags_.error(s.where, "stage '" + key + "' has no type", "add `type: PLUGIN.TYPE` (list them with `dichflow plugins`)");
        g.stages.push_back(std::move(s));
      });
    }

    if (sections.count("include")) {
      const YAML::Node& inc = sections["include"];
      if (!inc.IsSequence()) {
        diags_.error(at(file, inc), "include: must be a list of {file:, as:, with:} entries", "e.g.\n      include:\n        - {file: perception.yaml, as: perception}");
      } else {
        for (auto entry : inc) parse_include(entry, file, base, prefix, vars, g);
      }
    }

    if (sections.count("connections")) {
      const YAML::Node& cs = sections["connections"];
      if (!cs.IsSequence()) {
        diags_.error(at(file, cs), "connections: must be a list", "e.g.\n      connections:\n        - camera.image -> diff.image");
      } else {
        for (auto c : cs) parse_connection(c, file, base, prefix, vars, g);
      }
    }

    if (iface) {
      if (sections.count("inputs"))
        for_each_key(sections["inputs"], file, "inputs (interface of this subgraph)", {}, [&](const std::string& key, const YAML::Node&, const YAML::Node& v) {
          std::vector<YAML::Node> items;
          if (v.IsSequence()) for (auto x : v) items.push_back(x);
          else items.push_back(v);
          for (auto& item : items) {
            auto s = scalar_decl(item, file, base, vars, "interface input '" + key + "'");
            for (auto& e : endpoint(s.text, s.where, prefix, /*as_input=*/true)) iface->inputs[key].push_back(e);
          }
        });
      if (sections.count("outputs"))
        for_each_key(sections["outputs"], file, "outputs (interface of this subgraph)", {}, [&](const std::string& key, const YAML::Node&, const YAML::Node& v) {
          auto s = scalar_decl(v, file, base, vars, "interface output '" + key + "'");
          auto eps = endpoint(s.text, s.where, prefix, /*as_input=*/false);
          if (!eps.empty()) iface->outputs[key] = eps.front();
        });
    }
  }

  void parse_include(const YAML::Node& entry, const std::string& file, const fs::path& base, const std::string& prefix,
                     const std::map<std::string, Variable>& vars, GraphDecl& g) {
    std::string inc_file, alias;
    SourceLocation file_where = at(file, entry), alias_where = at(file, entry);
    std::map<std::string, GivenValue> with;
    if (entry.IsScalar()) {
      inc_file = substitute(entry.Scalar(), vars, file_where);
    } else {
      for_each_key(entry, file, "include entry", {"file", "as", "with"}, [&](const std::string& k, const YAML::Node&, const YAML::Node& v) {
        if (k == "file") { auto s = scalar_decl(v, file, base, vars, "include file"); inc_file = s.text; file_where = s.where; }
        else if (k == "as") { auto s = scalar_decl(v, file, base, vars, "include alias"); alias = s.text; alias_where = s.where; }
        else if (k == "with")
          for_each_key(v, file, "with", {}, [&](const std::string& wk, const YAML::Node& wkey, const YAML::Node& wv) {
            auto sd = scalar_decl(wv, file, base, vars, "with." + wk);
            with[wk] = {sd.text, sd.base_dir, at(file, wkey)};
          });
      });
    }
    if (inc_file.empty()) {
      diags_.error(file_where, "include entry has no file", "write {file: sub.yaml, as: name}");
      return;
    }
    fs::path p(inc_file);
    if (p.is_relative()) p = base / p;
    p = p.lexically_normal();
    if (alias.empty()) alias = p.stem().string();
    check_name(alias, "include alias", alias_where, diags_);
    std::error_code ec;
    // Not beside the including file: one of the graphs shipped with dichflow (an out-of-tree graph including
    // dich/perception.yaml from an installed dichflow).
    const fs::path shipped = fs::path(inc_file).is_relative() ? shipped_graph_dir() : fs::path();
    if (!fs::exists(p, ec) && !shipped.empty() && fs::exists(shipped / inc_file, ec)) p = (shipped / inc_file).lexically_normal();
    if (!fs::exists(p, ec)) {
      diags_.error(file_where, "included file " + p.string() + " does not exist",
                   "paths in include: are relative to the including file (" + base.string() + ")" +
                       (shipped.empty() ? std::string() : ", or to the shipped graphs (" + shipped.string() + ")"));
      return;
    }
    const std::string canon = fs::weakly_canonical(p, ec).string();
    if (std::find(include_stack_.begin(), include_stack_.end(), canon) != include_stack_.end()) {
      std::string chain;
      for (auto& f : include_stack_) chain += f + " -> ";
      diags_.error(file_where, "include cycle: " + chain + canon, "a file may not include itself, directly or through others");
      return;
    }
    auto text = read_graph_text(p, file_where, "included file", diags_);
    if (!text) return;
    auto parsed = parse_yaml(*text, p.string(), diags_);
    if (!parsed) return;
    const YAML::Node root = *parsed;
    const std::string sub_prefix = prefix + alias + "/";
    Interface iface;
    include_stack_.push_back(canon);
    parse_document(root, p.string(), p.parent_path(), sub_prefix, with, g, /*top=*/false, &iface);
    include_stack_.pop_back();
    interfaces_[prefix + alias] = std::move(iface);
  }

  // "stage.port" relative to `prefix`; include aliases resolve through their interface. An input of a
  // subgraph may fan out to several inner inputs, hence a list.
  std::vector<Endpoint> endpoint(const std::string& text, const SourceLocation& where, const std::string& prefix, bool as_input) {
    std::string t = text;
    t.erase(std::remove_if(t.begin(), t.end(), ::isspace), t.end());
    const auto dot = t.rfind('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == t.size()) {
      diags_.error(where, "'" + text + "' is not a port reference", "write STAGE.PORT, e.g. camera.image");
      return {};
    }
    Endpoint e{prefix + t.substr(0, dot), t.substr(dot + 1), where};
    auto it = interfaces_.find(e.stage);
    if (it == interfaces_.end()) return {e};
    std::vector<std::string> names;
    if (as_input) {
      for (auto& [k, _] : it->second.inputs) names.push_back(k);
      if (it->second.inputs.count(e.port)) {
        std::vector<Endpoint> out = it->second.inputs.at(e.port);
        for (auto& x : out) x.where = where;
        return out;
      }
    } else {
      for (auto& [k, _] : it->second.outputs) names.push_back(k);
      if (it->second.outputs.count(e.port)) {
        Endpoint out = it->second.outputs.at(e.port);
        out.where = where;
        return {out};
      }
    }
    diags_.error(where, "subgraph '" + e.stage + "' has no " + (as_input ? "input" : "output") + " '" + e.port + "'",
                 names.empty() ? std::string("its file declares no `") + (as_input ? "inputs" : "outputs") + ":`" : did_you_mean(e.port, names));
    return {};
  }

  void parse_connection(const YAML::Node& c, const std::string& file, const fs::path& base, const std::string& prefix,
                        const std::map<std::string, Variable>& vars, GraphDecl& g) {
    ConnectionDecl conn;
    conn.where = at(file, c);
    std::string from_text, to_text;
    SourceLocation from_where = conn.where, to_where = conn.where;
    if (c.IsScalar()) {
      const std::string text = substitute(c.Scalar(), vars, conn.where);
      const auto arrow = text.find("->");
      if (arrow == std::string::npos) {
        diags_.error(conn.where, "connection '" + text + "' has no '->'", "write FROM_STAGE.PORT -> TO_STAGE.PORT");
        return;
      }
      from_text = text.substr(0, arrow);
      to_text = text.substr(arrow + 2);
      to_where.column += static_cast<int>(arrow) + 2 + static_cast<int>(to_text.find_first_not_of(' '));
      if (c.Tag() == "!") to_where.column += 1;  // quoted scalar: the text starts after the quote
    } else if (c.IsMap()) {
      for_each_key(c, file, "connection", {"from", "to", "queue", "capacity", "back_edge"}, [&](const std::string& k, const YAML::Node&, const YAML::Node& v) {
        auto s = scalar_decl(v, file, base, vars, "connection " + k);
        if (k == "from") { from_text = s.text; from_where = s.where; }
        else if (k == "to") { to_text = s.text; to_where = s.where; }
        else if (k == "queue") {
          if (s.text == "block") conn.policy = QueuePolicy::Block;
          else if (s.text == "latest") conn.policy = QueuePolicy::Latest;
          else diags_.error(s.where, "queue: '" + s.text + "' is not a queue policy",
                            "use `block` (lossless, the default: offline replays, recorders) or `latest` (keep the newest `capacity` frames, drop older ones: live cameras)");
        } else if (k == "capacity") {
          try {
            std::size_t used = 0;
            long n = std::stol(s.text, &used);
            if (used != s.text.size() || n < 1 || n > 1000000) throw std::invalid_argument("");
            conn.capacity = static_cast<std::size_t>(n);
          } catch (const std::exception&) {
            diags_.error(s.where, "capacity: '" + s.text + "' is not valid", "an integer from 1 to 1000000");
          }
        } else if (k == "back_edge") {
          if (s.text == "true") conn.back_edge = true;
          else if (s.text == "false") conn.back_edge = false;
          else diags_.error(s.where, "back_edge: '" + s.text + "' is not true or false");
        }
      });
      if (from_text.empty() || to_text.empty()) {
        diags_.error(conn.where, "connection needs both from: and to:", "e.g. {from: camera.image, to: diff.image, queue: latest}");
        return;
      }
    } else {
      diags_.error(conn.where, "a connection is a string 'a.out -> b.in' or a mapping {from:, to:, queue:, capacity:}");
      return;
    }
    auto from = endpoint(from_text, from_where, prefix, false);
    auto targets = endpoint(to_text, to_where, prefix, true);
    if (from.empty() || targets.empty()) return;
    for (auto& t : targets) {
      ConnectionDecl cc = conn;
      cc.from = from.front();
      cc.to = t;
      g.connections.push_back(cc);
    }
  }

  void apply_stage_overrides(GraphDecl& g) {
    for (auto& o : overrides_) {
      const auto dot = o.key.rfind('.');
      if (dot == std::string::npos) continue;
      const std::string stage = o.key.substr(0, dot), param = o.key.substr(dot + 1);
      auto si = stage_index_.find(stage);
      auto ri = resource_index_.find(stage);
      auto it = si == stage_index_.end() ? g.stages.end() : g.stages.begin() + static_cast<std::ptrdiff_t>(si->second);
      auto res = ri == resource_index_.end() ? g.resources.end() : g.resources.begin() + static_cast<std::ptrdiff_t>(ri->second);
      if (it == g.stages.end() && res == g.resources.end()) {
        std::vector<std::string> names;
        for (auto& s : g.stages) names.push_back(s.name);
        for (auto& r : g.resources) names.push_back(r.name);
        const bool cli = o.where.file.empty();
        diags_.error(cli ? command_line() : o.where, (cli ? "--set " + o.key + "=...: " : o.key + ": ") + "no stage or resource named '" + stage + "'",
                     did_you_mean(stage, names));
        continue;
      }
      auto& params = it != g.stages.end() ? it->params : res->params;
      auto& key_where = it != g.stages.end() ? it->param_key_where : res->param_key_where;
      ScalarDecl s;
      s.text = o.value;
      s.where = o.where.file.empty() ? command_line() : o.where;
      s.base_dir = fs::current_path();
      s.from_command_line = true;
      auto p = std::find_if(params.begin(), params.end(), [&](auto& kv) { return kv.first == param; });
      if (p != params.end()) p->second = s;
      else {
        params.emplace_back(param, s);
        key_where[param] = s.where;
      }
    }
  }
};

}  // namespace

GraphDecl parse_graph_string(const std::string& yaml, const std::string& name, const fs::path& base_dir,
                             const std::vector<Override>& overrides, Diagnostics& diags) {
  auto root = parse_yaml(yaml, name, diags);
  if (!root) {
    GraphDecl g;
    g.file = name;
    g.base_dir = base_dir;
    return g;
  }
  Parser p(diags, overrides, &yaml);
  return p.parse_top(*root, name, base_dir);
}

std::vector<Override> read_params_file(const std::string& file) {
  Diagnostics d;
  std::vector<Override> out;
  auto text = read_graph_text(file, {file, 0, 0}, "parameters file", d);
  std::optional<YAML::Node> root;
  if (text) root = parse_yaml(*text, file, d);
  if (root && !root->IsNull()) {
    auto at = [&](const YAML::Node& n) -> SourceLocation {
      const YAML::Mark m = n.Mark();
      return m.line < 0 ? SourceLocation{file, 0, 0} : SourceLocation{file, m.line + 1, m.column + 1};
    };
    if (!root->IsMap()) {
      d.error(at(*root), "a parameters file is a map of NAME: VALUE (variables) and STAGE.PARAM: VALUE (stage parameters)",
              "write one per line, e.g. `teach: records/a` or `dich/pairing.w_t: 80` (dichflow vars GRAPH prints one to start from)");
    } else {
      std::set<std::string> seen;
      for (auto it = root->begin(); it != root->end(); ++it) {
        const SourceLocation where = at(it->first);
        if (!it->first.IsScalar() || it->first.Scalar().empty()) {
          d.error(where, "a key must be a variable name or STAGE.PARAM");
          continue;
        }
        const std::string key = it->first.Scalar();
        if (!seen.insert(key).second) {
          d.error(where, "'" + key + "' is given twice", "keep one");
          continue;
        }
        if (it->second.IsNull()) {
          d.error(where, "'" + key + "' has no value", "write `" + key + ": VALUE`, or delete the line to keep the graph's default");
          continue;
        }
        if (!it->second.IsScalar()) {
          d.error(at(it->second), "the value of '" + key + "' is a " + (it->second.IsMap() ? "map" : "list") + ", not a single value",
                  "stage parameters are written flat: `STAGE.PARAM: VALUE`; quote a value that holds ', ' or ': '");
          continue;
        }
        out.push_back({key, it->second.Scalar(), where});
      }
    }
  }
  if (d.error_count() > 0) throw GraphError(d);
  return out;
}

std::vector<GraphVariable> read_graph_variables(const std::string& file) {
  Diagnostics d;
  std::vector<GraphVariable> out;
  auto text = read_graph_text(file, {file, 0, 0}, "graph file", d);
  std::optional<YAML::Node> root;
  if (text) root = parse_yaml(*text, file, d);
  if (d.error_count() > 0) throw GraphError(d);
  if (!root || !root->IsMap() || !(*root)["variables"] || !(*root)["variables"].IsMap()) return out;
  for (auto it = (*root)["variables"].begin(); it != (*root)["variables"].end(); ++it) {
    GraphVariable v;
    v.name = it->first.Scalar();
    const YAML::Mark m = it->first.Mark();
    v.where = m.line < 0 ? SourceLocation{file, 0, 0} : SourceLocation{file, m.line + 1, m.column + 1};
    v.doc = trailing_comment(*text, v.where.line);
    const YAML::Node& n = it->second;
    if (n.IsMap()) {
      if (n["default"] && n["default"].IsScalar()) {
        v.has_default = true;
        v.default_value = n["default"].Scalar();
      }
      if (n["doc"] && n["doc"].IsScalar()) v.doc = n["doc"].Scalar();
    } else if (n.IsScalar()) {
      v.has_default = true;
      v.default_value = n.Scalar();
    }
    out.push_back(std::move(v));
  }
  return out;
}

GraphDecl parse_graph_file(const fs::path& file, const std::vector<Override>& overrides, Diagnostics& diags) {
  auto text = read_graph_text(file, {file.string(), 0, 0}, "graph file", diags);
  if (!text) {
    GraphDecl g;
    g.file = file.string();
    return g;
  }
  fs::path base = file.parent_path();
  if (base.empty()) base = ".";
  return parse_graph_string(*text, file.string(), base, overrides, diags);
}

}  // namespace dichflow
