// dichflow-accuracy-report — the tables and plots of docs/accuracy.md from scripts/accuracy.sh results files.
//
//   dichflow-accuracy-report --column "today (7f7cdd6)=docs/accuracy-baseline.csv" --column "current=out/accuracy/results.csv"
//       --markdown docs/accuracy.md --images docs/images [--image-link images]
//
// Each results file has one row per case (dataset, variant, mode) with the dich.report summary figures
// (scripts/accuracy.sh writes them; lines starting with # are comments). Columns are shown in the order given,
// as "a / b / c" in every cell. The markdown file keeps everything outside the markers
// <!-- accuracy:begin --> ... <!-- accuracy:end -->; the part between them is replaced (appended when absent).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "dichflow/csv.hpp"
#include "dichflow/plot/plot.hpp"

namespace fs = std::filesystem;

namespace {

struct Column {
  std::string name, file;
  std::map<std::string, std::map<std::string, std::string>> cases;  // "dataset/variant/mode" -> key -> value
};

struct CaseId {
  std::string dataset, variant, mode;
  std::string key() const { return dataset + "/" + variant + "/" + mode; }
};

std::vector<CaseId> read_column(Column& c) {
  std::ifstream in(c.file);
  if (!in) throw std::runtime_error("cannot read " + c.file);
  dichflow::csv::Reader csv(in, c.file, {.comments = true});
  std::vector<std::string> header, f;
  std::vector<CaseId> order;
  if (!csv.next(header) || header.size() < 3 || header[0] != "dataset" || header[1] != "variant" || header[2] != "mode")
    throw std::runtime_error(csv.where() + ": expected a header dataset,variant,mode,...");
  while (csv.next(f)) {
    if (f.size() < 3) throw std::runtime_error(csv.where() + ": expected at least the columns dataset,variant,mode");
    CaseId id{f[0], f[1], f[2]};
    auto& m = c.cases[id.key()];
    for (std::size_t i = 3; i < header.size() && i < f.size(); ++i) m[header[i]] = f[i];
    order.push_back(id);
  }
  return order;
}

double number(const Column& c, const std::string& id, const std::string& key) {
  auto it = c.cases.find(id);
  if (it == c.cases.end()) return NAN;
  auto k = it->second.find(key);
  if (k == it->second.end() || k->second.empty()) return NAN;
  try {
    return std::stod(k->second);
  } catch (const std::exception&) {
    return NAN;
  }
}

bool has_case(const Column& c, const std::string& id) { return c.cases.count(id) > 0; }

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

// One cell: the columns' values joined by " / "; "–" where a column lacks the case, "·" where the figure is
// absent (e.g. never localized), so the reader can tell them apart.
template <class F>
std::string cell(const std::vector<Column>& cols, const std::string& id, F format) {
  std::string out;
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i) out += " / ";
    out += has_case(cols[i], id) ? format(cols[i]) : "–";
  }
  return out;
}

// Cases at the teach's speed throughout (issue 11: none of their figures may get worse than today's).
bool constant_speed(const CaseId& c) {
  static const std::set<std::string> variants = {"constant", "weaving", "shift", "occlusion-0.6", "contrast-0.8", "brightness-0.7",
                                                 "part-way", "driven-0.3mps", "real-pair"};
  return variants.count(c.variant) > 0;
}

// Issue 11's "done when" figures per column, and the constant-speed figures that got worse than the first
// column's. "Worse" compares the figures as printed in the tables (3 decimals for fractions, 1 for errors), so a
// difference nobody can see in the table does not count and one anybody can see does.
std::string targets(const std::vector<Column>& cols, const std::vector<CaseId>& cases) {
  std::ostringstream md;
  md << "### Issue 11 targets\n\n| target | " ;
  for (std::size_t i = 0; i < cols.size(); ++i) md << cols[i].name << " | ";
  md << "\n|---|";
  for (std::size_t i = 0; i < cols.size(); ++i) md << "---|";
  md << "\n";
  struct Target {
    std::string text;
    std::function<bool(const CaseId&)> applies;
    std::string key;
    double threshold;
    bool of_amplitude;  // the figure is divided by the case's shift amplitude (weaving)
    bool at_most;       // figure <= threshold (errors) instead of >= (fractions)
  };
  auto not_corridor = [](const CaseId& c) { return c.dataset != "corridor"; };
  const std::vector<Target> ts = {
      {"within ±5 frames ≥ 0.95, `start_of_route` (dashcam, sim)", [&](const CaseId& c) { return not_corridor(c) && c.mode == "start_of_route"; },
       "within_frames_fraction", 0.95, false, false},
      {"within ±5 frames ≥ 0.90, `global_search` (dashcam, sim)", [&](const CaseId& c) { return not_corridor(c) && c.mode == "global_search"; },
       "within_frames_fraction", 0.90, false, false},
      {"weaving: shift error ≤ 15 % of the amplitude", [](const CaseId& c) { return c.variant == "weaving"; }, "shift_error_px_mae", 0.15, true, true},
      {"corridor, start of route ≥ 0.99 (per query, of 111)", [](const CaseId& c) { return c.dataset == "corridor" && c.mode == "start_of_route"; },
       "query_fraction", 0.99, false, false},
      {"corridor, global search ≥ 0.95 (per query, of 111)", [](const CaseId& c) { return c.dataset == "corridor" && c.mode == "global_search"; },
       "query_fraction", 0.95, false, false},
      {"first localized by the 3rd image, `global_search` (dashcam, sim)",
       [&](const CaseId& c) { return not_corridor(c) && c.mode == "global_search"; }, "first_localized", 3, false, true},
  };
  for (const auto& t : ts) {
    md << "| " << t.text << " | ";
    for (const auto& col : cols) {
      int met = 0, n = 0;
      for (const auto& c : cases) {
        if (!t.applies(c) || !has_case(col, c.key())) continue;
        ++n;
        double v = number(col, c.key(), t.key);
        if (t.of_amplitude) v /= number(col, c.key(), "shift_amplitude_px");
        if (!std::isnan(v) && (t.at_most ? v <= t.threshold : v >= t.threshold)) ++met;
      }
      md << (n ? std::to_string(met) + " of " + std::to_string(n) : std::string("–")) << " | ";
    }
    md << "\n";
  }
  md << "\n";
  if (cols.size() < 2) return md.str();
  // Constant-speed figures worse than the first column, as printed.
  struct Figure {
    std::string key, name;
    int digits;
    bool higher_is_better;
  };
  const std::vector<Figure> figs = {{"within_frames_fraction", "within ±5 frames", 3, true},
                                    {"pairing_error_frames_mae", "pairing error", 1, false},
                                    {"shift_error_px_mae", "shift error", 1, false},
                                    {"query_fraction", "per query", 3, true}};
  for (std::size_t i = 1; i < cols.size(); ++i) {
    std::vector<std::string> worse;
    int compared = 0;
    for (const auto& c : cases) {
      if (!constant_speed(c) || !has_case(cols[0], c.key()) || !has_case(cols[i], c.key())) continue;
      for (const auto& f : figs) {
        if (f.key == "query_fraction" && c.dataset != "corridor") continue;
        const double a = number(cols[0], c.key(), f.key), b = number(cols[i], c.key(), f.key);
        if (std::isnan(a)) continue;
        ++compared;
        const double pa = std::stod(fixed(a, f.digits)), pb = std::isnan(b) ? NAN : std::stod(fixed(b, f.digits));
        const bool is_worse = std::isnan(pb) || (f.higher_is_better ? pb < pa : pb > pa);
        if (is_worse)
          worse.push_back(c.key() + " " + f.name + " " + fixed(a, f.digits) + " → " + (std::isnan(b) ? std::string("none") : fixed(b, f.digits)));
      }
    }
    md << "Constant-speed figures of **" << cols[i].name << "** worse than **" << cols[0].name << "** (as printed; " << compared
       << " compared): ";
    if (worse.empty()) {
      md << "none.\n\n";
    } else {
      md << worse.size() << "\n\n";
      for (const auto& w : worse) md << "- " << w << "\n";
      md << "\n";
    }
  }
  return md.str();
}

std::string markdown_tables(const std::vector<Column>& cols, const std::vector<CaseId>& cases, const std::vector<std::string>& modes,
                            const std::string& image_link) {
  std::ostringstream md;
  md << "Columns, in every cell: ";
  for (std::size_t i = 0; i < cols.size(); ++i) md << (i ? " / " : "") << "**" << cols[i].name << "**";
  md << ". `–` = case not run in that column; `·` = nothing to measure (never localized, no episode); "
        "**failed** = the run stopped with an error (its log is in the work directory).\n\n";
  int number_in_mode = 0;
  for (const auto& mode : modes) {
    md << "### `initial: " << mode << "`\n\n";
    md << "| # | data set | variant | within ±5 frames | pairing error, frames (MAE) | shift error, camera px (MAE) | first localized (image) | "
          "recovery, images (max) |\n|---|---|---|---|---|---|---|---|\n";
    number_in_mode = 0;
    for (const auto& c : cases) {
      if (c.mode != mode) continue;
      const std::string id = c.key();
      ++number_in_mode;
      auto within = [&](const Column& col) {
        const double v = number(col, id, "within_frames_fraction");
        if (std::isnan(number(col, id, "repeat_images"))) return std::string("**failed**");  // the run wrote no summary
        return std::isnan(v) ? std::string("·") : fixed(v, 3);
      };
      auto pairing = [&](const Column& col) {
        const double v = number(col, id, "pairing_error_frames_mae");
        return std::isnan(v) ? std::string("·") : fixed(v, 1);
      };
      auto shift = [&](const Column& col) {
        const double v = number(col, id, "shift_error_px_mae"), amp = number(col, id, "shift_amplitude_px");
        if (std::isnan(v)) return std::string("·");
        std::string s = fixed(v, 1);
        if (amp > 0) s += " (" + fixed(100 * v / amp, 0) + " %)";  // weaving: the target is a fraction of the amplitude
        return s;
      };
      auto first = [&](const Column& col) {
        const double v = number(col, id, "first_localized");
        return std::isnan(v) ? std::string("never") : fixed(v, 0);
      };
      auto recover = [&](const Column& col) {
        const double n = number(col, id, "recover_episodes"), mx = number(col, id, "recover_max"), open = number(col, id, "unrecovered");
        if (std::isnan(n) || n == 0) return std::string("·");
        // "12+": the last episode was still open at the end of the repeat.
        return fixed(mx, 0) + (open > 0 ? "+" : "") + " (" + fixed(n, 0) + "×)";
      };
      md << "| " << number_in_mode << " | " << c.dataset << " | " << c.variant << " | " << cell(cols, id, within) << " | "
         << cell(cols, id, pairing) << " | " << cell(cols, id, shift) << " | " << cell(cols, id, first) << " | " << cell(cols, id, recover)
         << " |\n";
    }
    md << "\n![within ±5 frames, " << mode << "](" << image_link << "/accuracy-" << mode << ".png)\n\n";
  }
  // The corridor's other way of counting: every ground-truth row (query frame), the first one unpaired.
  bool any_query = false;
  std::ostringstream q;
  q << "Per query frame (every row of the ground truth; the first repeat frame starts no difference image and "
       "counts as wrong):\n\n| data set | variant | mode | right / rows |\n|---|---|---|---|\n";
  for (const auto& c : cases) {
    if (c.dataset != "corridor") continue;
    any_query = true;
    const std::string id = c.key();
    q << "| " << c.dataset << " | " << c.variant << " | " << c.mode << " | " << cell(cols, id, [&](const Column& col) {
      const double f = number(col, id, "query_fraction"), n = number(col, id, "query_rows");
      return std::isnan(f) ? std::string("·") : fixed(f, 3) + " of " + fixed(n, 0);
    }) << " |\n";
  }
  if (any_query) md << q.str() << "\n";
  md << targets(cols, cases);
  return md.str();
}

void plot_mode(const std::vector<Column>& cols, const std::vector<CaseId>& cases, const std::string& mode, const std::string& file,
               bool svg) {
  namespace plot = dichflow::plot;
  plot::LinePlot lp;
  lp.title = "fraction of difference images within +-5 camera frames, initial: " + mode;
  lp.x_label = "case # (table in docs/accuracy.md)";
  lp.y_label = "fraction within +-5 teach camera frames";
  lp.y_min = 0;
  lp.y_max = 1.05;
  lp.width = 1000;
  lp.height = 420;
  lp.legend = plot::Corner::BottomLeft;
  // The reference (first column, dashed) is drawn last, on top: a column equal to it stays visible under the dashes.
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const std::size_t i = (k + 1) % cols.size();
    plot::Series s;
    s.name = cols[i].name;
    s.dashed = i == 0 && cols.size() > 1;  // the first column (today, the reference) dashed
    int n = 0;
    for (const auto& c : cases) {
      if (c.mode != mode) continue;
      ++n;
      const double v = number(cols[i], c.key(), "within_frames_fraction");
      s.points.push_back({static_cast<double>(n), has_case(cols[i], c.key()) ? v : NAN});
    }
    lp.x_min = 0.5;
    lp.x_max = n + 0.5;
    lp.series.push_back(std::move(s));
  }
  plot::save(file, lp, svg);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dichflow-accuracy-report: docs/accuracy.md tables and plots from scripts/accuracy.sh results"};
  std::vector<std::string> column_args;
  std::string markdown, images, image_link;
  app.add_option("--column", column_args, "NAME=RESULTS.csv, shown in the order given (repeatable)")->required();
  app.add_option("--markdown", markdown, "markdown file whose generated part (between the accuracy markers) is replaced")->required();
  app.add_option("--images", images, "directory for accuracy-<mode>.png")->required();
  app.add_option("--image-link", image_link, "path to the images as written in the markdown (default: relative to the markdown file)");
  bool svg = false;
  app.add_flag("--svg", svg, "also write each plot as SVG beside its PNG (accuracy-<mode>.svg, for papers)");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<Column> cols;
    std::vector<CaseId> cases;
    std::vector<std::string> modes;
    for (const auto& a : column_args) {
      const auto eq = a.rfind('=');
      if (eq == std::string::npos) throw std::runtime_error("--column " + a + ": expected NAME=FILE");
      Column c{a.substr(0, eq), a.substr(eq + 1), {}};
      for (const auto& id : read_column(c)) {
        if (std::none_of(cases.begin(), cases.end(), [&](const CaseId& x) { return x.key() == id.key(); })) cases.push_back(id);
        if (std::find(modes.begin(), modes.end(), id.mode) == modes.end()) modes.push_back(id.mode);
      }
      cols.push_back(std::move(c));
    }
    fs::create_directories(images);
    if (image_link.empty()) image_link = fs::relative(fs::absolute(images), fs::absolute(markdown).parent_path()).string();
    for (const auto& mode : modes) plot_mode(cols, cases, mode, (fs::path(images) / ("accuracy-" + mode + ".png")).string(), svg);

    const std::string begin = "<!-- accuracy:begin -->", end = "<!-- accuracy:end -->";
    std::string text;
    if (std::ifstream in(markdown); in) {
      std::ostringstream all;
      all << in.rdbuf();
      text = all.str();
    } else {
      text = "# Localization accuracy\n\nGenerated by scripts/accuracy.sh (see docs/accuracy.md in the repository for the definitions).\n\n";
    }
    const std::string block = begin + "\n<!-- generated by scripts/accuracy.sh (dichflow-accuracy-report): edit outside the markers -->\n\n" +
                              markdown_tables(cols, cases, modes, image_link) + end;
    const auto b = text.find(begin), e = text.find(end);
    if (b != std::string::npos && e != std::string::npos && e > b)
      text = text.substr(0, b) + block + text.substr(e + end.size());
    else
      text += (text.empty() || text.back() == '\n' ? "" : "\n") + block + "\n";
    if (auto dir = fs::path(markdown).parent_path(); !dir.empty()) fs::create_directories(dir);
    std::ofstream(markdown) << text;
  } catch (const std::exception& e) {
    std::cerr << "dichflow-accuracy-report: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
