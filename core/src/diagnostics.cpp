#include <algorithm>
#include <sstream>
#include <tuple>

#include "dichflow/engine.hpp"

namespace dichflow {

std::string SourceLocation::str() const {
  std::string f = file.empty() ? "<graph>" : file;
  if (line <= 0) return f;
  return f + ":" + std::to_string(line) + ":" + std::to_string(column);
}

std::string Diagnostic::str() const {
  const char* sev = severity == Severity::Error ? "error" : severity == Severity::Warning ? "warning" : "note";
  std::string s = where.str() + ": " + sev + ": " + message;
  if (!hint.empty()) s += "\n    hint: " + hint;
  return s;
}

void Diagnostics::error(SourceLocation at, std::string message, std::string hint) {
  items_.push_back({Diagnostic::Severity::Error, std::move(at), std::move(message), std::move(hint)});
}
void Diagnostics::warning(SourceLocation at, std::string message, std::string hint) {
  items_.push_back({Diagnostic::Severity::Warning, std::move(at), std::move(message), std::move(hint)});
}
void Diagnostics::note(SourceLocation at, std::string message, std::string hint) {
  items_.push_back({Diagnostic::Severity::Note, std::move(at), std::move(message), std::move(hint)});
}
bool Diagnostics::has_errors() const { return error_count() > 0; }
std::size_t Diagnostics::error_count() const {
  return static_cast<std::size_t>(std::count_if(items_.begin(), items_.end(),
                                                [](auto& d) { return d.severity == Diagnostic::Severity::Error; }));
}
std::string Diagnostics::str() const {
  // In file order, so that a reader can walk down the file; problems found on the same line keep their order.
  std::vector<std::string> files;  // in order of first appearance
  for (auto& d : items_)
    if (std::find(files.begin(), files.end(), d.where.file) == files.end()) files.push_back(d.where.file);
  auto file_rank = [&](const std::string& f) { return std::find(files.begin(), files.end(), f) - files.begin(); };
  std::vector<const Diagnostic*> sorted;
  for (auto& d : items_) sorted.push_back(&d);
  std::stable_sort(sorted.begin(), sorted.end(), [&](const Diagnostic* a, const Diagnostic* b) {
    return std::make_tuple(file_rank(a->where.file), a->where.line, a->where.column) <
           std::make_tuple(file_rank(b->where.file), b->where.line, b->where.column);
  });
  std::ostringstream out;
  for (auto* d : sorted) out << d->str() << "\n";
  return out.str();
}
void Diagnostics::append(const Diagnostics& other) { items_.insert(items_.end(), other.items_.begin(), other.items_.end()); }

GraphError::GraphError(Diagnostics d)
    : std::runtime_error(d.str() + std::to_string(d.error_count()) + " error(s)"), diagnostics_(std::move(d)) {}

namespace {
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t sub = prev[j - 1] + (std::tolower(a[i - 1]) == std::tolower(b[j - 1]) ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}
}  // namespace

std::vector<std::string> nearest_names(const std::string& word, const std::vector<std::string>& candidates,
                                       std::size_t max_results) {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (auto& c : candidates) {
    std::size_t d = edit_distance(word, c);
    // Also match on the part after a namespace dot ("video_source" for "io.video_source").
    auto dot = c.rfind('.');
    if (dot != std::string::npos) d = std::min(d, edit_distance(word, c.substr(dot + 1)) + 1);
    const std::size_t limit = std::max<std::size_t>(2, word.size() / 2);
    if (d <= limit) scored.emplace_back(d, c);
  }
  std::stable_sort(scored.begin(), scored.end(), [](auto& a, auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (auto& [d, c] : scored) {
    if (out.size() >= max_results) break;
    out.push_back(c);
  }
  return out;
}

std::vector<Override> parse_overrides(const std::vector<std::string>& assignments) {
  std::vector<Override> out;
  for (auto& a : assignments) {
    auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("--set " + a + ": expected name=value or stage.param=value");
    out.push_back({a.substr(0, eq), a.substr(eq + 1)});
  }
  return out;
}

}  // namespace dichflow
