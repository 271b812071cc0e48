// The dichflow command line, run as a real process: exit codes, messages, signals.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <thread>

namespace fs = std::filesystem;

namespace {

const std::string kDichflow = std::string(DICHFLOW_BINARY_DIR) + "/bin/dichflow";
const std::string kSweep = std::string(DICHFLOW_BINARY_DIR) + "/bin/dichflow-sweep";

struct Proc {
  pid_t pid = -1;
  int out = -1, err = -1;
};

// address_space: RLIMIT_AS of the child in bytes (0 = inherited), like `ulimit -v`.
Proc spawn(const std::vector<std::string>& args, const std::map<std::string, std::string>& env = {}, rlim_t address_space = 0) {
  int o[2], e[2];
  if (pipe(o) != 0 || pipe(e) != 0) throw std::runtime_error("pipe");
  Proc p;
  p.pid = fork();
  if (p.pid == 0) {
    dup2(o[1], 1);
    dup2(e[1], 2);
    close(o[0]); close(e[0]); close(o[1]); close(e[1]);
    for (auto& [k, v] : env) setenv(k.c_str(), v.c_str(), 1);
    if (address_space > 0) {
      const struct rlimit rl{address_space, address_space};
      setrlimit(RLIMIT_AS, &rl);
    }
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kDichflow.c_str()));
    for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(kDichflow.c_str(), argv.data());
    _exit(127);
  }
  close(o[1]);
  close(e[1]);
  p.out = o[0];
  p.err = e[0];
  return p;
}

std::string drain(int fd) {
  std::string s;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd, buf, sizeof buf)) > 0) s.append(buf, static_cast<std::size_t>(n));
  close(fd);
  return s;
}

struct Result {
  int rc = -1;
  std::string out, err;
};

Result finish(Proc p) {
  Result r;
  std::thread t([&] { r.err = drain(p.err); });
  r.out = drain(p.out);
  t.join();
  int status = 0;
  waitpid(p.pid, &status, 0);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// Reads the child's stdout until `lines` lines arrived (or 20 s passed): the graph is then really running.
std::string wait_for_lines(Proc& p, int lines) {
  std::string got;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  char c;
  while (std::count(got.begin(), got.end(), '\n') < lines && std::chrono::steady_clock::now() < deadline) {
    if (read(p.out, &c, 1) != 1) break;
    got += c;
  }
  return got;
}

Result run(const std::vector<std::string>& args, const std::map<std::string, std::string>& env = {}) { return finish(spawn(args, env)); }

class Cli : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("dichflow_cli_" + std::to_string(::getpid()));
  fs::path cache_file = dir / "cache" / "plugin-types.v1";
  void SetUp() override {
    fs::create_directories(dir);
    // The children inherit it: the plugin types cache goes to the test's directory, never to ~/.cache.
    ::setenv("DICHFLOW_CACHE_DIR", (dir / "cache").c_str(), 1);
    ::unsetenv("DICHFLOW_PLUGIN_CACHE");
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  }
};

const char* kGood = "variables:\n  n: 5\nstages:\n  c: {type: test.counter, params: {count: \"${n}\"}}\n"
                    "  p: {type: test.print}\nconnections: [c.value -> p.in]\n";

TEST_F(Cli, HelpAndVersion) {
  auto h = run({"--help"});
  EXPECT_EQ(h.rc, 0);
  EXPECT_NE(h.out.find("Exit codes"), std::string::npos) << h.out;
  for (auto sub : {"run", "check", "expand", "dot", "plugins", "inspect"}) EXPECT_NE(h.out.find(sub), std::string::npos) << sub;
  auto rh = run({"run", "--help"});
  EXPECT_EQ(rh.rc, 0);
  EXPECT_NE(rh.out.find("--set"), std::string::npos);
  EXPECT_NE(rh.out.find("--stats"), std::string::npos);
}

TEST_F(Cli, RunPrintsAndSetOverridesVariables) {
  auto g = write("g.yaml", kGood);
  auto r = run({"run", g, "--set", "n=3"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "frame=0 value=0\nframe=1 value=1\nframe=2 value=2\n");
  auto s = run({"run", g, "--set", "c.start=10", "--stats"});
  EXPECT_EQ(s.rc, 0) << s.err;
  EXPECT_NE(s.out.find("frame=4 value=14"), std::string::npos) << s.out;
  EXPECT_NE(s.err.find("end-to-end latency"), std::string::npos) << s.err;
}

TEST_F(Cli, CheckReportsAllErrorsWithLocationsAndExit2) {
  auto g = write("bad.yaml", "stages:\n  c: {type: test.countr}\n  p: {type: test.print, parms: {}}\nconections: []\n");
  auto r = run({"check", g});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(g + ":2:13: error: unknown stage type 'test.countr'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(g + ":3:25: error: unknown key 'parms'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(g + ":4:1: error: unknown key 'conections'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(g + ":3:3: error: required input p.in (any) is not connected"), std::string::npos) << r.err;
  EXPECT_LT(r.err.find(":2:13:"), r.err.find(":4:1:")) << "diagnostics are listed in file order";
  EXPECT_NE(r.err.find("4 error(s) in " + g), std::string::npos) << r.err;
  auto ok = run({"check", write("g.yaml", kGood)});
  EXPECT_EQ(ok.rc, 0) << ok.err;
}

TEST_F(Cli, ExpandAndDot) {
  auto g = write("g.yaml", kGood);
  auto e = run({"expand", g, "--set", "n=7"});
  EXPECT_EQ(e.rc, 0) << e.err;
  EXPECT_NE(e.out.find("count: 7"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("period: 0  # default"), std::string::npos) << e.out;
  auto d = run({"dot", g});
  EXPECT_EQ(d.rc, 0);
  EXPECT_NE(d.out.find("digraph"), std::string::npos);
  EXPECT_NE(d.out.find("\"c\":o_value -> \"p\":i_in"), std::string::npos) << d.out;
}

// Issue 14: a graph's variables were invisible (no listing, docs dropped by expand) and only --set could give them.
TEST_F(Cli, VarsListsVariablesWithDocsAndParamsFilesSetThem) {
  auto g = write("vars.yaml", "variables:\n  n: 5            # how many frames\n  start: {default: 0, doc: first value}\n"
                              "  label: \"a # b\"  # quoted hash is the value\n  must:\nstages:\n  c: {type: test.counter, params: {count: \"${n}\", start: \"${start}\"}}\n"
                              "  p: {type: test.print}\nconnections: [c.value -> p.in]\n");
  auto v = run({"vars", g});
  EXPECT_EQ(v.rc, 0) << v.err;
  EXPECT_NE(v.out.find("n: 5" + std::string(12, ' ') + "# how many frames\n"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("start: 0" + std::string(8, ' ') + "# first value\n"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("label: \"a # b\"  # quoted hash is the value\n"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("must:" + std::string(11, ' ') + "# required (no default)\n"), std::string::npos) << v.out;

  auto e = run({"expand", g, "--set", "must=x"});
  EXPECT_EQ(e.rc, 0) << e.err;
  EXPECT_NE(e.out.find("  n: 5  # how many frames\n"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("  start: 0  # first value\n"), std::string::npos) << e.out;

  // A parameters file: variables and stage parameters; --set wins over it; later files over earlier ones.
  auto params = write("p.yaml", "n: 2\nmust: given\nc.start: 10\n");
  auto r = run({"run", g, "--params", params});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "frame=0 value=10\nframe=1 value=11\n");
  auto later = write("q.yaml", "n: 1\n");
  r = run({"run", g, "--params", params, "--params", later, "--set", "c.start=20"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "frame=0 value=20\n");
  // Its mistakes are located in it, like a graph file's.
  auto bad = write("bad.yaml", "n: 2\nnn: 3\nc.strat: 1\nmust:\nlist: [1, 2]\n");
  r = run({"check", g, "--params", bad});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(bad + ":4:1: error: 'must' has no value"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(bad + ":5:7: error: the value of 'list' is a list, not a single value"), std::string::npos) << r.err;
  bad = write("bad2.yaml", "nn: 3\nc.strat: 1\nmust: x\n");
  r = run({"check", g, "--params", bad});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(bad + ":1:1: error: nn: the graph declares no variable 'nn'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(bad + ":2:1: error: stage 'c' (test.counter) has no parameter 'strat'"), std::string::npos) << r.err;
  EXPECT_NE(run({"check", g, "--params", (dir / "missing.yaml").string()}).err.find("cannot open parameters file"), std::string::npos);
}

TEST_F(Cli, PluginsAndInspect) {
  auto p = run({"plugins"});
  EXPECT_EQ(p.rc, 0) << p.err;
  EXPECT_NE(p.out.find("testing 1.0.0"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("stage     test.counter"), std::string::npos) << p.out;
  auto i = run({"inspect", "test.counter"});
  EXPECT_EQ(i.rc, 0);
  EXPECT_NE(i.out.find("value : dichflow.Scalar"), std::string::npos) << i.out;
  auto j = run({"inspect", "test.counter", "--json"});
  EXPECT_EQ(j.rc, 0);
  EXPECT_NE(j.out.find("\"type\": \"test.counter\""), std::string::npos) << j.out;
  auto u = run({"inspect", "test.countr"});
  EXPECT_EQ(u.rc, 3);
  EXPECT_NE(u.err.find("did you mean 'test.counter'"), std::string::npos) << u.err;
}

TEST_F(Cli, BrokenPluginInPathIsReportedNeverSkippedSilently) {
  const std::string broken = std::string(DICHFLOW_BINARY_DIR) + "/tests/broken_plugins/abi_mismatch";
  auto p = run({"plugins", "--plugin-path", broken});
  EXPECT_EQ(p.rc, 3);
  EXPECT_NE(p.err.find("dichflow_abi_mismatch.so: version mismatch"), std::string::npos) << p.err;
  auto env = run({"plugins"}, {{"DICHFLOW_PLUGIN_PATH", std::string(DICHFLOW_BINARY_DIR) + "/tests/broken_plugins/undefined_symbol"}});
  EXPECT_EQ(env.rc, 3);
  EXPECT_NE(env.err.find("vanished::helper(int)"), std::string::npos) << env.err;
  for (int i = 0; i < 2; ++i) {  // also with a warm plugin types cache: broken plugins are never cached
    auto r = run({"run", write("g.yaml", kGood), "--plugin-path", broken});
    EXPECT_EQ(r.rc, 0) << "an unrelated broken plugin warns but does not block the run";
    EXPECT_NE(r.err.find("warning: plugin"), std::string::npos) << r.err;
  }
}

TEST_F(Cli, PluginTypesCacheIsWrittenUsedAndDisabled) {
  auto g = write("g.yaml", kGood);
  // Cold (the plugin scanner learns the other plugins' types in its own process and the cache is written),
  // then warm: both open only 'testing'.
  for (int i = 0; i < 2; ++i) {
    auto r = run({"check", g, "--log-level", "debug"});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_TRUE(fs::exists(cache_file));
    EXPECT_NE(r.err.find("plugins: loaded 1 that the graph needs"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("plugin scanner") == std::string::npos, i == 1) << "the scanner runs only for unknown files\n" << r.err;
  }
  fs::remove_all(dir / "cache");
  auto in_process = run({"check", g, "--log-level", "debug"}, {{"DICHFLOW_PLUGIN_SCANNER", "off"}});
  EXPECT_EQ(in_process.rc, 0) << in_process.err;
  EXPECT_EQ(in_process.err.find("plugins: loaded 1 that the graph needs"), std::string::npos) << "cold without the scanner: all\n" << in_process.err;
  std::ofstream(cache_file, std::ios::trunc) << "garbage\n";
  auto corrupt = run({"run", g});
  EXPECT_EQ(corrupt.rc, 0) << corrupt.err;
  EXPECT_EQ(corrupt.err, "") << "a corrupt cache is rebuilt silently";
  auto typo = run({"check", write("typo.yaml", "stages:\n  c: {type: test.countr}\n")});
  EXPECT_EQ(typo.rc, 2);
  EXPECT_NE(typo.err.find("did you mean 'test.counter'"), std::string::npos) << typo.err;
  EXPECT_NE(typo.err.find("found plugins: "), std::string::npos) << typo.err;
  auto p = run({"plugins"});
  EXPECT_NE(p.out.find("stage     test.counter"), std::string::npos) << "`plugins` still lists everything";
  fs::remove_all(dir / "cache");
  auto off = run({"check", g}, {{"DICHFLOW_PLUGIN_CACHE", "off"}});
  EXPECT_EQ(off.rc, 0) << off.err;
  EXPECT_FALSE(fs::exists(cache_file));
}

// Issue 14: a missing golden used to pass and write itself into the source tree; a run failing part-way left a
// truncated golden; numbers were compared as 9-digit text only.
TEST_F(Cli, GoldenFileMustExistIsWrittenOnRequestAtomicallyAndComparesWithTolerance) {
  const fs::path golden = dir / "goldens" / "counter.txt";
  auto g = write("golden.yaml", "variables:\n  n: 5\n  fail_at: -1\nstages:\n  c: {type: test.counter, params: {count: \"${n}\"}}\n"
                                "  f: {type: test.fail, params: {at: \"${fail_at}\"}}\n"
                                "  g: {type: test.golden, params: {file: " + golden.string() + "}}\nconnections: [c.value -> f.value, f.value -> g.in]\n");
  auto lines = [&] {
    std::ifstream in(golden);
    std::vector<std::string> v;
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  auto missing = run({"run", g});
  EXPECT_EQ(missing.rc, 1) << missing.err;
  EXPECT_NE(missing.err.find("golden file " + golden.string() + " does not exist; to write it from this run: dichflow run GRAPH --update-goldens"),
            std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(golden));

  auto update = run({"run", g, "--update-goldens"});
  EXPECT_EQ(update.rc, 0) << update.err;
  EXPECT_EQ(lines(), (std::vector<std::string>{"frame=0 value=0", "frame=1 value=1", "frame=2 value=2", "frame=3 value=3", "frame=4 value=4"}));
  EXPECT_EQ(run({"run", g}).rc, 0);
  auto fewer = run({"run", g, "--set", "n=3"});
  EXPECT_EQ(fewer.rc, 1);
  EXPECT_NE(fewer.err.find("expects 5 frames, got 3"), std::string::npos) << fewer.err;

  auto env = run({"run", g, "--set", "n=3"}, {{"DICHFLOW_UPDATE_GOLDENS", "1"}});
  EXPECT_EQ(env.rc, 0) << env.err;
  EXPECT_EQ(lines().size(), 3u);
  // An update from a run that fails part-way keeps the old golden whole, and leaves no temporary file.
  auto failed = run({"run", g, "--update-goldens", "--set", "fail_at=1"});
  EXPECT_EQ(failed.rc, 1) << failed.err;
  EXPECT_NE(failed.err.find("not written: the run was stopped before its sources ended"), std::string::npos) << failed.err;
  EXPECT_EQ(lines().size(), 3u);
  EXPECT_EQ(std::distance(fs::directory_iterator(golden.parent_path()), fs::directory_iterator{}), 1) << "only the golden itself";

  // Real numbers within a tolerance (absolute, or relative to the expected value); the frame number is exact.
  std::ofstream(golden, std::ios::trunc) << "frame=0 value=0.0005\nframe=1 value=1\nframe=2 value=2.003\n";
  auto exact = run({"run", g, "--set", "n=3"});
  EXPECT_EQ(exact.rc, 1);
  EXPECT_NE(exact.err.find("golden mismatch at line 1 of " + golden.string() + ": value differs by 0.0005 (allowed 0)"), std::string::npos) << exact.err;
  EXPECT_EQ(run({"run", g, "--set", "n=3", "--set", "g.tolerance=0.001"}).rc, 1) << "2.003 is outside 0.001";
  auto both = run({"run", g, "--set", "n=3", "--set", "g.tolerance=0.001", "--set", "g.relative_tolerance=0.001"});
  EXPECT_EQ(both.rc, 0) << both.err;
  std::ofstream(golden, std::ios::trunc) << "frame=1 value=0\nframe=1 value=1\nframe=2 value=2\n";
  auto frame = run({"run", g, "--set", "n=3", "--set", "g.tolerance=5"});
  EXPECT_EQ(frame.rc, 1);
  EXPECT_NE(frame.err.find("'frame=0' instead of 'frame=1'"), std::string::npos) << frame.err;
}

TEST_F(Cli, FailingStageExits1WithRootCause) {
  auto g = write("f.yaml", "stages:\n  c: {type: test.counter, params: {count: 100}}\n  f: {type: test.fail, params: {at: 4}}\n"
                           "  p: {type: test.print}\nconnections: [c.value -> f.value, f.value -> p.in]\n");
  auto r = run({"run", g});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("error: stage 'f' (test.fail) failed at frame 4: deliberate failure at frame 4"), std::string::npos) << r.err;
}

TEST_F(Cli, SigintStopsCleanlyAndExits130) {
  // A source blocked like a camera, and a sink whose stop() prints: Ctrl-C must stop the source, drain, stop
  // every stage, and exit promptly.
  auto g = write("b.yaml", "stages:\n  s: {type: test.blocking_source, params: {count: 2}}\n  p: {type: test.expect_count, params: {count: 2}}\n"
                           "  show: {type: test.print}\nconnections: [s.value -> p.in, s.value -> show.in]\n");
  Proc p = spawn({"run", g});
  ASSERT_EQ(wait_for_lines(p, 2), "frame=0 value=0\nframe=1 value=1\n");  // both frames through: blocked in the source now
  auto t0 = std::chrono::steady_clock::now();
  kill(p.pid, SIGINT);
  Result r = finish(p);
  auto dt = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(r.rc, 130) << r.err;
  EXPECT_NE(r.err.find("SIGINT: stopping the graph"), std::string::npos) << r.err;
  EXPECT_LT(dt, std::chrono::seconds(2));
}

TEST_F(Cli, SecondSignalExitsAtOnce) {
  // A stage stuck in process(): the first SIGTERM starts a stop that cannot drain; the second exits now.
  auto g = write("s.yaml", "stages:\n  c: {type: test.counter, params: {count: 2}}\n  w: {type: test.work, params: {sleep: 20000}}\n"
                           "  p: {type: test.print}\n  show: {type: test.print}\nconnections: [c.value -> w.value, w.value -> p.in, c.value -> show.in]\n");
  Proc p = spawn({"run", g, "--drain-timeout", "30"});
  ASSERT_EQ(wait_for_lines(p, 1), "frame=0 value=0\n");  // running, and w is stuck in frame 0
  kill(p.pid, SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto t0 = std::chrono::steady_clock::now();
  kill(p.pid, SIGTERM);
  Result r = finish(p);
  EXPECT_EQ(r.rc, 130) << r.err;
  EXPECT_NE(r.err.find("second signal: exiting now"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST_F(Cli, SigintWithAStuckStageExits130NamingIt) {
  // The drain cannot finish (w sleeps 20 s), but the stop was the user's: 130, and the stuck stage is named.
  auto g = write("stuck.yaml", "stages:\n  c: {type: test.counter, params: {count: 2}}\n  w: {type: test.work, params: {sleep: 20000}}\n"
                               "  p: {type: test.print}\n  show: {type: test.print}\nconnections: [c.value -> w.value, w.value -> p.in, c.value -> show.in]\n");
  Proc p = spawn({"run", g, "--drain-timeout", "0.3"});
  ASSERT_EQ(wait_for_lines(p, 1), "frame=0 value=0\n");
  auto t0 = std::chrono::steady_clock::now();
  kill(p.pid, SIGINT);
  Result r = finish(p);
  EXPECT_EQ(r.rc, 130) << r.err;
  EXPECT_NE(r.err.find("warning: the graph did not drain within 300 ms after stopping; stages still busy: w"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST_F(Cli, DrainTimeoutIsValidated) {
  auto g = write("g.yaml", kGood);
  for (const char* bad : {"-1", "1e-6", "nan", "inf", "0", "5s"}) {
    auto r = run({"run", g, "--drain-timeout", bad});
    EXPECT_EQ(r.rc, 2) << bad << "\n" << r.err;
    EXPECT_NE(r.err.find("--drain-timeout"), std::string::npos) << bad << "\n" << r.err;
  }
  EXPECT_EQ(run({"run", g, "--drain-timeout", "0.5"}).rc, 0);
}

// Issue 14: subcommand help without the global options, no did-you-mean, no graph from stdin, exit code 2 for a run
// whose needed plugin failed to load.
TEST_F(Cli, CommandLineDetails) {
  auto h = run({"check", "--help"});
  EXPECT_EQ(h.rc, 0);
  EXPECT_NE(h.out.find("Global options (before or after the command): --plugin-path DIR"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("--log-level"), std::string::npos) << h.out;
  auto typo = run({"--log-level", "warn", "chek", "g.yaml"});
  EXPECT_EQ(typo.rc, 2);
  EXPECT_NE(typo.err.find("error: unknown command 'chek'; did you mean 'check'?"), std::string::npos) << typo.err;

  // `run -`: the graph on standard input (the child's stdin is a file here).
  const std::string g = write("stdin.yaml", kGood);
  const std::string cmd = kDichflow + " run - --set n=2 < " + g + " > " + (dir / "stdin.out").string() + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "stdin.out");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "frame=0 value=0\nframe=1 value=1\n");

  // A stage type the graph needs, whose plugin cannot be loaded: a plugin problem, exit 3 as documented.
  const std::string broken = std::string(DICHFLOW_BINARY_DIR) + "/tests/broken_plugins/abi_mismatch";
  auto needs = run({"run", write("needs.yaml", "stages:\n  c: {type: abi_mismatch.thing}\n"), "--plugin-path", broken});
  EXPECT_EQ(needs.rc, 3) << needs.err;
  EXPECT_NE(needs.err.find("version mismatch"), std::string::npos) << needs.err;
  EXPECT_EQ(run({"inspect", "no.such_type"}).rc, 3);
}

// Issue 14: the log had no time, no file, no machine format, and no environment setting.
TEST_F(Cli, LogHasTimestampsAFileAJsonFormatAndAnEnvironmentLevel) {
  auto g = write("g.yaml", kGood);
  auto text = run({"check", g, "--log-level", "debug"});
  EXPECT_EQ(text.rc, 0) << text.err;
  EXPECT_TRUE(std::regex_search(text.err, std::regex("(^|\n)[0-2][0-9]:[0-5][0-9]:[0-5][0-9]\\.[0-9]{3} \\[D\\] plugins: "))) << text.err;
  auto env = run({"check", g}, {{"DICHFLOW_LOG", "debug"}});
  EXPECT_NE(env.err.find("[D] plugins: "), std::string::npos) << env.err;
  EXPECT_EQ(run({"check", g, "--log-level", "warn"}, {{"DICHFLOW_LOG", "debug"}}).err.find("[D]"), std::string::npos) << "--log-level wins";
  EXPECT_EQ(run({"check", g}, {{"DICHFLOW_LOG", "loud"}}).rc, 2);

  const fs::path log = dir / "run.log";
  auto json = run({"check", g, "--log-level", "debug", "--log-file", log.string(), "--log-format", "json"});
  EXPECT_EQ(json.rc, 0) << json.err;
  std::ifstream in(log);
  int lines = 0;
  for (std::string line; std::getline(in, line); ++lines)
    EXPECT_TRUE(std::regex_match(line, std::regex("\\{\"time\": \"[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]{12}[-+][0-9]{2}:[0-9]{2}\", \"level\": \"[a-z]+\", \"message\": \"([^\"\\\\]|\\\\.)*\"\\}")))
        << line;
  EXPECT_GT(lines, 0);
  EXPECT_NE(json.err.find("{\"time\": "), std::string::npos) << "stderr in the same format\n" << json.err;
  EXPECT_EQ(run({"check", g, "--log-file", "/proc/self/no-log-here.log"}).rc, 2) << "a log file that cannot be written";
}

// Issue 14: one log level for everything; no way to see the stage statistics of a run that does not end.
TEST_F(Cli, LogLevelsPerPluginStageTypeAndStageName) {
  const fs::path golden = dir / "golden.txt";
  auto g = write("golden.yaml", "stages:\n  c: {type: test.counter, params: {count: 2}}\n  g: {type: test.golden, params: {file: " + golden.string() +
                                    "}}\nconnections: [c.value -> g.in]\n");
  const std::string wrote = "[W] test.golden: wrote 2 lines";  // a warning the golden stage logs in stop()
  EXPECT_NE(run({"run", g, "--update-goldens", "--log-level", "error,testing=warn"}).err.find(wrote), std::string::npos) << "by plugin";
  EXPECT_EQ(run({"run", g, "--update-goldens", "--log-level", "error"}).err.find(wrote), std::string::npos);
  EXPECT_EQ(run({"run", g, "--update-goldens", "--log-level", "warn,g=error"}).err.find(wrote), std::string::npos) << "by stage name";
  auto env = run({"run", g, "--update-goldens"}, {{"DICHFLOW_LOG", "off,test.gold*=warn"}});
  EXPECT_NE(env.err.find(wrote), std::string::npos) << "by type pattern, from the environment\n" << env.err;
  auto engine_only = run({"check", g, "--log-level", "warn,engine=debug"});
  EXPECT_NE(engine_only.err.find("[D] plugins: "), std::string::npos) << engine_only.err;
  // The JSON log names the stage.
  auto json = run({"run", g, "--update-goldens", "--log-format", "json"});
  EXPECT_NE(json.err.find("\"level\": \"warning\", \"stage\": \"g\", \"type\": \"test.golden\", \"plugin\": \"testing\", \"message\": \"test.golden: wrote 2 lines"),
            std::string::npos) << json.err;
  auto bad = run({"check", g, "--log-level", "warn,dich:debug"});
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("error: --log-level warn,dich:debug: 'dich:debug': expected LEVEL or PATTERN=LEVEL"), std::string::npos) << bad.err;
  EXPECT_EQ(run({"check", g}, {{"DICHFLOW_LOG", "dich=loud"}}).rc, 2);
}

TEST_F(Cli, StatsEveryPrintsTheTableWhileTheGraphRuns) {
  // 12 frames 0.1 s apart: about 1.2 s, with a table every 0.3 s.
  auto g = write("slow.yaml", "stages:\n  c: {type: test.counter, params: {count: 12, period: 0.1}}\n  p: {type: test.print}\nconnections: [c.value -> p.in]\n");
  auto r = run({"run", g, "--stats-every", "0.3"});
  EXPECT_EQ(r.rc, 0) << r.err;
  const std::regex heading("--- statistics after ([0-9.]+) s \\(--stats-every 0.3\\) ---\n");
  std::vector<double> at;
  for (auto it = std::sregex_iterator(r.err.begin(), r.err.end(), heading); it != std::sregex_iterator(); ++it) at.push_back(std::stod((*it)[1]));
  ASSERT_GE(at.size(), 2u) << r.err;
  EXPECT_LT(at.front(), 1.0) << "printed during the run";
  EXPECT_TRUE(std::is_sorted(at.begin(), at.end())) << r.err;
  EXPECT_NE(r.err.find("calls    mean ms     p99 ms"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("--- statistics of the run ---"), std::string::npos) << "the final table only with --stats";

  const fs::path file = dir / "stats.txt";
  auto f = run({"run", g, "--stats-every", "0.3", "--stats", "--stats-file", file.string()});
  EXPECT_EQ(f.rc, 0) << f.err;
  EXPECT_EQ(f.err.find("statistics"), std::string::npos) << "all of it in the file\n" << f.err;
  std::ifstream in(file);
  const std::string text(std::istreambuf_iterator<char>(in), {});
  EXPECT_NE(text.find("--- statistics after "), std::string::npos) << text;
  EXPECT_NE(text.find("--- statistics of the run ---\nstage"), std::string::npos) << text;
  EXPECT_NE(text.find("c.value -> p.in"), std::string::npos) << "connections, with their drops\n" << text;

  EXPECT_EQ(run({"run", g, "--stats-every", "0"}).rc, 2);
  EXPECT_EQ(run({"run", g, "--stats-every", "1", "--stats-file", "/proc/self/no/stats.txt"}).rc, 2);
}

// Issue 14: `inspect` of a type it does not find did not say where it looked.
TEST_F(Cli, InspectOfAnUnknownTypeListsTheSearchedDirectories) {
  const fs::path mine = dir / "my-plugins";
  fs::create_directories(mine);
  auto r = run({"inspect", "mine.blur", "--plugin-path", mine.string()}, {{"DICHFLOW_PLUGIN_PATH", (dir / "env-plugins").string()}});
  EXPECT_EQ(r.rc, 3);
  EXPECT_NE(r.err.find("error: no stage or resource type 'mine.blur'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("searched:\n    " + mine.string() + "  (--plugin-path)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find((dir / "env-plugins").string() + "  (DICHFLOW_PLUGIN_PATH)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("  (install directory)"), std::string::npos) << r.err;
}

// Issue 14: the shipped graphs could not be included from a graph elsewhere.
TEST_F(Cli, IncludeFindsTheShippedGraphs) {
  auto g = write("mine.yaml", "include:\n  - {file: examples/hello.yaml, as: hello, with: {n: 2}}\n");
  auto r = run({"run", g});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "frame=0 value=0\nframe=1 value=3\n");
  auto missing = run({"check", write("missing.yaml", "include:\n  - {file: examples/nope.yaml, as: n}\n")});
  EXPECT_EQ(missing.rc, 2);
  EXPECT_NE(missing.err.find("or to the shipped graphs (" + fs::canonical(fs::path(DICHFLOW_SOURCE_DIR) / "graphs").string() + ")"), std::string::npos)
      << missing.err;
}

TEST_F(Cli, UsageErrorsExit2) {
  EXPECT_EQ(run({"run"}).rc, 2);
  EXPECT_EQ(run({"run", (dir / "missing.yaml").string()}).rc, 2);
  EXPECT_EQ(run({"run", write("g.yaml", kGood), "--set", "novalue"}).rc, 2);
  EXPECT_EQ(run({"frobnicate"}).rc, 2);
}

}  // namespace

// Every graph file this repository ships validates (`dichflow check`), once the variables it leaves to the user
// are given: a renamed parameter or port in a plugin must not leave a broken graph behind. Include-only
// subgraphs (graphs/dich/perception.yaml) are checked through the graphs that include them.
TEST_F(Cli, EveryShippedGraphChecks) {
  const fs::path graphs = fs::path(DICHFLOW_SOURCE_DIR) / "graphs";
  int checked = 0;
  for (const auto& e : fs::recursive_directory_iterator(graphs)) {
    if (e.path().extension() != ".yaml" || e.path().parent_path().filename() == "dich") continue;
#ifndef DICHFLOW_HAVE_ROS_PLUGIN
    // The ROS graphs need plugins/ros, built only where the ROS 1 development packages are installed.
    if (e.path().parent_path().filename() == "ros" || e.path().filename().string().find("rosbag") != std::string::npos) continue;
#endif
    std::vector<std::string> args{"check", e.path().string()};
    Result r = run(args);
    // Variables without a default ("variable 'X' has no value"): give each a placeholder and check again.
    for (std::size_t at = 0; (at = r.err.find("variable '", at)) != std::string::npos;) {
      const std::size_t name = at + 10, end = r.err.find('\'', name);
      if (r.err.compare(end, 14, "' has no value") == 0) args.insert(args.end(), {"--set", r.err.substr(name, end - name) + "=placeholder"});
      at = end;
    }
    if (args.size() > 2) r = run(args);
    EXPECT_EQ(r.rc, 0) << e.path() << "\n" << r.err;
    ++checked;
  }
  EXPECT_GE(checked, 14);
}

// dichflow-sweep end to end: one run of a shipped experiment graph per value, a table row and a plot per key.
TEST_F(Cli, SweepRunsTheGraphPerValueAndTabulatesItsSummaries) {
#ifndef DICHFLOW_TEST_SWEEP
  GTEST_SKIP() << "dichflow-sweep or the plugins of graphs/extremis/contrast.yaml are not part of this build (DICHFLOW_PLUGIN_FILTER)";
#endif
  ASSERT_TRUE(fs::exists(kSweep)) << kSweep << " was not built";
  for (const std::string rec : {"teach", "repeat"}) {
    const std::string g = write(rec + ".yaml", "stages:\n  src: {type: io.test_pattern, params: {count: 61, width: 320, height: 240, pattern: noise}}\n"
                                               "  rec: {type: record.writer, params: {path: " + (dir / rec).string() + "}}\n"
                                               "connections: [src.image -> rec.image]\n");
    const Result r = run({"run", g});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const std::string graph = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/extremis/contrast.yaml";
  // spawn() runs the dichflow command; the sweep is a program of its own.
  const std::string cmd = kSweep + " " + graph + " --vary c=0,0.5 --plot localized -o " + (dir / "sweep").string() +
                          " --set teach=" + (dir / "teach").string() + " --set repeat=" + (dir / "repeat").string() + " > " +
                          (dir / "sweep.log").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(dir / "sweep.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  ASSERT_EQ(rc, 0) << text;
  std::ifstream table(dir / "sweep" / "table.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(table, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u) << text;
  EXPECT_EQ(lines[0].rfind("c,", 0), 0u) << lines[0];
  EXPECT_EQ(lines[1].rfind("0,", 0), 0u) << lines[1];
  EXPECT_EQ(lines[2].rfind("0.5,", 0), 0u) << lines[2];
  EXPECT_TRUE(fs::exists(dir / "sweep" / "localized_vs_c.png"));
}

// Issue 14: a stage parameter (its key holds '/' and '.') and a choice variable (not a number) are swept like a
// number; the main offline graph has numeric DICH variables. Each used to abort (save_png into a folder that did
// not exist; std::stod on "start_of_route"; "no variable w_r").
TEST_F(Cli, SweepOverAStageParameterAChoiceAndAVariableOfTheOfflineGraph) {
#ifndef DICHFLOW_TEST_SWEEP
  GTEST_SKIP() << "dichflow-sweep or the plugins of graphs/repeat_offline.yaml are not part of this build (DICHFLOW_PLUGIN_FILTER)";
#endif
  ASSERT_TRUE(fs::exists(kSweep)) << kSweep << " was not built";
  for (const std::string rec : {"teach", "repeat"}) {
    const std::string g = write(rec + ".yaml", "stages:\n  src: {type: io.test_pattern, params: {count: 61, width: 320, height: 240, pattern: noise}}\n"
                                               "  rec: {type: record.writer, params: {path: " + (dir / rec).string() + "}}\n"
                                               "connections: [src.image -> rec.image]\n");
    const Result r = run({"run", g});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const std::string graph = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml";
  auto sweep = [&](const std::string& vary, const std::string& plot, const std::string& out, std::string& log) {
    const std::string cmd = kSweep + " " + graph + " --vary " + vary + " --plot " + plot + " -o " + (dir / out).string() +
                            " --set teach=" + (dir / "teach").string() + " --set repeat=" + (dir / "repeat").string() + " > " +
                            (dir / "sweep.log").string() + " 2>&1";
    const int status = std::system(cmd.c_str());
    std::ifstream in(dir / "sweep.log");
    log.assign(std::istreambuf_iterator<char>(in), {});
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  };
  auto table = [&](const std::string& out) {
    std::ifstream in(dir / out / "table.csv");
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  };
  std::string log;
  ASSERT_EQ(sweep("dich/pairing.w_t=30,50", "localized", "stage", log), 0) << log;
  auto t = table("stage");
  ASSERT_EQ(t.size(), 3u) << log;
  EXPECT_EQ(t[0].rfind("dich/pairing.w_t,", 0), 0u) << t[0];
  EXPECT_EQ(t[1].rfind("30,", 0), 0u) << t[1];
  EXPECT_EQ(t[2].rfind("50,", 0), 0u) << t[2];
  EXPECT_TRUE(fs::exists(dir / "stage" / "dich_pairing.w_t=30" / "summary.yaml")) << "one folder per run, not nested";
  EXPECT_TRUE(fs::exists(dir / "stage" / "localized_vs_dich_pairing.w_t.png")) << log;

  ASSERT_EQ(sweep("initial=start_of_route,global_search", "localized", "choice", log), 0) << log;
  t = table("choice");
  ASSERT_EQ(t.size(), 3u) << log;
  EXPECT_EQ(t[1].rfind("start_of_route,", 0), 0u) << t[1];
  EXPECT_EQ(t[2].rfind("global_search,", 0), 0u) << t[2];
  EXPECT_TRUE(fs::exists(dir / "choice" / "localized_vs_initial.png")) << log;

  ASSERT_EQ(sweep("w_r=10,20", "localized", "variable", log), 0) << log;
  EXPECT_EQ(table("variable").size(), 3u) << log;
  EXPECT_TRUE(fs::exists(dir / "variable" / "localized_vs_w_r.png")) << log;

  // A figure no summary has: the table is still written, the exit code and the message say which keys there are.
  EXPECT_EQ(sweep("w_r=10", "pairing_fraction", "typo", log), 1) << log;
  EXPECT_NE(log.find("error: --plot pairing_fraction: no run's summary has it (summary keys: "), std::string::npos) << log;
  EXPECT_EQ(table("typo").size(), 2u) << log;
}

// Issue 14: runs wrote into the checkout (outputs relative to the graph file) and into input data (a teach given
// as an image folder got dich-cache/ inside it). Now outputs default to the current directory and the teach
// memory's cache goes to the user cache folder.
TEST_F(Cli, DefaultOutputsGoUnderTheCurrentDirectoryAndCachesNeverIntoInputData) {
#ifndef DICHFLOW_TEST_SWEEP
  GTEST_SKIP() << "the plugins of graphs/repeat_offline.yaml are not part of this build (DICHFLOW_PLUGIN_FILTER)";
#endif
  const fs::path work = dir / "work";
  fs::create_directories(work);
  auto images = write("images.yaml", "stages:\n  src: {type: io.test_pattern, params: {count: 31, width: 320, height: 240, pattern: noise}}\n"
                                     "  out: {type: io.image_writer, params: {directory: " + (dir / "teach-images").string() + "}}\n"
                                     "connections: [src.image -> out.image]\n");
  auto rec = write("rec.yaml", "stages:\n  src: {type: io.test_pattern, params: {count: 31, width: 320, height: 240, pattern: noise}}\n"
                               "  rec: {type: record.writer, params: {path: " + (dir / "repeat").string() + "}}\nconnections: [src.image -> rec.image]\n");
  ASSERT_EQ(run({"run", images}).rc, 0);
  ASSERT_EQ(run({"run", rec}).rc, 0);
  const std::string graph = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml";
  const std::string cmd = "cd " + work.string() + " && " + kDichflow + " run " + graph + " --set teach=" + (dir / "teach-images").string() +
                          " --set repeat=" + (dir / "repeat").string() + " > " + (dir / "run.log").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(dir / "run.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  ASSERT_EQ(rc, 0) << text;
  EXPECT_TRUE(fs::exists(work / "out" / "repeat-offline" / "summary.yaml")) << text;
  EXPECT_FALSE(fs::exists(fs::path(DICHFLOW_SOURCE_DIR) / "out" / "repeat-offline" / "summary.yaml")) << "written into the checkout";
  EXPECT_FALSE(fs::exists(dir / "teach-images" / "dich-cache")) << "a cache inside the input images";
  std::size_t caches = 0;
  for (auto& e : fs::directory_iterator(dir / "cache" / "dich")) caches += e.path().extension() == ".bin";
  EXPECT_EQ(caches, 1u) << "the teach memory's cache, in the user cache folder (DICHFLOW_CACHE_DIR here)";
}

// Issue 14: --set dich/difference.tau=3 without the teach memory's tau failed at frame 3 with internal spellings;
// `check` said nothing about a teach record that does not exist.
TEST_F(Cli, CheckCatchesDifferenceParameterMismatchAndMissingInputs) {
#ifndef DICHFLOW_TEST_SWEEP
  GTEST_SKIP() << "the plugins of graphs/repeat_offline.yaml are not part of this build (DICHFLOW_PLUGIN_FILTER)";
#endif
  const std::string graph = std::string(DICHFLOW_SOURCE_DIR) + "/graphs/repeat_offline.yaml";
  const std::string teach = "--set=teach=" + (dir / "no-teach").string(), repeat = "--set=repeat=" + (dir / "no-repeat").string();
  auto mismatch = run({"check", graph, teach, repeat, "--set", "dich/difference.tau=3"});
  EXPECT_EQ(mismatch.rc, 2) << mismatch.err;
  EXPECT_NE(mismatch.err.find("error: stage 'dich/difference' (dich.difference_image): parameter 'tau' is 3, but resource 'teach_memory' "
                              "(dich.teach_memory), named by its parameter 'memory', has tau 5; the two must agree"),
            std::string::npos) << mismatch.err;
  EXPECT_NE(mismatch.err.find("hint: add --set teach_memory.tau=3 (or --set dich/difference.tau=5)"), std::string::npos) << mismatch.err;
  EXPECT_EQ(run({"check", graph, teach, repeat, "--set", "dich/difference.tau=3", "--set", "teach_memory.tau=3"}).rc, 0);
  // The graph's variable sets both.
  auto both = run({"check", graph, teach, repeat, "--set", "tau=3"});
  EXPECT_EQ(both.rc, 0) << both.err;
  // Inputs that do not exist: said by check (a warning: the graph itself is valid), before any run.
  EXPECT_NE(both.err.find("warning: resource 'teach_memory' (dich.teach_memory): parameter 'record': " + (dir / "no-teach").string() +
                          " does not exist (the run will fail)"),
            std::string::npos) << both.err;
  EXPECT_NE(both.err.find("warning: stage 'repeat' (record.reader): parameter 'path': " + (dir / "no-repeat").string() + " does not exist"),
            std::string::npos) << both.err;
}

// ---- Hostile command lines (issue 13) ----

TEST_F(Cli, DeviceAsGraphFileIsRefusedAtOnce) {
  // Read until bad_alloc at 4 GB (exit 134) before, ignoring SIGINT and SIGTERM meanwhile.
  auto t0 = std::chrono::steady_clock::now();
  auto r = run({"run", "/dev/zero"});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("graph file /dev/zero is a character device, not a regular file"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
}

TEST_F(Cli, SigtermDuringCheckIsNotIgnored) {
  // A big graph keeps `check` busy for seconds; SIGTERM then was ignored and check exited 0 ("ok").
  std::string yaml = "stages:\n";
  for (int i = 0; i < 100000; ++i) yaml += "  c" + std::to_string(i) + ": {type: test.counter}\n  p" + std::to_string(i) + ": {type: test.print}\n";
  yaml += "connections:\n";
  for (int i = 0; i < 100000; ++i) yaml += "  - c" + std::to_string(i) + ".value -> p" + std::to_string(i) + ".in\n";
  auto g = write("big.yaml", yaml);
  Proc p = spawn({"check", g});
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // parsing takes several seconds
  kill(p.pid, SIGTERM);
  auto t0 = std::chrono::steady_clock::now();
  Result r = finish(p);
  EXPECT_EQ(r.rc, 130) << r.out << r.err;
  EXPECT_EQ(r.out.find(": ok"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("SIGTERM while loading the graph: exiting"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST_F(Cli, TooManySourcesForTheThreadLimitIsAnErrorNotAnAbort) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer reserves terabytes of address space: an address-space limit cannot be tested under it";
#endif
  // Each source runs on a thread of its own with an 8 MB stack: under `ulimit -v 8000000` the 1000th cannot be
  // created. That was an uncaught std::system_error (abort, exit 134).
  std::string yaml = "stages:\n";
  for (int i = 0; i < 1000; ++i)
    yaml += "  s" + std::to_string(i) + ": {type: test.blocking_source, params: {count: 1}}\n  p" + std::to_string(i) +
            ": {type: test.expect_count, params: {count: 1}}\n";
  yaml += "connections:\n";
  for (int i = 0; i < 1000; ++i) yaml += "  - s" + std::to_string(i) + ".value -> p" + std::to_string(i) + ".in\n";
  auto g = write("many.yaml", yaml);
  Result r = finish(spawn({"run", g}, {}, 8000000ull * 1024));
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("cannot start a thread for source"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ulimit"), std::string::npos) << r.err;
}
