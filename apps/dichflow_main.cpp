// dichflow — run, check and inspect dataflow graphs.
//
// Exit codes (also in `dichflow --help` and docs/cli.md):
//   0   success (the graph ran to the end of its streams, or was stopped by one of its stages)
//   1   the graph failed while running (a stage threw; the first root cause is printed)
//   2   usage error, or the graph file is invalid (every problem printed as file:line:column)
//   3   plugin problem (a plugin failed to load; an unknown stage type for `inspect`)
//   130 stopped by SIGINT/SIGTERM (also when a stage stuck in process() kept the drain from finishing: the
//       stages were halted at the signal, the stuck one is named in a warning)
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <new>
#include <pthread.h>
#include <thread>
#include <unistd.h>

#include "dichflow/engine.hpp"
#include "dichflow/log.hpp"
#include "dichflow/log_output.hpp"
#include "dichflow/version.hpp"

namespace {

constexpr int kExitOk = 0, kExitRunFailed = 1, kExitInvalid = 2, kExitPlugin = 3, kExitSignal = 130;

struct Common {
  std::vector<std::string> plugin_dirs;
  std::string log_level = "info";
};

void setup_engine(dichflow::Engine& engine, const Common& c) {
  for (auto& d : c.plugin_dirs) engine.add_plugin_dir(d, "--plugin-path");
}

void print_plugin_warnings(const dichflow::Engine& engine) {
  for (auto& f : engine.plugin_failures()) std::cerr << "warning: plugin " << f.file << ": " << f.message << "\n";
}

int load(dichflow::Engine& engine, const std::string& file, const std::vector<std::string>& params_files, const std::vector<std::string>& sets,
         dichflow::Graph& out) {
  std::vector<dichflow::Override> overrides;
  // Parameters files first, in the order given, then --set: a later value of the same key wins.
  for (auto& p : params_files) {
    try {
      for (auto& o : dichflow::read_params_file(p)) overrides.push_back(o);
    } catch (const dichflow::GraphError& e) {
      std::cerr << e.diagnostics().str();
      std::cerr << e.diagnostics().error_count() << " error(s) in " << p << "\n";
      return kExitInvalid;
    }
  }
  try {
    for (auto& o : dichflow::parse_overrides(sets)) overrides.push_back(o);
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitInvalid;
  }
  // The same key twice (a params file and --set): the last one counts.
  for (std::size_t i = overrides.size(); i-- > 0;)
    for (std::size_t j = 0; j < i; ++j)
      if (overrides[j].key == overrides[i].key) overrides[j].key.clear();
  overrides.erase(std::remove_if(overrides.begin(), overrides.end(), [](auto& o) { return o.key.empty(); }), overrides.end());
  try {
    if (file == "-") {
      // `dichflow run -`: the graph from standard input (generated graphs, heredocs); paths relative to here.
      std::string text;
      char buf[65536];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, stdin)) > 0) {
        text.append(buf, n);
        if (text.size() > (16u << 20)) {
          std::cerr << "error: the graph on standard input is larger than 16 MB (a graph of a thousand stages is about 100 kB)\n";
          return kExitInvalid;
        }
      }
      out = engine.load_string(text, overrides, "<stdin>", std::filesystem::current_path());
    } else {
      out = engine.load_file(file, overrides);
    }
  } catch (const dichflow::GraphError& e) {
    std::cerr << e.diagnostics().str();
    std::cerr << e.diagnostics().error_count() << " error(s) in " << file << "\n";
    // A type the graph needs that is unknown because its plugin failed to load is a plugin problem (exit 3).
    bool unknown_type = false;
    for (auto& d : e.diagnostics().all())
      unknown_type = unknown_type || d.message.rfind("unknown stage type", 0) == 0 || d.message.rfind("unknown resource type", 0) == 0;
    if (unknown_type && !engine.plugin_failures().empty()) {
      print_plugin_warnings(engine);
      return kExitPlugin;
    }
    return kExitInvalid;
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory while loading " << file << " (check ulimit -v; graph files are limited to 16 MB)\n";
    return kExitRunFailed;
  }
  print_plugin_warnings(engine);
  std::cerr << out.warnings().str();
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  // Signals are taken by a dedicated thread (sigwait), so that Ctrl-C handling may lock, log and call
  // into the graph. Block them before any other thread (TBB, sources) exists; all threads inherit the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);  // used internally to wake the signal thread when the run ends
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  CLI::App app{"dichflow " DICHFLOW_VERSION_STRING " — dataflow graphs for robot vision.\n\n"
               "Exit codes: 0 ok; 1 the graph failed while running; 2 usage error or invalid graph;\n"
               "3 plugin problem; 130 stopped by SIGINT/SIGTERM (after a clean shutdown).\n"
               "Plugins are searched in: --plugin-path, DICHFLOW_PLUGIN_PATH, the graph's plugin_path:, the install directory."};
  app.set_version_flag("--version", DICHFLOW_VERSION_STRING);
  app.require_subcommand(1);
  Common common;
  app.add_option("--plugin-path", common.plugin_dirs, "Extra plugin directory, searched first (repeatable)")->type_name("DIR");
  app.add_option("--log-level", common.log_level,
                 "trace, debug, info, warn, error or off, for all; and per plugin, stage type or stage name: "
                 "warn,dich=debug,tfrog=trace (later entries win; default: DICHFLOW_LOG, else info)")
      ->type_name("LEVEL[,PATTERN=LEVEL]...")
      ->capture_default_str();
  std::string log_file, log_format = "text";
  app.add_option("--log-file", log_file, "Also write the log to this file (appended)")->type_name("FILE");
  app.add_option("--log-format", log_format, "text, or json: one JSON object per line (time, level, message)")->check(CLI::IsMember({"text", "json"}))->type_name("text|json")->capture_default_str();
  app.fallthrough();

  std::string graph_file, stage_type;
  std::vector<std::string> sets, params_files;
  bool stats = false, json = false;
  double drain_timeout = 5.0;

  auto* run = app.add_subcommand("run", "Run a graph until its sources end, a stage stops it, or Ctrl-C");
  run->add_option("graph", graph_file, "Graph file (YAML); - reads it from standard input")->required()->check(CLI::ExistingFile | CLI::IsMember({"-"}));
  run->add_option("--set", sets, "Override a variable (name=value) or a stage parameter (stage.param=value)")->type_name("KEY=VALUE");
  run->add_option("--params", params_files, "YAML file of NAME: VALUE / STAGE.PARAM: VALUE lines (repeatable; --set wins)")->type_name("FILE");
  run->add_flag("--stats", stats, "Print per-stage calls and times, queue drops and end-to-end latency at the end");
  double stats_every = 0;
  std::string stats_file;
  run->add_option("--stats-every", stats_every, "Also print the statistics every SECONDS while the graph runs (a live robot's stage times and drops)")
      ->type_name("SECONDS")
      ->check(CLI::Range(0.1, 86400.0));
  run->add_option("--stats-file", stats_file, "Append the statistics (--stats, --stats-every) to FILE instead of printing them on stderr")
      ->type_name("FILE");
  bool update_goldens = false;
  run->add_flag("--update-goldens", update_goldens,
                "Write the golden files of test.golden stages from this run instead of comparing (same as DICHFLOW_UPDATE_GOLDENS=1)");
  run->add_option("--drain-timeout", drain_timeout,
                  "Seconds allowed for in-flight frames to finish after a stop is asked (Ctrl-C, a stage, an error); "
                  "a graph whose sources ended by themselves drains every frame")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            // CLI11's Range lets nan through, and below 1 ms the value would round to "no time at all".
            double v = 0;
            try {
              std::size_t used = 0;
              v = std::stod(text, &used);
              if (used != text.size()) return "expected a number of seconds, got '" + text + "'";
            } catch (const std::exception&) {
              return "expected a number of seconds, got '" + text + "'";
            }
            if (!std::isfinite(v) || v < 0.001 || v > 3600)
              return "must be from 0.001 to 3600 seconds, got '" + text + "'";
            return {};
          },
          "SECONDS in [0.001, 3600]"));

  auto* check = app.add_subcommand("check", "Validate a graph (plugins, types, parameters, connections) without running it");
  check->add_option("graph", graph_file, "Graph file (YAML); - reads it from standard input")->required()->check(CLI::ExistingFile | CLI::IsMember({"-"}));
  check->add_option("--set", sets, "Override a variable or a stage parameter")->type_name("KEY=VALUE");
  check->add_option("--params", params_files, "YAML file of NAME: VALUE / STAGE.PARAM: VALUE lines (repeatable; --set wins)")->type_name("FILE");

  auto* expand = app.add_subcommand("expand", "Print the resolved graph (includes, variables, --set and defaults applied)");
  expand->add_option("graph", graph_file, "Graph file (YAML); - reads it from standard input")->required()->check(CLI::ExistingFile | CLI::IsMember({"-"}));
  expand->add_option("--set", sets, "Override a variable or a stage parameter")->type_name("KEY=VALUE");
  expand->add_option("--params", params_files, "YAML file of NAME: VALUE / STAGE.PARAM: VALUE lines (repeatable; --set wins)")->type_name("FILE");

  auto* dot = app.add_subcommand("dot", "Print the graph in Graphviz format (dichflow dot g.yaml | dot -Tpng -o g.png)");
  dot->add_option("graph", graph_file, "Graph file (YAML); - reads it from standard input")->required()->check(CLI::ExistingFile | CLI::IsMember({"-"}));
  dot->add_option("--set", sets, "Override a variable or a stage parameter")->type_name("KEY=VALUE");
  dot->add_option("--params", params_files, "YAML file of NAME: VALUE / STAGE.PARAM: VALUE lines (repeatable; --set wins)")->type_name("FILE");

  auto* vars = app.add_subcommand("vars", "List a graph's variables with their defaults and docs, as a file --params reads");
  vars->add_option("graph", graph_file, "Graph file (YAML)")->required()->check(CLI::ExistingFile);

  auto* plugins = app.add_subcommand("plugins", "List the plugins found, their stages and resources, and any that failed to load");
  plugins->add_flag("--json", json, "Machine-readable output");

  auto* inspect = app.add_subcommand("inspect", "Describe a stage or resource type: ports, parameters with types, defaults, ranges, docs");
  inspect->add_option("type", stage_type, "Stage or resource type, e.g. dich.pairing")->required();
  inspect->add_flag("--json", json, "Machine-readable output");

  // Every subcommand's --help says which options the command as a whole takes (CLI11 lists only its own), listed
  // from the options themselves so that a new one cannot be forgotten here.
  std::string global_options = "\nGlobal options (before or after the command): ", global_flags;
  std::vector<std::string> global_with_value;  // skipped with their value when looking for the command
  for (const CLI::Option* o : app.get_options()) {
    if (o->get_lnames().empty()) continue;
    const std::string name = "--" + o->get_lnames().front();
    if (o->get_type_name().empty()) {  // --help, --version: last
      global_flags += ", " + name;
      continue;
    }
    global_with_value.push_back(name);
    const std::string type = o->get_type_name();  // "text|json:{text,json}": without its validator's part
    global_options += (global_with_value.size() > 1 ? ", " : "") + name + " " + type.substr(0, type.find(':')) +
                      (o->get_items_expected_max() > 1 ? " (repeatable)" : "");
  }
  global_options += global_flags + ". Exit codes: 0 ok; 1 the graph failed while running; 2 usage error or invalid graph; 3 plugin problem; "
                    "130 stopped by a signal.";
  std::vector<std::string> commands;
  for (auto* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    sub->footer(global_options);
    commands.push_back(sub->get_name());
  }
  // A mistyped command: say which one was meant (CLI11 would only say the argument was not expected).
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (std::find(global_with_value.begin(), global_with_value.end(), a) != global_with_value.end()) { ++i; continue; }
    if (!a.empty() && a[0] == '-') continue;
    if (std::find(commands.begin(), commands.end(), a) == commands.end()) {
      auto near = dichflow::nearest_names(a, commands);
      std::cerr << "error: unknown command '" << a << "'" << (near.empty() ? std::string() : "; did you mean '" + near.front() + "'?")
                << "\n  commands: ";
      for (std::size_t k = 0; k < commands.size(); ++k) std::cerr << (k ? ", " : "") << commands[k];
      std::cerr << "  (dichflow --help)\n";
      return kExitInvalid;
    }
    break;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message and the usage hint
    return kExitInvalid;
  }

  // DICHFLOW_LOG gives the levels when --log-level does not (the same form: LEVEL[,PATTERN=LEVEL]...).
  std::string levels_from = "--log-level " + common.log_level;
  if (const char* env = std::getenv("DICHFLOW_LOG"); env && *env && app.count("--log-level") == 0) {
    common.log_level = env;
    levels_from = std::string("DICHFLOW_LOG=") + env;
  }
  try {
    dichflow::set_log_levels(common.log_level);
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << levels_from << ": " << e.what() << "\n";
    return kExitInvalid;
  }
  try {
    dichflow::configure_log_output(log_file, log_format == "json");
  } catch (const std::exception& e) {
    std::cerr << "error: --log-file " << log_file << ": " << e.what() << "\n";
    return kExitInvalid;
  }

  // Read by test.golden when it is configured (also from graph tests and harness runs that set it themselves).
  if (update_goldens) ::setenv("DICHFLOW_UPDATE_GOLDENS", "1", 1);

  if (*vars) {  // no plugins needed, nor values for the variables
    try {
      std::cout << dichflow::describe_variables(graph_file, dichflow::read_graph_variables(graph_file));
    } catch (const dichflow::GraphError& e) {
      std::cerr << e.diagnostics().str();
      return kExitInvalid;
    }
    return kExitOk;
  }

  dichflow::Engine engine;
  setup_engine(engine, common);

  if (*plugins) {
    engine.load_search_path();
    if (json) {
      std::cout << "{\"plugins\": [";
      bool first = true;
      for (auto& p : engine.plugins()) {
        std::cout << (first ? "" : ",") << "\n  {\"name\": \"" << p.name << "\", \"version\": \"" << p.version << "\", \"file\": \"" << p.file
                  << "\", \"stages\": [";
        for (std::size_t i = 0; i < p.stages.size(); ++i) std::cout << (i ? ", " : "") << "\"" << p.stages[i] << "\"";
        std::cout << "], \"resources\": [";
        for (std::size_t i = 0; i < p.resources.size(); ++i) std::cout << (i ? ", " : "") << "\"" << p.resources[i] << "\"";
        std::cout << "]}";
        first = false;
      }
      std::cout << "\n], \"failures\": [";
      first = true;
      for (auto& f : engine.plugin_failures()) {
        std::cout << (first ? "" : ",") << "\n  {\"file\": \"" << f.file << "\", \"message\": \"";
        for (char c : f.message) std::cout << (c == '"' ? std::string("\\\"") : std::string(1, c));
        std::cout << "\"}";
        first = false;
      }
      std::cout << "\n]}\n";
    } else {
      std::cout << "Search path:\n";
      for (auto& [d, o] : engine.search_path()) std::cout << "  " << d << "  (" << o << ")\n";
      std::cout << "\n";
      for (auto& p : engine.plugins()) {
        std::cout << p.name << " " << p.version << "  " << p.file << "\n    " << p.description << "\n";
        for (auto& s : p.stages) {
          auto* spec = engine.find_stage(s);
          std::cout << "    stage     " << s << (spec ? "  — " + spec->doc() : "") << "\n";
        }
        for (auto& r : p.resources) {
          auto* spec = engine.find_resource(r);
          std::cout << "    resource  " << r << (spec ? "  — " + spec->doc() : "") << "\n";
        }
      }
      if (engine.plugins().empty()) std::cout << "(no plugins found)\n";
      for (auto& f : engine.plugin_failures()) std::cerr << "error: plugin " << f.file << ": " << f.message << "\n";
    }
    return engine.plugin_failures().empty() ? kExitOk : kExitPlugin;
  }

  if (*inspect) {
    engine.load_search_path();
    print_plugin_warnings(engine);
    if (auto* s = engine.find_stage(stage_type)) {
      std::cout << dichflow::describe_stage(*s, json);
      return kExitOk;
    }
    if (auto* r = engine.find_resource(stage_type)) {
      std::cout << dichflow::describe_resource(*r, json);
      return kExitOk;
    }
    std::vector<std::string> names;
    for (auto* s : engine.stages()) names.push_back(s->type());
    for (auto* r : engine.resources()) names.push_back(r->type());
    auto near = dichflow::nearest_names(stage_type, names);
    std::cerr << "error: no stage or resource type '" << stage_type << "'";
    if (!near.empty()) std::cerr << "; did you mean '" << near.front() << "'?";
    std::cerr << "\n  searched:";
    for (auto& [d, origin] : engine.search_path()) std::cerr << "\n    " << d << "  (" << origin << ")";
    std::cerr << "\n  (`dichflow plugins` lists the types found; a plugin of your own: --plugin-path DIR or DICHFLOW_PLUGIN_PATH)\n";
    return kExitPlugin;
  }

  dichflow::Graph graph;
  // For `run`, signals are handled from here on, so that a Ctrl-C while plugins and resources load is not lost.
  std::atomic<int> signals_seen{0};
  std::atomic<dichflow::Graph*> live{nullptr};  // published once loaded: the signal thread must not race the load
  std::thread signal_thread([&] {
    while (true) {
      int sig = 0;
      if (sigwait(&signals, &sig) != 0) continue;
      if (sig == SIGUSR1) return;  // run finished: the main thread wakes us to exit
      if (!live.load()) {
        // Still loading (parsing, plugins): nothing has been created or started, so there is nothing to stop
        // cleanly, and a long load (a huge graph) must not make the signal wait.
        std::cerr << "\n" << (sig == SIGINT ? "SIGINT" : "SIGTERM") << " while loading the graph: exiting (nothing was running yet)\n";
        std::_Exit(kExitSignal);
      }
      if (signals_seen.fetch_add(1) == 0) {
        std::cerr << "\n" << (sig == SIGINT ? "SIGINT" : "SIGTERM")
                  << ": stopping the graph (sources stop, in-flight frames drain, every stage is stopped); "
                     "press Ctrl-C again to exit at once\n";
        if (auto* g = live.load()) g->stop();
      } else {
        std::cerr << "second signal: exiting now\n";
        dichflow::run_emergency_hooks();
        std::_Exit(kExitSignal);
      }
    }
  });
  auto finish_signals = [&] {
    pthread_kill(signal_thread.native_handle(), SIGUSR1);
    signal_thread.join();
  };
  if (int rc = load(engine, graph_file, params_files, sets, graph); rc != kExitOk) {
    finish_signals();
    return rc;
  }
  live.store(&graph);
  if (signals_seen.load() > 0) graph.stop();  // a signal came while loading: run() stops at once

  if (*check) {
    finish_signals();
    std::cout << graph_file << ": ok\n";
    return kExitOk;
  }
  if (*expand) {
    finish_signals();
    std::cout << graph.expanded_yaml();
    return kExitOk;
  }
  if (*dot) {
    finish_signals();
    std::cout << graph.dot();
    return kExitOk;
  }

  dichflow::RunOptions options;
  options.collect_stats = true;
  options.drain_timeout = std::chrono::milliseconds(static_cast<long>(drain_timeout * 1000));
  // --stats-every: the table so far, every SECONDS, from a thread of its own while the graph runs.
  std::ofstream stats_out;
  if (!stats_file.empty()) {
    stats_out.open(stats_file, std::ios::app);
    if (!stats_out) {
      std::cerr << "error: --stats-file " << stats_file << ": cannot open it for appending: " << std::strerror(errno) << "\n";
      finish_signals();
      return kExitInvalid;
    }
  }
  std::ostream& stats_to = stats_file.empty() ? std::cerr : stats_out;
  auto print_stats = [&](const dichflow::RunResult& r, const std::string& heading) {
    stats_to << "\n" << heading << "\n" << r.stats_table();
    stats_to.flush();  // read while the robot runs (tail -f)
  };
  std::mutex stats_mu;
  std::condition_variable stats_cv;
  bool run_over = false;
  std::thread stats_thread;
  if (stats_every > 0) {
    stats_thread = std::thread([&] {
      const auto period = std::chrono::duration<double>(stats_every);
      std::unique_lock lk(stats_mu);
      while (!stats_cv.wait_for(lk, period, [&] { return run_over; })) {
        dichflow::RunResult now = graph.live_stats();
        if (now.stages.empty()) continue;  // still setting up
        char heading[96];
        std::snprintf(heading, sizeof heading, "--- statistics after %.1f s (--stats-every %g) ---", now.seconds, stats_every);
        print_stats(now, heading);
      }
    });
  }
  auto finish_stats = [&] {
    if (!stats_thread.joinable()) return;
    {
      std::lock_guard lk(stats_mu);
      run_over = true;
    }
    stats_cv.notify_all();
    stats_thread.join();
  };

  dichflow::RunResult result;
  try {
    result = graph.run(options);
  } catch (const std::exception& e) {
    // Resource exhaustion while setting the run up (memory, threads): say what ran out instead of aborting.
    std::cerr << "error: the run could not be set up: " << e.what()
              << (dynamic_cast<const std::bad_alloc*>(&e) ? " (out of memory: check ulimit -v and the graph's frame sizes)" : "") << "\n";
    std::fflush(stderr);
    std::_Exit(kExitRunFailed);
  }

  finish_stats();
  if (stats) print_stats(result, "--- statistics of the run ---");
  int rc = kExitOk;
  if (result.status == dichflow::RunResult::Status::Failed && signals_seen > 0 && result.drain_failure_only) {
    // Stopped by the user; only a stage that never returned kept the shutdown from being clean. The motors were
    // halted when the signal came (Stage::halt), so this is still the documented "stopped by a signal".
    std::cerr << "warning: " << result.error << "\n";
    rc = kExitSignal;
  } else if (result.status == dichflow::RunResult::Status::Failed) {
    std::cerr << "error: " << result.error << "\n";
    rc = kExitRunFailed;
  } else if (signals_seen > 0) {
    rc = kExitSignal;
  }
  finish_signals();
  if (result.drain_timed_out) {
    // A stage is stuck; its thread cannot be joined. Leave without running destructors that would wait.
    std::fflush(stdout);
    std::fflush(stderr);
    std::_Exit(rc);
  }
  return rc;
}
