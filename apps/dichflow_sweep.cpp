// dichflow-sweep — run one graph for each value of a variable and tabulate what its stages wrote to a
// summary file; plot chosen figures against the variable. Used for the thesis' extremis experiments
// (pairing and shift error against contrast reduction c or occlusion width w, Figs 5.25 and 5.31), and for any
// other parameter study.
//
//   dichflow-sweep graphs/extremis/contrast.yaml --vary c=0,0.1,0.2,...,0.9 --summary '${output}/summary.yaml'
//       --plot pairing_mae --plot shift_mae --output out/extremis/contrast [--set teach=... --set repeat=...]
//
// For each value v the graph runs with --set VAR=v and --set output=OUTPUT/VAR=v; then the summary file (a flat
// YAML map of numbers) is read. Writes OUTPUT/table.csv and OUTPUT/<figure>_vs_<VAR>.png.
#include <CLI/CLI.hpp>

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "dichflow/engine.hpp"
#include "dichflow/log.hpp"
#include "dichflow/plot/plot.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"dichflow-sweep: run a graph once per value of a variable, tabulate and plot its summary figures.\n"
               "Exit codes: 0 ok; 1 a run failed; 2 usage or invalid graph."};
  std::string graph_file, vary, summary_pattern = "${output}/summary.yaml", output;
  std::vector<std::string> sets, plots, plugin_dirs;
  std::string title;
  app.add_option("graph", graph_file, "Graph file; it must declare the varied variable and an `output` variable")->required()->check(CLI::ExistingFile);
  app.add_option("--vary", vary, "VAR=v1,v2,... values of the variable to sweep")->required();
  app.add_option("--summary", summary_pattern, "Summary file of a run; ${output} is that run's output directory")->capture_default_str();
  app.add_option("--plot", plots, "Summary key to plot against the variable (repeatable)");
  app.add_option("--output,-o", output, "Output directory of the sweep")->required();
  app.add_option("--set", sets, "Fixed overrides for every run (KEY=VALUE)");
  app.add_option("--plugin-path", plugin_dirs, "Extra plugin directory (repeatable)");
  app.add_option("--title", title, "Figure title");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto eq = vary.find('=');
  if (eq == std::string::npos) {
    std::cerr << "error: --vary " << vary << ": expected VAR=v1,v2,...\n";
    return 2;
  }
  const std::string var = vary.substr(0, eq);
  std::vector<std::string> values;
  {
    std::stringstream ss(vary.substr(eq + 1));
    std::string v;
    while (std::getline(ss, v, ',')) if (!v.empty()) values.push_back(v);
  }
  if (values.empty()) {
    std::cerr << "error: --vary " << vary << ": no values\n";
    return 2;
  }
  fs::create_directories(output);
  output = fs::absolute(output).lexically_normal().string();

  dichflow::Engine engine;
  for (auto& d : plugin_dirs) engine.add_plugin_dir(d, "--plugin-path");
  std::vector<dichflow::Override> fixed;
  try {
    fixed = dichflow::parse_overrides(sets);
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }

  std::vector<std::map<std::string, double>> rows;
  std::vector<std::string> keys;  // in first-seen order
  for (auto& v : values) {
    const std::string run_out = (fs::path(output) / (var + "=" + v)).string();
    auto overrides = fixed;
    overrides.push_back({var, v});
    overrides.push_back({"output", run_out});
    std::cerr << "dichflow-sweep: " << var << " = " << v << "\n";
    dichflow::Graph g;
    try {
      g = engine.load_file(graph_file, overrides);
    } catch (const dichflow::GraphError& e) {
      std::cerr << e.diagnostics().str();
      return 2;
    }
    auto r = g.run();
    if (!r.ok()) {
      std::cerr << "error: " << var << "=" << v << ": " << r.error << "\n";
      return 1;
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
      std::cerr << "error: cannot read summary " << summary << ": " << e.what() << "\n";
      return 1;
    }
    row[var] = std::stod(v);
    rows.push_back(row);
  }

  std::ofstream table(fs::path(output) / "table.csv");
  table << var;
  for (auto& k : keys) table << ',' << k;
  table << '\n';
  for (auto& row : rows) {
    table << row[var];
    for (auto& k : keys) table << ',' << (row.count(k) ? std::to_string(row[k]) : "");
    table << '\n';
  }
  std::cout << "table: " << (fs::path(output) / "table.csv").string() << "\n";
  for (auto& key : plots) {
    dichflow::plot::LinePlot lp;
    lp.title = (title.empty() ? fs::path(graph_file).stem().string() : title) + ": " + key + " vs " + var;
    lp.x_label = var;
    lp.y_label = key;
    dichflow::plot::Series s;
    s.name = key;
    for (auto& row : rows)
      if (row.count(key)) s.points.push_back({row[var], row[key]});
    lp.series.push_back(s);
    const auto png = (fs::path(output) / (key + "_vs_" + var + ".png")).string();
    dichflow::plot::save_png(png, dichflow::plot::render_lines(lp).image);
    std::cout << "plot:  " << png << "\n";
  }
  return 0;
}
