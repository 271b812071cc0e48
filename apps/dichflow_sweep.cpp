// dichflow-sweep — run one graph for each value of a variable or of a stage parameter and tabulate what its
// stages wrote to a summary file; plot chosen figures against the swept value. Used for the thesis' extremis
// experiments (pairing and shift error against contrast reduction c or occlusion width w, Figs 5.25 and 5.31),
// and for any other parameter study.
//
//   dichflow-sweep graphs/extremis/contrast.yaml --vary c=0,0.1,0.2,...,0.9 --summary '${output}/summary.yaml'
//       --plot pairing_mae --plot shift_mae --output out/extremis/contrast [--set teach=... --set repeat=...]
//   dichflow-sweep graphs/repeat_offline.yaml --vary dich/pairing.lambda=0.9,0.98 ...   (a stage parameter)
//   dichflow-sweep graphs/repeat_offline.yaml --vary initial=start_of_route,global_search ...   (a choice)
//
// For each value v the graph runs with --set KEY=v and --set output=OUTPUT/<KEY=v>, where <KEY=v> is a single
// folder name ('/' and other characters a file name cannot hold become '_'); then the summary file (a flat YAML
// map; its numbers are tabulated) is read. Writes OUTPUT/table.csv and OUTPUT/<figure>_vs_<KEY>.png (and .svg with --svg). When every
// value is a number the x axis is numeric; otherwise the values are categories, plotted in the order given.
#include <CLI/CLI.hpp>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "dichflow/csv.hpp"
#include "dichflow/engine.hpp"
#include "dichflow/log.hpp"
#include "dichflow/plot/plot.hpp"

namespace fs = std::filesystem;

namespace {

constexpr int kExitOk = 0, kExitRunFailed = 1, kExitInvalid = 2;

// One path component from a key or a value: `dich/pairing.lambda` would otherwise nest folders, and a value may
// hold anything a shell passes.
std::string file_name_part(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' ||
                      c == '_' || c == '+' || c == '=';
    out += keep ? c : '_';
  }
  if (out.empty() || out == "." || out == "..") out = "_" + out;
  return out;
}

// The whole text as a finite number, or nothing ("start_of_route", "1e", "nan" are not numbers here).
std::optional<double> as_number(const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dichflow-sweep: run a graph once per value of a variable or a stage parameter, tabulate and plot its summary figures.\n"
               "Exit codes: 0 ok; 1 a run failed (or its summary or the outputs could not be written); 2 usage or invalid graph."};
  std::string graph_file, vary, summary_pattern = "${output}/summary.yaml", output;
  std::vector<std::string> sets, plots, plugin_dirs;
  std::string title;
  app.add_option("graph", graph_file, "Graph file; it must declare an `output` variable (and the varied variable, unless a stage parameter is varied)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--vary", vary,
                 "KEY=v1,v2,... values to sweep; KEY is a variable (c) or a stage parameter (dich/pairing.lambda); "
                 "values that are not all numbers are plotted as categories")
      ->required();
  app.add_option("--summary", summary_pattern, "Summary file of a run; ${output} is that run's output directory")->capture_default_str();
  app.add_option("--plot", plots, "Summary key to plot against the swept value (repeatable)");
  app.add_option("--output,-o", output, "Output directory of the sweep")->required();
  app.add_option("--set", sets, "Fixed overrides for every run (KEY=VALUE)");
  app.add_option("--plugin-path", plugin_dirs, "Extra plugin directory (repeatable)");
  app.add_option("--title", title, "Figure title");
  bool svg = false;
  app.add_flag("--svg", svg, "Also write every plot as SVG beside its PNG (vector, for papers)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitInvalid;
  }
  const auto eq = vary.find('=');
  if (eq == std::string::npos || eq == 0) {
    std::cerr << "error: --vary " << vary << ": expected KEY=v1,v2,... (KEY a variable or stage.param)\n";
    return kExitInvalid;
  }
  const std::string key = vary.substr(0, eq);
  std::vector<std::string> values;
  {
    std::stringstream ss(vary.substr(eq + 1));
    std::string v;
    while (std::getline(ss, v, ',')) if (!v.empty()) values.push_back(v);
  }
  if (values.empty()) {
    std::cerr << "error: --vary " << vary << ": no values\n";
    return kExitInvalid;
  }
  bool numeric = true;
  for (auto& v : values) numeric = numeric && as_number(v).has_value();
  int rc = kExitOk;

  try {
    fs::create_directories(output);
    output = fs::absolute(output).lexically_normal().string();

    dichflow::Engine engine;
    for (auto& d : plugin_dirs) engine.add_plugin_dir(d, "--plugin-path");
    std::vector<dichflow::Override> fixed;
    try {
      fixed = dichflow::parse_overrides(sets);
    } catch (const std::invalid_argument& e) {
      std::cerr << "error: " << e.what() << "\n";
      return kExitInvalid;
    }

    std::vector<std::map<std::string, double>> rows;
    std::vector<std::string> keys;  // summary keys in first-seen order
    for (auto& v : values) {
      const std::string run_out = (fs::path(output) / file_name_part(key + "=" + v)).string();
      auto overrides = fixed;
      overrides.push_back({key, v});
      overrides.push_back({"output", run_out});
      std::cerr << "dichflow-sweep: " << key << " = " << v << "\n";
      dichflow::Graph g;
      try {
        g = engine.load_file(graph_file, overrides);
      } catch (const dichflow::GraphError& e) {
        std::cerr << e.diagnostics().str() << "error: " << key << "=" << v << ": the graph is invalid\n";
        return kExitInvalid;
      }
      auto r = g.run();
      if (!r.ok()) {
        std::cerr << "error: " << key << "=" << v << ": " << r.error << "\n";
        return kExitRunFailed;
      }
      std::string summary = summary_pattern;
      if (auto p = summary.find("${output}"); p != std::string::npos) summary.replace(p, 9, run_out);
      std::map<std::string, double> row;
      try {
        YAML::Node n = YAML::LoadFile(summary);
        for (auto it = n.begin(); it != n.end(); ++it) {
          try {
            const std::string k = it->first.as<std::string>();
            row[k] = it->second.as<double>();
            if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
          } catch (const YAML::Exception&) {
          }  // non-numeric entries are not tabulated
        }
      } catch (const YAML::Exception& e) {
        std::cerr << "error: " << key << "=" << v << ": cannot read summary " << summary << ": " << e.what() << "\n";
        return kExitRunFailed;
      }
      rows.push_back(row);
    }

    const fs::path table_path = fs::path(output) / "table.csv";
    {
      std::ofstream table(table_path);
      table << dichflow::csv::quote(key);
      for (auto& k : keys) table << ',' << dichflow::csv::quote(k);
      table << '\n';
      for (std::size_t i = 0; i < rows.size(); ++i) {
        table << dichflow::csv::quote(values[i]);
        for (auto& k : keys) table << ',' << (rows[i].count(k) ? number_text(rows[i].at(k)) : "");
        table << '\n';
      }
      if (!table.flush()) throw std::runtime_error("cannot write " + table_path.string());
    }
    std::cout << "table: " << table_path.string() << "\n";
    for (auto& figure : plots) {
      dichflow::plot::LinePlot lp;
      lp.title = (title.empty() ? fs::path(graph_file).stem().string() : title) + ": " + figure + " vs " + key;
      lp.x_label = key;
      lp.y_label = figure;
      if (!numeric) lp.x_categories = values;
      dichflow::plot::Series s;
      s.name = figure;
      bool any = false;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const double x = numeric ? *as_number(values[i]) : static_cast<double>(i);
        const auto it = rows[i].find(figure);
        // Choices have no order between them: markers only (a NaN point breaks the line).
        if (!numeric && i > 0) s.points.push_back({std::nan(""), std::nan("")});
        s.points.push_back({x, it != rows[i].end() ? it->second : std::nan("")});
        any = any || it != rows[i].end();
      }
      if (!any) {  // a misspelt key: the table is written, the other figures are drawn, the exit code says it
        std::cerr << "error: --plot " << figure << ": no run's summary has it (summary keys: ";
        for (std::size_t i = 0; i < keys.size(); ++i) std::cerr << (i ? ", " : "") << keys[i];
        std::cerr << ")\n";
        rc = kExitRunFailed;
        continue;
      }
      lp.series.push_back(s);
      const auto png = (fs::path(output) / (file_name_part(figure) + "_vs_" + file_name_part(key) + ".png")).string();
      dichflow::plot::save(png, lp, svg);
      std::cout << "plot:  " << png << "\n";
    }
  } catch (const std::exception& e) {
    // A folder or a figure that cannot be written, or a plugin that throws while loading: say so, never abort.
    std::cerr << "error: " << e.what() << "\n";
    return kExitRunFailed;
  }
  return rc;
}
